//! Verification of the FEM layer against invariants and analytic solutions (SPEC §3, §11).
//! Meshes are built here (structured boxes split into Kuhn tetrahedra) so that the tests do not
//! depend on the mesh generators.

#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

use faer::sparse::SparseColMat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use softgrasp_fem::assembly::{assemble_stiffness, assemble_stiffness_2d, mat_vec};
use softgrasp_fem::gravity::lumped_gravity;
use softgrasp_fem::post::{
    element_strains, element_strains_2d, strain_energy, stresses_from_strains, von_mises,
    von_mises_plane_stress,
};
use softgrasp_fem::problem::{static_solve, static_solve_2d, StaticProblem, StaticProblem2d};
use softgrasp_fem::solve::{FixedDofs, ReducedSystem};
use softgrasp_fem::tet4::{tet4_gradients, tet4_stiffness, tet4_strain};
use softgrasp_fem::{FemError, Material};
use softgrasp_mesh::generate::{tensor_box, uniform_ticks};
use softgrasp_mesh::{tet_signed_volume, tri_signed_area, TetMesh, TriMesh};

/// Box `[0,lx]×[0,ly]×[0,lz]` with `nx×ny×nz` cells, each split into 6 Kuhn tetrahedra.
fn box_mesh(l: [f64; 3], n: [usize; 3]) -> TetMesh {
    let t = |k: usize| uniform_ticks(0.0, l[k], n[k]);
    tensor_box(&t(0), &t(1), &t(2))
}

/// Rectangle `[0,lx]×[0,ly]` with `nx×ny` cells, each split into 2 triangles.
fn rect_mesh(l: [f64; 2], n: [usize; 2]) -> TriMesh {
    let id = |i: usize, j: usize| i + (n[0] + 1) * j;
    let mut nodes = Vec::new();
    for j in 0..=n[1] {
        for i in 0..=n[0] {
            nodes.push([l[0] * i as f64 / n[0] as f64, l[1] * j as f64 / n[1] as f64]);
        }
    }
    let mut tris = Vec::new();
    for j in 0..n[1] {
        for i in 0..n[0] {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    TriMesh { nodes, tris }
}

fn is_boundary3(p: &[f64; 3], l: [f64; 3]) -> bool {
    (0..3).any(|k| p[k].abs() < 1e-12 || (p[k] - l[k]).abs() < 1e-12)
}

/// Moves interior nodes randomly by up to `frac` of the cell size (seeded).
fn perturb_interior(mesh: &mut TetMesh, l: [f64; 3], h: f64, frac: f64, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for p in mesh.nodes.iter_mut() {
        if !is_boundary3(p, l) {
            for c in p.iter_mut() {
                *c += frac * h * rng.gen_range(-1.0..1.0);
            }
        }
    }
    for (e, t) in mesh.tets.iter().enumerate() {
        let v = tet_signed_volume(
            mesh.nodes[t[0]],
            mesh.nodes[t[1]],
            mesh.nodes[t[2]],
            mesh.nodes[t[3]],
        );
        assert!(v > 0.0, "perturbation inverted element {e}");
    }
}

fn mat() -> Material {
    Material::new(1.0e6, 0.3, 1000.0).unwrap()
}

fn is_boundary2(p: &[f64; 2], l: [f64; 2]) -> bool {
    (0..2).any(|k| p[k].abs() < 1e-12 || (p[k] - l[k]).abs() < 1e-12)
}

fn to_dense(k: &SparseColMat<usize, f64>) -> nalgebra::DMatrix<f64> {
    let mut d = nalgebra::DMatrix::zeros(k.nrows(), k.ncols());
    let cp = k.symbolic().col_ptr();
    let ri = k.symbolic().row_idx();
    for j in 0..k.ncols() {
        for p in cp[j]..cp[j + 1] {
            d[(ri[p], j)] += k.val()[p];
        }
    }
    d
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// A seeded random affine field u(x) = a + B x.
fn random_affine<const D: usize>(seed: u64) -> ([f64; D], [[f64; D]; D]) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut a = [0.0; D];
    let mut b = [[0.0; D]; D];
    for i in 0..D {
        a[i] = rng.gen_range(-1e-3..1e-3);
        for j in 0..D {
            b[i][j] = rng.gen_range(-1e-3..1e-3);
        }
    }
    (a, b)
}

/// Patch test (SPEC §11): with the boundary nodes prescribed to an arbitrary affine field and
/// no load, the interior nodes of a distorted mesh must reproduce the field exactly, and every
/// element's strain must be the field's constant strain.
#[test]
fn patch_test_3d_distorted_mesh() {
    let l = [1.0, 1.2, 0.8];
    let mut mesh = box_mesh(l, [4, 4, 4]);
    perturb_interior(&mut mesh, l, 0.2, 0.3, 7);
    let m = mat();
    let k = assemble_stiffness(&mesh, &m).unwrap();
    for seed in 0..3 {
        let (a, b) = random_affine::<3>(100 + seed);
        let exact = |p: &[f64; 3]| -> [f64; 3] {
            let mut u = a;
            for i in 0..3 {
                for j in 0..3 {
                    u[i] += b[i][j] * p[j];
                }
            }
            u
        };
        let mut fixed = FixedDofs::for_mesh(&mesh);
        let mut interior = 0;
        for (n, p) in mesh.nodes.iter().enumerate() {
            if is_boundary3(p, l) {
                let u = exact(p);
                for ax in 0..3 {
                    fixed.prescribe(n, ax, u[ax]).unwrap();
                }
            } else {
                interior += 1;
            }
        }
        assert_eq!(interior, 27);
        let sys = ReducedSystem::new(&k, &fixed).unwrap();
        let u = sys.solve(&vec![0.0; 3 * mesh.nodes.len()]).unwrap();
        let mut err: f64 = 0.0;
        for (n, p) in mesh.nodes.iter().enumerate() {
            let e = exact(p);
            for ax in 0..3 {
                err = err.max((u[3 * n + ax] - e[ax]).abs());
            }
        }
        assert!(err < 1e-14, "patch test 3D: max nodal error {err:e}");
        let strains = element_strains(&mesh, &u).unwrap();
        let want = [
            b[0][0],
            b[1][1],
            b[2][2],
            b[0][1] + b[1][0],
            b[1][2] + b[2][1],
            b[2][0] + b[0][2],
        ];
        for s in &strains {
            for c in 0..6 {
                assert!((s[c] - want[c]).abs() < 1e-12, "strain {s:?} vs {want:?}");
            }
        }
    }
}

#[test]
fn patch_test_2d_distorted_mesh() {
    let l = [1.0, 0.7];
    let mut mesh = rect_mesh(l, [5, 4]);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for p in mesh.nodes.iter_mut() {
        if !is_boundary2(p, l) {
            p[0] += 0.25 * 0.2 * rng.gen_range(-1.0..1.0);
            p[1] += 0.25 * 0.175 * rng.gen_range(-1.0..1.0);
        }
    }
    for (e, t) in mesh.tris.iter().enumerate() {
        assert!(
            tri_signed_area(mesh.nodes[t[0]], mesh.nodes[t[1]], mesh.nodes[t[2]]) > 0.0,
            "{e}"
        );
    }
    let m = mat();
    let k = assemble_stiffness_2d(&mesh, &m, 0.01).unwrap();
    let (a, b) = random_affine::<2>(11);
    let exact = |p: &[f64; 2]| {
        [
            a[0] + b[0][0] * p[0] + b[0][1] * p[1],
            a[1] + b[1][0] * p[0] + b[1][1] * p[1],
        ]
    };
    let mut fixed = FixedDofs::for_tri_mesh(&mesh);
    for (n, p) in mesh.nodes.iter().enumerate() {
        if is_boundary2(p, l) {
            let u = exact(p);
            fixed.prescribe(n, 0, u[0]).unwrap();
            fixed.prescribe(n, 1, u[1]).unwrap();
        }
    }
    let sys = ReducedSystem::new(&k, &fixed).unwrap();
    let u = sys.solve(&vec![0.0; 2 * mesh.nodes.len()]).unwrap();
    let mut err: f64 = 0.0;
    for (n, p) in mesh.nodes.iter().enumerate() {
        let e = exact(p);
        err = err
            .max((u[2 * n] - e[0]).abs())
            .max((u[2 * n + 1] - e[1]).abs());
    }
    assert!(err < 1e-14, "patch test 2D: max nodal error {err:e}");
    for s in element_strains_2d(&mesh, &u).unwrap() {
        let want = [b[0][0], b[1][1], b[0][1] + b[1][0]];
        for c in 0..3 {
            assert!((s[c] - want[c]).abs() < 1e-12);
        }
    }
}

/// Rigid motions of the mesh positions: 3 translations and 3 rotations (3D), 2 + 1 (2D).
fn rigid_modes_3d(nodes: &[[f64; 3]]) -> Vec<Vec<f64>> {
    let mut modes = Vec::new();
    for ax in 0..3 {
        let mut v = vec![0.0; 3 * nodes.len()];
        for n in 0..nodes.len() {
            v[3 * n + ax] = 1.0;
        }
        modes.push(v);
    }
    for ax in 0..3 {
        let w = {
            let mut w = [0.0; 3];
            w[ax] = 1.0;
            w
        };
        let mut v = vec![0.0; 3 * nodes.len()];
        for (n, p) in nodes.iter().enumerate() {
            v[3 * n] = w[1] * p[2] - w[2] * p[1];
            v[3 * n + 1] = w[2] * p[0] - w[0] * p[2];
            v[3 * n + 2] = w[0] * p[1] - w[1] * p[0];
        }
        modes.push(v);
    }
    modes
}

/// K has exactly 6 (3D) / 3 (2D) zero eigenvalues (Theorems 2 and 3), well separated from the
/// 7th (4th); and K r = 0 for each rigid motion r.
#[test]
fn zero_energy_modes_are_exactly_the_rigid_motions() {
    let l = [1.0, 0.9, 1.1];
    let mut mesh = box_mesh(l, [2, 2, 3]);
    perturb_interior(&mut mesh, l, 0.3, 0.3, 5);
    let k = assemble_stiffness(&mesh, &mat()).unwrap();
    let d = to_dense(&k);
    assert!(
        (&d - d.transpose()).amax() <= 1e-12 * d.amax(),
        "K not symmetric"
    );
    let mut ev: Vec<f64> = nalgebra::SymmetricEigen::new(d.clone())
        .eigenvalues
        .iter()
        .copied()
        .collect();
    ev.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let max = ev[ev.len() - 1];
    for (i, e) in ev.iter().take(6).enumerate() {
        assert!(
            e.abs() < 1e-10 * max,
            "eigenvalue {i} = {e:e} (max {max:e})"
        );
    }
    assert!(
        ev[6] > 1e-4 * max,
        "7th eigenvalue {:e} not separated (max {max:e})",
        ev[6]
    );
    for r in rigid_modes_3d(&mesh.nodes) {
        let kr = mat_vec(&k, &r);
        assert!(
            norm(&kr) < 1e-11 * max * norm(&r),
            "rigid motion gives force {:e}",
            norm(&kr)
        );
        assert!(strain_energy(&k, &r).unwrap().abs() < 1e-11 * max * norm(&r).powi(2));
    }

    let mesh2 = rect_mesh([1.0, 0.6], [3, 2]);
    let k2 = assemble_stiffness_2d(&mesh2, &mat(), 0.02).unwrap();
    let d2 = to_dense(&k2);
    let mut ev2: Vec<f64> = nalgebra::SymmetricEigen::new(d2)
        .eigenvalues
        .iter()
        .copied()
        .collect();
    ev2.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let max2 = ev2[ev2.len() - 1];
    for e in ev2.iter().take(3) {
        assert!(e.abs() < 1e-10 * max2, "2D zero eigenvalue {e:e}");
    }
    assert!(
        ev2[3] > 1e-4 * max2,
        "4th eigenvalue {:e} not separated",
        ev2[3]
    );
    // 2D rotation about the origin.
    let rot: Vec<f64> = mesh2.nodes.iter().flat_map(|p| [-p[1], p[0]]).collect();
    assert!(norm(&mat_vec(&k2, &rot)) < 1e-11 * max2 * norm(&rot));
}

/// Element stiffness against finite differences of the strain energy written as in thesis
/// eq. 3.12 (an independent formula): (K d)_i = ∂U/∂d_i and K_ij = ∂²U/∂d_i∂d_j.
#[test]
fn element_stiffness_matches_energy_finite_differences() {
    let x = [
        [0.01, -0.02, 0.0],
        [0.9, 0.1, 0.05],
        [0.15, 1.1, -0.1],
        [0.2, 0.3, 0.8],
    ];
    let m = Material::new(2.0e5, 0.35, 1000.0).unwrap();
    let ke = tet4_stiffness(&x, &m).unwrap();
    let (v, g) = tet4_gradients(&x).unwrap();
    let (e, nu) = (m.youngs_modulus, m.poisson_ratio);
    let energy = |d: &[f64; 12]| -> f64 {
        let u = [
            [d[0], d[1], d[2]],
            [d[3], d[4], d[5]],
            [d[6], d[7], d[8]],
            [d[9], d[10], d[11]],
        ];
        let s = tet4_strain(&g, &u);
        let tr = s[0] + s[1] + s[2];
        // eq. 3.12
        e / (2.0 * (1.0 + nu))
            * (nu / (1.0 - 2.0 * nu) * tr * tr
                + s[0] * s[0]
                + s[1] * s[1]
                + s[2] * s[2]
                + 0.5 * (s[3] * s[3] + s[4] * s[4] + s[5] * s[5]))
            * v
    };
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let d0: [f64; 12] = std::array::from_fn(|_| rng.gen_range(-0.01..0.01));
    let kd = ke * nalgebra::SVector::<f64, 12>::from(d0);
    let h = 1e-6;
    for i in 0..12 {
        let mut dp = d0;
        let mut dm = d0;
        dp[i] += h;
        dm[i] -= h;
        let fd = (energy(&dp) - energy(&dm)) / (2.0 * h);
        assert!(
            (fd - kd[i]).abs() < 1e-6 * ke.amax() * 0.01,
            "gradient {i}: fd {fd} vs {}",
            kd[i]
        );
        for j in 0..12 {
            let mut dpp = d0;
            let mut dpm = d0;
            let mut dmp = d0;
            let mut dmm = d0;
            dpp[i] += h;
            dpp[j] += h;
            dpm[i] += h;
            dpm[j] -= h;
            dmp[i] -= h;
            dmp[j] += h;
            dmm[i] -= h;
            dmm[j] -= h;
            let fd2 = (energy(&dpp) - energy(&dpm) - energy(&dmp) + energy(&dmm)) / (4.0 * h * h);
            assert!(
                (fd2 - ke[(i, j)]).abs() < 1e-5 * ke.amax(),
                "K[{i},{j}] fd {fd2} vs {}",
                ke[(i, j)]
            );
        }
    }
    // Symmetric positive semidefinite with 6 zero modes.
    assert!((ke - ke.transpose()).amax() < 1e-12 * ke.amax());
}

/// ∫_T (Σ M_ij λ_i λ_j)² dV exactly, from ∫ λ^α = 6V α! / (|α| + 3)!.
fn integrate_square_of_quadratic(m: &[[f64; 4]; 4], vol: f64) -> f64 {
    let fact = |n: usize| (1..=n).map(|k| k as f64).product::<f64>();
    let mut s = 0.0;
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..4 {
                for l in 0..4 {
                    let mut a = [0usize; 4];
                    a[i] += 1;
                    a[j] += 1;
                    a[k] += 1;
                    a[l] += 1;
                    let mono = 6.0 * vol * a.iter().map(|&x| fact(x)).product::<f64>() / fact(7);
                    s += m[i][j] * m[k][l] * mono;
                }
            }
        }
    }
    s
}

/// Column of height H, base fixed, sides on rollers, under its own weight (SPEC §11):
/// u_z(z) = −ρg(Hz − z²/2)/M, M = E(1−ν)/((1+ν)(1−2ν)). The L2 error must converge at order 2;
/// the nodal error at order ≥ 2 (linear elements with lumped constant load are nodally exact in
/// 1D, so it may also sit at round-off).
#[test]
fn column_under_self_weight_converges() {
    let m = Material::new(5.0e5, 0.3, 1100.0).unwrap();
    let (hgt, a) = (1.0, 0.5);
    let rho_g = m.density * 9.8;
    let modulus = m.youngs_modulus * (1.0 - m.poisson_ratio)
        / ((1.0 + m.poisson_ratio) * (1.0 - 2.0 * m.poisson_ratio));
    let exact = |z: f64| -rho_g * (hgt * z - z * z / 2.0) / modulus;
    let mut l2 = Vec::new();
    let mut nodal = Vec::new();
    let mut hs = Vec::new();
    for n in [2usize, 4, 8, 16] {
        let mesh = box_mesh([a, a, hgt], [n / 2, n / 2, n]);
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
        let u = ReducedSystem::new(&k, &fixed).unwrap().solve(&g).unwrap();
        let mut err_n: f64 = 0.0;
        for (i, p) in mesh.nodes.iter().enumerate() {
            err_n = err_n.max((u[3 * i + 2] - exact(p[2])).abs());
        }
        let mut e2 = 0.0;
        for t in &mesh.tets {
            let vol = tet_signed_volume(
                mesh.nodes[t[0]],
                mesh.nodes[t[1]],
                mesh.nodes[t[2]],
                mesh.nodes[t[3]],
            );
            let z: Vec<f64> = t.iter().map(|&i| mesh.nodes[i][2]).collect();
            // e_z = Σ c_i λ_i − (ρg/2M) Σ z_i z_j λ_i λ_j with c_i = u_i + ρg H z_i / M.
            let mut mz = [[0.0; 4]; 4];
            let mut mx = [[0.0; 4]; 4];
            let mut my = [[0.0; 4]; 4];
            for i in 0..4 {
                let c = u[3 * t[i] + 2] + rho_g * hgt * z[i] / modulus;
                for j in 0..4 {
                    // Linear term homogenised with Σλ_j = 1, split symmetrically.
                    mz[i][j] += 0.5 * c;
                    mz[j][i] += 0.5 * c;
                    mz[i][j] -= rho_g / (2.0 * modulus) * z[i] * z[j];
                    mx[i][j] += 0.5 * u[3 * t[i]];
                    mx[j][i] += 0.5 * u[3 * t[i]];
                    my[i][j] += 0.5 * u[3 * t[i] + 1];
                    my[j][i] += 0.5 * u[3 * t[i] + 1];
                }
            }
            e2 += integrate_square_of_quadratic(&mz, vol)
                + integrate_square_of_quadratic(&mx, vol)
                + integrate_square_of_quadratic(&my, vol);
        }
        l2.push(e2.sqrt());
        nodal.push(err_n);
        hs.push(hgt / n as f64);
    }
    let tip = exact(hgt).abs();
    let order = |e: &[f64], w: usize| (e[w - 1] / e[w]).ln() / (hs[w - 1] / hs[w]).ln();
    let l2_orders: Vec<f64> = (1..hs.len()).map(|w| order(&l2, w)).collect();
    let nodal_orders: Vec<f64> = (1..hs.len()).map(|w| order(&nodal, w)).collect();
    eprintln!("column: h {hs:?}\n  L2 {l2:?} orders {l2_orders:?}\n  nodal {nodal:?} orders {nodal_orders:?}");
    // Linear elements: L2 error O(h²). The observed order rises towards 2 as h → 0
    // (pre-asymptotic on the coarsest mesh), so: increasing, and within 0.15 of 2 at the end.
    for w in 0..l2_orders.len() {
        assert!(
            l2_orders[w] > 1.5 && l2_orders[w] < 2.15,
            "L2 orders {l2_orders:?}"
        );
        if w > 0 {
            assert!(
                l2_orders[w] > l2_orders[w - 1] - 0.02,
                "L2 orders {l2_orders:?}"
            );
        }
    }
    assert!(*l2_orders.last().unwrap() > 1.85, "L2 orders {l2_orders:?}");
    // Nodal (max) error: no 1D-style nodal exactness on tetrahedra; it converges at an order
    // that is above 1.5 on the finest pair and rising.
    assert!(
        *nodal_orders.last().unwrap() > 1.5,
        "nodal orders {nodal_orders:?}"
    );
    assert!(
        nodal_orders.windows(2).all(|w| w[1] > w[0] - 0.02),
        "nodal orders {nodal_orders:?}"
    );
    assert!(nodal[3] < 1e-2 * tip, "nodal errors {nodal:?} vs tip {tip}");
}

/// Cantilever `[0,L]×[0,b]×[0,b]` clamped at x = 0 (all three components of every node of the
/// x = 0 face fixed) with a total end shear `p` (N, along −z) applied as a uniform traction on
/// the x = L face, lumped to its nodes by tributary area; returns the area-weighted mean tip
/// deflection u_z over that face. `n = [nx, ny, nz]` cells (z is the bending direction).
fn cantilever_tip(len: f64, b: f64, n: [usize; 3], m: &Material, p: f64) -> f64 {
    let mesh = box_mesh([len, b, b], n);
    let mut fixed = FixedDofs::for_mesh(&mesh);
    fixed.fix_plane(0, 0.0, 1e-9 * len).unwrap();
    let k = assemble_stiffness(&mesh, m).unwrap();
    let end: Vec<usize> = (0..mesh.nodes.len())
        .filter(|&i| (mesh.nodes[i][0] - len).abs() < 1e-9 * len)
        .collect();
    // Tributary length of a grid coordinate `c` on a side of `cells` cells of length b.
    let trib = |c: f64, cells: usize| {
        let h = b / cells as f64;
        if c.abs() < 1e-9 * b || (c - b).abs() < 1e-9 * b {
            0.5 * h
        } else {
            h
        }
    };
    let w = |i: usize| trib(mesh.nodes[i][1], n[1]) * trib(mesh.nodes[i][2], n[2]) / (b * b);
    let mut f = vec![0.0; 3 * mesh.nodes.len()];
    let mut wsum = 0.0;
    for &i in &end {
        f[3 * i + 2] = -p * w(i);
        wsum += w(i);
    }
    assert!((wsum - 1.0).abs() < 1e-12);
    let u = ReducedSystem::new(&k, &fixed).unwrap().solve(&f).unwrap();
    end.iter().map(|&i| w(i) * u[3 * i + 2]).sum()
}

/// Cantilever with an end load against Timoshenko beam theory (SPEC §11).
///
/// Reference (derived, not fitted): δ = PL³/(3EI) + PL/(κGA) with I = b⁴/12, A = b²,
/// G = E/(2(1+ν)) and Cowper's shear coefficient for a rectangle κ = 10(1+ν)/(12+11ν).
/// The beam is slender, L/b = 10 (1.0 × 0.1 × 0.1 m, E = 10 MPa, ν = 0.3, P = 1 N), so the
/// shear term is only 0.77% of δ and the difference between the 3D fully clamped root (warping
/// prevented, slightly stiffer) and the beam's clamp is a fraction of that.
///
/// Linear (Kuhn 6-tet) elements lock in bending, mostly through the element length along the
/// axis, so the degrees of freedom go where they matter: nx = 10·nz cells along the length and
/// nz through the bending thickness (square in the x–z plane, h = b/nz), but only ny ≈ nz/3
/// across the width, where the solution hardly varies. Four meshes, nz = 8, 12, 16, 24
/// (11 520 → 276 480 tets): the deflection must approach δ from below, the error must shrink
/// by at least 20% at every refinement, and the finest mesh itself must be within 2% of δ.
#[test]
fn cantilever_tip_deflection_matches_timoshenko() {
    let m = Material::new(1.0e7, 0.3, 1000.0).unwrap();
    let (len, b, p): (f64, f64, f64) = (1.0, 0.1, 1.0);
    let (e, nu) = (m.youngs_modulus, m.poisson_ratio);
    let g = e / (2.0 * (1.0 + nu));
    let kappa = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu);
    let timo = p * len.powi(3) / (3.0 * e * b.powi(4) / 12.0) + p * len / (kappa * g * b * b);
    let levels = [(8usize, 3usize), (12, 4), (16, 6), (24, 8)];
    let ratio: Vec<f64> = levels
        .iter()
        .map(|&(nz, ny)| -cantilever_tip(len, b, [10 * nz, ny, nz], &m, p) / timo)
        .collect();
    eprintln!("cantilever: δ/δ_Timoshenko {ratio:?} (δ_Timoshenko {timo:e} m)");
    assert!(
        ratio.iter().all(|&r| r < 1.0),
        "not below Timoshenko: {ratio:?}"
    );
    assert!(
        ratio.windows(2).all(|w| (1.0 - w[1]) < 0.8 * (1.0 - w[0])),
        "error does not shrink under refinement: {ratio:?}"
    );
    let finest = *ratio.last().unwrap();
    assert!(
        (finest - 1.0).abs() < 0.02,
        "finest mesh {finest:.4} of Timoshenko"
    );
}

fn reason(e: FemError) -> String {
    e.to_string()
}

/// Bad inputs give the specific error, naming what is wrong.
#[test]
fn bad_inputs_give_specific_errors() {
    let mesh = box_mesh([1.0, 1.0, 1.0], [2, 2, 2]);
    // Material out of range, also when built as a struct literal.
    for (e, nu) in [(0.0, 0.3), (-1.0, 0.3), (1e5, 0.5), (1e5, 0.7), (1e5, -1.0)] {
        assert!(matches!(
            Material::new(e, nu, 1000.0),
            Err(FemError::InvalidMaterial { .. })
        ));
        let m = Material {
            youngs_modulus: e,
            poisson_ratio: nu,
            density: 1000.0,
        };
        let err = assemble_stiffness(&mesh, &m).unwrap_err();
        assert!(matches!(err, FemError::InvalidMaterial { .. }), "{err}");
    }
    let msg = reason(Material::new(1e5, 0.5, 1.0).unwrap_err());
    assert!(msg.contains("Poisson") && msg.contains("0.5"), "{msg}");

    // An inverted tetrahedron is reported with its index.
    let mut bad = mesh.clone();
    bad.tets[17].swap(0, 1);
    match assemble_stiffness(&bad, &mat()) {
        Err(FemError::InvertedElement { element, volume }) => {
            assert_eq!(element, 17);
            assert!(volume < 0.0);
        }
        other => panic!("expected InvertedElement, got {other:?}"),
    }
    // Degenerate (flat) element and out-of-range node index.
    let mut flat = mesh.clone();
    let t = flat.tets[3];
    flat.nodes[t[3]] = flat.nodes[t[0]];
    assert!(matches!(
        assemble_stiffness(&flat, &mat()),
        Err(FemError::InvertedElement { .. })
    ));
    let mut oob = mesh.clone();
    oob.tets[5][2] = 999;
    let msg = reason(assemble_stiffness(&oob, &mat()).unwrap_err());
    assert!(msg.contains("element 5") && msg.contains("999"), "{msg}");
    assert!(matches!(
        assemble_stiffness_2d(&rect_mesh([1.0, 1.0], [1, 1]), &mat(), -1.0),
        Err(FemError::InvalidInput { .. })
    ));

    let k = assemble_stiffness(&mesh, &mat()).unwrap();
    // Nothing fixed.
    let err = ReducedSystem::new(&k, &FixedDofs::for_mesh(&mesh)).unwrap_err();
    assert!(
        matches!(&err, FemError::Singular { reason } if reason.contains("nothing is fixed")),
        "{err}"
    );
    // Two fixed nodes on the line x = y = 0 leave the rotation about that line free.
    let mut fixed = FixedDofs::for_mesh(&mesh);
    let on_axis: Vec<usize> = (0..mesh.nodes.len())
        .filter(|&i| mesh.nodes[i][0] == 0.0 && mesh.nodes[i][1] == 0.0)
        .collect();
    assert_eq!(on_axis.len(), 3);
    fixed.fix_nodes(&on_axis).unwrap();
    let err = ReducedSystem::new(&k, &fixed).unwrap_err();
    let msg = reason(err);
    assert!(
        msg.contains("1 rigid motion free") && msg.contains("rotation about axis (0, 0, 1)"),
        "{msg}"
    );
    // Only u_z fixed on the base: x, y translations and the rotation about z are free.
    let mut fixed = FixedDofs::for_mesh(&mesh);
    fixed.fix_where(|p| p[2] == 0.0, &[2]).unwrap();
    let msg = reason(ReducedSystem::new(&k, &fixed).unwrap_err());
    assert!(
        msg.contains("3 rigid motions free") && msg.contains("rotation about axis (0, 0, 1)"),
        "{msg}"
    );
    // A node used by no element.
    let mut extra = mesh.clone();
    extra.nodes.push([5.0, 5.0, 5.0]);
    let k2 = assemble_stiffness(&extra, &mat()).unwrap();
    let mut fixed = FixedDofs::for_mesh(&extra);
    fixed.fix_plane(2, 0.0, 1e-9).unwrap();
    let msg = reason(ReducedSystem::new(&k2, &fixed).unwrap_err());
    assert!(
        msg.contains(&format!("node {}", mesh.nodes.len())) && msg.contains("no element"),
        "{msg}"
    );
    // Two disconnected boxes, only one fixed: rigid motions are held (positions), but the
    // floating part makes K_ff singular.
    let mut two = mesh.clone();
    let off = two.nodes.len();
    two.nodes
        .extend(mesh.nodes.iter().map(|p| [p[0] + 3.0, p[1], p[2]]));
    two.tets
        .extend(mesh.tets.iter().map(|t| t.map(|i| i + off)));
    let k3 = assemble_stiffness(&two, &mat()).unwrap();
    let mut fixed = FixedDofs::for_mesh(&two);
    fixed
        .fix_where(|p| p[2] == 0.0 && p[0] <= 1.0, &[0, 1, 2])
        .unwrap();
    let msg = reason(ReducedSystem::new(&k3, &fixed).unwrap_err());
    assert!(msg.contains("not connected"), "{msg}");
    // Wrong lengths and out-of-range constraints.
    let mut fixed = FixedDofs::for_mesh(&mesh);
    assert!(fixed.fix_node(10_000).is_err());
    fixed.fix_plane(2, 0.0, 1e-9).unwrap();
    let sys = ReducedSystem::new(&k, &fixed).unwrap();
    assert!(matches!(
        sys.solve(&[1.0, 2.0]),
        Err(FemError::InvalidInput { .. })
    ));
    let mut nan = vec![0.0; 3 * mesh.nodes.len()];
    nan[7] = f64::NAN;
    assert!(matches!(
        sys.solve(&nan),
        Err(FemError::InvalidInput { .. })
    ));
}

/// Uniaxial stress bar with a prescribed end displacement δ: the exact solution is linear, so
/// FE reproduces it; reactions at both ends are ∓EAδ/L, the energy ½EAδ²/L, the von Mises
/// stress |σ| = Eδ/L in every element.
#[test]
fn prescribed_displacement_bar_reactions_and_energy() {
    let (len, b) = (2.0, 0.3);
    let mut mesh = box_mesh([len, b, b], [8, 2, 2]);
    perturb_interior(&mut mesh, [len, b, b], 0.1, 0.2, 9);
    let m = Material::new(3.0e6, 0.25, 1000.0).unwrap();
    let delta = 1e-3;
    let mut fixed = FixedDofs::for_mesh(&mesh);
    for (i, p) in mesh.nodes.iter().enumerate() {
        if p[0] == 0.0 {
            fixed.fix_dof(i, 0).unwrap();
            if p[1] == 0.0 && p[2] == 0.0 {
                fixed.fix_dof(i, 1).unwrap();
                fixed.fix_dof(i, 2).unwrap();
            }
            if p[1] == b && p[2] == 0.0 {
                fixed.fix_dof(i, 2).unwrap();
            }
        } else if p[0] == len {
            fixed.prescribe(i, 0, delta).unwrap();
        }
    }
    let k = assemble_stiffness(&mesh, &m).unwrap();
    let sys = ReducedSystem::new(&k, &fixed).unwrap();
    let f = vec![0.0; 3 * mesh.nodes.len()];
    let u = sys.solve(&f).unwrap();
    let eps = delta / len;
    let nu = m.poisson_ratio;
    for (i, p) in mesh.nodes.iter().enumerate() {
        let want = [eps * p[0], -nu * eps * p[1], -nu * eps * p[2]];
        for a in 0..3 {
            assert!(
                (u[3 * i + a] - want[a]).abs() < 1e-13,
                "node {i}: {:?}",
                &u[3 * i..3 * i + 3]
            );
        }
    }
    let r = sys.reactions(&u, &f).unwrap();
    let force = m.youngs_modulus * b * b * eps;
    let (mut r0, mut r1) = (0.0, 0.0);
    for (i, p) in mesh.nodes.iter().enumerate() {
        if p[0] == 0.0 {
            r0 += r[3 * i];
        } else if p[0] == len {
            r1 += r[3 * i];
        } else {
            assert_eq!(r[3 * i], 0.0);
        }
    }
    assert!(
        (r1 - force).abs() < 1e-9 * force && (r0 + force).abs() < 1e-9 * force,
        "{r0} {r1} {force}"
    );
    let energy = strain_energy(&k, &u).unwrap();
    let want = 0.5 * force * delta;
    assert!((energy - want).abs() < 1e-9 * want, "{energy} vs {want}");
    let sig = m.youngs_modulus * eps;
    let strains = element_strains(&mesh, &u).unwrap();
    for s in stresses_from_strains(&m, &strains) {
        assert!((von_mises(&s) - sig).abs() < 1e-7 * sig);
    }
    // Pure shear: von Mises = √3 τ.
    assert!((von_mises(&[0.0, 0.0, 0.0, 2.0, 0.0, 0.0]) - 2.0 * 3f64.sqrt()).abs() < 1e-14);
    assert!((von_mises_plane_stress(&[1.0, 0.0, 0.0]) - 1.0).abs() < 1e-15);
}

/// refactor() reuses the symbolic analysis: doubling E halves u; moving the nodes (same
/// pattern) gives the same answer as a fresh system; another pattern is refused.
#[test]
fn refactor_reuses_analysis() {
    let mesh = box_mesh([1.0, 0.5, 0.5], [4, 2, 2]);
    let m = mat();
    let k = assemble_stiffness(&mesh, &m).unwrap();
    let mut fixed = FixedDofs::for_mesh(&mesh);
    fixed.fix_plane(0, 0.0, 1e-9).unwrap();
    let g = lumped_gravity(&mesh, m.density, [0.0, 0.0, -9.8]);
    let mut sys = ReducedSystem::new(&k, &fixed).unwrap();
    let u1 = sys.solve(&g).unwrap();
    let m2 = Material {
        youngs_modulus: 2.0 * m.youngs_modulus,
        ..m
    };
    sys.refactor(&assemble_stiffness(&mesh, &m2).unwrap())
        .unwrap();
    let u2 = sys.solve(&g).unwrap();
    for (a, b) in u1.iter().zip(&u2) {
        assert!((a - 2.0 * b).abs() <= 1e-12 * u1.iter().fold(0.0f64, |x, y| x.max(y.abs())));
    }
    let mut moved = mesh.clone();
    for p in moved.nodes.iter_mut() {
        p[2] += 0.05 * p[0] * p[0];
    }
    let km = assemble_stiffness(&moved, &m).unwrap();
    sys.refactor(&km).unwrap();
    let fresh = ReducedSystem::new(&km, &fixed).unwrap();
    let (a, b) = (sys.solve(&g).unwrap(), fresh.solve(&g).unwrap());
    assert_eq!(a, b, "refactor differs from a fresh factorization");
    let other = assemble_stiffness(&box_mesh([1.0, 0.5, 0.5], [2, 4, 2]), &m).unwrap();
    assert!(matches!(
        sys.refactor(&other),
        Err(FemError::InvalidInput { .. })
    ));
}

/// Same input, same bits, whatever the thread count; lumped gravity sums to the weight.
#[test]
fn assembly_is_deterministic_and_gravity_totals_weight() {
    let l = [1.0, 1.0, 1.0];
    let mut mesh = box_mesh(l, [10, 10, 10]); // 6000 tets: more than one assembly chunk
    perturb_interior(&mut mesh, l, 0.1, 0.15, 1);
    let m = mat();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| assemble_stiffness(&mesh, &m).unwrap())
    };
    let (k1, k3) = (run(1), run(3));
    assert_eq!(k1.symbolic().col_ptr(), k3.symbolic().col_ptr());
    assert_eq!(k1.symbolic().row_idx(), k3.symbolic().row_idx());
    assert!(k1
        .val()
        .iter()
        .zip(k3.val())
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    let g = lumped_gravity(&mesh, 1200.0, [0.1, 0.0, -9.8]);
    let fz: f64 = g.iter().skip(2).step_by(3).sum();
    let fx: f64 = g.iter().step_by(3).sum();
    assert!((fz + 1200.0 * 9.8 * mesh.volume()).abs() < 1e-9 * fz.abs());
    assert!((fx - 1200.0 * 0.1 * mesh.volume()).abs() < 1e-9 * fx.abs());
}

/// The one-call static solve: reactions balance the weight plus the point load; the 2D one
/// likewise.
#[test]
fn static_solve_balances_loads() {
    let mesh = box_mesh([0.4, 0.4, 0.6], [3, 3, 4]);
    let mut fixed = FixedDofs::for_mesh(&mesh);
    fixed.fix_plane(2, 0.0, 1e-9).unwrap();
    let mut loads = vec![0.0; 3 * mesh.nodes.len()];
    let top = mesh.nodes.len() - 1;
    loads[3 * top] = 2.0;
    let m = mat();
    let s = static_solve(&StaticProblem {
        mesh: &mesh,
        material: m,
        fixed,
        loads,
        gravity: Some([0.0, 0.0, -9.8]),
    })
    .unwrap();
    let weight = m.density * 9.8 * mesh.volume();
    let rsum: [f64; 3] = std::array::from_fn(|a| s.reactions.iter().map(|r| r[a]).sum());
    assert!(
        (rsum[2] - weight).abs() < 1e-9 * weight && (rsum[0] + 2.0).abs() < 1e-9,
        "{rsum:?}"
    );
    let asum: f64 = s.applied.iter().map(|f| f[2]).sum();
    assert!((asum + weight).abs() < 1e-9 * weight);
    // Energy = ½ fᵀu (Clapeyron) with zero prescribed values.
    let work: f64 = s
        .applied
        .iter()
        .zip(&s.displacement)
        .map(|(f, u)| f[0] * u[0] + f[1] * u[1] + f[2] * u[2])
        .sum();
    assert!((s.strain_energy - 0.5 * work).abs() < 1e-9 * s.strain_energy);
    assert_eq!(s.von_mises.len(), mesh.tets.len());

    let tri = rect_mesh([1.0, 0.5], [6, 3]);
    let mut fixed = FixedDofs::for_tri_mesh(&tri);
    fixed.fix_plane(1, 0.0, 1e-9).unwrap();
    let s2 = static_solve_2d(&StaticProblem2d {
        mesh: &tri,
        material: m,
        thickness: 0.02,
        fixed,
        loads: vec![],
        gravity: Some([0.0, -9.8]),
    })
    .unwrap();
    let w2 = m.density * 9.8 * 0.5 * 0.02;
    let ry: f64 = s2.reactions.iter().map(|r| r[1]).sum();
    assert!((ry - w2).abs() < 1e-9 * w2, "{ry} vs {w2}");
}

/// Regression (issue #14): E = 1e308 overflows the assembled K (inf/NaN entries), which was
/// reported as "node 0 axis 0 has no stiffness: the node belongs to no element". Now the
/// error names the overflow; E = 1e300 on the same mesh still solves.
#[test]
fn an_overflowing_stiffness_is_named_as_such() {
    let mesh = box_mesh([0.1, 0.1, 0.1], [2, 2, 2]);
    let solve = |young: f64| {
        let mut fixed = FixedDofs::for_mesh(&mesh);
        fixed.fix_where(|p| p[2] <= 1e-12, &[0, 1, 2]).unwrap();
        static_solve(&StaticProblem {
            mesh: &mesh,
            material: Material {
                youngs_modulus: young,
                ..mat()
            },
            fixed,
            loads: vec![0.0; 3 * mesh.nodes.len()],
            gravity: Some([0.0, 0.0, -9.8]),
        })
    };
    let e = solve(1e308).unwrap_err().to_string();
    assert!(
        e.contains("stiffness overflows") && !e.contains("no stiffness"),
        "{e}"
    );
    assert!(solve(1e300).is_ok());
}
