//! The one error type of the optimisation library. Every invalid parameter or input is reported
//! here with the offending parameter named; nothing in this crate panics on user input.

/// Why an optimisation step did not produce a result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptimError {
    /// A configuration value is out of its domain (`population`, `folds`, `seed` grids, …).
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter { name: &'static str, reason: String },
    /// The problem declares an unusable variable (lower ≥ upper, non-finite bound, no integer
    /// inside the bounds of an integer variable).
    #[error("variable {index}: {reason}")]
    InvalidVariable { index: usize, reason: String },
    /// Input data (samples, fronts, designs) is empty, ragged or not finite.
    #[error("invalid data: {0}")]
    InvalidData(String),
    /// The problem's own evaluation failed for the design at `index` of the batch.
    #[error("evaluation of design {index} failed: {message}")]
    Evaluation { index: usize, message: String },
    /// The problem returned something that breaks the [`crate::Problem`] contract (wrong
    /// number of objectives, NaN objective, negative violation, …).
    #[error("evaluation of design {index} is invalid: {reason}")]
    InvalidEvaluation { index: usize, reason: String },
    /// A linear system could not be solved (e.g. a singular surrogate system).
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// The observer asked to stop; `generation` is the last completed generation.
    #[error("cancelled after generation {generation}")]
    Cancelled { generation: usize },
}

/// Shorthand for an [`OptimError::InvalidParameter`].
pub(crate) fn invalid(name: &'static str, reason: impl Into<String>) -> OptimError {
    OptimError::InvalidParameter {
        name,
        reason: reason.into(),
    }
}

/// Checks that a probability is a number in [0, 1].
pub(crate) fn check_probability(name: &'static str, p: f64) -> Result<(), OptimError> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(invalid(
            name,
            format!("must be a probability in [0, 1], got {p}"),
        ))
    }
}
