//! The corrector: the exact equations at the end of a step.

use super::*;

impl<const D: usize> Engine<D> {
    /// Exact state at `st.param + h` with the modes of `st`: predictor + corrector.
    /// Returns `None` when the corrector does not converge or a slip direction turns too much.
    ///
    /// The start of the iteration is the affine predictor, or with `guess = (a, b, w)` the
    /// blend `(1 − w) a + w b` of two corrected states of the same segment around `h` (second
    /// order in the distance between them: the mid-step state of the energy integral and the
    /// event location start there).
    pub(super) fn correct(
        &self,
        st: &State<D>,
        r: &Sol<D>,
        stage: &Stage<D>,
        h: f64,
        guess: Option<(&State<D>, &State<D>, f64)>,
        ws: &mut Workspace,
    ) -> Option<State<D>> {
        let mut s1 = self.advanced(st, stage, h);
        match guess {
            None => {
                for (k, v) in s1.u.iter_mut().enumerate() {
                    *v += h * r.u[k];
                }
                // Slip directions of nodes with a clear friction force turn at the rate ω of
                // the rate solution: start them turned by ω h (small turns only).
                let mut fmax: f64 = 0.0;
                for (a, c) in st.contacts.iter().enumerate() {
                    if let Mode::Slip { obstacle: k } = c.mode {
                        let n = self.active_normal(st, a, k);
                        fmax = fmax.max(self.obstacles[k].friction * c.force.dot(&n));
                    }
                }
                for (a, c) in s1.contacts.iter_mut().enumerate() {
                    if let Mode::Slip { obstacle: k } = c.mode {
                        let mu = self.obstacles[k].friction;
                        let n = self.active_normal(st, a, k);
                        let rho = st.contacts[a].force.dot(&n);
                        if D == 3 && mu > 0.0 && mu * rho > 0.1 * fmax && fmax > 0.0 {
                            let tp = perp(&n, &c.slip_dir);
                            let turn = -h * r.forces[a].dot(&tp) / (mu * rho);
                            if turn.abs() <= 0.2 {
                                c.slip_dir =
                                    (c.slip_dir * turn.cos() + tp * turn.sin()).normalize();
                            }
                        }
                    }
                    c.force += r.forces[a] * h;
                }
            }
            Some((ga, gb, w)) => {
                for (k, v) in s1.u.iter_mut().enumerate() {
                    *v = (1.0 - w) * ga.u[k] + w * gb.u[k];
                }
                for (a, c) in s1.contacts.iter_mut().enumerate() {
                    c.force = ga.contacts[a].force * (1.0 - w) + gb.contacts[a].force * w;
                    let t = ga.contacts[a].slip_dir * (1.0 - w) + gb.contacts[a].slip_dir * w;
                    if t.norm() > 0.0 {
                        c.slip_dir = t.normalize();
                    }
                }
            }
        }
        let curved = st.contacts.iter().any(|c| match c.mode {
            Mode::Slip { obstacle: k } => !self.obstacles[k].is_flat(),
            _ => false,
        });
        let mut dir_nodes = Vec::new();
        if D == 3 {
            for (a, c) in st.contacts.iter().enumerate() {
                if let Mode::Slip { obstacle: k } = c.mode {
                    if self.obstacles[k].friction > 0.0 {
                        dir_nodes.push(a);
                    }
                }
            }
        }
        let du_tol = (1e-13 * self.length_scale).max(1e-16);
        let max_it = if curved {
            self.settings.max_corrector_iterations
        } else {
            1
        };
        let mut converged = false;
        let mut anderson: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
        let mut prev_tau: Vec<SVector<f64, D>> = s1.contacts.iter().map(|c| c.slip_dir).collect();
        for _it in 0..max_it {
            // Geometry (normal, closest point) at the iterate; directions warm-started.
            let mut geom: Vec<Option<SlipGeom<D>>> = vec![None; st.contacts.len()];
            for a in 0..st.contacts.len() {
                if let Mode::Slip { obstacle: k } = st.contacts[a].mode {
                    let o = &self.obstacles[k];
                    let x1 = self.position(&s1, a);
                    let n = o.normal(&x1, &s1.offsets[k]);
                    let proj = o.project(&x1, &s1.offsets[k]);
                    let t = tangential(&prev_tau[a], &n);
                    let tau = if t.norm() > 0.0 { t / t.norm() } else { t };
                    geom[a] = Some(SlipGeom { n, proj, tau });
                }
            }
            let (sol, dstep) =
                match self.solve_dirs(&s1, Some(st), &mut geom, &dir_nodes, &[], stage, ws) {
                    Ok(v) => v,
                    Err(_) => return None,
                };
            if dstep > 1e-6 {
                if self.settings.trace {
                    ws.trace
                        .push(format!("   direction Newton: last step {dstep:e}"));
                }
                return None;
            }
            let mut diff: f64 = 0.0;
            for (k, v) in sol.u.iter().enumerate() {
                diff = diff.max((v - s1.u[k]).abs());
            }
            let done = !curved || diff <= du_tol;
            // The geometry iteration is a fixed point u ← G(u) (normals and closest points at
            // u, then the linear solve); it contracts slowly where only the curvature of an
            // obstacle holds the body (e.g. a frictionless body pushed by one fingertip).
            // Anderson acceleration (depth 3) on u; the accepted state is always a solve's.
            let next = if done || !curved {
                None
            } else {
                let f: Vec<f64> = sol.u.iter().zip(&s1.u).map(|(g, x)| g - x).collect();
                anderson.push((sol.u.clone(), f));
                if anderson.len() > 4 {
                    anderson.remove(0);
                }
                anderson_mix(&anderson)
            };
            s1.u = sol.u;
            for (a, c) in s1.contacts.iter_mut().enumerate() {
                c.force = sol.forces[a];
                if let Some(g) = &geom[a] {
                    c.slip_dir = g.tau;
                    prev_tau[a] = g.tau;
                }
            }
            if done {
                converged = true;
                break;
            }
            if let Some(u_next) = next {
                s1.u = u_next;
            }
        }
        if !converged {
            if self.settings.trace {
                ws.trace
                    .push("   geometry iteration did not converge".to_string());
            }
            return None;
        }
        // Slip checks (3D friction): slip along τ, and τ turns by at most max_slip_turn.
        let mut wmax: f64 = 0.0;
        let mut checks = Vec::new();
        for &a in &dir_nodes {
            let k = st.contacts[a].mode.obstacle().expect("slip");
            let rel =
                (self.position(&s1, a) - s1.offsets[k]) - (self.position(st, a) - st.offsets[k]);
            let n = self.active_normal(&s1, a, k);
            let w = tangential(&rel, &n);
            wmax = wmax.max(w.norm());
            checks.push((w, a));
        }
        // Motion scale of the step: slips below 1e-9 of it are round-off (e.g. a slipping
        // node at rest while a finger approaches through free space).
        let mut motion: f64 = 0.0;
        for (k, v) in s1.u.iter().enumerate() {
            motion = motion.max((v - st.u[k]).abs());
        }
        for k in 0..self.obstacles.len() {
            motion = motion.max((s1.offsets[k] - st.offsets[k]).amax());
        }
        let w_floor = (self.settings.turn_check_fraction * wmax).max(1e-9 * motion);
        // The turn limit is on the direction of the friction force, weighted by its size
        // relative to the largest friction force of a slipping node: a turn of a small force
        // moves the solution little.
        let friction_force = |a: usize| {
            let k = st.contacts[a].mode.obstacle().expect("slip");
            let n = self.active_normal(st, a, k);
            self.obstacles[k].friction * st.contacts[a].force.dot(&n).max(0.0)
        };
        let fmax = dir_nodes
            .iter()
            .fold(0.0f64, |m, &a| m.max(friction_force(a)))
            .max(1e-300);
        for (w, a) in checks {
            if w.norm() <= w_floor {
                continue;
            }
            let t1 = s1.contacts[a].slip_dir;
            if w.dot(&t1) < 0.0 {
                if self.settings.trace {
                    ws.trace.push(format!(
                        "   slip against its direction at node {}",
                        self.body.nodes[a]
                    ));
                }
                return None;
            }
            let t0 = st.contacts[a].slip_dir;
            let fresh =
                st.contacts[a].force.norm() <= self.settings.force_tol * self.force_scale(st);
            if !fresh && angle(&t1, &t0) * friction_force(a) > self.settings.max_slip_turn * fmax {
                if self.settings.trace {
                    ws.trace.push(format!(
                        "   slip direction of node {} turns by {:e}",
                        self.body.nodes[a],
                        angle(&t1, &t0)
                    ));
                }
                return None;
            }
        }
        Some(s1)
    }
}
