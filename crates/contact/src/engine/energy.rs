//! Energy: strain energy, load work and the work/dissipation accumulated over a step.

use super::*;

impl<const D: usize> Engine<D> {
    /// Strain energy of a state, `½ uᵀ K u = ½ (λ fᵀu + β eᵀu_c + R·u_c)` (J).
    pub fn strain_energy(&self, st: &State<D>) -> f64 {
        let fu = self.load_dot_u(st);
        let eu = self.extra_dot_u(st);
        let mut ru = 0.0;
        for (a, c) in st.contacts.iter().enumerate() {
            ru += c.force.dot(&self.node_u(&st.u, a));
        }
        0.5 * (st.lambda * fu + st.extra_factor * eu + ru)
    }

    /// `fᵀ u` of the full reference load against the full displacement, from condensed data.
    pub(super) fn load_dot_u(&self, st: &State<D>) -> f64 {
        let fu: f64 = self.body.fhat.iter().zip(&st.u).map(|(a, b)| a * b).sum();
        fu + st.lambda * self.body.kappa + st.extra_factor * st.extra_kappa[0]
    }

    /// `eᵀ u` of the extra load against the full displacement, from condensed data.
    pub(super) fn extra_dot_u(&self, st: &State<D>) -> f64 {
        let eu: f64 = st.extra_load.iter().zip(&st.u).map(|(a, b)| a * b).sum();
        eu + st.lambda * st.extra_kappa[0] + st.extra_factor * st.extra_kappa[1]
    }

    /// Resets the energy accumulators (start of a run).
    pub fn reset_energy(&self, st: &mut State<D>) {
        st.energy = Energy {
            obstacle_work: vec![0.0; self.obstacles.len()],
            strain_energy_start: self.strain_energy(st),
            ..Energy::default()
        };
    }

    /// Adds the work and dissipation of the segment `s0 → s1` to `s1.energy`: Simpson's rule
    /// through the mid-step state `sm` when the path is curved (exact for the quadratic
    /// interpolation; error O(h⁴)), the trapezoid rule (exact) for affine segments.
    pub(super) fn accumulate(&self, s0: &State<D>, sm: Option<&State<D>>, s1: &mut State<D>) {
        // ∫ F · dx along the segment from the values at the ends (and the middle).
        fn integ<const E: usize>(
            f: [&SVector<f64, E>; 3],
            x: [&SVector<f64, E>; 3],
            mid: bool,
        ) -> f64 {
            if mid {
                (f[0].dot(&(x[1] * 4.0 - x[0] * 3.0 - x[2]))
                    + f[1].dot(&(x[2] - x[0])) * 4.0
                    + f[2].dot(&(x[0] - x[1] * 4.0 + x[2] * 3.0)))
                    / 6.0
            } else {
                ((f[0] + f[2]) * 0.5).dot(&(x[2] - x[0]))
            }
        }
        let mid = sm.is_some();
        let smid = sm.unwrap_or(s0);
        let mut e = s1.energy.clone();
        if e.obstacle_work.len() != self.obstacles.len() {
            e.obstacle_work.resize(self.obstacles.len(), 0.0);
        }
        let mut seg_d = 0.0;
        for a in 0..s0.contacts.len() {
            // Active at either end (an increment may make or break contacts within it).
            let Some(k) = s0.contacts[a]
                .mode
                .obstacle()
                .or_else(|| s1.contacts[a].mode.obstacle())
            else {
                continue;
            };
            let st3 = [s0, smid, &*s1];
            let f: Vec<SVector<f64, D>> = st3.iter().map(|s| s.contacts[a].force).collect();
            let off: Vec<SVector<f64, D>> = st3.iter().map(|s| s.offsets[k]).collect();
            e.obstacle_work[k] += integ([&f[0], &f[1], &f[2]], [&off[0], &off[1], &off[2]], mid);
            // Friction dissipation: tangential forces (each with its own normal) against the
            // relative slip; the normal force does no work on a slide along the surface.
            let rel: Vec<SVector<f64, D>> = st3
                .iter()
                .map(|s| self.node_u(&s.u, a) - s.offsets[k])
                .collect();
            let ft: Vec<SVector<f64, D>> = st3
                .iter()
                .map(|s| tangential(&s.contacts[a].force, &self.active_normal(s, a, k)))
                .collect();
            seg_d -= integ([&ft[0], &ft[1], &ft[2]], [&rel[0], &rel[1], &rel[2]], mid);
        }
        e.dissipation += seg_d;
        e.min_segment_dissipation = e.min_segment_dissipation.min(seg_d);
        let st3 = [s0, smid, &*s1];
        let lam: Vec<SVector<f64, 1>> = st3
            .iter()
            .map(|s| SVector::<f64, 1>::new(s.lambda))
            .collect();
        let fu: Vec<SVector<f64, 1>> = st3
            .iter()
            .map(|s| SVector::<f64, 1>::new(self.load_dot_u(s)))
            .collect();
        e.load_work += integ([&lam[0], &lam[1], &lam[2]], [&fu[0], &fu[1], &fu[2]], mid);
        let bet: Vec<SVector<f64, 1>> = st3
            .iter()
            .map(|s| SVector::<f64, 1>::new(s.extra_factor))
            .collect();
        let eu: Vec<SVector<f64, 1>> = st3
            .iter()
            .map(|s| SVector::<f64, 1>::new(self.extra_dot_u(s)))
            .collect();
        e.extra_work += integ([&bet[0], &bet[1], &bet[2]], [&eu[0], &eu[1], &eu[2]], mid);
        s1.energy = e;
    }
}
