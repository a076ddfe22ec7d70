//! The invariants of SPEC §7 of a state (equilibrium, resultant, cones, penetration, energy
//! balance) and the full-model residual.
use nalgebra::SVector;

use super::{tangential, Engine, Invariants, State};

impl<const D: usize> Engine<D> {
    /// Invariants of a state (SPEC §7).
    pub fn invariants(&self, st: &State<D>) -> Invariants {
        let fs = self.force_scale(st);
        let m = self.body.m;
        // Condensed equilibrium S u − λ f̂ − β e − R.
        let mut rvec = vec![0.0; m];
        for (a, c) in st.contacts.iter().enumerate() {
            for d in 0..D {
                if let Some(p) = self.body.dof[a][d] {
                    rvec[p] += c.force[d];
                }
            }
        }
        let su = self.body.apply_schur(&st.u);
        let mut eq: f64 = 0.0;
        for i in 0..m {
            let acc = su[i]
                - (st.lambda * self.body.fhat[i] + st.extra_factor * st.extra_load[i] + rvec[i]);
            eq = eq.max(acc.abs());
        }
        // Resultant (floating body): Σ f and Σ x × f over all nodes of the full load and the
        // contact forces, in reference positions (small-displacement statics).
        let mut resultant = 0.0;
        if self.body.floating {
            let n = self.body.positions.len();
            let mut fsum = SVector::<f64, D>::zeros();
            let mut msum = [0.0f64; 3];
            let mut add = |x: &SVector<f64, D>, f: &SVector<f64, D>| {
                fsum += f;
                if D == 3 {
                    msum[0] += x[1] * f[2] - x[2] * f[1];
                    msum[1] += x[2] * f[0] - x[0] * f[2];
                    msum[2] += x[0] * f[1] - x[1] * f[0];
                } else if D == 2 {
                    msum[2] += x[0] * f[1] - x[1] * f[0];
                }
            };
            for i in 0..n {
                let mut f = SVector::<f64, D>::zeros();
                for d in 0..D {
                    f[d] = st.lambda * self.body.load[D * i + d];
                }
                add(&self.body.positions[i], &f);
            }
            for (a, c) in st.contacts.iter().enumerate() {
                let mut f = c.force;
                for d in 0..D {
                    if let Some(p) = self.body.dof[a][d] {
                        f[d] += st.extra_factor * st.extra_load[p];
                    }
                }
                add(&self.body.x0[a], &f);
            }
            let ls = self.length_scale;
            let mut r: f64 = fsum.amax();
            for v in msum {
                r = r.max(v.abs() / ls);
            }
            resultant = r / fs;
        }
        let mut cone: f64 = 0.0;
        let mut pen: f64 = 0.0;
        for (a, c) in st.contacts.iter().enumerate() {
            if let Some(k) = c.mode.obstacle() {
                let n = self.active_normal(st, a, k);
                let rho = c.force.dot(&n);
                let rt = tangential(&c.force, &n).norm();
                let mu = self.obstacles[k].friction;
                cone = cone.max((rt - mu * rho).max(-rho).max(0.0) / fs);
            }
            let x = self.position(st, a);
            for (k, o) in self.obstacles.iter().enumerate() {
                if st.enabled[k] {
                    if let Some(g) = o.gap(&x, &st.offsets[k]) {
                        pen = pen.max(-g);
                    }
                }
            }
        }
        let u_now = self.strain_energy(st);
        let e = &st.energy;
        let w: f64 = e.obstacle_work.iter().sum::<f64>() + e.load_work + e.extra_work;
        let du = u_now - e.strain_energy_start;
        let scale = w
            .abs()
            .max(du.abs())
            .max(e.load_work.abs())
            .max(e.obstacle_work.iter().fold(0.0f64, |s, x| s.max(x.abs())))
            // Floor: a work of 1e-10 of the force scale over the body's size. Below it (e.g.
            // a body sticking where it stands, doing no work) only round-off is compared.
            .max(1e-10 * fs * self.length_scale)
            .max(1e-300);
        Invariants {
            equilibrium: eq / fs,
            resultant,
            cone,
            penetration: pen.max(0.0),
            energy: ((w - du - e.dissipation - e.snap_dissipation).abs()
                + (-e.snap_dissipation).max(0.0))
                / scale,
            dissipation: e.dissipation,
            strain_energy: u_now,
        }
    }

    /// The energy control of a step or increment from `s0` whose end state has the relative
    /// energy-balance error `e1`: `Some(error at s0)` when it adds more than 1e-7 to it (a
    /// tenth of the SPEC bound of 1e-6 for a whole run), so the step is to be taken shorter;
    /// the start's invariants are computed only when `e1` is that large.
    pub(super) fn energy_error_grows(&self, s0: &State<D>, e1: f64) -> Option<f64> {
        if !(e1 > 1e-7) {
            return None;
        }
        let e0 = self.invariants(s0).energy;
        (e1 > e0 + 1e-8).then_some(e0)
    }

    /// Full-model equilibrium residual `‖K u − λ f − R − β e‖∞` on the free dofs relative to
    /// the force scale (recovers all interior displacements; one sparse solve).
    pub fn full_residual(&self, st: &State<D>) -> f64 {
        let u = self.full_displacement(st);
        let n = u.len();
        let mut f: Vec<f64> = self.body.load.iter().map(|x| st.lambda * x).collect();
        let on_body = !st.extra_body.is_empty();
        if on_body {
            for (fi, e) in f.iter_mut().zip(&st.extra_body) {
                *fi += st.extra_factor * e;
            }
        }
        for (a, c) in st.contacts.iter().enumerate() {
            for d in 0..D {
                if let Some(p) = self.body.dof[a][d] {
                    let extra = if on_body {
                        0.0
                    } else {
                        st.extra_factor * st.extra_load[p]
                    };
                    f[self.body.global_dof(p)] += c.force[d] + extra;
                }
            }
        }
        let k = self.body.stiffness.as_ref();
        let cp = k.symbolic().col_ptr();
        let ri = k.symbolic().row_idx();
        let v = k.val();
        let mut ku = vec![0.0; n];
        for j in 0..n {
            for p in cp[j]..cp[j + 1] {
                ku[ri[p]] += v[p] * u[j];
            }
        }
        // Fixed dofs have u = 0 and carry the support reactions: exclude them.
        let mut free = vec![true; n];
        for g in self.fixed_dofs_hint() {
            free[g] = false;
        }
        let fs = self.force_scale(st);
        (0..n)
            .filter(|&i| free[i])
            .map(|i| (ku[i] - f[i]).abs())
            .fold(0.0, f64::max)
            / fs
    }

    fn fixed_dofs_hint(&self) -> Vec<usize> {
        // Dofs that are neither condensed nor interior are fixed.
        let mut used = vec![false; self.body.n_dof()];
        for k in 0..self.body.m {
            used[self.body.global_dof(k)] = true;
        }
        for g in self.body.interior_dofs() {
            used[*g] = true;
        }
        (0..used.len()).filter(|&g| !used[g]).collect()
    }
}
