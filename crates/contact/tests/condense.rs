//! The condensation onto the contact candidates against a brute-force dense Schur complement
//! (nalgebra LU of the interior block): `S` applied from sparse data, `M = (S + β N Nᵀ)⁻¹`
//! from the in-place inverse, the condensed reference load and a condensed body load.
mod support;
use support::*;

use nalgebra::{DMatrix, DVector};
use softgrasp_contact::Condensed;
use softgrasp_fem::Material;

/// A 3 × 2 × 2-cell block (1 cm cells); `pinned`: the base z = 0 fixed; candidates: the top.
fn block(pinned: bool) -> softgrasp_contact::ElasticBody<3> {
    let xs: Vec<f64> = (0..=3).map(|i| 0.01 * i as f64).collect();
    let ys: Vec<f64> = (0..=2).map(|i| 0.01 * i as f64).collect();
    let mesh = box_tets(&xs, &ys, &ys);
    let mat = Material::new(1e5, 0.3, 1000.0).unwrap();
    body_from_mesh(
        &mesh,
        &mat,
        [0.0, 0.0, -9.8],
        |x| [pinned && x[2] == 0.0; 3],
        |x| x[2] >= 0.02 - 1e-12,
    )
}

/// The full stiffness as a dense matrix.
fn dense_stiffness(body: &softgrasp_contact::ElasticBody<3>) -> DMatrix<f64> {
    let n = body.stiffness.nrows();
    let mut k = DMatrix::<f64>::zeros(n, n);
    let r = body.stiffness.as_ref();
    let (cp, ri, v) = (r.symbolic().col_ptr(), r.symbolic().row_idx(), r.val());
    for j in 0..n {
        for p in cp[j]..cp[j + 1] {
            k[(ri[p], j)] += v[p];
        }
    }
    k
}

/// The dense free stiffness, the candidate and interior free dofs, and `S` by brute force.
fn brute(
    body: &softgrasp_contact::ElasticBody<3>,
    c: &Condensed<3>,
) -> (DMatrix<f64>, Vec<usize>, Vec<usize>) {
    let k = dense_stiffness(body);
    let cdofs: Vec<usize> = (0..c.m).map(|q| c.global_dof(q)).collect();
    let idofs = c.interior_dofs().to_vec();
    let pick = |rows: &[usize], cols: &[usize]| {
        DMatrix::from_fn(rows.len(), cols.len(), |i, j| k[(rows[i], cols[j])])
    };
    let kcc = pick(&cdofs, &cdofs);
    let kci = pick(&cdofs, &idofs);
    let kii = pick(&idofs, &idofs);
    let s = &kcc - &kci * kii.clone().lu().solve(&kci.transpose()).unwrap();
    (s, cdofs, idofs)
}

fn rel_max(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax()
}

#[test]
fn pinned_block_condenses_to_the_brute_force_schur_complement() {
    let body = block(true);
    let c = body.condense().unwrap();
    assert!(!c.floating);
    let (s, cdofs, idofs) = brute(&body, &c);
    let m = c.m;
    // S column by column, from the kept dense S (m is small) and from sparse data.
    assert!(m <= softgrasp_contact::condense::DENSE_SCHUR_MAX);
    for sparse in [false, true] {
        let mut s_app = DMatrix::<f64>::zeros(m, m);
        for j in 0..m {
            let mut e = vec![0.0; m];
            e[j] = 1.0;
            let col = if sparse {
                c.apply_schur_sparse(&e)
            } else {
                c.apply_schur(&e)
            };
            for i in 0..m {
                s_app[(i, j)] = col[i];
            }
        }
        let err = rel_max(&s_app, &s);
        assert!(err < 1e-12, "S (sparse: {sparse}): {err:e}");
    }
    let smax = (0..m).fold(0.0f64, |a, i| a.max(s[(i, i)].abs()));
    assert!((c.s_diag_max - smax).abs() <= 1e-12 * smax);
    // M = S⁻¹.
    let minv = DMatrix::from_fn(m, m, |i, j| c.minv[(i, j)]);
    let err = (&minv * &s - DMatrix::<f64>::identity(m, m)).amax();
    assert!(err < 1e-9, "M S − I: {err:e}");
    // Condensed load f̂ = f_c − K_ci K_ii⁻¹ f_i and its interior coupling κ.
    let k = dense_stiffness(&body);
    let kii = DMatrix::from_fn(idofs.len(), idofs.len(), |i, j| k[(idofs[i], idofs[j])]);
    let kci = DMatrix::from_fn(cdofs.len(), idofs.len(), |i, j| k[(cdofs[i], idofs[j])]);
    let fi = DVector::from_fn(idofs.len(), |i, _| body.load[idofs[i]]);
    let y = kii.lu().solve(&fi).unwrap();
    let fhat = DVector::from_fn(m, |i, _| body.load[cdofs[i]]) - &kci * &y;
    let df = (0..m).fold(0.0f64, |a, i| a.max((c.fhat[i] - fhat[i]).abs()));
    assert!(df <= 1e-12 * fhat.amax(), "f̂: {df:e}");
    let kappa = fi.dot(&y);
    assert!((c.kappa - kappa).abs() <= 1e-12 * kappa.abs());
    // A second load condenses the same way; gravity itself gives f̂ and κ back.
    let cl = c.condense_load(&body.load).unwrap();
    let d2 = (0..m).fold(0.0f64, |a, i| a.max((cl.hat[i] - c.fhat[i]).abs()));
    assert!(d2 <= 1e-14 * fhat.amax());
    assert!(
        (cl.kappa[0] - kappa).abs() <= 1e-12 * kappa
            && (cl.kappa[1] - kappa).abs() <= 1e-12 * kappa
    );
}

#[test]
fn floating_block_inverse_solves_every_self_equilibrated_load() {
    let body = block(false);
    let c = body.condense().unwrap();
    assert!(c.floating && c.n_modes() == 6);
    let (s, _, _) = brute(&body, &c);
    let m = c.m;
    let n = DMatrix::from_fn(m, 6, |i, q| c.modes[(i, q)]);
    // S N = 0: the rigid motions of the candidates cost no energy.
    assert!((&s * &n).amax() <= 1e-9 * s.amax());
    let minv = DMatrix::from_fn(m, m, |i, j| c.minv[(i, j)]);
    // A self-equilibrated load F (Nᵀ F = 0): S (M F) = F and Nᵀ M F = 0.
    let raw = DVector::from_fn(m, |i, _| ((i * 7919) % 13) as f64 - 6.0);
    let f = &raw - &n * (n.transpose() * &raw);
    let x = &minv * &f;
    assert!(
        (&s * &x - &f).amax() <= 1e-9 * f.amax(),
        "{:e}",
        (&s * &x - &f).amax()
    );
    assert!((n.transpose() * &x).amax() <= 1e-9 * x.amax());
}
