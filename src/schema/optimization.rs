//! Optimisation requests (docs/model.md §7): the body of `POST /v1/optimizations`, the settings
//! `wetclutch optimize` builds from its flags, and the stored, normalised request an
//! optimisation job runs, with the one path from it to the pipeline's request
//! ([`OptimizationJobRequest::prepare`]).
//!
//! Defaults come from the library types (`wetclutch_groove`, `wetclutch_engine`); the ranges
//! users meet are checked by [`super::validate`]. The budget limits keep one job's cost
//! bounded: a true-model evaluation of the reference design takes tens of milliseconds, a
//! surrogate evaluation microseconds.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_engine::groove::GrooveLimits;
use wetclutch_engine::{Design, InitialProfile};
use wetclutch_groove::metrics::REPORT_GRID_STEP_RPM;
use wetclutch_groove::{
    IslandSettings, LimitRequest, Mode, Objective, ObjectiveSettings, OptimizationRequest,
    PipelineError, Robustness, Statistic, Strategy, DEFAULT_OBJECTIVES,
};

use super::robust::{
    robustness, TolerancesSettings, DEFAULT_SEARCH_SAMPLES, DEFAULT_STUDY_SAMPLES,
};
use super::source::ResolvedDesign;
use super::tolerances::DistributionSpec;
use super::validate::check_grid_budget;
use super::{engine_verdict, DesignPatch, DesignSpec, FieldError, JobKind, JobRequest, Preset};

/// Most Latin-hypercube samples per stage (true-model evaluations).
pub const MAX_SAMPLES: u32 = 1000;
/// Largest NSGA-II population.
pub const MAX_POPULATION: u32 = 500;
/// Most NSGA-II generations.
pub const MAX_GENERATIONS: u32 = 1000;
/// Largest population × generations in surrogate mode (surrogate evaluations per stage).
pub const MAX_SURROGATE_BUDGET: u64 = 200_000;
/// Largest population × generations in direct mode (true-model evaluations per stage).
pub const MAX_DIRECT_BUDGET: u64 = 20_000;
/// Most islands of the island GA.
pub const MAX_ISLANDS: u32 = 16;

/// `n` with its thousands set apart by spaces (`200 000`), as the prose of the limits writes
/// them.
pub fn spaced(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(' ');
        }
        out.push(c);
    }
    out
}

/// The budget rule in words, from the limits: `population × generations ≤ 200 000 (surrogate
/// mode) or ≤ 20 000 (direct mode)`.
pub fn budget_rule() -> String {
    format!(
        "population × generations ≤ {} (surrogate mode) or ≤ {} (direct mode)",
        spaced(MAX_SURROGATE_BUDGET),
        spaced(MAX_DIRECT_BUDGET)
    )
}

/// Why an optimisation request is answered 422, with every count limit and the budget.
pub fn limits_description() -> String {
    format!(
        "Invalid field or budget limit exceeded (samples ≤ {MAX_SAMPLES}, population ≤ {MAX_POPULATION}, \
         generations ≤ {MAX_GENERATIONS}, population × generations ≤ {} in surrogate mode and ≤ {} in direct mode)",
        spaced(MAX_SURROGATE_BUDGET),
        spaced(MAX_DIRECT_BUDGET)
    )
}

/// The groove variables' bounds of a request: the groove crate's own type (schema `BoundsSpec`).
pub use wetclutch_groove::GrooveBounds as BoundsSpec;

/// A rubbing limit of a request that defaults to the base design's own figure (docs/model.md
/// §7): a number [rpm], `"base_design"`, or `null` (off). The sustained-rubbing limit and the
/// transient-contact guard share it, each with its own schema ([`SustainedLimitSpec`],
/// [`TransientLimitSpec`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum BaseDesignLimit {
    #[default]
    BaseDesign,
    Off,
    Rpm(f64),
}

/// The JSON word for [`BaseDesignLimit::BaseDesign`].
const BASE_DESIGN: &str = "base_design";

impl BaseDesignLimit {
    /// The number given, if one was.
    pub fn rpm(self) -> Option<f64> {
        match self {
            BaseDesignLimit::Rpm(rpm) => Some(rpm),
            _ => None,
        }
    }
}

impl Serialize for BaseDesignLimit {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            BaseDesignLimit::BaseDesign => s.serialize_str(BASE_DESIGN),
            BaseDesignLimit::Off => s.serialize_none(),
            BaseDesignLimit::Rpm(rpm) => s.serialize_f64(*rpm),
        }
    }
}

impl<'de> Deserialize<'de> for BaseDesignLimit {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = BaseDesignLimit;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "a number in rpm, \"{BASE_DESIGN}\" or null")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Self::Value, E> {
                Ok(BaseDesignLimit::Rpm(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Self::Value, E> {
                Ok(BaseDesignLimit::Rpm(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Self::Value, E> {
                Ok(BaseDesignLimit::Rpm(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Self::Value, E> {
                if v == BASE_DESIGN {
                    Ok(BaseDesignLimit::BaseDesign)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
            fn visit_unit<E: serde::de::Error>(self) -> Result<Self::Value, E> {
                Ok(BaseDesignLimit::Off)
            }
            fn visit_none<E: serde::de::Error>(self) -> Result<Self::Value, E> {
                Ok(BaseDesignLimit::Off)
            }
        }
        d.deserialize_any(Visitor)
    }
}

impl From<BaseDesignLimit> for LimitRequest {
    fn from(s: BaseDesignLimit) -> Self {
        match s {
            BaseDesignLimit::BaseDesign => LimitRequest::Default,
            BaseDesignLimit::Off => LimitRequest::Off,
            BaseDesignLimit::Rpm(rpm) => LimitRequest::Rpm(rpm),
        }
    }
}

/// The schema of a [`BaseDesignLimit`]: a number above (or, with `zero_allowed`, from) 0, the
/// word, or null.
fn base_design_limit_schema(
    zero_allowed: bool,
    description: &str,
) -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
    use utoipa::openapi::schema::{ObjectBuilder, OneOfBuilder, Type};
    let number = ObjectBuilder::new().schema_type(Type::Number);
    let number = if zero_allowed {
        number.minimum(Some(0.0))
    } else {
        number.exclusive_minimum(Some(0.0))
    };
    OneOfBuilder::new()
        .item(number)
        .item(
            ObjectBuilder::new()
                .schema_type(Type::String)
                .enum_values(Some([BASE_DESIGN])),
        )
        .item(ObjectBuilder::new().schema_type(Type::Null))
        .description(Some(description))
        .into()
}

/// The sustained-rubbing limit of a request (docs/model.md §7).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SustainedLimitSpec(pub BaseDesignLimit);

impl utoipa::PartialSchema for SustainedLimitSpec {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        base_design_limit_schema(
            false,
            "The sustained rubbing speed of every front design must be at least this [rpm]; \
             `base_design` (the default) is the base design's own sustained rubbing speed with \
             its own grooves; null switches the constraint off. At most objectives.max_rpm.",
        )
    }
}

impl ToSchema for SustainedLimitSpec {}

/// The transient-contact guard of a request (docs/model.md §7, v4).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct TransientLimitSpec(pub BaseDesignLimit);

impl utoipa::PartialSchema for TransientLimitSpec {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        base_design_limit_schema(
            true,
            "The total width of the contact bands that close below objectives.max_rpm (W_t, \
             the rupture-fold bands at the drag peak) of every front design must be at most \
             this [rpm]; `base_design` (the default) is the larger of the base design's own \
             W_t and 25 rpm; null switches the guard off.",
        )
    }
}

impl ToSchema for TransientLimitSpec {}

/// Limits of the groove constraints (docs/model.md §2) and of the rubbing threshold (§7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ConstraintsSpec {
    /// Lower limit of the contact area coefficient ψ, default 0.60.
    pub contact_area_min: f64,
    /// Upper limit of ψ, default 0.90.
    pub contact_area_max: f64,
    /// Largest groove fraction γ of the circumference, default 0.9.
    pub groove_fraction_max: f64,
    /// Largest groove angle β to the radial direction [deg], default 80.
    pub groove_angle_max_deg: f64,
    /// The first-contact speed n_c of every front design must be at least this [rpm]; default
    /// null (off): every grooved plate touches in a narrow band at its rupture fold, at the
    /// drag peak, which the paper does not report. At most objectives.max_rpm.
    #[schema(nullable, exclusive_minimum = 0)]
    pub critical_rubbing_min_rpm: Option<f64>,
    pub sustained_rubbing_min_rpm: SustainedLimitSpec,
    pub transient_contact_max_rpm: TransientLimitSpec,
    /// With `tolerances`: the sustained-rubbing limit becomes the chance constraint
    /// P(sustained rubbing speed < limit) ≤ this, over the tolerance samples (docs/model.md
    /// §10), strictly between 0 and 1; default null (the limit holds on the nominal design).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(nullable, exclusive_minimum = 0, exclusive_maximum = 1)]
    pub rubbing_probability_max: Option<f64>,
}

impl Default for ConstraintsSpec {
    fn default() -> Self {
        let l = GrooveLimits::default();
        Self {
            contact_area_min: l.contact_area_min,
            contact_area_max: l.contact_area_max,
            groove_fraction_max: l.groove_fraction_max,
            groove_angle_max_deg: l.groove_angle_max_rad.to_degrees(),
            critical_rubbing_min_rpm: None,
            sustained_rubbing_min_rpm: SustainedLimitSpec::default(),
            transient_contact_max_rpm: TransientLimitSpec::default(),
            rubbing_probability_max: None,
        }
    }
}

/// The objectives and the speeds they are taken at (docs/model.md §7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectivesSpec {
    /// Two or three distinct objectives, default the paper's two: `peak_low_speed_torque`
    /// (minimised), `torque_high` (minimised), `mean_power_loss` (minimised),
    /// `critical_rubbing_speed` (the first contact, maximised; no contact up to max_rpm ranks
    /// above every speed) and `sustained_rubbing_speed` (maximised; a design without sustained
    /// rubbing up to max_rpm scores max_rpm).
    #[schema(min_items = 2, max_items = 3)]
    pub names: Vec<Objective>,
    /// T_s is the viscous peak on 10…low_speed_max_rpm [rpm], default 2000.
    pub low_speed_max_rpm: f64,
    /// T_high is the total torque at max_rpm [rpm], default 5000; the contact bands and the
    /// mean power loss are taken up to it.
    pub max_rpm: f64,
    /// What each objective takes over the tolerance samples, keyed by its name: `nominal`
    /// (the default), `mean`, `p90` or `p95` (the quantile on the objective's unfavourable
    /// side: the 90th/95th percentile of a minimised one, the 10th/5th of a maximised one;
    /// docs/model.md §10). Any but `nominal` needs `tolerances`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    #[schema(value_type = Object)]
    pub statistics: BTreeMap<String, Statistic>,
}

impl Default for ObjectivesSpec {
    fn default() -> Self {
        let s = ObjectiveSettings::default();
        Self {
            names: DEFAULT_OBJECTIVES.to_vec(),
            low_speed_max_rpm: s.low_speed_max_rpm,
            max_rpm: s.max_rpm,
            statistics: BTreeMap::new(),
        }
    }
}

/// Island GA of the single-objective scalarisations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct IslandsSpec {
    /// Islands (1..=16), default 4; each holds population / islands designs (at least 4).
    pub islands: u32,
    /// Generations between migrations, default 5.
    pub migration_interval: u32,
    /// Fraction of an island that migrates, in [0, 1], default 0.1.
    pub migration_rate: f64,
}

impl Default for IslandsSpec {
    fn default() -> Self {
        let s = IslandSettings::default();
        Self {
            islands: s.islands as u32,
            migration_interval: s.migration_interval as u32,
            migration_rate: s.migration_rate,
        }
    }
}

/// The optimisation settings apart from the base design, every default filled in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct OptimizationSettings {
    pub bounds: BoundsSpec,
    pub constraints: ConstraintsSpec,
    pub objectives: ObjectivesSpec,
    pub strategy: Strategy,
    pub mode: Mode,
    pub samples: u32,
    pub population: u32,
    pub generations: u32,
    pub seed: u64,
    pub islands: IslandsSpec,
    /// A robust run's tolerances (docs/model.md §10); absent for a nominal run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerances: Option<TolerancesSettings>,
}

impl Default for OptimizationSettings {
    fn default() -> Self {
        let r = OptimizationRequest::default();
        Self {
            bounds: BoundsSpec::default(),
            constraints: ConstraintsSpec::default(),
            objectives: ObjectivesSpec::default(),
            strategy: Strategy::default(),
            mode: Mode::default(),
            samples: r.samples as u32,
            population: r.population as u32,
            generations: r.generations as u32,
            seed: r.seed,
            islands: IslandsSpec::default(),
            tolerances: None,
        }
    }
}

/// The stored, normalised request of an optimisation job: the resolved base design, where it
/// came from, and the settings with every default filled in. The optimisation view serves it
/// back, so that a client need not keep what it submitted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct OptimizationJobRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    pub design: DesignSpec,
    pub settings: OptimizationSettings,
}

/// `POST /v1/optimizations`: a base design (inline, stored or preset; default: the reference
/// design) whose grooves are optimised, and the pipeline settings. Every field is optional.
///
/// Budget limits (422 naming the field): samples 10…1000 (surrogate mode only: a 422 in direct
/// mode), population 4…500, generations 1…1000, population × generations ≤ 200 000 in surrogate
/// mode (surrogate evaluations) and ≤ 20 000 in direct mode (true-model evaluations), islands
/// 1…16.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct OptimizationRequestBody {
    /// The base design's fields (geometry, oil, operation, dynamics, model options), laid over
    /// `design_id`, `preset` or the reference design.
    #[schema(value_type = Option<DesignSpec>)]
    pub design: Option<DesignPatch>,
    /// Id of a stored base design (not with `preset`).
    pub design_id: Option<String>,
    /// A preset base design (not with `design_id`).
    pub preset: Option<Preset>,
    pub bounds: Option<BoundsSpec>,
    pub constraints: Option<ConstraintsSpec>,
    pub objectives: Option<ObjectivesSpec>,
    /// Default `sequential`.
    pub strategy: Option<Strategy>,
    /// Default `surrogate`.
    pub mode: Option<Mode>,
    /// Latin-hypercube samples per stage, 10…1000 (default 150); true-model evaluations.
    /// Surrogate mode only: with `mode: "direct"` it is a 422.
    pub samples: Option<u32>,
    /// NSGA-II population, 4…500 (default 100).
    pub population: Option<u32>,
    /// NSGA-II generations, 1…1000 (default 200); population × generations ≤ 200 000
    /// (surrogate mode) or ≤ 20 000 (direct mode).
    pub generations: Option<u32>,
    /// Seed of every random choice (default 1): the same request and seed give the same numbers.
    pub seed: Option<u64>,
    pub islands: Option<IslandsSpec>,
    /// Robust optimisation (docs/model.md §10): the inputs that vary, keyed by the design
    /// field's path, each a distribution, exactly as a tolerance study's `inputs`. With it the
    /// objectives may name a statistic (`objectives.statistics`) and the sustained limit may
    /// be a chance constraint (`constraints.rubbing_probability_max`); every verified front
    /// design also gets a full study, reported beside its search values.
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub tolerances: Option<BTreeMap<String, DistributionSpec>>,
    /// Sample points every candidate is evaluated on (common random numbers; a scrambled
    /// Sobol' sample seeded by `seed`): a power of two from 2 to 256, default 32. Only with
    /// `tolerances`.
    pub tolerances_samples: Option<u32>,
    /// Sample points of each verified front design's full study: a power of two from 2 to
    /// 4096, default 256. Only with `tolerances`.
    pub tolerances_study_samples: Option<u32>,
}

impl OptimizationRequestBody {
    /// The settings with every default filled in.
    pub fn settings(&self) -> OptimizationSettings {
        let d = OptimizationSettings::default();
        OptimizationSettings {
            bounds: self.bounds.unwrap_or(d.bounds),
            constraints: self.constraints.unwrap_or(d.constraints),
            objectives: self.objectives.clone().unwrap_or(d.objectives),
            strategy: self.strategy.unwrap_or(d.strategy),
            mode: self.mode.unwrap_or(d.mode),
            samples: self.samples.unwrap_or(d.samples),
            population: self.population.unwrap_or(d.population),
            generations: self.generations.unwrap_or(d.generations),
            seed: self.seed.unwrap_or(d.seed),
            islands: self.islands.unwrap_or(d.islands),
            tolerances: self.tolerances.clone().map(|inputs| TolerancesSettings {
                inputs,
                samples: self.tolerances_samples.unwrap_or(DEFAULT_SEARCH_SAMPLES),
                study_samples: self
                    .tolerances_study_samples
                    .unwrap_or(DEFAULT_STUDY_SAMPLES),
            }),
        }
    }

    /// A sample count given without `tolerances`: a 422 rather than a silently ignored field.
    pub fn tolerance_samples_errors(&self) -> Vec<FieldError> {
        if self.tolerances.is_some() {
            return Vec::new();
        }
        [
            ("tolerances_samples", self.tolerances_samples),
            ("tolerances_study_samples", self.tolerances_study_samples),
        ]
        .into_iter()
        .filter(|(_, n)| n.is_some())
        .map(|(field, _)| FieldError::new(field, "applies only with `tolerances`"))
        .collect()
    }

    /// `samples` given with `mode: "direct"`: a 422 rather than a silently ignored field
    /// (direct mode runs NSGA-II on the true model and draws no samples).
    pub fn direct_samples_error(&self) -> Option<FieldError> {
        (self.mode == Some(Mode::Direct) && self.samples.is_some()).then(|| {
            FieldError::new(
                "samples",
                "applies to surrogate mode only: leave it out with mode \"direct\", which \
                 runs NSGA-II on the true model and draws no samples",
            )
        })
    }

    /// The stored request for this body on its resolved base design.
    pub fn normalise(self, resolved: ResolvedDesign) -> OptimizationJobRequest {
        OptimizationJobRequest {
            settings: self.settings(),
            preset: resolved.preset,
            design_id: resolved.design_id,
            design: resolved.design,
        }
    }
}

impl OptimizationSettings {
    /// The pipeline request on `base` (an engine design already validated), with the
    /// robustness of a run with tolerances. The optimised grooves keep the base design's
    /// initial profile θ⁰ (radial for a smooth base).
    pub fn to_pipeline(
        &self,
        base: Design,
        robust: Option<Robustness>,
    ) -> Result<OptimizationRequest, Vec<FieldError>> {
        let errors = self.validate();
        if !errors.is_empty() {
            return Err(errors);
        }
        let initial = base
            .grooves
            .as_ref()
            .map_or(InitialProfile::Radial, |g| g.initial.clone());
        let c = &self.constraints;
        let request = OptimizationRequest {
            base,
            initial,
            bounds: self.bounds,
            limits: GrooveLimits {
                contact_area_min: c.contact_area_min,
                contact_area_max: c.contact_area_max,
                groove_fraction_max: c.groove_fraction_max,
                groove_angle_max_rad: c.groove_angle_max_deg.to_radians(),
            },
            settings: ObjectiveSettings {
                low_speed_max_rpm: self.objectives.low_speed_max_rpm,
                max_rpm: self.objectives.max_rpm,
            },
            objectives: self.objectives.names.clone(),
            critical_rubbing_min_rpm: c
                .critical_rubbing_min_rpm
                .map_or(LimitRequest::Off, LimitRequest::Rpm),
            sustained_rubbing_min_rpm: c.sustained_rubbing_min_rpm.0.into(),
            transient_contact_max_rpm: c.transient_contact_max_rpm.0.into(),
            strategy: self.strategy,
            mode: self.mode,
            samples: self.samples as usize,
            population: self.population as usize,
            generations: self.generations as usize,
            islands: IslandSettings {
                islands: self.islands.islands as usize,
                migration_interval: self.islands.migration_interval as usize,
                migration_rate: self.islands.migration_rate,
            },
            seed: self.seed,
            robust,
        };
        wetclutch_groove::validate(&request).map_err(|e| vec![pipeline_field_error(&e)])?;
        Ok(request)
    }
}

impl JobRequest for OptimizationJobRequest {
    const KIND: JobKind = JobKind::Optimization;
    type Plan = OptimizationRequest;

    fn design_id(&self) -> Option<&str> {
        self.design_id.as_deref()
    }

    fn settings_errors(&self) -> Vec<FieldError> {
        self.settings.validate()
    }

    /// The base design's and the settings' errors together, then the grid budget of one
    /// true-model evaluation, then the engine's verdict on the base design, then the
    /// pipeline's request (which builds the base design's pack).
    fn prepare(&self) -> Result<OptimizationRequest, Vec<FieldError>> {
        let base = self.design.engine_design().map_err(|mut errs| {
            errs.extend(self.settings.validate());
            errs
        });
        let base = base?;
        let settings_errors = self.settings.validate();
        if !settings_errors.is_empty() {
            return Err(settings_errors);
        }
        // Every true-model evaluation sweeps the 100 rpm reporting grid up to max_rpm: the grid
        // budget of a sweep applies to each.
        let report_points =
            (self.settings.objectives.max_rpm / REPORT_GRID_STEP_RPM).floor() as usize;
        check_grid_budget(&self.design, report_points).map_err(|e| vec![e])?;
        engine_verdict(&base).map_err(|e| vec![e])?;
        let robust = robustness(&self.settings, &self.design)?;
        self.settings.to_pipeline(base, robust)
    }
}

/// The field error of a pipeline verdict on a request (`Invalid` names its field).
pub fn pipeline_field_error(e: &PipelineError) -> FieldError {
    match e {
        PipelineError::Invalid { field, reason } => FieldError::new(field.clone(), reason.clone()),
        other => FieldError::new("request", other.to_string()),
    }
}

#[cfg(test)]
mod prose_tests {
    use super::*;

    #[test]
    fn spaced_groups_thousands() {
        assert_eq!(spaced(0), "0");
        assert_eq!(spaced(999), "999");
        assert_eq!(spaced(1000), "1 000");
        assert_eq!(spaced(20_000), "20 000");
        assert_eq!(spaced(200_000), "200 000");
        assert_eq!(spaced(1_234_567), "1 234 567");
    }
}
