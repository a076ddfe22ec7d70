/// Errors from the finite-element layer. Each variant says where.
#[derive(Debug, thiserror::Error)]
pub enum FemError {
    /// A material parameter is out of range.
    #[error("invalid material: {reason}")]
    InvalidMaterial {
        /// What is wrong.
        reason: String,
    },
    /// An element is degenerate or inverted (non-positive volume/area).
    #[error("element {element}: non-positive volume {volume:e}")]
    InvertedElement {
        /// 0-based element index.
        element: usize,
        /// Signed volume (area in 2D).
        volume: f64,
    },
    /// The reduced stiffness matrix is not positive definite (e.g. nothing fixed, or the fixed
    /// nodes leave a rigid motion free).
    #[error("stiffness matrix is singular or not positive definite: {reason}")]
    Singular {
        /// Explanation (which constraint is missing).
        reason: String,
    },
    /// Some other input is invalid (array length, index out of range, …).
    #[error("invalid input: {reason}")]
    InvalidInput {
        /// What is wrong.
        reason: String,
    },
    /// An iterative solve did not reach its tolerance (maximum iterations, stagnation) or
    /// broke down; the residual it reached is given, the iterate is not returned.
    #[error(
        "iterative solve did not converge ({reason}) after {iterations} iterations: relative \
         residual {relative_residual:.3e}, tolerance {tolerance:.1e}; raise the iteration limit \
         or use the direct solver"
    )]
    NotConverged {
        /// Why it stopped.
        reason: String,
        /// Iterations done.
        iterations: usize,
        /// True relative residual `‖b − A x‖ / ‖b‖` reached.
        relative_residual: f64,
        /// The tolerance asked for.
        tolerance: f64,
    },
}
