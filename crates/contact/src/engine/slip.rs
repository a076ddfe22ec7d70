//! The slip-direction equations (thesis eqs. 2.17–2.20): the coupled Newton on forces and
//! directions and its homotopy fallback.
//!
//! [`SlipEquations`] holds one solve's fixed data (the rows at the starting directions, the
//! compliance blocks between the direction nodes and every row, the rigid modes at the
//! direction nodes, what each slip is measured from); its [`SlipEquations::eval`] gives the
//! residual and Jacobian at any directions, and [`Engine::solve_dirs`] runs Newton on it, then
//! the homotopy fallback.

use super::*;

/// A D×D block of the condensed compliance.
type Blk<const D: usize> = nalgebra::SMatrix<f64, D, D>;

/// The residual `R(x, θ) = (A x − b, F)` of the slip equations at one iterate, with
/// `F_i = τ⊥_i · (u_i − base_i)`, and what its convergence test needs.
struct SlipEval {
    /// The residual (saddle rows, then one slip equation per direction node).
    r: Vec<f64>,
    /// Its Jacobian in `(x, θ)`.
    jac: Mat<f64>,
    /// The largest tangential slip of a direction node.
    wscale: f64,
    /// Round-off floors of the slip equations and of `A x − b`.
    floor: [f64; 2],
}

/// One solve of the slip-direction equations: `base = None` is the rate problem at `st`,
/// `Some(s0)` the increment from `s0` to the target state `st` (slip measured relative to the
/// obstacle).
struct SlipEquations<'a, const D: usize> {
    eng: &'a Engine<D>,
    st: &'a State<D>,
    base: Option<&'a State<D>>,
    stage: &'a Stage<D>,
    dir_nodes: &'a [usize],
    omega_nodes: &'a [usize],
    /// The rows at the starting directions.
    rows0: Vec<Row<D>>,
    /// Number of rows, saddle unknowns (rows + rigid modes), direction nodes.
    nc: usize,
    n: usize,
    nd: usize,
    /// The slip row of each direction node (one row per slipping node, in node order).
    row_of: Vec<usize>,
    /// What each direction node's slip is measured from: `u₀ + obstacle motion` (step) or the
    /// obstacle velocity (rates).
    base_of: Vec<SVector<f64, D>>,
    /// The motion scale below which a slip is round-off (1e-9 of it).
    motion: f64,
    /// The saddle matrix at the starting directions (it changes with θ only in the slip
    /// columns of the direction nodes).
    a0: Mat<f64>,
    /// `mb[i][r] = M_{a_i, a_r}`: the compliance blocks between direction node i and each
    /// row's node (fixed while the directions turn).
    mb: Vec<Vec<Blk<D>>>,
    /// `gb[j][i] = M_{a_j a_i} g_i`: the column of a force h at direction node j has entries
    /// `gb · h`.
    gb: Vec<Vec<SVector<f64, D>>>,
    /// The rigid modes at each direction node.
    nvec: Vec<Vec<SVector<f64, D>>>,
    /// The load part of the right-hand side (fixed for the solve: the load factors are).
    ext: ExtLoad,
}

impl<const D: usize> Engine<D> {
    /// The rows of a slip solve at directions `geom`: the mode rows, plus (rate problem only)
    /// one row per `omega_nodes` node — a slipping node with a non-zero force keeps its force
    /// on the cone while the force turns (`τ̇ = ω τ⊥`): one more unknown (the τ⊥ force rate)
    /// and one more equation (its slip rate is along τ).
    fn slip_rows(
        &self,
        st: &State<D>,
        geom: &[Option<SlipGeom<D>>],
        omega_nodes: &[usize],
        stage: &Stage<D>,
    ) -> Vec<Row<D>> {
        let mut rows = self.build_rows(st, geom, &stage.velocity);
        for &a in omega_nodes {
            let g = geom[a].as_ref().expect("slip");
            let k = st.contacts[a].mode.obstacle().expect("active");
            let tp = perp(&g.n, &g.tau);
            // A node on a symmetry plane slipping in it cannot slip across it (that dof is
            // fixed): its row would be zero.
            let free: f64 = (0..D)
                .filter(|&d| self.body.dof[a][d].is_some())
                .map(|d| tp[d] * tp[d])
                .sum();
            if free <= 1e-24 {
                continue;
            }
            rows.push(Row {
                a,
                g: tp,
                h: tp,
                target: 0.0,
                rate: tp.dot(&self.vel(stage, k)),
                stick_dof: None,
            });
        }
        rows
    }

    /// Solves the mode system with the slip directions of `dir_nodes` as unknowns: the
    /// thesis's eqs. 2.17–2.20 (force on the cone opposite to the slip, one slide angle per
    /// slipping node in its tangent plane). Newton runs on all unknowns at once — the row
    /// multipliers and mode amplitudes `x` of the saddle system and the angles `θ` — so that
    /// mode sets whose saddle matrix is singular for fixed directions (every contact slipping,
    /// the rigid slide fixed only by the direction equations) are solved too. `base = None`:
    /// rate problem at `st`; `Some(s0)`: the increment from `s0` to the target state `st`
    /// (slip measured relative to the obstacle). Returns the solution and the size of the last
    /// angle step (0 when converged); the final directions are left in `geom`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn solve_dirs(
        &self,
        st: &State<D>,
        base: Option<&State<D>>,
        geom: &mut [Option<SlipGeom<D>>],
        dir_nodes: &[usize],
        omega_nodes: &[usize],
        stage: &Stage<D>,
        ws: &mut Workspace,
    ) -> Result<(Sol<D>, f64), SolveFail> {
        if dir_nodes.is_empty() {
            let rows = self.slip_rows(st, geom, omega_nodes, stage);
            let sol = self.solve(st, &rows, &slip_rhs(&rows, st, base, stage), ws)?;
            return Ok((sol, 0.0));
        }
        let eq = SlipEquations::new(self, st, base, geom, dir_nodes, omega_nodes, stage, ws);
        let mut x = eq.start(ws)?;
        let start: Vec<Option<SlipGeom<D>>> = geom.to_vec();
        let x_start = x.clone();
        let mut last_step = eq.newton(geom, &mut x, ws);
        if last_step > 1e-6
            && self.settings.homotopy_fallback
            && eq.n + eq.nd <= self.settings.homotopy_max_unknowns
        {
            // Newton failed: continue from the start z₀ = (x₀, θ = 0) by the Newton homotopy
            // H(z, t) = R(z) − (1 − t) R(z₀), whose t = 0 solution is known and whose t = 1
            // solutions are those of R.
            match eq
                .homotopy(&start, &x_start, ws)
                .filter(|(g, xh, th)| eq.residual_ok(g, xh, th))
            {
                Some((g, xh, _)) => {
                    geom.clone_from_slice(&g);
                    x = xh;
                    last_step = 0.0;
                    ws.homotopy_fallbacks += 1;
                }
                None => {
                    ws.homotopy_failures += 1;
                }
            }
        }
        let rows = eq.rows(geom);
        let sol = self.saddle_solution(st, &rows, &x, &eq.ext.ul)?;
        Ok((sol, last_step))
    }
}

/// The right-hand side of a slip solve: the rates (rate problem) or the targets at the end
/// of the increment.
fn slip_rhs<const D: usize>(
    rows: &[Row<D>],
    st: &State<D>,
    base: Option<&State<D>>,
    stage: &Stage<D>,
) -> Rhs {
    match base {
        None => Rhs {
            targets: rows.iter().map(|r| r.rate).collect(),
            lam: stage.load_rate,
            beta: stage.extra_rate,
        },
        Some(_) => Rhs {
            targets: rows.iter().map(|r| r.target).collect(),
            lam: st.lambda,
            beta: st.extra_factor,
        },
    }
}

impl<'a, const D: usize> SlipEquations<'a, D> {
    /// The fixed data of a solve with the directions `geom` at its start (`dir_nodes` not
    /// empty).
    #[allow(clippy::too_many_arguments)]
    fn new(
        eng: &'a Engine<D>,
        st: &'a State<D>,
        base: Option<&'a State<D>>,
        geom: &[Option<SlipGeom<D>>],
        dir_nodes: &'a [usize],
        omega_nodes: &'a [usize],
        stage: &'a Stage<D>,
        ws: &mut Workspace,
    ) -> Self {
        let rows0 = eng.slip_rows(st, geom, omega_nodes, stage);
        let nc = rows0.len();
        let n = nc + eng.body.n_modes();
        let nd = dir_nodes.len();
        let row_of: Vec<usize> = dir_nodes
            .iter()
            .map(|&a| rows0.iter().position(|r| r.a == a).expect("slip row"))
            .collect();
        let base_of: Vec<SVector<f64, D>> = dir_nodes
            .iter()
            .map(|&a| {
                let k = st.contacts[a].mode.obstacle().expect("active");
                match base {
                    Some(s0) => eng.node_u(&s0.u, a) + (st.offsets[k] - s0.offsets[k]),
                    None => eng.vel(stage, k),
                }
            })
            .collect();
        let mut motion: f64 = 0.0;
        match base {
            Some(s0) => {
                for (k, v) in st.u.iter().enumerate() {
                    motion = motion.max((v - s0.u[k]).abs());
                }
                for k in 0..eng.obstacles.len() {
                    motion = motion.max((st.offsets[k] - s0.offsets[k]).amax());
                }
            }
            None => {
                for v in &stage.velocity {
                    motion = motion.max(v.amax());
                }
            }
        }
        let a0 = eng.saddle_matrix(&rows0, ws);
        let minv = &eng.body.minv;
        let dof = &eng.body.dof;
        let block = |a: usize, b: usize| -> Blk<D> {
            let mut out = Blk::<D>::zeros();
            for d in 0..D {
                let Some(p) = dof[a][d] else { continue };
                for e in 0..D {
                    if let Some(q) = dof[b][e] {
                        out[(d, e)] = minv[(p, q)];
                    }
                }
            }
            out
        };
        let mb: Vec<Vec<Blk<D>>> = dir_nodes
            .iter()
            .map(|&ai| rows0.iter().map(|rr| block(ai, rr.a)).collect())
            .collect();
        let gb: Vec<Vec<SVector<f64, D>>> = mb
            .iter()
            .map(|bj| bj.iter().zip(&rows0).map(|(b, rr)| b * rr.g).collect())
            .collect();
        let modes = &eng.body.modes;
        let nvec: Vec<Vec<SVector<f64, D>>> = dir_nodes
            .iter()
            .map(|&ai| {
                (0..eng.body.n_modes())
                    .map(|q| {
                        let mut v = SVector::<f64, D>::zeros();
                        for d in 0..D {
                            if let Some(p) = dof[ai][d] {
                                v[d] = modes[(p, q)];
                            }
                        }
                        v
                    })
                    .collect()
            })
            .collect();
        let r0 = slip_rhs(&rows0, st, base, stage);
        let ext = eng.ext_load(st, r0.lam, r0.beta, ws);
        SlipEquations {
            ext,
            eng,
            st,
            base,
            stage,
            dir_nodes,
            omega_nodes,
            rows0,
            nc,
            n,
            nd,
            row_of,
            base_of,
            motion,
            a0,
            mb,
            gb,
            nvec,
        }
    }

    /// The rows at directions `geom`.
    fn rows(&self, geom: &[Option<SlipGeom<D>>]) -> Vec<Row<D>> {
        self.eng
            .slip_rows(self.st, geom, self.omega_nodes, self.stage)
    }

    /// The right-hand side for `rows`.
    fn rhs(&self, rows: &[Row<D>]) -> Rhs {
        slip_rhs(rows, self.st, self.base, self.stage)
    }

    /// Turns direction node `i`'s slip direction by `d` rad in its tangent plane.
    fn rotate(&self, geom: &mut [Option<SlipGeom<D>>], i: usize, d: f64) {
        let g = geom[self.dir_nodes[i]].as_mut().expect("slip");
        let tp = perp(&g.n, &g.tau);
        g.tau = (g.tau * d.cos() + tp * d.sin()).normalize();
    }

    /// The directions at angles `theta` from `start`.
    fn at(&self, start: &[Option<SlipGeom<D>>], theta: &[f64]) -> Vec<Option<SlipGeom<D>>> {
        let mut g = start.to_vec();
        for (i, &d) in theta.iter().enumerate() {
            self.rotate(&mut g, i, d);
        }
        g
    }

    /// The start of Newton: the saddle solution for the starting directions (least squares
    /// when they leave it singular); in the corrector, the predicted state itself.
    fn start(&self, ws: &mut Workspace) -> Result<Vec<f64>, SolveFail> {
        let (st, eng, nc) = (self.st, self.eng, self.nc);
        if self.base.is_some() && self.omega_nodes.is_empty() {
            // Corrector: the predicted state `st` gives the start directly — a stick row's
            // multiplier is its force component, a slip row's the normal force ρ, and the mode
            // amplitudes are α = Nᵀu (M F ⊥ N for self-equilibrated F).
            let mut x0 = vec![0.0; self.n];
            for (i, ri) in self.rows0.iter().enumerate() {
                let f = st.contacts[ri.a].force;
                x0[i] = match st.contacts[ri.a].mode {
                    Mode::Slip { .. } => f.dot(&ri.g),
                    _ => f.dot(&ri.h),
                };
            }
            for q in 0..eng.body.n_modes() {
                x0[nc + q] = (0..eng.body.m)
                    .map(|k| eng.body.modes[(k, q)] * st.u[k])
                    .sum();
            }
            Ok(x0)
        } else {
            ws.solves += 1;
            let b = eng.saddle_rhs_ext(&self.rows0, &self.rhs(&self.rows0).targets, &self.ext);
            Ok(eng.solve_system(ws, &self.a0, &b, true, &self.rows0)?.0)
        }
    }

    /// The residual and Jacobian at directions `geom`, saddle unknowns `x` and angles `theta`
    /// accumulated from the start (a node whose slip is round-off keeps its direction:
    /// equation θ_i = 0).
    fn eval(&self, geom: &[Option<SlipGeom<D>>], x: &[f64], theta: &[f64]) -> SlipEval {
        let (eng, st) = (self.eng, self.st);
        let (n, nc, nd) = (self.n, self.nc, self.nd);
        let nmodes = eng.body.n_modes();
        let rows = self.rows(geom);
        let mut jac = Mat::<f64>::zeros(n + nd, n + nd);
        jac.as_mut().submatrix_mut(0, 0, n, n).copy_from(&self.a0);
        let hprime: Vec<SVector<f64, D>> = self
            .dir_nodes
            .iter()
            .map(|&a| {
                let g = geom[a].as_ref().expect("slip");
                let k = st.contacts[a].mode.obstacle().expect("active");
                perp(&g.n, &g.tau) * (-eng.obstacles[k].friction)
            })
            .collect();
        for j in 0..nd {
            let rj = self.row_of[j];
            let h = rows[rj].h;
            let hp = hprime[j];
            let xj = x[rj];
            for i in 0..nc {
                jac[(i, rj)] = self.gb[j][i].dot(&h);
                jac[(i, n + j)] = xj * self.gb[j][i].dot(&hp);
            }
            for q in 0..nmodes {
                jac[(nc + q, rj)] = self.nvec[j][q].dot(&h);
                jac[(nc + q, n + j)] = xj * self.nvec[j][q].dot(&hp);
            }
        }
        let b = eng.saddle_rhs_ext(&rows, &self.rhs(&rows).targets, &self.ext);
        let ul = &self.ext.ul;
        // r = A x − b column by column (contiguous), with the size of its terms.
        let mut r: Vec<f64> = b.iter().map(|v| -v).collect();
        r.resize(n + nd, 0.0);
        let mut ax_scale: f64 = b.iter().fold(0.0, |m, v| m.max(v.abs()));
        for (j, &xj) in x.iter().enumerate().take(n) {
            if xj == 0.0 {
                continue;
            }
            let c = &jac.col_as_slice(j)[..n];
            let cmax = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            ax_scale = ax_scale.max(cmax * xj.abs());
            for (ri, ci) in r[..n].iter_mut().zip(c) {
                *ri += ci * xj;
            }
        }
        let mut u_scale: f64 = 0.0;
        let mut wscale: f64 = 0.0;
        let mut slips = Vec::with_capacity(nd);
        for (i, &ai) in self.dir_nodes.iter().enumerate() {
            let g = geom[ai].as_ref().expect("slip");
            let tp = perp(&g.n, &g.tau);
            // u_i = ul_i + Σ_r M_{i r} h_r x_r + N_i α; the row of τ⊥ᵀ u_i in x.
            let mut u_i = eng.node_u(ul, ai);
            for (rr, (row, blk)) in rows.iter().zip(&self.mb[i]).enumerate() {
                let v = blk * row.h;
                jac[(n + i, rr)] = tp.dot(&v);
                u_i += v * x[rr];
            }
            for q in 0..nmodes {
                jac[(n + i, nc + q)] = tp.dot(&self.nvec[i][q]);
                u_i += self.nvec[i][q] * x[nc + q];
            }
            let w = tangential(&(u_i - self.base_of[i]), &g.n);
            wscale = wscale.max(w.norm());
            u_scale = u_scale.max(u_i.amax()).max(self.base_of[i].amax());
            slips.push(w);
            for j in 0..nd {
                let rj = self.row_of[j];
                jac[(n + i, n + j)] = x[rj] * tp.dot(&(self.mb[i][rj] * hprime[j]));
            }
            jac[(n + i, n + i)] -= w.dot(&g.tau);
            r[n + i] = w.dot(&tp);
        }
        let floor = 1e-9 * self.motion.max(wscale);
        for i in 0..nd {
            if slips[i].norm() <= floor {
                for j in 0..n + nd {
                    jac[(n + i, j)] = 0.0;
                }
                jac[(n + i, n + i)] = 1.0;
                r[n + i] = theta[i];
            }
        }
        SlipEval {
            r,
            jac,
            wscale,
            floor: [1e-12 * u_scale, 1e-12 * ax_scale],
        }
    }

    /// Whether the residual vanishes at the iterate (a least-squares step can stagnate on an
    /// inconsistent system, e.g. every contact slipping under a load outside the friction
    /// cones, so converged steps must pass this too).
    fn residual_ok(&self, geom: &[Option<SlipGeom<D>>], x: &[f64], theta: &[f64]) -> bool {
        let e = self.eval(geom, x, theta);
        let n = self.n;
        let amax = |v: &[f64]| v.iter().fold(0.0f64, |m, y| m.max(y.abs()));
        amax(&e.r[..n]) <= e.floor[1].max(1e-300)
            && amax(&e.r[n..])
                <= (1e-9 * e.wscale.max(self.motion))
                    .max(e.floor[0])
                    .max(1e-300)
    }

    /// Newton on `(x, θ)` from `x` and the directions in `geom` (both updated in place).
    /// Returns the size of the last angle step: 0 when converged.
    fn newton(&self, geom: &mut [Option<SlipGeom<D>>], x: &mut [f64], ws: &mut Workspace) -> f64 {
        let (eng, n, nd) = (self.eng, self.n, self.nd);
        let max_angle = eng.settings.max_angle_step;
        let mut theta = vec![0.0; nd];
        let mut last_step = f64::INFINITY;
        let mut last_singular = false;
        for _it in 0..eng.settings.max_direction_iterations {
            let e = self.eval(geom, x, &theta);
            ws.solves += 1;
            let neg: Vec<f64> = e.r.iter().map(|v| -v).collect();
            // A singular Jacobian (e.g. a direction left undetermined by a vanishing force
            // and slip) gets the minimum-norm step; the residual check below decides.
            let Ok((step, singular)) = eng.solve_system(ws, &e.jac, &neg, true, &self.rows0) else {
                last_step = f64::INFINITY;
                break;
            };
            last_singular = singular;
            let mut xmax: f64 = 0.0;
            let mut dxmax: f64 = 0.0;
            for j in 0..n {
                x[j] += step[j];
                xmax = xmax.max(x[j].abs());
                dxmax = dxmax.max(step[j].abs());
            }
            let mut smax: f64 = 0.0;
            for i in 0..nd {
                let d = step[n + i].clamp(-max_angle, max_angle);
                smax = smax.max(d.abs());
                theta[i] += d;
                self.rotate(geom, i, d);
            }
            last_step = smax;
            if smax <= 1e-10 && dxmax <= 1e-9 * xmax.max(1e-300) {
                last_step = 0.0;
                break;
            }
            // Angles of nodes with tiny slips are determined only to round-off / slip: accept
            // small steps once the residual is at round-off.
            if smax <= 1e-6 && self.residual_ok(geom, x, &theta) {
                last_step = 0.0;
                break;
            }
        }
        // Quadratic convergence with a regular Jacobian leaves the residual at its noise
        // floor; only least-squares steps need the residual test.
        if last_step == 0.0 && last_singular && !self.residual_ok(geom, x, &theta) {
            last_step = f64::INFINITY;
        }
        last_step
    }

    /// Homotopy fallback of the slip Newton: tracks `R(z) − (1 − t) R(z₀) = 0`, `z = (x, θ)`,
    /// from `z₀` at `t = 0` to `t = 1` with the generic tracker of `softgrasp_homotopy` (real
    /// segment, no end game), then accepts the endpoint only if one more Newton step on `R`
    /// moves the angles by at most 1e-8 rad. Returns the final geometry, saddle unknowns and
    /// angles (the caller also checks the residual).
    #[allow(clippy::type_complexity)]
    fn homotopy(
        &self,
        start: &[Option<SlipGeom<D>>],
        x0: &[f64],
        ws: &mut Workspace,
    ) -> Option<(Vec<Option<SlipGeom<D>>>, Vec<f64>, Vec<f64>)> {
        use softgrasp_homotopy::track::{track_path, FnHomotopy, TrackStatus, TrackerSettings};
        type C = num_complex::Complex64;
        let (n, nd) = (self.n, self.nd);
        let nz = n + nd;
        let theta0 = vec![0.0; nd];
        let r0 = self.eval(start, x0, &theta0).r;
        // Solves inside the tracker's callback (which must be `Sync`): counted locally.
        let count = std::sync::atomic::AtomicUsize::new(0);
        let hom = FnHomotopy::new(
            nz,
            |z: &[C], t: C, h: &mut [C], hx: &mut [C], ht: &mut [C]| {
                let zr: Vec<f64> = z.iter().map(|v| v.re).collect();
                if zr.iter().any(|v| !v.is_finite()) {
                    h.iter_mut().for_each(|v| *v = C::new(f64::NAN, 0.0));
                    return;
                }
                let theta = &zr[n..];
                let e = self.eval(&self.at(start, theta), &zr[..n], theta);
                count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                for i in 0..nz {
                    h[i] = C::new(e.r[i] - (1.0 - t.re) * r0[i], 0.0);
                    ht[i] = C::new(r0[i], 0.0);
                    for j in 0..nz {
                        hx[i * nz + j] = C::new(e.jac[(i, j)], 0.0);
                    }
                }
            },
        );
        let ts = TrackerSettings {
            endgame: false,
            corrector_tol: 1e-11,
            // A fallback that does not converge in a few hundred steps is cheaper replaced by a
            // shorter step.
            max_steps: 300,
            ..TrackerSettings::default()
        };
        let mut z0: Vec<C> = x0.iter().map(|&v| C::new(v, 0.0)).collect();
        z0.extend(std::iter::repeat(C::new(0.0, 0.0)).take(nd));
        let res = track_path(&hom, &z0, &ts);
        ws.solves += count.into_inner();
        if res.status != TrackStatus::Success || res.x.iter().any(|v| !v.re.is_finite()) {
            return None;
        }
        let zr: Vec<f64> = res.x.iter().map(|v| v.re).collect();
        let mut theta = zr[n..].to_vec();
        let mut x = zr[..n].to_vec();
        let mut g = self.at(start, &theta);
        // Acceptance: the endpoint solves R to the Newton tolerance (checked by one more step).
        let e = self.eval(&g, &x, &theta);
        ws.solves += 1;
        let neg: Vec<f64> = e.r.iter().map(|v| -v).collect();
        let step = self.eng.dense_solve(ws, &e.jac, &neg, false).ok()?;
        if !(step[n..].iter().fold(0.0f64, |m, v| m.max(v.abs())) <= 1e-8) {
            return None;
        }
        for j in 0..n {
            x[j] += step[j];
        }
        for i in 0..nd {
            theta[i] += step[n + i];
            self.rotate(&mut g, i, step[n + i]);
        }
        Some((g, x, theta))
    }
}
