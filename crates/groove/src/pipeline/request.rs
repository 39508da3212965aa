//! What a run is asked: the strategy and mode, the island settings, the rubbing limits as
//! requested, the [`OptimizationRequest`] with its docs/model.md §7 defaults, the library's own
//! invariants on it ([`validate`]), and the limits resolved against the base design's figures.
//! Apart from the run, since the service builds, validates and stores requests without running
//! them.

use serde::{Deserialize, Serialize};
use wetclutch_engine::groove::GrooveLimits;
use wetclutch_engine::{Design, InitialProfile, Pack};

use super::{LimitSource, PipelineError, RubbingLimitsReport};
use crate::metrics::{self, DesignMetrics, ObjectiveSettings, RubbingLimits};
use crate::objectives::{validate_objectives, Objective, DEFAULT_OBJECTIVES};
use crate::robust::Robustness;
use crate::variables::GrooveBounds;

/// How the variables are grouped (paper §4.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// Structure [N_g, h_g, w_g, δ_r] on a radial profile first, then the profile φ₁..φ₄.
    #[default]
    Sequential,
    /// All eight variables at once.
    Joint,
}

/// Where NSGA-II runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Latin hypercube → surrogate → NSGA-II on the surrogate → verification on the true model.
    #[default]
    Surrogate,
    /// NSGA-II on the true model (no samples, no surrogate).
    Direct,
}

/// Island GA settings for the scalarisations (docs/model.md §7 stage 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IslandSettings {
    pub islands: usize,
    pub migration_interval: usize,
    pub migration_rate: f64,
}

impl Default for IslandSettings {
    fn default() -> Self {
        Self {
            islands: 4,
            migration_interval: 5,
            migration_rate: 0.1,
        }
    }
}

/// A rubbing-threshold limit as requested (docs/model.md §7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LimitRequest {
    /// The default: from the base design's own figures (its sustained rubbing speed; the guard
    /// max(its W_t, 25 rpm)); off for first contact.
    Default,
    /// Switched off (`null`).
    Off,
    /// This speed or width [rpm].
    Rpm(f64),
}

/// Everything a run needs. The base design supplies geometry, oil, operation, dynamics and
/// model options; its grooves are what is optimised.
#[derive(Debug, Clone, PartialEq)]
pub struct OptimizationRequest {
    pub base: Design,
    /// θ⁰ of the optimised grooves (radial unless the base design has another profile).
    pub initial: InitialProfile,
    pub bounds: GrooveBounds,
    pub limits: GrooveLimits,
    pub settings: ObjectiveSettings,
    /// Two or three objectives (docs/model.md §7); default T_s and T_high.
    pub objectives: Vec<Objective>,
    /// On the first-contact speed; default off.
    pub critical_rubbing_min_rpm: LimitRequest,
    /// On the sustained rubbing speed; default the base design's own.
    pub sustained_rubbing_min_rpm: LimitRequest,
    /// The transient-contact guard on W_t; default max(the base design's own W_t, 25 rpm).
    pub transient_contact_max_rpm: LimitRequest,
    pub strategy: Strategy,
    pub mode: Mode,
    pub samples: usize,
    pub population: usize,
    pub generations: usize,
    pub islands: IslandSettings,
    pub seed: u64,
    /// The tolerances of a robust run (docs/model.md §10); `None`: the nominal run.
    pub robust: Option<Robustness>,
}

impl Default for OptimizationRequest {
    /// docs/model.md §7 defaults on the reference design.
    fn default() -> Self {
        Self {
            base: Design::default(),
            initial: InitialProfile::Radial,
            bounds: GrooveBounds::default(),
            limits: GrooveLimits::default(),
            settings: ObjectiveSettings::default(),
            objectives: DEFAULT_OBJECTIVES.to_vec(),
            critical_rubbing_min_rpm: LimitRequest::Default,
            sustained_rubbing_min_rpm: LimitRequest::Default,
            transient_contact_max_rpm: LimitRequest::Default,
            strategy: Strategy::default(),
            mode: Mode::default(),
            samples: 150,
            population: 100,
            generations: 200,
            islands: IslandSettings::default(),
            seed: 1,
            robust: None,
        }
    }
}

/// The library's own invariants: what a run cannot proceed without (a surrogate needs ten
/// samples, NSGA-II four individuals, bounds must be ordered, the base design must make a pack).
/// User-facing ranges and budgets are the service's to decide (`wetclutch::schema`); they are
/// stricter, so a request the service accepted never fails here.
pub fn validate(request: &OptimizationRequest) -> Result<(), PipelineError> {
    let invalid = |field: &str, reason: String| PipelineError::Invalid {
        field: field.into(),
        reason,
    };
    request
        .bounds
        .validate()
        .map_err(|(f, r)| invalid(&format!("bounds.{f}"), r))?;
    if request.mode == Mode::Surrogate && request.samples < 10 {
        return Err(invalid(
            "samples",
            "the surrogate needs at least 10 samples".into(),
        ));
    }
    if request.population < 4 {
        return Err(invalid("population", "must be at least 4".into()));
    }
    if request.generations == 0 {
        return Err(invalid("generations", "must be at least 1".into()));
    }
    validate_objectives(&request.objectives).map_err(|r| invalid("objectives.names", r))?;
    let s = &request.settings;
    if !(s.max_rpm.is_finite() && s.max_rpm >= metrics::REPORT_GRID_STEP_RPM) {
        return Err(invalid(
            "objectives.max_rpm",
            format!("must be at least {} rpm", metrics::REPORT_GRID_STEP_RPM),
        ));
    }
    if !(s.low_speed_max_rpm.is_finite() && s.low_speed_max_rpm >= 10.0) {
        return Err(invalid(
            "objectives.low_speed_max_rpm",
            "must be at least 10 rpm".into(),
        ));
    }
    for (field, limit) in [
        (
            "constraints.critical_rubbing_min_rpm",
            request.critical_rubbing_min_rpm,
        ),
        (
            "constraints.sustained_rubbing_min_rpm",
            request.sustained_rubbing_min_rpm,
        ),
    ] {
        if let LimitRequest::Rpm(rpm) = limit {
            if !(rpm.is_finite() && rpm > 0.0) {
                return Err(invalid(field, "must be a positive speed".into()));
            }
            if rpm > s.max_rpm {
                return Err(invalid(
                    field,
                    format!(
                        "must be at most objectives.max_rpm ({} rpm): rubbing is only known up to there",
                        s.max_rpm
                    ),
                ));
            }
        }
    }
    if let LimitRequest::Rpm(rpm) = request.transient_contact_max_rpm {
        if !(rpm.is_finite() && rpm >= 0.0) {
            return Err(invalid(
                "constraints.transient_contact_max_rpm",
                "must be a width of at least 0 rpm, \"base_design\" or null".into(),
            ));
        }
    }
    if let Some(r) = &request.robust {
        validate_robustness(r, request)?;
    }
    let l = &request.limits;
    let finite = [
        l.contact_area_min,
        l.contact_area_max,
        l.groove_fraction_max,
        l.groove_angle_max_rad,
    ];
    if finite.iter().any(|v| !v.is_finite()) || l.contact_area_min >= l.contact_area_max {
        return Err(invalid(
            "constraints",
            "limits must be finite with contact_area_min < contact_area_max".into(),
        ));
    }
    Pack::new(&request.base).map_err(|e| invalid(&format!("design.{}", e.field), e.message))?;
    Ok(())
}

/// A robust run's invariants: samples to evaluate on, one statistic per objective, a
/// probability in (0, 1) on a sustained limit that is on, every sample base a valid pack.
fn validate_robustness(r: &Robustness, request: &OptimizationRequest) -> Result<(), PipelineError> {
    let invalid = |field: &str, reason: String| PipelineError::Invalid {
        field: field.into(),
        reason,
    };
    if r.samples.is_empty() {
        return Err(invalid("tolerances_samples", "must be at least 1".into()));
    }
    if r.statistics.len() != request.objectives.len() {
        return Err(invalid(
            "objectives.statistics",
            format!(
                "{} statistics for {} objectives",
                r.statistics.len(),
                request.objectives.len()
            ),
        ));
    }
    if let Some(p) = r.rubbing_probability_max {
        if !(p > 0.0 && p < 1.0) {
            return Err(invalid(
                "constraints.rubbing_probability_max",
                "must be a probability strictly between 0 and 1".into(),
            ));
        }
        if request.sustained_rubbing_min_rpm == LimitRequest::Off {
            return Err(invalid(
                "constraints.rubbing_probability_max",
                "needs a sustained_rubbing_min_rpm limit (it is null)".into(),
            ));
        }
    }
    for (k, sample) in r.samples.iter().enumerate() {
        Pack::new(sample).map_err(|e| {
            invalid(
                &format!("tolerances (sample {k}): design.{}", e.field),
                e.message,
            )
        })?;
    }
    Ok(())
}

/// Resolves the requested rubbing limits against the base design's own figures.
pub(super) fn rubbing_limits(
    request: &OptimizationRequest,
    base: &DesignMetrics,
) -> (RubbingLimits, RubbingLimitsReport) {
    let resolve = |limit: LimitRequest, default: Option<f64>| match limit {
        LimitRequest::Default => match default {
            Some(rpm) => (Some(rpm), LimitSource::BaseDesign),
            None => (None, LimitSource::Off),
        },
        LimitRequest::Off => (None, LimitSource::Off),
        LimitRequest::Rpm(rpm) => (Some(rpm), LimitSource::Request),
    };
    let (critical, critical_source) = resolve(request.critical_rubbing_min_rpm, None);
    // A base design that does not rub up to max_rpm leaves nothing to keep: the limit is off.
    let (sustained, sustained_source) = resolve(
        request.sustained_rubbing_min_rpm,
        base.sustained_rubbing_rpm,
    );
    // The guard's default: the base's own W_t, but no tighter than the floor (docs/model.md §7).
    let base_width = base
        .transient_contact_width_rpm
        .expect("the base design's reporting sweep gives its transient width");
    let (transient, transient_source) = resolve(
        request.transient_contact_max_rpm,
        Some(base_width.max(metrics::TRANSIENT_CONTACT_FLOOR_RPM)),
    );
    (
        RubbingLimits {
            critical_min_rpm: critical,
            sustained_min_rpm: sustained,
            transient_max_rpm: transient,
            // The chance constraint replaces the sustained limit where there is one.
            sustained_probability_max: sustained
                .and(request.robust.as_ref())
                .and_then(|r| r.rubbing_probability_max),
        },
        RubbingLimitsReport {
            critical_rubbing_min_rpm: critical,
            critical_source,
            sustained_rubbing_min_rpm: sustained,
            sustained_source,
            transient_contact_max_rpm: transient,
            transient_source,
            base_transient_contact_width_rpm: Some(base_width),
        },
    )
}
