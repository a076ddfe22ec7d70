//! Conjugate gradients with the smoothed-aggregation multigrid (issue #13) against the
//! sparse Cholesky of `ReducedSystem` (an independent solver) on the verification problems,
//! the multigrid's invariants, its mesh independence, and its failures.

#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use softgrasp_fem::assembly::assemble_stiffness;
use softgrasp_fem::gravity::lumped_gravity;
use softgrasp_fem::iterative::amg::{AmgHierarchy, AmgSettings};
use softgrasp_fem::iterative::csr::CsrMatrix;
use softgrasp_fem::iterative::{
    pcg, CgSettings, IterativeSystem, LinearSolver, LinearSolverSettings, Preconditioner,
    SolveMethod,
};
use softgrasp_fem::problem::{
    static_solve_2d_with, static_solve_with, StaticProblem, StaticProblem2d,
};
use softgrasp_fem::solve::{FixedDofs, ReducedSystem};
use softgrasp_fem::{FemError, Material};
use softgrasp_mesh::generate::{tensor_box, uniform_ticks};
use softgrasp_mesh::{TetMesh, TriMesh};

/// Box `[0,lx]×[0,ly]×[0,lz]` with `nx×ny×nz` cells, each split into 6 Kuhn tetrahedra.
fn box_mesh(l: [f64; 3], n: [usize; 3]) -> TetMesh {
    let t = |k: usize| uniform_ticks(0.0, l[k], n[k]);
    tensor_box(&t(0), &t(1), &t(2))
}

fn is_boundary3(p: &[f64; 3], l: [f64; 3]) -> bool {
    (0..3).any(|k| p[k].abs() < 1e-12 || (p[k] - l[k]).abs() < 1e-12)
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// max |u_cg − u_direct| / max |u_direct|.
fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    max_abs(&d) / max_abs(b)
}

/// Solves with CG (given settings) and with the sparse Cholesky; returns the relative
/// difference and the CG iterations, and checks the reactions agree too.
fn cg_vs_direct(
    k: &faer::sparse::SparseColMat<usize, f64>,
    fixed: &FixedDofs,
    f: &[f64],
    s: &CgSettings,
) -> (f64, usize) {
    let sys = IterativeSystem::new(k, fixed, s).unwrap();
    let (u, info) = sys.solve(f).unwrap();
    assert!(
        info.relative_residual <= s.rel_tol.max(info.rounding_floor),
        "{info:?}"
    );
    let direct = ReducedSystem::new(k, fixed).unwrap();
    let ud = direct.solve(f).unwrap();
    let r = sys.reactions(&u, f).unwrap();
    let rd = direct.reactions(&ud, f).unwrap();
    assert!(
        rel_diff(&r, &rd) < 1e-7,
        "reactions differ by {:e}",
        rel_diff(&r, &rd)
    );
    (rel_diff(&u, &ud), info.iterations)
}

fn coarse(size: usize) -> CgSettings {
    CgSettings {
        amg: AmgSettings {
            coarse_size: size,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Patch test: boundary prescribed to an affine field on a distorted mesh; CG must give the
/// direct solution (and so the affine field) to 1e-8, with a real multigrid (several levels).
#[test]
fn cg_matches_direct_on_the_patch_test() {
    let l = [1.0, 1.2, 0.8];
    let n = 10;
    let mut mesh = box_mesh(l, [n, n, n]);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for p in mesh.nodes.iter_mut() {
        if !is_boundary3(p, l) {
            for c in p.iter_mut() {
                *c += 0.25 * 0.08 * rng.gen_range(-1.0..1.0);
            }
        }
    }
    let m = Material::new(1.0e6, 0.3, 1000.0).unwrap();
    let k = assemble_stiffness(&mesh, &m).unwrap();
    let b = [
        [1e-3, -2e-4, 5e-4],
        [3e-4, 8e-4, -1e-4],
        [-6e-4, 2e-4, 4e-4],
    ];
    let mut fixed = FixedDofs::for_mesh(&mesh);
    for (i, p) in mesh.nodes.iter().enumerate() {
        if is_boundary3(p, l) {
            for ax in 0..3 {
                let u: f64 = (0..3).map(|j| b[ax][j] * p[j]).sum();
                fixed.prescribe(i, ax, u + 1e-4).unwrap();
            }
        }
    }
    let f = vec![0.0; 3 * mesh.nodes.len()];
    for size in [1000, 60] {
        let s = coarse(size);
        let sys = IterativeSystem::new(&k, &fixed, &s).unwrap();
        let levels = sys.amg().unwrap().num_levels();
        assert!(levels >= 2, "coarse size {size}: {levels} levels");
        let (d, it) = cg_vs_direct(&k, &fixed, &f, &s);
        eprintln!("patch: coarse {size}: {levels} levels, {it} iterations, diff {d:e}");
        assert!(d < 1e-8, "patch test: CG differs from direct by {d:e}");
    }
}

/// Column under self-weight with rollers on the sides (the verification problem).
#[test]
fn cg_matches_direct_on_the_column_under_self_weight() {
    let m = Material::new(5.0e5, 0.3, 1100.0).unwrap();
    let a = 0.5;
    let mesh = box_mesh([a, a, 1.0], [8, 8, 16]);
    let mut fixed = FixedDofs::for_mesh(&mesh);
    fixed.fix_plane(2, 0.0, 1e-9).unwrap();
    fixed
        .fix_where(|p| p[0].abs() < 1e-9 || (p[0] - a).abs() < 1e-9, &[0])
        .unwrap();
    fixed
        .fix_where(|p| p[1].abs() < 1e-9 || (p[1] - a).abs() < 1e-9, &[1])
        .unwrap();
    let k = assemble_stiffness(&mesh, &m).unwrap();
    let g = lumped_gravity(&mesh, m.density, [0.0, 0.0, -9.8]);
    let (d, it) = cg_vs_direct(&k, &fixed, &g, &CgSettings::default());
    eprintln!("column: {it} iterations, diff {d:e}");
    assert!(d < 1e-8, "column: CG differs from direct by {d:e}");
}

/// Slender cantilever (L/b = 10, clamped root, end shear), the hardest of the three for CG.
#[test]
fn cg_matches_direct_on_the_cantilever() {
    let m = Material::new(1.0e7, 0.3, 1000.0).unwrap();
    let (len, b) = (1.0, 0.1);
    let mesh = box_mesh([len, b, b], [60, 2, 6]);
    let mut fixed = FixedDofs::for_mesh(&mesh);
    fixed.fix_plane(0, 0.0, 1e-9).unwrap();
    let k = assemble_stiffness(&mesh, &m).unwrap();
    let mut f = vec![0.0; 3 * mesh.nodes.len()];
    let end: Vec<usize> = (0..mesh.nodes.len())
        .filter(|&i| (mesh.nodes[i][0] - len).abs() < 1e-9)
        .collect();
    for &i in &end {
        f[3 * i + 2] = -1.0 / end.len() as f64;
    }
    for pre in [Preconditioner::Amg, Preconditioner::BlockJacobi] {
        let s = CgSettings {
            preconditioner: pre,
            max_iter: 5000,
            ..Default::default()
        };
        let (d, it) = cg_vs_direct(&k, &fixed, &f, &s);
        eprintln!("cantilever: {pre:?}: {it} iterations, diff {d:e}");
        assert!(
            d < 1e-8,
            "cantilever {pre:?}: CG differs from direct by {d:e}"
        );
    }
}

/// The tentative prolongator of every level reproduces the near-null space of the level above
/// from the coarse one: `T_l B_{l+1} = B_l` to 1e-12 relative, starting from rigid-body modes
/// built here (about the origin, unscaled, with some nodes fixed along one axis only so that
/// node blocks of 1–3 dofs occur).
#[test]
fn tentative_prolongator_reproduces_the_rigid_modes_on_every_level() {
    let mesh = box_mesh([1.0, 0.7, 0.5], [14, 10, 7]);
    let m = Material::new(1.0e6, 0.3, 1000.0).unwrap();
    let k = assemble_stiffness(&mesh, &m).unwrap();
    let mut fixed = FixedDofs::for_mesh(&mesh);
    fixed.fix_plane(2, 0.0, 1e-9).unwrap();
    fixed.fix_where(|p| p[0] < 1e-9, &[0]).unwrap();
    fixed.fix_where(|p| p[1] > 0.7 - 1e-9, &[0, 2]).unwrap();
    let sys = IterativeSystem::new(&k, &fixed, &CgSettings::default()).unwrap();
    let free = sys.free_dofs().to_vec();
    let mut b0 = vec![0.0; free.len() * 6];
    let mut blocks = vec![0];
    for (r, &d) in free.iter().enumerate() {
        if r > 0 && free[r - 1] / 3 != d / 3 {
            blocks.push(r);
        }
        let (p, ax) = (mesh.nodes[d / 3], d % 3);
        let row = &mut b0[6 * r..6 * r + 6];
        row[ax] = 1.0;
        // Rotation about axis e_k: (e_k × p)_ax.
        for kk in 0..3 {
            let mut e = [0.0; 3];
            e[kk] = 1.0;
            let cross = [
                e[1] * p[2] - e[2] * p[1],
                e[2] * p[0] - e[0] * p[2],
                e[0] * p[1] - e[1] * p[0],
            ];
            row[3 + kk] = cross[ax];
        }
    }
    blocks.push(free.len());
    let s = AmgSettings {
        coarse_size: 50,
        ..Default::default()
    };
    let h = AmgHierarchy::new(sys.matrix().clone(), blocks, b0.clone(), 6, &s).unwrap();
    assert!(h.num_levels() >= 3, "levels {:?}", h.level_sizes());
    eprintln!(
        "levels {:?}, complexity {:.2}",
        h.level_sizes(),
        h.operator_complexity()
    );
    assert_eq!(h.near_null_space(0).unwrap(), b0.as_slice());
    for l in 0..h.num_levels() - 1 {
        let t = h.tentative_prolongator(l).unwrap();
        let fine = h.near_null_space(l).unwrap();
        let coarse = h.near_null_space(l + 1).unwrap();
        let (nf, nc) = (t.nrows(), t.ncols());
        assert_eq!(fine.len(), 6 * nf);
        assert_eq!(coarse.len(), 6 * nc);
        assert!(nc < nf, "level {l} does not coarsen: {nf} → {nc}");
        for j in 0..6 {
            let bc: Vec<f64> = (0..nc).map(|i| coarse[6 * i + j]).collect();
            let bf: Vec<f64> = (0..nf).map(|i| fine[6 * i + j]).collect();
            let tb = t.mul_vec(&bc).unwrap();
            let err: f64 = tb
                .iter()
                .zip(&bf)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>();
            let nrm: f64 = bf.iter().map(|b| b * b).sum::<f64>();
            assert!(
                err.sqrt() <= 1e-12 * nrm.sqrt(),
                "level {l} mode {j}: |T B_c − B| = {:e} of |B|",
                (err / nrm).sqrt()
            );
        }
        // T has orthonormal columns (the Q factors of disjoint aggregates).
        let tt = t.transpose().matmul(t).unwrap();
        for i in 0..nc {
            let (c, v) = tt.row(i);
            for (&j, &x) in c.iter().zip(v) {
                let want = if i == j as usize { 1.0 } else { 0.0 };
                assert!((x - want).abs() < 1e-12, "TᵀT[{i},{j}] = {x}");
            }
        }
    }
}

fn cube_iterations(n: usize) -> (usize, usize) {
    let mesh = box_mesh([0.1, 0.1, 0.1], [n, n, n]);
    let m = Material::new(1.0e6, 0.3, 1000.0).unwrap();
    let k = assemble_stiffness(&mesh, &m).unwrap();
    let mut fixed = FixedDofs::for_mesh(&mesh);
    fixed.fix_plane(2, 0.0, 1e-9).unwrap();
    let mut f = lumped_gravity(&mesh, m.density, [0.0, 0.0, -9.8]);
    // A side push on the top corner too, so that bending and torsion are excited.
    let top = mesh.nodes.len() - 1;
    f[3 * top] += 0.05;
    let sys = IterativeSystem::new(&k, &fixed, &CgSettings::default()).unwrap();
    let (_, info) = sys.solve(&f).unwrap();
    eprintln!(
        "cube {n}³: {} tets, levels {:?}, {} iterations, residual {:e}",
        mesh.tets.len(),
        sys.amg().unwrap().level_sizes(),
        info.iterations,
        info.relative_residual
    );
    (mesh.tets.len(), info.iterations)
}

/// Mesh independence: from a ~4k-tet cube to a ~35k-tet one (8× the elements) the CG
/// iteration count with the multigrid at most doubles (block Jacobi's would about double by
/// itself, with the mesh-size factor, from a count ten times larger).
#[test]
fn amg_iteration_count_is_bounded_under_refinement() {
    let (t1, i1) = cube_iterations(9);
    let (t2, i2) = cube_iterations(18);
    assert!(t1 >= 4000 && t2 >= 32_000, "{t1} {t2}");
    assert!(i2 <= 2 * i1, "iterations {i1} → {i2}");
    // Smoothed aggregation gives 20 → 28 here; without the prolongator smoothing (ω = 0,
    // plain aggregation) it is 25 → 47, which passes the 2× bound but not this one.
    assert!(i2 <= 40, "iterations {i1} → {i2}");
}

/// Too few iterations: an error naming the residual reached, not a result.
#[test]
fn a_solve_that_does_not_converge_is_an_error() {
    let mesh = box_mesh([0.1, 0.1, 0.3], [4, 4, 12]);
    let m = Material::new(1.0e6, 0.3, 1000.0).unwrap();
    let mut fixed = FixedDofs::for_mesh(&mesh);
    fixed.fix_plane(2, 0.0, 1e-9).unwrap();
    let problem = StaticProblem {
        mesh: &mesh,
        material: m,
        fixed,
        loads: vec![],
        gravity: Some([0.0, 0.0, -9.8]),
    };
    let mut s = LinearSolverSettings::with_method(LinearSolver::Cg);
    s.cg.max_iter = 2;
    s.cg.preconditioner = Preconditioner::BlockJacobi;
    match static_solve_with(&problem, &s) {
        Err(FemError::NotConverged {
            iterations,
            relative_residual,
            tolerance,
            ..
        }) => {
            assert_eq!(iterations, 2);
            assert!(relative_residual > tolerance && relative_residual.is_finite());
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
    let msg = static_solve_with(&problem, &s).unwrap_err().to_string();
    assert!(
        msg.contains("relative residual") && msg.contains("2 iterations"),
        "{msg}"
    );
    // The same problem converges with the defaults, and agrees with the direct solve.
    let cg = static_solve_with(
        &problem,
        &LinearSolverSettings::with_method(LinearSolver::Cg),
    )
    .unwrap();
    let direct = static_solve_with(
        &problem,
        &LinearSolverSettings::with_method(LinearSolver::Direct),
    )
    .unwrap();
    assert_eq!(cg.linear_solver.method, SolveMethod::Cg);
    assert!(cg.linear_solver.iterations.is_some_and(|i| i > 0));
    assert!(cg.min_pivot_ratio.is_none());
    assert_eq!(direct.linear_solver.method, SolveMethod::Direct);
    assert!(direct.linear_solver.iterations.is_none() && direct.min_pivot_ratio.is_some());
    let flat = |u: &[[f64; 3]]| u.iter().flatten().copied().collect::<Vec<f64>>();
    let d = rel_diff(&flat(&cg.displacement), &flat(&direct.displacement));
    assert!(d < 1e-8, "static_solve_with: CG vs direct {d:e}");
    assert!((cg.strain_energy - direct.strain_energy).abs() < 1e-9 * direct.strain_energy);
}

/// A breakdown (an indefinite matrix) is an error too.
#[test]
fn a_breakdown_is_an_error() {
    let a = CsrMatrix::new(2, 2, vec![0, 1, 2], vec![0, 1], vec![1.0, -1.0]).unwrap();
    let mut x = vec![0.0; 2];
    let e = pcg(
        &a,
        &[1.0, 1.0],
        &mut x,
        |r, z| z.copy_from_slice(r),
        1e-10,
        10,
    )
    .unwrap_err();
    assert!(
        matches!(&e, FemError::NotConverged { reason, .. } if reason.contains("breakdown")),
        "{e}"
    );
}

/// Bad inputs and constraints are named, as in the direct solver.
#[test]
fn bad_inputs_give_specific_errors() {
    let mesh = box_mesh([0.1, 0.1, 0.1], [3, 3, 3]);
    let k = assemble_stiffness(&mesh, &Material::default()).unwrap();
    let nothing = FixedDofs::for_mesh(&mesh);
    let e = IterativeSystem::new(&k, &nothing, &CgSettings::default()).unwrap_err();
    assert!(e.to_string().contains("nothing is fixed"), "{e}");
    let mut one = FixedDofs::for_mesh(&mesh);
    one.fix_node(0).unwrap();
    let e = IterativeSystem::new(&k, &one, &CgSettings::default()).unwrap_err();
    assert!(e.to_string().contains("rotation about axis"), "{e}");
    let s = CgSettings {
        rel_tol: 0.0,
        ..Default::default()
    };
    let mut fixed = FixedDofs::for_mesh(&mesh);
    fixed.fix_plane(2, 0.0, 1e-9).unwrap();
    assert!(IterativeSystem::new(&k, &fixed, &s).is_err());
    let sys = IterativeSystem::new(&k, &fixed, &CgSettings::default()).unwrap();
    assert!(sys.solve(&[0.0; 3]).is_err());
    let mut f = vec![0.0; 3 * mesh.nodes.len()];
    f[5] = f64::NAN;
    assert!(sys.solve(&f).is_err());
    // A floating second body (every rigid motion of the whole is held, so only the solve can
    // tell): an error, not a result.
    let mut two = box_mesh([0.1, 0.1, 0.1], [3, 3, 3]);
    let off = two.nodes.len();
    let other = box_mesh([0.1, 0.1, 0.1], [3, 3, 3]);
    two.nodes
        .extend(other.nodes.iter().map(|p| [p[0] + 0.5, p[1], p[2] + 0.5]));
    two.tets.extend(
        other
            .tets
            .iter()
            .map(|t| [t[0] + off, t[1] + off, t[2] + off, t[3] + off]),
    );
    let k2 = assemble_stiffness(&two, &Material::default()).unwrap();
    let mut fixed2 = FixedDofs::for_mesh(&two);
    fixed2.fix_plane(2, 0.0, 1e-9).unwrap();
    let g2 = lumped_gravity(&two, 1000.0, [0.0, 0.0, -9.8]);
    let r = IterativeSystem::new(&k2, &fixed2, &CgSettings::default()).and_then(|s| s.solve(&g2));
    let e = r.map(|(_, info)| info).unwrap_err();
    eprintln!("floating body: {e}");
    assert!(
        matches!(e, FemError::Singular { .. } | FemError::NotConverged { .. }),
        "{e}"
    );
    assert_eq!("cg".parse::<LinearSolver>().unwrap(), LinearSolver::Cg);
    assert!("gmres".parse::<LinearSolver>().is_err());
    let auto = LinearSolverSettings::default();
    assert_eq!(
        auto.resolve(auto.auto_cg_min_free_dofs - 1),
        SolveMethod::Direct
    );
    assert_eq!(auto.resolve(auto.auto_cg_min_free_dofs), SolveMethod::Cg);
}

/// Bit-identical solution with 1 and 2 threads (SPEC §10).
#[test]
fn cg_is_deterministic_across_thread_counts() {
    let mesh = box_mesh([0.1, 0.1, 0.2], [12, 12, 24]);
    let m = Material::new(1.0e6, 0.3, 1000.0).unwrap();
    let k = assemble_stiffness(&mesh, &m).unwrap();
    let mut fixed = FixedDofs::for_mesh(&mesh);
    fixed.fix_plane(2, 0.0, 1e-9).unwrap();
    let g = lumped_gravity(&mesh, m.density, [0.0, 0.0, -9.8]);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let sys = IterativeSystem::new(&k, &fixed, &CgSettings::default()).unwrap();
                sys.solve(&g).unwrap()
            })
    };
    let (u1, i1) = run(1);
    let (u2, i2) = run(2);
    assert_eq!(i1, i2);
    assert!(u1.iter().zip(&u2).all(|(a, b)| a.to_bits() == b.to_bits()));
}

/// Plane stress (2 dofs per node, 3 rigid modes): a cantilever plate under its weight.
#[test]
fn cg_matches_direct_in_2d() {
    let (nx, ny) = (60, 12);
    let id = |i: usize, j: usize| i + (nx + 1) * j;
    let mut nodes = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            nodes.push([0.5 * i as f64 / nx as f64, 0.1 * j as f64 / ny as f64]);
        }
    }
    let mut tris = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let mesh = TriMesh { nodes, tris };
    let mut fixed = FixedDofs::for_tri_mesh(&mesh);
    fixed.fix_plane(0, 0.0, 1e-9).unwrap();
    let p = StaticProblem2d {
        mesh: &mesh,
        material: Material::new(1.0e6, 0.3, 1000.0).unwrap(),
        thickness: 0.01,
        fixed,
        loads: vec![],
        gravity: Some([0.0, -9.8]),
    };
    let cg =
        static_solve_2d_with(&p, &LinearSolverSettings::with_method(LinearSolver::Cg)).unwrap();
    let direct =
        static_solve_2d_with(&p, &LinearSolverSettings::with_method(LinearSolver::Direct)).unwrap();
    let flat = |u: &[[f64; 2]]| u.iter().flatten().copied().collect::<Vec<f64>>();
    let d = rel_diff(&flat(&cg.displacement), &flat(&direct.displacement));
    eprintln!("2d: {:?}, diff {d:e}", cg.linear_solver);
    assert!(d < 1e-8, "2D: CG vs direct {d:e}");
}

/// Every dof prescribed: nothing to solve, the prescribed values come back.
#[test]
fn all_dofs_prescribed() {
    let mesh = box_mesh([0.1, 0.1, 0.1], [2, 2, 2]);
    let k = assemble_stiffness(&mesh, &Material::default()).unwrap();
    let mut fixed = FixedDofs::for_mesh(&mesh);
    for i in 0..mesh.nodes.len() {
        for ax in 0..3 {
            fixed.prescribe(i, ax, 1e-3 * (i + ax) as f64).unwrap();
        }
    }
    let sys = IterativeSystem::new(&k, &fixed, &CgSettings::default()).unwrap();
    let (u, info) = sys.solve(&vec![0.0; 3 * mesh.nodes.len()]).unwrap();
    assert_eq!(info.iterations, 0);
    assert_eq!(u[7], 1e-3 * (2 + 1) as f64);
}
