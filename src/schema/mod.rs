//! The schema room: everything a user sends, as the API and the CLI accept it.
//!
//! - the design schema ([`DesignSpec`] and its parts, presets, the initial profile);
//! - where a request's design comes from ([`DesignSource`]);
//! - the sweep and optimisation requests: the bodies as posted, and the stored, normalised
//!   requests the jobs run ([`SweepJobRequest`], [`OptimizationJobRequest`]);
//! - the one table of field ranges ([`ranges`]), the one validator of them ([`validate`]) and
//!   its error, [`FieldError`];
//! - the one conversion to the engine's SI types, and the engine's verdict on a design.
//!
//! Defaults live in the library types (`wetclutch_engine::Design::default()`,
//! `wetclutch_groove::OptimizationRequest::default()`); the schema reads them.

pub mod calibration;
mod convert;
mod design;
mod error;
mod kind;
pub mod map;
pub mod optimization;
mod profile;
pub mod ranges;
pub mod robust;
mod source;
pub mod speeds;
pub mod sweep;
pub mod tolerance_study;
pub mod tolerances;
pub mod validate;

pub use calibration::{CalibrationJobRequest, CalibrationRequestBody};
pub use convert::engine_verdict;
pub use design::{
    parse_design_json, DesignSpec, DynamicsSpec, GeometrySpec, GroovesSpec, ModelSpec, OilSpec,
    OperationSpec, Preset, ProfileSpec, RubSolverSpec,
};
pub use error::{serde_field_error, FieldError};
pub use kind::JobKind;
pub use map::{MapJobRequest, MapPlan, MapRequestBody};
pub use optimization::{OptimizationJobRequest, OptimizationRequestBody, OptimizationSettings};
pub use profile::InitialProfileSpec;
pub use source::{DesignBase, DesignPatch, DesignSource, ResolvedDesign};
pub use speeds::{SpeedFieldNames, SpeedRange, SpeedSpec};
pub use sweep::{SweepJobRequest, SweepPlan, SweepRequest};
pub use tolerance_study::{TolerancePlan, ToleranceStudyJobRequest, ToleranceStudyRequestBody};

use serde::de::DeserializeOwned;
use serde::Serialize;

/// The stored, normalised request of a job kind, and the one path from it to what the job's
/// executor runs. Submission and execution both go through [`JobRequest::prepare`], so a job
/// that was accepted is checked exactly as it will run.
pub trait JobRequest: Serialize + DeserializeOwned + Clone + Send + Sync + 'static {
    /// The job kind.
    const KIND: JobKind;
    /// The engine's or pipeline's inputs, converted and checked.
    type Plan: Send + 'static;

    /// The stored design this request started from, if any.
    fn design_id(&self) -> Option<&str>;

    /// The user-range errors of everything but the design (speeds, settings).
    fn settings_errors(&self) -> Vec<FieldError>;

    /// Validates every field (all errors at once), checks the job's budget, asks the engine
    /// whether it can evaluate the design and converts. CPU work of milliseconds: run it off
    /// the async reactor.
    fn prepare(&self) -> Result<Self::Plan, Vec<FieldError>>;
}
