//! Benchmark: Newton against the fixed point (r = 1 and r = r*) on the gelatin frustum
//! (~5k tets), ~100k tets and, with SOFTGRASP_BENCH_1M=1, ~1M tets. Each case: iterations and
//! wall time, and the ratios against Newton measured in the same run; Newton and the fixed point
//! again with every solve with K(P) by CG + multigrid (`linear_solver = cg`). See
//! docs/benchmarks/restshape.md.
//!
//! cargo run --release -p softgrasp-restshape --example bench [-- NODES...]
use softgrasp_restshape::experiments::gelatin_setup;
use softgrasp_restshape::{recover, Damping, RestShapeSettings, SolverKind};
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

/// Runs `f` and returns its value, wall seconds and CPU seconds.
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64, f64) {
    let (t, c) = (Instant::now(), cpu_seconds());
    let v = f();
    (v, t.elapsed().as_secs_f64(), cpu_seconds() - c)
}

fn main() {
    let mut sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    if sizes.is_empty() {
        sizes = vec![1119, 19_000];
        if std::env::var("SOFTGRASP_BENCH_1M").is_ok_and(|v| v == "1") {
            sizes.push(180_000);
        }
    }
    println!("threads: {}", rayon::current_num_threads());
    println!("| nodes | tets | free dofs | solver | status | iterations | wall s | CPU s | CPU / Newton | iterations / Newton |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for n in sizes {
        let ((mesh, bottom, _, mat), mesh_s, _) = timed(|| gelatin_setup(n).expect("mesh"));
        let base = RestShapeSettings {
            analysis: false,
            jacobian_estimate: false,
            ..Default::default()
        };
        // warm-up (page faults, thread pool) on the smallest problem only
        if mesh.tets.len() < 10_000 {
            let _ = recover(&mesh, &mat, &bottom, &base);
        }
        let (nt, nt_w, nt_c) = timed(|| recover(&mesh, &mat, &bottom, &base).expect("newton"));
        // r* from the §3.5 analysis (Arnoldi on the observed shape); its time is reported apart
        let (an, an_w, an_c) = timed(|| {
            recover(
                &mesh,
                &mat,
                &bottom,
                &RestShapeSettings {
                    solver: SolverKind::FixedPoint,
                    damping: Damping::Auto,
                    analysis: true,
                    norm_bound_limit: 0,
                    dense_eigen_limit: 0,
                    ..base.clone()
                },
            )
            .expect("auto")
        });
        let r_star = an.damping.unwrap();
        let (fp1, fp1_w, fp1_c) = timed(|| {
            recover(
                &mesh,
                &mat,
                &bottom,
                &RestShapeSettings {
                    solver: SolverKind::FixedPoint,
                    ..base.clone()
                },
            )
            .expect("fp")
        });
        // The same two solvers with every solve with K(P) by CG + multigrid (issue #13).
        let cg = RestShapeSettings {
            linear_solver: softgrasp_fem::iterative::LinearSolver::Cg,
            ..base.clone()
        };
        let (ntc, ntc_w, ntc_c) = timed(|| recover(&mesh, &mat, &bottom, &cg).expect("newton cg"));
        let (fpc, fpc_w, fpc_c) = timed(|| {
            recover(
                &mesh,
                &mat,
                &bottom,
                &RestShapeSettings {
                    solver: SolverKind::FixedPoint,
                    ..cg.clone()
                },
            )
            .expect("fp cg")
        });
        let free = 3 * (mesh.nodes.len() - bottom.len());
        let row = |name: &str, r: &softgrasp_restshape::RestShapeResult, w: f64, c: f64| {
            println!(
                "| {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.2} | {:.2} |",
                mesh.nodes.len(),
                mesh.tets.len(),
                free,
                name,
                r.status.name(),
                r.iterations,
                w,
                c,
                c / nt_c,
                r.iterations as f64 / nt.iterations as f64
            );
        };
        row("newton", &nt, nt_w, nt_c);
        row("fixed point r = 1", &fp1, fp1_w, fp1_c);
        row("newton, CG + AMG solves", &ntc, ntc_w, ntc_c);
        row("fixed point r = 1, CG + AMG solves", &fpc, fpc_w, fpc_c);
        row(
            &format!(
                "fixed point r* = {r_star:.4} (incl. analysis, wall {:.3} s)",
                an.timings.analysis
            ),
            &an,
            an_w,
            an_c,
        );
        eprintln!(
            "  mesh {:.2} s; newton phases: setup {:.3} solve {:.3} verification {:.3}; verify {:.1e}",
            mesh_s, nt.timings.setup, nt.timings.solve, nt.timings.verification,
            nt.verification.as_ref().map(|v| v.relative_error).unwrap_or(f64::NAN)
        );
    }
}
