//! Tolerance-study requests (docs/model.md §10, issue 23): the body of
//! `POST /v1/tolerance-studies`, the stored, normalised request a `tolerance_study` job runs, and
//! the one path from it to the executor's inputs ([`ToleranceStudyJobRequest::prepare`]).
//!
//! Each input is a design field with a distribution around the design's own value. The
//! distributions are the library's ([`wetclutch_tolerance::Distribution`]); what is decided
//! here is the service's side: which fields may vary ([`Input`]), the valid range each is held
//! to (the design validator's, [`Input::range`]), and the sample budget.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_engine::Design;
use wetclutch_tolerance::Distribution;

use super::ranges::{self, Scope};
use super::source::ResolvedDesign;
use super::validate::check_grid_budget;
use super::{
    engine_verdict, DesignPatch, DesignSpec, FieldError, JobKind, JobRequest, Preset, SpeedSpec,
};

/// Samples of a study when the request gives none.
pub const DEFAULT_SAMPLES: u32 = 256;
/// The most samples a study may draw (§10).
pub const MAX_SAMPLES: u32 = 4096;
/// The seed of a request that gives none: the same request always gives the same numbers.
pub const DEFAULT_SEED: u64 = 23;
/// The largest number of speed points a study may evaluate: its sweeps (the samples, or
/// samples × (factors + 2) with sensitivity, plus the nominal sweep) times its speeds. 4096
/// samples of the default 60-speed grid (245 820 points) fit; so does a sensitivity study of
/// 256 samples over 14 factors (245 820 points too).
pub const MAX_STUDY_SPEED_POINTS: usize = 250_000;
/// A lognormal input is truncated to its quantiles [p, 1 − p] with this p (4.75 σ_log either
/// side of the median): an untruncated lognormal reaches +∞, which no input's range holds.
/// The truncated tails' mass (2·10⁻⁶) is below what 4096 samples can resolve.
pub const LOGNORMAL_TAIL: f64 = 1e-6;

/// `POST /v1/tolerance-studies`: a design (inline, stored or preset, as for a sweep), its speeds
/// (as for a sweep: default 100…6000 rpm in 100 rpm steps), and the distributions of the
/// inputs that vary (docs/model.md §10).
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ToleranceStudyRequestBody {
    /// Design fields laid over the base (`design_id`, `preset` or the reference design).
    #[schema(value_type = Option<DesignSpec>)]
    pub design: Option<DesignPatch>,
    /// Id of a stored design (the base of `design`; not with `preset`).
    pub design_id: Option<String>,
    /// A preset (the base of `design`; not with `design_id`).
    pub preset: Option<Preset>,
    /// First speed of the range [rpm].
    pub from_rpm: Option<f64>,
    /// Last speed of the range [rpm], included when on the grid.
    pub to_rpm: Option<f64>,
    /// Step of the range [rpm].
    pub step_rpm: Option<f64>,
    /// Explicit speeds [rpm] instead of a range.
    pub speeds_rpm: Option<Vec<f64>>,
    /// The inputs that vary, keyed by the design field's path: `geometry.clearance_mm` (common
    /// mode: every gap moved by the same offset), `geometry.clearances_mm` (every gap on its own,
    /// around its own nominal), `dynamics.wobble_mrad`, `operation.supply_flow_l_min`,
    /// `oil.temperature_c`, `model.pump_coefficient`, `oil.contact_angle_deg`,
    /// `dynamics.friction_coefficient`, `oil.surface_tension_n_m`. At least one.
    #[serde(default)]
    #[schema(value_type = Object)]
    pub inputs: BTreeMap<String, DistributionSpec>,
    /// Number of samples (default 256, at most 4096; a power of two with `sobol`).
    pub samples: Option<u32>,
    /// How the unit sample is drawn (default `sobol`).
    pub method: Option<SamplingMethod>,
    /// Seed of the scrambling, the random draws and the bootstrap (default 23).
    pub seed: Option<u64>,
    /// Also compute first-order and total Sobol' indices (N·(factors + 2) sweeps; default false).
    pub sensitivity: Option<bool>,
}

/// An input's distribution as sent (docs/model.md §10). A missing `mean` or `median` is the
/// design's value (for `geometry.clearances_mm`, each gap's own).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(tag = "distribution", rename_all = "snake_case", deny_unknown_fields)]
pub enum DistributionSpec {
    /// Normal, truncated to the input's valid range.
    Normal {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mean: Option<f64>,
        sd: f64,
    },
    Uniform {
        low: f64,
        high: f64,
    },
    Triangular {
        low: f64,
        mode: f64,
        high: f64,
    },
    /// Lognormal, truncated to its quantiles [1e-6, 1 − 1e-6].
    Lognormal {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        median: Option<f64>,
        sigma_log: f64,
    },
}

/// How the unit sample is drawn: a scrambled Sobol' sequence (randomised QMC) or a seeded PRNG.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum SamplingMethod {
    #[default]
    Sobol,
    Random,
}

impl From<SamplingMethod> for wetclutch_tolerance::Method {
    fn from(m: SamplingMethod) -> Self {
        match m {
            SamplingMethod::Sobol => wetclutch_tolerance::Method::Sobol,
            SamplingMethod::Random => wetclutch_tolerance::Method::Random,
        }
    }
}

/// A design field a study may vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Input {
    /// `geometry.clearance_mm`: every gap moved together by one offset from its nominal.
    CommonClearance,
    /// `geometry.clearances_mm`: each gap drawn on its own around its nominal.
    GapClearances,
    Wobble,
    SupplyFlow,
    Temperature,
    PumpCoefficient,
    ContactAngle,
    FrictionCoefficient,
    SurfaceTension,
}

impl Input {
    /// Every input, in the order of the unit sample's columns and of the results.
    pub const ALL: [Input; 9] = [
        Input::CommonClearance,
        Input::GapClearances,
        Input::Wobble,
        Input::SupplyFlow,
        Input::Temperature,
        Input::PumpCoefficient,
        Input::ContactAngle,
        Input::FrictionCoefficient,
        Input::SurfaceTension,
    ];

    /// The key of `inputs`: the design field's path.
    pub fn path(self) -> &'static str {
        match self {
            Input::CommonClearance => "geometry.clearance_mm",
            Input::GapClearances => "geometry.clearances_mm",
            Input::Wobble => "dynamics.wobble_mrad",
            Input::SupplyFlow => "operation.supply_flow_l_min",
            Input::Temperature => "oil.temperature_c",
            Input::PumpCoefficient => "model.pump_coefficient",
            Input::ContactAngle => "oil.contact_angle_deg",
            Input::FrictionCoefficient => "dynamics.friction_coefficient",
            Input::SurfaceTension => "oil.surface_tension_n_m",
        }
    }

    pub fn from_path(path: &str) -> Option<Input> {
        Input::ALL.into_iter().find(|i| i.path() == path)
    }

    /// The range of values the design validator accepts for the field (a clearance's is
    /// every gap's), read from the one range table ([`super::ranges`]): a normal is truncated
    /// to it, any other distribution must lie in it. Every input's path has an entry (a test
    /// below holds each to the validator), so the lookup cannot fail.
    pub fn range(self) -> (f64, f64) {
        let r = ranges::find(Scope::Design, self.path());
        (r.min(), r.max())
    }

    /// The design's value of a scalar input (the common clearance's is h₀: the mean of the
    /// clearance list when there is one, docs/model.md §0).
    fn nominal(self, d: &DesignSpec) -> f64 {
        match self {
            Input::CommonClearance | Input::GapClearances => mean_clearance(d),
            Input::Wobble => d.dynamics.wobble_mrad,
            Input::SupplyFlow => d.operation.supply_flow_l_min,
            Input::Temperature => d.oil.temperature_c,
            Input::PumpCoefficient => d.model.pump_coefficient,
            Input::ContactAngle => d.oil.contact_angle_deg,
            Input::FrictionCoefficient => d.dynamics.friction_coefficient,
            Input::SurfaceTension => d.oil.surface_tension_n_m,
        }
    }

    /// Sets a scalar input other than the clearances.
    fn set(self, d: &mut DesignSpec, v: f64) {
        match self {
            Input::Wobble => d.dynamics.wobble_mrad = v,
            Input::SupplyFlow => d.operation.supply_flow_l_min = v,
            Input::Temperature => d.oil.temperature_c = v,
            Input::PumpCoefficient => d.model.pump_coefficient = v,
            Input::ContactAngle => d.oil.contact_angle_deg = v,
            Input::FrictionCoefficient => d.dynamics.friction_coefficient = v,
            Input::SurfaceTension => d.oil.surface_tension_n_m = v,
            Input::CommonClearance | Input::GapClearances => {}
        }
    }
}

/// h₀ of docs/model.md §0: the mean of the clearance list if given, else `clearance_mm` [mm].
fn mean_clearance(d: &DesignSpec) -> f64 {
    match &d.geometry.clearances_mm {
        Some(list) if !list.is_empty() => list.iter().sum::<f64>() / list.len() as f64,
        _ => d.geometry.clearance_mm,
    }
}

/// Each gap's nominal clearance [mm]: the list, or `clearance_mm` for every gap.
fn gap_clearances(d: &DesignSpec) -> Vec<f64> {
    match &d.geometry.clearances_mm {
        Some(list) => list.clone(),
        None => vec![d.geometry.clearance_mm; 2 * d.geometry.friction_plates as usize],
    }
}

/// The stored, normalised request of a tolerance study: the resolved design, where it came
/// from, the speeds as requested, and the study's settings with their defaults filled in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToleranceStudyJobRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    pub design: DesignSpec,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_rpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to_rpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_rpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds_rpm: Option<Vec<f64>>,
    pub inputs: BTreeMap<String, DistributionSpec>,
    pub samples: u32,
    pub method: SamplingMethod,
    pub seed: u64,
    pub sensitivity: bool,
}

impl ToleranceStudyRequestBody {
    /// The stored request for this body on its resolved design.
    pub fn normalise(self, resolved: ResolvedDesign) -> ToleranceStudyJobRequest {
        ToleranceStudyJobRequest {
            preset: resolved.preset,
            design_id: resolved.design_id,
            design: resolved.design,
            from_rpm: self.from_rpm,
            to_rpm: self.to_rpm,
            step_rpm: self.step_rpm,
            speeds_rpm: self.speeds_rpm,
            inputs: self.inputs,
            samples: self.samples.unwrap_or(DEFAULT_SAMPLES),
            method: self.method.unwrap_or_default(),
            seed: self.seed.unwrap_or(DEFAULT_SEED),
            sensitivity: self.sensitivity.unwrap_or(false),
        }
    }
}

/// One varying input of a study: its distributions (one, or one per gap for
/// `geometry.clearances_mm`, each centred on the gap's own nominal) and the first column of the
/// unit sample they read.
#[derive(Debug, Clone)]
pub struct PlannedInput {
    pub input: Input,
    pub distributions: Vec<Distribution>,
    pub first_column: usize,
}

/// A factor of the sensitivity analysis: a name (an input's path, `geometry.clearances_mm[k]`
/// for one gap, `geometry.clearances_mm` for all gaps as a group) and its unit-sample columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Factor {
    pub name: String,
    pub columns: Vec<usize>,
}

/// What a tolerance-study job runs.
#[derive(Debug, Clone)]
pub struct TolerancePlan {
    /// The nominal design in user units (each sample is this with its inputs set).
    pub design: DesignSpec,
    /// The nominal design as the engine runs it.
    pub nominal: Design,
    pub speeds_rpm: Vec<f64>,
    pub inputs: Vec<PlannedInput>,
    /// Columns of the unit sample (one per scalar input, one per gap).
    pub dims: usize,
    pub samples: usize,
    pub method: SamplingMethod,
    pub seed: u64,
    /// The factors of the sensitivity analysis; `None` without it.
    pub factors: Option<Vec<Factor>>,
}

impl TolerancePlan {
    /// The name of each unit-sample column: the input's path, `geometry.clearances_mm[k]` for
    /// gap k (the CSV's input columns; the units are in the names).
    pub fn column_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.dims);
        for p in &self.inputs {
            if p.input == Input::GapClearances {
                names
                    .extend((0..p.distributions.len()).map(|k| format!("{}[{k}]", p.input.path())));
            } else {
                names.push(p.input.path().to_string());
            }
        }
        names
    }

    /// The inputs' values at a unit-sample row, in column order (each inverse CDF at its
    /// coordinate; a zero-width distribution gives its value exactly).
    pub fn values(&self, row: &[f64]) -> Vec<f64> {
        let mut values = Vec::with_capacity(self.dims);
        for p in &self.inputs {
            for (k, d) in p.distributions.iter().enumerate() {
                values.push(value_at(d, row[p.first_column + k]));
            }
        }
        values
    }

    /// The design of a sample with the inputs' `values` (in column order, from
    /// [`Self::values`]). A value equal to the design's own leaves the field as it is, bit for
    /// bit (and a clearance list is written only when some gap moves).
    pub fn sample_design(&self, values: &[f64]) -> DesignSpec {
        let mut d = self.design.clone();
        for p in &self.inputs {
            let v = &values[p.first_column..p.first_column + p.distributions.len()];
            match p.input {
                Input::CommonClearance => {
                    let offset = v[0] - mean_clearance(&self.design);
                    if let Some(list) = &mut d.geometry.clearances_mm {
                        if offset != 0.0 {
                            for h in list.iter_mut() {
                                *h += offset;
                            }
                        }
                    }
                    d.geometry.clearance_mm = if d.geometry.clearances_mm.is_some() {
                        self.design.geometry.clearance_mm + offset
                    } else {
                        v[0]
                    };
                }
                Input::GapClearances => {
                    let nominal = gap_clearances(&self.design);
                    if d.geometry.clearances_mm.is_some() || v != nominal.as_slice() {
                        d.geometry.clearances_mm = Some(v.to_vec());
                    }
                }
                other => other.set(&mut d, v[0]),
            }
        }
        d
    }
}

/// The inverse CDF of `d` at `u`, a lognormal's tails cut at [`LOGNORMAL_TAIL`].
fn value_at(d: &Distribution, u: f64) -> f64 {
    match d {
        Distribution::Lognormal { .. } => {
            d.inverse_cdf(LOGNORMAL_TAIL + (1.0 - 2.0 * LOGNORMAL_TAIL) * u)
        }
        _ => d.inverse_cdf(u),
    }
}

/// The values `d` can produce, as the study draws them (a lognormal's truncated).
fn drawn_support(d: &Distribution) -> (f64, f64) {
    match d {
        Distribution::Lognormal { .. } if d.fixed_value().is_none() => (
            d.inverse_cdf(LOGNORMAL_TAIL),
            d.inverse_cdf(1.0 - LOGNORMAL_TAIL),
        ),
        _ => d.support(),
    }
}

/// The library distribution of `spec` for a field whose design value is `nominal` and whose
/// valid range is `range`; for one gap of `geometry.clearances_mm`, `shift` moves the stated
/// distribution (given for a gap at h₀) to the gap's own nominal (its clearance − h₀; a
/// lognormal is scaled by the gap's clearance / h₀ instead, keeping its relative width).
fn library_distribution(
    spec: &DistributionSpec,
    nominal: f64,
    range: (f64, f64),
    shift: Option<(f64, f64)>,
) -> Distribution {
    let (offset, scale) = shift.unwrap_or((0.0, 1.0));
    let at = |x: f64| if offset == 0.0 { x } else { x + offset };
    match *spec {
        DistributionSpec::Normal { mean, sd } => Distribution::Normal {
            mean: mean.map_or(nominal, at),
            sd,
            low: range.0,
            high: range.1,
        },
        DistributionSpec::Uniform { low, high } => Distribution::Uniform {
            low: at(low),
            high: at(high),
        },
        DistributionSpec::Triangular { low, mode, high } => Distribution::Triangular {
            low: at(low),
            mode: at(mode),
            high: at(high),
        },
        DistributionSpec::Lognormal { median, sigma_log } => Distribution::Lognormal {
            median: median.map_or(nominal, |m| if scale == 1.0 { m } else { m * scale }),
            sigma_log,
        },
    }
}

/// The parameter of `spec` that lies outside `range` at the low or high end of the support.
fn range_error(spec: &DistributionSpec, low_out: bool) -> &'static str {
    match (spec, low_out) {
        (DistributionSpec::Normal { .. }, _) => "mean",
        (DistributionSpec::Lognormal { .. }, _) => "median",
        (_, true) => "low",
        (_, false) => "high",
    }
}

/// One distribution of an input: the nominal it is centred on, the (offset, scale) that moves
/// the stated distribution to it (a gap's), and how messages name it.
type Target = (f64, Option<(f64, f64)>, String);

/// Checks one input's distribution(s) and returns them, one per gap for the clearance list.
fn plan_input(
    input: Input,
    spec: &DistributionSpec,
    design: &DesignSpec,
    errors: &mut Vec<FieldError>,
) -> Option<Vec<Distribution>> {
    let field = format!("inputs.{}", input.path());
    let range = input.range();
    let h0 = mean_clearance(design);
    // Per distribution to build: the field's nominal, the shift to it, how messages name it.
    let targets: Vec<Target> = if input == Input::GapClearances {
        gap_clearances(design)
            .into_iter()
            .enumerate()
            .map(|(k, h)| {
                (
                    h,
                    Some((h - h0, h / h0)),
                    format!(" (gap {k}, nominal {h} mm)"),
                )
            })
            .collect()
    } else {
        vec![(input.nominal(design), None, String::new())]
    };
    let before = errors.len();
    let mut out = Vec::with_capacity(targets.len());
    for (nominal, shift, which) in targets {
        let d = library_distribution(spec, nominal, range, shift);
        // A normal's mean first: outside the range, the truncation interval is what the
        // library would blame, and the request has no such parameter.
        if let Distribution::Normal { mean, .. } = d {
            if !(range.0..=range.1).contains(&mean) {
                errors.push(FieldError::new(
                    format!("{field}.mean"),
                    format!(
                        "{mean}{which} is outside the input's valid range [{}, {}]",
                        range.0, range.1
                    ),
                ));
                break;
            }
        }
        if let Err(e) = d.validate() {
            errors.push(FieldError::new(
                format!("{field}.{}", e.parameter),
                e.message,
            ));
            break;
        }
        let (lo, hi) = drawn_support(&d);
        if lo < range.0 || hi > range.1 {
            errors.push(FieldError::new(
                format!("{field}.{}", range_error(spec, lo < range.0)),
                format!(
                    "the distribution reaches [{lo}, {hi}]{which}, outside the input's valid range [{}, {}]",
                    range.0, range.1
                ),
            ));
            break;
        }
        out.push(d);
    }
    (errors.len() == before).then_some(out)
}

/// Samples, method and budget: the settings' errors.
fn sampling_errors(samples: u32, method: SamplingMethod, errors: &mut Vec<FieldError>) {
    if samples < 2 {
        errors.push(FieldError::new("samples", "must be at least 2"));
    } else if samples > MAX_SAMPLES {
        errors.push(FieldError::new(
            "samples",
            format!("must be at most {MAX_SAMPLES}"),
        ));
    } else if method == SamplingMethod::Sobol && !samples.is_power_of_two() {
        errors.push(FieldError::new(
            "samples",
            format!(
                "must be a power of two with method `sobol` (e.g. {} or {}); or use method `random`",
                samples.next_power_of_two() / 2,
                samples.next_power_of_two()
            ),
        ));
    }
}

impl ToleranceStudyJobRequest {
    pub fn speed_spec(&self) -> Result<SpeedSpec, Vec<FieldError>> {
        SpeedSpec::from_parts(
            self.from_rpm,
            self.to_rpm,
            self.step_rpm,
            self.speeds_rpm.as_deref(),
        )
    }

    /// The inputs in column order with their distributions, and every error of `inputs`.
    fn planned_inputs(&self) -> Result<(Vec<PlannedInput>, usize), Vec<FieldError>> {
        let mut errors = Vec::new();
        if self.inputs.is_empty() {
            errors.push(FieldError::new(
                "inputs",
                "must name at least one input (e.g. `oil.temperature_c`)",
            ));
        }
        for key in self.inputs.keys() {
            if Input::from_path(key).is_none() {
                let known: Vec<&str> = Input::ALL.iter().map(|i| i.path()).collect();
                errors.push(FieldError::new(
                    format!("inputs.{key}"),
                    format!("unknown input; the inputs are {}", known.join(", ")),
                ));
            }
        }
        let common = Input::CommonClearance.path();
        let gaps = Input::GapClearances.path();
        if self.inputs.contains_key(common) && self.inputs.contains_key(gaps) {
            errors.push(FieldError::new(
                format!("inputs.{gaps}"),
                format!("give either {common} (every gap moved together) or {gaps} (each gap on its own), not both"),
            ));
        }
        let mut planned = Vec::new();
        let mut column = 0;
        for input in Input::ALL {
            let Some(spec) = self.inputs.get(input.path()) else {
                continue;
            };
            if let Some(distributions) = plan_input(input, spec, &self.design, &mut errors) {
                let width = distributions.len();
                planned.push(PlannedInput {
                    input,
                    distributions,
                    first_column: column,
                });
                column += width;
            }
        }
        if errors.is_empty() {
            Ok((planned, column))
        } else {
            Err(errors)
        }
    }
}

/// The sensitivity factors of `inputs`: each input, each gap of the clearance list on its own,
/// and the gaps together as the group `geometry.clearances_mm`.
fn factors(inputs: &[PlannedInput]) -> Vec<Factor> {
    let mut out = Vec::new();
    for p in inputs {
        let columns: Vec<usize> =
            (p.first_column..p.first_column + p.distributions.len()).collect();
        if p.input == Input::GapClearances {
            for (k, &c) in columns.iter().enumerate() {
                out.push(Factor {
                    name: format!("{}[{k}]", p.input.path()),
                    columns: vec![c],
                });
            }
        }
        out.push(Factor {
            name: p.input.path().to_string(),
            columns,
        });
    }
    out
}

/// The sweeps a study runs besides the nominal one: N, or N·(factors + 2) with sensitivity
/// (Saltelli's A, B and one A_B per factor).
pub fn study_sweeps(samples: usize, factors: Option<usize>) -> usize {
    match factors {
        Some(f) => samples.saturating_mul(f + 2),
        None => samples,
    }
}

impl JobRequest for ToleranceStudyJobRequest {
    const KIND: JobKind = JobKind::ToleranceStudy;
    type Plan = TolerancePlan;

    fn design_id(&self) -> Option<&str> {
        self.design_id.as_deref()
    }

    fn settings_errors(&self) -> Vec<FieldError> {
        let mut errors = self.speed_spec().err().unwrap_or_default();
        sampling_errors(self.samples, self.method, &mut errors);
        if self.inputs.is_empty() {
            errors.push(FieldError::new("inputs", "must name at least one input"));
        }
        errors
    }

    /// The design's, the speeds', the settings' and the inputs' errors together, then the
    /// budgets (each sweep's grid, the study's speed points), then the engine's verdict on the
    /// nominal design.
    fn prepare(&self) -> Result<TolerancePlan, Vec<FieldError>> {
        let mut errors = Vec::new();
        let design = self
            .design
            .engine_design()
            .map_err(|e| errors.extend(e))
            .ok();
        let speeds = self
            .speed_spec()
            .map_err(|e| errors.extend(e))
            .ok()
            .map(|s| s.speeds());
        sampling_errors(self.samples, self.method, &mut errors);
        let inputs = match design {
            // Inputs are checked against a valid design only (they are centred on its values).
            Some(_) => self.planned_inputs().map_err(|e| errors.extend(e)).ok(),
            None => None,
        };
        let (Some(design), Some(speeds), Some((inputs, dims)), true) =
            (design, speeds, inputs, errors.is_empty())
        else {
            return Err(errors);
        };
        check_grid_budget(&self.design, speeds.len()).map_err(|e| vec![e])?;
        let factors = self.sensitivity.then(|| factors(&inputs));
        let samples = self.samples as usize;
        let sweeps = study_sweeps(samples, factors.as_ref().map(Vec::len)) + 1;
        let points = sweeps.saturating_mul(speeds.len());
        if points > MAX_STUDY_SPEED_POINTS {
            return Err(vec![FieldError::new(
                "samples",
                format!(
                    "{sweeps} sweeps × {} speeds is {points} speed points; the limit is {MAX_STUDY_SPEED_POINTS} (use fewer samples, speeds or inputs, or no sensitivity)",
                    speeds.len()
                ),
            )]);
        }
        engine_verdict(&design).map_err(|e| vec![e])?;
        Ok(TolerancePlan {
            design: self.design.clone(),
            nominal: design,
            speeds_rpm: speeds,
            inputs,
            dims,
            samples,
            method: self.method,
            seed: self.seed,
            factors,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(
        inputs: &[(&str, DistributionSpec)],
        design: DesignSpec,
    ) -> ToleranceStudyJobRequest {
        ToleranceStudyJobRequest {
            preset: None,
            design_id: None,
            design,
            from_rpm: None,
            to_rpm: None,
            step_rpm: None,
            speeds_rpm: Some(vec![500.0, 1000.0]),
            inputs: inputs
                .iter()
                .map(|(k, d)| (k.to_string(), d.clone()))
                .collect(),
            samples: 16,
            method: SamplingMethod::Sobol,
            seed: DEFAULT_SEED,
            sensitivity: false,
        }
    }

    /// Sets a scalar input's field, as a sample does.
    fn with_value(input: Input, v: f64) -> DesignSpec {
        let mut d = DesignSpec::default();
        match input {
            Input::CommonClearance => d.geometry.clearance_mm = v,
            Input::GapClearances => d.geometry.clearances_mm = Some(vec![v; 4]),
            other => other.set(&mut d, v),
        }
        d
    }

    #[test]
    fn each_inputs_range_is_the_design_validators() {
        for input in Input::ALL {
            let (low, high) = input.range();
            for v in [low, high] {
                assert!(
                    with_value(input, v).validate().is_ok(),
                    "{} = {v}",
                    input.path()
                );
            }
            // Just across each bound, the validator names the field (a list item for the gaps).
            for v in [low - low.abs().max(1e-9) * 1e-6, high * (1.0 + 1e-9)] {
                let errors = with_value(input, v).validate().unwrap_err();
                assert!(
                    errors.iter().any(|e| e.field.starts_with(input.path())),
                    "{} = {v}: {errors:?}",
                    input.path()
                );
            }
        }
    }

    #[test]
    fn zero_width_inputs_leave_the_design_bit_for_bit() {
        let mut design = DesignSpec::default();
        design.oil.temperature_c = 0.1 + 0.2; // not a round number
        let zero = DistributionSpec::Normal {
            mean: None,
            sd: 0.0,
        };
        for (inputs, design) in [
            (
                vec![
                    ("geometry.clearance_mm", zero.clone()),
                    ("oil.temperature_c", zero.clone()),
                ],
                design.clone(),
            ),
            (
                vec![("geometry.clearances_mm", zero.clone())],
                design.clone(),
            ),
            (
                vec![("geometry.clearance_mm", zero.clone())],
                DesignSpec {
                    geometry: super::super::GeometrySpec {
                        clearances_mm: Some(vec![0.1, 0.2, 0.3, 0.7]),
                        ..Default::default()
                    },
                    ..design.clone()
                },
            ),
        ] {
            let plan = request(&inputs, design.clone()).prepare().unwrap();
            for u in [0.01, 0.5, 0.99] {
                let values = plan.values(&vec![u; plan.dims]);
                assert_eq!(plan.sample_design(&values), design, "{inputs:?}");
            }
        }
    }

    #[test]
    fn gaps_move_around_their_own_nominal_and_the_common_mode_moves_them_together() {
        let mut design = DesignSpec::default();
        design.geometry.clearances_mm = Some(vec![0.18, 0.2, 0.2, 0.22]);
        // h₀ = 0.2: a uniform on [0.19, 0.21] is ±0.01 mm around each gap.
        let uniform = DistributionSpec::Uniform {
            low: 0.19,
            high: 0.21,
        };
        let plan = request(
            &[("geometry.clearances_mm", uniform.clone())],
            design.clone(),
        )
        .prepare()
        .unwrap();
        assert_eq!(plan.dims, 4);
        let values = plan.values(&[0.0, 0.25, 0.5, 1.0]);
        let expected = [0.17, 0.195, 0.2, 0.23];
        for (v, e) in values.iter().zip(expected) {
            assert!((v - e).abs() < 1e-12, "{values:?}");
        }
        assert_eq!(
            plan.sample_design(&values)
                .geometry
                .clearances_mm
                .as_deref(),
            Some(values.as_slice())
        );
        let plan = request(&[("geometry.clearance_mm", uniform)], design)
            .prepare()
            .unwrap();
        assert_eq!(plan.dims, 1);
        let d = plan.sample_design(&[0.21]);
        let gaps = d.geometry.clearances_mm.unwrap();
        for (g, e) in gaps.iter().zip([0.19, 0.21, 0.21, 0.23]) {
            assert!((g - e).abs() < 1e-12, "{gaps:?}");
        }
    }

    #[test]
    fn a_normal_is_truncated_to_the_inputs_range() {
        let spec = DistributionSpec::Normal {
            mean: Some(1.0),
            sd: 5.0,
        };
        let plan = request(&[("dynamics.wobble_mrad", spec)], DesignSpec::default())
            .prepare()
            .unwrap();
        for u in [1e-12, 0.01, 0.3] {
            let v = plan.values(&[u])[0];
            assert!((0.0..=1000.0).contains(&v), "{v} at {u}");
        }
    }

    #[test]
    fn sensitivity_factors_are_the_inputs_each_gap_and_the_gap_group() {
        let mut r = request(
            &[
                (
                    "geometry.clearances_mm",
                    DistributionSpec::Normal {
                        mean: None,
                        sd: 0.01,
                    },
                ),
                (
                    "oil.temperature_c",
                    DistributionSpec::Normal {
                        mean: None,
                        sd: 2.0,
                    },
                ),
            ],
            DesignSpec::default(),
        );
        r.sensitivity = true;
        let plan = r.prepare().unwrap();
        let names: Vec<String> = plan.factors.unwrap().into_iter().map(|f| f.name).collect();
        assert_eq!(
            names,
            [
                "geometry.clearances_mm[0]",
                "geometry.clearances_mm[1]",
                "geometry.clearances_mm[2]",
                "geometry.clearances_mm[3]",
                "geometry.clearances_mm",
                "oil.temperature_c"
            ]
        );
        assert_eq!(study_sweeps(16, Some(6)), 16 * 8);
    }
}
