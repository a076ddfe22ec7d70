//! Direct (sparse Cholesky) against multigrid-preconditioned CG on cubes under gravity, base
//! fixed (issue #13): assembly, setup (Cholesky analysis + factorization / AMG hierarchy) and
//! solve timed separately, CG iterations and residual, the difference between the two
//! solutions, and the peak memory of each solver on its own (every (size, solver) pair runs
//! in a child process, so VmHWM is that solver's).
//!
//! Run: `cargo bench -p softgrasp-fem --bench cg_bench` (cubes of ~10k, 50k, 100k, 300k
//! tets); `SOFTGRASP_BENCH_1M=1` adds ~1M tets; `-- --cells 12,20` picks the cube sizes
//! (cells per side, 6 tets per cell); `-- --cg-only` skips the direct solver (for sizes whose
//! factorization would not fit or take too long); `-- --column` uses the column of `fem_bench` instead
//! (n × n × 2n cells on 0.1 × 0.1 × 0.2 m), `-- --beam` a slender beam (10n × n × n cells on
//! 1.0 × 0.1 × 0.1 m, clamped at x = 0, bending under its weight): shapes on which the
//! Cholesky fills in less and, for the beam, CG needs more iterations.

use softgrasp_fem::assembly::assemble_stiffness;
use softgrasp_fem::gravity::lumped_gravity;
use softgrasp_fem::iterative::{CgSettings, IterativeSystem};
use softgrasp_fem::solve::{FixedDofs, ReducedSystem};
use softgrasp_fem::Material;
use softgrasp_mesh::generate::{tensor_box, uniform_ticks};
use std::process::Command;
use std::time::Instant;

fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

/// One solve in this process; prints `RESULT key=value ...` and writes u (f64 LE) to `out`.
/// The bench shapes: cube, column (1:1:2, base fixed) or beam (10:1:1 along x, the x = 0
/// end clamped, bending under its weight).
#[derive(Clone, Copy, PartialEq)]
enum Shape {
    Cube,
    Column,
    Beam,
}

fn child(cells: usize, method: &str, out: &str, shape: Shape) {
    let t = uniform_ticks(0.0, 0.1, cells);
    let mesh = match shape {
        Shape::Cube => tensor_box(&t, &t, &t),
        Shape::Column => tensor_box(&t, &t, &uniform_ticks(0.0, 0.2, 2 * cells)),
        Shape::Beam => tensor_box(&uniform_ticks(0.0, 1.0, 10 * cells), &t, &t),
    };
    let m = Material::new(1.0e6, 0.3, 1000.0).unwrap();
    let t0 = Instant::now();
    let k = assemble_stiffness(&mesh, &m).unwrap();
    let t_asm = t0.elapsed().as_secs_f64();
    let mut fixed = FixedDofs::for_mesh(&mesh);
    if shape == Shape::Beam {
        fixed.fix_plane(0, 0.0, 1e-9).unwrap();
    } else {
        fixed.fix_plane(2, 0.0, 1e-9).unwrap();
    }
    let g = lumped_gravity(&mesh, m.density, [0.0, 0.0, -9.8]);
    let free = fixed.num_dofs() - fixed.num_fixed();
    let t1 = Instant::now();
    let (u, t_setup, extra) = if method == "direct" {
        let sys = ReducedSystem::new(&k, &fixed).unwrap();
        let t_setup = t1.elapsed().as_secs_f64();
        (
            sys.solve(&g).unwrap(),
            t_setup,
            format!("nnzL={}", sys.factor_nnz()),
        )
    } else {
        let sys = IterativeSystem::new(&k, &fixed, &CgSettings::default()).unwrap();
        let t_setup = t1.elapsed().as_secs_f64();
        let (u, info) = sys.solve(&g).unwrap();
        let h = sys.amg().unwrap();
        (
            u,
            t_setup,
            format!(
                "iters={} resid={:.1e} levels={} complexity={:.2}",
                info.iterations,
                info.relative_residual,
                h.level_sizes()
                    .iter()
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>()
                    .join(","),
                h.operator_complexity()
            ),
        )
    };
    let t_solve = t1.elapsed().as_secs_f64() - t_setup;
    let bytes: Vec<u8> = u.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(out, bytes).unwrap();
    println!(
        "RESULT tets={} free={} asm={:.3} setup={:.3} solve={:.3} peak={:.0} {}",
        mesh.tets.len(),
        free,
        t_asm,
        t_setup,
        t_solve,
        peak_rss_mib(),
        extra
    );
}

fn field<'a>(line: &'a str, key: &str) -> &'a str {
    line.split_whitespace()
        .find_map(|w| w.strip_prefix(key).and_then(|r| r.strip_prefix('=')))
        .unwrap_or("?")
}

fn read_u(path: &std::path::Path) -> Vec<f64> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let shape = if args.iter().any(|a| a == "--column") {
        Shape::Column
    } else if args.iter().any(|a| a == "--beam") {
        Shape::Beam
    } else {
        Shape::Cube
    };
    if let Some(i) = args.iter().position(|a| a == "--child") {
        let cells: usize = args[i + 1].parse().unwrap();
        child(cells, &args[i + 2], &args[i + 3], shape);
        return;
    }
    let mut cells: Vec<usize> = match args.iter().position(|a| a == "--cells") {
        Some(i) => args[i + 1]
            .split(',')
            .map(|s| s.parse().expect("--cells N,N,.."))
            .collect(),
        None => vec![12, 20, 26, 37],
    };
    if std::env::var("SOFTGRASP_BENCH_1M").is_ok_and(|v| v == "1") {
        cells.push(55);
    }
    let exe = std::env::current_exe().unwrap();
    let dir = std::env::temp_dir().join(format!("softgrasp_cg_bench_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    println!(
        "threads {}; {}, gravity; CG rel. tol 1e-10; times in s (setup = \
         analysis + factorization, or AMG hierarchy), peak = VmHWM MiB of the solver's own \
         process",
        rayon::current_num_threads(),
        match shape {
            Shape::Column => "column 0.1 × 0.1 × 0.2 m, n × n × 2n cells × 6 tets, base fixed",
            Shape::Beam => "beam 1.0 × 0.1 × 0.1 m, 10n × n × n cells × 6 tets, x = 0 clamped",
            Shape::Cube => "cube 0.1 m, n³ cells × 6 tets, base fixed",
        }
    );
    println!(
        "{:>8} {:>8} {:>7} | {:>8} {:>8} {:>7} | {:>8} {:>8} {:>7} {:>5} | {:>8} {:>9} | levels",
        "tets",
        "free",
        "asm",
        "d.setup",
        "d.solve",
        "d.peak",
        "cg.setup",
        "cg.solve",
        "cg.peak",
        "iters",
        "direct/cg",
        "|Δu|/|u|"
    );
    for n in cells {
        let mut lines = Vec::new();
        let cg_only = args.iter().any(|a| a == "--cg-only");
        let methods: &[&str] = if cg_only { &["cg"] } else { &["direct", "cg"] };
        if cg_only {
            // Only the CG columns are measured; the direct ones print as NaN.
            lines.push("RESULT".to_string());
        }
        for &method in methods {
            let out = dir.join(format!("{n}_{method}.bin"));
            let mut cmd = Command::new(&exe);
            cmd.args(["--child", &n.to_string(), method, out.to_str().unwrap()]);
            match shape {
                Shape::Column => {
                    cmd.arg("--column");
                }
                Shape::Beam => {
                    cmd.arg("--beam");
                }
                Shape::Cube => {}
            }
            let o = cmd.output().unwrap();
            let text = String::from_utf8_lossy(&o.stdout).to_string();
            let line = text
                .lines()
                .find(|l| l.starts_with("RESULT"))
                .unwrap_or_else(|| {
                    panic!(
                        "{method} at {n} cells failed: {}",
                        String::from_utf8_lossy(&o.stderr)
                    )
                })
                .to_string();
            lines.push(line);
        }
        let (d, c) = (&lines[0], &lines[1]);
        let num = |l: &str, k: &str| field(l, k).parse::<f64>().unwrap_or(f64::NAN);
        let ud = if cg_only {
            read_u(&dir.join(format!("{n}_cg.bin")))
        } else {
            read_u(&dir.join(format!("{n}_direct.bin")))
        };
        let uc = read_u(&dir.join(format!("{n}_cg.bin")));
        let big = ud.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = ud
            .iter()
            .zip(&uc)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let dt = num(d, "setup") + num(d, "solve");
        let ct = num(c, "setup") + num(c, "solve");
        println!(
            "{:>8} {:>8} {:>7.3} | {:>8.3} {:>8.3} {:>7.0} | {:>8.3} {:>8.3} {:>7.0} {:>5} | {:>8.2}× {:>9.1e} | {} ({})",
            field(c, "tets"),
            field(c, "free"),
            num(c, "asm"),
            num(d, "setup"),
            num(d, "solve"),
            num(d, "peak"),
            num(c, "setup"),
            num(c, "solve"),
            num(c, "peak"),
            field(c, "iters"),
            dt / ct,
            diff / big,
            field(c, "levels"),
            field(c, "complexity"),
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
