//! Iterative solution of the reduced system `K_ff u_f = f_f − K_fc u_c` (thesis §3.2.1) by
//! preconditioned conjugate gradients, for meshes where the sparse Cholesky of
//! [`crate::solve::ReducedSystem`] grows too slow or too large (issue #13).
//!
//! - [`IterativeSystem`]: the same constrained system as `ReducedSystem` (same free dofs,
//!   same right-hand side, same reactions), solved by [`pcg`] with a smoothed-aggregation
//!   multigrid preconditioner ([`amg::AmgHierarchy`], near-null space: the rigid-body modes
//!   restricted to the free dofs) or a node-block Jacobi one.
//! - [`LinearSolver`]: `Auto` (direct below [`AUTO_CG_MIN_FREE_DOFS`] free dofs, CG above),
//!   `Direct`, `Cg`; [`LinearSolverSettings`] carries it with the CG settings.
//!
//! Convergence is measured by the *true* relative residual `‖f_f − K_ff u_f‖₂ / ‖f_f‖₂` of the
//! reduced system (recomputed, not the recurrence's), against [`CgSettings::rel_tol`] or, when
//! that is below what double precision can resolve for the problem, the residual's rounding
//! floor `ε ‖|K_ff||u_f| + |f_f|‖₂ / ‖f_f‖₂` (reported; see [`pcg`]); a solve that does not
//! reach it within [`CgSettings::max_iter`] iterations, or breaks down (a
//! non-positive curvature `pᵀKp` or `rᵀMr`, or a non-finite value), is an error
//! ([`FemError::NotConverged`]) naming the residual reached — never a silent result.
//!
//! Determinism: mat-vecs split by rows and dot products summed over fixed chunks in order
//! ([`csr`]), the multigrid setup and cycle likewise, Gauss–Seidel sequential: the iterates
//! are bit-identical whatever the number of threads.

pub mod amg;
pub mod csr;

use crate::solve::{zero_stiffness, FixedDofs};
use crate::FemError;
use amg::{AmgHierarchy, AmgSettings};
use csr::{dot, norm, CsrMatrix, Idx};
use faer::sparse::SparseColMat;
use serde::{Deserialize, Serialize};

/// Free-dof count from which [`LinearSolver::Auto`] uses conjugate gradients instead of the
/// sparse Cholesky: inside the measured crossover bracket of the least favourable shape
/// benched, a slender beam (10:1:1, clamped end: direct faster at 36k free dofs, CG at 61k);
/// cubes and columns cross over near 7 000 free dofs and CG is 2–3× faster there by 50k.
/// Measured with `cargo bench -p softgrasp-fem --bench cg_bench` (docs/benchmarks.md,
/// issue #13).
pub const AUTO_CG_MIN_FREE_DOFS: usize = 50_000;

/// Which linear solver a static solve uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LinearSolver {
    /// Sparse Cholesky below [`LinearSolverSettings::auto_cg_min_free_dofs`] free dofs, CG
    /// with multigrid at and above it.
    #[default]
    Auto,
    /// Sparse Cholesky ([`crate::solve::ReducedSystem`]).
    Direct,
    /// Preconditioned conjugate gradients ([`IterativeSystem`]).
    Cg,
}

impl std::str::FromStr for LinearSolver {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(LinearSolver::Auto),
            "direct" => Ok(LinearSolver::Direct),
            "cg" => Ok(LinearSolver::Cg),
            _ => Err(format!(
                "unknown linear solver \"{s}\" (expected auto, direct or cg)"
            )),
        }
    }
}

impl std::fmt::Display for LinearSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LinearSolver::Auto => "auto",
            LinearSolver::Direct => "direct",
            LinearSolver::Cg => "cg",
        })
    }
}

/// The preconditioner of the conjugate gradients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preconditioner {
    /// One smoothed-aggregation multigrid V-cycle ([`amg`]).
    #[default]
    Amg,
    /// Inverse of the node blocks of `K_ff` (3×3 in 3D): cheap to build, iteration count
    /// grows with the mesh size.
    BlockJacobi,
}

/// Settings of the preconditioned conjugate gradients.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CgSettings {
    /// Stop when the true relative residual `‖f_f − K_ff u_f‖ / ‖f_f‖` is at most this
    /// (default: 1e-10, which puts the displacement within about 1e-8 of the direct one).
    pub rel_tol: f64,
    /// Most iterations before [`FemError::NotConverged`] (default: 1000).
    pub max_iter: usize,
    /// The preconditioner (default: multigrid).
    pub preconditioner: Preconditioner,
    /// The multigrid's settings (default: [`AmgSettings::default`]).
    pub amg: AmgSettings,
}

impl Default for CgSettings {
    fn default() -> Self {
        CgSettings {
            rel_tol: 1e-10,
            max_iter: 1000,
            preconditioner: Preconditioner::Amg,
            amg: AmgSettings::default(),
        }
    }
}

impl CgSettings {
    /// Checks `0 < rel_tol < 1`, `max_iter ≥ 1` and the multigrid settings.
    pub fn validate(&self) -> Result<(), FemError> {
        if !(self.rel_tol > 0.0 && self.rel_tol < 1.0) {
            return Err(FemError::InvalidInput {
                reason: format!("CG relative tolerance {} must be in (0, 1)", self.rel_tol),
            });
        }
        if self.max_iter == 0 {
            return Err(FemError::InvalidInput {
                reason: "CG max iterations must be at least 1".into(),
            });
        }
        self.amg.validate()
    }
}

/// The linear-solver choice of a static solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LinearSolverSettings {
    /// Which solver (default: `Auto`).
    pub method: LinearSolver,
    /// Free dofs from which `Auto` picks CG (default: [`AUTO_CG_MIN_FREE_DOFS`]).
    pub auto_cg_min_free_dofs: usize,
    /// Settings of the CG path (default: [`CgSettings::default`]).
    pub cg: CgSettings,
}

impl Default for LinearSolverSettings {
    fn default() -> Self {
        LinearSolverSettings {
            method: LinearSolver::Auto,
            auto_cg_min_free_dofs: AUTO_CG_MIN_FREE_DOFS,
            cg: CgSettings::default(),
        }
    }
}

impl LinearSolverSettings {
    /// Settings with `method` and the defaults otherwise.
    pub fn with_method(method: LinearSolver) -> Self {
        LinearSolverSettings {
            method,
            ..Default::default()
        }
    }

    /// Checks the CG settings (also when the direct solver will run: a bad setting is a
    /// bad input either way).
    pub fn validate(&self) -> Result<(), FemError> {
        self.cg.validate()
    }

    /// The solver that runs for a system of `free_dofs` free dofs.
    pub fn resolve(&self, free_dofs: usize) -> SolveMethod {
        match self.method {
            LinearSolver::Direct => SolveMethod::Direct,
            LinearSolver::Cg => SolveMethod::Cg,
            LinearSolver::Auto if free_dofs >= self.auto_cg_min_free_dofs => SolveMethod::Cg,
            LinearSolver::Auto => SolveMethod::Direct,
        }
    }
}

/// The solver that actually ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SolveMethod {
    /// Sparse Cholesky.
    Direct,
    /// Preconditioned conjugate gradients.
    Cg,
}

/// What the linear solve did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearSolveInfo {
    /// The solver that ran.
    pub method: SolveMethod,
    /// CG iterations (`None` for the direct solver).
    pub iterations: Option<usize>,
    /// True relative residual `‖f_f − K_ff u_f‖ / ‖f_f‖` reached by CG (`None` for the direct
    /// solver).
    pub relative_residual: Option<f64>,
    /// Rounding floor of that residual, `ε ‖|K_ff||u_f| + |f_f|‖ / ‖f_f‖` ([`CgInfo`]); CG
    /// stops at `max(rel_tol, floor)` (`None` for the direct solver).
    pub residual_floor: Option<f64>,
}

/// Outcome of a converged [`pcg`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CgInfo {
    /// Iterations taken (0 when the initial guess already met the tolerance).
    pub iterations: usize,
    /// True relative residual `‖b − A x‖ / ‖b‖` at the end (0 for `b = 0`).
    pub relative_residual: f64,
    /// Rounding floor `ε ‖|A||x| + |b|‖ / ‖b‖` of that residual at the end: the residual was
    /// accepted when at most `max(rel_tol, rounding_floor)` (0 for `b = 0`).
    pub rounding_floor: f64,
}

/// Most residual replacements (the recurrence's residual met the tolerance, the true one
/// did not) before CG gives up: the attainable accuracy is then above the tolerance.
const MAX_REPLACEMENTS: usize = 8;

/// Preconditioned conjugate gradients for the symmetric positive definite `a`: solves
/// `a x = b` starting from the `x` given, `precond(r, z)` writing `z = M⁻¹ r` for a symmetric
/// positive definite `M`.
///
/// Convergence is declared on the recomputed residual `b − a x`: its relative norm must be at
/// most `rel_tol`, or at most its rounding floor `ε ‖|a||x| + |b|‖ / ‖b‖` when that is larger
/// (a tolerance below what double precision resolves for this problem: the computed residual
/// of any double-precision `x`, the exact solution rounded included, is of that size — on a
/// slender beam under its weight the floor is 2e-10…1e-9 and the Cholesky solution's own
/// residual half of it). When the recurrence's residual meets the target but the true one
/// does not, the iteration restarts from the true residual.
///
/// Errors: lengths that do not match ([`FemError::InvalidInput`]); no convergence within
/// `max_iter` iterations, or a breakdown ([`FemError::NotConverged`], with the residual
/// reached; `x` then holds the last iterate).
pub fn pcg(
    a: &CsrMatrix,
    b: &[f64],
    x: &mut [f64],
    mut precond: impl FnMut(&[f64], &mut [f64]),
    rel_tol: f64,
    max_iter: usize,
) -> Result<CgInfo, FemError> {
    let n = a.nrows();
    if a.ncols() != n || b.len() != n || x.len() != n {
        return Err(FemError::InvalidInput {
            reason: format!(
                "CG: matrix {}×{}, right-hand side {}, initial guess {}",
                n,
                a.ncols(),
                b.len(),
                x.len()
            ),
        });
    }
    let bn = norm(b);
    if bn == 0.0 {
        x.fill(0.0);
        return Ok(CgInfo {
            iterations: 0,
            relative_residual: 0.0,
            rounding_floor: 0.0,
        });
    }
    // The true residual and its rounding floor ε‖|A||x| + |b|‖/‖b‖: no double-precision x
    // (a direct solver's included) has a computed residual reliably below the floor.
    let mut absax = vec![0.0; n];
    let mut true_residual = |x: &[f64], r: &mut [f64]| -> (f64, f64) {
        a.mul_vec_into(x, r);
        a.abs_mul_vec_into(x, &mut absax);
        for ((ri, bi), ai) in r.iter_mut().zip(b).zip(absax.iter_mut()) {
            *ri = bi - *ri;
            *ai += bi.abs();
        }
        (norm(r) / bn, f64::EPSILON * norm(&absax) / bn)
    };
    let fail = |reason: String, iterations: usize, rel: f64| FemError::NotConverged {
        reason,
        iterations,
        relative_residual: rel,
        tolerance: rel_tol,
    };
    let mut r = vec![0.0; n];
    let (mut rel, mut floor) = true_residual(x, &mut r);
    if !rel.is_finite() {
        return Err(fail("the initial residual is not finite".into(), 0, rel));
    }
    if rel <= rel_tol.max(floor) {
        return Ok(CgInfo {
            iterations: 0,
            relative_residual: rel,
            rounding_floor: floor,
        });
    }
    // The recurrence's residual is checked against this; raised to the floor once known.
    let mut target = rel_tol;
    let mut z = vec![0.0; n];
    let mut q = vec![0.0; n];
    precond(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut replacements = 0;
    for it in 1..=max_iter {
        if !(rz > 0.0 && rz.is_finite()) {
            return Err(fail(
                format!("breakdown: rᵀM⁻¹r = {rz:e} (the preconditioner is not positive definite)"),
                it - 1,
                rel,
            ));
        }
        a.mul_vec_into(&p, &mut q);
        let pq = dot(&p, &q);
        if !(pq > 0.0 && pq.is_finite()) {
            return Err(fail(
                format!("breakdown: pᵀKp = {pq:e} (the matrix is not positive definite)"),
                it - 1,
                rel,
            ));
        }
        let alpha = rz / pq;
        for ((xi, ri), (pi, qi)) in x.iter_mut().zip(r.iter_mut()).zip(p.iter().zip(&q)) {
            *xi += alpha * pi;
            *ri -= alpha * qi;
        }
        rel = norm(&r) / bn;
        if rel <= target {
            (rel, floor) = true_residual(x, &mut r);
            if rel <= rel_tol.max(floor) {
                return Ok(CgInfo {
                    iterations: it,
                    relative_residual: rel,
                    rounding_floor: floor,
                });
            }
            target = rel_tol.max(floor);
            replacements += 1;
            if replacements > MAX_REPLACEMENTS {
                return Err(fail(
                    "stagnation: the true residual stays above the tolerance (attainable \
                     accuracy reached)"
                        .into(),
                    it,
                    rel,
                ));
            }
            precond(&r, &mut z);
            p.copy_from_slice(&z);
            rz = dot(&r, &z);
            continue;
        }
        precond(&r, &mut z);
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        for (pi, zi) in p.iter_mut().zip(&z) {
            *pi = zi + beta * *pi;
        }
    }
    let (rel, _) = true_residual(x, &mut r);
    Err(fail(
        format!("maximum of {max_iter} iterations reached"),
        max_iter,
        rel,
    ))
}

#[derive(Debug)]
enum Precond {
    Amg(AmgHierarchy),
    BlockJacobi {
        a: CsrMatrix,
        blocks: Vec<usize>,
        /// Dense inverses of the diagonal blocks, column-major, concatenated.
        inv: Vec<f64>,
    },
}

impl Precond {
    fn matrix(&self) -> &CsrMatrix {
        match self {
            Precond::Amg(h) => h
                .matrix(0)
                .unwrap_or_else(|| unreachable!("level 0 exists")),
            Precond::BlockJacobi { a, .. } => a,
        }
    }

    fn apply(&self, r: &[f64], z: &mut [f64]) {
        match self {
            Precond::Amg(h) => {
                z.fill(0.0);
                h.vcycle(0, r, z);
            }
            Precond::BlockJacobi { blocks, inv, .. } => {
                let mut off = 0;
                for w in blocks.windows(2) {
                    let (s, m) = (w[0], w[1] - w[0]);
                    for i in 0..m {
                        let mut v = 0.0;
                        for j in 0..m {
                            v += inv[off + j * m + i] * r[s + j];
                        }
                        z[s + i] = v;
                    }
                    off += m * m;
                }
            }
        }
    }
}

/// The constrained system `K_ff u_f = f_f − K_fc u_c` solved by preconditioned conjugate
/// gradients; the iterative counterpart of [`crate::solve::ReducedSystem`] (same free dofs,
/// right-hand side and reactions).
///
/// ```
/// use softgrasp_mesh::generate::{tensor_box, uniform_ticks};
/// use softgrasp_fem::{assembly::assemble_stiffness, gravity::lumped_gravity, Material};
/// use softgrasp_fem::iterative::{CgSettings, IterativeSystem};
/// use softgrasp_fem::solve::{FixedDofs, ReducedSystem};
/// let t = uniform_ticks(0.0, 0.1, 4);
/// let mesh = tensor_box(&t, &t, &t);
/// let m = Material::default();
/// let k = assemble_stiffness(&mesh, &m).unwrap();
/// let mut fixed = FixedDofs::for_mesh(&mesh);
/// fixed.fix_plane(2, 0.0, 1e-9).unwrap();
/// let g = lumped_gravity(&mesh, m.density, [0.0, 0.0, -9.8]);
/// let (u, info) = IterativeSystem::new(&k, &fixed, &CgSettings::default())
///     .unwrap()
///     .solve(&g)
///     .unwrap();
/// assert!(info.relative_residual <= 1e-10);
/// let ud = ReducedSystem::new(&k, &fixed).unwrap().solve(&g).unwrap();
/// let err = u.iter().zip(&ud).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
/// let big = ud.iter().map(|v| v.abs()).fold(0.0, f64::max);
/// assert!(err <= 1e-8 * big);
/// ```
#[derive(Debug)]
pub struct IterativeSystem {
    n: usize,
    fixed: FixedDofs,
    free: Vec<usize>,
    constrained: Vec<usize>,
    /// Rows of K at the constrained dofs (K symmetric: its columns), all n columns.
    kc: CsrMatrix,
    precond: Precond,
    settings: CgSettings,
}

impl IterativeSystem {
    /// Removes the prescribed dofs from the full symmetric `k` (as assembled by
    /// [`crate::assembly`]) and builds the preconditioner.
    ///
    /// Errors: size mismatch, a non-finite stiffness entry, invalid settings
    /// ([`FemError::InvalidInput`]); [`FemError::Singular`] when nothing is fixed, the
    /// constraints leave a rigid motion free (the reason names it), a dof has no stiffness, or
    /// the multigrid's coarsest matrix is singular.
    pub fn new(
        k: &SparseColMat<usize, f64>,
        fixed: &FixedDofs,
        settings: &CgSettings,
    ) -> Result<Self, FemError> {
        settings.validate()?;
        crate::solve::check_system(k, fixed)?;
        let n = k.nrows();
        let dim = fixed.dim();
        let free_motions = fixed.free_rigid_motions();
        if !free_motions.is_empty() {
            return Err(FemError::Singular {
                reason: format!(
                    "the fixed dofs leave {} rigid motion{} free ({}): fix more nodes, at \
                     least {} non-collinear ones, or more axes",
                    free_motions.len(),
                    if free_motions.len() == 1 { "" } else { "s" },
                    free_motions.join("; "),
                    if dim == 3 { "three" } else { "two" }
                ),
            });
        }
        let cp = k.symbolic().col_ptr();
        let ri = k.symbolic().row_idx();
        let kv = k.val();
        if let Some(p) = kv.iter().position(|v| !v.is_finite()) {
            let col = cp.partition_point(|&c| c <= p) - 1;
            return Err(FemError::InvalidInput {
                reason: format!(
                    "the stiffness overflows: entry {} at node {} axis {} is not finite; \
                     the Young's modulus (× the element size) is beyond double precision, use \
                     a smaller modulus or other units",
                    kv[p],
                    col / dim,
                    col % dim
                ),
            });
        }
        let free: Vec<usize> = (0..n).filter(|&d| !fixed.is_fixed(d)).collect();
        let constrained = fixed.fixed_dofs();
        let mut to_free = vec![usize::MAX; n];
        for (r, &d) in free.iter().enumerate() {
            to_free[d] = r;
        }
        // K symmetric: row d of K_ff = column d restricted to the free rows (ascending).
        let nf = free.len();
        let mut ptr = Vec::with_capacity(nf + 1);
        ptr.push(0);
        let mut cols = Vec::new();
        let mut vals = Vec::new();
        for &d in &free {
            let mut has_diag = false;
            for p in cp[d]..cp[d + 1] {
                let r = to_free[ri[p]];
                if r != usize::MAX {
                    if ri[p] == d {
                        has_diag = kv[p] > 0.0;
                    }
                    // (a wrapped index for > 2³² dofs is refused by `CsrMatrix::new`)
                    cols.push(r as Idx);
                    vals.push(kv[p]);
                }
            }
            if !has_diag {
                return Err(zero_stiffness(dim, d));
            }
            ptr.push(cols.len());
        }
        let kff = CsrMatrix::new(nf, nf, ptr, cols, vals).map_err(|e| FemError::InvalidInput {
            reason: format!("reduced stiffness: {e} (columns of K must have ascending rows)"),
        })?;
        let mut ptr = vec![0];
        let mut cols = Vec::new();
        let mut vals = Vec::new();
        for &c in &constrained {
            cols.extend(ri[cp[c]..cp[c + 1]].iter().map(|&r| r as Idx));
            vals.extend_from_slice(&kv[cp[c]..cp[c + 1]]);
            ptr.push(cols.len());
        }
        let kc = CsrMatrix::new(constrained.len(), n, ptr, cols, vals).map_err(|e| {
            FemError::InvalidInput {
                reason: format!("constrained rows of K: {e}"),
            }
        })?;
        // Node blocks of the free dofs.
        let mut blocks = vec![0usize];
        for r in 1..nf {
            if free[r] / dim != free[r - 1] / dim {
                blocks.push(r);
            }
        }
        if nf > 0 {
            blocks.push(nf);
        }
        let precond = match settings.preconditioner {
            Preconditioner::Amg => {
                let (modes, ns) = rigid_modes(fixed, &free);
                Precond::Amg(AmgHierarchy::new(kff, blocks, ns, modes, &settings.amg)?)
            }
            Preconditioner::BlockJacobi => {
                let inv = block_inverses(&kff, &blocks, dim)?;
                Precond::BlockJacobi {
                    a: kff,
                    blocks,
                    inv,
                }
            }
        };
        Ok(IterativeSystem {
            n,
            fixed: fixed.clone(),
            free,
            constrained,
            kc,
            precond,
            settings: settings.clone(),
        })
    }

    /// Number of dofs of the full system.
    pub fn num_dofs(&self) -> usize {
        self.n
    }

    /// The free dofs (ascending); reduced index `r` is full dof `free_dofs()[r]`.
    pub fn free_dofs(&self) -> &[usize] {
        &self.free
    }

    /// The reduced matrix `K_ff` (free dofs × free dofs).
    pub fn matrix(&self) -> &CsrMatrix {
        self.precond.matrix()
    }

    /// The multigrid hierarchy, when it is the preconditioner.
    pub fn amg(&self) -> Option<&AmgHierarchy> {
        match &self.precond {
            Precond::Amg(h) => Some(h),
            Precond::BlockJacobi { .. } => None,
        }
    }

    /// The settings this system was built with.
    pub fn settings(&self) -> &CgSettings {
        &self.settings
    }

    /// Solves `K_ff x = b` in reduced numbering from the initial guess in `x`.
    ///
    /// Errors as [`pcg`].
    pub fn solve_free(&self, b: &[f64], x: &mut [f64]) -> Result<CgInfo, FemError> {
        if let Some(i) = b.iter().position(|v| !v.is_finite()) {
            return Err(FemError::InvalidInput {
                reason: format!("reduced right-hand side entry {i} is {}", b[i]),
            });
        }
        pcg(
            self.matrix(),
            b,
            x,
            |r, z| self.precond.apply(r, z),
            self.settings.rel_tol,
            self.settings.max_iter,
        )
    }

    /// Solves `K u = f` for the full displacement `u` (m) given the full load `f` (N), with
    /// the prescribed dofs set to their values; the entries of `f` at prescribed dofs are
    /// ignored. Returns `u` and the iteration count and residual.
    ///
    /// Errors: a wrong length or non-finite load ([`FemError::InvalidInput`]);
    /// [`FemError::NotConverged`].
    pub fn solve(&self, f: &[f64]) -> Result<(Vec<f64>, CgInfo), FemError> {
        crate::solve::check_load(f, self.n)?;
        let mut u = vec![0.0; self.n];
        let mut kfc_uc = vec![0.0; self.n];
        for (jc, &c) in self.constrained.iter().enumerate() {
            let uc = self.fixed.value(c).unwrap_or(0.0);
            u[c] = uc;
            if uc != 0.0 {
                let (cols, vals) = self.kc.row(jc);
                for (&i, &v) in cols.iter().zip(vals) {
                    kfc_uc[i as usize] += v * uc;
                }
            }
        }
        let b: Vec<f64> = self.free.iter().map(|&d| f[d] - kfc_uc[d]).collect();
        let mut x = vec![0.0; b.len()];
        let info = self.solve_free(&b, &mut x)?;
        for (r, &d) in self.free.iter().enumerate() {
            u[d] = x[r];
        }
        Ok((u, info))
    }

    /// Reaction forces `r = K u − f` (N), full length, non-zero only at prescribed dofs.
    pub fn reactions(&self, u: &[f64], f: &[f64]) -> Result<Vec<f64>, FemError> {
        if u.len() != self.n || f.len() != self.n {
            return Err(FemError::InvalidInput {
                reason: format!(
                    "reactions: u has {} and f has {} entries, expected {}",
                    u.len(),
                    f.len(),
                    self.n
                ),
            });
        }
        let mut r = vec![0.0; self.n];
        for (jc, &c) in self.constrained.iter().enumerate() {
            let (cols, vals) = self.kc.row(jc);
            let s: f64 = cols
                .iter()
                .zip(vals)
                .map(|(&i, &v)| v * u[i as usize])
                .sum();
            r[c] = s - f[c];
        }
        Ok(r)
    }
}

/// Rigid-body modes at the free dofs, row-major `free.len() × modes`: translations and
/// rotations `ω × (p − c)/size` about the centroid `c` of the nodes (scaled by their largest
/// distance from it, so that every column is O(1)). Without node positions, translations
/// only.
pub fn rigid_modes(fixed: &FixedDofs, free: &[usize]) -> (usize, Vec<f64>) {
    let dim = fixed.dim();
    let Some(pos) = fixed.positions() else {
        let mut ns = vec![0.0; free.len() * dim];
        for (r, &d) in free.iter().enumerate() {
            ns[dim * r + d % dim] = 1.0;
        }
        return (dim, ns);
    };
    let nn = pos.len().max(1) as f64;
    let mut c = [0.0; 3];
    for p in pos {
        for k in 0..3 {
            c[k] += p[k] / nn;
        }
    }
    let size = pos
        .iter()
        .map(|p| ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let modes = if dim == 3 { 6 } else { 3 };
    let mut ns = vec![0.0; free.len() * modes];
    for (r, &d) in free.iter().enumerate() {
        let (node, axis) = (d / dim, d % dim);
        let q: Vec<f64> = (0..3).map(|k| (pos[node][k] - c[k]) / size).collect();
        let row = &mut ns[modes * r..modes * (r + 1)];
        row[axis] = 1.0;
        if dim == 3 {
            // (e_x × q, e_y × q, e_z × q)_axis
            let w = match axis {
                0 => [0.0, q[2], -q[1]],
                1 => [-q[2], 0.0, q[0]],
                _ => [q[1], -q[0], 0.0],
            };
            row[3..6].copy_from_slice(&w);
        } else {
            row[2] = if axis == 0 { -q[1] } else { q[0] };
        }
    }
    (modes, ns)
}

/// Inverses of the diagonal blocks of `a` (column-major, concatenated).
fn block_inverses(a: &CsrMatrix, blocks: &[usize], dim: usize) -> Result<Vec<f64>, FemError> {
    let mut inv = Vec::new();
    for w in blocks.windows(2) {
        let (s, m) = (w[0], w[1] - w[0]);
        let mut blk = nalgebra::DMatrix::<f64>::zeros(m, m);
        for i in 0..m {
            let (c, v) = a.row(s + i);
            for (&j, &x) in c.iter().zip(v) {
                let j = j as usize;
                if (s..s + m).contains(&j) {
                    blk[(i, j - s)] = x;
                }
            }
        }
        let Some(ch) = blk.cholesky() else {
            return Err(FemError::Singular {
                reason: format!(
                    "the stiffness block of reduced dofs {s}..{} is not positive definite (a \
                     node without stiffness along some axis; dim {dim})",
                    s + m
                ),
            });
        };
        inv.extend_from_slice(ch.inverse().as_slice());
    }
    Ok(inv)
}
