//! Event-driven quasi-static frictional contact (thesis §2.2.2 events A–D, §2.3.1 slip
//! equations 2.17–2.20, SPEC §7).
//!
//! Unknowns are the condensed candidate displacements `u_c` and the contact forces on the
//! body. Per candidate node the mode is *free* (force 0), *stick* on obstacle k (the node
//! moves rigidly with the obstacle: `u_a = anchor + offset_k`, exact because obstacles only
//! translate; force unknown, inside the cone) or *slip* on obstacle k (gap 0; force
//! `ρ (n − μ τ)`, `ρ ≥ 0`, on the cone, opposite to the slip direction `τ`).
//!
//! With the modes fixed the equilibrium `S u_c = λ f̂ + β e + R` plus the mode constraints is
//! a saddle-point system; through `M = (S + βNNᵀ)⁻¹` it becomes the small dense system
//! `[G M H, G N; Nᵀ H, 0] (ρ, α) = (targets − G M F_ext, −Nᵀ F_ext)` on the active
//! constraints only (G: constraint rows, H: force directions, N: rigid modes). Its solution is
//! affine in the driving parameter when the geometry is frozen: that is the *predictor*; the
//! next event is the smallest positive root of the event functions along it (A: gap of a free
//! node, exact for planes and spheres; B: `ρ = 0`; C: `|R_t| = μ ρ`; D: reversal of the slip
//! rate, found by the mode check at each segment start). The *corrector* solves the exact
//! equations at the end of the step (exact sphere gap and normal, slip direction equal to the
//! direction of the slip increment over the step — the thesis's force-on-the-cone equations
//! 2.17/2.19 with the direction written as a unit vector, eq. 2.20) by Newton on the gap and
//! a fixed point on the direction, warm-started from the predictor; the step is shortened
//! until the corrector converges and every slip direction turns by less than
//! `Settings::max_slip_turn` within the step. After each event the mode set is checked for
//! consistency on the rates (all complementarity, cone and slip-direction conditions at
//! `s⁺`); violators are switched (active-set search with cycle detection and a cap).
//!
//! Modules: `state` (modes, states, events, outcomes, stages, invariant records, contact
//! sets), `settings`, `linalg` (the small dense solves), `invariants` (SPEC §7 checks of a
//! state), `increment` (the finite increments with every mode an unknown); the stepper —
//! rows, saddle system, slip equations, rates, mode search, predictor, corrector, event
//! location, energy — is still here.
use faer::Mat;
use nalgebra::SVector;

use std::collections::HashSet;

use crate::condense::Condensed;
use crate::obstacle::Obstacle;
use crate::ContactError;

mod increment;
mod invariants;
mod linalg;
mod motion;
mod settings;
mod state;

use linalg::{anderson_mix, finite_solution};
pub use motion::RigidMotion;
pub use settings::Settings;
pub use state::*;

/// Internal: what the incremental fallback of a stage gave.
enum IncrementOutcome<const D: usize> {
    /// An increment converged: its end state.
    Accepted(Box<State<D>>),
    /// No equilibrium continues the path (a limit point on a mechanism).
    Limit,
    /// No increment converged, for no physical reason found.
    Failed,
}

/// Internal: one constraint row.
#[derive(Clone)]
struct Row<const D: usize> {
    a: usize,
    g: SVector<f64, D>,
    h: SVector<f64, D>,
    target: f64,
    rate: f64,
    /// Condensed dof of a stick row (`g = h = e_d`): its block of the matrix is `M`'s.
    stick_dof: Option<usize>,
}

/// Internal: per-slip-node geometry used to build rows.
#[derive(Clone)]
struct SlipGeom<const D: usize> {
    n: SVector<f64, D>,
    proj: SVector<f64, D>,
    tau: SVector<f64, D>,
}

/// Internal: one right-hand side (targets of the rows, load factors).
struct Rhs {
    targets: Vec<f64>,
    lam: f64,
    beta: f64,
}

/// Internal: the solution of a saddle system.
struct Sol<const D: usize> {
    u: Vec<f64>,
    forces: Vec<SVector<f64, D>>,
}

enum SolveFail {
    Inconsistent,
}

/// The event functions a step is located on (each crosses zero at an event): the gap of a
/// free node (A), the normal force of an active one (B), the cone margin `μ ρ − |r_t|` of a
/// sticking one (C).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum EventFn {
    Gap,
    Normal,
    Cone,
}

/// The contact engine: the condensed body, the obstacles and the settings.
pub struct Engine<const D: usize> {
    /// Condensed body.
    pub body: Condensed<D>,
    /// Obstacles.
    pub obstacles: Vec<Obstacle<D>>,
    /// Settings.
    pub settings: Settings,
    /// Length scale (bounding-box diagonal of the candidates, m).
    pub length_scale: f64,
    /// Largest diagonal entry of the condensed stiffness (N/m).
    stiffness_scale: f64,
    /// Gap tolerance in m ([`Settings::gap_tol`], else `gap_tol_rel` × the body's size).
    gap_tol: f64,
}

fn tangential<const D: usize>(v: &SVector<f64, D>, n: &SVector<f64, D>) -> SVector<f64, D> {
    v - n * n.dot(v)
}

/// `n × τ` in 3D (zero otherwise): the in-plane direction perpendicular to τ.
fn perp<const D: usize>(n: &SVector<f64, D>, t: &SVector<f64, D>) -> SVector<f64, D> {
    let mut out = SVector::<f64, D>::zeros();
    if D == 3 {
        out[0] = n[1] * t[2] - n[2] * t[1];
        out[1] = n[2] * t[0] - n[0] * t[2];
        out[2] = n[0] * t[1] - n[1] * t[0];
    }
    out
}

fn angle<const D: usize>(a: &SVector<f64, D>, b: &SVector<f64, D>) -> f64 {
    let na = a.norm();
    let nb = b.norm();
    if na == 0.0 || nb == 0.0 {
        return 0.0;
    }
    let c = (a.dot(b) / (na * nb)).clamp(-1.0, 1.0);
    let s = {
        // |a×b| generalized: sqrt(|a|²|b|² − (a·b)²)
        let x = 1.0 - c * c;
        x.max(0.0).sqrt()
    };
    s.atan2(c)
}

impl<const D: usize> Engine<D> {
    /// Creates an engine; validates obstacles and settings.
    pub fn new(
        body: Condensed<D>,
        obstacles: Vec<Obstacle<D>>,
        settings: Settings,
    ) -> Result<Self, ContactError> {
        settings.validate()?;
        let mut obs = Vec::with_capacity(obstacles.len());
        for o in obstacles {
            o.validate()
                .map_err(|reason| ContactError::InvalidInput { reason })?;
            obs.push(o.normalized());
        }
        let mut lo = body.x0[0];
        let mut hi = body.x0[0];
        for p in &body.x0 {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let length_scale = (hi - lo).norm().max(1e-9);
        let stiffness_scale = body.s_diag_max;
        let gap_tol = settings.gap_tol.unwrap_or_else(|| {
            // the body's size: bounding box of all its nodes, not only the candidates, so that
            // the tolerance does not depend on the candidate set
            let (mut lo, mut hi) = (body.x0[0], body.x0[0]);
            for p in &body.positions {
                lo = lo.inf(p);
                hi = hi.sup(p);
            }
            settings.gap_tol_rel * (hi - lo).norm().max(1e-9)
        });
        Ok(Engine {
            gap_tol,
            stiffness_scale,
            body,
            obstacles: obs,
            settings,
            length_scale,
        })
    }

    /// The gap tolerance in use, m ([`Settings::gap_tol`] if set, else
    /// [`Settings::gap_tol_rel`] times the body's size).
    pub fn gap_tol(&self) -> f64 {
        self.gap_tol
    }

    /// The undeformed, unloaded initial state (all candidates free, obstacles at their
    /// reference positions, λ = 0).
    pub fn initial_state(&self) -> State<D> {
        let nc = self.body.n_candidates();
        State {
            param: 0.0,
            lambda: 0.0,
            extra_factor: 0.0,
            offsets: vec![SVector::zeros(); self.obstacles.len()],
            enabled: vec![true; self.obstacles.len()],
            u: vec![0.0; self.body.m],
            contacts: vec![
                NodeContact {
                    mode: Mode::Free,
                    force: SVector::zeros(),
                    anchor: SVector::zeros(),
                    slip_dir: SVector::zeros(),
                };
                nc
            ],
            extra_load: vec![0.0; self.body.m],
            extra_body: Vec::new(),
            extra_kappa: [0.0; 2],
            energy: Energy {
                obstacle_work: vec![0.0; self.obstacles.len()],
                min_segment_dissipation: 0.0,
                ..Energy::default()
            },
        }
    }

    /// Changes the friction coefficient of obstacle `k`. Slipping contacts on it become
    /// sticking at their current positions when `μ > 0` (their tangential force is inside the
    /// new cone: a frictionless contact carries none); sticking contacts become slipping when
    /// `μ = 0` (their tangential force is then released by the next stage's mode search).
    pub fn set_friction(
        &mut self,
        k: usize,
        mu: f64,
        st: &mut State<D>,
    ) -> Result<(), ContactError> {
        if !(mu.is_finite() && mu >= 0.0) || k >= self.obstacles.len() {
            return Err(ContactError::InvalidInput {
                reason: format!("set_friction: obstacle {k}, μ = {mu}"),
            });
        }
        self.obstacles[k].friction = mu;
        for a in 0..st.contacts.len() {
            let ua = self.node_u(&st.u, a);
            let c = &mut st.contacts[a];
            match c.mode {
                Mode::Slip { obstacle } if obstacle == k && mu > 0.0 => {
                    c.mode = Mode::Stick { obstacle };
                    c.anchor = ua - st.offsets[k];
                    c.slip_dir = SVector::zeros();
                }
                Mode::Stick { obstacle } if obstacle == k && mu == 0.0 => {
                    c.mode = Mode::Slip { obstacle };
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Reference position + displacement of candidate `a`.
    pub fn position(&self, st: &State<D>, a: usize) -> SVector<f64, D> {
        self.body.x0[a] + self.body.node_vec(&st.u, a)
    }

    fn node_u(&self, u: &[f64], a: usize) -> SVector<f64, D> {
        self.body.node_vec(u, a)
    }

    fn minv_vec(&self, v: &[f64]) -> Vec<f64> {
        let m = self.body.m;
        let mut out = vec![0.0; m];
        for (j, &vj) in v.iter().enumerate() {
            if vj != 0.0 {
                for (o, mij) in out.iter_mut().zip(self.body.minv.col_as_slice(j)) {
                    *o += mij * vj;
                }
            }
        }
        out
    }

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
    fn load_dot_u(&self, st: &State<D>) -> f64 {
        let fu: f64 = self.body.fhat.iter().zip(&st.u).map(|(a, b)| a * b).sum();
        fu + st.lambda * self.body.kappa + st.extra_factor * st.extra_kappa[0]
    }

    /// `eᵀ u` of the extra load against the full displacement, from condensed data.
    fn extra_dot_u(&self, st: &State<D>) -> f64 {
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

    /// Moves obstacle `k`, which must touch no candidate, to `offset` from its reference
    /// position: a jump through free space (no work, no event). Refused when a contact is on
    /// `k` or a candidate would be inside it at the new place.
    pub fn set_offset(
        &self,
        st: &mut State<D>,
        k: usize,
        offset: SVector<f64, D>,
    ) -> Result<(), ContactError> {
        if st.contacts.iter().any(|c| c.mode.obstacle() == Some(k)) {
            return Err(ContactError::InvalidInput {
                reason: format!(
                    "obstacle '{}' carries contacts: it can only be moved by a stage",
                    self.obstacles[k].name
                ),
            });
        }
        for a in 0..st.contacts.len() {
            let x = self.position(st, a);
            if let Some(g) = self.obstacles[k].gap(&x, &offset) {
                if g < 0.0 {
                    return Err(ContactError::InvalidInput {
                        reason: format!(
                            "obstacle '{}' moved to offset {:?} would contain node {} (gap {g:.3e} m)",
                            self.obstacles[k].name,
                            offset.as_slice(),
                            self.body.nodes[a]
                        ),
                    });
                }
            }
        }
        st.offsets[k] = offset;
        Ok(())
    }

    /// Takes obstacle `k` out of the problem (`enabled = false`: its contacts are released,
    /// which is only allowed when it carries no force) or back in (refused when a candidate is
    /// inside it).
    pub fn set_enabled(
        &self,
        st: &mut State<D>,
        k: usize,
        enabled: bool,
    ) -> Result<(), ContactError> {
        if !enabled {
            if st.contacts.iter().any(|c| c.mode.obstacle() == Some(k)) {
                return Err(ContactError::InvalidInput {
                    reason: format!(
                        "obstacle '{}' carries contacts: transfer them to a load first",
                        self.obstacles[k].name
                    ),
                });
            }
        } else {
            let off = st.offsets[k];
            for a in 0..st.contacts.len() {
                let x = self.position(st, a);
                if let Some(g) = self.obstacles[k].gap(&x, &off) {
                    if g < 0.0 {
                        return Err(ContactError::InvalidInput {
                            reason: format!(
                                "enabling obstacle '{}': node {} is inside it (gap {g:.3e} m)",
                                self.obstacles[k].name, self.body.nodes[a]
                            ),
                        });
                    }
                }
            }
        }
        st.enabled[k] = enabled;
        Ok(())
    }

    /// Replaces the contact forces of obstacle `k` by an equal extra load at the same
    /// candidate dofs (no jump in the state: equilibrium holds as before), releases those
    /// contacts and disables `k`. The previous extra load `β e` is folded in and β set to 1,
    /// so a stage with `extra_rate = −1` over length 1 ramps the transferred support to zero.
    pub fn transfer_to_load(&self, st: &mut State<D>, k: usize) {
        let mut forces = vec![0.0; self.body.m];
        for (a, c) in st.contacts.iter_mut().enumerate() {
            if c.mode.obstacle() == Some(k) {
                for d in 0..D {
                    if let Some(p) = self.body.dof[a][d] {
                        forces[p] += c.force[d];
                    }
                }
                c.mode = Mode::Free;
                c.force = SVector::zeros();
                c.slip_dir = SVector::zeros();
            }
        }
        if k < st.enabled.len() {
            st.enabled[k] = false;
        }
        let beta = st.extra_factor;
        let extra: Vec<f64> = forces
            .iter()
            .zip(&st.extra_load)
            .map(|(f, e)| f + beta * e)
            .collect();
        let mut body = std::mem::take(&mut st.extra_body);
        let kappa = st.extra_kappa;
        self.set_extra_load(st, extra);
        if !body.is_empty() {
            // A body load folded in at β: the new extra load (per unit β = 1) is the old one
            // times β plus the transferred forces, which sit on candidate dofs.
            for x in body.iter_mut() {
                *x *= beta;
            }
            for (p, f) in forces.iter().enumerate() {
                body[self.body.global_dof(p)] += f;
            }
            st.extra_body = body;
            st.extra_kappa = [beta * kappa[0], beta * beta * kappa[1]];
        }
        st.extra_factor = 1.0;
    }

    /// Replaces the extra load (condensed, at candidate dofs) keeping the factor β.
    pub fn set_extra_load(&self, st: &mut State<D>, extra: Vec<f64>) {
        assert_eq!(extra.len(), self.body.m);
        st.extra_load = extra;
        st.extra_body.clear();
        st.extra_kappa = [0.0; 2];
    }

    /// Sets a full-length extra load `e` on the whole body (`D n`, N per unit β; e.g. a body
    /// force for a grasp-margin test) with β = 0: a following stage with `extra_rate` ramps
    /// it. The engine condenses it onto the candidates with one sparse solve, and the strain
    /// energy, the load work, the recovered displacement and the full residual account for
    /// its interior part. Refused while an extra load acts (β e ≠ 0).
    pub fn set_body_load(&self, st: &mut State<D>, e: &[f64]) -> Result<(), ContactError> {
        if st.extra_factor != 0.0 && st.extra_load.iter().any(|&x| x != 0.0) {
            return Err(ContactError::InvalidInput {
                reason: format!(
                    "set_body_load: an extra load acts (β = {:e}); ramp it to zero first",
                    st.extra_factor
                ),
            });
        }
        let c = self.body.condense_load(e)?;
        st.extra_load = c.hat;
        st.extra_body = e.to_vec();
        st.extra_kappa = c.kappa;
        st.extra_factor = 0.0;
        Ok(())
    }

    fn force_scale(&self, st: &State<D>) -> f64 {
        let mut s: f64 = 0.0;
        for v in &self.body.fhat {
            s = s.max((st.lambda * v).abs());
        }
        for v in &st.extra_load {
            s = s.max((st.extra_factor * v).abs());
        }
        for c in &st.contacts {
            s = s.max(c.force.amax());
        }
        // Floor: 1e-5 of the force the displacement would produce through the stiffest dof.
        // It matters only where the forces are that small against the stiffness times the
        // displacement: a floating body turning through a mechanism (an ellipse rotating
        // between round fingers) carries a rigid part many orders above its deformation, and
        // the round-off of `S u` (measured: 4e-15 of `max S_ii · max |u|`) divided by forces
        // near zero read as an equilibrium error of up to 1e286.
        let umax = st.u.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        s.max(1e-5 * self.stiffness_scale * umax).max(1e-300)
    }

    fn rows_for(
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
    fn state_geometry(&self, st: &State<D>) -> Vec<Option<SlipGeom<D>>> {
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

    fn build_rows(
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

    /// Column of the saddle matrix for a force direction `h` at candidate `a`:
    /// `(G M h, Nᵀ h)` over the rows (length rows + modes).
    fn saddle_column(&self, rows: &[Row<D>], a: usize, h: &SVector<f64, D>, out: &mut [f64]) {
        let nc = rows.len();
        let minv = &self.body.minv;
        let modes = &self.body.modes;
        let dof = &self.body.dof;
        // (M h)_p = Σ_e M[p, q_e] h_e: columns q_e of M (contiguous) scaled by h_e; G reads
        // only the dofs of each row's node.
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
        for (i, ri) in rows.iter().enumerate() {
            let mut acc = 0.0;
            for d in 0..D {
                let gi = ri.g[d];
                if gi == 0.0 {
                    continue;
                }
                let Some(p) = dof[ri.a][d] else { continue };
                let mut mh = 0.0;
                for &(c, he) in &cols[..nq] {
                    mh += c[p] * he;
                }
                acc += gi * mh;
            }
            out[i] = acc;
        }
        for q in 0..self.body.n_modes() {
            let mut acc = 0.0;
            for e in 0..D {
                if let Some(p) = dof[a][e] {
                    acc += modes[(p, q)] * h[e];
                }
            }
            out[nc + q] = acc;
        }
    }

    /// The dense saddle matrix `[G M H, G N; Nᵀ H, 0]` of the rows.
    fn saddle_matrix(&self, rows: &[Row<D>]) -> Mat<f64> {
        let nr = self.body.n_modes();
        let nc = rows.len();
        let n = nc + nr;
        let mut a_mat = Mat::<f64>::zeros(n, n);
        let mut col = vec![0.0; n];
        for (j, rj) in rows.iter().enumerate() {
            self.saddle_column(rows, rj.a, &rj.h, &mut col);
            for i in 0..n {
                a_mat[(i, j)] = col[i];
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
        a_mat
    }

    /// Right-hand side `(targets − G M F_ext, −Nᵀ F_ext)` and `M F_ext` for the load factors
    /// of `rhs`.
    fn saddle_rhs(&self, st: &State<D>, rows: &[Row<D>], rhs: &Rhs) -> (Vec<f64>, Vec<f64>) {
        let nr = self.body.n_modes();
        let nc = rows.len();
        let m = self.body.m;
        let (lam, beta) = (rhs.lam, rhs.beta);
        let me = if beta != 0.0 {
            self.minv_vec(&st.extra_load)
        } else {
            vec![0.0; m]
        };
        let ul: Vec<f64> = (0..m)
            .map(|k| lam * self.body.minv_fhat[k] + beta * me[k])
            .collect();
        let mut b = vec![0.0; nc + nr];
        for (i, ri) in rows.iter().enumerate() {
            b[i] = rhs.targets[i] - ri.g.dot(&self.node_u(&ul, ri.a));
        }
        let modes = &self.body.modes;
        for q in 0..nr {
            let mut acc = 0.0;
            for k in 0..m {
                acc += modes[(k, q)] * (lam * self.body.fhat[k] + beta * st.extra_load[k]);
            }
            b[nc + q] = -acc;
        }
        (b, ul)
    }

    /// Displacement and forces from the saddle unknowns `x` (row multipliers, then mode
    /// amplitudes): `u = M F_ext + M Σ h_j x_j + N α`.
    fn saddle_solution(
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

    /// Solves a system whose leading unknowns are the multipliers of `rows` (the saddle
    /// matrix, or the Newton Jacobian that borders it). Rows of sticking nodes have `g = h =
    /// e_d`, so their block is the principal submatrix `M_FF` of the SPD `M` on their dofs, the
    /// same for every solve while the stick set is: with many of them it is factored once
    /// (Cholesky, cached in the [`Workspace`] across the solves of a stage) and the rest solved by its Schur complement,
    /// `(J_VV − J_VF M_FF⁻¹ J_FV) z_V = b_V − J_VF M_FF⁻¹ b_F` (dense LU as in
    /// [`Self::dense_solve`]); otherwise, or when the Schur complement is singular, the whole
    /// system goes to [`Self::dense_solve_info`].
    fn solve_system(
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
    fn solve(
        &self,
        st: &State<D>,
        rows: &[Row<D>],
        rhs: &Rhs,
        ws: &mut Workspace,
    ) -> Result<Sol<D>, SolveFail> {
        ws.solves += 1;
        let a_mat = self.saddle_matrix(rows);
        let (b, ul) = self.saddle_rhs(st, rows, rhs);
        let x = self.solve_system(ws, &a_mat, &b, false, rows)?.0;
        self.saddle_solution(st, rows, &x, &ul)
    }

    fn rates(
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

    /// Solves the mode system with the slip directions of `dir_nodes` as unknowns: the
    /// thesis's eqs. 2.17–2.20 (force on the cone opposite to the slip, one slide angle per
    /// slipping node in its tangent plane). Newton runs on all unknowns at once — the row
    /// multipliers and mode amplitudes `x` of the saddle system and the angles `θ` — so that
    /// mode sets whose saddle matrix is singular for fixed directions (every contact slipping,
    /// the rigid slide fixed only by the direction equations) are solved too. `base = None`:
    /// rate problem at `st`; `Some(s0)`: the increment from `s0` to the target state `st`
    /// (slip measured relative to the obstacle). Returns the solution and the size of the last
    /// angle step (0 when converged); the final directions are left in `geom`.
    fn solve_dirs(
        &self,
        st: &State<D>,
        base: Option<&State<D>>,
        geom: &mut [Option<SlipGeom<D>>],
        dir_nodes: &[usize],
        omega_nodes: &[usize],
        stage: &Stage<D>,
        ws: &mut Workspace,
    ) -> Result<(Sol<D>, f64), SolveFail> {
        // Rate problem only: a slipping node with a non-zero force keeps its force on the
        // cone while the force turns (τ̇ = ω τ⊥): one more unknown (the τ⊥ force rate) and one
        // more equation (its slip rate is along τ).
        let mk_rows = |geom: &[Option<SlipGeom<D>>]| {
            let mut rows = self.build_rows(st, geom, &stage.velocity);
            for &a in omega_nodes {
                let g = geom[a].as_ref().expect("slip");
                let k = st.contacts[a].mode.obstacle().expect("active");
                let tp = perp(&g.n, &g.tau);
                // A node on a symmetry plane slipping in it cannot slip across it (that dof
                // is fixed): its row would be zero.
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
        };
        let main_rhs = |rows: &[Row<D>]| match base {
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
        };
        let rows0 = mk_rows(geom);
        if dir_nodes.is_empty() {
            let sol = self.solve(st, &rows0, &main_rhs(&rows0), ws)?;
            return Ok((sol, 0.0));
        }
        let nc = rows0.len();
        let n = nc + self.body.n_modes();
        let nd = dir_nodes.len();
        // The slip row of each direction node (one row per slipping node, in node order).
        let row_of: Vec<usize> = dir_nodes
            .iter()
            .map(|&a| rows0.iter().position(|r| r.a == a).expect("slip row"))
            .collect();
        // What the slip is measured from: u₀ + obstacle motion (step) or the obstacle velocity
        // (rates); and the motion scale below which a slip is round-off (1e-9 of it).
        let mut motion: f64 = 0.0;
        let base_of: Vec<SVector<f64, D>> = dir_nodes
            .iter()
            .map(|&a| {
                let k = st.contacts[a].mode.obstacle().expect("active");
                match base {
                    Some(s0) => self.node_u(&s0.u, a) + (st.offsets[k] - s0.offsets[k]),
                    None => self.vel(stage, k),
                }
            })
            .collect();
        match base {
            Some(s0) => {
                for (k, v) in st.u.iter().enumerate() {
                    motion = motion.max((v - s0.u[k]).abs());
                }
                for k in 0..self.obstacles.len() {
                    motion = motion.max((st.offsets[k] - s0.offsets[k]).amax());
                }
            }
            None => {
                for v in &stage.velocity {
                    motion = motion.max(v.amax());
                }
            }
        }
        let minv = &self.body.minv;
        let dof = &self.body.dof;
        // Residual R(x, θ) = (A x − b, F) with F_i = τ⊥_i · (u_i − base_i) and its Jacobian.
        // `theta`: the angles accumulated from the start (a node whose slip is round-off keeps
        // its direction: equation θ_i = 0).
        // Returns (R, J, slip scale, round-off floor of the slip equations and of A x − b).
        type Eval = (Vec<f64>, Mat<f64>, f64, [f64; 2]);
        // The saddle matrix changes with θ only in the slip columns of the direction nodes.
        let a0 = self.saddle_matrix(&rows0);
        // The D×D blocks M_{a_i, a_r} between each direction node i and each row's node r
        // (fixed while the directions turn), with g_r folded in for the columns, and the rigid
        // modes at the direction nodes: the Jacobian is then assembled from D-vectors only.
        type Blk<const D: usize> = nalgebra::SMatrix<f64, D, D>;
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
        // gb[j][i] = M_{a_j a_i} g_i: the column of a force h at dir node j has entries gb·h.
        let gb: Vec<Vec<SVector<f64, D>>> = mb
            .iter()
            .map(|bj| bj.iter().zip(&rows0).map(|(b, rr)| b * rr.g).collect())
            .collect();
        let nmodes = self.body.n_modes();
        let modes = &self.body.modes;
        let nvec: Vec<Vec<SVector<f64, D>>> = dir_nodes
            .iter()
            .map(|&ai| {
                (0..nmodes)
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
        let eval = |geom: &[Option<SlipGeom<D>>], x: &[f64], theta: &[f64]| -> Eval {
            let rows = mk_rows(geom);
            let mut jac = Mat::<f64>::zeros(n + nd, n + nd);
            jac.as_mut().submatrix_mut(0, 0, n, n).copy_from(&a0);
            let hprime: Vec<SVector<f64, D>> = dir_nodes
                .iter()
                .map(|&a| {
                    let g = geom[a].as_ref().expect("slip");
                    let k = st.contacts[a].mode.obstacle().expect("active");
                    perp(&g.n, &g.tau) * (-self.obstacles[k].friction)
                })
                .collect();
            for (j, _) in dir_nodes.iter().enumerate() {
                let h = rows[row_of[j]].h;
                let hp = hprime[j];
                let xj = x[row_of[j]];
                for i in 0..nc {
                    jac[(i, row_of[j])] = gb[j][i].dot(&h);
                    jac[(i, n + j)] = xj * gb[j][i].dot(&hp);
                }
                for q in 0..nmodes {
                    jac[(nc + q, row_of[j])] = nvec[j][q].dot(&h);
                    jac[(nc + q, n + j)] = xj * nvec[j][q].dot(&hp);
                }
            }
            let (b, ul) = self.saddle_rhs(st, &rows, &main_rhs(&rows));
            // r = A x − b column by column (contiguous), with the size of its terms.
            let mut r: Vec<f64> = b.iter().map(|v| -v).collect();
            r.resize(n + nd, 0.0);
            let mut ax_scale: f64 = b.iter().fold(0.0, |m, v| m.max(v.abs()));
            for j in 0..n {
                let xj = x[j];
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
            let mut ws = Vec::with_capacity(nd);
            for (i, &ai) in dir_nodes.iter().enumerate() {
                let g = geom[ai].as_ref().expect("slip");
                let tp = perp(&g.n, &g.tau);
                // u_i = ul_i + Σ_r M_{i r} h_r x_r + N_i α; the row of τ⊥ᵀ u_i in x.
                let mut u_i = self.node_u(&ul, ai);
                for (rr, (row, blk)) in rows.iter().zip(&mb[i]).enumerate() {
                    let v = blk * row.h;
                    jac[(n + i, rr)] = tp.dot(&v);
                    u_i += v * x[rr];
                }
                for q in 0..nmodes {
                    jac[(n + i, nc + q)] = tp.dot(&nvec[i][q]);
                    u_i += nvec[i][q] * x[nc + q];
                }
                let w = tangential(&(u_i - base_of[i]), &g.n);
                wscale = wscale.max(w.norm());
                u_scale = u_scale.max(u_i.amax()).max(base_of[i].amax());
                ws.push(w);
                for j in 0..nd {
                    jac[(n + i, n + j)] = x[row_of[j]] * tp.dot(&(mb[i][row_of[j]] * hprime[j]));
                }
                jac[(n + i, n + i)] -= w.dot(&g.tau);
                r[n + i] = w.dot(&tp);
            }
            let floor = 1e-9 * motion.max(wscale);
            for i in 0..nd {
                if ws[i].norm() <= floor {
                    for j in 0..n + nd {
                        jac[(n + i, j)] = 0.0;
                    }
                    jac[(n + i, n + i)] = 1.0;
                    r[n + i] = theta[i];
                }
            }
            (r, jac, wscale, [1e-12 * u_scale, 1e-12 * ax_scale])
        };
        let rotate = |geom: &mut [Option<SlipGeom<D>>], i: usize, d: f64| {
            let g = geom[dir_nodes[i]].as_mut().expect("slip");
            let tp = perp(&g.n, &g.tau);
            g.tau = (g.tau * d.cos() + tp * d.sin()).normalize();
        };
        // Start: the saddle solution for the starting directions (least squares when they
        // leave it singular).
        let mut x = if base.is_some() && omega_nodes.is_empty() {
            // Corrector: the predicted state `st` gives the start directly — a stick row's
            // multiplier is its force component, a slip row's the normal force ρ, and the mode
            // amplitudes are α = Nᵀu (M F ⊥ N for self-equilibrated F).
            let mut x0 = vec![0.0; n];
            for (i, ri) in rows0.iter().enumerate() {
                let f = st.contacts[ri.a].force;
                x0[i] = match st.contacts[ri.a].mode {
                    Mode::Slip { .. } => f.dot(&ri.g),
                    _ => f.dot(&ri.h),
                };
            }
            for q in 0..self.body.n_modes() {
                x0[nc + q] = (0..self.body.m)
                    .map(|k| self.body.modes[(k, q)] * st.u[k])
                    .sum();
            }
            x0
        } else {
            ws.solves += 1;
            let (b, _) = self.saddle_rhs(st, &rows0, &main_rhs(&rows0));
            self.solve_system(ws, &a0, &b, true, &rows0)?.0
        };
        let start: Vec<Option<SlipGeom<D>>> = geom.to_vec();
        let x_start = x.clone();
        let mut theta = vec![0.0; nd];
        // Converged steps must also leave a vanishing residual (a least-squares step can
        // stagnate on an inconsistent system, e.g. every contact slipping under a load
        // outside the friction cones).
        let residual_ok = |geom: &[Option<SlipGeom<D>>], x: &[f64], theta: &[f64]| {
            let (r, _, wscale, floor) = eval(geom, x, theta);
            let amax = |v: &[f64]| v.iter().fold(0.0f64, |m, y| m.max(y.abs()));
            amax(&r[..n]) <= floor[1].max(1e-300)
                && amax(&r[n..]) <= (1e-9 * wscale.max(motion)).max(floor[0]).max(1e-300)
        };
        let mut last_step = f64::INFINITY;
        let mut last_singular = false;
        for _it in 0..self.settings.max_direction_iterations {
            let (r, jac, _, _) = eval(geom, &x, &theta);
            ws.solves += 1;
            let neg: Vec<f64> = r.iter().map(|v| -v).collect();
            // A singular Jacobian (e.g. a direction left undetermined by a vanishing force
            // and slip) gets the minimum-norm step; the residual check below decides.
            let Ok((step, singular)) = self.solve_system(ws, &jac, &neg, true, &rows0) else {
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
                let d =
                    step[n + i].clamp(-self.settings.max_angle_step, self.settings.max_angle_step);
                smax = smax.max(d.abs());
                theta[i] += d;
                rotate(geom, i, d);
            }
            last_step = smax;
            if smax <= 1e-10 && dxmax <= 1e-9 * xmax.max(1e-300) {
                last_step = 0.0;
                break;
            }
            // Angles of nodes with tiny slips are determined only to round-off / slip: accept
            // small steps once the residual is at round-off.
            if smax <= 1e-6 && residual_ok(geom, &x, &theta) {
                last_step = 0.0;
                break;
            }
        }
        // Quadratic convergence with a regular Jacobian leaves the residual at its noise
        // floor; only least-squares steps need the residual test.
        if last_step == 0.0 && last_singular && !residual_ok(geom, &x, &theta) {
            last_step = f64::INFINITY;
        }
        if last_step > 1e-6 && self.settings.homotopy_fallback {
            // Newton failed: continue from the start z₀ = (x₀, θ = 0) by the Newton homotopy
            // H(z, t) = R(z) − (1 − t) R(z₀), whose t = 0 solution is known and whose t = 1
            // solutions are those of R.
            match self
                .direction_homotopy(&start, &x_start, n, nd, &eval, &rotate, ws)
                .filter(|(g, xh, th)| residual_ok(g, xh, th))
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
        let rows = mk_rows(geom);
        let (_, ul) = self.saddle_rhs(st, &rows, &main_rhs(&rows));
        let sol = self.saddle_solution(st, &rows, &x, &ul)?;
        Ok((sol, last_step))
    }

    /// Homotopy fallback of the slip Newton: tracks `R(z) − (1 − t) R(z₀) = 0`, `z = (x, θ)`,
    /// from `z₀` at `t = 0` to `t = 1` with the generic tracker of `softgrasp_homotopy` (real
    /// segment, no end game), then accepts the endpoint only if one more Newton step on `R`
    /// moves the angles by at most 1e-8 rad. Returns the final geometry, saddle unknowns and
    /// angles (the caller also checks the residual).
    #[allow(clippy::type_complexity)]
    fn direction_homotopy(
        &self,
        start: &[Option<SlipGeom<D>>],
        x0: &[f64],
        n: usize,
        nd: usize,
        eval: &(dyn Fn(&[Option<SlipGeom<D>>], &[f64], &[f64]) -> (Vec<f64>, Mat<f64>, f64, [f64; 2])
              + Sync),
        rotate: &(dyn Fn(&mut [Option<SlipGeom<D>>], usize, f64) + Sync),
        ws: &mut Workspace,
    ) -> Option<(Vec<Option<SlipGeom<D>>>, Vec<f64>, Vec<f64>)> {
        use softgrasp_homotopy::track::{track_path, FnHomotopy, TrackStatus, TrackerSettings};
        type C = num_complex::Complex64;
        let nz = n + nd;
        let theta0 = vec![0.0; nd];
        let r0 = eval(start, x0, &theta0).0;
        // Solves inside the tracker's callback (which must be `Sync`): counted locally.
        let count = std::sync::atomic::AtomicUsize::new(0);
        let at = |theta: &[f64]| {
            let mut g = start.to_vec();
            for (i, &d) in theta.iter().enumerate() {
                rotate(&mut g, i, d);
            }
            g
        };
        let hom = FnHomotopy::new(
            nz,
            |z: &[C], t: C, h: &mut [C], hx: &mut [C], ht: &mut [C]| {
                let zr: Vec<f64> = z.iter().map(|v| v.re).collect();
                if zr.iter().any(|v| !v.is_finite()) {
                    h.iter_mut().for_each(|v| *v = C::new(f64::NAN, 0.0));
                    return;
                }
                let theta = &zr[n..];
                let (r, jac, _, _) = eval(&at(theta), &zr[..n], theta);
                count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                for i in 0..nz {
                    h[i] = C::new(r[i] - (1.0 - t.re) * r0[i], 0.0);
                    ht[i] = C::new(r0[i], 0.0);
                    for j in 0..nz {
                        hx[i * nz + j] = C::new(jac[(i, j)], 0.0);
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
        let mut g = at(&theta);
        // Acceptance: the endpoint solves R to the Newton tolerance (checked by one more step).
        let (r, jac, _, _) = eval(&g, &x, &theta);
        ws.solves += 1;
        let neg: Vec<f64> = r.iter().map(|v| -v).collect();
        let step = self.dense_solve(ws, &jac, &neg, false).ok()?;
        if !(step[n..].iter().fold(0.0f64, |m, v| m.max(v.abs())) <= 1e-8) {
            return None;
        }
        for j in 0..n {
            x[j] += step[j];
        }
        for i in 0..nd {
            theta[i] += step[n + i];
            rotate(&mut g, i, step[n + i]);
        }
        Some((g, x, theta))
    }

    /// `Unsupported` at `st`, with the rigid motion named; `would` defaults to `Slide` while
    /// any contact is active, else `Fall`.
    fn unsupported(&self, st: &State<D>, stage: &Stage<D>, would: Option<Would>) -> Status {
        let any_active = st.contacts.iter().any(|c| c.mode != Mode::Free);
        Status::Unsupported {
            would: would.unwrap_or(if any_active {
                Would::Slide
            } else {
                Would::Fall
            }),
            param: st.param,
            motion: self.free_motion(st, stage),
        }
    }

    fn vel(&self, stage: &Stage<D>, k: usize) -> SVector<f64, D> {
        stage
            .velocity
            .get(k)
            .copied()
            .unwrap_or_else(SVector::zeros)
    }

    /// Contact normal of an active node at the state.
    fn active_normal(&self, st: &State<D>, a: usize, k: usize) -> SVector<f64, D> {
        self.obstacles[k].normal(&self.position(st, a), &st.offsets[k])
    }

    /// Mode consistency check on the rates; switches violators (logging events). Returns
    /// the rates of the consistent mode set.
    fn mode_search(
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

    fn touching(&self, st: &State<D>, a: usize, tol: f64) -> Option<usize> {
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

    fn activate(&self, st: &mut State<D>, a: usize, k: usize, rel_rate: Option<SVector<f64, D>>) {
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
    fn release(&self, st: &mut State<D>, a: usize, events: &mut Vec<Event>) {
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
    fn to_slip(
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
    fn to_stick(&self, st: &mut State<D>, a: usize, events: &mut Vec<Event>) {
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

    fn event(&self, st: &State<D>, kind: EventKind, a: usize, k: usize) -> Event {
        Event {
            kind,
            node: self.body.nodes[a],
            obstacle: k,
            param: st.param,
            lambda: st.lambda,
        }
    }

    /// Step over which no slip direction is predicted to turn by more than 0.8 ×
    /// `max_slip_turn`: a slipping node's force turns at `ω = −Ṙ·τ⊥ / (μ ρ)` (from the rate
    /// solution); nodes slipping slower than `turn_check_fraction` × the fastest are exempt,
    /// as in the corrector's check.
    fn turn_step(&self, st: &State<D>, r: &Sol<D>, stage: &Stage<D>) -> f64 {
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
    fn predict_event(&self, st: &State<D>, r: &Sol<D>, stage: &Stage<D>) -> f64 {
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

    /// Exact state at `st.param + h` with the modes of `st`: predictor + corrector.
    /// Returns `None` when the corrector does not converge or a slip direction turns too much.
    ///
    /// The start of the iteration is the affine predictor, or with `guess = (a, b, w)` the
    /// blend `(1 − w) a + w b` of two corrected states of the same segment around `h` (second
    /// order in the distance between them: the mid-step state of the energy integral and the
    /// event location start there).
    fn correct(
        &self,
        st: &State<D>,
        r: &Sol<D>,
        stage: &Stage<D>,
        h: f64,
        guess: Option<(&State<D>, &State<D>, f64)>,
        ws: &mut Workspace,
    ) -> Option<State<D>> {
        let mut s1 = st.clone();
        s1.param = st.param + h;
        s1.lambda = st.lambda + h * stage.load_rate;
        s1.extra_factor = st.extra_factor + h * stage.extra_rate;
        for k in 0..self.obstacles.len() {
            s1.offsets[k] = st.offsets[k] + self.vel(stage, k) * h;
        }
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

    /// Most violated event function on a corrected state `s1` (normalized so that
    /// < −1 is a violation): returns `(normalized value, node, function, value)`.
    fn worst_violation(&self, s1: &State<D>) -> (f64, usize, EventFn, f64) {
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
    fn event_value(&self, s1: &State<D>, a: usize, kind: EventFn) -> f64 {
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

    /// Adds the work and dissipation of the segment `s0 → s1` to `s1.energy`: Simpson's rule
    /// through the mid-step state `sm` when the path is curved (exact for the quadratic
    /// interpolation; error O(h⁴)), the trapezoid rule (exact) for affine segments.
    fn accumulate(&self, s0: &State<D>, sm: Option<&State<D>>, s1: &mut State<D>) {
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
            let proportional = |w: &[(f64, increment::Stall)]| match (w[0].1, w[1].1) {
                (
                    increment::Stall::Stalled {
                        residual: r0,
                        unbalanced: true,
                    },
                    increment::Stall::Stalled {
                        residual: r1,
                        unbalanced: true,
                    },
                ) => {
                    let ratio = (r0 / r1) / (w[0].0 / w[1].0);
                    r1 > 0.0 && (0.5..=2.0).contains(&ratio)
                }
                _ => false,
            };
            let residual = |s: &increment::Stall| match s {
                increment::Stall::Stalled { residual, .. } => *residual,
                increment::Stall::Diverged => f64::INFINITY,
            };
            let limit = (0..stalls.len().saturating_sub(2)).any(|i| {
                stalls[i..i + 3].windows(2).all(proportional)
                    && stalls[i + 3..]
                        .iter()
                        .all(|(_, s)| residual(s) <= residual(&stalls[i].1))
            });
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
            while h < 4.0 * h_max {
                if let Ok(inc) = self.increment(st, stage, h.min(h_max), ws) {
                    return accept(inc, events, ws, st.param, h.min(h_max));
                }
                h *= 4.0;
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
    fn stuck_switch(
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

    /// Steps from `st` by at most `h_full` with fixed modes, stopping exactly (to tolerance)
    /// at the first event function that would be violated; `None` if no progress is possible.
    fn locate(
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

    /// Per candidate: the obstacle it touches (`None`: free) and `u_a − offset_k` (`u_a`).
    fn contact_positions(&self, st: &State<D>) -> Vec<(Option<usize>, SVector<f64, D>)> {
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
    fn slipped_since(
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

    fn gross_slip(&self, st: &State<D>, stage: &Stage<D>) -> Option<Status> {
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

    /// The active contacts of a state as mesh node ids: per obstacle, and the sliding ones.
    pub fn active_sets(&self, st: &State<D>) -> ActiveSets {
        let mut s = ActiveSets {
            by_obstacle: vec![Vec::new(); self.obstacles.len()],
            sliding: Vec::new(),
        };
        for (a, c) in st.contacts.iter().enumerate() {
            let Some(k) = c.mode.obstacle() else { continue };
            let node = self.body.nodes[a];
            s.by_obstacle[k].push(node);
            if matches!(c.mode, Mode::Slip { .. }) {
                s.sliding.push(node);
            }
        }
        s
    }

    /// Total contact force on the body from obstacle `k` (N).
    pub fn obstacle_force(&self, st: &State<D>, k: usize) -> SVector<f64, D> {
        let mut f = SVector::zeros();
        for c in &st.contacts {
            if c.mode.obstacle() == Some(k) {
                f += c.force;
            }
        }
        f
    }

    /// Full displacement vector (length `D n`) of a state.
    pub fn full_displacement(&self, st: &State<D>) -> Vec<f64> {
        self.body
            .recover_with(&st.u, st.lambda, &st.extra_body, st.extra_factor)
    }
}
