use crate::analysis::AnalysisReport;
use crate::SolverKind;
use serde::{Deserialize, Serialize};

/// How a recovery ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Status {
    /// The stopping rule held and the forward check passed.
    Converged,
    /// The iteration budget ran out.
    MaxIterations,
    /// The iteration diverged (growing steps, a failed line search or a non-finite value),
    /// detected at `iteration`.
    Diverged {
        /// 1-based iteration at which divergence was detected.
        iteration: usize,
    },
    /// An iterate P turned `element` inside out at `iteration`.
    ElementInverted {
        /// 0-based element index.
        element: usize,
        /// 1-based iteration.
        iteration: usize,
    },
}

impl Status {
    /// Whether the run converged.
    pub fn converged(&self) -> bool {
        matches!(self, Status::Converged)
    }

    /// Short lower-case name.
    pub fn name(&self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::MaxIterations => "max-iterations",
            Status::Diverged { .. } => "diverged",
            Status::ElementInverted { .. } => "element-inverted",
        }
    }
}

/// One iteration of the history (Figs. 3.5, 3.10, 3.11).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// 1-based iteration k.
    pub iteration: usize,
    /// ‖Δ⁽ᵏ⁾‖₂ in m (Fig. 3.10).
    pub delta_norm: f64,
    /// ‖Δ⁽ᵏ⁾ − Δ⁽ᵏ⁻¹⁾‖₂ in m.
    pub step_norm: f64,
    /// log₁₀ of the step norm (Fig. 3.11; −∞ is written as −400).
    pub log10_step_norm: f64,
    /// Fixed point: the Jacobian-norm estimate of eq. 3.71 with x = Δ⁽ᵏ⁾ − Δ⁽ᵏ⁻¹⁾ at Δ⁽ᵏ⁻¹⁾
    /// (Fig. 3.5); `None` for Newton or when not recorded.
    pub jacobian_norm_estimate: Option<f64>,
    /// ‖K(P)(P̃ − P) − G‖₂ on the free dofs at Δ⁽ᵏ⁾, in N.
    pub residual_norm: f64,
    /// Newton: the accepted line-search step length (1 = full step).
    pub step_length: Option<f64>,
}

/// The forward check: gravity on the recovered P with the same fixed nodes, solved by the
/// FEM layer, compared with the observed P̃.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ForwardCheck {
    /// ‖(P + u) − P̃‖₂ / ‖Δ‖₂ (relative to the sag; 0 when Δ = 0).
    pub relative_error: f64,
    /// max over nodes of |(P + u) − P̃| in m.
    pub max_abs_error: f64,
    /// Whether `relative_error` ≤ the settings' verify_tol.
    pub passed: bool,
}

/// Wall-clock seconds by phase (not serialized into results: they differ run to run).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Timings {
    /// Pattern, symbolic factorizations, checks.
    pub setup: f64,
    /// The §3.5 analysis.
    pub analysis: f64,
    /// The iterations.
    pub solve: f64,
    /// The forward check.
    pub verification: f64,
}

/// Counts of the linear solves of one recovery (all phases: setup check, analysis, iterations,
/// in-loop checks and the forward check), so that a run at scale says what its linear algebra
/// did.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct LinearSolveStats {
    /// Matrices K(P) prepared for solving: numeric Cholesky factorizations (direct path) or
    /// multigrid hierarchies (CG path); the forward check's own one not included.
    pub factorizations: usize,
    /// CG solves with K(P) (0 on the direct path).
    pub cg_solves: usize,
    /// CG iterations summed over those solves.
    pub cg_iterations: usize,
    /// Most CG iterations of one solve.
    pub cg_max_iterations: usize,
    /// GMRES solves of the Newton steps.
    pub gmres_solves: usize,
    /// GMRES iterations (Jacobian products) summed over those solves.
    pub gmres_iterations: usize,
    /// CG iterations of the forward check's FEM solve (`None`: direct, or not run).
    pub forward_check_cg_iterations: Option<usize>,
}

/// The outcome of a gravity-free shape recovery.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RestShapeResult {
    /// How it ended.
    pub status: Status,
    /// The solver used.
    pub solver: SolverKind,
    /// Fixed point: the damping r used.
    pub damping: Option<f64>,
    /// Iterations performed.
    pub iterations: usize,
    /// First iteration at which the thesis's stopping rule ‖Δ⁽ᵏ⁺¹⁾ − Δ⁽ᵏ⁾‖ < tol held.
    pub stop_rule_iteration: Option<usize>,
    /// The recovered gravity-free node positions P in m (the last iterate if not converged).
    pub rest_nodes: Vec<[f64; 3]>,
    /// Δ = P̃ − P per node in m (zero at fixed nodes).
    pub delta: Vec<[f64; 3]>,
    /// ‖Δ‖₂ in m.
    pub delta_norm: f64,
    /// Per-iteration history.
    pub history: Vec<IterationRecord>,
    /// The forward check (absent when the last iterate inverted an element).
    pub verification: Option<ForwardCheck>,
    /// The §3.5 convergence analysis, when requested.
    pub analysis: Option<AnalysisReport>,
    /// Newton steps whose GMRES did not converge, solved by the sparse LU of J instead (slow
    /// and memory-hungry on large meshes: a sign the preconditioner needs attention).
    pub newton_lu_fallbacks: usize,
    /// The linear solver that ran for the solves with K(P): `direct` or `cg`.
    pub linear_solver: softgrasp_fem::iterative::LinearSolver,
    /// What the linear solves did (counts).
    #[serde(default)]
    pub linear_stats: LinearSolveStats,
    /// Timings.
    #[serde(skip)]
    pub timings: Timings,
}
