//! Output for softgrasp: atomic file writes, the JSON result envelope shared by every
//! subcommand (docs/cli.md), and plots (PNG and SVG) that need no system libraries.
//!
//! Every file is written to a temporary name in the same directory, then renamed, so an
//! interrupted run never leaves a truncated file that looks complete (SPEC §10).
#![warn(missing_docs)]

mod atomic;
pub mod diagram;
mod finite;
mod json;
pub mod planar;
pub mod plot;
pub mod render;

pub use atomic::{write_atomic, write_atomic_with};
pub use finite::{check_finite, NonFinite};
pub use json::{Envelope, SCHEMA_VERSION};

/// Errors from writing reports.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// File I/O failed.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// Underlying error. Part of the message, deliberately not exposed as
        /// `Error::source()`, so that a chain printer (`{e:#}`) shows it once.
        error: std::io::Error,
    },
    /// JSON serialization failed (e.g. a non-finite number). The serde error is part of the
    /// message and not exposed as `Error::source()` (no `#[from]`), so it is printed once.
    #[error("JSON: {0}")]
    Json(serde_json::Error),
    /// Plotting failed.
    #[error("plot {path}: {reason}")]
    Plot {
        /// The file.
        path: std::path::PathBuf,
        /// What went wrong.
        reason: String,
    },
}

impl From<serde_json::Error> for ReportError {
    fn from(e: serde_json::Error) -> Self {
        ReportError::Json(e)
    }
}
