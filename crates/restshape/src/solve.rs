//! Entry point [`recover`]: input checks, the damped fixed point of Algorithm 4 / eq. 3.33,
//! Newton's method on R(P) = K(P)(P̃ − P) − G = 0, and the forward check.

use crate::analysis::{self, AnalysisReport};
use crate::result::{ForwardCheck, IterationRecord, RestShapeResult, Status, Timings};
use crate::system::{norm, System};
use crate::{Damping, NewtonLinearSolver, RestShapeError, RestShapeSettings, SolverKind};
use softgrasp_fem::Material;
use softgrasp_mesh::TetMesh;
use std::time::Instant;

/// Checks the inputs of a recovery and returns the sorted, de-duplicated fixed nodes.
pub fn check_inputs(
    observed: &TetMesh,
    material: &Material,
    fixed_nodes: &[usize],
    settings: &RestShapeSettings,
) -> Result<Vec<usize>, RestShapeError> {
    settings.validate()?;
    material
        .validate()
        .map_err(|e| RestShapeError::InvalidSettings {
            reason: e.to_string(),
        })?;
    let n = observed.nodes.len();
    if n == 0 || observed.tets.is_empty() {
        return Err(RestShapeError::InvalidMesh {
            reason: "the mesh has no nodes or no tetrahedra".into(),
        });
    }
    for (i, p) in observed.nodes.iter().enumerate() {
        if !p.iter().all(|c| c.is_finite()) {
            return Err(RestShapeError::InvalidMesh {
                reason: format!("node {i} has a non-finite coordinate {p:?}"),
            });
        }
    }
    for (e, t) in observed.tets.iter().enumerate() {
        if let Some(&bad) = t.iter().find(|&&v| v >= n) {
            return Err(RestShapeError::InvalidMesh {
                reason: format!("element {e} refers to node {bad} (mesh has {n} nodes)"),
            });
        }
        let v = observed.tet_volume(e);
        if !(v > 0.0) {
            return Err(RestShapeError::InvertedObserved {
                element: e,
                volume: v,
            });
        }
    }
    let mut fixed = fixed_nodes.to_vec();
    fixed.sort_unstable();
    fixed.dedup();
    if fixed.is_empty() {
        return Err(RestShapeError::NoFixedNodes);
    }
    if let Some(&bad) = fixed.iter().find(|&&f| f >= n) {
        return Err(RestShapeError::FixedNodeOutOfRange {
            node: bad,
            count: n,
        });
    }
    if fixed.len() == n {
        return Err(RestShapeError::AllFixed);
    }
    // At least three non-collinear fixed nodes, or a rotation about their line is free.
    let (lo, hi) = observed.bounding_box().expect("non-empty");
    let diam = ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt();
    let p0 = observed.nodes[fixed[0]];
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let far = fixed
        .iter()
        .map(|&f| sub(observed.nodes[f], p0))
        .max_by(|a, b| crate::element::dot(*a, *a).total_cmp(&crate::element::dot(*b, *b)))
        .expect("non-empty");
    let dist_line = fixed
        .iter()
        .map(|&f| {
            let c = crate::element::cross(far, sub(observed.nodes[f], p0));
            crate::element::dot(c, c).sqrt()
        })
        .fold(0.0f64, f64::max);
    let len_far = crate::element::dot(far, far).sqrt();
    if len_far <= 1e-9 * diam || dist_line <= 1e-9 * diam * len_far {
        return Err(RestShapeError::RigidMotionFree {
            count: fixed.len(),
            nodes: fixed.iter().take(8).copied().collect(),
        });
    }
    Ok(fixed)
}

/// Recovers the gravity-free shape P of the observed mesh P̃ (thesis chapter 3, SPEC §4):
/// K(P)(P̃ − P) = G on the free nodes, the `fixed_nodes` staying where they are observed.
///
/// `Err` is returned for bad input (no fixed node, a rigid motion left free, an inverted
/// observed element, invalid settings); how the iteration ended is the result's `status`.
///
/// ```
/// use softgrasp_fem::Material;
/// use softgrasp_mesh::TetMesh;
/// use softgrasp_restshape::{recover, RestShapeSettings};
/// // one tetrahedron, base fixed, apex free
/// let mesh = TetMesh {
///     nodes: vec![[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.03, 0.03, 0.08]],
///     tets: vec![[0, 1, 2, 3]],
/// };
/// let mat = Material::new(5e3, 0.3, 1000.0).unwrap();
/// let res = recover(&mesh, &mat, &[0, 1, 2], &RestShapeSettings::default()).unwrap();
/// assert!(res.status.converged());
/// assert!(res.rest_nodes[3][2] > 0.08); // the apex rises without gravity
/// ```
pub fn recover(
    observed: &TetMesh,
    material: &Material,
    fixed_nodes: &[usize],
    settings: &RestShapeSettings,
) -> Result<RestShapeResult, RestShapeError> {
    let t0 = Instant::now();
    let fixed = check_inputs(observed, material, fixed_nodes, settings)?;
    let mut sys = System::new(observed, material, &fixed, settings.gravity, settings.load)?;
    let method =
        softgrasp_fem::iterative::LinearSolverSettings::with_method(settings.linear_solver)
            .resolve(sys.ndof());
    if method == softgrasp_fem::iterative::SolveMethod::Cg {
        sys.use_cg(&fixed)?;
    }
    // K on the observed shape must be positive definite (every part tied to the fixed nodes).
    let k0 = sys
        .assemble_k(&observed.nodes)
        .map_err(|i| RestShapeError::InvertedObserved {
            element: i.element,
            volume: observed.tet_volume(i.element),
        })?;
    if sys.cholesky_kept(&k0)?.is_none() {
        return Err(RestShapeError::Singular {
            reason: "K on the observed shape is not positive definite: some part of the mesh is \
                     not held by the fixed nodes (a rigid motion is free)"
                .into(),
        });
    }
    let mut timings = Timings {
        setup: t0.elapsed().as_secs_f64(),
        ..Default::default()
    };

    let t1 = Instant::now();
    let prior = if settings.analysis
        || settings.damping == Damping::Auto && settings.solver == SolverKind::FixedPoint
    {
        Some(analysis::analyze(
            &sys,
            &vec![0.0; sys.ndof()],
            material,
            settings,
        )?)
    } else {
        None
    };
    timings.analysis = t1.elapsed().as_secs_f64();

    let t2 = Instant::now();
    let (mut run, r_used) = match settings.solver {
        SolverKind::FixedPoint => {
            let r = match settings.damping {
                Damping::Fixed(r) => r,
                Damping::Auto => prior.as_ref().map(|a| a.recommended_r()).unwrap_or(1.0),
            };
            (fixed_point(&sys, r, settings)?, Some(r))
        }
        SolverKind::Newton => (newton(&sys, settings)?, None),
    };
    timings.solve = t2.elapsed().as_secs_f64();

    let rest = sys.positions(&run.delta);
    let t3 = Instant::now();
    let mut forward_cg = None;
    let verification = if sys.first_inverted(&rest).is_some() {
        None
    } else if run.status.converged() {
        let (v, it) = forward_check_info(observed, material, &fixed, &rest, settings)?;
        forward_cg = it;
        Some(v)
    } else {
        // a failed run's last iterate may be too distorted for the FEM layer: report what it gives
        forward_check_info(observed, material, &fixed, &rest, settings)
            .ok()
            .map(|(v, it)| {
                forward_cg = it;
                v
            })
    };
    timings.verification = t3.elapsed().as_secs_f64();
    if run.status.converged() && !verification.as_ref().is_some_and(|v| v.passed) {
        run.status = Status::MaxIterations;
    }

    let t4 = Instant::now();
    let analysis = match prior {
        Some(prior) => {
            let posterior = if settings.analysis && run.status.converged() {
                analysis::analyze(&sys, &run.delta, material, settings).ok()
            } else {
                None
            };
            Some(AnalysisReport::new(
                prior,
                posterior,
                &run.status,
                settings.solver,
                r_used,
            ))
        }
        None => None,
    };
    timings.analysis += t4.elapsed().as_secs_f64();

    let delta_full = sys.extend(&run.delta);
    let delta: Vec<[f64; 3]> = delta_full
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let linear_stats = crate::LinearSolveStats {
        forward_check_cg_iterations: forward_cg,
        ..sys.counters.stats()
    };
    Ok(RestShapeResult {
        status: run.status,
        solver: settings.solver,
        damping: r_used,
        iterations: run.history.len(),
        stop_rule_iteration: run.stop_rule_iteration,
        rest_nodes: rest,
        delta_norm: norm(&run.delta),
        delta,
        history: run.history,
        verification,
        analysis,
        newton_lu_fallbacks: run.lu_fallbacks,
        linear_solver: if sys.uses_cg() {
            softgrasp_fem::iterative::LinearSolver::Cg
        } else {
            softgrasp_fem::iterative::LinearSolver::Direct
        },
        linear_stats,
        timings,
    })
}

/// Largest nodal |Δ| in m.
fn max_node_norm(d: &[f64]) -> f64 {
    d.chunks_exact(3)
        .map(|c| (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt())
        .fold(0.0, f64::max)
}

pub(crate) struct Run {
    pub status: Status,
    pub delta: Vec<f64>,
    pub history: Vec<IterationRecord>,
    pub stop_rule_iteration: Option<usize>,
    /// Newton steps whose GMRES did not converge and were solved by the sparse LU instead.
    pub lu_fallbacks: usize,
}

fn log10(x: f64) -> f64 {
    if x > 0.0 {
        x.log10()
    } else {
        -400.0
    }
}

fn rel(num: f64, den: f64) -> f64 {
    if den > 0.0 {
        num / den
    } else if num == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}

/// Algorithm 4 / eq. 3.33: Δ⁽ᵏ⁺¹⁾ = (1 − r) Δ⁽ᵏ⁾ + r K(P̃ − Δ⁽ᵏ⁾)⁻¹ G, Δ⁽⁰⁾ = 0.
pub(crate) fn fixed_point(
    sys: &System,
    r: f64,
    settings: &RestShapeSettings,
) -> Result<Run, RestShapeError> {
    let n = sys.ndof();
    let mut delta = vec![0.0; n];
    let mut x = sys.mesh.nodes.clone();
    let k = sys.assemble_k(&x).expect("checked");
    let mut chol = sys.cholesky(&k)?.expect("checked");
    let mut g = sys.restrict(&sys.load_vector(&x));
    let mut beta = chol.solve(&g)?;
    let mut history = Vec::new();
    let mut stop_rule = None;
    let mut min_step = f64::INFINITY;
    let mut prev_step = f64::INFINITY;
    let mut growing = 0usize;
    let (lo, hi) = sys.mesh.bounding_box().expect("non-empty");
    let diam = ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt();
    let mut status = Status::MaxIterations;
    for it in 1..=settings.max_iterations {
        let new_delta: Vec<f64> = delta
            .iter()
            .zip(&beta)
            .map(|(d, b)| (1.0 - r) * d + r * b)
            .collect();
        let step: Vec<f64> = new_delta.iter().zip(&delta).map(|(a, b)| a - b).collect();
        let step_norm = norm(&step);
        let delta_norm = norm(&new_delta);
        if !step_norm.is_finite() || !delta_norm.is_finite() {
            status = Status::Diverged { iteration: it };
            break;
        }
        let x_new = sys.positions(&new_delta);
        let k_new = match sys.assemble_k(&x_new) {
            Ok(k) => k,
            Err(inv) => {
                status = Status::ElementInverted {
                    element: inv.element,
                    iteration: it,
                };
                break;
            }
        };
        let g_new = sys.restrict(&sys.load_vector(&x_new));
        // eq. 3.71 at Δ⁽ᵏ⁻¹⁾ with x = step: ‖(1−r)x + r K⁻¹(G(Δ+x) − K(Δ+x)β)‖ / ‖x‖,
        // K⁻¹ the factor of K(Δ⁽ᵏ⁻¹⁾) still held in `chol` (constant G: β − K⁻¹K(Δ+x)β).
        let kb = sys.matvec(&k_new, &beta);
        let residual: Vec<f64> = {
            let kd = sys.matvec(&k_new, &new_delta);
            kd.iter().zip(&g_new).map(|(a, b)| a - b).collect()
        };
        let jac = if settings.jacobian_estimate && step_norm > 0.0 {
            let rhs: Vec<f64> = g_new.iter().zip(&kb).map(|(a, b)| a - b).collect();
            let d = chol.solve(&rhs)?;
            let v: Vec<f64> = step
                .iter()
                .zip(&d)
                .map(|(s, dd)| (1.0 - r) * s + r * dd)
                .collect();
            Some(norm(&v) / step_norm)
        } else {
            None
        };
        chol = match sys.cholesky(&k_new)? {
            Some(c) => c,
            None => {
                status = Status::Diverged { iteration: it };
                break;
            }
        };
        g = g_new;
        beta = chol.solve(&g)?;
        history.push(IterationRecord {
            iteration: it,
            delta_norm,
            step_norm,
            log10_step_norm: log10(step_norm),
            jacobian_norm_estimate: jac,
            residual_norm: norm(&residual),
            step_length: None,
        });
        delta = new_delta;
        x = x_new;
        if !beta.iter().all(|b| b.is_finite()) {
            status = Status::Diverged { iteration: it };
            break;
        }
        // stopping rule (thesis §3.6), then the forward error, which at Δ⁽ᵏ⁾ is exactly the
        // undamped step ‖β(Δ⁽ᵏ⁾) − Δ⁽ᵏ⁾‖ relative to ‖Δ⁽ᵏ⁾‖.
        if step_norm <= settings.tol || step_norm <= settings.rel_tol * delta_norm {
            stop_rule.get_or_insert(it);
            let fwd: Vec<f64> = beta.iter().zip(&delta).map(|(b, d)| b - d).collect();
            if rel(norm(&fwd), delta_norm) <= settings.verify_tol {
                status = Status::Converged;
                break;
            }
        }
        // divergence: steps growing for `divergence_window` iterations and far above their
        // minimum, or Δ larger than the body.
        if step_norm > prev_step {
            growing += 1;
        } else {
            growing = 0;
        }
        min_step = min_step.min(step_norm);
        prev_step = step_norm;
        if (growing >= settings.divergence_window
            && step_norm > settings.divergence_growth * min_step)
            || max_node_norm(&delta) > 10.0 * diam
        {
            status = Status::Diverged { iteration: it };
            break;
        }
    }
    let _ = x;
    Ok(Run {
        status,
        delta,
        history,
        stop_rule_iteration: stop_rule,
        lu_fallbacks: 0,
    })
}

/// Newton's method on R(P) = K(P)(P̃ − P) − G(P) = 0 with the exact Jacobian
/// dR/dP = −K(P) + ∂(K(P)u)/∂P|_u − ∂G/∂P (u = P̃ − P), sparse LU, and a backtracking line
/// search on ‖R‖ that also rejects steps inverting an element.
pub(crate) fn newton(sys: &System, settings: &RestShapeSettings) -> Result<Run, RestShapeError> {
    let n = sys.ndof();
    let mut delta = vec![0.0; n];
    let mut history = Vec::new();
    let mut stop_rule = None;
    let mut status = Status::MaxIterations;
    let mut x = sys.mesh.nodes.clone();
    let mut r_norm = f64::NAN;
    let mut lu_fallbacks = 0usize;
    for it in 1..=settings.max_iterations {
        let krylov = settings.newton_linear_solver == NewtonLinearSolver::Gmres;
        let assembled = if krylov {
            sys.assemble_newton_with_k(&x)
        } else {
            sys.assemble_newton(&x).map(|(j, r)| (j, Vec::new(), r))
        };
        let (jv, kv, res) = match assembled {
            Ok(v) => v,
            Err(inv) => {
                status = Status::ElementInverted {
                    element: inv.element,
                    iteration: it,
                };
                break;
            }
        };
        if it == 1 {
            r_norm = norm(&res);
        }
        // dP = −J⁻¹R; Δ = P̃ − P so dΔ = J⁻¹R
        let mut d_delta = None;
        if krylov {
            if let Some(ch) = sys.cholesky(&kv)? {
                let apply = |v: &[f64]| sys.matvec(&jv, v);
                d_delta = crate::system::gmres(&apply, &ch, &res, 1e-12, 60, 300).map(|(d, it)| {
                    sys.counters.add_gmres(it);
                    d
                });
            }
        }
        if krylov && d_delta.is_none() {
            lu_fallbacks += 1;
        }
        let d_delta = match d_delta {
            Some(d) => d,
            None => match sys.lu(&jv)? {
                Some(lu) => lu.solve(&res),
                None => {
                    status = Status::Diverged { iteration: it };
                    break;
                }
            },
        };
        if !d_delta.iter().all(|v| v.is_finite()) {
            status = Status::Diverged { iteration: it };
            break;
        }
        let mut t = 1.0;
        let mut accepted = None;
        let mut first_inverted = None;
        for _ in 0..=settings.max_line_search {
            let trial: Vec<f64> = delta.iter().zip(&d_delta).map(|(d, s)| d + t * s).collect();
            let xt = sys.positions(&trial);
            match sys.residual(&xt) {
                Ok(rt) => {
                    let rn = norm(&rt);
                    if rn.is_finite() && (rn <= (1.0 - 1e-4 * t) * r_norm || rn == 0.0) {
                        accepted = Some((trial, xt, rn));
                        break;
                    }
                }
                Err(inv) => {
                    first_inverted.get_or_insert(inv.element);
                }
            }
            t *= 0.5;
        }
        let step_norm_full = norm(&d_delta);
        let Some((trial, xt, rn)) = accepted else {
            // No decrease of ‖R‖: either R is already at round-off level (accept Δ when the
            // forward error passes) or the iteration is stuck.
            if forward_rel(sys, &x, &delta)? <= settings.verify_tol {
                stop_rule.get_or_insert(it);
                status = Status::Converged;
            } else {
                status = match first_inverted {
                    Some(e) => Status::ElementInverted {
                        element: e,
                        iteration: it,
                    },
                    None => Status::Diverged { iteration: it },
                };
            }
            break;
        };
        let step_norm = t * step_norm_full;
        delta = trial;
        x = xt;
        r_norm = rn;
        let delta_norm = norm(&delta);
        history.push(IterationRecord {
            iteration: it,
            delta_norm,
            step_norm,
            log10_step_norm: log10(step_norm),
            jacobian_norm_estimate: None,
            residual_norm: rn,
            step_length: Some(t),
        });
        if step_norm <= settings.tol || step_norm <= settings.rel_tol * delta_norm {
            stop_rule.get_or_insert(it);
            if forward_rel(sys, &x, &delta)? <= settings.verify_tol {
                status = Status::Converged;
                break;
            }
        }
    }
    Ok(Run {
        status,
        delta,
        history,
        stop_rule_iteration: stop_rule,
        lu_fallbacks,
    })
}

/// ‖K(P)⁻¹G(P) − Δ‖ / ‖Δ‖ with the crate's own assembly (a cheap in-loop estimate; the
/// reported forward check goes through the FEM layer).
fn forward_rel(sys: &System, x: &[[f64; 3]], delta: &[f64]) -> Result<f64, RestShapeError> {
    let k = match sys.assemble_k(x) {
        Ok(k) => k,
        Err(_) => return Ok(f64::INFINITY),
    };
    let Some(ch) = sys.cholesky(&k)? else {
        return Ok(f64::INFINITY);
    };
    let g = sys.restrict(&sys.load_vector(x));
    let u = ch.solve(&g)?;
    let e: Vec<f64> = u.iter().zip(delta).map(|(a, b)| a - b).collect();
    Ok(rel(norm(&e), norm(delta)))
}

/// The forward check (SPEC §4): solve K(P) u = G with the FEM layer on the recovered shape
/// P with the same fixed nodes, and compare P + u with the observed P̃.
pub fn forward_check(
    observed: &TetMesh,
    material: &Material,
    fixed_nodes: &[usize],
    rest_nodes: &[[f64; 3]],
    settings: &RestShapeSettings,
) -> Result<ForwardCheck, RestShapeError> {
    Ok(forward_check_info(observed, material, fixed_nodes, rest_nodes, settings)?.0)
}

/// [`forward_check`] with the CG iterations of its solve (`None` on the direct path).
fn forward_check_info(
    observed: &TetMesh,
    material: &Material,
    fixed_nodes: &[usize],
    rest_nodes: &[[f64; 3]],
    settings: &RestShapeSettings,
) -> Result<(ForwardCheck, Option<usize>), RestShapeError> {
    let rest_mesh = TetMesh {
        nodes: rest_nodes.to_vec(),
        tets: observed.tets.clone(),
    };
    let (u, cg_iterations) =
        crate::forward::solve_gravity_info(&rest_mesh, observed, material, fixed_nodes, settings)?;
    let mut err2 = 0.0;
    let mut d2 = 0.0;
    let mut max_abs = 0.0f64;
    for (i, p) in rest_nodes.iter().enumerate() {
        let mut e = 0.0;
        for k in 0..3 {
            let d = observed.nodes[i][k] - p[k];
            let ek = p[k] + u[i][k] - observed.nodes[i][k];
            e += ek * ek;
            d2 += d * d;
        }
        err2 += e;
        max_abs = max_abs.max(e.sqrt());
    }
    let relative_error = rel(err2.sqrt(), d2.sqrt());
    Ok((
        ForwardCheck {
            relative_error,
            max_abs_error: max_abs,
            passed: relative_error <= settings.verify_tol,
        },
        cg_iterations,
    ))
}
