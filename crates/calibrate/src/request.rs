//! What a calibration is asked to do: measured curves, the parameters to fit and the options
//! of the search. Plain data; [`crate::calibrate`] validates it.

use serde::{Deserialize, Serialize};
use wetclutch_engine::Design;

/// One measured drag curve from the rig: the pack as an engine design and its points.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// The pack as built. The fitted parameters replace its coefficients; everything else
    /// (geometry, grooves, oil, flow, numerics) is taken as known.
    pub design: Design,
    pub measurements: Vec<Measurement>,
}

/// One measured point of a drag curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Friction-plate speed, > 0.
    pub speed_rpm: f64,
    /// Measured drag torque of the whole pack, ≥ 0.
    pub torque_nm: f64,
    /// Relative weight in the fit (default 1; 0 keeps the point in the report but out of the
    /// fit). Weights multiply the squared relative residual (see the crate documentation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight: Option<f64>,
}

impl Measurement {
    pub fn new(speed_rpm: f64, torque_nm: f64) -> Self {
        Self {
            speed_rpm,
            torque_nm,
            weight: None,
        }
    }
}

/// A parameter to fit, by name (see [`crate::Parameter`]), with optional bounds and start in
/// the parameter's unit. Defaults: [`crate::Parameter::default_bounds`], and the start is the
/// first experiment's design value (1 for `viscosity_factor`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ParameterSpec {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
}

impl ParameterSpec {
    /// The parameter `name` with default bounds and start.
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            ..Self::default()
        }
    }
}

/// How hard the search works. The defaults suit two to three parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CalibrationOptions {
    /// Seed of the Latin hypercube of the global start.
    pub seed: u64,
    /// Points of the Latin hypercube; `None` is 4 per parameter, at least 8. `Some(0)` skips
    /// the global stage and fits from the start alone.
    pub global_samples: Option<usize>,
    /// Levenberg–Marquardt runs, from the best candidates of the global stage.
    pub local_starts: usize,
    /// Jacobians per Levenberg–Marquardt run.
    pub max_iterations: usize,
    /// Speeds of each fitted curve on an even grid over the measured range, for plotting
    /// (0: none).
    pub curve_points: usize,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            global_samples: None,
            local_starts: 2,
            max_iterations: 30,
            curve_points: 100,
        }
    }
}

/// A calibration: curves from one rig sharing the fitted coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationRequest {
    pub experiments: Vec<Experiment>,
    pub parameters: Vec<ParameterSpec>,
    pub options: CalibrationOptions,
}
