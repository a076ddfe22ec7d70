//! Convergence analysis of the fixed point (thesis §3.5).
//!
//! With s = ρ/E the Jacobian of the iteration map α(Δ) = (1 − r)Δ + r β(Δ),
//! β(Δ) = K(P̃ − Δ)⁻¹ G, is (1 − r) I + r s J_β (eq. 3.57). Here J_β is formed exactly:
//! s J_β = K⁻¹ H with H = ∂(K(P)β)/∂P|_β − ∂G/∂P (the second term only for the reference-shape
//! load), applied matrix-free (sparse H, one Cholesky solve per product).
//!
//! * 2-norm analysis (eqs. 3.60–3.64): from λ_min, λ_max of J_β the thesis's cases give
//!   whether r = 1 converges and the optimal r*. J_β is not symmetric, so its eigenvalues may
//!   be complex; the thesis's formulas use their real parts, and [`ConvergenceAnalysis::rate`]
//!   gives the exact local rate max |1 − r + r s λ| over all computed eigenvalues.
//! * 1-/∞-norm bounds (eqs. 3.65–3.70): need J_β entry by entry, so only up to
//!   `norm_bound_limit` free dofs.
//!
//! Eigenvalues: dense (faer) up to `dense_eigen_limit` free dofs, else Arnoldi with full
//! re-orthogonalization (Ritz values approximate the extreme eigenvalues).

use crate::result::Status;
use crate::system::{norm, Chol, System};
use crate::{RestShapeError, RestShapeSettings, SolverKind};
use serde::{Deserialize, Serialize};
use softgrasp_fem::Material;

/// The thesis's 1-norm or ∞-norm analysis (eqs. 3.65–3.70), in the thesis's scaling (J_β,
/// not s J_β).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NormBound {
    /// a = maxᵢ (κᵢ + Aᵢᵢ).
    pub a: f64,
    /// b = max (κⱼ − Aⱼⱼ) over Aⱼⱼ < 0 (−∞ written as null when no diagonal is negative).
    pub b: Option<f64>,
    /// The thesis's case (1: no guarantee for any r; 2: r* = 1; 3: r* < 1).
    pub case: u8,
    /// r* minimizing the bound (cases 2, 3).
    pub r_star: Option<f64>,
    /// The bound ‖(1 − r*) I + r* s J_β‖ (cases 2, 3).
    pub bound_at_r_star: Option<f64>,
    /// The bound at r = 1: below 1 guarantees convergence of the undamped iteration.
    pub bound_at_r1: f64,
}

/// Both norm bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NormBounds {
    /// 1-norm (column sums, eq. 3.65).
    pub one: NormBound,
    /// ∞-norm (row sums, eq. 3.66).
    pub inf: NormBound,
}

/// The §3.5 analysis at one shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceAnalysis {
    /// Where J_β was evaluated: "observed" (Δ = 0, before the run) or "recovered".
    pub at: String,
    /// s = ρ/E in kg/(m³·Pa).
    pub s: f64,
    /// "dense" or "arnoldi(m)".
    pub method: String,
    /// Free dofs.
    pub dofs: usize,
    /// Smallest real part of an eigenvalue of J_β (thesis scaling).
    pub lambda_min: f64,
    /// Largest real part of an eigenvalue of J_β (thesis scaling).
    pub lambda_max: f64,
    /// Largest |imaginary part| of a computed eigenvalue of s J_β (the thesis assumes 0).
    pub max_abs_imag: f64,
    /// Spectral radius of s J_β = local rate of the undamped (r = 1) iteration.
    pub spectral_radius: f64,
    /// The thesis's case of §3.5.1 (1: s λ_max ≥ 1, no r converges; 2: r* = 1; 3: r* < 1).
    pub case: u8,
    /// Predicted: r = 1 converges (exact local rate < 1).
    pub converges_r1: bool,
    /// r* of the thesis (eqs. 3.61–3.64) from the real extremes (cases 2, 3).
    pub r_star: Option<f64>,
    /// ‖J‖₂* = the thesis's optimal rate at r* (cases 2, 3).
    pub rate_at_r_star: Option<f64>,
    /// Largest admissible r when it is below 1 (case 3(b): r < 2/(1 − s λ_min)).
    pub r_max: Option<f64>,
    /// The r in (0, 1] minimizing the exact local rate over the computed (complex) spectrum.
    pub r_optimal: f64,
    /// The exact local rate at `r_optimal`.
    pub rate_at_r_optimal: f64,
    /// The 1-/∞-norm bounds (eqs. 3.65–3.70), when the mesh is small enough.
    pub norm_bounds: Option<NormBounds>,
    /// The computed eigenvalues of s J_β as (re, im) (dense: all; Arnoldi: Ritz values).
    #[serde(skip)]
    pub eigenvalues: Vec<(f64, f64)>,
}

impl ConvergenceAnalysis {
    /// Exact local rate of the damped iteration: maxᵢ |1 − r + r s λᵢ| over the computed
    /// eigenvalues.
    pub fn rate(&self, r: f64) -> f64 {
        rate(&self.eigenvalues, r)
    }

    /// The damping `r = auto` uses: the thesis's r* when it exists, else the exact optimum.
    pub fn recommended_r(&self) -> f64 {
        self.r_star.unwrap_or(self.r_optimal).clamp(1e-6, 1.0)
    }
}

fn rate(eig: &[(f64, f64)], r: f64) -> f64 {
    eig.iter()
        .map(|&(re, im)| ((1.0 - r + r * re).powi(2) + (r * im).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

/// Prediction against outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisReport {
    /// The analysis on the observed shape (what is known before iterating).
    pub prior: ConvergenceAnalysis,
    /// The analysis at the recovered shape (converged runs only).
    pub posterior: Option<ConvergenceAnalysis>,
    /// Fixed point: the damping whose outcome was predicted.
    pub r: Option<f64>,
    /// Fixed point: predicted local rate at r (prior); < 1 predicts convergence.
    pub predicted_rate: Option<f64>,
    /// Fixed point: the prediction (rate < 1).
    pub predicted_converges: Option<bool>,
    /// Fixed point: whether the run's outcome agreed with the prediction.
    pub confirmed: Option<bool>,
    /// A sentence for humans.
    pub note: String,
}

impl AnalysisReport {
    /// Compares the prior's prediction for a run (solver, damping r) with its outcome.
    pub fn new(
        prior: ConvergenceAnalysis,
        posterior: Option<ConvergenceAnalysis>,
        status: &Status,
        solver: SolverKind,
        r: Option<f64>,
    ) -> Self {
        match (solver, r) {
            (SolverKind::FixedPoint, Some(r)) => {
                let rate = prior.rate(r);
                let pred = rate < 1.0;
                let ok = status.converged();
                let confirmed = pred == ok;
                let note = format!(
                    "fixed point with r = {r:.4}: predicted local rate {rate:.4} ({}), run {} — prediction {}",
                    if pred { "converges" } else { "diverges" },
                    status.name(),
                    if confirmed { "confirmed" } else { "NOT confirmed" }
                );
                AnalysisReport {
                    prior,
                    posterior,
                    r: Some(r),
                    predicted_rate: Some(rate),
                    predicted_converges: Some(pred),
                    confirmed: Some(confirmed),
                    note,
                }
            }
            _ => {
                let note = format!(
                    "Newton run ({}); the analysis predicts the fixed point {} at r = 1 (rate {:.4}) and recommends r = {:.4} (rate {:.4})",
                    status.name(),
                    if prior.converges_r1 { "converges" } else { "diverges" },
                    prior.spectral_radius,
                    prior.recommended_r(),
                    prior.rate(prior.recommended_r()),
                );
                AnalysisReport {
                    prior,
                    posterior,
                    r: None,
                    predicted_rate: None,
                    predicted_converges: None,
                    confirmed: None,
                    note,
                }
            }
        }
    }
}

struct Operator<'a> {
    sys: &'a System<'a>,
    chol: std::sync::Arc<Chol>,
    h: Vec<f64>,
}

impl Operator<'_> {
    /// s J_β v = K⁻¹ H v.
    fn apply(&self, v: &[f64]) -> Result<Vec<f64>, RestShapeError> {
        self.chol.solve(&self.sys.matvec(&self.h, v))
    }
}

/// The §3.5 analysis at Δ (free dofs).
pub(crate) fn analyze(
    sys: &System,
    delta: &[f64],
    material: &Material,
    settings: &RestShapeSettings,
) -> Result<ConvergenceAnalysis, RestShapeError> {
    let at = if delta.iter().all(|d| *d == 0.0) {
        "observed"
    } else {
        "recovered"
    };
    let x = sys.positions(delta);
    let k = sys.assemble_k(&x).map_err(|i| RestShapeError::Singular {
        reason: format!("analysis: element {} inverted", i.element),
    })?;
    let chol = sys.cholesky(&k)?.ok_or_else(|| RestShapeError::Singular {
        reason: "analysis: K not positive definite".into(),
    })?;
    let g = sys.restrict(&sys.load_vector(&x));
    let beta = chol.solve(&g)?;
    let h = sys
        .assemble_h(&x, &sys.extend(&beta))
        .map_err(|i| RestShapeError::Singular {
            reason: format!("analysis: element {} inverted", i.element),
        })?;
    let op = Operator { sys, chol, h };
    let n = sys.ndof();
    let s = material.density / material.youngs_modulus;

    let dense = if n <= settings.dense_eigen_limit.max(settings.norm_bound_limit) {
        Some(dense_matrix(&op, n)?)
    } else {
        None
    };
    let (eigenvalues, method) = match &dense {
        Some(a) if n <= settings.dense_eigen_limit => {
            let m = faer::MatRef::from_column_major_slice(a, n, n);
            let ev = m.eigenvalues().map_err(|e| RestShapeError::Factorization {
                reason: format!("dense eigenvalues: {e:?}"),
            })?;
            (
                ev.iter().map(|c| (c.re, c.im)).collect::<Vec<_>>(),
                "dense".to_string(),
            )
        }
        _ => {
            let m = settings.arnoldi_steps.min(n);
            (arnoldi(&op, n, m)?, format!("arnoldi({m})"))
        }
    };
    let re_min = eigenvalues
        .iter()
        .map(|e| e.0)
        .fold(f64::INFINITY, f64::min);
    let re_max = eigenvalues
        .iter()
        .map(|e| e.0)
        .fold(f64::NEG_INFINITY, f64::max);
    let max_abs_imag = eigenvalues.iter().map(|e| e.1.abs()).fold(0.0, f64::max);
    let spectral_radius = rate(&eigenvalues, 1.0);
    // Thesis §3.5.1 with μ = s λ: case 1 μ_max ≥ 1; case 2 μ_min ≥ −μ_max; case 3 otherwise.
    let (case, r_star, rate_star, r_max) = if re_max >= 1.0 {
        (1u8, None, None, None)
    } else if re_min >= -re_max {
        (2, Some(1.0), Some(re_max.max(-re_min)), None)
    } else {
        let rs = 2.0 / (2.0 - (re_min + re_max));
        let rate = (re_max - re_min) / (2.0 - (re_max + re_min));
        let rmax = if re_min <= -1.0 {
            Some(2.0 / (1.0 - re_min))
        } else {
            None
        };
        (3, Some(rs), Some(rate), rmax)
    };
    let (r_optimal, rate_at_r_optimal) = optimize_r(&eigenvalues);
    let norm_bounds = match &dense {
        Some(a) if n <= settings.norm_bound_limit => Some(NormBounds {
            one: norm_bound(a, n, s, true),
            inf: norm_bound(a, n, s, false),
        }),
        _ => None,
    };
    Ok(ConvergenceAnalysis {
        at: at.into(),
        s,
        method,
        dofs: n,
        lambda_min: re_min / s,
        lambda_max: re_max / s,
        max_abs_imag,
        spectral_radius,
        case,
        converges_r1: spectral_radius < 1.0,
        r_star,
        rate_at_r_star: rate_star,
        r_max,
        r_optimal,
        rate_at_r_optimal,
        norm_bounds,
        eigenvalues,
    })
}

/// Golden-section refinement of a grid search for min over r ∈ (0, 1] of the exact rate
/// (the rate is a maximum of convex functions of r, hence convex).
fn optimize_r(eig: &[(f64, f64)]) -> (f64, f64) {
    let f = |r: f64| rate(eig, r);
    let (mut a, mut b) = (1e-6, 1.0);
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..100 {
        let c = b - phi * (b - a);
        let d = a + phi * (b - a);
        if f(c) <= f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let r = 0.5 * (a + b);
    if f(1.0) <= f(r) {
        (1.0, f(1.0))
    } else {
        (r, f(r))
    }
}

/// s J_β as a dense column-major n×n matrix (n solves, in blocks).
fn dense_matrix(op: &Operator, n: usize) -> Result<Vec<f64>, RestShapeError> {
    let mut a = vec![0.0; n * n];
    const BLOCK: usize = 256;
    for j0 in (0..n).step_by(BLOCK) {
        let m = BLOCK.min(n - j0);
        let block = &mut a[j0 * n..(j0 + m) * n];
        for (k, col) in block.chunks_exact_mut(n).enumerate() {
            op.sys.column(&op.h, j0 + k, col);
        }
        op.chol.solve_block(block, n, m)?;
    }
    Ok(a)
}

fn norm_bound(a: &[f64], n: usize, s: f64, one_norm: bool) -> NormBound {
    // thesis scaling: A = J_β = (s J_β) / s
    let at = |i: usize, j: usize| a[j * n + i] / s;
    let mut amax = f64::NEG_INFINITY;
    let mut bmax: Option<f64> = None;
    for i in 0..n {
        let mut kappa = 0.0;
        for j in 0..n {
            if j != i {
                kappa += if one_norm { at(j, i) } else { at(i, j) }.abs();
            }
        }
        let aii = at(i, i);
        amax = amax.max(kappa + aii);
        if aii < 0.0 {
            let v = kappa - aii;
            bmax = Some(bmax.map_or(v, |b: f64| b.max(v)));
        }
    }
    let (sa, sb) = (s * amax, bmax.map(|b| s * b));
    let bound = |r: f64| {
        let mut g = r * (sa - 1.0) + 1.0;
        if let Some(sb) = sb {
            g = g.max(r * (sb + 1.0) - 1.0);
        }
        g
    };
    let (case, r_star) = if sa >= 1.0 {
        (1u8, None)
    } else {
        match sb {
            Some(sb) if sb > sa => (3, Some(2.0 / ((sb - sa) + 2.0))),
            _ => (2, Some(1.0)),
        }
    };
    NormBound {
        a: amax,
        b: bmax,
        case,
        r_star,
        bound_at_r_star: r_star.map(bound),
        bound_at_r1: bound(1.0),
    }
}

/// Ritz values of s J_β from an m-step Arnoldi process started from a fixed vector.
fn arnoldi(op: &Operator, n: usize, m: usize) -> Result<Vec<(f64, f64)>, RestShapeError> {
    // deterministic start vector with all components non-zero
    let mut v0: Vec<f64> = (0..n)
        .map(|i| 1.0 + 0.5 * ((i as f64 * 0.618_033_988_75).fract() - 0.5))
        .collect();
    let nv = norm(&v0);
    v0.iter_mut().for_each(|x| *x /= nv);
    let mut basis = vec![v0];
    let mut hess = vec![0.0; (m + 1) * m]; // column-major (m+1)×m
    let mut k = m;
    for j in 0..m {
        let mut w = op.apply(&basis[j])?;
        for _pass in 0..2 {
            for (i, q) in basis.iter().enumerate() {
                let c: f64 = w.iter().zip(q).map(|(a, b)| a * b).sum();
                hess[j * (m + 1) + i] += c;
                w.iter_mut().zip(q).for_each(|(a, b)| *a -= c * b);
            }
        }
        let hn = norm(&w);
        hess[j * (m + 1) + j + 1] = hn;
        let scale = hess[j * (m + 1)..j * (m + 1) + j + 1]
            .iter()
            .fold(0.0f64, |a, b| a.max(b.abs()));
        if !(hn > 1e-13 * scale.max(1e-300)) {
            k = j + 1; // invariant subspace: the Ritz values are exact eigenvalues
            break;
        }
        if j + 1 < m {
            w.iter_mut().for_each(|x| *x /= hn);
            basis.push(w);
        }
    }
    let mut h = vec![0.0; k * k];
    for j in 0..k {
        for i in 0..k {
            h[j * k + i] = hess[j * (m + 1) + i];
        }
    }
    let hm = faer::MatRef::from_column_major_slice(&h, k, k);
    let ev = hm
        .eigenvalues()
        .map_err(|e| RestShapeError::Factorization {
            reason: format!("Arnoldi Hessenberg eigenvalues: {e:?}"),
        })?;
    Ok(ev.iter().map(|c| (c.re, c.im)).collect())
}
