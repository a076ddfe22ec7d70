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

    /// The columns of `M` (with their weights `h_e`) that `M h` at candidate `a` combines.
    fn m_columns<'m>(&'m self, a: usize, h: &SVector<f64, D>) -> ([(&'m [f64], f64); D], usize) {
        let minv = &self.body.minv;
        let dof = &self.body.dof;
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
        (cols, nq)
    }

    /// One entry `gᵀ (M h)` of the saddle matrix: row `ri`, the column's `M` columns `cols`
    /// (from [`Engine::m_columns`]; G reads only the dofs of the row's node).
    fn saddle_entry(&self, ri: &Row<D>, cols: &[(&[f64], f64)]) -> f64 {
        let dof = &self.body.dof;
        let mut acc = 0.0;
        for d in 0..D {
            let gi = ri.g[d];
            if gi == 0.0 {
                continue;
            }
            let Some(p) = dof[ri.a][d] else { continue };
            let mut mh = 0.0;
            for &(c, he) in cols {
                mh += c[p] * he;
            }
            acc += gi * mh;
        }
        acc
    }

    /// The dense saddle matrix `[G M H, G N; Nᵀ H, 0]` of the rows. Entries whose row and
    /// column are unchanged since the last matrix of this workspace are copied from it
    /// ([`SaddleCache`]; the same arithmetic, so the same bits).
    pub(super) fn saddle_matrix(&self, rows: &[Row<D>], ws: &mut Workspace) -> Mat<f64> {
        let nr = self.body.n_modes();
        let nc = rows.len();
        let n = nc + nr;
        let bits = |a: usize, v: &SVector<f64, D>| {
            let mut k = [0u64; 3];
            for d in 0..D {
                k[d] = v[d].to_bits();
            }
            (a, k)
        };
        let row_keys: Vec<_> = rows.iter().map(|r| bits(r.a, &r.g)).collect();
        let col_keys: Vec<_> = rows.iter().map(|r| bits(r.a, &r.h)).collect();
        let old = ws.saddle.take();
        // Old row index of each new row, old column index of each new column.
        let (old_row, old_col): (Vec<Option<usize>>, Vec<Option<usize>>) = match &old {
            Some(c) => (
                row_keys.iter().map(|k| c.rows.get(k).copied()).collect(),
                col_keys.iter().map(|k| c.cols.get(k).copied()).collect(),
            ),
            None => (vec![None; nc], vec![None; nc]),
        };
        let mut a_mat = Mat::<f64>::zeros(n, n);
        for (j, rj) in rows.iter().enumerate() {
            let (cols, nq) = self.m_columns(rj.a, &rj.h);
            let cols = &cols[..nq];
            let out = &mut a_mat.col_as_slice_mut(j)[..nc];
            match (old_col[j], &old) {
                (Some(oj), Some(c)) => {
                    let oc = c.matrix.col_as_slice(oj);
                    for (i, ri) in rows.iter().enumerate() {
                        out[i] = match old_row[i] {
                            Some(oi) => oc[oi],
                            None => self.saddle_entry(ri, cols),
                        };
                    }
                }
                _ => {
                    for (i, ri) in rows.iter().enumerate() {
                        out[i] = self.saddle_entry(ri, cols);
                    }
                }
            }
            let dof = &self.body.dof;
            let modes = &self.body.modes;
            for q in 0..nr {
                let mut acc = 0.0;
                for e in 0..D {
                    if let Some(p) = dof[rj.a][e] {
                        acc += modes[(p, q)] * rj.h[e];
                    }
                }
                a_mat[(nc + q, j)] = acc;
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
        ws.saddle = Some(SaddleCache {
            rows: row_keys
                .into_iter()
                .enumerate()
                .map(|(i, k)| (k, i))
                .collect(),
            cols: col_keys
                .into_iter()
                .enumerate()
                .map(|(j, k)| (k, j))
                .collect(),
            matrix: a_mat.clone(),
        });
        a_mat
    }

    /// Right-hand side `(targets − G M F_ext, −Nᵀ F_ext)` and `M F_ext` for the load factors
    /// of `rhs`.
    pub(super) fn saddle_rhs(
        &self,
        st: &State<D>,
        rows: &[Row<D>],
        rhs: &Rhs,
        ws: &mut Workspace,
    ) -> (Vec<f64>, Vec<f64>) {
        let ext = self.ext_load(st, rhs.lam, rhs.beta, ws);
        (self.saddle_rhs_ext(rows, &rhs.targets, &ext), ext.ul)
    }

    /// The parts of the right-hand side that depend on the load factors only, not on the
    /// rows: `M F_ext` (O(m²) with an extra load, once per extra load: the workspace keeps
    /// `M e`) and `−Nᵀ F_ext`.
    pub(super) fn ext_load(
        &self,
        st: &State<D>,
        lam: f64,
        beta: f64,
        ws: &mut Workspace,
    ) -> ExtLoad {
        let m = self.body.m;
        let me = if beta != 0.0 {
            match &ws.extra_minv {
                Some((e, me)) if *e == st.extra_load => me.clone(),
                _ => {
                    let me = self.minv_vec(&st.extra_load);
                    ws.extra_minv = Some((st.extra_load.clone(), me.clone()));
                    me
                }
            }
        } else {
            vec![0.0; m]
        };
        let ul: Vec<f64> = (0..m)
            .map(|k| lam * self.body.minv_fhat[k] + beta * me[k])
            .collect();
        let modes = &self.body.modes;
        let nb = (0..self.body.n_modes())
            .map(|q| {
                let mut acc = 0.0;
                for k in 0..m {
                    acc += modes[(k, q)] * (lam * self.body.fhat[k] + beta * st.extra_load[k]);
                }
                -acc
            })
            .collect();
        ExtLoad { ul, nb }
    }

    /// The right-hand side `(targets − G M F_ext, −Nᵀ F_ext)` of `rows` from [`ExtLoad`].
    pub(super) fn saddle_rhs_ext(
        &self,
        rows: &[Row<D>],
        targets: &[f64],
        ext: &ExtLoad,
    ) -> Vec<f64> {
        let mut b = Vec::with_capacity(rows.len() + ext.nb.len());
        for (ri, t) in rows.iter().zip(targets) {
            b.push(t - ri.g.dot(&self.node_u(&ext.ul, ri.a)));
        }
        b.extend_from_slice(&ext.nb);
        b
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacle::Shape;
    use nalgebra::Vector3;

    /// A 3 × 2 × 2-cell floating block (1 cm cells), its top and bottom nodes the candidates.
    fn engine() -> Engine<3> {
        let xs: Vec<f64> = (0..=3).map(|i| 0.01 * i as f64).collect();
        let ys: Vec<f64> = (0..=2).map(|i| 0.01 * i as f64).collect();
        let mesh = crate::block::box_tets(&xs, &ys, &ys);
        let mat = softgrasp_fem::Material::new(1e5, 0.3, 1000.0).unwrap();
        let body = crate::ElasticBody {
            stiffness: softgrasp_fem::assembly::assemble_stiffness(&mesh, &mat).unwrap(),
            load: softgrasp_fem::gravity::lumped_gravity(&mesh, mat.density, [0.0, 0.0, -9.8]),
            candidates: (0..mesh.nodes.len())
                .filter(|&i| mesh.nodes[i][2] == 0.0 || mesh.nodes[i][2] >= 0.02 - 1e-12)
                .collect(),
            positions: mesh
                .nodes
                .iter()
                .map(|p| Vector3::new(p[0], p[1], p[2]))
                .collect(),
            fixed_dofs: Vec::new(),
        };
        let table = Obstacle {
            name: "table".into(),
            shape: Shape::Plane {
                point: Vector3::zeros(),
                normal: Vector3::z(),
            },
            friction: 0.3,
            group: None,
        };
        Engine::new(body.condense().unwrap(), vec![table], Settings::default()).unwrap()
    }

    fn row(a: usize, g: [f64; 3], h: [f64; 3]) -> Row<3> {
        Row {
            a,
            g: Vector3::from(g),
            h: Vector3::from(h),
            target: 0.0,
            rate: 0.0,
            stick_dof: None,
        }
    }

    /// The saddle matrix built with a workspace holding another matrix (rows changed, one
    /// dropped, one added, order changed) is bit-identical to one built from scratch, and its
    /// entries are `gᵢᵀ M_{aᵢaⱼ} hⱼ` and the rigid modes.
    #[test]
    fn the_reused_saddle_matrix_is_the_fresh_one() {
        let eng = engine();
        let nslip = |a: usize, t: f64| row(a, [0.0, 0.0, 1.0], [-0.3 * t, -0.3 * (1.0 - t), 1.0]);
        let stick = |a: usize, d: usize| {
            let mut e = [0.0; 3];
            e[d] = 1.0;
            row(a, e, e)
        };
        let rows1 = vec![
            stick(0, 0),
            stick(0, 1),
            stick(0, 2),
            nslip(3, 0.2),
            nslip(5, 0.7),
        ];
        // Node 3's slip direction turned, node 5's row gone, node 7 new, order changed.
        let rows2 = vec![
            nslip(7, 0.5),
            stick(0, 0),
            nslip(3, 0.4),
            stick(0, 2),
            stick(0, 1),
        ];
        let mut ws = Workspace::default();
        let _ = eng.saddle_matrix(&rows1, &mut ws);
        let reused = eng.saddle_matrix(&rows2, &mut ws);
        let fresh = eng.saddle_matrix(&rows2, &mut Workspace::default());
        let n = rows2.len() + eng.body.n_modes();
        assert_eq!((reused.nrows(), reused.ncols()), (n, n));
        for i in 0..n {
            for j in 0..n {
                assert_eq!(
                    reused[(i, j)].to_bits(),
                    fresh[(i, j)].to_bits(),
                    "({i}, {j})"
                );
            }
        }
        let dof = &eng.body.dof;
        let scale = (0..eng.body.m).fold(0.0f64, |s, k| s.max(eng.body.minv[(k, k)]));
        for (i, ri) in rows2.iter().enumerate() {
            for (j, rj) in rows2.iter().enumerate() {
                let mut want = 0.0;
                for d in 0..3 {
                    for e in 0..3 {
                        if let (Some(p), Some(q)) = (dof[ri.a][d], dof[rj.a][e]) {
                            want += ri.g[d] * eng.body.minv[(p, q)] * rj.h[e];
                        }
                    }
                }
                assert!((reused[(i, j)] - want).abs() <= 1e-14 * scale, "({i}, {j})");
            }
            for q in 0..eng.body.n_modes() {
                let nq: f64 = (0..3)
                    .filter_map(|d| dof[ri.a][d].map(|p| ri.h[d] * eng.body.modes[(p, q)]))
                    .sum();
                assert!((reused[(rows2.len() + q, i)] - nq).abs() <= 1e-15);
            }
        }
    }
}
