//! Verification of gravity-free shape recovery: closed forms, independent element matrices,
//! finite differences, forward round trips and bad input.

use softgrasp_fem::Material;
use softgrasp_mesh::TetMesh;
use softgrasp_restshape::single_tet::{closed_form, thesis_material, thesis_tet};
use softgrasp_restshape::*;
use softgrasp_restshape::{experiments, forward, internals};

fn settings(solver: SolverKind, r: f64) -> RestShapeSettings {
    RestShapeSettings {
        solver,
        damping: Damping::Fixed(r),
        tol: 0.0,
        rel_tol: 1e-14,
        verify_tol: 1e-13,
        max_iterations: 500,
        ..Default::default()
    }
}

/// A structured block [0,a]×[0,b]×[0,c] of n×m×l cells, six tets per cell (Kuhn), bottom z = 0.
fn block(a: f64, b: f64, c: f64, n: usize, m: usize, l: usize) -> TetMesh {
    let id = |i: usize, j: usize, k: usize| (k * (m + 1) + j) * (n + 1) + i;
    let mut nodes = Vec::new();
    for k in 0..=l {
        for j in 0..=m {
            for i in 0..=n {
                nodes.push([
                    a * i as f64 / n as f64,
                    b * j as f64 / m as f64,
                    c * k as f64 / l as f64,
                ]);
            }
        }
    }
    let mut tets = Vec::new();
    for k in 0..l {
        for j in 0..m {
            for i in 0..n {
                let v = |di: usize, dj: usize, dk: usize| id(i + di, j + dj, k + dk);
                let c0 = v(0, 0, 0);
                let c7 = v(1, 1, 1);
                let paths = [
                    [v(1, 0, 0), v(1, 1, 0)],
                    [v(1, 0, 0), v(1, 0, 1)],
                    [v(0, 1, 0), v(1, 1, 0)],
                    [v(0, 1, 0), v(0, 1, 1)],
                    [v(0, 0, 1), v(1, 0, 1)],
                    [v(0, 0, 1), v(0, 1, 1)],
                ];
                for p in paths {
                    let mut t = [c0, p[0], p[1], c7];
                    if softgrasp_mesh::tet_signed_volume(
                        nodes[t[0]],
                        nodes[t[1]],
                        nodes[t[2]],
                        nodes[t[3]],
                    ) < 0.0
                    {
                        t.swap(1, 2);
                    }
                    tets.push(t);
                }
            }
        }
    }
    TetMesh { nodes, tets }
}

fn bottom(mesh: &TetMesh) -> Vec<usize> {
    (0..mesh.nodes.len())
        .filter(|&i| mesh.nodes[i][2].abs() < 1e-12)
        .collect()
}

#[test]
fn element_stiffness_matches_fem_tet4() {
    let x = [
        [0.01, 0.02, 0.0],
        [0.11, 0.0, 0.01],
        [0.03, 0.09, 0.02],
        [0.04, 0.03, 0.1],
    ];
    let mat = Material::new(3e3, 0.4, 960.0).unwrap();
    let (l, m) = mat.lame();
    let ours = internals::tet_stiffness(&x, l, m).unwrap();
    let fem = softgrasp_fem::tet4::tet4_stiffness(&x, &mat).unwrap();
    let scale = ours.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    for i in 0..12 {
        for j in 0..12 {
            assert!(
                (ours[i * 12 + j] - fem[(i, j)]).abs() <= 1e-12 * scale,
                "K[{i},{j}]"
            );
        }
    }
}

#[test]
fn element_force_derivative_matches_finite_differences() {
    let x = [
        [0.01, 0.02, 0.0],
        [0.11, 0.0, 0.01],
        [0.03, 0.09, 0.02],
        [0.04, 0.03, 0.1],
    ];
    let u = [
        [0.001, -0.002, 0.0005],
        [0.0, 0.001, -0.003],
        [0.002, 0.0, 0.001],
        [-0.001, 0.002, -0.004],
    ];
    let (l, m) = Material::new(2.5e5, 0.3, 700.0).unwrap().lame();
    let t = internals::tet_dforce_dx(&x, &u, l, m).unwrap();
    let h = 1e-7;
    let scale = t.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    for c in 0..4 {
        for k in 0..3 {
            let mut xp = x;
            let mut xm = x;
            xp[c][k] += h;
            xm[c][k] -= h;
            let fp = internals::tet_force(&xp, &u, l, m).unwrap();
            let fm = internals::tet_force(&xm, &u, l, m).unwrap();
            for a in 0..4 {
                for i in 0..3 {
                    let fd = (fp[a][i] - fm[a][i]) / (2.0 * h);
                    let an = t[(3 * a + i) * 12 + 3 * c + k];
                    assert!(
                        (fd - an).abs() <= 1e-6 * scale,
                        "T[{a}{i},{c}{k}] fd {fd} analytic {an}"
                    );
                }
            }
        }
    }
}

#[test]
fn newton_jacobian_matches_finite_differences_for_both_loads() {
    let mesh = block(0.04, 0.03, 0.03, 2, 2, 2);
    let fixed = bottom(&mesh);
    let mat = Material::new(3e3, 0.4, 960.0).unwrap();
    let nfree = 3 * (mesh.nodes.len() - fixed.len());
    // a non-trivial Δ (a sag-like field) so that ∂K/∂P matters
    let delta: Vec<f64> = (0..nfree)
        .map(|i| 1e-3 * (((i * 7919) % 13) as f64 / 13.0 - 0.3))
        .collect();
    for load in [GravityLoad::Observed, GravityLoad::Reference] {
        let (_, j) = internals::newton_dense(&mesh, &mat, &fixed, load, &delta).unwrap();
        let h = 1e-8;
        let scale = j.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let mut worst = 0.0f64;
        for c in 0..nfree {
            let mut dp = delta.clone();
            let mut dm = delta.clone();
            // the unknown is P = P̃ − Δ: dP = +h ⇔ dΔ = −h
            dp[c] -= h;
            dm[c] += h;
            let rp = internals::residual(&mesh, &mat, &fixed, load, &dp).unwrap();
            let rm = internals::residual(&mesh, &mat, &fixed, load, &dm).unwrap();
            for r in 0..nfree {
                let fd = (rp[r] - rm[r]) / (2.0 * h);
                worst = worst.max((fd - j[c * nfree + r]).abs());
            }
        }
        assert!(
            worst <= 1e-6 * scale,
            "{load:?}: worst FD mismatch {worst:e} (scale {scale:e})"
        );
    }
}

#[test]
fn single_tet_fixed_point_and_newton_match_closed_form() {
    let mesh = thesis_tet();
    let fixed = [1, 2, 3];
    for rho in [1e2, 1e3, 5e3, 2e4] {
        let mat = Material {
            density: rho,
            ..thesis_material()
        };
        let cf = closed_form(&mesh, 0, &mat, 9.8);
        for (solver, r) in [
            (SolverKind::FixedPoint, 1.0),
            (SolverKind::FixedPoint, 0.5),
            (SolverKind::Newton, 1.0),
        ] {
            let res = recover(&mesh, &mat, &fixed, &settings(solver, r)).unwrap();
            assert!(
                res.status.converged(),
                "{solver:?} r={r} ρ={rho}: {:?}",
                res.status
            );
            let d = res.delta[0];
            assert!(d[0].abs() <= 1e-12 * cf.w.abs() && d[1].abs() <= 1e-12 * cf.w.abs());
            assert!(
                (d[2] - cf.w).abs() <= 1e-12 * cf.w.abs(),
                "{solver:?} w {} vs {}",
                d[2],
                cf.w
            );
        }
        // each fixed-point iterate follows w_k = w*(1 − q^k)
        let res = recover(&mesh, &mat, &fixed, &settings(SolverKind::FixedPoint, 0.5)).unwrap();
        for rec in res.history.iter().take(6) {
            let wk = cf.iterate(0.5, rec.iteration);
            assert!(
                (rec.delta_norm - wk.abs()).abs() <= 1e-12 * cf.w.abs(),
                "iterate {}",
                rec.iteration
            );
        }
    }
}

fn rel_diff(a: &[[f64; 3]], b: &[[f64; 3]], scale: &[[f64; 3]]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>())
        .sum();
    let s: f64 = scale
        .iter()
        .map(|p| p.iter().map(|v| v * v).sum::<f64>())
        .sum();
    (d / s).sqrt()
}

fn gel() -> Material {
    Material::new(3e3, 0.4, 960.0).unwrap()
}

#[test]
fn fixed_point_and_newton_agree_on_a_small_mesh() {
    let mesh = block(0.05, 0.04, 0.03, 3, 3, 3);
    let fixed = bottom(&mesh);
    for load in [GravityLoad::Observed, GravityLoad::Reference] {
        let s = |solver| RestShapeSettings {
            load,
            ..settings(solver, 1.0)
        };
        let fp = recover(&mesh, &gel(), &fixed, &s(SolverKind::FixedPoint)).unwrap();
        let nt = recover(&mesh, &gel(), &fixed, &s(SolverKind::Newton)).unwrap();
        assert!(fp.status.converged() && nt.status.converged());
        let e = rel_diff(&fp.delta, &nt.delta, &nt.delta);
        assert!(e <= 1e-9, "{load:?}: fixed point vs Newton {e:e}");
        assert!(nt.iterations <= 6, "Newton took {}", nt.iterations);
        // the LU path of Newton gives the same shape as the Cholesky-preconditioned GMRES path
        let lu = recover(
            &mesh,
            &gel(),
            &fixed,
            &RestShapeSettings {
                newton_linear_solver: NewtonLinearSolver::Lu,
                ..s(SolverKind::Newton)
            },
        )
        .unwrap();
        assert!(lu.status.converged() && rel_diff(&lu.delta, &nt.delta, &nt.delta) <= 1e-12);
        assert!(
            lu.iterations.abs_diff(nt.iterations) <= 1,
            "{} vs {}",
            lu.iterations,
            nt.iterations
        );
        // the iteration's rate matches the §3.5 prediction: observed step ratios ≈ spectral radius
        let a = fp.analysis.as_ref().unwrap();
        assert_eq!(a.confirmed, Some(true));
        let h = &fp.history;
        let ratio = h[4].step_norm / h[3].step_norm;
        let rate = a.posterior.as_ref().unwrap().spectral_radius;
        assert!(
            (ratio - rate).abs() < 0.05 * rate + 1e-3,
            "step ratio {ratio} vs predicted {rate}"
        );
    }
}

#[test]
fn forward_round_trip_recovers_a_known_rest_shape() {
    // truth: a rest block sagged by the exact forward model (FEM layer), then recovered
    let rest = block(0.05, 0.04, 0.03, 3, 3, 3);
    let fixed = bottom(&rest);
    let u = forward::displacement_under_gravity(&rest, &rest, &gel(), &fixed, [0.0, 0.0, -9.8])
        .unwrap();
    let observed = TetMesh {
        nodes: rest
            .nodes
            .iter()
            .zip(&u)
            .map(|(p, d)| [p[0] + d[0], p[1] + d[1], p[2] + d[2]])
            .collect(),
        tets: rest.tets.clone(),
    };
    for solver in [SolverKind::Newton, SolverKind::FixedPoint] {
        let s = RestShapeSettings {
            load: GravityLoad::Reference,
            solver,
            ..Default::default()
        };
        let res = recover(&observed, &gel(), &fixed, &s).unwrap();
        assert!(res.status.converged(), "{solver:?} {:?}", res.status);
        let v = res.verification.as_ref().unwrap();
        assert!(
            v.passed && v.relative_error <= 1e-8,
            "{solver:?}: forward check {}",
            v.relative_error
        );
        // against the truth, relative to the sag
        let sag: Vec<[f64; 3]> = u.clone();
        let e = rel_diff(&res.rest_nodes, &rest.nodes, &sag);
        assert!(e <= 1e-8, "{solver:?}: recovered vs true rest {e:e}");
    }
}

#[test]
fn ball_on_a_facet_predicted_divergent_at_r1_diverges_while_r_star_and_newton_converge() {
    let (mesh, fixed, mat) = experiments::ball_setup(367).unwrap();
    let base = RestShapeSettings {
        max_iterations: 300,
        ..Default::default()
    };
    let r1 = recover(
        &mesh,
        &mat,
        &fixed,
        &RestShapeSettings {
            solver: SolverKind::FixedPoint,
            ..base.clone()
        },
    )
    .unwrap();
    let a = r1.analysis.as_ref().unwrap();
    assert!(
        !a.prior.converges_r1 && a.predicted_converges == Some(false),
        "{}",
        a.note
    );
    assert!(
        matches!(
            r1.status,
            Status::Diverged { .. } | Status::ElementInverted { .. }
        ),
        "{:?}",
        r1.status
    );
    assert_eq!(a.confirmed, Some(true));
    assert!(r1.rest_nodes.iter().flatten().all(|v| v.is_finite()));
    assert!(r1
        .history
        .iter()
        .all(|h| h.step_norm.is_finite() && h.delta_norm.is_finite()));
    let auto = recover(
        &mesh,
        &mat,
        &fixed,
        &RestShapeSettings {
            solver: SolverKind::FixedPoint,
            damping: Damping::Auto,
            ..base.clone()
        },
    )
    .unwrap();
    assert!(auto.status.converged(), "{:?}", auto.status);
    let r_star = auto.damping.unwrap();
    assert!(r_star < 1.0 && (r_star - a.prior.r_star.unwrap()).abs() < 1e-12);
    let nt = recover(&mesh, &mat, &fixed, &base).unwrap();
    assert!(
        nt.status.converged() && nt.iterations <= 8,
        "{:?} {}",
        nt.status,
        nt.iterations
    );
    assert!(rel_diff(&auto.delta, &nt.delta, &nt.delta) < 1e-6);
}

#[test]
fn bad_input_gives_clear_errors() {
    let mesh = block(0.05, 0.04, 0.03, 2, 2, 2);
    let s = RestShapeSettings::default();
    assert!(matches!(
        recover(&mesh, &gel(), &[], &s),
        Err(RestShapeError::NoFixedNodes)
    ));
    // two nodes, and three collinear nodes: a rotation about their line is free
    let line: Vec<usize> = (0..mesh.nodes.len())
        .filter(|&i| mesh.nodes[i][1] == 0.0 && mesh.nodes[i][2] == 0.0)
        .collect();
    assert_eq!(line.len(), 3);
    for fixed in [&line[..2], &line[..]] {
        let e = recover(&mesh, &gel(), fixed, &s).unwrap_err();
        assert!(matches!(e, RestShapeError::RigidMotionFree { .. }), "{e}");
        assert!(e.to_string().contains("rotation"));
    }
    let e = recover(&mesh, &gel(), &[0, 999], &s).unwrap_err();
    assert!(
        matches!(e, RestShapeError::FixedNodeOutOfRange { node: 999, .. }),
        "{e}"
    );
    let all: Vec<usize> = (0..mesh.nodes.len()).collect();
    assert!(matches!(
        recover(&mesh, &gel(), &all, &s),
        Err(RestShapeError::AllFixed)
    ));
    let mut inv = mesh.clone();
    inv.tets[5].swap(0, 1);
    assert!(matches!(
        recover(&inv, &gel(), &bottom(&mesh), &s),
        Err(RestShapeError::InvertedObserved { element: 5, .. })
    ));
    let bad_r = RestShapeSettings {
        damping: Damping::Fixed(1.5),
        ..s.clone()
    };
    assert!(matches!(
        recover(&mesh, &gel(), &bottom(&mesh), &bad_r),
        Err(RestShapeError::InvalidSettings { .. })
    ));
    let bad_mat = Material {
        poisson_ratio: 0.5,
        ..gel()
    };
    assert!(recover(&mesh, &gel(), &bottom(&mesh), &s).is_ok());
    assert!(matches!(
        recover(&mesh, &bad_mat, &bottom(&mesh), &s),
        Err(RestShapeError::InvalidSettings { .. })
    ));
}

#[test]
fn density_beyond_the_bound_is_a_status_not_a_nan() {
    // single tet: no rest shape exists for ρ̃ > 4M/(g h̃)
    let mesh = thesis_tet();
    let mat0 = thesis_material();
    let bound = closed_form(&mesh, 0, &mat0, 9.8).density_bound;
    let mat = Material {
        density: 1.5 * bound,
        ..mat0
    };
    for (solver, r) in [
        (SolverKind::FixedPoint, 1.0),
        (SolverKind::FixedPoint, 0.5),
        (SolverKind::Newton, 1.0),
    ] {
        let res = recover(
            &mesh,
            &mat,
            &[1, 2, 3],
            &RestShapeSettings {
                solver,
                damping: Damping::Fixed(r),
                ..Default::default()
            },
        )
        .unwrap();
        assert!(!res.status.converged(), "{solver:?}");
        assert!(
            matches!(
                res.status,
                Status::Diverged { .. } | Status::ElementInverted { .. }
            ),
            "{solver:?} {:?}",
            res.status
        );
        assert!(res.rest_nodes.iter().flatten().all(|v| v.is_finite()));
    }
    // a block so heavy that the iteration turns an element inside out
    let mesh = block(0.05, 0.04, 0.03, 2, 2, 2);
    let heavy = Material {
        density: 2e5,
        ..gel()
    };
    let res = recover(
        &mesh,
        &heavy,
        &bottom(&mesh),
        &RestShapeSettings {
            solver: SolverKind::FixedPoint,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        matches!(
            res.status,
            Status::ElementInverted { .. } | Status::Diverged { .. }
        ),
        "{:?}",
        res.status
    );
    let res = recover(&mesh, &heavy, &bottom(&mesh), &RestShapeSettings::default()).unwrap();
    assert!(!res.status.converged(), "{:?}", res.status);
    assert!(res.rest_nodes.iter().flatten().all(|v| v.is_finite()));
}

#[test]
fn analysis_of_the_single_tet_is_its_closed_form_slope() {
    // β(w) = c w − c h̃ in z and constant in x, y: the eigenvalues of s J_β are {0, 0, c}
    let mesh = thesis_tet();
    let mat = thesis_material();
    let cf = closed_form(&mesh, 0, &mat, 9.8);
    let res = recover(
        &mesh,
        &mat,
        &[1, 2, 3],
        &settings(SolverKind::FixedPoint, 1.0),
    )
    .unwrap();
    let p = &res.analysis.as_ref().unwrap().prior;
    assert!(
        (p.spectral_radius - cf.c).abs() < 1e-12 * cf.c,
        "{} vs {}",
        p.spectral_radius,
        cf.c
    );
    assert!((p.lambda_max * p.s - cf.c).abs() < 1e-12 * cf.c);
    assert_eq!((p.case, p.r_star), (2, Some(1.0)));
    // and the observed step ratio of the run is exactly q = c
    let h = &res.history;
    assert!((h[1].step_norm / h[0].step_norm - cf.c).abs() < 1e-9);
    // eq. 3.71 is a first-order estimate: with K ∝ 1/h, β − K(Δ)⁻¹K(Δ+x)β = β(1 − h₀/h₁), so at
    // the first step (h₀ = h̃, h₁ = h̃(1 + c)) it reads c/(1 + c), not the slope c itself
    let est = h[0].jacobian_norm_estimate.unwrap();
    assert!(
        (est - cf.c / (1.0 + cf.c)).abs() < 1e-12,
        "{est} vs {}",
        cf.c / (1.0 + cf.c)
    );
}

#[test]
fn arnoldi_extremes_agree_with_dense_eigenvalues() {
    let mesh = block(0.05, 0.04, 0.03, 3, 3, 3);
    let fixed = bottom(&mesh);
    let base = RestShapeSettings {
        solver: SolverKind::FixedPoint,
        ..Default::default()
    };
    let dense = recover(&mesh, &gel(), &fixed, &base).unwrap();
    let arn = recover(
        &mesh,
        &gel(),
        &fixed,
        &RestShapeSettings {
            dense_eigen_limit: 0,
            arnoldi_steps: 60,
            ..base
        },
    )
    .unwrap();
    let (d, a) = (&dense.analysis.unwrap().prior, &arn.analysis.unwrap().prior);
    assert_eq!(d.method, "dense");
    assert!(a.method.starts_with("arnoldi"));
    assert!(
        (d.spectral_radius - a.spectral_radius).abs() <= 1e-6 * d.spectral_radius,
        "{} vs {}",
        d.spectral_radius,
        a.spectral_radius
    );
    assert!(
        (d.lambda_max - a.lambda_max).abs() <= 1e-3 * d.lambda_max.abs().max(d.lambda_min.abs())
    );
    assert!(
        (d.lambda_min - a.lambda_min).abs() <= 1e-3 * d.lambda_max.abs().max(d.lambda_min.abs())
    );
}

/// The CG path (`linear_solver = cg`: every solve with K(P) by conjugate gradients with the
/// smoothed-aggregation multigrid) recovers the same rest shape as the Cholesky path, for the
/// Newton (GMRES preconditioned by CG solves) and the fixed point, and its forward check
/// passes.
#[test]
fn cg_and_direct_linear_solvers_recover_the_same_rest_shape() {
    use softgrasp_fem::iterative::LinearSolver;
    use softgrasp_restshape::SolverKind;
    let (mesh, fixed) = cg_test_block();
    for solver in [SolverKind::Newton, SolverKind::FixedPoint] {
        let run = |ls: LinearSolver| {
            let s = RestShapeSettings {
                solver,
                linear_solver: ls,
                analysis: false,
                ..Default::default()
            };
            recover(&mesh, &gel(), &fixed, &s).unwrap()
        };
        let (d, c) = (run(LinearSolver::Direct), run(LinearSolver::Cg));
        assert!(d.status.converged() && c.status.converged(), "{solver:?}");
        assert_eq!(d.linear_solver, LinearSolver::Direct);
        assert_eq!(c.linear_solver, LinearSolver::Cg);
        // The V-cycle-preconditioned GMRES converges on every Newton step: no LU fallback.
        assert_eq!(c.newton_lu_fallbacks, 0);
        assert!(
            c.verification.as_ref().unwrap().passed,
            "{:?}",
            c.verification
        );
        let scale = d
            .rest_nodes
            .iter()
            .zip(&mesh.nodes)
            .map(|(p, q)| {
                ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
            })
            .fold(0.0f64, f64::max);
        let diff = d
            .rest_nodes
            .iter()
            .zip(&c.rest_nodes)
            .map(|(p, q)| {
                ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
            })
            .fold(0.0f64, f64::max);
        eprintln!(
            "{solver:?}: max |P_cg − P_direct| = {diff:e} m against a recovery of {scale:e} m"
        );
        assert!(diff <= 1e-6 * scale, "{solver:?}: {diff} vs {scale}");
    }
}

/// A gelatin block with enough dofs (about 1.8k free) for the multigrid to coarsen.
fn cg_test_block() -> (TetMesh, Vec<usize>) {
    let mesh = block(0.05, 0.04, 0.03, 10, 8, 6);
    let fixed = bottom(&mesh);
    (mesh, fixed)
}

/// The result's linear-solve counts say what ran: no CG on the direct path, one CG solve per
/// fixed-point iteration (plus the first) on the CG path, one GMRES solve per Newton step, and
/// the forward check's CG iterations only on the CG path.
#[test]
fn linear_solve_stats_count_what_ran() {
    use softgrasp_fem::iterative::LinearSolver;
    use softgrasp_restshape::SolverKind;
    let (mesh, fixed) = cg_test_block();
    let run = |solver: SolverKind, ls: LinearSolver| {
        let s = RestShapeSettings {
            solver,
            linear_solver: ls,
            analysis: false,
            jacobian_estimate: false,
            ..Default::default()
        };
        let r = recover(&mesh, &gel(), &fixed, &s).unwrap();
        assert!(r.status.converged(), "{solver:?} {ls:?}");
        r
    };
    for solver in [SolverKind::Newton, SolverKind::FixedPoint] {
        let d = run(solver, LinearSolver::Direct).linear_stats;
        assert_eq!(
            (d.cg_solves, d.cg_iterations, d.cg_max_iterations),
            (0, 0, 0)
        );
        assert_eq!(d.forward_check_cg_iterations, None);
        let c = run(solver, LinearSolver::Cg);
        let s = &c.linear_stats;
        assert!(s.cg_solves >= 1 && s.cg_iterations >= s.cg_solves, "{s:?}");
        assert!(s.cg_max_iterations >= 1 && s.cg_max_iterations <= s.cg_iterations);
        assert!(
            s.forward_check_cg_iterations.is_some_and(|i| i >= 1),
            "{s:?}"
        );
        match solver {
            SolverKind::FixedPoint => {
                // β at Δ⁰, then one per iteration; K checked on P̃ (that hierarchy reused for
                // β at Δ⁰, the same K), then one per iterate
                assert_eq!(s.cg_solves, c.iterations + 1, "{s:?}");
                assert_eq!(s.factorizations, c.iterations + 1, "{s:?}");
                assert_eq!((s.gmres_solves, s.gmres_iterations), (0, 0));
            }
            SolverKind::Newton => {
                assert!(s.gmres_solves >= c.iterations, "{s:?}");
                assert!(s.gmres_iterations >= s.gmres_solves, "{s:?}");
                assert!(d.gmres_solves >= 1, "{d:?}");
                // K checked on P̃ (reused by the first step), one per further step, one for
                // the in-loop forward estimate
                assert_eq!(s.factorizations, c.iterations + 1, "{s:?}");
            }
        }
    }
}
