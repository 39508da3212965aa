//! Tolerance-study requests (docs/model.md §10, issue 23): the body of
//! `POST /v1/tolerance-studies`, the stored, normalised request a `tolerance_study` job runs, and
//! the one path from it to the executor's inputs ([`ToleranceStudyJobRequest::prepare`]).
//!
//! Each input is a design field with a distribution around the design's own value. The
//! distributions are the library's ([`wetclutch_tolerance::Distribution`]); what is decided
//! here is the service's side: which fields may vary ([`Input`]), the valid range each is held
//! to (the design validator's, [`Input::range`]), and the sample budget.

use std::collections::BTreeMap;

use super::source::ResolvedDesign;
use super::tolerances::{
    column_names, plan_inputs, sample_design, values_at, DistributionSpec, Input, PlannedInput,
};
use super::validate::check_grid_budget;
use super::{
    engine_verdict, DesignPatch, DesignSpec, FieldError, JobKind, JobRequest, Preset, SpeedSpec,
};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_engine::Design;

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
    /// The name of each unit-sample column (the CSV's input columns; [`column_names`]).
    pub fn column_names(&self) -> Vec<String> {
        column_names(&self.inputs, self.dims)
    }

    /// The inputs' values at a unit-sample row, in column order ([`values_at`]).
    pub fn values(&self, row: &[f64]) -> Vec<f64> {
        values_at(&self.inputs, self.dims, row)
    }

    /// The design of a sample with the inputs' `values` ([`sample_design`]).
    pub fn sample_design(&self, values: &[f64]) -> DesignSpec {
        sample_design(&self.design, &self.inputs, values)
    }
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
        plan_inputs(&self.inputs, &self.design, "inputs")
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
