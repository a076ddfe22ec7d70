//! Quasi-static frictional contact with event tracking (SPEC §7; thesis §2.2.2, §2.3.1).
//!
//! A linear-elastic body (any SPD or floating semi-definite stiffness, 2D or 3D through the
//! const generic `D`) touches translating rigid obstacles (planes, bounded planes, spheres /
//! circles) with unilateral contact and Coulomb friction. The path is driven by a parameter
//! (obstacle translations, a load factor λ on gravity, a factor β on an extra load); the
//! engine locates every event (A new contact, B break, C stick→slip, D slip→stick), logs it
//! and checks the invariants of SPEC §7 (equilibrium, cones, penetration, energy balance).
//!
//! Entry points: [`condense::ElasticBody`] → [`condense::Condensed`] → [`engine::Engine`],
//! driven by [`engine::Stage`]s; [`problem::ContactProblem`] is the serializable form
//! (dump / replay) that builds all of it from a mesh and runs a script of
//! [`problem::Step`]s (stages, obstacle moves, support transfers) — the pickup drivers of
//! `softgrasp_grasp` are such scripts.
//!
//! Units: SI (m, N, Pa, J). Gap ≥ 0 outside an obstacle; contact normals point into the body.
#![warn(missing_docs)]
// Index loops mirror the equations (dof maps, D×D blocks); `!(x > 0)` deliberately rejects NaN.
#![allow(
    clippy::needless_range_loop,
    clippy::neg_cmp_op_on_partial_ord,
    clippy::nonminimal_bool,
    clippy::too_many_arguments,
    clippy::type_complexity
)]

pub mod block;
pub mod condense;
pub mod engine;
pub mod obstacle;
pub mod problem;

pub use condense::{Condensed, ElasticBody};
pub use engine::{
    ActiveSets, Energy, Engine, Event, EventKind, Invariants, Mode, NodeContact, RigidMotion,
    Settings, Stage, StageResult, State, Status, Would,
};
/// Re-export: the vector types of the public API.
pub use nalgebra;
pub use obstacle::{Obstacle, Shape};
pub use problem::{apply_step, AnyProblem, BodySpec, ContactProblem, RunResult, Step};

/// Errors of the contact layer (bad input or a breakdown; physical outcomes are a `Status`).
#[derive(Debug, thiserror::Error)]
pub enum ContactError {
    /// Invalid input, with what is wrong.
    #[error("invalid contact input: {reason}")]
    InvalidInput {
        /// Explanation naming the offending item.
        reason: String,
    },
    /// A matrix that must be positive definite is not.
    #[error("singular system: {reason}")]
    Singular {
        /// Explanation.
        reason: String,
    },
    /// The FEM layer failed.
    #[error(transparent)]
    Fem(#[from] softgrasp_fem::FemError),
    /// Reading or writing a problem file failed.
    #[error("{path}: {reason}")]
    Io {
        /// File.
        path: String,
        /// What went wrong.
        reason: String,
    },
}
