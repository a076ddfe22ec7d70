//! The engine's vocabulary: contact modes and states, events, outcomes, stages, invariants
//! and the thesis's contact sets.
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use super::motion::RigidMotion;

/// Contact mode of a candidate node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum Mode {
    /// Not in contact (zero force).
    Free,
    /// Sticking to obstacle `obstacle`.
    Stick {
        /// Obstacle index.
        obstacle: usize,
    },
    /// Slipping on obstacle `obstacle`.
    Slip {
        /// Obstacle index.
        obstacle: usize,
    },
}

impl Mode {
    /// The obstacle touched, if any.
    pub fn obstacle(&self) -> Option<usize> {
        match self {
            Mode::Free => None,
            Mode::Stick { obstacle } | Mode::Slip { obstacle } => Some(*obstacle),
        }
    }
}

/// Per-candidate contact state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NodeContact<const D: usize> {
    /// Current mode.
    pub mode: Mode,
    /// Contact force on the body (N).
    pub force: SVector<f64, D>,
    /// Stick anchor: `u_a − offset_k` at the moment sticking began (m).
    pub anchor: SVector<f64, D>,
    /// Unit slip direction (relative to the obstacle) of a slipping node; zero otherwise.
    pub slip_dir: SVector<f64, D>,
}

/// Accumulated work and dissipation since the last [`super::Engine::reset_energy`] (J).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Energy {
    /// Work done on the body by each obstacle (J).
    pub obstacle_work: Vec<f64>,
    /// Work of the reference load (gravity) (J).
    pub load_work: f64,
    /// Work of the extra (candidate-supported) load (J).
    pub extra_work: f64,
    /// Friction dissipation `−Σ ∫ R·d(relative slip)` (J), ≥ 0.
    pub dissipation: f64,
    /// Strain energy at the reset (J).
    pub strain_energy_start: f64,
    /// Smallest dissipation of a single segment (J); negative beyond round-off is a bug.
    pub min_segment_dissipation: f64,
    /// Energy released by finite increments beyond their trapezoidal path work (J): where no
    /// quasi-static continuation exists the state jumps to the nearest equilibrium and the
    /// strain energy it releases is lost (in reality to friction and damping during the
    /// snap). ≥ 0: a negative value (energy gained) counts as an energy-balance error.
    #[serde(default)]
    pub snap_dissipation: f64,
}

fn is_zero_pair(k: &[f64; 2]) -> bool {
    k[0] == 0.0 && k[1] == 0.0
}

/// A quasi-static state of the body and its contacts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State<const D: usize> {
    /// Driving parameter accumulated over all stages.
    pub param: f64,
    /// Load factor λ on the reference load.
    pub lambda: f64,
    /// Factor β on the extra load.
    pub extra_factor: f64,
    /// Translation of each obstacle from its reference position (m).
    pub offsets: Vec<SVector<f64, D>>,
    /// Whether each obstacle takes part.
    pub enabled: Vec<bool>,
    /// Condensed displacement `u_c` (m).
    pub u: Vec<f64>,
    /// Contact state per candidate (same order as `Condensed::nodes`).
    pub contacts: Vec<NodeContact<D>>,
    /// Extra load on the candidate dofs (condensed, N per unit β).
    pub extra_load: Vec<f64>,
    /// The full-length load (`D n`, N per unit β) that `extra_load` condenses when the extra
    /// load acts on the whole body ([`super::Engine::set_body_load`]); empty when it acts on the
    /// candidate dofs only.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra_body: Vec<f64>,
    /// `[κ_fe, κ_ee]` of `extra_body` ([`crate::condense::CondensedLoad`]); zero when empty.
    #[serde(default, skip_serializing_if = "is_zero_pair")]
    pub extra_kappa: [f64; 2],
    /// Work/energy accumulators.
    pub energy: Energy,
}

/// Kind of a contact event (thesis §2.2.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EventKind {
    /// New contact.
    A,
    /// Contact break.
    B,
    /// Stick → slip.
    C,
    /// Slip → stick.
    D,
}

/// One logged event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Kind.
    pub kind: EventKind,
    /// Mesh node index.
    pub node: usize,
    /// Obstacle index.
    pub obstacle: usize,
    /// Driving parameter at the event.
    pub param: f64,
    /// Load factor at the event.
    pub lambda: f64,
}

/// What the body would do when the contacts cannot hold it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Would {
    /// Slide (contacts exist but cannot resist the load tangentially / rigid motion along them).
    Slide,
    /// Fall away (no contact can hold it).
    Fall,
    /// Jump: no quasi-static continuation of the path although the contacts hold every rigid
    /// motion (a frictional instability, e.g. a squeezed body popping out between round
    /// fingers). The evidence, not a proof: every finite increment from the state, over at
    /// least three lengths in a row, stalls with a residual in proportion to its length, and
    /// no longer increment reaches a later equilibrium. In reality the body moves
    /// dynamically to a new state the quasi-static model cannot follow.
    Jump,
}

/// Outcome of a stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Status {
    /// The stage ran to its end.
    Completed,
    /// The active contacts cannot hold the body beyond `param` (gross slip or loss of support).
    Unsupported {
        /// What the body would do.
        would: Would,
        /// Driving parameter where it happens.
        param: f64,
        /// The rigid motion the body would make (`engine/motion.rs`): free with the
        /// contacts' modes, driven by the stage's load; `None` where none is (a loss of
        /// equilibrium through the body's deformation).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        motion: Option<RigidMotion>,
    },
    /// The stage stopped at a requested condition (e.g. a finger in gross slip).
    Stopped {
        /// Driving parameter.
        param: f64,
    },
    /// The mode search found no consistent mode set within its cap (cycling).
    ModeSearchFailed {
        /// Driving parameter.
        param: f64,
    },
    /// The corrector did not converge even for tiny steps.
    CorrectorFailed {
        /// Driving parameter.
        param: f64,
    },
    /// `Settings::max_events` reached.
    MaxEvents {
        /// Driving parameter.
        param: f64,
    },
}

impl Status {
    /// Whether the stage completed.
    pub fn completed(&self) -> bool {
        matches!(self, Status::Completed)
    }
}

/// A stage of the quasi-static path: everything moves affinely in the stage parameter `t ∈ [0, length]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stage<const D: usize> {
    /// Parameter range of the stage (≥ 0; obstacle velocities are per unit parameter).
    pub length: f64,
    /// Displacement of each obstacle per unit parameter (m); missing entries are zero.
    pub velocity: Vec<SVector<f64, D>>,
    /// dλ/dt: rate of the load factor on the reference load.
    pub load_rate: f64,
    /// dβ/dt: rate of the factor on the extra load.
    pub extra_rate: f64,
    /// Stop as soon as every active contact on an obstacle of one of these groups slips
    /// ([`crate::Obstacle::group`]; e.g. the gross slip of a finger).
    pub stop_on_gross_slip: Vec<usize>,
    /// Stop (`Stopped`) as soon as a contact active at the stage's start has moved farther
    /// than this (m) relative to its obstacle: the body slips in the grip (checked after every
    /// accepted segment, so the stop lies within one segment of the crossing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_on_slip: Option<f64>,
    /// Stop (`Stopped`) as soon as any candidate has moved farther than this (m) since the
    /// stage's start (contacts relative to their obstacle): the body turns or slides, also
    /// where the contacts themselves barely move (a twist about an axis through them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_on_motion: Option<f64>,
}

impl<const D: usize> Stage<D> {
    /// A stage that only ramps the load factor by `dlambda`.
    pub fn load(dlambda: f64) -> Self {
        Stage {
            length: 1.0,
            velocity: vec![],
            load_rate: dlambda,
            extra_rate: 0.0,
            stop_on_gross_slip: vec![],
            stop_on_slip: None,
            stop_on_motion: None,
        }
    }

    /// A stage that only ramps the extra load's factor β by `length` (a body load set by
    /// [`crate::Engine::set_body_load`] or an extra load).
    pub fn extra(length: f64) -> Self {
        Stage {
            length,
            velocity: vec![],
            load_rate: 0.0,
            extra_rate: 1.0,
            stop_on_gross_slip: vec![],
            stop_on_slip: None,
            stop_on_motion: None,
        }
    }

    /// A stage translating obstacles by `velocity` (per unit parameter) over `length`.
    pub fn translate(velocity: Vec<SVector<f64, D>>, length: f64) -> Self {
        Stage {
            length,
            velocity,
            load_rate: 0.0,
            extra_rate: 0.0,
            stop_on_gross_slip: vec![],
            stop_on_slip: None,
            stop_on_motion: None,
        }
    }
}

/// Invariants of one state (SPEC §7).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Invariants {
    /// Condensed equilibrium residual `‖S u − λ f̂ − β e − R‖∞` relative to the force scale.
    pub equilibrium: f64,
    /// Floating body: resultant force and moment of all loads and contact forces relative to
    /// the force scale (0 for a pinned body, whose supports take the rest).
    pub resultant: f64,
    /// Worst cone violation `max(|R_t| − μ ρ, −ρ, 0)` relative to the force scale.
    pub cone: f64,
    /// Worst penetration of a candidate into an enabled obstacle (m).
    pub penetration: f64,
    /// Energy balance `|W_obst + W_load − ΔU − D| / scale` since the last reset.
    pub energy: f64,
    /// Dissipation since the last reset (J).
    pub dissipation: f64,
    /// Strain energy (J).
    pub strain_energy: f64,
}

impl Invariants {
    /// Checks the SPEC §7 tolerances: equilibrium, resultant and cone ≤ 1e-9 (relative),
    /// penetration ≤ 1e-9 m, energy balance ≤ 1e-6 (relative); the error lists the violations.
    pub fn within_spec(&self) -> Result<(), String> {
        let mut bad = Vec::new();
        let checks = [
            ("equilibrium", self.equilibrium, 1e-9),
            ("resultant", self.resultant, 1e-9),
            ("cone", self.cone, 1e-9),
            ("penetration (m)", self.penetration, 1e-9),
            ("energy balance", self.energy, 1e-6),
        ];
        for (name, v, tol) in checks {
            if !(v <= tol) {
                bad.push(format!("{name} {v:e} > {tol:e}"));
            }
        }
        if bad.is_empty() {
            Ok(())
        } else {
            Err(bad.join(", "))
        }
    }
}

/// Result of running a stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageResult<const D: usize> {
    /// Outcome.
    pub status: Status,
    /// Events in order.
    pub events: Vec<Event>,
    /// Number of accepted segments.
    pub segments: usize,
    /// Number of dense saddle-point solves.
    pub solves: usize,
    /// Worst invariants over the states of the stage.
    pub worst: Invariants,
    /// Slip-angle solves where Newton failed and the homotopy fallback gave the solution.
    #[serde(default)]
    pub homotopy_fallbacks: usize,
    /// Slip-angle solves where Newton and the homotopy fallback both failed (the step was
    /// then shortened).
    #[serde(default)]
    pub homotopy_failures: usize,
    /// Finite increments taken where the event-driven stepper found no consistent mode set
    /// (`Settings::incremental_fallback`); their events are located only to within the
    /// increment.
    #[serde(default)]
    pub increments: usize,
    /// States after segments with events (when `Settings::record_states`).
    pub states: Vec<State<D>>,
    /// The engine's step-by-step trace of the stage (steps, mode searches, corrector and
    /// increment failures), with `Settings::trace`; empty otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trace: Vec<String>,
}

/// The active contacts of a state, as mesh node ids (the grasp layer reads the thesis's sets
/// 𝕀, 𝕁, 𝕂 off them by what each obstacle is for).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ActiveSets {
    /// Per obstacle (in the engine's order): the nodes touching it.
    pub by_obstacle: Vec<Vec<usize>>,
    /// ℙ: sliding nodes (any obstacle).
    pub sliding: Vec<usize>,
}

/// Componentwise worst of two invariant records (latest dissipation and strain energy).
pub fn worst_of(a: Invariants, b: Invariants) -> Invariants {
    Invariants {
        equilibrium: a.equilibrium.max(b.equilibrium),
        resultant: a.resultant.max(b.resultant),
        cone: a.cone.max(b.cone),
        penetration: a.penetration.max(b.penetration),
        energy: a.energy.max(b.energy),
        dissipation: b.dissipation,
        strain_energy: b.strain_energy,
    }
}

/// The mutable scratch of one stage of the engine, passed explicitly to every step of it: the
/// engine itself holds no mutable state, so stages run from one engine on several threads at
/// once (e.g. the lift tests and grasp margins of a pickup) each count their own solves and
/// fallbacks.
#[derive(Default)]
pub(crate) struct Workspace {
    /// Dense saddle-point and Newton solves so far.
    pub(crate) solves: usize,
    /// Slip-angle solves rescued by the homotopy fallback.
    pub(crate) homotopy_fallbacks: usize,
    /// Slip-angle solves where the homotopy fallback failed too.
    pub(crate) homotopy_failures: usize,
    /// Cholesky factor of `M` on the stick dofs of the last partitioned solve (dofs, L),
    /// reused while the stick set stays the same.
    pub(crate) stick_factor: Option<(Vec<usize>, faer::Mat<f64>)>,
    /// Trace lines of the stage so far (with `Settings::trace`).
    pub(crate) trace: Vec<String>,
    /// The last saddle matrix assembled, for reuse by the next ([`SaddleCache`]).
    pub(crate) saddle: Option<SaddleCache>,
    /// `(e, M e)` for the last extra load `e` seen: `M e` is O(m²) and `e` stays the same
    /// over a stage (a lift or margin test solves hundreds of systems with it).
    pub(crate) extra_minv: Option<(Vec<f64>, Vec<f64>)>,
}

/// The last saddle matrix `[G M H, G N; Nᵀ H, 0]` with the `(node, g)` of each row and the
/// `(node, h)` of each column it was built from: an entry `gᵢᵀ M_{aᵢ aⱼ} hⱼ` depends on those
/// only, so the next matrix copies every entry whose row and column are both unchanged — in
/// a corrector's iterations and the correctors of one segment only the slip rows and columns
/// move (their normals and slip directions), the stick block stays. Keys are the exact bits.
pub(crate) struct SaddleCache {
    pub(crate) rows: std::collections::HashMap<(usize, [u64; 3]), usize>,
    pub(crate) cols: std::collections::HashMap<(usize, [u64; 3]), usize>,
    pub(crate) matrix: faer::Mat<f64>,
}
