//! The saddle solves: the linear system with its minimum-norm fallback, and the rate problem at a state.

use super::*;

impl<const D: usize> Engine<D> {
    /// Solves a system whose leading unknowns are the multipliers of `rows` (the saddle
    /// matrix, or the Newton Jacobian that borders it). Rows of sticking nodes have `g = h =
    /// e_d`, so their block is the principal submatrix `M_FF` of the SPD `M` on their dofs, the
    /// same for every solve while the stick set is: with many of them it is factored once
    /// (Cholesky, cached in the [`Workspace`] across the solves of a stage) and the rest solved by its Schur complement,
    /// `(J_VV − J_VF M_FF⁻¹ J_FV) z_V = b_V − J_VF M_FF⁻¹ b_F` (dense LU as in
    /// [`Self::dense_solve`]); otherwise, or when the Schur complement is singular, the whole
    /// system goes to [`Self::dense_solve_info`].
    pub(super) fn solve_system(
        &self,
        ws: &mut Workspace,
        a: &Mat<f64>,
        b: &[f64],
        lsq: bool,
        rows: &[Row<D>],
    ) -> Result<(Vec<f64>, bool), SolveFail> {
        use faer::linalg::matmul::matmul;
        use faer::linalg::triangular_solve::{
            solve_lower_triangular_in_place, solve_upper_triangular_in_place,
        };
        use faer::{Accum, Par};
        let n = a.nrows();
        let (fi, fd): (Vec<usize>, Vec<usize>) = rows
            .iter()
            .enumerate()
            .filter_map(|(j, r)| r.stick_dof.map(|p| (j, p)))
            .unzip();
        let nf = fi.len();
        // Below this size one LU of the whole system is as cheap.
        if nf < 48 || nf == n {
            return self.dense_solve_info(ws, a, b, lsq);
        }
        let mut is_f = vec![false; n];
        for &j in &fi {
            is_f[j] = true;
        }
        let vi: Vec<usize> = (0..n).filter(|&j| !is_f[j]).collect();
        let nv = vi.len();
        // Taken out of the workspace while in use (the solves below borrow the workspace) and
        // put back at the end.
        let mut cache = ws.stick_factor.take();
        if cache.as_ref().map(|(d, _)| d != &fd).unwrap_or(true) {
            let minv = &self.body.minv;
            let mut l = Mat::<f64>::from_fn(nf, nf, |i, j| minv[(fd[i], fd[j])]);
            use faer::dyn_stack::{MemBuffer, MemStack};
            use faer::linalg::cholesky::llt::factor;
            let ok = factor::cholesky_in_place(
                l.as_mut(),
                Default::default(),
                Par::Seq,
                MemStack::new(&mut MemBuffer::new(
                    factor::cholesky_in_place_scratch::<f64>(nf, Par::Seq, Default::default()),
                )),
                Default::default(),
            )
            .is_ok();
            if !ok {
                return self.dense_solve_info(ws, a, b, lsq);
            }
            cache = Some((fd.clone(), l));
        }
        let l = &cache.as_ref().expect("factor").1;
        let lref = l.as_ref();
        // Y = L⁻¹ J_FV, Z = L⁻¹ J_VFᵀ, y = L⁻¹ b_F.
        let mut yv = Mat::<f64>::from_fn(nf, nv + 1, |i, j| {
            if j < nv {
                a[(fi[i], vi[j])]
            } else {
                b[fi[i]]
            }
        });
        let mut z = Mat::<f64>::from_fn(nf, nv, |i, j| a[(vi[j], fi[i])]);
        solve_lower_triangular_in_place(lref, yv.as_mut(), Par::Seq);
        solve_lower_triangular_in_place(lref, z.as_mut(), Par::Seq);
        // Schur complement and its right-hand side in one product: [J_VV | b_V] − Zᵀ [Y | y].
        let mut sch = Mat::<f64>::from_fn(nv, nv + 1, |i, j| {
            if j < nv {
                a[(vi[i], vi[j])]
            } else {
                b[vi[i]]
            }
        });
        matmul(
            sch.as_mut(),
            Accum::Add,
            z.transpose(),
            yv.as_ref(),
            -1.0,
            Par::Seq,
        );
        let s_mat = Mat::<f64>::from_fn(nv, nv, |i, j| sch[(i, j)]);
        let s_rhs: Vec<f64> = (0..nv).map(|i| sch[(i, nv)]).collect();
        let (zv, singular) = self
            .dense_solve_info(ws, &s_mat, &s_rhs, false)
            .unwrap_or((vec![], true));
        if singular {
            ws.stick_factor = cache;
            return self.dense_solve_info(ws, a, b, lsq);
        }
        // z_F = L⁻ᵀ (y − Y z_V).
        let mut zf = Mat::<f64>::from_fn(nf, 1, |i, _| yv[(i, nv)]);
        let zvm = Mat::<f64>::from_fn(nv, 1, |i, _| zv[i]);
        matmul(
            zf.as_mut(),
            Accum::Add,
            yv.as_ref().subcols(0, nv),
            zvm.as_ref(),
            -1.0,
            Par::Seq,
        );
        solve_upper_triangular_in_place(lref.transpose(), zf.as_mut(), Par::Seq);
        let mut x = vec![0.0; n];
        for (k, &j) in fi.iter().enumerate() {
            x[j] = zf[(k, 0)];
        }
        for (k, &j) in vi.iter().enumerate() {
            x[j] = zv[k];
        }
        ws.stick_factor = cache;
        finite_solution(x, false)
    }

    /// Solves the saddle system of `rows` for one right-hand side.
    pub(super) fn solve(
        &self,
        st: &State<D>,
        rows: &[Row<D>],
        rhs: &Rhs,
        ws: &mut Workspace,
    ) -> Result<Sol<D>, SolveFail> {
        ws.solves += 1;
        let a_mat = self.saddle_matrix(rows, ws);
        let (b, ul) = self.saddle_rhs(st, rows, rhs, ws);
        let x = self.solve_system(ws, &a_mat, &b, false, rows)?.0;
        self.saddle_solution(st, rows, &x, &ul)
    }

    pub(super) fn rates(
        &self,
        st: &State<D>,
        stage: &Stage<D>,
        ws: &mut Workspace,
    ) -> Result<(Sol<D>, Vec<(usize, SVector<f64, D>)>), SolveFail> {
        let mut geom = self.state_geometry(st);
        // Fresh 3D slip nodes (zero force): their direction is an unknown of the rate problem.
        let tol_f = self.settings.force_tol * self.force_scale(st);
        let mut dir_nodes = Vec::new();
        if D == 3 {
            for (a, c) in st.contacts.iter().enumerate() {
                if let Mode::Slip { obstacle: k } = c.mode {
                    if self.obstacles[k].friction > 0.0 {
                        let n = geom[a].as_ref().expect("slip").n;
                        if c.force.dot(&n) <= tol_f {
                            dir_nodes.push(a);
                        }
                    }
                }
            }
        }
        let mut omega_nodes = Vec::new();
        if D == 3 {
            for (a, c) in st.contacts.iter().enumerate() {
                if let Mode::Slip { obstacle: k } = c.mode {
                    if self.obstacles[k].friction > 0.0 && !dir_nodes.contains(&a) {
                        omega_nodes.push(a);
                    }
                }
            }
        }
        let (sol, last_step) =
            self.solve_dirs(st, None, &mut geom, &dir_nodes, &omega_nodes, stage, ws)?;
        if last_step > 1e-6 {
            if self.settings.trace {
                ws.trace.push(format!(
                    "   rate problem: direction Newton failed (last step {last_step:e}; {} fresh, {} turning)",
                    dir_nodes.len(),
                    omega_nodes.len()
                ));
            }
            // No rate solution with free directions for the fresh nodes. A fresh node about
            // to separate (its force rate pulling) has none: decide its mode on the rates with
            // the directions it has (the mode check then releases or re-sticks it; a step with
            // it slipping solves its direction exactly in the corrector). If even that has no
            // solution (e.g. every contact slipping under a load outside the cones) the mode
            // search treats it as an inconsistent system.
            let mut geom = self.state_geometry(st);
            let (sol, _) = self.solve_dirs(st, None, &mut geom, &[], &omega_nodes, stage, ws)?;
            return Ok((sol, vec![]));
        }
        Ok((
            sol,
            dir_nodes
                .iter()
                .map(|&a| (a, geom[a].as_ref().expect("slip").tau))
                .collect(),
        ))
    }
}
