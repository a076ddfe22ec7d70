//! Constraint rows of the active contacts and the condensed saddle system built on them.

use super::*;

impl<const D: usize> Engine<D> {
    pub(super) fn rows_for(
        &self,
        st: &State<D>,
        a: usize,
        mode: Mode,
        geom: Option<&SlipGeom<D>>,
        vel: &[SVector<f64, D>],
        rows: &mut Vec<Row<D>>,
    ) {
        let zero = SVector::<f64, D>::zeros();
        match mode {
            Mode::Free => {}
            Mode::Stick { obstacle: k } => {
                let v = vel.get(k).copied().unwrap_or(zero);
                for d in 0..D {
                    if self.body.dof[a][d].is_none() {
                        continue;
                    }
                    let mut e = zero;
                    e[d] = 1.0;
                    rows.push(Row {
                        a,
                        g: e,
                        h: e,
                        target: st.contacts[a].anchor[d] + st.offsets[k][d],
                        rate: v[d],
                        stick_dof: self.body.dof[a][d],
                    });
                }
            }
            Mode::Slip { obstacle: k } => {
                let v = vel.get(k).copied().unwrap_or(zero);
                let g = geom.expect("slip geometry");
                let mu = self.obstacles[k].friction;
                rows.push(Row {
                    a,
                    g: g.n,
                    h: g.n - g.tau * mu,
                    target: g.n.dot(&(g.proj - self.body.x0[a])),
                    rate: g.n.dot(&v),
                    stick_dof: None,
                });
            }
        }
    }

    /// Geometry of slip nodes at the state (normal and projection at the current position,
    /// direction from the state).
    pub(super) fn state_geometry(&self, st: &State<D>) -> Vec<Option<SlipGeom<D>>> {
        (0..st.contacts.len())
            .map(|a| match st.contacts[a].mode {
                Mode::Slip { obstacle: k } => {
                    let x = self.position(st, a);
                    let o = &self.obstacles[k];
                    let n = o.normal(&x, &st.offsets[k]);
                    Some(SlipGeom {
                        n,
                        proj: o.project(&x, &st.offsets[k]),
                        tau: tangential(&st.contacts[a].slip_dir, &n),
                    })
                }
                _ => None,
            })
            .collect()
    }

    pub(super) fn build_rows(
        &self,
        st: &State<D>,
        geom: &[Option<SlipGeom<D>>],
        vel: &[SVector<f64, D>],
    ) -> Vec<Row<D>> {
        let mut rows = Vec::new();
        for a in 0..st.contacts.len() {
            self.rows_for(st, a, st.contacts[a].mode, geom[a].as_ref(), vel, &mut rows);
        }
        rows
    }

    /// Column of the saddle matrix for a force direction `h` at candidate `a`:
    /// `(G M h, Nᵀ h)` over the rows (length rows + modes).
    pub(super) fn saddle_column(
        &self,
        rows: &[Row<D>],
        a: usize,
        h: &SVector<f64, D>,
        out: &mut [f64],
    ) {
        let nc = rows.len();
        let minv = &self.body.minv;
        let modes = &self.body.modes;
        let dof = &self.body.dof;
        // (M h)_p = Σ_e M[p, q_e] h_e: columns q_e of M (contiguous) scaled by h_e; G reads
        // only the dofs of each row's node.
        let mut cols: [(&[f64], f64); D] = [(&[], 0.0); D];
        let mut nq = 0;
        for e in 0..D {
            if h[e] != 0.0 {
                if let Some(q) = dof[a][e] {
                    cols[nq] = (minv.col_as_slice(q), h[e]);
                    nq += 1;
                }
            }
        }
        for (i, ri) in rows.iter().enumerate() {
            let mut acc = 0.0;
            for d in 0..D {
                let gi = ri.g[d];
                if gi == 0.0 {
                    continue;
                }
                let Some(p) = dof[ri.a][d] else { continue };
                let mut mh = 0.0;
                for &(c, he) in &cols[..nq] {
                    mh += c[p] * he;
                }
                acc += gi * mh;
            }
            out[i] = acc;
        }
        for q in 0..self.body.n_modes() {
            let mut acc = 0.0;
            for e in 0..D {
                if let Some(p) = dof[a][e] {
                    acc += modes[(p, q)] * h[e];
                }
            }
            out[nc + q] = acc;
        }
    }

    /// The dense saddle matrix `[G M H, G N; Nᵀ H, 0]` of the rows.
    pub(super) fn saddle_matrix(&self, rows: &[Row<D>]) -> Mat<f64> {
        let nr = self.body.n_modes();
        let nc = rows.len();
        let n = nc + nr;
        let mut a_mat = Mat::<f64>::zeros(n, n);
        let mut col = vec![0.0; n];
        for (j, rj) in rows.iter().enumerate() {
            self.saddle_column(rows, rj.a, &rj.h, &mut col);
            for i in 0..n {
                a_mat[(i, j)] = col[i];
            }
        }
        let modes = &self.body.modes;
        for (i, ri) in rows.iter().enumerate() {
            for q in 0..nr {
                let mut acc = 0.0;
                for d in 0..D {
                    if let Some(p) = self.body.dof[ri.a][d] {
                        acc += ri.g[d] * modes[(p, q)];
                    }
                }
                a_mat[(i, nc + q)] = acc;
            }
        }
        a_mat
    }

    /// Right-hand side `(targets − G M F_ext, −Nᵀ F_ext)` and `M F_ext` for the load factors
    /// of `rhs`.
    pub(super) fn saddle_rhs(
        &self,
        st: &State<D>,
        rows: &[Row<D>],
        rhs: &Rhs,
    ) -> (Vec<f64>, Vec<f64>) {
        let nr = self.body.n_modes();
        let nc = rows.len();
        let m = self.body.m;
        let (lam, beta) = (rhs.lam, rhs.beta);
        let me = if beta != 0.0 {
            self.minv_vec(&st.extra_load)
        } else {
            vec![0.0; m]
        };
        let ul: Vec<f64> = (0..m)
            .map(|k| lam * self.body.minv_fhat[k] + beta * me[k])
            .collect();
        let mut b = vec![0.0; nc + nr];
        for (i, ri) in rows.iter().enumerate() {
            b[i] = rhs.targets[i] - ri.g.dot(&self.node_u(&ul, ri.a));
        }
        let modes = &self.body.modes;
        for q in 0..nr {
            let mut acc = 0.0;
            for k in 0..m {
                acc += modes[(k, q)] * (lam * self.body.fhat[k] + beta * st.extra_load[k]);
            }
            b[nc + q] = -acc;
        }
        (b, ul)
    }

    /// Displacement and forces from the saddle unknowns `x` (row multipliers, then mode
    /// amplitudes): `u = M F_ext + M Σ h_j x_j + N α`.
    pub(super) fn saddle_solution(
        &self,
        st: &State<D>,
        rows: &[Row<D>],
        x: &[f64],
        ul: &[f64],
    ) -> Result<Sol<D>, SolveFail> {
        let nc = rows.len();
        let m = self.body.m;
        let dof = &self.body.dof;
        let mut w = vec![0.0; m];
        let mut forces = vec![SVector::<f64, D>::zeros(); st.contacts.len()];
        for (j, rj) in rows.iter().enumerate() {
            let xj = x[j];
            if !xj.is_finite() {
                return Err(SolveFail::Inconsistent);
            }
            let mut f = rj.h * xj;
            for d in 0..D {
                match dof[rj.a][d] {
                    Some(p) => w[p] += f[d],
                    None => f[d] = 0.0,
                }
            }
            forces[rj.a] += f;
        }
        let mw = self.minv_vec(&w);
        let mut u: Vec<f64> = (0..m).map(|k| ul[k] + mw[k]).collect();
        for q in 0..self.body.n_modes() {
            let al = x[nc + q];
            if !al.is_finite() {
                return Err(SolveFail::Inconsistent);
            }
            for (k, uk) in u.iter_mut().enumerate() {
                *uk += self.body.modes[(k, q)] * al;
            }
        }
        Ok(Sol { u, forces })
    }
}
