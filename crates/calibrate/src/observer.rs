//! Progress reporting and cooperative cancellation, like the engine's `SweepObserver`.

use serde::{Deserialize, Serialize};

/// The stages of a calibration, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "stage", rename_all = "snake_case")]
pub enum Stage {
    /// The start and the Latin hypercube points are evaluated (`candidates` curve sets).
    GlobalStart { candidates: usize },
    /// Levenberg–Marquardt run `start` of `starts` (1-based).
    LocalFit { start: usize, starts: usize },
    /// The Jacobian at the optimum, standard errors and correlations.
    Uncertainty,
    /// The fitted curves on the plotting grid.
    Curves,
}

/// Watches a calibration. Called from worker threads, hence `Sync`.
pub trait CalibrationObserver: Sync {
    /// A stage begins.
    fn stage_started(&self, _stage: Stage) {}
    /// `evaluations` engine speed-point evaluations are done so far (all stages together).
    /// Worker threads report concurrently, so counts may arrive slightly out of order: keep
    /// the largest.
    fn evaluations_done(&self, _evaluations: usize) {}
    /// Polled before every engine evaluation; true stops the calibration with
    /// [`crate::CalibrationError::Cancelled`].
    fn cancelled(&self) -> bool {
        false
    }
}

/// An observer that reports nothing and never cancels.
impl CalibrationObserver for () {}
