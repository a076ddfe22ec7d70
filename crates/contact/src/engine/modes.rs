//! Mode determination after an event and the one place where a contact changes mode (activate, release, to slip, to stick).

use super::*;

impl<const D: usize> Engine<D> {
    /// Mode consistency check on the rates; switches violators (logging events). Returns
    /// the rates of the consistent mode set.
    pub(super) fn mode_search(
        &self,
        st: &mut State<D>,
        stage: &Stage<D>,
        events: &mut Vec<Event>,
        ws: &mut Workspace,
    ) -> Result<Sol<D>, Status> {
        let mut seen: HashSet<Vec<Mode>> = HashSet::new();
        let mut single = false;
        let mut last_flip: Option<(Vec<NodeContact<D>>, usize)> = None;
        let mut flipped: HashSet<usize> = HashSet::new();
        let mut released: HashSet<usize> = HashSet::new();
        let tol_g = self.gap_tol;
        // Gross slip in a cycle: a stage that stops on gross slip whose search visits a mode
        // set with every contact of a stop group slipping, and then cycles, has no
        // quasi-static continuation with that group holding: the group slides as a whole.
        let start_contacts = st.contacts.clone();
        let start_events = events.len();
        let mut visited_gross_slip = false;
        for _iter in 0..self.settings.max_mode_iterations {
            if !visited_gross_slip && self.gross_slip(st, stage).is_some() {
                visited_gross_slip = true;
            }
            let fs = self.force_scale(st);
            let tol_f = self.settings.force_tol * fs;
            let rates = match self.rates(st, stage, ws) {
                Ok((r, dirs)) => {
                    for (a, t) in dirs {
                        st.contacts[a].slip_dir = t;
                    }
                    r
                }
                Err(SolveFail::Inconsistent) => {
                    // Several flips at once may have over-shot (e.g. all nodes slipping where
                    // partial slip holds): undo them and proceed one flip at a time.
                    if let Some((saved, n_ev)) = last_flip.take() {
                        if !single {
                            st.contacts = saved;
                            events.truncate(n_ev);
                            single = true;
                            seen.clear();
                            continue;
                        }
                    }
                    // Activate every touching free node and retry; otherwise unsupported.
                    let mut changed = false;
                    for a in 0..st.contacts.len() {
                        if st.contacts[a].mode != Mode::Free {
                            continue;
                        }
                        // A node released in this search (zero force, pulling) is not
                        // re-activated: sticking again recreates the mode set it was released
                        // from and the search cycles (e.g. the trailing edge of a sliding block).
                        if released.contains(&a) {
                            continue;
                        }
                        if let Some(k) = self.touching(st, a, tol_g) {
                            self.activate(st, a, k, None);
                            events.push(self.event(st, EventKind::A, a, k));
                            changed = true;
                        }
                    }
                    if changed {
                        continue;
                    }
                    return Err(self.unsupported(st, stage, None));
                }
            };
            // Rate scales.
            let mut vs: f64 = 0.0;
            for v in &rates.u {
                vs = vs.max(v.abs());
            }
            for v in &stage.velocity {
                vs = vs.max(v.amax());
            }
            let tol_v = self.settings.rate_tol * vs.max(1e-300);
            let mut rs: f64 = 0.0;
            for f in &rates.forces {
                rs = rs.max(f.amax());
            }
            for v in &self.body.fhat {
                rs = rs.max((stage.load_rate * v).abs());
            }
            // Force rates are also measured against the elastic one, stiffness × speed: a
            // contact pushing a body that is free to move (zero force rate) must not read
            // round-off as a pull.
            let tol_r = self.settings.rate_tol * rs.max(self.stiffness_scale * vs).max(1e-300);
            // Collect violations: (severity, node, new mode action).
            #[derive(Clone, Copy)]
            enum Act {
                Activate(usize),
                Release,
                ToSlip,
                ToStick,
                FlipDir,
            }
            let mut viol: Vec<(f64, usize, Act)> = Vec::new();
            for a in 0..st.contacts.len() {
                let c = &st.contacts[a];
                let du = self.node_u(&rates.u, a);
                match c.mode {
                    Mode::Free => {
                        let x = self.position(st, a);
                        let mut best: Option<(f64, usize)> = None;
                        for (k, o) in self.obstacles.iter().enumerate() {
                            if !st.enabled[k] {
                                continue;
                            }
                            let Some(g) = o.gap(&x, &st.offsets[k]) else {
                                continue;
                            };
                            if g > tol_g {
                                continue;
                            }
                            let n = o.normal(&x, &st.offsets[k]);
                            let gr = n.dot(&(du - self.vel(stage, k)));
                            let sev = if g < -tol_g {
                                f64::INFINITY
                            } else {
                                -gr / tol_v
                            };
                            if (gr < -tol_v || g < -tol_g) && best.map_or(true, |(s, _)| sev > s) {
                                best = Some((sev, k));
                            }
                        }
                        if let Some((sev, k)) = best {
                            viol.push((sev, a, Act::Activate(k)));
                        }
                    }
                    Mode::Stick { obstacle: k } | Mode::Slip { obstacle: k } => {
                        let n = self.active_normal(st, a, k);
                        let rho = c.force.dot(&n);
                        let df = rates.forces[a];
                        let drho = df.dot(&n);
                        if rho <= tol_f && drho < -tol_r {
                            viol.push((-drho / tol_r, a, Act::Release));
                            continue;
                        }
                        let mu = self.obstacles[k].friction;
                        if mu == 0.0 {
                            continue;
                        }
                        if let Mode::Stick { .. } = c.mode {
                            let rt = tangential(&c.force, &n);
                            let drt = tangential(&df, &n);
                            let margin = mu * rho - rt.norm();
                            if margin <= tol_f * (1.0 + mu) {
                                let dm = if rt.norm() > tol_f {
                                    mu * drho - rt.dot(&drt) / rt.norm()
                                } else {
                                    mu * drho - drt.norm()
                                };
                                if dm < -tol_r {
                                    viol.push((-dm / tol_r, a, Act::ToSlip));
                                }
                            }
                        } else {
                            let w = tangential(&(du - self.vel(stage, k)), &n);
                            let tau = c.slip_dir;
                            if w.dot(&tau) < -tol_v {
                                // 2D fresh slip (zero force): the direction is free; try the
                                // opposite one once before sticking.
                                if D == 2 && rho <= tol_f && flipped.insert(a) {
                                    viol.push((-w.dot(&tau) / tol_v, a, Act::FlipDir));
                                } else {
                                    viol.push((-w.dot(&tau) / tol_v, a, Act::ToStick));
                                }
                            }
                        }
                    }
                }
            }
            if self.settings.trace {
                let na = st.contacts.iter().filter(|c| c.mode != Mode::Free).count();
                let ns = st
                    .contacts
                    .iter()
                    .filter(|c| matches!(c.mode, Mode::Slip { .. }))
                    .count();
                ws.trace.push(format!(
                    "mode search t={:.6e}: active {na} slip {ns}, violations {}",
                    st.param,
                    viol.len(),
                ));
                for v in viol.iter().take(5) {
                    let kind = match v.2 {
                        Act::Activate(_) => "activate",
                        Act::Release => "release",
                        Act::ToSlip => "to slip",
                        Act::ToStick => "to stick",
                        Act::FlipDir => "flip slip direction",
                    };
                    ws.trace.push(format!(
                        "   node {} {kind} severity {:e}",
                        self.body.nodes[v.1], v.0
                    ));
                }
            }
            if viol.is_empty() {
                return Ok(rates);
            }
            let key: Vec<Mode> = st.contacts.iter().map(|c| c.mode).collect();
            if !seen.insert(key) {
                if single {
                    if visited_gross_slip {
                        // the onset of gross slip: report it at the last accepted state
                        st.contacts = start_contacts;
                        events.truncate(start_events);
                        return Err(Status::Stopped { param: st.param });
                    }
                    return Err(Status::ModeSearchFailed { param: st.param });
                }
                single = true;
                seen.clear();
            }
            viol.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
            if single {
                viol.truncate(1);
            }
            last_flip = (viol.len() > 1).then(|| (st.contacts.clone(), events.len()));
            for (_, a, act) in viol {
                match act {
                    Act::Activate(k) => {
                        let du = self.node_u(&rates.u, a);
                        let rel = du - self.vel(stage, k);
                        self.activate(st, a, k, Some(rel));
                        // A node released in this search that approaches again when free:
                        // sticking pulls it off, so it touches slipping (fresh, zero force,
                        // direction of its free relative motion) instead.
                        if released.contains(&a) && self.obstacles[k].friction > 0.0 {
                            let n = self.active_normal(st, a, k);
                            let w = tangential(&rel, &n);
                            let c = &mut st.contacts[a];
                            c.mode = Mode::Slip { obstacle: k };
                            c.slip_dir = if w.norm() > 0.0 {
                                w.normalize()
                            } else {
                                SVector::zeros()
                            };
                        }
                        events.push(self.event(st, EventKind::A, a, k));
                    }
                    Act::Release => {
                        released.insert(a);
                        self.release(st, a, events);
                    }
                    Act::ToSlip => self.to_slip(st, a, Some(&rates.forces[a]), events),
                    Act::FlipDir => {
                        st.contacts[a].slip_dir = -st.contacts[a].slip_dir;
                    }
                    Act::ToStick => self.to_stick(st, a, events),
                }
            }
        }
        if visited_gross_slip {
            st.contacts = start_contacts;
            events.truncate(start_events);
            return Err(Status::Stopped { param: st.param });
        }
        Err(Status::ModeSearchFailed { param: st.param })
    }

    pub(super) fn touching(&self, st: &State<D>, a: usize, tol: f64) -> Option<usize> {
        let x = self.position(st, a);
        let mut best: Option<(f64, usize)> = None;
        for (k, o) in self.obstacles.iter().enumerate() {
            if !st.enabled[k] {
                continue;
            }
            if let Some(g) = o.gap(&x, &st.offsets[k]) {
                if g <= tol && best.map_or(true, |(bg, _)| g < bg) {
                    best = Some((g, k));
                }
            }
        }
        best.map(|(_, k)| k)
    }

    pub(super) fn activate(
        &self,
        st: &mut State<D>,
        a: usize,
        k: usize,
        rel_rate: Option<SVector<f64, D>>,
    ) {
        let mu = self.obstacles[k].friction;
        let ua = self.node_u(&st.u, a);
        let x = self.position(st, a);
        let n = self.obstacles[k].normal(&x, &st.offsets[k]);
        let c = &mut st.contacts[a];
        c.force = SVector::zeros();
        if mu > 0.0 {
            c.mode = Mode::Stick { obstacle: k };
            c.anchor = ua - st.offsets[k];
            c.slip_dir = SVector::zeros();
        } else {
            c.mode = Mode::Slip { obstacle: k };
            c.slip_dir = rel_rate
                .map(|v| tangential(&v, &n))
                .filter(|w| w.norm() > 0.0)
                .map(|w| w.normalize())
                .unwrap_or_else(SVector::zeros);
        }
    }

    /// Event B at active node `a`: it leaves its obstacle (force and slip direction zeroed).
    /// With [`Self::activate`] (A), [`Self::to_slip`] (C) and [`Self::to_stick`] (D) the one
    /// place where the event-driven stepper changes a mode (the increments read theirs off
    /// the solution).
    pub(super) fn release(&self, st: &mut State<D>, a: usize, events: &mut Vec<Event>) {
        let Some(k) = st.contacts[a].mode.obstacle() else {
            return;
        };
        let c = &mut st.contacts[a];
        c.mode = Mode::Free;
        c.force = SVector::zeros();
        c.slip_dir = SVector::zeros();
        events.push(self.event(st, EventKind::B, a, k));
    }

    /// Event C at sticking node `a`: it slips opposite to its tangential force, or (a force
    /// at round-off, e.g. a fresh contact) opposite to its tangential force rate `rate`.
    pub(super) fn to_slip(
        &self,
        st: &mut State<D>,
        a: usize,
        rate: Option<&SVector<f64, D>>,
        events: &mut Vec<Event>,
    ) {
        let Some(k) = st.contacts[a].mode.obstacle() else {
            return;
        };
        let n = self.active_normal(st, a, k);
        let rt = tangential(&st.contacts[a].force, &n);
        let drt = rate
            .map(|r| tangential(r, &n))
            .unwrap_or_else(SVector::zeros);
        let dir = if rt.norm() > self.settings.force_tol * self.force_scale(st) {
            -rt / rt.norm()
        } else if drt.norm() > 0.0 {
            -drt / drt.norm()
        } else if rt.norm() > 0.0 {
            -rt / rt.norm()
        } else {
            SVector::zeros()
        };
        let c = &mut st.contacts[a];
        c.mode = Mode::Slip { obstacle: k };
        c.slip_dir = dir;
        events.push(self.event(st, EventKind::C, a, k));
    }

    /// Event D at slipping node `a`: it sticks where it is (anchor at its position).
    pub(super) fn to_stick(&self, st: &mut State<D>, a: usize, events: &mut Vec<Event>) {
        let Some(k) = st.contacts[a].mode.obstacle() else {
            return;
        };
        let ua = self.node_u(&st.u, a);
        let c = &mut st.contacts[a];
        c.mode = Mode::Stick { obstacle: k };
        c.anchor = ua - st.offsets[k];
        c.slip_dir = SVector::zeros();
        events.push(self.event(st, EventKind::D, a, k));
    }

    pub(super) fn event(&self, st: &State<D>, kind: EventKind, a: usize, k: usize) -> Event {
        Event {
            kind,
            node: self.body.nodes[a],
            obstacle: k,
            param: st.param,
            lambda: st.lambda,
        }
    }
}
