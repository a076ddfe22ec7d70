//! Smoothed-aggregation algebraic multigrid (Vaněk, Mandel & Brezina 1996) for the reduced
//! elasticity stiffness, used as the preconditioner of [`super::pcg`].
//!
//! Setup, level by level, on `A` (level 0: `K_ff`) with its *near-null space* `B` (level 0:
//! the rigid-body modes restricted to the free dofs, `n × m`, m = 6 in 3D, 3 in 2D) and its
//! dof *blocks* (level 0: the free dofs of one node; coarser: the dofs of one aggregate):
//!
//! 1. **Strength of connection** between blocks `I ≠ J`: `‖A_IJ‖_F ≥ θ √(‖A_II‖_F ‖A_JJ‖_F)`
//!    ([`AmgSettings::strength_threshold`]; θ = 0 keeps every structural neighbour).
//! 2. **Greedy aggregation** of blocks in their order: (i) a block whose strong neighbours
//!    are all unaggregated forms an aggregate with them; (ii) a leftover block joins the
//!    pass-(i) aggregate of its strongest neighbour; (iii) what is still left forms
//!    aggregates with its unaggregated neighbours.
//! 3. **Tentative prolongator** `T`: per aggregate, a thin QR `B_a = Q_a R_a` (modified
//!    Gram–Schmidt with one re-orthogonalisation; a column whose remainder is below 1e-12 of
//!    the block's largest column is dropped — a rank-deficient aggregate, e.g. two nodes,
//!    which cannot carry the rotation about their axis). `T` is block diagonal with the
//!    blocks `Q_a` and the coarse near-null space is `B_c = R` stacked, so `T B_c = B`
//!    exactly (round-off only).
//! 4. **Prolongator smoothing** `P = (I − ω D⁻¹ A) T`, `ω = (4/3)/ρ(D⁻¹A)`, `D = diag(A)`,
//!    ρ from [`AmgSettings::power_iterations`] steps of the power method (Rayleigh quotient in
//!    the `D` inner product, which approaches ρ from below).
//! 5. **Galerkin coarse operator** `A_c = Pᵀ A P`, symmetrised to remove round-off asymmetry.
//!
//! Coarsening stops at [`AmgSettings::coarse_size`] dofs (or [`AmgSettings::max_levels`], or
//! when a level shrinks by less than 20 %); the coarsest level is solved by a dense Cholesky
//! factorization when it has at most [`DENSE_COARSE_LIMIT`] dofs, otherwise (coarsening
//! stalled early) approximately by symmetric Gauss–Seidel sweeps.
//!
//! The V-cycle smooths with `ν` forward Gauss–Seidel sweeps before the coarse correction and
//! `ν` backward sweeps after it, so the cycle is a symmetric positive definite operator, as
//! conjugate gradients need. Gauss–Seidel is sequential; products, transposes and the
//! Galerkin product run on the rayon pool split by rows, so the hierarchy and every cycle are
//! bit-identical whatever the number of threads.
//!
//! Why hand-written: no well-kept Rust crate provides smoothed aggregation for elasticity.
//! A docs.rs search (December 2026) finds AMG in young or broad toolkits (scirs2-sparse,
//! nalgebra-sparse-linalg, oxiphysics-fem, the GPU crate oxicuda-sparse) on their own matrix
//! types, aimed at scalar problems with the constant vector as near-null space; none takes
//! the six rigid-body modes with node blocks on faer matrices, as the 3D elasticity operator
//! needs (with only the constant, SA-AMG for elasticity loses its mesh independence).

use super::csr::{dot, CsrMatrix, Idx};
use crate::FemError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::{Conj, Mat, MatMut, Par};
use serde::{Deserialize, Serialize};

/// Largest coarsest level that is factorized densely (a dense Cholesky of this size takes
/// well under a second).
pub const DENSE_COARSE_LIMIT: usize = 3000;

/// Relative size below which a Gram–Schmidt remainder counts as zero (rank-deficient
/// aggregate).
const QR_DROP: f64 = 1e-12;

/// Settings of the multigrid hierarchy. Plain data; partial TOML/JSON fills the rest with
/// the defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AmgSettings {
    /// Strength-of-connection threshold θ ≥ 0 on the node blocks (default: 0, every
    /// structural neighbour is strong).
    pub strength_threshold: f64,
    /// Stop coarsening at or below this many dofs (default: 1000).
    pub coarse_size: usize,
    /// Most levels, the finest included (default: 12).
    pub max_levels: usize,
    /// Gauss–Seidel sweeps before and after the coarse correction (default: 1).
    pub sweeps: usize,
    /// Power-method steps for ρ(D⁻¹A) in the prolongator smoothing (default: 15).
    pub power_iterations: usize,
}

impl Default for AmgSettings {
    fn default() -> Self {
        AmgSettings {
            strength_threshold: 0.0,
            coarse_size: 1000,
            max_levels: 12,
            sweeps: 1,
            power_iterations: 15,
        }
    }
}

impl AmgSettings {
    /// Checks the ranges: θ finite and in [0, 1), coarse size ≥ 1, max levels ≥ 1,
    /// sweeps ≥ 1, power iterations ≥ 1.
    pub fn validate(&self) -> Result<(), FemError> {
        let bad = |reason: String| Err(FemError::InvalidInput { reason });
        if !(self.strength_threshold.is_finite() && (0.0..1.0).contains(&self.strength_threshold)) {
            return bad(format!(
                "AMG strength threshold {} must be in [0, 1)",
                self.strength_threshold
            ));
        }
        if self.coarse_size == 0 || self.max_levels == 0 {
            return bad("AMG coarse size and max levels must be at least 1".into());
        }
        if self.sweeps == 0 || self.power_iterations == 0 {
            return bad("AMG sweeps and power iterations must be at least 1".into());
        }
        Ok(())
    }
}

#[derive(Debug)]
struct Transfer {
    tentative: CsrMatrix,
    p: CsrMatrix,
    r: CsrMatrix,
    omega: f64,
}

#[derive(Debug)]
struct Level {
    a: CsrMatrix,
    inv_diag: Vec<f64>,
    nullspace: Vec<f64>,
    transfer: Option<Transfer>,
}

#[derive(Debug)]
enum Coarse {
    /// Dense Cholesky factor (lower triangle) of the coarsest matrix.
    Dense(Mat<f64>),
    /// Symmetric Gauss–Seidel sweeps (coarsening stalled above the dense limit).
    Sweeps(usize),
}

/// A smoothed-aggregation multigrid hierarchy; [`AmgHierarchy::apply`] is one V-cycle.
#[derive(Debug)]
pub struct AmgHierarchy {
    levels: Vec<Level>,
    coarse: Coarse,
    modes: usize,
    sweeps: usize,
}

fn invalid(reason: String) -> FemError {
    FemError::InvalidInput { reason }
}

impl AmgHierarchy {
    /// Builds the hierarchy for the symmetric positive definite `a` (n × n, both triangles
    /// stored) with dof blocks `blocks` (block `b` is dofs `blocks[b]..blocks[b+1]`; starts
    /// at 0, ends at n, increasing) and near-null space `nullspace` (`n × modes`, row-major:
    /// row `i` is `nullspace[modes·i..modes·(i+1)]`).
    ///
    /// Errors: inconsistent sizes, a non-positive or non-finite diagonal
    /// ([`FemError::InvalidInput`]); a coarsest matrix that is not positive definite
    /// ([`FemError::Singular`]: `a` is singular, e.g. a rigid motion left free).
    pub fn new(
        a: CsrMatrix,
        blocks: Vec<usize>,
        nullspace: Vec<f64>,
        modes: usize,
        settings: &AmgSettings,
    ) -> Result<Self, FemError> {
        settings.validate()?;
        let n = a.nrows();
        if a.ncols() != n {
            return Err(invalid(format!("AMG: matrix is {}×{}", n, a.ncols())));
        }
        if blocks.first() != Some(&0)
            || blocks.last() != Some(&n)
            || blocks.windows(2).any(|w| w[0] >= w[1]) && n > 0
        {
            return Err(invalid(
                "AMG: dof blocks must start at 0, end at the matrix size and increase".into(),
            ));
        }
        if modes == 0 || nullspace.len() != n * modes || nullspace.iter().any(|v| !v.is_finite()) {
            return Err(invalid(format!(
                "AMG: near-null space has {} entries, expected {n} × {modes} finite values",
                nullspace.len()
            )));
        }
        let mut levels = Vec::new();
        let (mut a, mut blocks, mut nullspace) = (a, blocks, nullspace);
        loop {
            let n = a.nrows();
            let inv_diag = inverse_diagonal(&a, levels.len())?;
            if n <= settings.coarse_size || levels.len() + 1 >= settings.max_levels {
                levels.push(Level {
                    a,
                    inv_diag,
                    nullspace,
                    transfer: None,
                });
                break;
            }
            let (agg_of, n_agg) = aggregate(&a, &blocks, settings.strength_threshold);
            let (t, bc, cblocks) = tentative(&blocks, &nullspace, modes, &agg_of, n_agg);
            let nc = t.ncols();
            if nc == 0 || 5 * nc > 4 * n {
                levels.push(Level {
                    a,
                    inv_diag,
                    nullspace,
                    transfer: None,
                });
                break;
            }
            let rho = spectral_radius(&a, &inv_diag, settings.power_iterations);
            let omega = if rho > 0.0 && rho.is_finite() {
                (4.0 / 3.0) / rho
            } else {
                0.0
            };
            let at = a.matmul(&t).map_err(invalid)?;
            let p = smooth_prolongator(&t, &at, &inv_diag, omega);
            drop(at);
            let r = p.transpose();
            let ap = a.matmul(&p).map_err(invalid)?;
            let ac = r.matmul(&ap).map_err(invalid)?.symmetrized();
            drop(ap);
            levels.push(Level {
                a,
                inv_diag,
                nullspace,
                transfer: Some(Transfer {
                    tentative: t,
                    p,
                    r,
                    omega,
                }),
            });
            a = ac;
            blocks = cblocks;
            nullspace = bc;
        }
        let last = levels.len() - 1;
        let coarse = {
            let a = &levels[last].a;
            if a.nrows() <= DENSE_COARSE_LIMIT {
                Coarse::Dense(dense_cholesky(a, last)?)
            } else {
                Coarse::Sweeps(4 * settings.sweeps)
            }
        };
        Ok(AmgHierarchy {
            levels,
            coarse,
            modes,
            sweeps: settings.sweeps,
        })
    }

    /// Number of levels, the finest (level 0) included.
    pub fn num_levels(&self) -> usize {
        self.levels.len()
    }

    /// Number of near-null-space vectors (6 in 3D, 3 in 2D).
    pub fn num_modes(&self) -> usize {
        self.modes
    }

    /// The operator of level `l` (level 0: the matrix given), `None` past the coarsest.
    pub fn matrix(&self, l: usize) -> Option<&CsrMatrix> {
        self.levels.get(l).map(|v| &v.a)
    }

    /// Near-null space of level `l`, row-major `n_l × num_modes()`.
    pub fn near_null_space(&self, l: usize) -> Option<&[f64]> {
        self.levels.get(l).map(|v| v.nullspace.as_slice())
    }

    /// Tentative prolongator from level `l + 1` to level `l` (`n_l × n_{l+1}`), `None` at the
    /// coarsest level.
    pub fn tentative_prolongator(&self, l: usize) -> Option<&CsrMatrix> {
        self.levels
            .get(l)
            .and_then(|v| v.transfer.as_ref())
            .map(|t| &t.tentative)
    }

    /// Smoothed prolongator from level `l + 1` to level `l`, `None` at the coarsest level.
    pub fn prolongator(&self, l: usize) -> Option<&CsrMatrix> {
        self.levels
            .get(l)
            .and_then(|v| v.transfer.as_ref())
            .map(|t| &t.p)
    }

    /// Damping `ω = (4/3)/ρ(D⁻¹A)` used to smooth the prolongator of level `l`.
    pub fn prolongator_damping(&self, l: usize) -> Option<f64> {
        self.levels
            .get(l)
            .and_then(|v| v.transfer.as_ref())
            .map(|t| t.omega)
    }

    /// Dofs per level, finest first.
    pub fn level_sizes(&self) -> Vec<usize> {
        self.levels.iter().map(|v| v.a.nrows()).collect()
    }

    /// Operator complexity `Σ_l nnz(A_l) / nnz(A_0)` (memory and work of a cycle relative
    /// to one fine mat-vec).
    pub fn operator_complexity(&self) -> f64 {
        let total: usize = self.levels.iter().map(|v| v.a.nnz()).sum();
        total as f64 / self.levels[0].a.nnz().max(1) as f64
    }

    /// Whether the coarsest level is solved exactly (dense Cholesky).
    pub fn coarsest_is_direct(&self) -> bool {
        matches!(self.coarse, Coarse::Dense(_))
    }

    /// One V-cycle `z ≈ A⁻¹ r` from a zero initial guess (symmetric positive definite in `r`).
    ///
    /// Errors: `r` of the wrong length.
    pub fn apply(&self, r: &[f64]) -> Result<Vec<f64>, FemError> {
        let n = self.levels[0].a.nrows();
        if r.len() != n {
            return Err(invalid(format!(
                "AMG: vector of {} entries for {n} dofs",
                r.len()
            )));
        }
        let mut z = vec![0.0; n];
        self.vcycle(0, r, &mut z);
        Ok(z)
    }

    /// V-cycle on level `l`; `x` must be zero on entry.
    pub(crate) fn vcycle(&self, l: usize, b: &[f64], x: &mut [f64]) {
        let lev = &self.levels[l];
        let Some(tr) = &lev.transfer else {
            match &self.coarse {
                Coarse::Dense(lf) => {
                    x.copy_from_slice(b);
                    let n = x.len();
                    let mut mem =
                        MemBuffer::new(llt::solve::solve_in_place_scratch::<f64>(n, 1, Par::Seq));
                    llt::solve::solve_in_place_with_conj(
                        lf.as_ref(),
                        Conj::No,
                        MatMut::from_column_major_slice_mut(x, n, 1),
                        Par::Seq,
                        MemStack::new(&mut mem),
                    );
                }
                Coarse::Sweeps(k) => {
                    for _ in 0..*k {
                        gauss_seidel(&lev.a, &lev.inv_diag, b, x, true);
                    }
                    for _ in 0..*k {
                        gauss_seidel(&lev.a, &lev.inv_diag, b, x, false);
                    }
                }
            }
            return;
        };
        for _ in 0..self.sweeps {
            gauss_seidel(&lev.a, &lev.inv_diag, b, x, true);
        }
        let n = b.len();
        let mut res = vec![0.0; n];
        lev.a.mul_vec_into(x, &mut res);
        for (ri, bi) in res.iter_mut().zip(b) {
            *ri = bi - *ri;
        }
        let nc = tr.r.nrows();
        let mut bc = vec![0.0; nc];
        tr.r.mul_vec_into(&res, &mut bc);
        let mut xc = vec![0.0; nc];
        self.vcycle(l + 1, &bc, &mut xc);
        tr.p.mul_vec_into(&xc, &mut res);
        for (xi, ci) in x.iter_mut().zip(&res) {
            *xi += ci;
        }
        for _ in 0..self.sweeps {
            gauss_seidel(&lev.a, &lev.inv_diag, b, x, false);
        }
    }
}

fn inverse_diagonal(a: &CsrMatrix, level: usize) -> Result<Vec<f64>, FemError> {
    let d = a.diagonal();
    if let Some(i) = d.iter().position(|v| !(*v > 0.0 && v.is_finite())) {
        return Err(invalid(format!(
            "AMG level {level}: diagonal entry {i} is {:e}, not positive",
            d[i]
        )));
    }
    Ok(d.iter().map(|v| 1.0 / v).collect())
}

/// One Gauss–Seidel sweep on `A x = b`, forward (rows ascending) or backward.
fn gauss_seidel(a: &CsrMatrix, inv_diag: &[f64], b: &[f64], x: &mut [f64], forward: bool) {
    let n = b.len();
    let step = |i: usize, x: &mut [f64]| {
        let (c, v) = a.row(i);
        let mut s = b[i];
        for (&j, &aij) in c.iter().zip(v) {
            s -= aij * x[j as usize];
        }
        x[i] += s * inv_diag[i];
    };
    if forward {
        for i in 0..n {
            step(i, x);
        }
    } else {
        for i in (0..n).rev() {
            step(i, x);
        }
    }
}

/// Aggregates of the blocks: `agg_of[block]` (every block gets one) and their number.
fn aggregate(a: &CsrMatrix, blocks: &[usize], theta: f64) -> (Vec<usize>, usize) {
    const NONE: usize = usize::MAX;
    let nb = blocks.len() - 1;
    let mut blk_of = vec![0usize; a.nrows()];
    for b in 0..nb {
        blk_of[blocks[b]..blocks[b + 1]].fill(b);
    }
    // Squared Frobenius norms of the block rows' couplings.
    let mut diag = vec![0.0; nb];
    for b in 0..nb {
        for i in blocks[b]..blocks[b + 1] {
            let (c, v) = a.row(i);
            for (&j, &x) in c.iter().zip(v) {
                if blk_of[j as usize] == b {
                    diag[b] += x * x;
                }
            }
        }
        diag[b] = diag[b].sqrt();
    }
    let mut adj_ptr = vec![0usize];
    let mut adj: Vec<(usize, f64)> = Vec::new();
    let mut acc = vec![0.0; nb];
    let mut mark = vec![NONE; nb];
    let mut touched = Vec::new();
    for b in 0..nb {
        touched.clear();
        for i in blocks[b]..blocks[b + 1] {
            let (c, v) = a.row(i);
            for (&j, &x) in c.iter().zip(v) {
                let bj = blk_of[j as usize];
                if bj == b {
                    continue;
                }
                if mark[bj] != b {
                    mark[bj] = b;
                    acc[bj] = 0.0;
                    touched.push(bj);
                }
                acc[bj] += x * x;
            }
        }
        touched.sort_unstable();
        for &bj in &touched {
            let s = acc[bj].sqrt();
            if s > 0.0 && s >= theta * (diag[b] * diag[bj]).sqrt() {
                adj.push((bj, s));
            }
        }
        adj_ptr.push(adj.len());
    }
    let nbrs = |b: usize| &adj[adj_ptr[b]..adj_ptr[b + 1]];
    let mut agg = vec![NONE; nb];
    let mut n_agg = 0;
    // Pass 1: a block with all strong neighbours free seeds an aggregate with them.
    for b in 0..nb {
        if agg[b] != NONE || nbrs(b).iter().any(|&(j, _)| agg[j] != NONE) {
            continue;
        }
        agg[b] = n_agg;
        for &(j, _) in nbrs(b) {
            agg[j] = n_agg;
        }
        n_agg += 1;
    }
    // Pass 2: join the pass-1 aggregate of the strongest neighbour.
    let pass1 = agg.clone();
    for b in 0..nb {
        if agg[b] != NONE {
            continue;
        }
        let mut best: Option<(usize, f64)> = None;
        for &(j, s) in nbrs(b) {
            // (`Option::is_none_or` is newer than the MSRV 1.80.)
            let stronger = match best {
                None => true,
                Some((_, b)) => s > b,
            };
            if pass1[j] != NONE && stronger {
                best = Some((pass1[j], s));
            }
        }
        if let Some((g, _)) = best {
            agg[b] = g;
        }
    }
    // Pass 3: what is left aggregates with its free neighbours (isolated blocks alone).
    for b in 0..nb {
        if agg[b] != NONE {
            continue;
        }
        agg[b] = n_agg;
        for &(j, _) in nbrs(b) {
            if agg[j] == NONE {
                agg[j] = n_agg;
            }
        }
        n_agg += 1;
    }
    (agg, n_agg)
}

/// Tentative prolongator `T` (fine dofs × coarse dofs), the coarse near-null space
/// (row-major) and the coarse dof blocks (one per aggregate).
fn tentative(
    blocks: &[usize],
    nullspace: &[f64],
    m: usize,
    agg_of: &[usize],
    n_agg: usize,
) -> (CsrMatrix, Vec<f64>, Vec<usize>) {
    let nb = blocks.len() - 1;
    let n = blocks[nb];
    // Members of each aggregate, blocks ascending (counting sort).
    let mut start = vec![0usize; n_agg + 1];
    for &g in agg_of {
        start[g + 1] += 1;
    }
    for g in 0..n_agg {
        start[g + 1] += start[g];
    }
    let mut fill = start.clone();
    let mut members = vec![0usize; nb];
    for (b, &g) in agg_of.iter().enumerate() {
        members[fill[g]] = b;
        fill[g] += 1;
    }
    // Per fine dof: first coarse column and the Q row (k values).
    let mut row_first = vec![0usize; n];
    let mut row_len = vec![0usize; n];
    let mut row_vals: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut bc = Vec::new();
    let mut cblocks = vec![0usize];
    let mut nc = 0usize;
    let mut dofs = Vec::new();
    for g in 0..n_agg {
        dofs.clear();
        for &b in &members[start[g]..start[g + 1]] {
            dofs.extend(blocks[b]..blocks[b + 1]);
        }
        let rows = dofs.len();
        // Column j of B_a: nullspace[m·dofs[r] + j].
        let col = |j: usize| -> Vec<f64> { dofs.iter().map(|&d| nullspace[m * d + j]).collect() };
        let scale = (0..m)
            .map(|j| col(j).iter().map(|x| x * x).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        let mut q: Vec<Vec<f64>> = Vec::new();
        let mut r = vec![vec![0.0; m]; m.min(rows)];
        for j in 0..m {
            let mut v = col(j);
            let mut coef = vec![0.0; q.len()];
            for _pass in 0..2 {
                for (i, qi) in q.iter().enumerate() {
                    let h: f64 = qi.iter().zip(&v).map(|(a, b)| a * b).sum();
                    coef[i] += h;
                    for (vk, qk) in v.iter_mut().zip(qi) {
                        *vk -= h * qk;
                    }
                }
            }
            for (i, c) in coef.iter().enumerate() {
                r[i][j] = *c;
            }
            let nv = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if q.len() < rows && nv > QR_DROP * scale && nv > 0.0 {
                r[q.len()][j] = nv;
                q.push(v.iter().map(|x| x / nv).collect());
            }
        }
        let k = q.len();
        for (rloc, &d) in dofs.iter().enumerate() {
            row_first[d] = nc;
            row_len[d] = k;
            row_vals[d] = q.iter().map(|qi| qi[rloc]).collect();
        }
        for row in r.iter().take(k) {
            bc.extend_from_slice(row);
        }
        if k > 0 {
            nc += k;
            cblocks.push(nc);
        }
    }
    let mut ptr = Vec::with_capacity(n + 1);
    ptr.push(0);
    let mut cols = Vec::with_capacity(n * m);
    let mut vals = Vec::with_capacity(n * m);
    for d in 0..n {
        cols.extend((row_first[d]..row_first[d] + row_len[d]).map(|j| j as Idx));
        vals.extend_from_slice(&row_vals[d]);
        ptr.push(cols.len());
    }
    let t = CsrMatrix::new(n, nc, ptr, cols, vals)
        .unwrap_or_else(|e| unreachable!("tentative prolongator is well formed: {e}"));
    (t, bc, cblocks)
}

/// Deterministic pseudo-random start vector in [-1, 1] (SplitMix64 of the index).
fn start_vector(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let mut z = (i as u64).wrapping_add(0x9e37_79b9_7f4a_7c15);
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
        .collect()
}

/// ρ(D⁻¹A) by the power method with the Rayleigh quotient `xᵀAx / xᵀDx` (a lower bound).
fn spectral_radius(a: &CsrMatrix, inv_diag: &[f64], iters: usize) -> f64 {
    let n = a.nrows();
    let mut x = start_vector(n);
    let mut y = vec![0.0; n];
    let mut best: f64 = 0.0;
    for _ in 0..iters {
        a.mul_vec_into(&x, &mut y);
        let xax = dot(&x, &y);
        let xdx: f64 = x
            .iter()
            .zip(inv_diag)
            .map(|(xi, di)| xi * xi / di)
            .sum::<f64>();
        if xdx > 0.0 {
            best = best.max(xax / xdx);
        }
        for (yi, di) in y.iter_mut().zip(inv_diag) {
            *yi *= di;
        }
        let ny = dot(&y, &y).sqrt();
        if !(ny > 0.0 && ny.is_finite()) {
            break;
        }
        for (xi, yi) in x.iter_mut().zip(&y) {
            *xi = yi / ny;
        }
    }
    best
}

/// `P = T − ω D⁻¹ (A T)`; the pattern of `A T` contains that of `T` (A has its diagonal).
fn smooth_prolongator(t: &CsrMatrix, at: &CsrMatrix, inv_diag: &[f64], omega: f64) -> CsrMatrix {
    let n = t.nrows();
    let mut ptr = Vec::with_capacity(n + 1);
    ptr.push(0);
    let mut cols = Vec::with_capacity(at.nnz());
    let mut vals = Vec::with_capacity(at.nnz());
    for i in 0..n {
        let (tc, tv) = t.row(i);
        let (ac, av) = at.row(i);
        let f = omega * inv_diag[i];
        let (mut p, mut q) = (0, 0);
        while p < tc.len() || q < ac.len() {
            let jt = tc.get(p).copied().unwrap_or(Idx::MAX);
            let ja = ac.get(q).copied().unwrap_or(Idx::MAX);
            if jt == ja {
                cols.push(jt);
                vals.push(tv[p] - f * av[q]);
                p += 1;
                q += 1;
            } else if jt < ja {
                cols.push(jt);
                vals.push(tv[p]);
                p += 1;
            } else {
                cols.push(ja);
                vals.push(-f * av[q]);
                q += 1;
            }
        }
        ptr.push(cols.len());
    }
    CsrMatrix::new(n, t.ncols(), ptr, cols, vals)
        .unwrap_or_else(|e| unreachable!("smoothed prolongator is well formed: {e}"))
}

/// Dense Cholesky factor of the coarsest matrix (sequential: deterministic). A pivot below
/// 1e-12 of its diagonal entry counts as singular.
fn dense_cholesky(a: &CsrMatrix, level: usize) -> Result<Mat<f64>, FemError> {
    let n = a.nrows();
    let mut m = Mat::<f64>::zeros(n, n);
    for i in 0..n {
        let (c, v) = a.row(i);
        for (&j, &x) in c.iter().zip(v) {
            m[(i, j as usize)] = x;
        }
    }
    let diag: Vec<f64> = (0..n).map(|i| m[(i, i)]).collect();
    let mut mem = MemBuffer::new(llt::factor::cholesky_in_place_scratch::<f64>(
        n,
        Par::Seq,
        Default::default(),
    ));
    let singular = |what: String| FemError::Singular {
        reason: format!(
            "the multigrid's coarsest matrix (level {level}, {n} dofs) is {what}: the \
             reduced stiffness is singular to working precision (a rigid motion left free or a \
             part not connected to the fixed nodes)"
        ),
    };
    llt::factor::cholesky_in_place(
        m.as_mut(),
        Default::default(),
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    )
    .map_err(|_| singular("not positive definite".into()))?;
    for i in 0..n {
        let piv = m[(i, i)] * m[(i, i)];
        if piv.is_nan() || piv <= 1e-12 * diag[i] {
            return Err(singular(format!(
                "nearly singular (pivot {i} is {:.1e} of its diagonal)",
                piv / diag[i]
            )));
        }
    }
    // The factor is the lower triangle; clear the upper one so the solve never reads it.
    for j in 0..n {
        for i in 0..j {
            m[(i, j)] = 0.0;
        }
    }
    Ok(m)
}
