//! Benchmark of the planar squeeze (issue #12): a disc (R = 50 mm, E = 1e5 Pa, ν = 0.3,
//! μ = 0.3, flat fingers) squeezed to an approach of 5 % of its diameter, swept over mesh
//! sizes, against a baseline measured in the same run on the same mesh: one plane-stress
//! static solve (assembly, sparse Cholesky, solve; three dofs pinned, a unit load).
//!
//! Run: `cargo bench -p softgrasp-grasp --bench squeeze2d` (best of 3 per size).
use softgrasp_fem::{
    assembly::assemble_stiffness_2d, solve::FixedDofs, solve::ReducedSystem, Material,
};
use softgrasp_grasp::squeeze2d::{self, Squeeze2dSettings, Squeeze2dSetup};
use std::time::Instant;

fn best<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..reps {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(r);
    }
    (best, out.expect("reps ≥ 1"))
}

fn main() {
    println!(
        "| triangles | contact candidates | events | squeeze (s) | static solve (s) | ratio |"
    );
    println!("|---:|---:|---:|---:|---:|---:|");
    for div in [16.0, 24.0, 36.0, 50.0, 72.0] {
        let settings = Squeeze2dSettings {
            edge: Some(0.05 / div),
            ..Default::default()
        };
        let (t_sq, (tris, res)) = best(3, || {
            let setup = Squeeze2dSetup::new(&settings).expect("setup");
            let r = squeeze2d::run(&setup).expect("squeeze");
            (setup.mesh.tris.len(), r)
        });
        assert!(res.run.status.completed(), "{:?}", res.run.status);
        let setup = Squeeze2dSetup::new(&settings).expect("setup");
        let mat = Material::new(1e5, 0.3, 1000.0).expect("material");
        let (t_st, _) = best(3, || {
            let k = assemble_stiffness_2d(&setup.mesh, &mat, 0.01).expect("assembly");
            let mut fixed = FixedDofs::for_tri_mesh(&setup.mesh);
            let a = setup.touch[0];
            fixed.fix_node(a).expect("fix");
            // A second node's y pins the rotation.
            fixed.fix_dof(setup.touch[1], 1).expect("fix");
            let sys = ReducedSystem::new(&k, &fixed).expect("factor");
            let mut f = vec![0.0; 2 * setup.mesh.nodes.len()];
            f[2 * setup.touch[1]] = -1.0;
            sys.solve(&f).expect("solve")
        });
        println!(
            "| {tris} | {} | {} | {t_sq:.4} | {t_st:.4} | {:.1} |",
            res.run.candidates,
            res.run.events.len(),
            t_sq / t_st
        );
    }
}
