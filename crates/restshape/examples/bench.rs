//! Benchmark: Newton against the fixed point (r = 1 and r = r*) on the gelatin frustum
//! (~5k tets), ~100k tets and, with SOFTGRASP_BENCH_1M=1, ~1M tets. Each case: iterations,
//! wall and CPU time, peak memory, the linear solver that ran with its counts (factorizations
//! or multigrid setups, CG solves and iterations, GMRES iterations), and the ratios against
//! Newton measured in the same run; Newton and the fixed point again with every solve with
//! K(P) by CG + multigrid (`linear_solver = cg`). See docs/benchmarks/restshape.md.
//!
//! cargo run --release -p softgrasp-restshape --example bench [-- NODES...] [--cases LIST]
//!
//! `--cases` picks, comma-separated, among `newton`, `r-star` (fixed point at the r* of the
//! §3.5 analysis, analysis included), `fp` (fixed point r = 1), `newton-cg`, `fp-cg` (the same
//! with `linear_solver = cg`); default: all. `newton` and `fp` use the default linear solver
//! (auto: direct below 50 000 free dofs, CG from there).
//!
//! Peak memory: the process's resident high-water mark (VmHWM of /proc/self/status), reset
//! before each case by writing 5 to /proc/self/clear_refs (Linux), so each case's peak is its
//! own plus what the process already held (the mesh); `—` where /proc is not available.
use softgrasp_restshape::experiments::gelatin_setup;
use softgrasp_restshape::{recover, Damping, RestShapeResult, RestShapeSettings, SolverKind};
use std::time::Instant;

/// CPU seconds (user + system, all threads) of this process from /proc/self/stat (Linux,
/// 100 ticks/s); the machine is shared, so wall time alone overstates the cost.
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let tick = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (tick(11) + tick(12)) / 100.0
}

/// A `kB` line of /proc/self/status in MiB (NaN when unavailable).
fn status_mib(key: &str) -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

/// Resets VmHWM to the current resident size (Linux ≥ 4.0).
fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// Runs `f` and returns its value, wall seconds, CPU seconds and the peak resident MiB.
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64, f64, f64) {
    reset_peak();
    let (t, c) = (Instant::now(), cpu_seconds());
    let v = f();
    (
        v,
        t.elapsed().as_secs_f64(),
        cpu_seconds() - c,
        status_mib("VmHWM:"),
    )
}

const ALL_CASES: [&str; 5] = ["newton", "r-star", "fp", "newton-cg", "fp-cg"];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut cases: Vec<String> = ALL_CASES.iter().map(|s| s.to_string()).collect();
    let mut sizes: Vec<usize> = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--cases" {
            let list = it.next().expect("--cases needs a list");
            cases = list.split(',').map(|s| s.trim().to_string()).collect();
            for c in &cases {
                assert!(
                    ALL_CASES.contains(&c.as_str()),
                    "unknown case {c} (expected one of {ALL_CASES:?})"
                );
            }
        } else if let Ok(n) = a.parse() {
            sizes.push(n);
        } else {
            panic!("unknown argument {a}");
        }
    }
    if sizes.is_empty() {
        sizes = vec![1119, 19_000];
        if std::env::var("SOFTGRASP_BENCH_1M").is_ok_and(|v| v == "1") {
            sizes.push(180_000);
        }
    }
    println!("threads: {}", rayon::current_num_threads());
    println!(
        "| nodes | tets | free dofs | solver | linear solver | status | iterations | \
         K setups | CG solves | CG iterations (total / max) | GMRES iterations | \
         forward-check CG | wall s | CPU s | peak MiB | CPU / Newton | iterations / Newton |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for n in sizes {
        let ((mesh, bottom, _, mat), mesh_s, _, mesh_peak) =
            timed(|| gelatin_setup(n).expect("mesh"));
        let free = 3 * (mesh.nodes.len() - bottom.len());
        eprintln!(
            "  {} nodes, {} tets, {free} free dofs: mesh {mesh_s:.2} s, peak {mesh_peak:.0} MiB, \
             resident after {:.0} MiB",
            mesh.nodes.len(),
            mesh.tets.len(),
            status_mib("VmRSS:")
        );
        let base = RestShapeSettings {
            analysis: false,
            jacobian_estimate: false,
            ..Default::default()
        };
        let cg = RestShapeSettings {
            linear_solver: softgrasp_fem::iterative::LinearSolver::Cg,
            ..base.clone()
        };
        // warm-up (page faults, thread pool) on the smallest problem only
        if mesh.tets.len() < 10_000 {
            let _ = recover(&mesh, &mat, &bottom, &base);
        }
        let mut newton: Option<(usize, f64)> = None;
        for case in &cases {
            let (name, settings) = match case.as_str() {
                "newton" => ("newton".to_string(), base.clone()),
                "fp" => (
                    "fixed point r = 1".to_string(),
                    RestShapeSettings {
                        solver: SolverKind::FixedPoint,
                        ..base.clone()
                    },
                ),
                // r* from the §3.5 analysis (Arnoldi on the observed shape), time included
                "r-star" => (
                    "fixed point r*".to_string(),
                    RestShapeSettings {
                        solver: SolverKind::FixedPoint,
                        damping: Damping::Auto,
                        analysis: true,
                        norm_bound_limit: 0,
                        dense_eigen_limit: 0,
                        ..base.clone()
                    },
                ),
                // every solve with K(P) by CG + multigrid (issue #13), whatever the size
                "newton-cg" => ("newton, CG + AMG solves".to_string(), cg.clone()),
                "fp-cg" => (
                    "fixed point r = 1, CG + AMG solves".to_string(),
                    RestShapeSettings {
                        solver: SolverKind::FixedPoint,
                        ..cg.clone()
                    },
                ),
                _ => unreachable!("checked"),
            };
            let (r, w, c, peak) = timed(|| recover(&mesh, &mat, &bottom, &settings).expect(case));
            let name = match r.damping {
                Some(rs) if case == "r-star" => format!(
                    "fixed point r* = {rs:.4} (incl. analysis, wall {:.3} s)",
                    r.timings.analysis
                ),
                _ => name,
            };
            if case == "newton" {
                newton = Some((r.iterations, c));
            }
            print_row(&mesh, free, &name, &r, w, c, peak, newton);
            let v = r.verification.as_ref().map(|v| v.relative_error);
            eprintln!(
                "  {name}: phases setup {:.3} analysis {:.3} solve {:.3} verification {:.3} s; \
                 forward check {:.1e}; LU fallbacks {}",
                r.timings.setup,
                r.timings.analysis,
                r.timings.solve,
                r.timings.verification,
                v.unwrap_or(f64::NAN),
                r.newton_lu_fallbacks
            );
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn print_row(
    mesh: &softgrasp_mesh::TetMesh,
    free: usize,
    name: &str,
    r: &RestShapeResult,
    w: f64,
    c: f64,
    peak: f64,
    newton: Option<(usize, f64)>,
) {
    let s = &r.linear_stats;
    let dash = || "—".to_string();
    let (cg_solves, cg_its) = if s.cg_solves > 0 {
        (
            s.cg_solves.to_string(),
            format!("{} / {}", s.cg_iterations, s.cg_max_iterations),
        )
    } else {
        (dash(), dash())
    };
    let gmres = if s.gmres_solves > 0 {
        format!("{} ({} solves)", s.gmres_iterations, s.gmres_solves)
    } else {
        dash()
    };
    let (cpu_ratio, it_ratio) = match newton {
        Some((ni, nc)) => (
            format!("{:.2}", c / nc),
            format!("{:.2}", r.iterations as f64 / ni as f64),
        ),
        None => (dash(), dash()),
    };
    println!(
        "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {} | {} | {} |",
        mesh.nodes.len(),
        mesh.tets.len(),
        free,
        name,
        r.linear_solver,
        r.status.name(),
        r.iterations,
        s.factorizations,
        cg_solves,
        cg_its,
        gmres,
        s.forward_check_cg_iterations
            .map_or_else(dash, |i| i.to_string()),
        w,
        c,
        if peak.is_finite() {
            format!("{peak:.0}")
        } else {
            dash()
        },
        cpu_ratio,
        it_ratio
    );
}
