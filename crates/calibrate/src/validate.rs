//! Validation of a [`CalibrationRequest`] into the [`Problem`] the fit works on. Every
//! offending field is collected, named in the API's path style.

use std::collections::HashMap;

use wetclutch_engine::{Design, Pack};

use crate::error::{CalibrationError, FieldError};
use crate::parameter::Parameter;
use crate::request::{CalibrationRequest, Measurement, ParameterSpec};

/// A torque below this fraction of its curve's largest is measured to the sensor's resolution
/// rather than to a relative accuracy: its residual is taken relative to this floor.
pub(crate) const TORQUE_FLOOR_FRACTION: f64 = 0.01;

/// A validated measured point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MeasuredPoint {
    pub speed_rpm: f64,
    pub torque_nm: f64,
    pub weight: f64,
    /// The torque the residual is relative to: the measured torque, at least
    /// [`TORQUE_FLOOR_FRACTION`] of the curve's largest.
    pub scale_nm: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ExperimentData {
    pub design: Design,
    pub points: Vec<MeasuredPoint>,
}

/// A parameter to fit with its resolved bounds and start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FitParameter {
    pub parameter: Parameter,
    pub lower: f64,
    pub upper: f64,
    pub start: f64,
}

impl FitParameter {
    pub fn range(&self) -> f64 {
        self.upper - self.lower
    }
}

/// A calibration ready to run.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Problem {
    pub experiments: Vec<ExperimentData>,
    pub parameters: Vec<FitParameter>,
    pub seed: u64,
    pub global_samples: usize,
    pub local_starts: usize,
    pub max_iterations: usize,
    pub curve_points: usize,
}

impl Problem {
    /// Measured points of all experiments, in residual order.
    pub fn points(&self) -> impl Iterator<Item = &MeasuredPoint> {
        self.experiments.iter().flat_map(|e| e.points.iter())
    }

    /// Points that take part in the fit (positive weight).
    pub fn fitted_points(&self) -> usize {
        self.points().filter(|p| p.weight > 0.0).count()
    }

    /// The design of `experiment` with the parameter values `x` applied.
    pub fn design(&self, experiment: usize, x: &[f64]) -> Design {
        let mut design = self.experiments[experiment].design.clone();
        for (p, &value) in self.parameters.iter().zip(x) {
            p.parameter.apply(value, &mut design);
        }
        design
    }

    pub fn start(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.start).collect()
    }

    pub fn validate(request: &CalibrationRequest) -> Result<Self, CalibrationError> {
        let mut errors = Vec::new();
        let experiments = validate_experiments(request, &mut errors);
        let parameters = validate_parameters(request, &mut errors);
        let fitted: usize = experiments
            .iter()
            .map(|e| e.points.iter().filter(|p| p.weight > 0.0).count())
            .sum();
        if !request.experiments.is_empty() && fitted <= request.parameters.len() {
            errors.push(FieldError::new(
                "experiments",
                format!(
                    "{fitted} measured points with positive weight cannot determine {} \
                     parameters and their residual variance: needs at least {}",
                    request.parameters.len(),
                    request.parameters.len() + 1
                ),
            ));
        }
        let o = &request.options;
        let global_samples = o
            .global_samples
            .unwrap_or_else(|| (4 * request.parameters.len()).max(8));
        if global_samples == 1 {
            errors.push(FieldError::new(
                "options.global_samples",
                "must be 0 (no global stage) or at least 2",
            ));
        }
        for (value, field) in [
            (o.local_starts, "options.local_starts"),
            (o.max_iterations, "options.max_iterations"),
        ] {
            if value == 0 {
                errors.push(FieldError::new(field, "must be at least 1"));
            }
        }
        if o.curve_points == 1 {
            errors.push(FieldError::new(
                "options.curve_points",
                "must be 0 (no fitted curve) or at least 2",
            ));
        }
        if !errors.is_empty() {
            return Err(CalibrationError::Invalid(errors));
        }
        Ok(Self {
            experiments,
            parameters,
            seed: o.seed,
            global_samples,
            local_starts: o.local_starts,
            max_iterations: o.max_iterations,
            curve_points: o.curve_points,
        })
    }
}

fn validate_experiments(
    request: &CalibrationRequest,
    errors: &mut Vec<FieldError>,
) -> Vec<ExperimentData> {
    if request.experiments.is_empty() {
        errors.push(FieldError::new(
            "experiments",
            "needs at least one measured curve",
        ));
    }
    let mut valid = Vec::new();
    for (k, experiment) in request.experiments.iter().enumerate() {
        let path = format!("experiments[{k}]");
        if let Err(e) = Pack::new(&experiment.design) {
            errors.push(FieldError::new(
                format!("{path}.design.{}", e.field),
                e.message,
            ));
        }
        if experiment.measurements.is_empty() {
            errors.push(FieldError::new(
                format!("{path}.measurements"),
                "needs at least one point",
            ));
            continue;
        }
        let points = validate_points(&path, &experiment.measurements, errors);
        let largest = points.iter().map(|p| p.torque_nm).fold(0.0, f64::max);
        if points.len() == experiment.measurements.len() && largest <= 0.0 {
            errors.push(FieldError::new(
                format!("{path}.measurements"),
                "needs at least one positive torque: relative residuals need a scale",
            ));
        }
        let floor = TORQUE_FLOOR_FRACTION * largest;
        valid.push(ExperimentData {
            design: experiment.design.clone(),
            points: points
                .into_iter()
                .map(|p| MeasuredPoint {
                    scale_nm: p.torque_nm.max(floor),
                    ..p
                })
                .collect(),
        });
    }
    valid
}

/// The valid points of one curve (scale still unset); errors for the others.
fn validate_points(
    path: &str,
    measurements: &[Measurement],
    errors: &mut Vec<FieldError>,
) -> Vec<MeasuredPoint> {
    let mut points = Vec::new();
    let mut seen: HashMap<u64, usize> = HashMap::new();
    for (i, m) in measurements.iter().enumerate() {
        let field = |name: &str| format!("{path}.measurements[{i}].{name}");
        let before = errors.len();
        if !(m.speed_rpm.is_finite() && m.speed_rpm > 0.0) {
            errors.push(FieldError::new(
                field("speed_rpm"),
                "must be positive and finite",
            ));
        } else if let Some(first) = seen.insert(m.speed_rpm.to_bits(), i) {
            errors.push(FieldError::new(
                field("speed_rpm"),
                format!(
                    "duplicates {path}.measurements[{first}] ({} rpm): one torque per speed",
                    m.speed_rpm
                ),
            ));
            seen.insert(m.speed_rpm.to_bits(), first);
        }
        if !(m.torque_nm.is_finite() && m.torque_nm >= 0.0) {
            errors.push(FieldError::new(
                field("torque_nm"),
                "must be non-negative and finite",
            ));
        }
        let weight = m.weight.unwrap_or(1.0);
        if !(weight.is_finite() && weight >= 0.0) {
            errors.push(FieldError::new(
                field("weight"),
                "must be non-negative and finite",
            ));
        }
        if errors.len() == before {
            points.push(MeasuredPoint {
                speed_rpm: m.speed_rpm,
                torque_nm: m.torque_nm,
                weight,
                scale_nm: 0.0,
            });
        }
    }
    points
}

fn validate_parameters(
    request: &CalibrationRequest,
    errors: &mut Vec<FieldError>,
) -> Vec<FitParameter> {
    if request.parameters.is_empty() {
        errors.push(FieldError::new(
            "parameters",
            "needs at least one parameter to fit",
        ));
    }
    let mut seen: HashMap<Parameter, usize> = HashMap::new();
    let mut valid = Vec::new();
    for (j, spec) in request.parameters.iter().enumerate() {
        let path = format!("parameters[{j}]");
        let Some(parameter) = Parameter::from_name(&spec.name) else {
            let known: Vec<&str> = Parameter::ALL.iter().map(|p| p.name()).collect();
            errors.push(FieldError::new(
                format!("{path}.name"),
                format!(
                    "unknown parameter \"{}\"; expected one of {}",
                    spec.name,
                    known.join(", ")
                ),
            ));
            continue;
        };
        if let Some(first) = seen.get(&parameter) {
            errors.push(FieldError::new(
                format!("{path}.name"),
                format!("repeats parameters[{first}] ({parameter}): fit each parameter once"),
            ));
            continue;
        }
        seen.insert(parameter, j);
        let default_start = request
            .experiments
            .first()
            .map(|e| parameter.design_value(&e.design));
        if let Some(p) = validate_bounds(&path, parameter, spec, default_start, errors) {
            valid.push(p);
        }
    }
    valid
}

fn validate_bounds(
    path: &str,
    parameter: Parameter,
    spec: &ParameterSpec,
    default_start: Option<f64>,
    errors: &mut Vec<FieldError>,
) -> Option<FitParameter> {
    let before = errors.len();
    let (default_lower, default_upper) = parameter.default_bounds();
    let lower = spec.lower.unwrap_or(default_lower);
    let upper = spec.upper.unwrap_or(default_upper);
    let domain = parameter.domain();
    for (value, name) in [(lower, "lower"), (upper, "upper")] {
        let field = format!("{path}.{name}");
        if !value.is_finite() {
            errors.push(FieldError::new(field, "must be finite"));
        } else if value < domain.min || (value == domain.min && !domain.min_inclusive) {
            let relation = if domain.min_inclusive {
                "at least"
            } else {
                "greater than"
            };
            errors.push(FieldError::new(
                field,
                format!("{parameter} must be {relation} {}", domain.min),
            ));
        } else if value > domain.max {
            errors.push(FieldError::new(
                field,
                format!("{parameter} must be at most {}", domain.max),
            ));
        }
    }
    if errors.len() == before && lower >= upper {
        errors.push(FieldError::new(
            format!("{path}.upper"),
            format!("must be greater than lower ({lower}); got {upper}"),
        ));
    }
    let start = spec.start.or(default_start)?;
    let field = format!("{path}.start");
    let origin = if spec.start.is_some() {
        "the start"
    } else {
        "the first experiment's design value"
    };
    if !start.is_finite() {
        errors.push(FieldError::new(field, "must be finite"));
    } else if errors.len() == before && !(lower..=upper).contains(&start) {
        errors.push(FieldError::new(
            field,
            format!("{origin} {start} is outside the bounds [{lower}, {upper}]"),
        ));
    }
    (errors.len() == before).then_some(FitParameter {
        parameter,
        lower,
        upper,
        start,
    })
}
