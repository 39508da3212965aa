//! Errors of the engine. The engine never panics on user input: a design whose formulas break
//! is rejected with the offending field named in the design schema's terms
//! (`geometry.outer_radius_mm`, `grooves.width_mm`, …), so the CLI and the API can show the
//! same message to the user.

/// A design the engine cannot evaluate (docs/model.md §2: "only a design whose formulas break is
/// rejected as invalid"): the offending field in the design schema's terms and why. It is the
/// one `{field, message}` type of every crate, so the service shows it as it shows its own.
pub type DesignError = wetclutch_field_error::FieldError;

/// Why a sweep or a speed evaluation did not produce a result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    #[error("invalid design: {0}")]
    Invalid(#[from] DesignError),
    #[error("cancelled")]
    Cancelled,
    /// The model produced NaN or infinity; a defect or an extreme design, never a result.
    #[error("the model produced a non-finite {quantity} at {speed_rpm} rpm")]
    NonFinite {
        quantity: &'static str,
        speed_rpm: f64,
    },
}
