//! Engine settings: every tolerance and cap of the engine, with its default.
use serde::{Deserialize, Serialize};

use crate::ContactError;

/// Engine settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// Gap tolerance for contact detection and event location, in m, where it is to be an
    /// absolute length (default: none — `gap_tol_rel` times the body's size is used).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gap_tol: Option<f64>,
    /// Gap tolerance relative to the body's size, the diagonal of the bounding box of all its
    /// nodes (default: 1e-10; 1.1e-11 m on the tomato preset, whose absolute tolerance was
    /// 1e-11 m before it scaled with the body).
    pub gap_tol_rel: f64,
    /// Relative force tolerance for break/cone events (default: 1e-10).
    pub force_tol: f64,
    /// Largest parameter increment of one segment (default: 1e300, no limit).
    pub max_step: f64,
    /// Largest turn of a slip direction within one step, in rad (default: 0.05; the path
    /// converges to first order as it goes to 0 — see docs/contact.md for the measured error).
    pub max_slip_turn: f64,
    /// Slip nodes whose slip in a step is below this fraction of the largest slip are exempt
    /// from the turn limit (nearly sticking nodes whose force turns fast; default: 0.1).
    pub turn_check_fraction: f64,
    /// Largest number of events per stage (default: 100000).
    pub max_events: usize,
    /// Largest number of mode-search iterations at one parameter value (default: 400).
    pub max_mode_iterations: usize,
    /// Largest number of corrector iterations per step (default: 40).
    pub max_corrector_iterations: usize,
    /// Largest number of Newton iterations on the 3D slip angles per solve (default: 30).
    pub max_direction_iterations: usize,
    /// When the slip-angle Newton fails, track its equations by homotopy continuation
    /// (`softgrasp_homotopy`) before shortening the step (default: true).
    pub homotopy_fallback: bool,
    /// The homotopy fallback is tried only on slip equations of at most this many unknowns
    /// (saddle unknowns plus slip angles; default: 200). Its tracker factors the dense complex
    /// Jacobian a few times per step for up to 300 steps: measured, 0.3–3 s per pickup at the
    /// 20–42 unknowns of finger contacts (15–35 % of the tries rescue the step), but 54 s per
    /// try at the ~808 of a refined bun's lift on ~280 table contacts, where both tries failed
    /// (docs/contact.md). Above the cap the step is shortened at once, as after a failed try.
    pub homotopy_max_unknowns: usize,
    /// Keep a copy of the state after every segment with an event (default: false).
    pub record_states: bool,
    /// Where the event-driven stepper finds no consistent mode set (a mode-search cycle, or
    /// no step accepted at all), take one finite increment with every contact's mode an
    /// unknown (Alart–Curnier semismooth Newton, see `engine/increment.rs`) instead of
    /// stopping with a breakdown (default: true).
    pub incremental_fallback: bool,
    /// First length of such an increment, as a fraction of the stage length (default: 1e-3);
    /// doubled after each accepted increment in a row, quartered after a failed one.
    pub increment_fraction: f64,
    /// Smallest increment tried, as a fraction of the stage length, before the stage stops
    /// with `CorrectorFailed` (default: 1e-7).
    pub min_increment_fraction: f64,
    /// A dense saddle-point system whose smallest LU pivot (after column equilibration) is
    /// below this fraction of the largest is treated as singular and solved in the minimum-
    /// norm sense (SVD) (default: 1e-11).
    pub singular_pivot_ratio: f64,
    /// A minimum-norm solution of a singular system is accepted only when its residual is at
    /// most this fraction of the right-hand side (default: 1e-8); else the system is
    /// inconsistent (no solution with these modes).
    pub min_norm_residual: f64,
    /// Rates below this fraction of their scale (displacement rates against the largest
    /// speed; force rates against the largest force rate or stiffness × speed) are round-off
    /// in the mode search (default: 1e-9).
    pub rate_tol: f64,
    /// Zero-length steps in a row in which the most violated node is forced to switch before
    /// the stage takes a finite increment instead (default: 20).
    pub max_stuck_retries: usize,
    /// Largest change of a slip angle in one Newton step of the slip-angle solve, rad
    /// (default: 0.5).
    pub max_angle_step: f64,
    /// Print the engine's step-by-step trace to stderr: steps tried and accepted, mode
    /// searches and their violations, corrector and increment failures (default: false;
    /// `softgrasp contact replay --trace`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub trace: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            gap_tol: None,
            gap_tol_rel: 1e-10,
            force_tol: 1e-10,
            max_step: 1e300,
            max_slip_turn: 0.05,
            turn_check_fraction: 0.1,
            max_events: 100_000,
            max_mode_iterations: 400,
            max_corrector_iterations: 40,
            max_direction_iterations: 30,
            homotopy_fallback: true,
            homotopy_max_unknowns: 200,
            record_states: false,
            incremental_fallback: true,
            increment_fraction: 1e-3,
            min_increment_fraction: 1e-7,
            singular_pivot_ratio: 1e-11,
            min_norm_residual: 1e-8,
            rate_tol: 1e-9,
            max_stuck_retries: 20,
            max_angle_step: 0.5,
            trace: false,
        }
    }
}

impl Settings {
    /// Checks that all values are finite and positive.
    pub fn validate(&self) -> Result<(), ContactError> {
        let bad = |reason: String| Err(ContactError::InvalidInput { reason });
        if let Some(g) = self.gap_tol {
            if !(g.is_finite() && g > 0.0) {
                return bad(format!("gap_tol = {g} must be > 0 (m)"));
            }
        }
        if !(self.gap_tol_rel.is_finite() && self.gap_tol_rel > 0.0 && self.gap_tol_rel < 1e-3) {
            return bad(format!(
                "gap_tol_rel = {} must be > 0 and < 1e-3 (a fraction of the body's size)",
                self.gap_tol_rel
            ));
        }
        if !(self.force_tol.is_finite() && self.force_tol > 0.0) {
            return bad(format!("force_tol = {} must be > 0", self.force_tol));
        }
        if !(self.max_step > 0.0) {
            return bad(format!("max_step = {} must be > 0", self.max_step));
        }
        if !(self.max_slip_turn.is_finite() && self.max_slip_turn > 0.0) {
            return bad(format!(
                "max_slip_turn = {} must be > 0",
                self.max_slip_turn
            ));
        }
        if !(self.increment_fraction > 0.0
            && self.increment_fraction <= 1.0
            && self.min_increment_fraction > 0.0
            && self.min_increment_fraction <= self.increment_fraction)
        {
            return bad(format!(
                "increment_fraction = {} and min_increment_fraction = {} must satisfy \
                 0 < min_increment_fraction ≤ increment_fraction ≤ 1",
                self.increment_fraction, self.min_increment_fraction
            ));
        }
        for (v, key) in [
            (self.singular_pivot_ratio, "singular_pivot_ratio"),
            (self.min_norm_residual, "min_norm_residual"),
            (self.rate_tol, "rate_tol"),
            (self.max_angle_step, "max_angle_step"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{key} = {v} must be finite and > 0"));
            }
        }
        if self.max_events == 0
            || self.max_mode_iterations == 0
            || self.max_corrector_iterations == 0
            || self.max_direction_iterations == 0
        {
            return bad(
                "max_events, max_mode_iterations, max_corrector_iterations and \
                 max_direction_iterations must be ≥ 1"
                    .into(),
            );
        }
        Ok(())
    }
}
