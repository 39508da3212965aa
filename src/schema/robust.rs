//! Robust optimisation requests (docs/model.md §10, issue 23 item 3): the `tolerances` of an
//! optimisation (the same inputs and distributions as a tolerance study's `inputs`, parsed by
//! [`super::tolerances`]), the statistic of each objective, the chance constraint, their
//! checks, and the sample bases the pipeline evaluates every candidate on.
//!
//! Common random numbers: the unit sample is one scrambled Sobol' sample seeded by the
//! request's seed, drawn once; each row becomes a base design with the row's inputs, and every
//! candidate is evaluated on those bases with its own grooves.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_engine::Design;
use wetclutch_groove::{Mode, Objective, Robustness, Statistic, Strategy};
use wetclutch_tolerance::{unit_sample, Method};

use super::optimization::OptimizationSettings;
use super::tolerances::{plan_inputs, sample_design, values_at, DistributionSpec, PlannedInput};
use super::{DesignSpec, FieldError};

/// Sample points per candidate when the request gives none (docs/model.md §10).
pub const DEFAULT_SEARCH_SAMPLES: u32 = 32;
/// The most sample points per candidate: each multiplies the run's true-model cost.
pub const MAX_SEARCH_SAMPLES: u32 = 256;
/// Sample points of each verified front design's full study when the request gives none.
pub const DEFAULT_STUDY_SAMPLES: u32 = 256;
/// The most sample points of a front design's study (a tolerance study's limit).
pub const MAX_STUDY_SAMPLES: u32 = super::tolerance_study::MAX_SAMPLES;
/// The largest robust budget: candidates × samples × speeds, where the candidates are the
/// true-model evaluations a run's stages ask for (surrogate mode: its Latin-hypercube samples
/// and one population of verified designs per stage; direct mode: population times one more
/// than the generations, per stage), the samples those of the search plus each front design's
/// study, and the speeds the reporting grid's. The default robust run (surrogate, sequential, 150 samples,
/// population 100, 32 + 256 samples, 50 speeds) is 2·250·32·50 + 2·100·256·50 = 3 360 000.
pub const MAX_ROBUST_SPEED_POINTS: u64 = 5_000_000;

/// The tolerances of a robust optimisation, every default filled in (the stored request).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TolerancesSettings {
    /// The inputs that vary, as a tolerance study's `inputs`.
    #[schema(value_type = Object)]
    pub inputs: BTreeMap<String, DistributionSpec>,
    /// Sample points every candidate is evaluated on (common random numbers).
    pub samples: u32,
    /// Sample points of each verified front design's full study.
    pub study_samples: u32,
}

/// `n` must be a power of two in [2, max] (a Sobol' sample's size).
fn sample_count_error(field: &str, n: u32, max: u32) -> Option<FieldError> {
    (n < 2 || n > max || !n.is_power_of_two()).then(|| {
        FieldError::new(
            field,
            format!("must be a power of two from 2 to {max} (a Sobol' sample), got {n}"),
        )
    })
}

impl OptimizationSettings {
    /// The statistic of each objective, in the run's order (`nominal` where none is named).
    pub fn statistics(&self) -> Vec<Statistic> {
        self.objectives
            .names
            .iter()
            .map(|o| {
                self.objectives
                    .statistics
                    .get(o.name())
                    .copied()
                    .unwrap_or_default()
            })
            .collect()
    }

    /// The robust settings' errors: statistics and the chance constraint need `tolerances`, a
    /// statistic names one of the run's objectives, the probability lies in (0, 1) on a
    /// sustained limit that is on, the sample counts are Sobol' sizes, and the budget.
    pub fn robust_errors(&self, errors: &mut Vec<FieldError>) {
        let tolerances = self.tolerances.as_ref();
        for (name, statistic) in &self.objectives.statistics {
            let field = format!("objectives.statistics.{name}");
            match Objective::from_name(name) {
                Some(o) if self.objectives.names.contains(&o) => {}
                _ => errors.push(FieldError::new(&field, "names none of objectives.names")),
            }
            if *statistic != Statistic::Nominal && tolerances.is_none() {
                errors.push(FieldError::new(
                    &field,
                    "a statistic over the tolerances needs `tolerances` (the inputs that vary)",
                ));
            }
        }
        if let Some(p) = self.constraints.rubbing_probability_max {
            let field = "constraints.rubbing_probability_max";
            if !(p > 0.0 && p < 1.0) {
                errors.push(FieldError::new(
                    field,
                    format!("must be a probability strictly between 0 and 1, got {p}"),
                ));
            }
            if tolerances.is_none() {
                errors.push(FieldError::new(
                    field,
                    "a chance constraint needs `tolerances` (the inputs that vary)",
                ));
            }
            if self.constraints.sustained_rubbing_min_rpm.0
                == super::optimization::BaseDesignLimit::Off
            {
                errors.push(FieldError::new(
                    field,
                    "needs a sustained-rubbing limit (constraints.sustained_rubbing_min_rpm is null)",
                ));
            }
        }
        let Some(t) = tolerances else { return };
        let before = errors.len();
        errors.extend(sample_count_error(
            "tolerances_samples",
            t.samples,
            MAX_SEARCH_SAMPLES,
        ));
        errors.extend(sample_count_error(
            "tolerances_study_samples",
            t.study_samples,
            MAX_STUDY_SAMPLES,
        ));
        if errors.len() == before {
            let points = self.robust_speed_points();
            if points > MAX_ROBUST_SPEED_POINTS {
                errors.push(FieldError::new(
                    "tolerances_samples",
                    format!(
                        "robust budget exceeded: candidates × samples × speeds is {points} speed points, \
                         the limit is {MAX_ROBUST_SPEED_POINTS} (use fewer samples, candidates or speeds)"
                    ),
                ));
            }
        }
    }

    /// The robust budget of [`MAX_ROBUST_SPEED_POINTS`]; 0 without tolerances.
    pub fn robust_speed_points(&self) -> u64 {
        let Some(t) = &self.tolerances else { return 0 };
        let stages: u64 = match self.strategy {
            Strategy::Sequential => 2,
            Strategy::Joint => 1,
        };
        let population = u64::from(self.population);
        let candidates = stages
            * match self.mode {
                Mode::Surrogate => u64::from(self.samples) + population,
                Mode::Direct => population * (u64::from(self.generations) + 1),
            };
        let speeds = (self.objectives.max_rpm / wetclutch_groove::metrics::REPORT_GRID_STEP_RPM)
            .floor()
            .max(0.0) as u64;
        let search = candidates * u64::from(t.samples);
        let study = stages * population * u64::from(t.study_samples);
        (search + study).saturating_mul(speeds)
    }
}

/// The sample bases of `tolerances` on `design` with `seed`: one Sobol' sample of `n` rows,
/// each row's inputs set on the design, as the engine runs it. Errors name `tolerances`.
pub fn sample_bases(
    inputs: &BTreeMap<String, DistributionSpec>,
    design: &DesignSpec,
    n: u32,
    seed: u64,
) -> Result<Vec<Design>, Vec<FieldError>> {
    let (planned, dims): (Vec<PlannedInput>, usize) = plan_inputs(inputs, design, "tolerances")?;
    let rows = unit_sample(Method::Sobol, dims, n as usize, seed)
        .map_err(|e| vec![FieldError::new("tolerances", e.to_string())])?;
    rows.iter()
        .enumerate()
        .map(|(k, row)| {
            let values = values_at(&planned, dims, row);
            sample_design(design, &planned, &values)
                .engine_design()
                .map_err(|errs| {
                    errs.into_iter()
                        .map(|e| {
                            FieldError::new(
                                "tolerances",
                                format!("sample {k}: {}: {}", e.field, e.message),
                            )
                        })
                        .collect()
                })
        })
        .collect()
}

/// The pipeline's robustness of `settings` on `design` (its search sample), `None` without
/// tolerances.
pub fn robustness(
    settings: &OptimizationSettings,
    design: &DesignSpec,
) -> Result<Option<Robustness>, Vec<FieldError>> {
    let Some(t) = &settings.tolerances else {
        return Ok(None);
    };
    Ok(Some(Robustness {
        samples: sample_bases(&t.inputs, design, t.samples, settings.seed)?,
        statistics: settings.statistics(),
        rubbing_probability_max: settings.constraints.rubbing_probability_max,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_tolerances(inputs: &[(&str, DistributionSpec)]) -> OptimizationSettings {
        OptimizationSettings {
            tolerances: Some(TolerancesSettings {
                inputs: inputs
                    .iter()
                    .map(|(k, d)| (k.to_string(), d.clone()))
                    .collect(),
                samples: DEFAULT_SEARCH_SAMPLES,
                study_samples: DEFAULT_STUDY_SAMPLES,
            }),
            ..OptimizationSettings::default()
        }
    }

    fn fields(errors: &[FieldError]) -> Vec<String> {
        errors.iter().map(|e| e.field.clone()).collect()
    }

    #[test]
    fn a_nominal_request_is_stored_and_run_as_before() {
        let settings = OptimizationSettings::default();
        let json = serde_json::to_value(&settings).unwrap();
        assert!(json.get("tolerances").is_none(), "{json}");
        assert!(json["objectives"].get("statistics").is_none(), "{json}");
        assert!(
            json["constraints"].get("rubbing_probability_max").is_none(),
            "{json}"
        );
        assert_eq!(robustness(&settings, &DesignSpec::default()).unwrap(), None);
        assert!(settings.validate().is_empty());
    }

    #[test]
    fn statistics_and_the_chance_constraint_need_tolerances() {
        let mut s = OptimizationSettings::default();
        s.objectives
            .statistics
            .insert("torque_high".into(), Statistic::P95);
        s.constraints.rubbing_probability_max = Some(0.1);
        assert_eq!(
            fields(&s.validate()),
            [
                "objectives.statistics.torque_high",
                "constraints.rubbing_probability_max"
            ]
        );
        // `nominal` needs none.
        let mut s = OptimizationSettings::default();
        s.objectives
            .statistics
            .insert("torque_high".into(), Statistic::Nominal);
        assert!(s.validate().is_empty());
    }

    #[test]
    fn probabilities_sample_counts_and_the_budget_are_checked() {
        let normal = DistributionSpec::Normal {
            mean: None,
            sd: 2.0,
        };
        for p in [0.0, 1.0, -0.1, 1.5, f64::NAN] {
            let mut s = with_tolerances(&[("oil.temperature_c", normal.clone())]);
            s.constraints.rubbing_probability_max = Some(p);
            assert_eq!(
                fields(&s.validate()),
                ["constraints.rubbing_probability_max"],
                "{p}"
            );
        }
        for n in [0, 1, 24, 512] {
            let mut s = with_tolerances(&[("oil.temperature_c", normal.clone())]);
            s.tolerances.as_mut().unwrap().samples = n;
            assert_eq!(fields(&s.validate()), ["tolerances_samples"], "{n}");
        }
        let mut s = with_tolerances(&[("oil.temperature_c", normal.clone())]);
        s.tolerances.as_mut().unwrap().study_samples = 8192;
        assert_eq!(fields(&s.validate()), ["tolerances_study_samples"]);
        // The default robust run is within the budget, as the limit's doc computes it.
        let s = with_tolerances(&[("oil.temperature_c", normal.clone())]);
        assert_eq!(s.robust_speed_points(), 3_360_000);
        assert!(s.validate().is_empty());
        let mut s = with_tolerances(&[("oil.temperature_c", normal)]);
        s.tolerances.as_mut().unwrap().samples = 128;
        // 2·250·128·50 + 2·100·256·50 = 5 760 000 > 5 000 000.
        assert_eq!(s.robust_speed_points(), 5_760_000);
        assert_eq!(fields(&s.validate()), ["tolerances_samples"]);
    }

    #[test]
    fn zero_width_tolerances_give_the_base_design_on_every_sample() {
        let design = DesignSpec::default();
        let zero = DistributionSpec::Normal {
            mean: None,
            sd: 0.0,
        };
        let bases = sample_bases(
            &[
                ("geometry.clearance_mm".to_string(), zero.clone()),
                ("oil.temperature_c".to_string(), zero),
            ]
            .into_iter()
            .collect(),
            &design,
            8,
            1,
        )
        .unwrap();
        let nominal = design.engine_design().unwrap();
        assert_eq!(bases.len(), 8);
        assert!(bases.iter().all(|b| *b == nominal));
    }

    #[test]
    fn tolerance_errors_are_named_under_tolerances() {
        let errors = sample_bases(
            &[(
                "oil.colour".to_string(),
                DistributionSpec::Normal {
                    mean: None,
                    sd: 1.0,
                },
            )]
            .into_iter()
            .collect(),
            &DesignSpec::default(),
            8,
            1,
        )
        .unwrap_err();
        assert_eq!(fields(&errors), ["tolerances.oil.colour"]);
    }
}
