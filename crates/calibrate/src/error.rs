//! Errors of a calibration. Bad input is reported field by field, with paths in the API's
//! style (`experiments[1].measurements[3].speed_rpm`), so that the service can answer with
//! every problem at once.

use wetclutch_engine::SweepError;

/// One rejected input field, with paths in the API's style: the workspace's one
/// `{field, message}` type.
pub use wetclutch_field_error::FieldError;

/// Why a calibration produced no result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// The request is invalid; every offending field is listed.
    #[error("invalid calibration: {}", list(.0))]
    Invalid(Vec<FieldError>),
    /// The observer asked to stop.
    #[error("cancelled")]
    Cancelled,
    /// The engine could not evaluate an experiment (a defect or an extreme design: validated
    /// input within the parameter bounds should never get here).
    #[error("experiments[{experiment}]: {error}")]
    Engine {
        experiment: usize,
        error: SweepError,
    },
}

impl CalibrationError {
    /// The field errors of an invalid request (empty for the other variants).
    pub fn field_errors(&self) -> &[FieldError] {
        match self {
            CalibrationError::Invalid(errors) => errors,
            _ => &[],
        }
    }
}

fn list(errors: &[FieldError]) -> String {
    errors
        .iter()
        .map(FieldError::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}
