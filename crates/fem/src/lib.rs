//! Linear-elastic finite elements for softgrasp (SPEC §3, thesis §3.2–3.3).
//!
//! Conventions: SI units; degrees of freedom are ordered node-major, `dof = 3 * node + axis`
//! (2D: `2 * node + axis`); K is assembled on the *reference* coordinates of the mesh it is
//! given.
//!
//! - [`tet4`], [`tri3`]: element gradients, `B`, `D`, element stiffness `K_e = V Bᵀ D B`.
//! - [`assembly`]: global sparse `K` (full symmetric, deterministic parallel assembly).
//! - [`gravity`]: lumped gravity loads.
//! - [`solve`]: Dirichlet constraints ([`solve::FixedDofs`]) and the reduced, Cholesky-factorized
//!   system ([`solve::ReducedSystem`]).
//! - [`iterative`]: the same reduced system solved by conjugate gradients with a
//!   smoothed-aggregation multigrid preconditioner, and the solver choice
//!   ([`iterative::LinearSolver`]).
//! - [`post`]: strain, stress, von Mises, strain energy; reactions are
//!   [`solve::ReducedSystem::reactions`].
//! - [`problem`]: one-call static analysis ([`problem::static_solve`]).
#![warn(missing_docs)]
// Index loops mirror the component formulas (eqs. 3.17–3.21) more clearly than iterators.
#![allow(clippy::needless_range_loop)]

pub mod assembly;
mod error;
pub mod gravity;
pub mod iterative;
mod material;
mod ordering;
pub mod post;
pub mod problem;
pub mod solve;
pub mod tet4;
pub mod tri3;

pub use error::FemError;
pub use material::Material;
