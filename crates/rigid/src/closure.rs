//! Force closure of frictional point contacts and the Ferrari–Canny ε quality.
//!
//! **Exact test** (Trinkle's formulation with the cones kept exact, so a second-order-cone
//! program instead of an LP): a grasp is force closure iff the grasp map G is onto the wrench
//! space and some internal force lies strictly inside every friction cone (Murray, Li &
//! Sastry 1994, Prop. 5.2). We solve
//!
//! ```text
//! maximize t  s.t.  G x = 0,  Σ f_n,i = 1,  μ_i f_n,i − ‖f_t,i‖ ≥ t  (f_n,i ≥ t if μ_i = 0)
//! ```
//!
//! and call the grasp force closure iff rank G = dim(wrench space) and t* > tol. t* (the
//! *internal-force margin*) is dimensionless.
//!
//! **Linearized test** (option): each cone is replaced by the inscribed pyramid with `k`
//! edges (2D: the two edges, exact); the grasp is force closure iff the primitive wrenches
//! span the wrench space and the origin is strictly inside their convex hull:
//! `max t s.t. Σ α_j w_j = 0, Σ α_j = 1, α_j ≥ t` (an LP). Inscribed pyramids make the test
//! conservative: linearized force closure implies exact force closure.
//!
//! **ε quality** (Ferrari & Canny 1992, the L1 variant): the radius of the largest ball about
//! the origin inside the convex hull of the primitive wrenches `(f, τ/L)` of unit normal
//! force on each cone edge. Computed exactly for the pyramids by enumerating the hull's
//! facets (every hyperplane through `m` primitive wrenches that leaves all on one side; `m` =
//! 3 in 2D, 6 in 3D): ε = the least facet offset. Written by hand because no
//! dependency-free d-dimensional hull crate is in the workspace, and the point sets here are
//! small (at most a few dozen points). In 2D the result is exact; in 3D the inscribed
//! pyramid gives a lower bound and the circumscribed one (μ / cos(π/k)) an upper bound on
//! the exact-cone ε, both reported.

use crate::conic::{Cone, Conic, SolverSettings};
use crate::model::{dot, ContactFrame};
use crate::optimal::{balance_rows, ForceStatus};
use crate::{GraspModel, RigidError};
use clarabel::solver::SolverStatus;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Which force-closure test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ClosureMethod {
    /// Exact friction cones (SOCP).
    #[default]
    Exact,
    /// Inscribed pyramids with `facets` edges per cone (LP).
    Linearized,
}

/// Settings of [`force_closure`] and [`epsilon_quality`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClosureSettings {
    /// The test (default: exact).
    pub method: ClosureMethod,
    /// Edges per linearized 3D cone, ≥ 3 (default: 8). 2D cones always have their 2 edges.
    pub facets: usize,
    /// Margin below which the grasp is not force closure (default: 1e-9).
    pub tol: f64,
    /// Conic solver tolerances (default: tol 1e-10, 200 iterations).
    pub solver: SolverSettings,
}

impl Default for ClosureSettings {
    fn default() -> Self {
        ClosureSettings {
            method: ClosureMethod::Exact,
            facets: 8,
            tol: 1e-9,
            solver: SolverSettings::default(),
        }
    }
}

impl ClosureSettings {
    /// Checks `facets ≥ 3`, `0 < tol < 1` and the solver settings.
    pub fn validate(&self) -> Result<(), RigidError> {
        if self.facets < 3 {
            return Err(RigidError::BadSetting {
                name: "facets".into(),
                reason: format!("must be ≥ 3, got {}", self.facets),
            });
        }
        if !(self.tol > 0.0 && self.tol < 1.0) {
            return Err(RigidError::BadSetting {
                name: "tol".into(),
                reason: format!("must be in (0, 1), got {}", self.tol),
            });
        }
        self.solver.validate()
    }
}

/// Result of [`force_closure`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ForceClosure {
    /// The verdict.
    pub force_closure: bool,
    /// Test used.
    pub method: ClosureMethod,
    /// Edges per cone of the linearized test (None for the exact one).
    pub facets: Option<usize>,
    /// Optimal margin t* (≤ 0 when not force closure; dimensionless).
    pub margin: f64,
    /// Rank of the grasp map (or of the primitive wrenches).
    pub rank: usize,
    /// Dimension of wrench space (3 or 6).
    pub wrench_dim: usize,
    /// Solver outcome (infeasible = no balanced internal force at all).
    pub status: ForceStatus,
    /// A certificate when force closure: an internal force per contact (global, Σ f_n = 1).
    pub internal_forces: Vec<Vec<f64>>,
}

/// Result of [`epsilon_quality`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpsilonQuality {
    /// ε of the inscribed pyramids (N per N of total normal force) — exact in 2D; 0 when the
    /// origin is not strictly inside the hull.
    pub epsilon: f64,
    /// ε of the circumscribed pyramids (an upper bound on the exact-cone ε); equal to
    /// `epsilon` in 2D.
    pub upper_bound: f64,
    /// Edges per cone used (2 in 2D).
    pub facets: usize,
    /// Number of primitive wrenches.
    pub primitive_wrenches: usize,
    /// Number of hull facets found (inscribed hull).
    pub hull_facets: usize,
    /// Characteristic length L (m) used for the torques.
    pub torque_length: f64,
}

/// Numerical rank of a set of column vectors.
fn rank_of(cols: &[Vec<f64>], m: usize) -> usize {
    if cols.is_empty() {
        return 0;
    }
    // The rank does not depend on the scale: divide by the largest entry first, so that huge
    // wrenches (μ = 1e308) do not overflow inside the SVD (whose NaN panicked).
    let amax = cols.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    if !(amax.is_finite() && amax > 0.0) {
        return 0;
    }
    let a = DMatrix::from_fn(m, cols.len(), |r, c| cols[c][r] / amax);
    let sv = a.singular_values();
    let smax = sv.max();
    sv.iter().filter(|&&s| s > 1e-9 * smax.max(1e-300)).count()
}

/// Unit edge directions of a contact's (inscribed) pyramid, normal component 1 before
/// normalization: `n + μ (cos θ_j t₁ + sin θ_j t₂)`, θ_j = 2πj/k; 2D: `n ± μ t`.
fn edges(c: &ContactFrame, k: usize, mu: f64) -> Vec<[f64; 3]> {
    if mu == 0.0 {
        return vec![c.normal];
    }
    let comb = |a: f64, b: f64| -> [f64; 3] {
        let mut v = c.normal;
        for i in 0..3 {
            v[i] += mu * (a * c.tangents[0][i] + b * c.tangents.get(1).map_or(0.0, |t| t[i]));
        }
        v
    };
    if c.tangents.len() == 1 {
        vec![comb(1.0, 0.0), comb(-1.0, 0.0)]
    } else {
        (0..k)
            .map(|j| {
                let th = 2.0 * std::f64::consts::PI * j as f64 / k as f64;
                comb(th.cos(), th.sin())
            })
            .collect()
    }
}

/// Primitive wrenches `(f, τ/L)` of unit normal force on each pyramid edge, with μ scaled by
/// `mu_factor` (1 inscribed, 1/cos(π/k) circumscribed).
pub fn primitive_wrenches(model: &GraspModel, facets: usize, mu_factor: f64) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    for c in &model.contacts {
        for e in edges(c, facets, c.mu * mu_factor) {
            let mut w = model.wrench_of(c.position, e);
            for v in w.iter_mut().skip(model.dim) {
                *v /= model.torque_length;
            }
            out.push(w);
        }
    }
    out
}

/// Force-closure test (module docs).
///
/// ```
/// use softgrasp_rigid::{force_closure, ClosureSettings, Contact2, GraspModel};
/// // Two antipodal fingers on a unit disc with μ = 0.3: force closure (Nguyen).
/// let c = [
///     Contact2 { position: [-1.0, 0.0], normal: [1.0, 0.0], mu: 0.3 },
///     Contact2 { position: [1.0, 0.0], normal: [-1.0, 0.0], mu: 0.3 },
/// ];
/// let r = force_closure(&GraspModel::planar(&c).unwrap(), &ClosureSettings::default()).unwrap();
/// assert!(r.force_closure);
/// ```
pub fn force_closure(
    model: &GraspModel,
    settings: &ClosureSettings,
) -> Result<ForceClosure, RigidError> {
    settings.validate()?;
    let m = model.wrench_dim();
    match settings.method {
        ClosureMethod::Exact => {
            let cols = model.grasp_columns(model.torque_length);
            let rank = rank_of(&cols, m);
            let nv = model.nvars();
            let t = nv;
            let mut cp = Conic::new(nv + 1);
            cp.q[t] = -1.0;
            let (mut rows, mut b, _) =
                balance_rows(&cols, m, &vec![0.0; m]).expect("b = 0 is in every range");
            let offs = model.offsets();
            rows.push(offs.iter().map(|&o| (o, 1.0)).collect());
            b.push(1.0);
            let k = rows.len();
            cp.push(rows, b, Cone::Zero(k));
            for (ci, c) in model.contacts.iter().enumerate() {
                let o = offs[ci];
                if c.mu > 0.0 {
                    let k = c.nvars();
                    let mut rows = vec![vec![(o, -c.mu), (t, 1.0)]];
                    for j in 1..k {
                        rows.push(vec![(o + j, -1.0)]);
                    }
                    cp.push(rows, vec![0.0; k], Cone::Soc(k));
                } else {
                    cp.push(vec![vec![(o, -1.0), (t, 1.0)]], vec![0.0], Cone::Nonneg(1));
                }
            }
            let r = cp.solve(&settings.solver)?;
            finish(model, settings, rank, r.status, r.x[t], &r.x[..nv], None)
        }
        ClosureMethod::Linearized => {
            let k = if model.dim == 2 { 2 } else { settings.facets };
            let w = primitive_wrenches(model, k, 1.0);
            let rank = rank_of(&w, m);
            let n = w.len();
            let t = n;
            let mut cp = Conic::new(n + 1);
            cp.q[t] = -1.0;
            let mut rows = vec![Vec::new(); m + 1];
            for (c, col) in w.iter().enumerate() {
                for (r, &v) in col.iter().enumerate() {
                    if v != 0.0 {
                        rows[r].push((c, v));
                    }
                }
                rows[m].push((c, 1.0));
            }
            let mut b = vec![0.0; m + 1];
            b[m] = 1.0;
            cp.push(rows, b, Cone::Zero(m + 1));
            let rows: Vec<_> = (0..n).map(|j| vec![(j, -1.0), (t, 1.0)]).collect();
            cp.push(rows, vec![0.0; n], Cone::Nonneg(n));
            let r = cp.solve(&settings.solver)?;
            // Convert edge weights into local components for the certificate.
            let mut x = Vec::new();
            let mut j = 0;
            for c in &model.contacts {
                let es = edges(c, k, c.mu);
                let mut f = [0.0; 3];
                for e in &es {
                    for a in 0..3 {
                        f[a] += r.x[j] * e[a];
                    }
                    j += 1;
                }
                x.push(dot(f, c.normal));
                if c.mu > 0.0 {
                    for tv in &c.tangents {
                        x.push(dot(f, *tv));
                    }
                }
            }
            finish(model, settings, rank, r.status, r.x[t], &x, Some(k))
        }
    }
}

fn finish(
    model: &GraspModel,
    settings: &ClosureSettings,
    rank: usize,
    status: SolverStatus,
    t: f64,
    x: &[f64],
    facets: Option<usize>,
) -> Result<ForceClosure, RigidError> {
    let m = model.wrench_dim();
    let st = match status {
        SolverStatus::Solved => ForceStatus::Optimal,
        SolverStatus::AlmostSolved => ForceStatus::Inaccurate,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            ForceStatus::Infeasible
        }
        _ => ForceStatus::SolverFailed,
    };
    let solved = matches!(st, ForceStatus::Optimal | ForceStatus::Inaccurate) && t.is_finite();
    let margin = if solved { t } else { 0.0 };
    let fc = solved && rank == m && margin > settings.tol;
    let internal_forces = if fc {
        model
            .global_forces(x)
            .iter()
            .map(|f| f[..model.dim].to_vec())
            .collect()
    } else {
        vec![]
    };
    Ok(ForceClosure {
        force_closure: fc,
        method: settings.method,
        facets,
        margin,
        rank,
        wrench_dim: m,
        status: st,
        internal_forces,
    })
}

/// Largest wrench dimension (3D).
const MAXM: usize = 6;

/// Unit normal and offset of the hyperplane through `m` points (rows of `p`), from the null
/// vector of the `(m−1) × m` matrix of differences `p_i − p_0` by Gauss–Jordan elimination
/// with full pivoting; `None` when the points are affinely dependent. Stack arrays only: this
/// runs C(N, m) times.
fn hyperplane(p: &[[f64; MAXM]], m: usize, scale: f64) -> Option<([f64; MAXM], f64)> {
    let r = m - 1;
    let mut a = [[0.0f64; MAXM]; MAXM];
    for i in 0..r {
        for j in 0..m {
            a[i][j] = p[i + 1][j] - p[0][j];
        }
    }
    let mut colperm = [0usize; MAXM];
    for (j, c) in colperm.iter_mut().enumerate() {
        *c = j;
    }
    for k in 0..r {
        let (mut bi, mut bj, mut bv) = (k, k, 0.0);
        for (i, row) in a.iter().enumerate().take(r).skip(k) {
            for (j, &v) in row.iter().enumerate().take(m).skip(k) {
                if v.abs() > bv {
                    bv = v.abs();
                    bi = i;
                    bj = j;
                }
            }
        }
        if bv <= 1e-10 * scale {
            return None;
        }
        a.swap(k, bi);
        for row in a.iter_mut().take(r) {
            row.swap(k, bj);
        }
        colperm.swap(k, bj);
        let pivot = a[k];
        for (i, row) in a.iter_mut().enumerate().take(r) {
            if i != k {
                let f = row[k] / pivot[k];
                if f != 0.0 {
                    for (x, q) in row[k..m].iter_mut().zip(&pivot[k..m]) {
                        *x -= f * q;
                    }
                }
            }
        }
    }
    // Reduced form: a[i][i] y_i + a[i][m−1] y_{m−1} = 0 with y_{m−1} = 1 (permuted columns).
    let mut nrm = [0.0f64; MAXM];
    nrm[colperm[m - 1]] = 1.0;
    for i in 0..r {
        nrm[colperm[i]] = -a[i][m - 1] / a[i][i];
    }
    let l = nrm[..m].iter().map(|v| v * v).sum::<f64>().sqrt();
    nrm[..m].iter_mut().for_each(|v| *v /= l);
    let off = (0..m).map(|j| nrm[j] * p[0][j]).sum::<f64>();
    Some((nrm, off))
}

/// Least facet offset of the convex hull of `pts` (negative when the origin is outside) and
/// the number of facets; `None` when the points do not span the space.
fn hull_min_offset(pts: &[Vec<f64>], m: usize) -> Result<Option<(f64, usize)>, RigidError> {
    let n = pts.len();
    if n < m + 1 || rank_of(pts, m) < m {
        return Ok(None);
    }
    // Guard the C(n, m) enumeration.
    let mut count: f64 = 1.0;
    for i in 0..m {
        count *= (n - i) as f64 / (i + 1) as f64;
    }
    if count > 2e7 {
        return Err(RigidError::BadSetting {
            name: "facets".into(),
            reason: format!(
                "{n} primitive wrenches give {count:.0} candidate facets; use fewer facets or contacts"
            ),
        });
    }
    let scale = pts
        .iter()
        .flat_map(|p| p.iter())
        .fold(0.0f64, |a, v| a.max(v.abs()))
        .max(1e-300);
    let tol = 1e-10 * scale;
    let flat: Vec<[f64; MAXM]> = pts
        .iter()
        .map(|p| {
            let mut q = [0.0; MAXM];
            q[..m].copy_from_slice(&p[..m]);
            q
        })
        .collect();
    let mut idx: Vec<usize> = (0..m).collect();
    let mut best = f64::INFINITY;
    let mut facets = 0;
    let mut sel = [[0.0f64; MAXM]; MAXM];
    loop {
        for (s, &i) in sel.iter_mut().zip(&idx) {
            *s = flat[i];
        }
        if let Some((nrm, off)) = hyperplane(&sel[..m], m, scale) {
            let (mut above, mut below) = (false, false);
            for p in &flat {
                let v = (0..m).map(|j| nrm[j] * p[j]).sum::<f64>() - off;
                above |= v > tol;
                below |= v < -tol;
                if above && below {
                    break;
                }
            }
            if !(above && below) {
                // All on one side: orient the normal outward (points below the plane).
                let off = if above { -off } else { off };
                facets += 1;
                best = best.min(off);
            }
        }
        // Next combination.
        let mut i = m;
        loop {
            if i == 0 {
                return Ok(Some((best, facets)));
            }
            i -= 1;
            if idx[i] < n - m + i {
                idx[i] += 1;
                for j in i + 1..m {
                    idx[j] = idx[j - 1] + 1;
                }
                break;
            }
        }
    }
}

/// The Ferrari–Canny ε (L1) quality of a grasp (module docs). `facets` is the number of
/// pyramid edges per 3D cone (ignored in 2D, where cones have exactly 2 edges).
///
/// ```
/// use softgrasp_rigid::{epsilon_quality, Contact2, GraspModel};
/// let mu = 0.5;
/// let c = [
///     Contact2 { position: [-1.0, 0.0], normal: [1.0, 0.0], mu },
///     Contact2 { position: [1.0, 0.0], normal: [-1.0, 0.0], mu },
/// ];
/// let e = epsilon_quality(&GraspModel::planar(&c).unwrap(), 8).unwrap();
/// assert!((e.epsilon - mu / (mu * mu + 2.0f64).sqrt()).abs() < 1e-12);
/// ```
pub fn epsilon_quality(model: &GraspModel, facets: usize) -> Result<EpsilonQuality, RigidError> {
    if facets < 3 {
        return Err(RigidError::BadSetting {
            name: "facets".into(),
            reason: format!("must be ≥ 3, got {facets}"),
        });
    }
    let m = model.wrench_dim();
    let k = if model.dim == 2 { 2 } else { facets };
    let inner = primitive_wrenches(model, k, 1.0);
    let (eps, nf) = match hull_min_offset(&inner, m)? {
        Some((e, nf)) => (e.max(0.0), nf),
        None => (0.0, 0),
    };
    let upper = if model.dim == 2 {
        eps
    } else {
        let f = 1.0 / (std::f64::consts::PI / k as f64).cos();
        let outer = primitive_wrenches(model, k, f);
        match hull_min_offset(&outer, m)? {
            Some((e, _)) => e.max(0.0),
            None => 0.0,
        }
    };
    Ok(EpsilonQuality {
        epsilon: eps,
        upper_bound: upper,
        facets: k,
        primitive_wrenches: inner.len(),
        hull_facets: nf,
        torque_length: model.torque_length,
    })
}
