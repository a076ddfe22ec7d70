//! The elastic body seen by the contact engine, condensed onto its contact candidates.
//!
//! The body is any linear-elastic operator: a symmetric positive semi-definite stiffness `K`
//! (`D n × D n`, node-major dofs `D·node + axis`), reference node positions, Dirichlet-fixed
//! dofs (held at zero displacement), a reference load `f` (gravity per unit load factor λ),
//! and the candidate contact nodes. With `c` the free dofs of the candidates and `i` all other
//! free dofs, static condensation gives
//! `S = K_cc − K_ci K_ii⁻¹ K_ic`, `f̂ = f_c − K_ci K_ii⁻¹ f_i`, `κ = f_iᵀ K_ii⁻¹ f_i`
//! from ONE sparse Cholesky factorization of `K_ii`, kept for the whole run (it also recovers
//! the interior displacements `u_i = K_ii⁻¹ (λ f_i − K_ic u_c)`).
//!
//! A body with no fixed dof is *floating*: `K` has the rigid motions as its null space, `S`
//! has their restriction `N` (orthonormal, `m × 6` in 3D, `m × 3` in 2D), and `K_ii` stays
//! SPD as soon as the candidates include 3 non-collinear nodes (2 distinct nodes in 2D). We
//! keep `M = (S + β N Nᵀ)⁻¹` (β = tr S / m), which solves `S x = F` exactly for every
//! self-equilibrated `F` (`Nᵀ F = 0`) with `Nᵀ x = 0`; the rigid part of the motion is carried
//! separately by the contact constraints. No artificial pin is used.
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use nalgebra::SVector;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::ContactError;

/// A linear-elastic body: stiffness, geometry, constraints, load and contact candidates.
#[derive(Debug, Clone)]
pub struct ElasticBody<const D: usize> {
    /// Full symmetric stiffness `K` (`D n × D n`), node-major dofs (N/m).
    pub stiffness: SparseColMat<usize, f64>,
    /// Reference node positions (m).
    pub positions: Vec<SVector<f64, D>>,
    /// Dirichlet-fixed dofs (`D·node + axis`), held at zero displacement.
    pub fixed_dofs: Vec<usize>,
    /// Reference load per unit load factor λ (N), length `D n` (e.g. lumped gravity).
    pub load: Vec<f64>,
    /// Candidate contact nodes (node indices; sorted and deduplicated on condensation).
    pub candidates: Vec<usize>,
}

/// Serializable description of the elastic body for dumps (`K` as triplets).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyData {
    /// Number of dofs.
    pub n_dof: usize,
    /// Upper-and-lower triplets `(row, col, value)` of `K`.
    pub triplets: Vec<(usize, usize, f64)>,
}

/// `K` restricted/condensed onto the candidate dofs, with what is needed to go back.
pub struct Condensed<const D: usize> {
    /// Candidate nodes, sorted.
    pub nodes: Vec<usize>,
    /// Condensed index of each candidate's axes (`None` for a fixed dof).
    pub dof: Vec<[Option<usize>; D]>,
    /// Reference positions of the candidates.
    pub x0: Vec<SVector<f64, D>>,
    /// Number of condensed dofs `m`.
    pub m: usize,
    /// Largest diagonal entry of the Schur complement `S` (N/m): the stiffness scale. `S`
    /// itself is kept only up to [`DENSE_SCHUR_MAX`] condensed dofs (above, it is applied
    /// from sparse data, [`Condensed::apply_schur`]).
    pub s_diag_max: f64,
    /// `M = (S + β N Nᵀ)⁻¹` (m × m), `S⁻¹` when not floating.
    pub minv: Mat<f64>,
    /// Rigid modes restricted to the candidates, orthonormal columns (m × r; r = 0 if pinned).
    pub modes: Mat<f64>,
    /// Condensed reference load `f̂` (per unit λ).
    pub fhat: Vec<f64>,
    /// `M f̂`.
    pub minv_fhat: Vec<f64>,
    /// `κ = f_iᵀ K_ii⁻¹ f_i` (J per unit λ²).
    pub kappa: f64,
    /// Whether the body has no fixed dof.
    pub floating: bool,
    n_dof: usize,
    global_c: Vec<usize>,
    global_i: Vec<usize>,
    llt: Option<faer::sparse::linalg::solvers::Llt<usize, f64>>,
    k_ic: Option<SparseColMat<usize, f64>>,
    k_cc: SparseColMat<usize, f64>,
    load_i: Vec<f64>,
    /// `S` itself (before the rigid-mode shift and the inversion), kept when `m ≤
    /// DENSE_SCHUR_MAX`: the equilibrium check of every accepted state applies it.
    s_dense: Option<Mat<f64>>,
    /// The full stiffness (kept for residual checks).
    pub stiffness: SparseColMat<usize, f64>,
    /// Reference load (full).
    pub load: Vec<f64>,
    /// All node positions.
    pub positions: Vec<SVector<f64, D>>,
}

/// Up to this many condensed dofs the Schur complement `S` is kept as a dense matrix (at most
/// 72 MB; `M` is as large): the engine checks the equilibrium `S u = λ f̂ + β e + R` of every
/// accepted state, and `S u` from sparse data costs a solve with the interior factor — on a
/// 51k-tet orange with 733 candidates (m = 2 199) that was 16 % of a whole pickup, the dense
/// product ~10× less work. Above the limit memory wins and `S u` stays sparse.
pub const DENSE_SCHUR_MAX: usize = 3000;

/// `y += α A v` for a sparse `A` (column-compressed).
fn sp_mul_add(a: &SparseColMat<usize, f64>, v: &[f64], alpha: f64, y: &mut [f64]) {
    let r = a.as_ref();
    let (cp, ri, val) = (r.symbolic().col_ptr(), r.symbolic().row_idx(), r.val());
    for (j, &vj) in v.iter().enumerate() {
        for p in cp[j]..cp[j + 1] {
            y[ri[p]] += alpha * val[p] * vj;
        }
    }
}

/// `out += α Aᵀ y` for a sparse `A` (column-compressed).
fn sp_mul_t_add(a: &SparseColMat<usize, f64>, y: &[f64], alpha: f64, out: &mut [f64]) {
    let r = a.as_ref();
    let (cp, ri, val) = (r.symbolic().col_ptr(), r.symbolic().row_idx(), r.val());
    for (j, o) in out.iter_mut().enumerate() {
        let mut acc = 0.0;
        for p in cp[j]..cp[j + 1] {
            acc += val[p] * y[ri[p]];
        }
        *o += alpha * acc;
    }
}

/// A full-length load condensed onto the candidates ([`Condensed::condense_load`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CondensedLoad {
    /// `ê = e_c − K_ci K_ii⁻¹ e_i` (length `m`).
    pub hat: Vec<f64>,
    /// `[κ_fe, κ_ee] = [f_iᵀ K_ii⁻¹ e_i, e_iᵀ K_ii⁻¹ e_i]` (J per unit load factors).
    pub kappa: [f64; 2],
}

/// Rigid modes of a point set (3D: 3 translations + 3 rotations; 2D: 2 + 1), as full-length
/// vectors over the nodes `pts` (`D` entries per point).
pub fn rigid_modes<const D: usize>(pts: &[SVector<f64, D>]) -> Vec<Vec<f64>> {
    let n = pts.len();
    let mut c = SVector::<f64, D>::zeros();
    for p in pts {
        c += p;
    }
    if n > 0 {
        c /= n as f64;
    }
    let mut out = Vec::new();
    for d in 0..D {
        let mut v = vec![0.0; D * n];
        for a in 0..n {
            v[D * a + d] = 1.0;
        }
        out.push(v);
    }
    if D == 2 {
        let mut v = vec![0.0; 2 * n];
        for (a, p) in pts.iter().enumerate() {
            let y = p - c;
            v[2 * a] = -y[1];
            v[2 * a + 1] = y[0];
        }
        out.push(v);
    } else if D == 3 {
        for axis in 0..3 {
            let mut v = vec![0.0; 3 * n];
            for (a, p) in pts.iter().enumerate() {
                let y = p - c;
                // ω = e_axis, v = ω × y.
                let (i, j, k) = (axis, (axis + 1) % 3, (axis + 2) % 3);
                v[3 * a + j] = -y[k];
                v[3 * a + k] = y[j];
                let _ = i;
            }
            out.push(v);
        }
    }
    out
}

/// Modified Gram–Schmidt (twice); returns the orthonormal set or the index of a dependent vector.
fn orthonormalize(mut vs: Vec<Vec<f64>>) -> Result<Vec<Vec<f64>>, usize> {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let norms0: Vec<f64> = vs.iter().map(|v| dot(v, v).sqrt()).collect();
    for k in 0..vs.len() {
        for _pass in 0..2 {
            for j in 0..k {
                let (head, tail) = vs.split_at_mut(k);
                let p = dot(&tail[0], &head[j]);
                for (x, y) in tail[0].iter_mut().zip(&head[j]) {
                    *x -= p * y;
                }
            }
        }
        let nk = dot(&vs[k], &vs[k]).sqrt();
        if nk <= 1e-10 * norms0[k].max(1e-300) {
            return Err(k);
        }
        for x in vs[k].iter_mut() {
            *x /= nk;
        }
    }
    Ok(vs)
}

impl<const D: usize> ElasticBody<D> {
    /// Builds a body from a stiffness given as triplets (e.g. hand-built springs).
    pub fn from_triplets(
        n_dof: usize,
        triplets: &[(usize, usize, f64)],
        positions: Vec<SVector<f64, D>>,
        fixed_dofs: Vec<usize>,
        load: Vec<f64>,
        candidates: Vec<usize>,
    ) -> Result<Self, ContactError> {
        for (k, &(i, j, v)) in triplets.iter().enumerate() {
            if i >= n_dof || j >= n_dof || !v.is_finite() {
                return Err(ContactError::InvalidInput {
                    reason: format!(
                        "stiffness triplet {k}: ({i}, {j}, {v}) out of range or not finite"
                    ),
                });
            }
        }
        let t: Vec<_> = triplets
            .iter()
            .map(|&(i, j, v)| Triplet::new(i, j, v))
            .collect();
        let k = SparseColMat::try_new_from_triplets(n_dof, n_dof, &t).map_err(|e| {
            ContactError::InvalidInput {
                reason: format!("stiffness triplets: {e:?}"),
            }
        })?;
        Ok(ElasticBody {
            stiffness: k,
            positions,
            fixed_dofs,
            load,
            candidates,
        })
    }

    /// Condenses the body onto its candidate dofs (one sparse Cholesky of `K_ii`).
    pub fn condense(&self) -> Result<Condensed<D>, ContactError> {
        let n = self.positions.len();
        let n_dof = D * n;
        let bad = |reason: String| Err(ContactError::InvalidInput { reason });
        if self.stiffness.nrows() != n_dof || self.stiffness.ncols() != n_dof {
            return bad(format!(
                "stiffness is {}×{}, expected {n_dof}×{n_dof} for {n} nodes in {D}D",
                self.stiffness.nrows(),
                self.stiffness.ncols()
            ));
        }
        if self.load.len() != n_dof {
            return bad(format!(
                "load has length {}, expected {n_dof}",
                self.load.len()
            ));
        }
        if let Some(k) = self.load.iter().position(|x| !x.is_finite()) {
            return bad(format!("load entry {k} is not finite"));
        }
        for (k, p) in self.positions.iter().enumerate() {
            if p.iter().any(|x| !x.is_finite()) {
                return bad(format!("node {k}: position is not finite"));
            }
        }
        let mut fixed = vec![false; n_dof];
        for &d in &self.fixed_dofs {
            if d >= n_dof {
                return bad(format!("fixed dof {d} out of range (n_dof = {n_dof})"));
            }
            fixed[d] = true;
        }
        let mut nodes = self.candidates.clone();
        nodes.sort_unstable();
        nodes.dedup();
        if nodes.is_empty() {
            return bad("no contact candidate nodes".into());
        }
        if let Some(&a) = nodes.iter().find(|&&a| a >= n) {
            return bad(format!("candidate node {a} out of range ({n} nodes)"));
        }
        let floating = self.fixed_dofs.is_empty();
        // Index maps.
        const NONE: usize = usize::MAX;
        let mut cmap = vec![NONE; n_dof];
        let mut dof = Vec::with_capacity(nodes.len());
        let mut global_c = Vec::new();
        for &a in &nodes {
            let mut e = [None; D];
            for (d, slot) in e.iter_mut().enumerate() {
                let g = D * a + d;
                if !fixed[g] {
                    cmap[g] = global_c.len();
                    *slot = Some(global_c.len());
                    global_c.push(g);
                }
            }
            dof.push(e);
        }
        let m = global_c.len();
        let mut imap = vec![NONE; n_dof];
        let mut global_i = Vec::new();
        for g in 0..n_dof {
            if !fixed[g] && cmap[g] == NONE {
                imap[g] = global_i.len();
                global_i.push(g);
            }
        }
        let ni = global_i.len();
        // Split K.
        let kref = self.stiffness.as_ref();
        let cp = kref.symbolic().col_ptr();
        let ri = kref.symbolic().row_idx();
        let vals = kref.val();
        let mut tcc = Vec::new();
        let mut tii = Vec::new();
        let mut tic = Vec::new();
        for j in 0..n_dof {
            for p in cp[j]..cp[j + 1] {
                let i = ri[p];
                let v = vals[p];
                if !v.is_finite() {
                    return bad(format!("stiffness entry ({i}, {j}) is not finite"));
                }
                match (
                    cmap[i] != NONE,
                    cmap[j] != NONE,
                    imap[i] != NONE,
                    imap[j] != NONE,
                ) {
                    (true, true, _, _) => tcc.push(Triplet::new(cmap[i], cmap[j], v)),
                    (_, _, true, true) => tii.push(Triplet::new(imap[i], imap[j], v)),
                    (false, true, true, _) => tic.push(Triplet::new(imap[i], cmap[j], v)),
                    _ => {}
                }
            }
        }
        let load_i: Vec<f64> = global_i.iter().map(|&g| self.load[g]).collect();
        let mut fhat: Vec<f64> = global_c.iter().map(|&g| self.load[g]).collect();
        let k_cc = SparseColMat::try_new_from_triplets(m, m, &tcc).map_err(|e| {
            ContactError::InvalidInput {
                reason: format!("K_cc: {e:?}"),
            }
        })?;
        // The one dense m × m buffer of the condensation: S, then S + β N Nᵀ, then its
        // Cholesky factor, then M. With the triangular inverse of the factor (a second
        // m × m buffer, freed before returning) the peak is 2 m² doubles, and only M is kept.
        let mut s = Mat::<f64>::zeros(m, m);
        {
            let r = k_cc.as_ref();
            let (cp, ri, v) = (r.symbolic().col_ptr(), r.symbolic().row_idx(), r.val());
            for j in 0..m {
                for p in cp[j]..cp[j + 1] {
                    s[(ri[p], j)] += v[p];
                }
            }
        }
        let mut kappa = 0.0;
        let (llt, k_ic) = if ni > 0 {
            let kii = SparseColMat::try_new_from_triplets(ni, ni, &tii).map_err(|e| {
                ContactError::InvalidInput {
                    reason: format!("K_ii: {e:?}"),
                }
            })?;
            let kic = SparseColMat::try_new_from_triplets(ni, m, &tic).map_err(|e| {
                ContactError::InvalidInput {
                    reason: format!("K_ic: {e:?}"),
                }
            })?;
            let llt = kii.sp_cholesky(Side::Lower).map_err(|e| ContactError::Singular {
                reason: format!(
                    "the stiffness with the candidate dofs removed is not positive definite ({e:?}): \
                     fix more dofs or add candidates (at least 3 non-collinear nodes for a floating body)"
                ),
            })?;
            // S[:, J] −= K_icᵀ K_ii⁻¹ K_ic[:, J] for column chunks J of S, each chunk written
            // in place by one task: no temporary beyond one ni × W block per task, and the
            // result does not depend on the thread count.
            let kicr = kic.as_ref();
            let kcp = kicr.symbolic().col_ptr();
            let kri = kicr.symbolic().row_idx();
            let kv = kicr.val();
            const W: usize = 128;
            s.as_mut()
                .par_col_chunks_mut(W)
                .enumerate()
                .for_each(|(c, mut sc)| {
                    let j0 = c * W;
                    let w = sc.ncols();
                    let mut x = Mat::<f64>::zeros(ni, w);
                    for jj in 0..w {
                        let j = j0 + jj;
                        for p in kcp[j]..kcp[j + 1] {
                            x[(kri[p], jj)] = kv[p];
                        }
                    }
                    llt.solve_in_place(x.as_mut());
                    for r in 0..m {
                        for p in kcp[r]..kcp[r + 1] {
                            let (i, v) = (kri[p], kv[p]);
                            for jj in 0..w {
                                sc[(r, jj)] -= v * x[(i, jj)];
                            }
                        }
                    }
                });
            // Condensed load.
            let mut y = Mat::<f64>::from_fn(ni, 1, |i, _| load_i[i]);
            llt.solve_in_place(y.as_mut());
            kappa = (0..ni).map(|i| load_i[i] * y[(i, 0)]).sum();
            sp_mul_t_add(&kic, y.col_as_slice(0), -1.0, &mut fhat);
            (Some(llt), Some(kic))
        } else {
            (None, None)
        };
        // Symmetrize (round-off).
        for j in 0..m {
            for i in 0..j {
                let v = 0.5 * (s[(i, j)] + s[(j, i)]);
                s[(i, j)] = v;
                s[(j, i)] = v;
            }
        }
        let x0: Vec<SVector<f64, D>> = nodes.iter().map(|&a| self.positions[a]).collect();
        let modes = if floating {
            let full = rigid_modes(&x0);
            let nm = full.len();
            let on = orthonormalize(full).map_err(|_| ContactError::Singular {
                reason: "floating body: the candidate nodes are collinear (or coincide), \
                         so they cannot carry all rigid motions"
                    .into(),
            })?;
            Mat::<f64>::from_fn(m, nm, |i, q| on[q][i])
        } else {
            Mat::<f64>::zeros(m, 0)
        };
        let s_diag_max = (0..m).fold(0.0f64, |a, i| a.max(s[(i, i)].abs()));
        let s_dense = (m <= DENSE_SCHUR_MAX).then(|| s.clone());
        if floating {
            // S + β N Nᵀ (β = tr S / m), a rank-r update in place.
            let beta = ((0..m).map(|i| s[(i, i)]).sum::<f64>() / m as f64).max(1e-300);
            let r = modes.ncols();
            for j in 0..m {
                for i in 0..m {
                    let mut acc = 0.0;
                    for q in 0..r {
                        acc += modes[(i, q)] * modes[(j, q)];
                    }
                    s[(i, j)] += beta * acc;
                }
            }
        }
        let minv = invert_spd_in_place(s).map_err(|e| ContactError::Singular {
            reason: format!(
                "condensed stiffness is not positive definite ({e}): the fixed dofs leave a \
                 rigid motion free (fix all or none of them)"
            ),
        })?;
        let minv_fhat: Vec<f64> = (0..m)
            .map(|i| (0..m).map(|j| minv[(i, j)] * fhat[j]).sum())
            .collect();
        Ok(Condensed {
            nodes,
            dof,
            x0,
            m,
            s_diag_max,
            minv,
            modes,
            fhat,
            minv_fhat,
            kappa,
            floating,
            n_dof,
            global_c,
            global_i,
            llt,
            k_ic,
            k_cc,
            load_i,
            s_dense,
            stiffness: self.stiffness.clone(),
            load: self.load.clone(),
            positions: self.positions.clone(),
        })
    }
}

/// The inverse of a symmetric positive definite matrix, from its Cholesky factor computed in
/// place: `A = L Lᵀ`, `L⁻¹` into a second buffer, then `A⁻¹ = L⁻ᵀ L⁻¹` into the first (its
/// lower triangle, mirrored). Peak: two n × n buffers (faer's `Llt::inverse` holds the input,
/// the factor, a scratch copy and the output: four).
fn invert_spd_in_place(mut a: Mat<f64>) -> Result<Mat<f64>, String> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::llt::factor;
    use faer::linalg::matmul::triangular::{matmul, BlockStructure};
    use faer::{Accum, Par};
    let n = a.nrows();
    if n == 0 {
        return Ok(a);
    }
    let par = Par::rayon(0);
    factor::cholesky_in_place(
        a.as_mut(),
        Default::default(),
        par,
        MemStack::new(&mut MemBuffer::new(
            factor::cholesky_in_place_scratch::<f64>(n, par, Default::default()),
        )),
        Default::default(),
    )
    .map_err(|e| format!("{e:?}"))?;
    let mut linv = Mat::<f64>::zeros(n, n);
    faer::linalg::triangular_inverse::invert_lower_triangular(linv.as_mut(), a.as_ref(), par);
    matmul(
        a.as_mut(),
        BlockStructure::TriangularLower,
        Accum::Replace,
        linv.transpose(),
        BlockStructure::TriangularUpper,
        linv.as_ref(),
        BlockStructure::TriangularLower,
        1.0,
        par,
    );
    drop(linv);
    for j in 0..n {
        for i in 0..j {
            a[(i, j)] = a[(j, i)];
        }
    }
    Ok(a)
}

impl<const D: usize> Condensed<D> {
    /// `S v` for a condensed vector `v`: the kept dense `S` (up to [`DENSE_SCHUR_MAX`]
    /// condensed dofs), else [`Condensed::apply_schur_sparse`].
    pub fn apply_schur(&self, v: &[f64]) -> Vec<f64> {
        let Some(s) = &self.s_dense else {
            return self.apply_schur_sparse(v);
        };
        let mut out = vec![0.0; self.m];
        for (j, &vj) in v.iter().enumerate() {
            if vj != 0.0 {
                for (o, sij) in out.iter_mut().zip(s.col_as_slice(j)) {
                    *o += sij * vj;
                }
            }
        }
        out
    }

    /// `S v` from sparse data, `K_cc v − K_ci K_ii⁻¹ K_ic v` (one solve with the interior
    /// factor), whatever the size.
    pub fn apply_schur_sparse(&self, v: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.m];
        sp_mul_add(&self.k_cc, v, 1.0, &mut out);
        if let (Some(llt), Some(kic)) = (&self.llt, &self.k_ic) {
            let mut y = Mat::<f64>::zeros(self.global_i.len(), 1);
            sp_mul_add(kic, v, 1.0, y.col_as_slice_mut(0));
            llt.solve_in_place(y.as_mut());
            sp_mul_t_add(kic, y.col_as_slice(0), -1.0, &mut out);
        }
        out
    }

    /// Number of candidates.
    pub fn n_candidates(&self) -> usize {
        self.nodes.len()
    }

    /// Number of rigid modes carried (0 when pinned).
    pub fn n_modes(&self) -> usize {
        self.modes.ncols()
    }

    /// Displacement of candidate `a` from a condensed vector (fixed axes read 0).
    pub fn node_vec(&self, v: &[f64], a: usize) -> SVector<f64, D> {
        let mut out = SVector::<f64, D>::zeros();
        for d in 0..D {
            if let Some(k) = self.dof[a][d] {
                out[d] = v[k];
            }
        }
        out
    }

    /// Full displacement vector (length `D n`) from the condensed one at load factor λ.
    pub fn recover(&self, u_c: &[f64], lambda: f64) -> Vec<f64> {
        self.recover_with(u_c, lambda, &[], 0.0)
    }

    /// [`Condensed::recover`] with a second full-length load `β e` on the body (see
    /// [`Condensed::condense_load`]); `e` empty: none.
    pub fn recover_with(&self, u_c: &[f64], lambda: f64, e: &[f64], beta: f64) -> Vec<f64> {
        let mut u = vec![0.0; self.n_dof];
        for (k, &g) in self.global_c.iter().enumerate() {
            u[g] = u_c[k];
        }
        if let (Some(llt), Some(kic)) = (&self.llt, &self.k_ic) {
            let ni = self.global_i.len();
            let mut rhs = Mat::<f64>::from_fn(ni, 1, |i, _| {
                let extra = if e.is_empty() {
                    0.0
                } else {
                    beta * e[self.global_i[i]]
                };
                lambda * self.load_i[i] + extra
            });
            sp_mul_add(kic, u_c, -1.0, rhs.col_as_slice_mut(0));
            let x = llt.solve(&rhs);
            for (k, &g) in self.global_i.iter().enumerate() {
                u[g] = x[(k, 0)];
            }
        }
        u
    }

    /// Condenses a second full-length load `e` (length `D n`, e.g. a body force) onto the
    /// candidates as the reference load is: `ê = e_c − K_ci K_ii⁻¹ e_i`, with the interior
    /// couplings `κ_fe = f_iᵀ K_ii⁻¹ e_i` and `κ_ee = e_iᵀ K_ii⁻¹ e_i` that the strain energy
    /// and the load work need (one sparse solve). A rigid motion `r` does the same work on
    /// `ê` at the candidates as on `e` over the whole body (`r_cᵀ ê = rᵀ e`, since
    /// `K r = 0`), so resultants and moments are preserved.
    pub fn condense_load(&self, e: &[f64]) -> Result<CondensedLoad, ContactError> {
        if e.len() != self.n_dof {
            return Err(ContactError::InvalidInput {
                reason: format!(
                    "body load has length {}, expected {} ({D} per node)",
                    e.len(),
                    self.n_dof
                ),
            });
        }
        if let Some(k) = e.iter().position(|x| !x.is_finite()) {
            return Err(ContactError::InvalidInput {
                reason: format!("body load entry {k} is not finite"),
            });
        }
        let mut hat: Vec<f64> = self.global_c.iter().map(|&g| e[g]).collect();
        let mut kappa = [0.0; 2];
        if let (Some(llt), Some(kic)) = (&self.llt, &self.k_ic) {
            let e_i: Vec<f64> = self.global_i.iter().map(|&g| e[g]).collect();
            let mut y = Mat::<f64>::from_fn(e_i.len(), 1, |i, _| e_i[i]);
            llt.solve_in_place(y.as_mut());
            kappa[0] = (0..e_i.len()).map(|i| self.load_i[i] * y[(i, 0)]).sum();
            kappa[1] = (0..e_i.len()).map(|i| e_i[i] * y[(i, 0)]).sum();
            sp_mul_t_add(kic, y.col_as_slice(0), -1.0, &mut hat);
        }
        Ok(CondensedLoad { hat, kappa })
    }

    /// Global dof of condensed index `k`.
    pub fn global_dof(&self, k: usize) -> usize {
        self.global_c[k]
    }

    /// Global dofs of the interior (non-candidate, free) part.
    pub fn interior_dofs(&self) -> &[usize] {
        &self.global_i
    }

    /// Number of global dofs.
    pub fn n_dof(&self) -> usize {
        self.n_dof
    }
}
