//! Gravity-free shape recovery (thesis chapter 3, SPEC §4).
//!
//! A soft object scanned while resting on a table is already sagged: the observed mesh P̃ is
//! the deformed shape. This crate finds the gravity-free reference P such that the linear
//! elastic forward problem on P reproduces P̃:
//!
//! K(P) (P̃ − P) = G on the free nodes (eq. 3.3), the fixed nodes staying where observed.
//!
//! Conventions: SI units; Δ = P̃ − P (observed minus rest, thesis §3.2), so Δ points down
//! for a sagging body; K(P) is the linear Tet4 stiffness built on the *reference* shape P;
//! G is lumped gravity, by default from the observed mesh and constant (the thesis), or from
//! P ([`GravityLoad::Reference`]).
//!
//! * [`recover`] with [`SolverKind::FixedPoint`]: Algorithm 4 / eq. 3.33 with damping r or
//!   r = auto from the §3.5 analysis ([`analysis`]).
//! * [`recover`] with [`SolverKind::Newton`] (default): Newton on R(P) = K(P)(P̃ − P) − G with
//!   the exact Jacobian, including ∂K/∂P, and a line search.
//! * [`single_tet`]: the closed-form tetrahedron of §3.4 for the standard element.
//! * [`experiments`]: the ball and gelatin-flip experiments of §3.6.
//!
//! Every recovery ends with the forward check of [`forward`]: gravity on P with the same fixed
//! nodes, solved by `softgrasp_fem`, must reproduce P̃.
#![warn(missing_docs)]
// `!(x > 0.0)` is used on purpose: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
mod element;
mod error;
pub mod experiments;
pub mod forward;
mod result;
mod settings;
pub mod single_tet;
mod solve;
mod system;

pub use analysis::{AnalysisReport, ConvergenceAnalysis, NormBound, NormBounds};
pub use error::RestShapeError;
pub use result::{
    ForwardCheck, IterationRecord, LinearSolveStats, RestShapeResult, Status, Timings,
};
pub use settings::{Damping, GravityLoad, NewtonLinearSolver, RestShapeSettings, SolverKind};
pub use solve::{check_inputs, forward_check, recover};

/// Internals exposed for the crate's tests and benchmarks (not a stable API).
#[doc(hidden)]
pub mod internals {

    /// Element internal force f = K_e(X) u (12, node-major), or `None` when X is inverted.
    pub fn tet_force(
        x: &[[f64; 3]; 4],
        u: &[[f64; 3]; 4],
        lambda: f64,
        mu: f64,
    ) -> Option<[[f64; 3]; 4]> {
        let g = crate::element::geom(x)?;
        Some(crate::element::internal_force(&g, u, lambda, mu))
    }

    /// Element stiffness (row-major 12×12).
    pub fn tet_stiffness(x: &[[f64; 3]; 4], lambda: f64, mu: f64) -> Option<[f64; 144]> {
        let g = crate::element::geom(x)?;
        Some(crate::element::stiffness(&g, lambda, mu))
    }

    /// ∂(K_e(X) u)/∂X (row-major 12×12).
    pub fn tet_dforce_dx(
        x: &[[f64; 3]; 4],
        u: &[[f64; 3]; 4],
        lambda: f64,
        mu: f64,
    ) -> Option<[f64; 144]> {
        let g = crate::element::geom(x)?;
        Some(crate::element::dforce_dx_matrix(&g, u, lambda, mu))
    }

    /// Global Newton residual and dense Jacobian (free dofs) at Δ, for finite-difference tests.
    pub fn newton_dense(
        mesh: &softgrasp_mesh::TetMesh,
        material: &softgrasp_fem::Material,
        fixed: &[usize],
        load: crate::GravityLoad,
        delta_free: &[f64],
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        let sys = crate::system::System::new(mesh, material, fixed, [0.0, 0.0, -9.8], load).ok()?;
        let x = sys.positions(delta_free);
        let (j, r) = sys.assemble_newton(&x).ok()?;
        let n = sys.ndof();
        let mut dense = vec![0.0; n * n];
        let mut col = vec![0.0; n];
        for c in 0..n {
            sys.column(&j, c, &mut col);
            dense[c * n..(c + 1) * n].copy_from_slice(&col);
        }
        Some((r, dense))
    }

    /// Global residual R(P) at Δ (free dofs).
    pub fn residual(
        mesh: &softgrasp_mesh::TetMesh,
        material: &softgrasp_fem::Material,
        fixed: &[usize],
        load: crate::GravityLoad,
        delta_free: &[f64],
    ) -> Option<Vec<f64>> {
        let sys = crate::system::System::new(mesh, material, fixed, [0.0, 0.0, -9.8], load).ok()?;
        sys.residual(&sys.positions(delta_free)).ok()
    }
}
