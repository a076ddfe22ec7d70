//! The predictor: the step to the next event along the frozen-geometry rates.

use super::*;

impl<const D: usize> Engine<D> {
    /// Step over which no slip direction is predicted to turn by more than 0.8 ×
    /// `max_slip_turn`: a slipping node's force turns at `ω = −Ṙ·τ⊥ / (μ ρ)` (from the rate
    /// solution); nodes slipping slower than `turn_check_fraction` × the fastest are exempt,
    /// as in the corrector's check.
    pub(super) fn turn_step(&self, st: &State<D>, r: &Sol<D>, stage: &Stage<D>) -> f64 {
        if D != 3 {
            return f64::INFINITY;
        }
        let tol_f = self.settings.force_tol * self.force_scale(st);
        let mut cand = Vec::new();
        let mut wmax: f64 = 0.0;
        for (a, c) in st.contacts.iter().enumerate() {
            let Mode::Slip { obstacle: k } = c.mode else {
                continue;
            };
            let mu = self.obstacles[k].friction;
            let n = self.active_normal(st, a, k);
            let rho = c.force.dot(&n);
            let w = tangential(&(self.node_u(&r.u, a) - self.vel(stage, k)), &n).norm();
            wmax = wmax.max(w);
            if mu > 0.0 && rho > tol_f {
                let tp = perp(&n, &c.slip_dir);
                let omega = (r.forces[a].dot(&tp) / (mu * rho)).abs();
                cand.push((w, omega, mu * rho));
            }
        }
        let fmax = cand.iter().fold(0.0f64, |m, c| m.max(c.2));
        let mut h = f64::INFINITY;
        for (w, omega, f) in cand {
            if w > self.settings.turn_check_fraction * wmax && omega > 0.0 {
                h = h.min(0.8 * self.settings.max_slip_turn / (omega * f / fmax));
            }
        }
        h
    }

    /// Smallest positive root of the event functions along the affine predictor.
    pub(super) fn predict_event(&self, st: &State<D>, r: &Sol<D>, stage: &Stage<D>) -> f64 {
        let fs = self.force_scale(st);
        let tol_f = self.settings.force_tol * fs;
        let tol_g = self.gap_tol;
        let mut hmin = f64::INFINITY;
        for (a, c) in st.contacts.iter().enumerate() {
            match c.mode {
                Mode::Free => {
                    let x = self.position(st, a);
                    let du = self.node_u(&r.u, a);
                    for (k, o) in self.obstacles.iter().enumerate() {
                        if !st.enabled[k] {
                            continue;
                        }
                        match o.gap(&x, &st.offsets[k]) {
                            Some(g) if g <= tol_g => continue,
                            _ => {}
                        }
                        if let Some(h) =
                            o.first_contact(&x, &(du - self.vel(stage, k)), &st.offsets[k])
                        {
                            hmin = hmin.min(h);
                        }
                    }
                }
                Mode::Stick { obstacle: k } | Mode::Slip { obstacle: k } => {
                    let n = self.active_normal(st, a, k);
                    let rho = c.force.dot(&n);
                    let drho = r.forces[a].dot(&n);
                    if rho > tol_f && drho < 0.0 {
                        hmin = hmin.min(-rho / drho);
                    }
                    let mu = self.obstacles[k].friction;
                    if let (Mode::Stick { .. }, true) = (c.mode, mu > 0.0) {
                        let rt = tangential(&c.force, &n);
                        let drt = tangential(&r.forces[a], &n);
                        let cc = mu * mu * rho * rho - rt.norm_squared();
                        if mu * rho - rt.norm() > tol_f * (1.0 + mu) && cc > 0.0 {
                            let bb = 2.0 * (mu * mu * rho * drho - rt.dot(&drt));
                            let aa = mu * mu * drho * drho - drt.norm_squared();
                            if let Some(h) = crate::obstacle::positive_root(aa, bb, cc) {
                                hmin = hmin.min(h);
                            }
                        }
                    }
                }
            }
        }
        hmin
    }
}
