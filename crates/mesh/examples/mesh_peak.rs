//! One timed run of the mesh generator per shape at a target tet count, with the process's
//! peak memory: the single-run companion of `benches/meshing.rs` (which Criterion times but
//! cannot give memory for). Each shape runs in its own child process, so its peak (VmHWM of
//! /proc/self/status, Linux) is its own.
//!
//! `cargo run --release -p softgrasp-mesh --example mesh_peak [-- TETS]` (default 1 000 000).
//! Figures: docs/benchmarks/meshing.md.
use softgrasp_mesh::generate::{Primitive, Size};
use std::time::Instant;

fn shapes() -> [(&'static str, Primitive); 3] {
    [
        ("sphere", Primitive::Sphere { radius: 0.05 }),
        (
            "cylinder",
            Primitive::Cylinder {
                radius: 0.03,
                height: 0.08,
            },
        ),
        (
            "box",
            Primitive::Box {
                size: [0.1, 0.05, 0.02],
            },
        ),
    ]
}

fn vm_hwm_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("--child") {
        let name = &args[2];
        let h: f64 = args[3].parse().expect("edge");
        let (_, p) = shapes()
            .into_iter()
            .find(|(n, _)| n == name)
            .expect("shape");
        let t = Instant::now();
        let m = p.mesh(Size::Edge(h)).expect("mesh");
        let s = t.elapsed().as_secs_f64();
        println!(
            "{} {} {s:.3} {:.0}",
            m.nodes.len(),
            m.tets.len(),
            vm_hwm_mib()
        );
        return;
    }
    let target: f64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1e6);
    let exe = std::env::current_exe().expect("exe");
    println!("| shape (method) | nodes | tets | edge (m) | time s | peak MiB |");
    println!("|---|---|---|---|---|---|");
    for (name, p) in shapes() {
        // calibrate the edge as the Criterion bench does: tet count scales like h⁻³
        let h0 = p.default_edge();
        let n0 = p.mesh(Size::Edge(h0)).expect("mesh").tets.len() as f64;
        let h = h0 * (n0 / target).cbrt();
        let out = std::process::Command::new(&exe)
            .args(["--child", name, &format!("{h:.17e}")])
            .output()
            .expect("child");
        let line = String::from_utf8_lossy(&out.stdout);
        let f: Vec<&str> = line.split_whitespace().collect();
        assert!(
            f.len() == 4,
            "child failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        println!(
            "| {name} | {} | {} | {h:.5} | {} | {} |",
            f[0], f[1], f[2], f[3]
        );
    }
}
