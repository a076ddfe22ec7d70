//! The stepper: a stage run from event to event, the stuck branch and the gross-slip stop.

use super::*;

impl<const D: usize> Engine<D> {
    /// Runs one stage from `st` (modified in place). Never panics on a physical outcome.
    pub fn run_stage(&self, st: &mut State<D>, stage: &Stage<D>) -> StageResult<D> {
        let mut events = Vec::new();
        let mut segments = 0;
        let mut ws = Workspace::default();
        let mut states = Vec::new();
        let mut worst = self.invariants(st);
        let t_end = st.param + stage.length.max(0.0);
        let eps_t = 1e-13 * (1.0 + t_end.abs());
        let mut stuck = 0usize;
        let mut creep = 0usize;
        let mut increments = 0usize;
        // Cap on the next step after one was halved for its energy quadrature.
        let mut h_cap = f64::INFINITY;
        let mut inc_h = self.settings.increment_fraction * stage.length;
        // Modes of the last accepted state, restored before an increment (the mode search
        // and the stuck handler switch modes without moving the state).
        let mut accepted_contacts = st.contacts.clone();
        let mut accepted_events = 0usize;
        let start_rel = self.contact_positions(st);
        // An accepted increment: its events join the stage's.
        let accept = |inc: increment::Increment<D>,
                      events: &mut Vec<Event>,
                      ws: &mut Workspace,
                      t: f64,
                      h: f64| {
            if self.settings.trace {
                ws.trace.push(format!(
                    "increment t={t:.6e} h={h:.3e}: {} events, energy balance {:.2e}, snap {:.2e} J",
                    inc.events.len(),
                    self.invariants(&inc.state).energy,
                    inc.state.energy.snap_dissipation
                ));
            }
            events.extend(inc.events);
            IncrementOutcome::Accepted(Box::new(inc.state))
        };
        // One finite increment from the last accepted state with every mode an unknown.
        let mut try_increment = |st: &mut State<D>,
                                 events: &mut Vec<Event>,
                                 ws: &mut Workspace,
                                 accepted_contacts: &[NodeContact<D>],
                                 accepted_events: usize|
         -> IncrementOutcome<D> {
            if !self.settings.incremental_fallback || stage.length <= 0.0 {
                return IncrementOutcome::Failed;
            }
            st.contacts = accepted_contacts.to_vec();
            events.truncate(accepted_events);
            let h_min = self.settings.min_increment_fraction * stage.length;
            let mut h = inc_h.min(t_end - st.param);
            let mut stalls: Vec<(f64, increment::Stall)> = Vec::new();
            while h >= h_min.min(t_end - st.param) && h > 0.0 {
                match self.increment(st, stage, h, ws) {
                    Ok(inc) => {
                        inc_h = (2.0 * h).min(0.05 * stage.length);
                        return accept(inc, events, ws, st.param, h);
                    }
                    Err(stall) => stalls.push((h, stall)),
                }
                h *= 0.25;
            }
            inc_h = (0.25 * inc_h).max(h_min);
            // A limit point: over a decade of small increments the Newton stalls with the
            // load unbalanced and a residual in proportion to the increment (the load beyond
            // the start state that the contacts cannot carry), so no equilibrium continues the
            // path. Three such increments in a row (h, h/4, h/16) are the evidence; shorter ones
            // after them may stall at a floor of round-off (seen: residual ∝ h from 1e-3 down
            // to 1e-6 of the stage, then 1.4e-7 at 2.4e-7) but must not grow back.
            // (`any`: any split of the residual; else the load must be unbalanced in both.)
            let proportional = |w: &[(f64, increment::Stall)], any: bool| match (w[0].1, w[1].1) {
                (
                    increment::Stall::Stalled {
                        residual: r0,
                        unbalanced: u0,
                    },
                    increment::Stall::Stalled {
                        residual: r1,
                        unbalanced: u1,
                    },
                ) if any || (u0 && u1) => {
                    let ratio = (r0 / r1) / (w[0].0 / w[1].0);
                    r1 > 0.0 && (0.5..=2.0).contains(&ratio)
                }
                _ => false,
            };
            let residual = |s: &increment::Stall| match s {
                increment::Stall::Stalled { residual, .. } => *residual,
                increment::Stall::Diverged => f64::INFINITY,
            };
            // Three stalls in a row (by decreasing length) in proportion to their lengths,
            // none after them higher.
            let proportional_run = |stalls: &[(f64, increment::Stall)], any: bool| {
                (0..stalls.len().saturating_sub(2)).any(|i| {
                    stalls[i..i + 3].windows(2).all(|w| proportional(w, any))
                        && stalls[i + 3..]
                            .iter()
                            .all(|(_, s)| residual(s) <= residual(&stalls[i].1))
                })
            };
            let proportional_stalls = proportional_run(&stalls, false);
            // The other evidence, a certificate: over the two shortest increments tried, no
            // forces inside the friction cones balance the load at all (the first cone program
            // of the Tresca start is infeasible), whatever the modes — seen where the Newton's
            // residual stalls at a plateau instead (a lift test at the onset of gross slip).
            let limit = proportional_stalls
                || (stalls.len() >= 2
                    && stalls[stalls.len() - 2..]
                        .iter()
                        .all(|&(h, _)| self.cones_cannot_balance(st, stage, h, ws)));
            if self.settings.trace {
                ws.trace.push(format!(
                    "increments stalled (limit point: {limit}): {stalls:?}"
                ));
            }
            if limit {
                return IncrementOutcome::Limit;
            }
            // No equilibrium within a small increment and no mechanism: the path jumps (a
            // snap). Longer increments reach past it to the next equilibrium; the energy the
            // jump releases is booked as `Energy::snap_dissipation`.
            let mut h = 4.0 * self.settings.increment_fraction * stage.length;
            let h_max = t_end - st.param;
            // (the short increments' own evidence of a jump, below)
            let short_run = proportional_run(&stalls, true);
            while h < 4.0 * h_max {
                match self.increment(st, stage, h.min(h_max), ws) {
                    Ok(inc) => return accept(inc, events, ws, st.param, h.min(h_max)),
                    Err(stall) => stalls.push((h.min(h_max), stall)),
                }
                h *= 4.0;
            }
            // The longer increments' stalls join the evidence (after repeated fallbacks the
            // short ones start near the shortest length, too few to show a proportion: seen
            // two, 9.8e-7 and 2.4e-7 of a tomato's lift test).
            stalls.sort_by(|a, b| b.0.total_cmp(&a.0));
            stalls.dedup_by(|a, b| a.0 == b.0);
            if self.settings.trace {
                ws.trace
                    .push(format!("increments stalled, longer ones too: {stalls:?}"));
            }
            // No later equilibrium either. Where the short increments stalled in proportion
            // to their length (three in a row, as for the limit point, but with the residual
            // in the contact rows: the contacts hold every rigid motion, yet no modes continue
            // the path), the path has no quasi-static continuation: a jump, an outcome (seen:
            // an orange squeezed at μ = 0.1 between 5 mm fingertips, ×4.00 per quartering
            // from 1.6e-2 to 2.4e-7 of the stage, the Tresca fixed point diverging at each).
            // On the merged stalls the evidence is stricter: every one of them, from the whole
            // stage down to the shortest, stalls at the same residual per unit length (within
            // ×4 of the longest's) — one slope over all lengths, so the start state itself is
            // where the path ends (a long increment alone stalling ∝ h says only that its far
            // target has no equilibrium). With the load unbalanced in each: a limit point.
            let slope = |(h, s): &(f64, increment::Stall)| residual(s) / h;
            let one_slope = stalls.len() >= 3
                && stalls.iter().all(|x| {
                    let q = slope(x) / slope(&stalls[0]);
                    q.is_finite() && (0.25..=4.0).contains(&q)
                });
            let all_unbalanced = stalls.iter().all(|(_, s)| {
                matches!(
                    s,
                    increment::Stall::Stalled {
                        unbalanced: true,
                        ..
                    }
                )
            });
            if one_slope && all_unbalanced {
                return IncrementOutcome::Limit;
            }
            if one_slope || short_run {
                return IncrementOutcome::Jump;
            }
            IncrementOutcome::Failed
        };
        // A pending increment and the status to end with when it fails (`None`: go on).
        let mut pending: Option<Option<Status>> = None;
        let status = loop {
            if let Some(on_fail) = pending.take() {
                match try_increment(
                    st,
                    &mut events,
                    &mut ws,
                    &accepted_contacts,
                    accepted_events,
                ) {
                    IncrementOutcome::Accepted(s1) => {
                        *st = *s1;
                        increments += 1;
                        segments += 1;
                        stuck = 0;
                        worst = worst_of(worst, self.invariants(st));
                        accepted_contacts = st.contacts.clone();
                        accepted_events = events.len();
                        if self.settings.record_states {
                            states.push(st.clone());
                        }
                    }
                    IncrementOutcome::Limit => {
                        break self.unsupported(st, stage, Some(Would::Slide))
                    }
                    IncrementOutcome::Jump => break self.unsupported(st, stage, Some(Would::Jump)),
                    IncrementOutcome::Failed => {
                        if let Some(s) = on_fail {
                            break s;
                        }
                    }
                }
            }
            if events.len() >= self.settings.max_events {
                break Status::MaxEvents { param: st.param };
            }
            let n_ev = events.len();
            let rates = match self.mode_search(st, stage, &mut events, &mut ws) {
                Ok(r) => r,
                Err(s @ Status::ModeSearchFailed { .. }) => {
                    pending = Some(Some(s));
                    continue;
                }
                Err(s) => break s,
            };
            if let Some(stat) = self.gross_slip(st, stage) {
                break stat;
            }
            if let Some(limit) = stage.stop_on_slip {
                if self.slipped_since(st, &start_rel, false) > limit {
                    break Status::Stopped { param: st.param };
                }
            }
            if let Some(limit) = stage.stop_on_motion {
                if self.slipped_since(st, &start_rel, true) > limit {
                    break Status::Stopped { param: st.param };
                }
            }
            if st.param >= t_end - eps_t {
                break Status::Completed;
            }
            let h_ev = self.predict_event(st, &rates, stage);
            let h_full = h_ev
                .min(t_end - st.param)
                .min(h_cap)
                .min(self.settings.max_step)
                .min(self.turn_step(st, &rates, stage));
            let accepted = self.locate(st, &rates, stage, h_full, &mut ws);
            if self.settings.trace {
                ws.trace.push(format!(
                    "step: predicted event {h_ev:.3e}, tried {h_full:.3e}, accepted {:?}",
                    accepted.as_ref().map(|s| s.param - st.param)
                ));
            }
            match accepted {
                Some(mut s1) => {
                    let curved = st.contacts.iter().any(|c| match c.mode {
                        Mode::Slip { obstacle: k } => {
                            !self.obstacles[k].is_flat()
                                || (D == 3 && self.obstacles[k].friction > 0.0)
                        }
                        _ => false,
                    });
                    let sm = if curved {
                        self.correct(
                            st,
                            &rates,
                            stage,
                            0.5 * (s1.param - st.param),
                            Some((st, &s1, 0.5)),
                            &mut ws,
                        )
                    } else {
                        None
                    };
                    self.accumulate(st, sm.as_ref(), &mut s1);
                    h_cap *= 4.0;
                    // A step whose end breaks equilibrium is no state (seen: a floating ellipse
                    // turning out of round fingers, its rigid amplitude blown up by a nearly
                    // singular saddle system to 1e290 while every contact broke). A runaway
                    // rigid motion means the contacts cannot hold the body; anything else is a
                    // numerical failure, handed to the finite increments; the stage ends at
                    // the last good state when they fail too.
                    let inv = self.invariants(&s1);
                    // Energy quadrature control: a step that adds more than 1e-7 to the
                    // energy-balance error (a tenth of the SPEC bound for a whole run) does not
                    // resolve the path's curvature for Simpson's rule and is halved (seen: a
                    // fingertip's first slipping segment put 3.5e-6 into the balance of an
                    // orange squeeze); the next steps may grow ×4 each.
                    let dt = s1.param - st.param;
                    let grows = (dt > 1e-9 * stage.length)
                        .then(|| self.energy_error_grows(st, inv.energy))
                        .flatten();
                    if let Some(e0) = grows {
                        if self.settings.trace {
                            ws.trace.push(format!(
                                "step halved: it takes the energy balance from {e0:.2e} to {:.2e} over {dt:.3e}",
                                inv.energy
                            ));
                        }
                        h_cap = 0.5 * dt;
                        continue;
                    }
                    if !(inv.equilibrium <= 1e-9 && inv.resultant <= 1e-9) {
                        let ls = self.length_scale;
                        let runaway = s1.u.iter().any(|x| !(x.abs() <= 10.0 * ls));
                        if self.settings.trace {
                            ws.trace.push(format!(
                                "step rejected: equilibrium {:.2e}, resultant {:.2e}, runaway {runaway}",
                                inv.equilibrium, inv.resultant
                            ));
                        }
                        if runaway {
                            break self.unsupported(st, stage, None);
                        }
                        // Not a runaway: an increment with every mode unknown tries instead;
                        // if it fails too, the stage ends with the breakdown.
                        pending = Some(Some(Status::CorrectorFailed { param: st.param }));
                        continue;
                    }
                    if self.settings.trace {
                        ws.trace.push(format!(
                            "accepted t={:.9e} (curved {curved}): energy balance {:.2e}, snap {:.2e} J",
                            s1.param, inv.energy, s1.energy.snap_dissipation
                        ));
                    }
                    *st = s1;
                    segments += 1;
                    stuck = 0;
                    worst = worst_of(worst, inv);
                    accepted_contacts = st.contacts.clone();
                    accepted_events = events.len();
                    if self.settings.record_states && events.len() > n_ev {
                        states.push(st.clone());
                    }
                    // Creep: steps of round-off length without events (an event function
                    // pinned at its boundary) make no progress worth the solves; after 50 in a
                    // row, an increment with all modes unknown steps past (on failure the
                    // creeping path goes on).
                    if dt <= 1e-9 * stage.length && events.len() == n_ev {
                        creep += 1;
                    } else {
                        creep = 0;
                    }
                    if creep >= 50 {
                        creep = 0;
                        pending = Some(None);
                    }
                }
                None => {
                    // Zero-length progress: force the most violated node of a tiny step to
                    // switch; where that finds nothing to switch, or keeps going round, take
                    // an increment with all modes unknown.
                    stuck += 1;
                    let switched = stuck <= self.settings.max_stuck_retries
                        && self.stuck_switch(st, &rates, stage, t_end, eps_t, &mut events, &mut ws);
                    if !switched {
                        pending = Some(Some(Status::CorrectorFailed { param: st.param }));
                    }
                }
            }
        };
        StageResult {
            status,
            events,
            segments,
            solves: ws.solves,
            worst,
            homotopy_fallbacks: ws.homotopy_fallbacks,
            homotopy_failures: ws.homotopy_failures,
            increments,
            states,
            trace: std::mem::take(&mut ws.trace),
        }
    }

    /// The stuck handler: probes a tiny step and switches the most violated node of it
    /// (A at a touching free node, B at a pulling contact, C at a stick node outside its
    /// cone); `false` when there is nothing it can switch.
    pub(super) fn stuck_switch(
        &self,
        st: &mut State<D>,
        rates: &Sol<D>,
        stage: &Stage<D>,
        t_end: f64,
        eps_t: f64,
        events: &mut Vec<Event>,
        ws: &mut Workspace,
    ) -> bool {
        let h_try = (1e-9 * (t_end - st.param)).max(eps_t);
        let Some(p) = self.correct(st, rates, stage, h_try, None, ws) else {
            return false;
        };
        let (wv, a, kind, wval) = self.worst_violation(&p);
        if self.settings.trace && a != usize::MAX {
            ws.trace.push(format!(
                "   stuck: worst violation {wv:e} (value {wval:e}) of {kind:?} at node {} mode {:?}, probe h = {h_try:e}",
                self.body.nodes[a], st.contacts[a].mode
            ));
        }
        if a == usize::MAX {
            return false;
        }
        match (kind, st.contacts[a].mode) {
            (EventFn::Gap, Mode::Free) => {
                let Some(k) = self.touching(st, a, 10.0 * self.gap_tol) else {
                    return false;
                };
                self.activate(st, a, k, None);
                events.push(self.event(st, EventKind::A, a, k));
            }
            (EventFn::Normal, m) if m != Mode::Free => self.release(st, a, events),
            (EventFn::Cone, Mode::Stick { .. }) => {
                self.to_slip(st, a, Some(&rates.forces[a]), events)
            }
            _ => return false,
        }
        true
    }

    /// Per candidate: the obstacle it touches (`None`: free) and `u_a − offset_k` (`u_a`).
    pub(super) fn contact_positions(&self, st: &State<D>) -> Vec<(Option<usize>, SVector<f64, D>)> {
        st.contacts
            .iter()
            .enumerate()
            .map(|(a, c)| {
                let k = c.mode.obstacle();
                let off = k.map(|k| st.offsets[k]).unwrap_or_else(SVector::zeros);
                (k, self.node_u(&st.u, a) - off)
            })
            .collect()
    }

    /// The farthest a candidate has moved since `start` (m): the contacts of `start` relative
    /// to their obstacle, and with `all` also the free candidates (absolutely).
    pub(super) fn slipped_since(
        &self,
        st: &State<D>,
        start: &[(Option<usize>, SVector<f64, D>)],
        all: bool,
    ) -> f64 {
        start
            .iter()
            .enumerate()
            .filter(|(_, (k, _))| all || k.is_some())
            .map(|(a, (k, r0))| {
                let off = k.map(|k| st.offsets[k]).unwrap_or_else(SVector::zeros);
                (self.node_u(&st.u, a) - off - r0).norm()
            })
            .fold(0.0, f64::max)
    }

    pub(super) fn gross_slip(&self, st: &State<D>, stage: &Stage<D>) -> Option<Status> {
        for &f in &stage.stop_on_gross_slip {
            let mut n_active = 0;
            let mut n_slip = 0;
            for c in &st.contacts {
                if let Some(k) = c.mode.obstacle() {
                    if self.obstacles[k].group == Some(f) {
                        n_active += 1;
                        if matches!(c.mode, Mode::Slip { .. }) {
                            n_slip += 1;
                        }
                    }
                }
            }
            if n_active > 0 && n_slip == n_active {
                return Some(Status::Stopped { param: st.param });
            }
        }
        None
    }
}
