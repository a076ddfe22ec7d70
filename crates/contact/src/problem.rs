//! A contact problem as data: body (mesh + material, or an explicit stiffness), fixed dofs,
//! candidates, obstacles, settings and the sequence of stages. It serializes to JSON and
//! replays to the same result, so any failing run becomes a regression test.
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use softgrasp_fem::Material;
use softgrasp_mesh::{TetMesh, TriMesh};
use std::path::Path;

use crate::condense::ElasticBody;
use crate::engine::{ActiveSets, Engine, Event, Invariants, Settings, Stage, State, Status};
use crate::obstacle::Obstacle;
use crate::ContactError;

/// Where the elastic operator comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum BodySpec {
    /// 3D tetrahedral mesh, linear elastic, lumped gravity `density · g`.
    Tet {
        /// The mesh (reference shape, m).
        mesh: TetMesh,
        /// Material (E, ν, ρ).
        material: Material,
        /// Gravitational acceleration of the reference load (m/s²).
        gravity: [f64; 3],
    },
    /// 2D plane-stress triangle mesh of thickness `thickness` (m).
    Tri {
        /// The mesh (m).
        mesh: TriMesh,
        /// Material.
        material: Material,
        /// Thickness (m).
        thickness: f64,
        /// In-plane gravitational acceleration (m/s²; the thesis uses none in 2D).
        gravity: [f64; 2],
    },
    /// An explicit stiffness (e.g. springs).
    Matrix {
        /// Number of dofs (`D × nodes`).
        n_dof: usize,
        /// Triplets `(row, col, value)` of the full symmetric K (N/m).
        triplets: Vec<(usize, usize, f64)>,
        /// Node positions (m), `D` numbers each.
        positions: Vec<Vec<f64>>,
        /// Reference load per unit λ (N), length `n_dof`.
        load: Vec<f64>,
    },
}

/// One step of a problem's script.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "step", rename_all = "snake_case")]
pub enum Step<const D: usize> {
    /// Run a stage.
    Run(Stage<D>),
    /// Change an obstacle's friction coefficient (see [`Engine::set_friction`]).
    SetFriction {
        /// Obstacle index.
        obstacle: usize,
        /// New μ ≥ 0.
        friction: f64,
    },
    /// Move an obstacle that touches nothing to a new offset from its reference position
    /// (m; e.g. place a fingertip just clear of the settled body). Refused when the obstacle
    /// carries a contact, or would penetrate a candidate at the new place.
    SetOffset {
        /// Obstacle index.
        obstacle: usize,
        /// New offset (m), `D` numbers.
        offset: Vec<f64>,
    },
    /// Take an obstacle out of the problem or back in (see [`Engine::set_enabled`]).
    SetEnabled {
        /// Obstacle index.
        obstacle: usize,
        /// Whether it takes part.
        enabled: bool,
    },
    /// Replace the contact forces of an obstacle by an equal extra load and disable it
    /// (see [`Engine::transfer_to_load`]); a following stage with `extra_rate = −1` ramps
    /// that load to zero (e.g. removes a table's support gradually).
    TransferToLoad {
        /// Obstacle index.
        obstacle: usize,
    },
    /// Set a full-length extra load on the whole body (`D` numbers per node, N per unit β)
    /// with β = 0 (see [`Engine::set_body_load`]); a following stage with `extra_rate` ramps
    /// it (e.g. a grasp-margin test pulls the held body along a direction).
    SetBodyLoad {
        /// The load, `D n` numbers.
        load: Vec<f64>,
    },
}

/// Applies one scripted step to `st`: runs a stage (returning its result) or changes the
/// engine or state as the step says. Every way a problem is driven goes through here, so a
/// dumped script replays exactly what a driver did.
pub fn apply_step<const D: usize>(
    eng: &mut Engine<D>,
    st: &mut State<D>,
    step: &Step<D>,
) -> Result<Option<crate::StageResult<D>>, ContactError> {
    let bad_obstacle = |k: usize, n: usize| ContactError::InvalidInput {
        reason: format!("step names obstacle {k}, the problem has {n}"),
    };
    match step {
        Step::SetFriction { obstacle, friction } => {
            eng.set_friction(*obstacle, *friction, st)?;
        }
        Step::SetOffset { obstacle, offset } => {
            if *obstacle >= eng.obstacles.len() {
                return Err(bad_obstacle(*obstacle, eng.obstacles.len()));
            }
            if offset.len() != D || offset.iter().any(|x| !x.is_finite()) {
                return Err(ContactError::InvalidInput {
                    reason: format!(
                        "set_offset of obstacle {obstacle}: {} coordinates (must be {D} finite numbers)",
                        offset.len()
                    ),
                });
            }
            eng.set_offset(
                st,
                *obstacle,
                SVector::<f64, D>::from_iterator(offset.iter().copied()),
            )?;
        }
        Step::SetEnabled { obstacle, enabled } => {
            if *obstacle >= eng.obstacles.len() {
                return Err(bad_obstacle(*obstacle, eng.obstacles.len()));
            }
            eng.set_enabled(st, *obstacle, *enabled)?;
        }
        Step::TransferToLoad { obstacle } => {
            if *obstacle >= eng.obstacles.len() {
                return Err(bad_obstacle(*obstacle, eng.obstacles.len()));
            }
            eng.transfer_to_load(st, *obstacle);
        }
        Step::SetBodyLoad { load } => {
            eng.set_body_load(st, load)?;
        }
        Step::Run(stage) => {
            if stage.velocity.len() > eng.obstacles.len() {
                return Err(ContactError::InvalidInput {
                    reason: format!(
                        "stage has {} obstacle velocities for {} obstacles",
                        stage.velocity.len(),
                        eng.obstacles.len()
                    ),
                });
            }
            return Ok(Some(eng.run_stage(st, stage)));
        }
    }
    Ok(None)
}

/// A complete contact problem in `D` dimensions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactProblem<const D: usize> {
    /// The elastic body.
    pub body: BodySpec,
    /// Dirichlet-fixed dofs (`D·node + axis`); empty: floating body.
    pub fixed_dofs: Vec<usize>,
    /// Candidate contact nodes.
    pub candidates: Vec<usize>,
    /// Rigid obstacles.
    pub obstacles: Vec<Obstacle<D>>,
    /// Engine settings.
    #[serde(default)]
    pub settings: Settings,
    /// Script of stages.
    pub steps: Vec<Step<D>>,
}

/// A problem of either dimension (the JSON file format: `{"dimension": "3d", …}`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "dimension")]
pub enum AnyProblem {
    /// Planar.
    #[serde(rename = "2d")]
    D2(ContactProblem<2>),
    /// Spatial.
    #[serde(rename = "3d")]
    D3(ContactProblem<3>),
}

/// Summary of one stage of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageSummary {
    /// Outcome.
    pub status: Status,
    /// Number of events.
    pub events: usize,
    /// Number of segments.
    pub segments: usize,
    /// Dense saddle-point solves.
    pub solves: usize,
    /// Finite increments taken where no consistent mode set was found
    /// ([`crate::StageResult::increments`]).
    #[serde(default)]
    pub increments: usize,
    /// Worst invariants over the stage.
    pub worst: Invariants,
    /// The engine's trace of the stage ([`crate::StageResult::trace`]; with `Settings::trace`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trace: Vec<String>,
}

/// The result of running a problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult<const D: usize> {
    /// Per stage.
    pub stages: Vec<StageSummary>,
    /// All events in order.
    pub events: Vec<Event>,
    /// Final state.
    pub state: State<D>,
    /// Worst invariants over the stages' states (each stage's start included; not the
    /// initial state before the script's first steps, where obstacles the script disables or
    /// moves may still overlap the body).
    pub worst: Invariants,
    /// Total force of each obstacle on the body at the end (N).
    pub obstacle_forces: Vec<SVector<f64, D>>,
    /// Active contacts at the end.
    pub active_sets: ActiveSets,
    /// States after the segments with events (with `Settings::record_states`).
    pub history: Vec<State<D>>,
}

impl<const D: usize> ContactProblem<D> {
    /// Builds the elastic body (assembles K and the reference load).
    pub fn body(&self) -> Result<ElasticBody<D>, ContactError> {
        let to_vec = |p: &[f64], what: &str| -> Result<SVector<f64, D>, ContactError> {
            if p.len() != D {
                return Err(ContactError::InvalidInput {
                    reason: format!("{what}: {} coordinates for a {D}D problem", p.len()),
                });
            }
            Ok(SVector::<f64, D>::from_iterator(p.iter().copied()))
        };
        let (stiffness, positions, load) = match &self.body {
            BodySpec::Tet {
                mesh,
                material,
                gravity,
            } => {
                if D != 3 {
                    return Err(ContactError::InvalidInput {
                        reason: "a tet mesh needs a 3d problem".into(),
                    });
                }
                let k = softgrasp_fem::assembly::assemble_stiffness(mesh, material)?;
                let g = softgrasp_fem::gravity::lumped_gravity(mesh, material.density, *gravity);
                let pos = mesh
                    .nodes
                    .iter()
                    .enumerate()
                    .map(|(i, p)| to_vec(p, &format!("node {i}")))
                    .collect::<Result<Vec<_>, _>>()?;
                (k, pos, g)
            }
            BodySpec::Tri {
                mesh,
                material,
                thickness,
                gravity,
            } => {
                if D != 2 {
                    return Err(ContactError::InvalidInput {
                        reason: "a triangle mesh needs a 2d problem".into(),
                    });
                }
                let k = softgrasp_fem::assembly::assemble_stiffness_2d(mesh, material, *thickness)?;
                let g = softgrasp_fem::gravity::lumped_gravity_2d(
                    mesh,
                    material.density,
                    *thickness,
                    *gravity,
                );
                let pos = mesh
                    .nodes
                    .iter()
                    .enumerate()
                    .map(|(i, p)| to_vec(p, &format!("node {i}")))
                    .collect::<Result<Vec<_>, _>>()?;
                (k, pos, g)
            }
            BodySpec::Matrix {
                n_dof,
                triplets,
                positions,
                load,
            } => {
                let pos = positions
                    .iter()
                    .enumerate()
                    .map(|(i, p)| to_vec(p, &format!("position {i}")))
                    .collect::<Result<Vec<_>, _>>()?;
                let b = ElasticBody::<D>::from_triplets(
                    *n_dof,
                    triplets,
                    pos,
                    self.fixed_dofs.clone(),
                    load.clone(),
                    self.candidates.clone(),
                )?;
                return Ok(b);
            }
        };
        Ok(ElasticBody {
            stiffness,
            positions,
            fixed_dofs: self.fixed_dofs.clone(),
            load,
            candidates: self.candidates.clone(),
        })
    }

    /// Builds the engine (condensation included).
    pub fn engine(&self) -> Result<Engine<D>, ContactError> {
        let body = self.body()?.condense()?;
        Engine::new(body, self.obstacles.clone(), self.settings.clone())
    }

    /// Runs the script from the initial state. Stops after the first stage that does not
    /// complete.
    pub fn run(&self) -> Result<RunResult<D>, ContactError> {
        let mut eng = self.engine()?;
        let mut st = eng.initial_state();
        eng.reset_energy(&mut st);
        let mut stages = Vec::new();
        let mut events = Vec::new();
        let mut history = Vec::new();
        let mut worst = Invariants::default();
        for step in &self.steps {
            if let Some(r) = apply_step(&mut eng, &mut st, step)? {
                worst = crate::engine::worst_of(worst, r.worst);
                stages.push(StageSummary {
                    status: r.status,
                    events: r.events.len(),
                    segments: r.segments,
                    solves: r.solves,
                    increments: r.increments,
                    worst: r.worst,
                    trace: r.trace,
                });
                events.extend(r.events);
                history.extend(r.states);
                if !r.status.completed() {
                    break;
                }
            }
        }
        let obstacle_forces = (0..eng.obstacles.len())
            .map(|k| eng.obstacle_force(&st, k))
            .collect();
        Ok(RunResult {
            stages,
            events,
            active_sets: eng.active_sets(&st),
            state: st,
            worst,
            obstacle_forces,
            history,
        })
    }
}

impl AnyProblem {
    /// Reads a problem from a JSON file.
    pub fn read(path: &Path) -> Result<Self, ContactError> {
        let text = std::fs::read_to_string(path).map_err(|e| ContactError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        serde_json::from_str(&text).map_err(|e| ContactError::Io {
            path: path.display().to_string(),
            reason: format!("line {} column {}: {e}", e.line(), e.column()),
        })
    }

    /// The problem as pretty JSON.
    pub fn to_json(&self) -> Result<String, ContactError> {
        serde_json::to_string_pretty(self).map_err(|e| ContactError::InvalidInput {
            reason: format!("serializing the problem: {e}"),
        })
    }
}
