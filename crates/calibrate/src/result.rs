//! What a calibration returns: plain, serde-serialisable data the service stores as JSON.
//! Values are in each parameter's own unit (see [`Parameter`]); torques in N·m.
//!
//! With the `schema` feature the types the service serves carry their OpenAPI schemas, under
//! the component names the service's document has always used (`FittedParameterView`, …); their
//! doc comments are the document's descriptions, so a text only for Rust readers is a plain
//! comment.

use serde::{Deserialize, Serialize};
use wetclutch_engine::Design;

use crate::model::FilmState;
use crate::parameter::{apply_all, Parameter};
use crate::request::Experiment;

/// The result of a calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationResult {
    /// The fitted parameters, in request order.
    pub parameters: Vec<FittedParameter>,
    /// Correlation matrix in the order of `parameters`; `None` in the rows and columns of a
    /// parameter without a standard error.
    pub correlation: Vec<Vec<Option<f64>>>,
    pub residuals: ResidualSummary,
    /// One per experiment, in request order.
    pub experiments: Vec<ExperimentFit>,
    pub warnings: Vec<Warning>,
    pub convergence: Convergence,
    /// Engine speed-point evaluations, all stages together (the cost of the calibration).
    pub engine_evaluations: usize,
    /// Of `engine_evaluations`, those where the plate rubs (the costly ones).
    pub engine_rubbing_evaluations: usize,
    /// Jacobians computed by all local fits together.
    pub iterations: usize,
    /// The candidates of the global start, best first.
    pub global_start: Vec<Candidate>,
    /// Every local fit, in the order they ran (from the best candidate down).
    pub local_fits: Vec<LocalFitRecord>,
    /// How the Jacobian at the optimum treated the jumps of the model.
    pub jacobian: JacobianDiagnostics,
}

/// A fitted coefficient, in its unit (`wobble_mrad` in mrad, `contact_angle_deg` in degrees).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema), schema(as = FittedParameterView))]
pub struct FittedParameter {
    pub name: Parameter,
    pub value: f64,
    /// One standard error, linearised at the optimum; null where the data cannot determine
    /// the parameter (see the warnings).
    pub standard_error: Option<f64>,
    pub lower: f64,
    pub upper: f64,
    pub start: f64,
    /// RMS relative change of the model across the whole range [lower, upper], linearised.
    pub sensitivity: f64,
    /// False when a `not_identifiable` warning names the parameter.
    pub identifiable: bool,
}

/// The weighted sum of squares of the relative residuals at the optimum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema), schema(as = ResidualSummaryView))]
pub struct ResidualSummary {
    // Σ w_i·((T_model − T_meas)/s_i)².
    pub weighted_rss: f64,
    /// Points with positive weight.
    pub points: usize,
    // points − parameters.
    pub degrees_of_freedom: usize,
    /// s² = weighted_rss / degrees_of_freedom.
    // √s² is the relative scatter of a unit-weight point about the fitted curve.
    pub residual_variance: f64,
}

/// The fit of one measured curve.
// The service serves it inside its `ExperimentFitView`, with the experiment's design source
// beside these fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct ExperimentFit {
    /// RMS of model − measured over the curve's points [N·m] (weights ignored).
    pub rms_residual_nm: f64,
    /// RMS of the relative residuals over the curve's points (weights ignored).
    pub rms_relative_residual: f64,
    /// Every measured point, in measurement order.
    pub points: Vec<PointFit>,
    /// The fitted model on an even grid over the measured speeds.
    // For plotting.
    pub curve: Vec<CurvePoint>,
}

/// Model against measurement at one measured speed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema), schema(as = PointFitView))]
pub struct PointFit {
    pub speed_rpm: f64,
    pub measured_nm: f64,
    pub model_nm: f64,
    /// model − measured [N·m].
    pub residual_nm: f64,
    /// (model − measured) / measured, the measured torque floored at 1 % of the curve's
    /// largest.
    // That is (model − measured)/s_i, s_i the floored measured torque (see `residuals`).
    pub relative_residual: f64,
    pub weight: f64,
    /// The film of the first gap (docs/model.md §4).
    pub film: FilmState,
    /// The plate rubs at this speed in the fitted model.
    pub contact: bool,
}

/// The fitted model at one speed of the plotting grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema), schema(as = CurvePointView))]
pub struct CurvePoint {
    pub speed_rpm: f64,
    pub torque_nm: f64,
    pub film: FilmState,
    pub contact: bool,
}

/// What a calibration warns about before its numbers are trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum WarningKind {
    /// The data cannot determine the parameter (or the parameters only in combination).
    NotIdentifiable,
    /// |correlation| > 0.95.
    StronglyCorrelated,
    /// The value ended on a bound.
    AtBound,
    /// The best local fit did not meet its convergence tests.
    NotConverged,
    /// An experiment's RMS relative residual stays above [`POOR_FIT_RELATIVE_RESIDUAL`]:
    /// the model cannot describe the curve with any admitted coefficients, most often because
    /// the measurements are in other units (N·mm for N·m, rad/s for rpm).
    PoorFit,
}

/// The RMS relative residual above which a fit is warned about as [`WarningKind::PoorFit`]:
/// a model off by half of every measured torque describes nothing, whatever its converged
/// optimiser says.
pub const POOR_FIT_RELATIVE_RESIDUAL: f64 = 0.5;

/// Something to know before trusting the numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema), schema(as = WarningView))]
pub struct Warning {
    pub kind: WarningKind,
    /// The parameters it concerns (`poor_fit`: every fitted one, none of which can help).
    pub parameters: Vec<Parameter>,
    pub message: String,
}

impl Warning {
    pub fn new(kind: WarningKind, parameters: Vec<Parameter>, message: impl Into<String>) -> Self {
        Self {
            kind,
            parameters,
            message: message.into(),
        }
    }
}

// How the best local fit ended (no description in the document).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema), schema(as = ConvergenceView))]
pub struct Convergence {
    pub converged: bool,
    /// Why the best local fit stopped, in words for people (not a closed set: some reasons
    /// carry the optimiser's own detail).
    pub termination: String,
    /// Jacobians of the best local fit.
    pub iterations: usize,
}

/// A candidate of the global start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Parameter values in request order.
    pub values: Vec<f64>,
    pub weighted_rss: f64,
}

/// One Levenberg–Marquardt run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LocalFitRecord {
    pub start: Vec<f64>,
    pub start_weighted_rss: f64,
    pub values: Vec<f64>,
    pub weighted_rss: f64,
    pub iterations: usize,
    pub converged: bool,
    pub termination: String,
}

/// Finite-difference bookkeeping of the Jacobian at the optimum (see the crate docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JacobianDiagnostics {
    /// h_j / max(|x_j|, 1 % of the range).
    pub relative_step: f64,
    /// Entries whose first step changed the point's regime, taken on the other side.
    pub one_sided_entries: usize,
    /// Entries whose steps on both sides changed the regime, set to 0.
    pub excluded_entries: usize,
}

impl CalibrationResult {
    /// The fitted values as (parameter, value) pairs, in request order.
    pub fn values(&self) -> Vec<(Parameter, f64)> {
        self.parameters.iter().map(|p| (p.name, p.value)).collect()
    }

    /// `base` with the fitted coefficients applied (the viscosity factor multiplies `base`'s
    /// viscosity).
    pub fn fitted_design(&self, base: &Design) -> Design {
        apply_all(base, &self.values())
    }

    /// Each experiment's design with the fitted coefficients applied, in experiment order.
    pub fn fitted_designs(&self, experiments: &[Experiment]) -> Vec<Design> {
        experiments
            .iter()
            .map(|e| self.fitted_design(&e.design))
            .collect()
    }

    /// The fitted parameter `parameter`, if it was fitted.
    pub fn parameter(&self, parameter: Parameter) -> Option<&FittedParameter> {
        self.parameters.iter().find(|p| p.name == parameter)
    }
}
