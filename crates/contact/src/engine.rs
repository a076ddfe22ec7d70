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
//! Modules, one per stage: `state` (modes, states, events, outcomes, stages, invariant
//! records, contact sets), `settings`, `rows` (constraint rows and the condensed saddle
//! system), `linalg` (the small dense solves), `rates` (saddle solves and the rate problem),
//! `slip` (the slip-direction equations), `modes` (mode determination and the one place a
//! contact changes mode), `predictor`, `corrector`, `events` (event functions and their
//! location), `energy`, `invariants` (SPEC §7 checks of a state), `increment` (the finite
//! increments with every mode an unknown), `motion` (the free rigid motion of an unsupported
//! body) and `stepper` (a stage from event to event). This file holds the engine itself: its
//! construction, loads, offsets and the queries of a state.

use faer::Mat;
use nalgebra::SVector;

use std::collections::HashSet;

use crate::condense::Condensed;
use crate::obstacle::Obstacle;
use crate::ContactError;

mod corrector;
mod energy;
mod events;
mod increment;
mod invariants;
mod linalg;
mod modes;
mod motion;
mod predictor;
mod rates;
mod rows;
mod settings;
mod slip;
mod state;
mod stepper;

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
    /// No quasi-static continuation and no later equilibrium found ([`Would::Jump`]).
    Jump,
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

/// Internal: the load part of a saddle right-hand side ([`Engine::ext_load`]).
struct ExtLoad {
    /// `M F_ext`.
    ul: Vec<f64>,
    /// `−Nᵀ F_ext`.
    nb: Vec<f64>,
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

    /// `st` with the stage's drives advanced by `h`: the parameter, the load factors and the
    /// obstacle offsets (displacements and contacts as they are, for a corrector to fix).
    fn advanced(&self, st: &State<D>, stage: &Stage<D>, h: f64) -> State<D> {
        let mut s1 = st.clone();
        s1.param = st.param + h;
        s1.lambda = st.lambda + h * stage.load_rate;
        s1.extra_factor = st.extra_factor + h * stage.extra_rate;
        for k in 0..self.obstacles.len() {
            s1.offsets[k] = st.offsets[k] + self.vel(stage, k) * h;
        }
        s1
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
