//! Calibration requests (issue 15): the body of `POST /v1/calibrations`, the stored, normalised
//! request a calibration job runs, and the one path from it to the fitter's request
//! ([`CalibrationJobRequest::prepare`]). The fit itself is `wetclutch_calibrate`'s; its field
//! checks (points, parameters, bounds) are run here at submission, with the parameters named
//! as the body names them (`parameters.wobble_mrad.start`).
//!
//! The budget limits keep one job's cost bounded: every measured point costs one engine
//! evaluation per candidate of the global start and per Jacobian column of every
//! Levenberg–Marquardt iteration.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_calibrate::{
    CalibrationOptions, CalibrationRequest, Experiment, Measurement, Parameter, ParameterSpec,
};
use wetclutch_engine::Design;

use super::source::ResolvedDesign;
use super::validate::check_grid_budget;
use super::{engine_verdict, DesignPatch, DesignSpec, FieldError, JobKind, JobRequest, Preset};

/// Most measured curves in one calibration.
pub const MAX_EXPERIMENTS: usize = 20;
/// Most measured points of one curve.
pub const MAX_POINTS: usize = 2000;
/// Most Latin-hypercube points of the global start.
pub const MAX_GLOBAL_SAMPLES: u32 = 200;
/// Most Levenberg–Marquardt runs.
pub const MAX_LOCAL_STARTS: u32 = 10;
/// Most Jacobians per Levenberg–Marquardt run.
pub const MAX_ITERATIONS: u32 = 200;
/// Most speeds of each plotted fitted curve.
pub const MAX_CURVE_POINTS: u32 = 1000;

/// One measured point of a drag curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MeasurementSpec {
    /// Friction-plate speed [rpm], > 0; one point per speed.
    pub speed_rpm: f64,
    /// Measured drag torque of the whole pack [N·m], ≥ 0.
    pub torque_nm: f64,
    /// Relative weight in the fit, ≥ 0 (default 1; 0 reports the point but leaves it out of
    /// the fit). Multiplies the squared relative residual.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight: Option<f64>,
}

impl From<MeasurementSpec> for Measurement {
    fn from(m: MeasurementSpec) -> Self {
        Measurement {
            speed_rpm: m.speed_rpm,
            torque_nm: m.torque_nm,
            weight: m.weight,
        }
    }
}

/// One measured curve of the body: the pack as built (inline, stored or preset; default the
/// reference design) and its points, as a list or as CSV text.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ExperimentBody {
    /// The design, or the fields laid over `preset` or the stored `design_id`.
    #[schema(value_type = Option<DesignSpec>)]
    pub design: Option<DesignPatch>,
    /// Id of a stored design.
    pub design_id: Option<String>,
    pub preset: Option<Preset>,
    pub measurements: Option<Vec<MeasurementSpec>>,
    /// The points as CSV instead: `speed_rpm,torque_nm[,weight]` per line, separated by `,`,
    /// `;` or tabs (with `;` or tabs a decimal comma is read as a point), and an optional
    /// header line naming the columns in any order (`speed_rpm`, `speed`, `Speed [rpm]`, `n`;
    /// `torque_nm`, `torque`, `Torque [N·m]`, `T`; `weight`); data row i is `measurements[i]`
    /// in error messages.
    pub measurements_csv: Option<String>,
}

/// Bounds and start of a fitted parameter, in its unit; each defaults (bounds: the parameter's
/// documented range; start: the first experiment's design value, 1 for `viscosity_factor`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ParameterBounds {
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    pub start: Option<f64>,
}

/// The `parameters` object of the body, in the order given, a repeated name kept so that it
/// can be reported (a JSON object does not forbid repeated keys, a map would keep the last).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParameterMap(pub Vec<(String, ParameterBounds)>);

impl<'de> Deserialize<'de> for ParameterMap {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = ParameterMap;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object from parameter names to {lower, upper, start}")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Self::Value, A::Error> {
                let mut entries = Vec::new();
                while let Some((name, bounds)) = map.next_entry::<String, ParameterBounds>()? {
                    entries.push((name, bounds));
                }
                Ok(ParameterMap(entries))
            }
        }
        d.deserialize_map(Visitor)
    }
}

impl utoipa::PartialSchema for ParameterMap {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{AdditionalProperties, ObjectBuilder, Type};
        let names: Vec<&str> = Parameter::ALL.iter().map(|p| p.name()).collect();
        ObjectBuilder::new()
            .schema_type(Type::Object)
            .property_names(Some(
                ObjectBuilder::new()
                    .schema_type(Type::String)
                    .enum_values(Some(names)),
            ))
            .additional_properties(Some(AdditionalProperties::RefOr(
                <ParameterBounds as utoipa::PartialSchema>::schema(),
            )))
            .min_properties(Some(1))
            .description(Some(
                "The coefficients to fit, each at most once, with optional bounds and start: \
                 pump_coefficient (default bounds 0–1), wobble_mrad (0–30), friction_coefficient \
                 (0.01–0.5), contact_angle_deg (0–89), viscosity_factor (0.3–3, multiplies every \
                 experiment's oil viscosity).",
            ))
            .into()
    }
}

impl ToSchema for ParameterMap {}

/// `POST /v1/calibrations`: measured curves from one rig and the coefficients they share.
///
/// Budget limits (422 naming the field): experiments ≤ 20, points per experiment ≤ 2000,
/// global_samples ≤ 200, local_starts 1…10, max_iterations 1…200, curve_points ≤ 1000, and the
/// grid budget of a sweep over each experiment's points and curve.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibrationRequestBody {
    /// One or more measured curves.
    #[schema(min_items = 1, max_items = 20)]
    pub experiments: Vec<ExperimentBody>,
    pub parameters: ParameterMap,
    /// Seed of the Latin hypercube of the global start (default 1).
    pub seed: Option<u64>,
    /// Latin-hypercube points of the global start (default 4 per parameter, at least 8; 0
    /// fits from the start alone).
    #[schema(maximum = 200)]
    pub global_samples: Option<u32>,
    /// Levenberg–Marquardt runs from the best candidates (default 2).
    #[schema(minimum = 1, maximum = 10)]
    pub local_starts: Option<u32>,
    /// Jacobians per Levenberg–Marquardt run (default 30).
    #[schema(minimum = 1, maximum = 200)]
    pub max_iterations: Option<u32>,
    /// Speeds of each plotted fitted curve (default 100; 0: none).
    #[schema(maximum = 1000)]
    pub curve_points: Option<u32>,
}

/// One measured curve of a stored request, its design resolved with every default filled in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationExperiment {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    pub design: DesignSpec,
    pub measurements: Vec<MeasurementSpec>,
}

/// The search settings of a stored request, every default filled in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSettings {
    pub seed: u64,
    /// `None`: 4 per parameter, at least 8.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub global_samples: Option<u32>,
    pub local_starts: u32,
    pub max_iterations: u32,
    pub curve_points: u32,
}

impl Default for CalibrationSettings {
    fn default() -> Self {
        let o = CalibrationOptions::default();
        Self {
            seed: o.seed,
            global_samples: o.global_samples.map(|n| n as u32),
            local_starts: o.local_starts as u32,
            max_iterations: o.max_iterations as u32,
            curve_points: o.curve_points as u32,
        }
    }
}

impl CalibrationSettings {
    /// Every setting beyond its budget, named by its field.
    pub fn validate(&self) -> Vec<FieldError> {
        let mut errors = Vec::new();
        let checks = [
            (
                "global_samples",
                self.global_samples.unwrap_or(0),
                0,
                MAX_GLOBAL_SAMPLES,
            ),
            ("local_starts", self.local_starts, 1, MAX_LOCAL_STARTS),
            ("max_iterations", self.max_iterations, 1, MAX_ITERATIONS),
            ("curve_points", self.curve_points, 0, MAX_CURVE_POINTS),
        ];
        for (field, value, min, max) in checks {
            if !(min..=max).contains(&value) {
                errors.push(FieldError::new(
                    field,
                    format!("must be between {min} and {max}"),
                ));
            }
        }
        errors
    }

    fn options(&self) -> CalibrationOptions {
        CalibrationOptions {
            seed: self.seed,
            global_samples: self.global_samples.map(|n| n as usize),
            local_starts: self.local_starts as usize,
            max_iterations: self.max_iterations as usize,
            curve_points: self.curve_points as usize,
        }
    }
}

/// The stored, normalised request of a calibration job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationJobRequest {
    pub experiments: Vec<CalibrationExperiment>,
    /// In the order of the body.
    pub parameters: Vec<ParameterSpec>,
    pub settings: CalibrationSettings,
}

impl CalibrationRequestBody {
    /// The settings with every default filled in.
    pub fn settings(&self) -> CalibrationSettings {
        let d = CalibrationSettings::default();
        CalibrationSettings {
            seed: self.seed.unwrap_or(d.seed),
            global_samples: self.global_samples.or(d.global_samples),
            local_starts: self.local_starts.unwrap_or(d.local_starts),
            max_iterations: self.max_iterations.unwrap_or(d.max_iterations),
            curve_points: self.curve_points.unwrap_or(d.curve_points),
        }
    }

    /// The stored request on the experiments' resolved designs (in order): the measurements
    /// taken from the list or parsed from the CSV. Errors name `experiments[k].…`.
    pub fn normalise(
        &self,
        designs: Vec<ResolvedDesign>,
    ) -> Result<CalibrationJobRequest, Vec<FieldError>> {
        let mut errors = Vec::new();
        let mut experiments = Vec::with_capacity(designs.len());
        for (k, (body, resolved)) in self.experiments.iter().zip(designs).enumerate() {
            let path = format!("experiments[{k}]");
            match body.measurements() {
                Ok(measurements) => experiments.push(CalibrationExperiment {
                    preset: resolved.preset,
                    design_id: resolved.design_id,
                    design: resolved.design,
                    measurements,
                }),
                Err(e) => errors.extend(e.into_iter().map(|e| e.prefixed(&path))),
            }
        }
        if !errors.is_empty() {
            return Err(errors);
        }
        Ok(CalibrationJobRequest {
            experiments,
            parameters: self
                .parameters
                .0
                .iter()
                .map(|(name, b)| ParameterSpec {
                    name: name.clone(),
                    lower: b.lower,
                    upper: b.upper,
                    start: b.start,
                })
                .collect(),
            settings: self.settings(),
        })
    }
}

impl ExperimentBody {
    /// The points of the list or of the CSV (exactly one of them); errors name the field
    /// relative to the experiment.
    pub fn measurements(&self) -> Result<Vec<MeasurementSpec>, Vec<FieldError>> {
        match (&self.measurements, &self.measurements_csv) {
            (Some(list), None) => Ok(list.clone()),
            (None, Some(csv)) => {
                parse_measurements_csv(csv).map_err(|e| vec![e.prefixed("measurements_csv")])
            }
            (None, None) => Err(vec![FieldError::new(
                "measurements",
                "is required (or measurements_csv)",
            )]),
            (Some(_), Some(_)) => Err(["measurements", "measurements_csv"]
                .iter()
                .map(|f| FieldError::new(*f, "give only one of measurements and measurements_csv"))
                .collect()),
        }
    }
}

/// Parses `speed_rpm,torque_nm[,weight]` lines, with an optional header line; blank lines are
/// skipped. Spreadsheets in many locales write `;` or tab separators (with a decimal comma),
/// so the separator is the first of tab, `;` and `,` that the first line contains, and with
/// `;` or tab a decimal comma is read as a point. A header names the columns in any order,
/// in common spellings (`speed`, `Speed [rpm]`, `n_rpm`, `torque`, `Torque (N·m)`, `T_Nm`,
/// `weight`). The values' ranges are checked with the rest of the request; the error here
/// names only what cannot be read (field empty: the whole CSV, with its line).
pub fn parse_measurements_csv(text: &str) -> Result<Vec<MeasurementSpec>, FieldError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty())
        .peekable();
    let Some(&(_, first)) = lines.peek() else {
        return Ok(Vec::new());
    };
    let separator = ['\t', ';', ',']
        .into_iter()
        .find(|&c| first.contains(c))
        .unwrap_or(',');
    let split = |line: &str| -> Vec<String> {
        line.split(separator)
            .map(|c| {
                let c = c.trim().trim_matches('"').trim();
                if separator == ',' {
                    c.to_string()
                } else {
                    c.replace(',', ".")
                }
            })
            .collect()
    };
    let cells = split(first);
    let header = if cells[0].parse::<f64>().is_err() {
        let (number, line) = lines.next().unwrap_or_default();
        let columns = header_columns(&cells)
            .map_err(|m| FieldError::new("", format!("line {number}: {m}")))?;
        Some((columns, line))
    } else {
        None
    };
    let separated = match separator {
        '\t' => "tabs".to_string(),
        c => format!("`{c}`"),
    };
    let mut points = Vec::new();
    for (number, line) in lines {
        let cells = split(line);
        let columns = match &header {
            Some((columns, _)) if cells.len() == columns.count => Some(columns.clone()),
            None if (2..=3).contains(&cells.len()) => Some(Columns {
                count: cells.len(),
                speed: 0,
                torque: 1,
                weight: (cells.len() == 3).then_some(2),
            }),
            _ => None,
        };
        let Some(columns) = columns else {
            let expected = match &header {
                Some((columns, names)) => format!("{} values ({names})", columns.count),
                None => "2 or 3 values (speed_rpm, torque_nm[, weight])".to_string(),
            };
            return Err(FieldError::new(
                "",
                format!(
                    "line {number}: expected {expected} separated by {separated}, got {} in `{line}`",
                    cells.len()
                ),
            ));
        };
        let value = |k: usize, name: &str| {
            cells[k].parse::<f64>().map_err(|_| {
                FieldError::new(
                    "",
                    format!("line {number}: {name} `{}` is not a number", cells[k]),
                )
            })
        };
        points.push(MeasurementSpec {
            speed_rpm: value(columns.speed, "speed_rpm")?,
            torque_nm: value(columns.torque, "torque_nm")?,
            weight: columns.weight.map(|k| value(k, "weight")).transpose()?,
        });
    }
    Ok(points)
}

/// Where each quantity is in a CSV row.
#[derive(Clone)]
struct Columns {
    count: usize,
    speed: usize,
    torque: usize,
    weight: Option<usize>,
}

/// The columns a header names. A name is compared lower-case with everything but letters
/// removed, so `Speed [rpm]`, `speed_rpm` and `n (rpm)` are all the speed. A torque in N·mm
/// is refused by name: the fit's torques are N·m.
fn header_columns(cells: &[String]) -> Result<Columns, String> {
    const ACCEPTED: &str =
        "speed_rpm (or speed, n, rpm), torque_nm (or torque, T, torque [N·m]), weight";
    let mut speed = None;
    let mut torque = None;
    let mut weight = None;
    for (k, cell) in cells.iter().enumerate() {
        let key: String = cell
            .chars()
            .filter(|c| c.is_alphabetic())
            .flat_map(char::to_lowercase)
            .collect();
        let slot = match key.as_str() {
            "speedrpm" | "speed" | "n" | "nrpm" | "rpm" | "speedmin" => &mut speed,
            "torquenm" | "torque" | "t" | "tnm" | "dragtorque" | "dragtorquenm" => &mut torque,
            "weight" | "w" => &mut weight,
            other if (other.starts_with("torque") && other.ends_with("nmm")) || other == "tnmm" => {
                return Err(format!(
                    "column `{cell}` is in N·mm; give the torque in N·m (divide by 1000)"
                ))
            }
            _ => {
                return Err(format!(
                    "the header's `{cell}` is not a column this reads; the columns are {ACCEPTED}"
                ))
            }
        };
        if slot.replace(k).is_some() {
            return Err(format!("the header names `{cell}`'s quantity twice"));
        }
    }
    match (speed, torque) {
        (Some(speed), Some(torque)) => Ok(Columns {
            count: cells.len(),
            speed,
            torque,
            weight,
        }),
        _ => Err(format!(
            "the header must name a speed and a torque column; the columns are {ACCEPTED}"
        )),
    }
}

impl CalibrationJobRequest {
    /// The fitter's error with its paths as the body names them: `parameters[j]…` is
    /// `parameters.<name>…` (the `.name` of an entry is the entry itself), and the search
    /// options (`options.local_starts`) are top-level fields.
    fn body_field(&self, error: &wetclutch_calibrate::FieldError) -> FieldError {
        let mut field = error
            .field
            .strip_prefix("options.")
            .unwrap_or(&error.field)
            .to_string();
        let mut message = error.message.clone();
        for (j, spec) in self.parameters.iter().enumerate() {
            let named = format!("parameters.{}", spec.name);
            let indexed = format!("parameters[{j}]");
            if field == format!("{indexed}.name") {
                field = named.clone();
            } else if let Some(tail) = field.strip_prefix(&indexed) {
                field = format!("{named}{tail}");
            }
            message = message.replace(&indexed, &named);
        }
        FieldError::new(field, message)
    }

    /// The count limits of the experiments and their points.
    fn size_errors(&self) -> Vec<FieldError> {
        let mut errors = Vec::new();
        if self.experiments.len() > MAX_EXPERIMENTS {
            errors.push(FieldError::new(
                "experiments",
                format!("at most {MAX_EXPERIMENTS} measured curves"),
            ));
        }
        for (k, e) in self.experiments.iter().enumerate() {
            if e.measurements.len() > MAX_POINTS {
                errors.push(FieldError::new(
                    format!("experiments[{k}].measurements"),
                    format!("at most {MAX_POINTS} points, got {}", e.measurements.len()),
                ));
            }
        }
        errors
    }
}

/// `design` with `values` (fitted parameters in their units) written into its fields: the
/// stored design of a calibration. The viscosity factor multiplies the viscosity the design
/// had at its temperature and fixes the result as `oil.viscosity_pa_s`.
pub fn fitted_design_spec(design: &DesignSpec, values: &[(Parameter, f64)]) -> DesignSpec {
    let mut fitted = design.clone();
    for &(parameter, value) in values {
        match parameter {
            Parameter::PumpCoefficient => fitted.model.pump_coefficient = value,
            Parameter::WobbleMrad => fitted.dynamics.wobble_mrad = value,
            Parameter::FrictionCoefficient => fitted.dynamics.friction_coefficient = value,
            Parameter::ContactAngleDeg => fitted.oil.contact_angle_deg = value,
            Parameter::ViscosityFactor => {
                fitted.oil.viscosity_pa_s = Some(design.engine_oil().viscosity_pa_s * value)
            }
        }
    }
    fitted
}

impl JobRequest for CalibrationJobRequest {
    const KIND: JobKind = JobKind::Calibration;
    type Plan = CalibrationRequest;

    /// The first stored design among the experiments.
    fn design_id(&self) -> Option<&str> {
        self.experiments.iter().find_map(|e| e.design_id.as_deref())
    }

    fn settings_errors(&self) -> Vec<FieldError> {
        let mut errors = self.settings.validate();
        errors.extend(self.size_errors());
        errors
    }

    /// The settings' and sizes' limits, each experiment's design (schema, grid budget over its
    /// points and plotted curve, the engine's verdict) and the fitter's checks of points,
    /// parameters and bounds, all reported together.
    fn prepare(&self) -> Result<CalibrationRequest, Vec<FieldError>> {
        let mut errors = self.settings_errors();
        let mut experiments = Vec::with_capacity(self.experiments.len());
        for (k, e) in self.experiments.iter().enumerate() {
            let path = format!("experiments[{k}]");
            let design = match e.design.engine_design() {
                Ok(design) => {
                    let points = e.measurements.len() + self.settings.curve_points as usize;
                    let checks =
                        check_grid_budget(&e.design, points).and_then(|()| engine_verdict(&design));
                    if let Err(error) = checks {
                        errors.push(error.prefixed(&path));
                    }
                    design
                }
                Err(design_errors) => {
                    errors.extend(design_errors.into_iter().map(|e| e.prefixed(&path)));
                    // The fitter's checks of the points still run, on a design it accepts.
                    Design::default()
                }
            };
            experiments.push(Experiment {
                design,
                measurements: e
                    .measurements
                    .iter()
                    .copied()
                    .map(Measurement::from)
                    .collect(),
            });
        }
        let request = CalibrationRequest {
            experiments,
            parameters: self.parameters.clone(),
            options: self.settings.options(),
        };
        if let Err(e) = wetclutch_calibrate::validate(&request) {
            for error in e.field_errors().iter().map(|f| self.body_field(f)) {
                // A setting beyond its budget is already named; the fitter's own bound on it
                // (at least 1) would say the same again.
                if !errors.iter().any(|known| known.field == error.field) {
                    errors.push(error);
                }
            }
        }
        if errors.is_empty() {
            Ok(request)
        } else {
            Err(errors)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_with_and_without_header_and_weights() {
        let with =
            parse_measurements_csv("speed_rpm,torque_nm,weight\n100, 2.5, 1\n\n200,3,0\n").unwrap();
        assert_eq!(
            with,
            [
                MeasurementSpec {
                    speed_rpm: 100.0,
                    torque_nm: 2.5,
                    weight: Some(1.0)
                },
                MeasurementSpec {
                    speed_rpm: 200.0,
                    torque_nm: 3.0,
                    weight: Some(0.0)
                },
            ]
        );
        let without = parse_measurements_csv("100,2.5\n200,3").unwrap();
        assert_eq!(without.len(), 2);
        assert_eq!(without[1].weight, None);
    }

    #[test]
    fn csv_errors_name_the_line() {
        let e = parse_measurements_csv("speed_rpm,torque_nm\n100,2\n200,lots\n").unwrap_err();
        assert!(
            e.message.starts_with("line 3: torque_nm `lots`"),
            "{}",
            e.message
        );
        let e = parse_measurements_csv("100\n").unwrap_err();
        assert!(e.message.contains("line 1"), "{}", e.message);
        let e = parse_measurements_csv("speed_rpm,pressure\n").unwrap_err();
        assert!(e.message.contains("header"), "{}", e.message);
    }

    #[test]
    fn semicolons_and_tabs_with_decimal_commas_read_like_commas() {
        let comma = parse_measurements_csv("speed_rpm,torque_nm\n100,2.5\n200,3.25\n").unwrap();
        for text in [
            "speed_rpm;torque_nm\n100;2,5\n200;3,25\n",
            "speed_rpm\ttorque_nm\n100\t2.5\n200\t3,25\n",
            "Speed [rpm];Torque [N·m]\r\n100;2,5\r\n200;3,25\r\n",
            "\"n (rpm)\",\"T (Nm)\"\n100,2.5\n200,3.25\n",
        ] {
            assert_eq!(parse_measurements_csv(text).unwrap(), comma, "{text:?}");
        }
    }

    #[test]
    fn a_header_may_order_the_columns() {
        let got = parse_measurements_csv("weight;torque;speed\n0,5;2;100\n").unwrap();
        assert_eq!(
            got,
            [MeasurementSpec {
                speed_rpm: 100.0,
                torque_nm: 2.0,
                weight: Some(0.5)
            }]
        );
    }

    #[test]
    fn unreadable_csvs_name_the_problem() {
        let e = parse_measurements_csv("speed;torque [N·mm]\n100;2500\n").unwrap_err();
        assert!(e.message.contains("N·mm"), "{}", e.message);
        assert!(e.message.contains("divide by 1000"), "{}", e.message);
        let e = parse_measurements_csv("speed_rpm;torque_nm\n100;2\n200 3\n").unwrap_err();
        assert_eq!(
            e.message,
            "line 3: expected 2 values (speed_rpm;torque_nm) separated by `;`, got 1 in `200 3`"
        );
        let e = parse_measurements_csv("rpm,pressure\n").unwrap_err();
        assert!(
            e.message.starts_with("line 1: the header's `pressure`"),
            "{}",
            e.message
        );
    }

    #[test]
    fn repeated_parameter_names_survive_parsing() {
        let body: CalibrationRequestBody = serde_json::from_str(
            r#"{"experiments": [], "parameters": {"wobble_mrad": {}, "wobble_mrad": {"start": 5}}}"#,
        )
        .unwrap();
        let names: Vec<&str> = body.parameters.0.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["wobble_mrad", "wobble_mrad"]);
        assert_eq!(body.parameters.0[1].1.start, Some(5.0));
    }

    #[test]
    fn fitted_design_spec_converts_like_the_fitter() {
        let base = Preset::Spiral70.design();
        let values = [
            (Parameter::PumpCoefficient, 0.09),
            (Parameter::WobbleMrad, 6.0),
            (Parameter::FrictionCoefficient, 0.2),
            (Parameter::ContactAngleDeg, 45.0),
            (Parameter::ViscosityFactor, 1.3),
        ];
        let engine = fitted_design_spec(&base, &values).engine_design().unwrap();
        let expected = wetclutch_calibrate::apply_all(&base.engine_design().unwrap(), &values);
        assert_eq!(
            engine.model.pump_coefficient,
            expected.model.pump_coefficient
        );
        assert_eq!(
            engine.dynamics.friction_coefficient,
            expected.dynamics.friction_coefficient
        );
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        assert!(close(
            engine.dynamics.wobble_rad,
            expected.dynamics.wobble_rad
        ));
        assert!(close(
            engine.oil.contact_angle_rad,
            expected.oil.contact_angle_rad
        ));
        assert!(close(
            engine.oil.viscosity_pa_s,
            expected.oil.viscosity_pa_s
        ));
        assert_eq!(engine.oil.density_kg_m3, expected.oil.density_kg_m3);
    }
}
