//! Event location: the event functions (gap, normal force, cone margin) and the bisection on them.

use super::*;

impl<const D: usize> Engine<D> {
    /// Most violated event function on a corrected state `s1` (normalized so that
    /// < −1 is a violation): returns `(normalized value, node, function, value)`.
    pub(super) fn worst_violation(&self, s1: &State<D>) -> (f64, usize, EventFn, f64) {
        let fs = self.force_scale(s1);
        let tol_f = self.settings.force_tol * fs;
        let tol_g = self.gap_tol;
        let mut worst = (f64::INFINITY, usize::MAX, EventFn::Gap, 0.0);
        for (a, c) in s1.contacts.iter().enumerate() {
            match c.mode {
                Mode::Free => {
                    let x = self.position(s1, a);
                    for (k, o) in self.obstacles.iter().enumerate() {
                        if !s1.enabled[k] {
                            continue;
                        }
                        if let Some(g) = o.gap(&x, &s1.offsets[k]) {
                            let v = g / tol_g;
                            if v < worst.0 {
                                worst = (v, a, EventFn::Gap, g);
                            }
                        }
                    }
                }
                Mode::Stick { obstacle: k } | Mode::Slip { obstacle: k } => {
                    let n = self.active_normal(s1, a, k);
                    let rho = c.force.dot(&n);
                    let v = rho / tol_f;
                    if v < worst.0 {
                        worst = (v, a, EventFn::Normal, rho);
                    }
                    let mu = self.obstacles[k].friction;
                    if let (Mode::Stick { .. }, true) = (c.mode, mu > 0.0) {
                        let m = mu * rho - tangential(&c.force, &n).norm();
                        let v = m / (tol_f * (1.0 + mu));
                        if v < worst.0 {
                            worst = (v, a, EventFn::Cone, m);
                        }
                    }
                }
            }
        }
        worst
    }

    /// The value of event function `kind` of node `a` at `s1` (gap in m; normal force or
    /// cone margin in N); `+∞` where it does not apply.
    pub(super) fn event_value(&self, s1: &State<D>, a: usize, kind: EventFn) -> f64 {
        let c = &s1.contacts[a];
        match (kind, c.mode) {
            (EventFn::Gap, _) => {
                let x = self.position(s1, a);
                self.obstacles
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| s1.enabled[*k])
                    .filter_map(|(k, o)| o.gap(&x, &s1.offsets[k]))
                    .fold(f64::INFINITY, f64::min)
            }
            (_, Mode::Stick { obstacle: k }) | (_, Mode::Slip { obstacle: k }) => {
                let n = self.active_normal(s1, a, k);
                let rho = c.force.dot(&n);
                if kind == EventFn::Normal {
                    rho
                } else {
                    self.obstacles[k].friction * rho - tangential(&c.force, &n).norm()
                }
            }
            _ => f64::INFINITY,
        }
    }

    /// Steps from `st` by at most `h_full` with fixed modes, stopping exactly (to tolerance)
    /// at the first event function that would be violated; `None` if no progress is possible.
    pub(super) fn locate(
        &self,
        st: &State<D>,
        rates: &Sol<D>,
        stage: &Stage<D>,
        h_full: f64,
        ws: &mut Workspace,
    ) -> Option<State<D>> {
        let span = 1e-15 * (1.0 + st.param.abs() + h_full.abs());
        let (mut lo, mut hi) = (0.0, h_full);
        let mut best: Option<State<D>> = None;
        // The last corrected state beyond the event (at `hi`).
        let mut hi_state: Option<(f64, State<D>)> = None;
        let mut target: Option<(usize, EventFn)> = None;
        let (mut phi_lo, mut phi_hi) = (0.0, 0.0);
        // The root sought is φ + shift = 0: shift = 0 normally; ½ tol when the event function
        // starts at its boundary (grazing: e.g. a sticking node on the cone whose margin turns
        // negative only at second order), so that the step ends inside the tolerance band
        // instead of not starting; the mode check then switches the node.
        let mut shift = 0.0;
        let mut h = h_full;
        let mut bracketed = false;
        let mut side = 0i32;
        for iter in 0..200 {
            if h - lo <= span {
                return best;
            }
            // Start from the corrected states bracketing h when there are two.
            let guess = match (&best, &hi_state) {
                (_, Some((hh, sh))) if *hh > lo && h < *hh => {
                    let base = best.as_ref().unwrap_or(st);
                    Some((base, sh, (h - lo) / (hh - lo)))
                }
                _ => None,
            };
            let Some(s1) = self.correct(st, rates, stage, h, guess, ws) else {
                if self.settings.trace {
                    ws.trace.push(format!("   corrector failed at h = {h:.3e}"));
                }
                hi = h;
                h = lo + 0.5 * (h - lo);
                continue;
            };
            let (v, a, kind, val) = self.worst_violation(&s1);
            if v >= -1.0 {
                let Some((ta, tk)) = target else {
                    return Some(s1);
                };
                let tv = self.event_value(&s1, ta, tk) + shift;
                let tol = if tk == EventFn::Gap {
                    self.gap_tol
                } else {
                    self.settings.force_tol * self.force_scale(&s1)
                };
                if tv <= tol || !bracketed {
                    return Some(s1);
                }
                lo = h;
                phi_lo = tv;
                best = Some(s1);
                if side == -1 {
                    phi_hi *= 0.5;
                }
                side = -1;
            } else {
                let tol = if kind == EventFn::Gap {
                    self.gap_tol
                } else {
                    self.settings.force_tol * self.force_scale(st)
                };
                if target != Some((a, kind)) {
                    target = Some((a, kind));
                    phi_lo = match &best {
                        Some(b) => self.event_value(b, a, kind),
                        None => self.event_value(st, a, kind),
                    };
                    shift = if best.is_none() && phi_lo <= tol {
                        0.5 * tol
                    } else {
                        0.0
                    };
                    phi_lo += shift;
                    side = 0;
                }
                hi = h;
                phi_hi = val + shift;
                hi_state = Some((h, s1));
                bracketed = true;
                if side == 1 {
                    phi_lo *= 0.5;
                }
                side = 1;
            }
            // Illinois regula falsi, bisection every fourth iteration.
            let hn = lo + (hi - lo) * phi_lo / (phi_lo - phi_hi);
            h = if iter % 4 == 3 || !(hn > lo && hn < hi) {
                0.5 * (lo + hi)
            } else {
                hn
            };
        }
        best
    }
}
