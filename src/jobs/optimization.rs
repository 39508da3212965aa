//! The `optimization` job kind: the groove optimisation of MODEL.md §7 run by
//! `wetclutch_groove::optimize`, with every artefact stored for audit.
//!
//! The request schema here is shared by `POST /v1/optimizations` and `wetclutch optimize`, so
//! both validate the same way and name the same fields. The budget limits keep one job's cost
//! bounded: a true-model evaluation of the reference design takes tens of milliseconds, a
//! surrogate evaluation microseconds.

use futures::future::BoxFuture;
use serde::{Deserialize, Serialize};
use sqlx::SqliteConnection;
use utoipa::ToSchema;
use wetclutch_engine::groove::GrooveLimits;
use wetclutch_engine::{Design, InitialProfile, SweepError};
use wetclutch_groove::objectives::validate_objectives;
use wetclutch_groove::{
    GrooveBounds, IslandSettings, LimitRequest, Mode, Objective, ObjectiveSettings,
    OptimizationRequest, PipelineError, PipelineObserver, Strategy, DEFAULT_OBJECTIVES,
};

use super::{FieldErrorDto, JobError, JobExecutor, JobFailure, JobOutput, Progress};
use crate::report::pareto::Artefacts;
use crate::schema::{DesignSpec, FieldError, Preset};
use crate::store::optimizations::write_optimization_results;
use crate::store::StoreResult;

pub const KIND: &str = "optimization";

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

/// How the variables are grouped (paper §4.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum StrategySpec {
    /// Structure [N_g, h_g, w_g, δ_r] on a radial profile first, then the profile φ₁..φ₄.
    #[default]
    Sequential,
    /// All eight variables at once.
    Joint,
}

/// Where NSGA-II runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ModeSpec {
    /// Latin hypercube → surrogate → NSGA-II on the surrogate → verification on the true model.
    #[default]
    Surrogate,
    /// NSGA-II on the true model (no samples, no surrogate).
    Direct,
}

/// Bounds `[lower, upper]` of the groove variables (MODEL.md §7 defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct BoundsSpec {
    /// Groove count N_g (integer), default [12, 36].
    pub groove_count: [f64; 2],
    /// Groove depth h_g [mm], default [0.2, 0.8].
    pub groove_depth_mm: [f64; 2],
    /// Groove width w_g [mm], default [1.5, 4.0].
    pub groove_width_mm: [f64; 2],
    /// Dam ratio δ_r, default [0, 0.5].
    pub dam_ratio: [f64; 2],
    /// Offsets φ₁..φ₄ of the profile nodes [deg], default [−45, 45].
    pub offset_deg: [f64; 2],
}

impl Default for BoundsSpec {
    fn default() -> Self {
        let b = GrooveBounds::default();
        Self {
            groove_count: b.groove_count,
            groove_depth_mm: b.groove_depth_mm,
            groove_width_mm: b.groove_width_mm,
            dam_ratio: b.dam_ratio,
            offset_deg: b.offset_deg,
        }
    }
}

/// The sustained-rubbing limit of a request (MODEL.md §7): a speed [rpm], `"base_design"` (the
/// default: the base design's own sustained rubbing speed, with its own grooves, up to
/// max_rpm), or `null` (off).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum SustainedLimitSpec {
    #[default]
    BaseDesign,
    Off,
    Rpm(f64),
}

/// The JSON word for [`SustainedLimitSpec::BaseDesign`].
const BASE_DESIGN: &str = "base_design";

impl Serialize for SustainedLimitSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            SustainedLimitSpec::BaseDesign => s.serialize_str(BASE_DESIGN),
            SustainedLimitSpec::Off => s.serialize_none(),
            SustainedLimitSpec::Rpm(rpm) => s.serialize_f64(*rpm),
        }
    }
}

impl<'de> Deserialize<'de> for SustainedLimitSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = SustainedLimitSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "a speed in rpm, \"{BASE_DESIGN}\" or null")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Self::Value, E> {
                Ok(SustainedLimitSpec::Rpm(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Self::Value, E> {
                Ok(SustainedLimitSpec::Rpm(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Self::Value, E> {
                Ok(SustainedLimitSpec::Rpm(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Self::Value, E> {
                if v == BASE_DESIGN {
                    Ok(SustainedLimitSpec::BaseDesign)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
            fn visit_unit<E: serde::de::Error>(self) -> Result<Self::Value, E> {
                Ok(SustainedLimitSpec::Off)
            }
            fn visit_none<E: serde::de::Error>(self) -> Result<Self::Value, E> {
                Ok(SustainedLimitSpec::Off)
            }
        }
        d.deserialize_any(Visitor)
    }
}

impl utoipa::PartialSchema for SustainedLimitSpec {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{ObjectBuilder, OneOfBuilder, Type};
        OneOfBuilder::new()
            .item(
                ObjectBuilder::new()
                    .schema_type(Type::Number)
                    .exclusive_minimum(Some(0.0)),
            )
            .item(
                ObjectBuilder::new()
                    .schema_type(Type::String)
                    .enum_values(Some([BASE_DESIGN])),
            )
            .item(ObjectBuilder::new().schema_type(Type::Null))
            .description(Some(
                "The sustained rubbing speed of every front design must be at least this [rpm]; \
                 `base_design` (the default) is the base design's own sustained rubbing speed with \
                 its own grooves; null switches the constraint off. At most objectives.max_rpm.",
            ))
            .into()
    }
}

impl ToSchema for SustainedLimitSpec {}

impl From<SustainedLimitSpec> for LimitRequest {
    fn from(s: SustainedLimitSpec) -> Self {
        match s {
            SustainedLimitSpec::BaseDesign => LimitRequest::Default,
            SustainedLimitSpec::Off => LimitRequest::Off,
            SustainedLimitSpec::Rpm(rpm) => LimitRequest::Rpm(rpm),
        }
    }
}

/// Limits of the groove constraints (MODEL.md §2) and of the rubbing threshold (§7).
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
            sustained_rubbing_min_rpm: SustainedLimitSpec::BaseDesign,
        }
    }
}

/// The objectives and the speeds they are taken at (MODEL.md §7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectivesSpec {
    /// Two or three distinct objectives, default the paper's two: `peak_low_speed_torque`
    /// (minimised), `torque_high` (minimised), `mean_power_loss` (minimised) and
    /// `critical_rubbing_speed` (maximised; no contact up to max_rpm ranks above every speed).
    #[schema(min_items = 2, max_items = 3)]
    pub names: Vec<Objective>,
    /// T_s is the viscous peak on 10…low_speed_max_rpm [rpm], default 2000.
    pub low_speed_max_rpm: f64,
    /// T_high is the total torque at max_rpm [rpm], default 5000; the contact bands and the
    /// mean power loss are taken up to it.
    pub max_rpm: f64,
}

impl Default for ObjectivesSpec {
    fn default() -> Self {
        let s = ObjectiveSettings::default();
        Self {
            names: DEFAULT_OBJECTIVES.to_vec(),
            low_speed_max_rpm: s.low_speed_max_rpm,
            max_rpm: s.max_rpm,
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizationSettings {
    pub bounds: BoundsSpec,
    pub constraints: ConstraintsSpec,
    pub objectives: ObjectivesSpec,
    pub strategy: StrategySpec,
    pub mode: ModeSpec,
    pub samples: u32,
    pub population: u32,
    pub generations: u32,
    pub seed: u64,
    pub islands: IslandsSpec,
}

impl Default for OptimizationSettings {
    fn default() -> Self {
        let r = OptimizationRequest::default();
        Self {
            bounds: BoundsSpec::default(),
            constraints: ConstraintsSpec::default(),
            objectives: ObjectivesSpec::default(),
            strategy: StrategySpec::default(),
            mode: ModeSpec::default(),
            samples: r.samples as u32,
            population: r.population as u32,
            generations: r.generations as u32,
            seed: r.seed,
            islands: IslandsSpec::default(),
        }
    }
}

/// The stored, normalised request of an optimisation job: the resolved base design, where it
/// came from, and the settings with every default filled in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizationJobRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    pub design: DesignSpec,
    pub settings: OptimizationSettings,
}

/// `value` must lie in `[lo, hi]` (finite).
fn check_range(errors: &mut Vec<FieldError>, field: &str, value: f64, lo: f64, hi: f64) {
    if !(value.is_finite() && (lo..=hi).contains(&value)) {
        errors.push(FieldError::new(
            field,
            format!("must be between {lo} and {hi}, got {value}"),
        ));
    }
}

impl OptimizationSettings {
    /// Every offending setting, named by its field (budget limits included).
    pub fn validate(&self) -> Vec<FieldError> {
        let mut errors = Vec::new();
        let surrogate = self.mode == ModeSpec::Surrogate;
        if surrogate && !(10..=MAX_SAMPLES).contains(&self.samples) {
            errors.push(FieldError::new(
                "samples",
                format!("must be between 10 and {MAX_SAMPLES} in surrogate mode"),
            ));
        } else if self.samples > MAX_SAMPLES {
            errors.push(FieldError::new(
                "samples",
                format!("must be at most {MAX_SAMPLES}"),
            ));
        }
        if !(4..=MAX_POPULATION).contains(&self.population) {
            errors.push(FieldError::new(
                "population",
                format!("must be between 4 and {MAX_POPULATION}"),
            ));
        }
        if !(1..=MAX_GENERATIONS).contains(&self.generations) {
            errors.push(FieldError::new(
                "generations",
                format!("must be between 1 and {MAX_GENERATIONS}"),
            ));
        }
        let budget = u64::from(self.population) * u64::from(self.generations);
        let (limit, what) = if surrogate {
            (
                MAX_SURROGATE_BUDGET,
                "surrogate evaluations in surrogate mode",
            )
        } else {
            (MAX_DIRECT_BUDGET, "true-model evaluations in direct mode")
        };
        if errors.is_empty() && budget > limit {
            let message = format!(
                "budget exceeded: population × generations = {} × {} = {budget}, the limit is {limit} {what}",
                self.population, self.generations
            );
            errors.push(FieldError::new("population", message.clone()));
            errors.push(FieldError::new("generations", message));
        }
        let c = &self.constraints;
        check_range(
            &mut errors,
            "constraints.contact_area_min",
            c.contact_area_min,
            0.0,
            1.0,
        );
        check_range(
            &mut errors,
            "constraints.contact_area_max",
            c.contact_area_max,
            0.0,
            1.0,
        );
        if c.contact_area_min >= c.contact_area_max {
            errors.push(FieldError::new(
                "constraints.contact_area_max",
                "must be greater than constraints.contact_area_min",
            ));
        }
        if !(c.groove_fraction_max > 0.0 && c.groove_fraction_max <= 1.0) {
            errors.push(FieldError::new(
                "constraints.groove_fraction_max",
                "must be greater than 0 and at most 1",
            ));
        }
        if !(c.groove_angle_max_deg > 0.0 && c.groove_angle_max_deg < 90.0) {
            errors.push(FieldError::new(
                "constraints.groove_angle_max_deg",
                "must be between 0 and 90 degrees (exclusive)",
            ));
        }
        let o = &self.objectives;
        check_range(
            &mut errors,
            "objectives.low_speed_max_rpm",
            o.low_speed_max_rpm,
            10.0,
            20_000.0,
        );
        check_range(
            &mut errors,
            "objectives.max_rpm",
            o.max_rpm,
            100.0,
            20_000.0,
        );
        if let Err(reason) = validate_objectives(&o.names) {
            errors.push(FieldError::new("objectives.names", reason));
        }
        let limits = [
            (
                "constraints.critical_rubbing_min_rpm",
                c.critical_rubbing_min_rpm,
            ),
            (
                "constraints.sustained_rubbing_min_rpm",
                match c.sustained_rubbing_min_rpm {
                    SustainedLimitSpec::Rpm(rpm) => Some(rpm),
                    _ => None,
                },
            ),
        ];
        for (field, limit) in limits {
            let Some(rpm) = limit else { continue };
            if !(rpm.is_finite() && rpm > 0.0) {
                errors.push(FieldError::new(field, "must be a positive speed [rpm]"));
            } else if o.max_rpm.is_finite() && rpm > o.max_rpm {
                errors.push(FieldError::new(
                    field,
                    format!(
                        "must be at most objectives.max_rpm ({} rpm): rubbing is only known up to there",
                        o.max_rpm
                    ),
                ));
            }
        }
        let i = &self.islands;
        if !(1..=MAX_ISLANDS).contains(&i.islands) {
            errors.push(FieldError::new(
                "islands.islands",
                format!("must be between 1 and {MAX_ISLANDS}"),
            ));
        }
        if i.migration_interval == 0 {
            errors.push(FieldError::new(
                "islands.migration_interval",
                "must be at least 1",
            ));
        }
        check_range(
            &mut errors,
            "islands.migration_rate",
            i.migration_rate,
            0.0,
            1.0,
        );
        if let Err((field, reason)) = self.groove_bounds().validate() {
            errors.push(FieldError::new(format!("bounds.{field}"), reason));
        }
        errors
    }

    fn groove_bounds(&self) -> GrooveBounds {
        let b = &self.bounds;
        GrooveBounds {
            groove_count: b.groove_count,
            groove_depth_mm: b.groove_depth_mm,
            groove_width_mm: b.groove_width_mm,
            dam_ratio: b.dam_ratio,
            offset_deg: b.offset_deg,
        }
    }

    /// The pipeline request on `base` (an engine design already validated). The optimised
    /// grooves keep the base design's initial profile θ⁰ (radial for a smooth base).
    pub fn to_pipeline(&self, base: Design) -> Result<OptimizationRequest, Vec<FieldError>> {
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
            bounds: self.groove_bounds(),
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
            sustained_rubbing_min_rpm: c.sustained_rubbing_min_rpm.into(),
            strategy: match self.strategy {
                StrategySpec::Sequential => Strategy::Sequential,
                StrategySpec::Joint => Strategy::Joint,
            },
            mode: match self.mode {
                ModeSpec::Surrogate => Mode::Surrogate,
                ModeSpec::Direct => Mode::Direct,
            },
            samples: self.samples as usize,
            population: self.population as usize,
            generations: self.generations as usize,
            islands: IslandSettings {
                islands: self.islands.islands as usize,
                migration_interval: self.islands.migration_interval as usize,
                migration_rate: self.islands.migration_rate,
            },
            seed: self.seed,
        };
        wetclutch_groove::validate(&request).map_err(|e| vec![pipeline_field_error(&e)])?;
        Ok(request)
    }
}

impl OptimizationJobRequest {
    /// Validates the base design and the settings and builds the pipeline request; every
    /// error names its field in request terms (`design.…`, `bounds.…`, `samples`, …).
    pub fn to_pipeline(&self) -> Result<OptimizationRequest, Vec<FieldError>> {
        let base = self.design.to_engine().map_err(|errs| {
            let mut errs: Vec<FieldError> =
                errs.into_iter().map(|e| e.prefixed("design")).collect();
            errs.extend(self.settings.validate());
            errs
        })?;
        self.settings.to_pipeline(base)
    }
}

/// The field error of a pipeline verdict on a request (`Invalid` names its field).
pub fn pipeline_field_error(e: &PipelineError) -> FieldError {
    match e {
        PipelineError::Invalid { field, reason } => FieldError::new(field.clone(), reason.clone()),
        other => FieldError::new("request", other.to_string()),
    }
}

/// Relays the pipeline's progress to the job and the job's stop flag to the pipeline.
struct ProgressObserver<'a>(&'a Progress);

impl PipelineObserver for ProgressObserver<'_> {
    fn progress(&self, fraction: f64, message: &str) {
        self.0.set_fraction(fraction, message);
    }
    fn cancelled(&self) -> bool {
        self.0.should_stop()
    }
}

struct OptimizationOutput(Artefacts);

impl JobOutput for OptimizationOutput {
    fn write<'a>(
        &'a self,
        conn: &'a mut SqliteConnection,
        job_id: &'a str,
        attempt: i64,
    ) -> BoxFuture<'a, StoreResult<()>> {
        Box::pin(write_optimization_results(conn, job_id, attempt, &self.0))
    }
}

fn permanent(message: String, errors: Vec<FieldError>) -> JobFailure {
    JobFailure::Permanent(JobError {
        message,
        errors: errors.into_iter().map(FieldErrorDto::from).collect(),
    })
}

pub struct OptimizationExecutor;

impl JobExecutor for OptimizationExecutor {
    fn kind(&self) -> &'static str {
        KIND
    }

    fn execute(
        &self,
        request: &str,
        progress: &Progress,
    ) -> Result<Box<dyn JobOutput>, JobFailure> {
        let req: OptimizationJobRequest = serde_json::from_str(request)
            .map_err(|e| permanent(format!("stored request is unreadable: {e}"), vec![]))?;
        let pipeline = req
            .to_pipeline()
            .map_err(|errs| permanent("invalid optimisation request".into(), errs))?;
        progress.set_fraction(0.0, "starting");
        match wetclutch_groove::optimize(&pipeline, &ProgressObserver(progress)) {
            Ok(result) => {
                let artefacts = Artefacts::new(&result)
                    .map_err(|e| permanent(format!("rendering the artefacts: {e}"), vec![]))?;
                Ok(Box::new(OptimizationOutput(artefacts)))
            }
            Err(PipelineError::Cancelled) if progress.cancel_requested() => {
                Err(JobFailure::Cancelled)
            }
            Err(PipelineError::Cancelled) => Err(JobFailure::Aborted),
            Err(e @ PipelineError::Invalid { .. }) => Err(permanent(
                format!("invalid optimisation request: {e}"),
                vec![pipeline_field_error(&e)],
            )),
            Err(PipelineError::Model(SweepError::Invalid(d))) => Err(permanent(
                format!("invalid design: {}: {}", d.field, d.reason),
                vec![FieldError::new(d.field.clone(), d.reason.clone()).prefixed("design")],
            )),
            Err(e) => Err(permanent(e.to_string(), vec![])),
        }
    }
}
