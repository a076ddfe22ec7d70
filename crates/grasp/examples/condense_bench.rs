//! Time and peak memory of the contact condensation (issue #11: "condensation without dense
//! m × m temporaries") on the orange preset, against the number of candidate nodes.
//!
//! `cargo run --release -p softgrasp-grasp --example condense_bench -- EDGE M…`: the orange
//! meshed at edge EDGE (m), floating, condensed onto the M boundary nodes nearest to three
//! contact sites (the table point below the centre and the two ends of a horizontal grip
//! axis), for each M given. Baseline in the same run: assembly + sparse Cholesky of the same
//! stiffness with the table-side nodes fixed (what one static solve costs). Peak resident
//! memory (VmHWM, reset before each case where the kernel allows it) is read from
//! /proc/self/status.
use nalgebra::Vector3;
use softgrasp_contact::ElasticBody;
use std::time::Instant;

fn vm_hwm_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|k| k.parse::<f64>().ok())
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

fn reset_hwm() {
    // "5" resets the high-water mark (Linux ≥ 4.0); ignored where not allowed.
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let edge: f64 = args.first().and_then(|s| s.parse().ok()).unwrap_or(0.004);
    let sizes: Vec<usize> = args[1.min(args.len())..]
        .iter()
        .filter_map(|s| s.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![500, 1000, 2000]
    } else {
        sizes
    };
    let preset = softgrasp_grasp::objects::preset("orange").expect("preset");
    let mesh = preset.mesh(Some(edge)).expect("mesh");
    let mat = preset.material;
    let k = softgrasp_fem::assembly::assemble_stiffness(&mesh, &mat).expect("assembly");
    let load = softgrasp_fem::gravity::lumped_gravity(&mesh, mat.density, [0.0, 0.0, -9.8]);
    let bnd = softgrasp_mesh::boundary::boundary(&mesh);
    let mut bnodes: Vec<usize> = bnd.faces.iter().flatten().copied().collect();
    bnodes.sort_unstable();
    bnodes.dedup();
    let x: Vec<Vector3<f64>> = mesh
        .nodes
        .iter()
        .map(|p| Vector3::new(p[0], p[1], p[2]))
        .collect();
    let (lo, hi) = x.iter().fold(
        (Vector3::repeat(f64::MAX), Vector3::repeat(f64::MIN)),
        |(a, b), p| (a.inf(p), b.sup(p)),
    );
    let c = 0.5 * (lo + hi);
    let sites = [
        Vector3::new(c[0], c[1], lo[2]),
        Vector3::new(lo[0], c[1], c[2]),
        Vector3::new(hi[0], c[1], c[2]),
    ];
    let dist = |i: usize| {
        sites
            .iter()
            .map(|s| (x[i] - s).norm())
            .fold(f64::MAX, f64::min)
    };
    bnodes.sort_by(|&a, &b| dist(a).total_cmp(&dist(b)));
    println!(
        "orange, edge {edge} m: {} nodes, {} tets, {} boundary nodes",
        mesh.nodes.len(),
        mesh.tets.len(),
        bnodes.len()
    );
    // Baseline: one static solve (the table-side nodes fixed).
    reset_hwm();
    let t0 = Instant::now();
    let mut fixed = softgrasp_fem::solve::FixedDofs::for_mesh(&mesh);
    fixed
        .fix_nodes(&bnodes[..50.min(bnodes.len())])
        .expect("fix");
    let sys = softgrasp_fem::solve::ReducedSystem::new(&k, &fixed).expect("reduced system");
    let _u = sys.solve(&load).expect("solve");
    let base = t0.elapsed().as_secs_f64();
    println!(
        "baseline (Cholesky of K_ff + one solve): {base:.3} s, peak {:.0} MiB",
        vm_hwm_mib()
    );
    println!(
        "| candidates | condensed dofs | condense s | / baseline | peak MiB | m² doubles MiB |"
    );
    println!("|---:|---:|---:|---:|---:|---:|");
    for &m in &sizes {
        let m = m.min(bnodes.len());
        let body = ElasticBody {
            stiffness: k.clone(),
            positions: x.clone(),
            fixed_dofs: vec![],
            load: load.clone(),
            candidates: bnodes[..m].to_vec(),
        };
        reset_hwm();
        let t = Instant::now();
        let cond = body.condense().expect("condense");
        let s = t.elapsed().as_secs_f64();
        let md = cond.m as f64;
        println!(
            "| {m} | {} | {s:.2} | {:.1}× | {:.0} | {:.0} |",
            cond.m,
            s / base,
            vm_hwm_mib(),
            md * md * 8.0 / (1024.0 * 1024.0)
        );
    }
}
