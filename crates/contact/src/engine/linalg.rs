//! Dense linear algebra of the engine's small systems: a sequential partial-pivoting LU with
//! its pivot ratio, the finiteness check of a solution, and Anderson mixing.
use faer::Mat;

use super::{Engine, SolveFail, Workspace};

/// A dense solution with the flag of a singular system, refused when not finite.
pub(super) fn finite_solution(x: Vec<f64>, singular: bool) -> Result<(Vec<f64>, bool), SolveFail> {
    if x.iter().all(|v| v.is_finite()) {
        Ok((x, singular))
    } else {
        Err(SolveFail::Inconsistent)
    }
}

/// Anderson mixing (type II) of a fixed-point history `(G(x_k), f_k = G(x_k) − x_k)`, oldest
/// first: `x_next = G_k − ΔG γ` with `γ = argmin |f_k − ΔF γ|` over the differences of
/// consecutive entries. `None` with fewer than two entries or an ill-conditioned least-squares
/// problem (the plain update is used then).
pub(super) fn anderson_mix(hist: &[(Vec<f64>, Vec<f64>)]) -> Option<Vec<f64>> {
    let k = hist.len();
    if k < 2 {
        return None;
    }
    let (gk, fk) = &hist[k - 1];
    let nd = k - 1;
    let df: Vec<Vec<f64>> = (0..nd)
        .map(|j| fk.iter().zip(&hist[j].1).map(|(a, b)| a - b).collect())
        .collect();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut ata = nalgebra::DMatrix::<f64>::zeros(nd, nd);
    let mut atb = nalgebra::DVector::<f64>::zeros(nd);
    for i in 0..nd {
        for j in 0..nd {
            ata[(i, j)] = dot(&df[i], &df[j]);
        }
        atb[i] = dot(&df[i], fk);
    }
    let scale = (0..nd).fold(0.0f64, |m, i| m.max(ata[(i, i)]));
    if !(scale > 0.0) {
        return None;
    }
    let svd = ata.clone().svd(true, true);
    if svd.singular_values.min() < 1e-12 * scale {
        return None;
    }
    let gamma = svd.solve(&atb, 0.0).ok()?;
    let mut x = gk.clone();
    for j in 0..nd {
        for (xi, (a, b)) in x.iter_mut().zip(gk.iter().zip(&hist[j].0)) {
            *xi -= gamma[j] * (a - b);
        }
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Solves `A x = b` by LU with partial pivoting, sequentially: the saddle systems have at most
/// a few hundred rows, where starting threads costs more than the factorization (measured: a
/// fifth of a frictional run went to thread hand-offs with faer's global parallelism). Returns
/// `x` and `min |Uᵢᵢ| / max |Uᵢᵢ|` (0 for a singular or non-finite factor).
pub(super) fn lu_solve_seq(a: &Mat<f64>, b: &[f64]) -> (Vec<f64>, f64) {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::lu::partial_pivoting::{factor, solve};
    let n = a.nrows();
    let par = faer::Par::Seq;
    let mut lu = a.clone();
    let mut fwd = vec![0usize; n];
    let mut bwd = vec![0usize; n];
    let (_, perm) = factor::lu_in_place(
        lu.as_mut(),
        &mut fwd,
        &mut bwd,
        par,
        MemStack::new(&mut MemBuffer::new(
            factor::lu_in_place_scratch::<usize, f64>(n, n, par, Default::default()),
        )),
        Default::default(),
    );
    let mut dmax: f64 = 0.0;
    let mut dmin = f64::INFINITY;
    for i in 0..n {
        let d = lu[(i, i)].abs();
        dmax = dmax.max(d);
        dmin = dmin.min(d);
    }
    let ratio = if dmax > 0.0 && dmax.is_finite() && dmin.is_finite() {
        dmin / dmax
    } else {
        0.0
    };
    let mut x = Mat::<f64>::from_fn(n, 1, |i, _| b[i]);
    if ratio > 0.0 {
        solve::solve_in_place_with_conj(
            lu.as_ref(),
            lu.as_ref(),
            perm,
            faer::Conj::No,
            x.as_mut(),
            par,
            MemStack::new(&mut MemBuffer::new(solve::solve_in_place_scratch::<
                usize,
                f64,
            >(n, 1, par))),
        );
    }
    ((0..n).map(|i| x[(i, 0)]).collect(), ratio)
}

impl<const D: usize> Engine<D> {
    /// Solves `A x = b` (partial-pivoting LU; a rank-deficient `A` gets the minimum-norm
    /// least-squares solution, accepted only when consistent, or always with `lsq`).
    pub(super) fn dense_solve(
        &self,
        ws: &mut Workspace,
        a_mat: &Mat<f64>,
        b: &[f64],
        lsq: bool,
    ) -> Result<Vec<f64>, SolveFail> {
        self.dense_solve_info(ws, a_mat, b, lsq).map(|(x, _)| x)
    }

    /// [`Self::dense_solve`], also saying whether `A` was treated as singular.
    pub(super) fn dense_solve_info(
        &self,
        ws: &mut Workspace,
        a_mat: &Mat<f64>,
        b: &[f64],
        lsq: bool,
    ) -> Result<(Vec<f64>, bool), SolveFail> {
        let n = a_mat.nrows();
        if n == 0 {
            return Ok((vec![], false));
        }
        let bm = Mat::<f64>::from_fn(n, 1, |i, _| b[i]);
        // Columns equilibrated to unit max norm: the unknowns mix forces, mode amplitudes and
        // angles, whose columns differ by orders of magnitude (an angle column scales with the
        // force of its node), so the pivot ratio then measures singularity, not units.
        let scale: Vec<f64> = (0..n)
            .map(|j| {
                let c = (0..n).fold(0.0f64, |m, i| m.max(a_mat[(i, j)].abs()));
                if c > 0.0 && c.is_finite() {
                    1.0 / c
                } else {
                    1.0
                }
            })
            .collect();
        let a_eq = Mat::<f64>::from_fn(n, n, |i, j| a_mat[(i, j)] * scale[j]);
        let (ys, ratio) = lu_solve_seq(&a_eq, b);
        let singular = !(ratio > self.settings.singular_pivot_ratio);
        let x = if !singular {
            Mat::<f64>::from_fn(n, 1, |i, _| ys[i] * scale[i])
        } else {
            if self.settings.trace {
                ws.trace.push(format!(
                    "   dense solve: singular ({n} rows, pivot ratio {ratio:e}), SVD"
                ));
            }
            let svd = a_mat.thin_svd().map_err(|_| SolveFail::Inconsistent)?;
            let x = svd.pseudoinverse() * &bm;
            if !lsq {
                let r = a_mat * &x - &bm;
                if !(r.norm_max() <= self.settings.min_norm_residual * bm.norm_max().max(1e-300)) {
                    return Err(SolveFail::Inconsistent);
                }
            }
            x
        };
        finite_solution((0..n).map(|i| x[(i, 0)]).collect(), singular)
    }
}
