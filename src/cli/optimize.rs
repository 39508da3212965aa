//! `wetclutch optimize`: the groove optimisation of docs/model.md §7 run locally, with the same
//! request schema and validation as `POST /v1/optimizations`. The result goes to stdout (the
//! whole `OptimizationResult` as JSON, or the Pareto CSV), progress to stderr as log lines.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use wetclutch_groove::{Mode, Objective, PipelineError, PipelineObserver, Report, Strategy};

use super::{CliError, Format};
use crate::report::pareto::pareto_csv;
use crate::schema::optimization::{
    pipeline_field_error, BaseDesignLimit, ConstraintsSpec, ObjectivesSpec, OptimizationSettings,
    SustainedLimitSpec, TransientLimitSpec, MAX_DIRECT_BUDGET, MAX_SURROGATE_BUDGET,
};
use crate::schema::ranges::{field_range, FieldRange};
use crate::schema::{FieldError, Preset};

/// The library's defaults, which the flags show and fall back to.
fn defaults() -> OptimizationSettings {
    OptimizationSettings::default()
}

/// A count range as the help writes it, `4..=500`.
fn span(r: &FieldRange) -> String {
    format!("{}..={}", r.min(), r.max())
}

/// Arguments of `wetclutch optimize`; every flag is also a `WETCLUTCH_*` environment variable.
#[derive(Debug, Clone, clap::Args)]
pub struct OptimizeArgs {
    /// Base design preset: smooth, radial or spiral70 (default: the reference design, radial).
    #[arg(long, env = "WETCLUTCH_PRESET", conflicts_with = "design")]
    pub preset: Option<Preset>,
    /// Base design JSON file (the API's `design` object; missing fields take the reference values).
    #[arg(long, env = "WETCLUTCH_DESIGN")]
    pub design: Option<PathBuf>,
    /// sequential (structure, then profile) or joint (all eight variables).
    #[arg(long, env = "WETCLUTCH_STRATEGY", value_enum, default_value_t = defaults().strategy)]
    pub strategy: Strategy,
    /// surrogate (LHS → surrogate → NSGA-II → verification) or direct (NSGA-II on the true model).
    #[arg(long, env = "WETCLUTCH_MODE", value_enum, default_value_t = defaults().mode)]
    pub mode: Mode,
    // Latin-hypercube samples per stage (the range from schema::ranges; surrogate mode).
    #[arg(long, env = "WETCLUTCH_SAMPLES", default_value_t = defaults().samples,
        help = format!("Latin-hypercube samples per stage ({}; surrogate mode)", span(field_range!(Optimization, "samples"))))]
    pub samples: u32,
    // NSGA-II population (the range from schema::ranges).
    #[arg(long, env = "WETCLUTCH_POPULATION", default_value_t = defaults().population,
        help = format!("NSGA-II population ({})", span(field_range!(Optimization, "population"))))]
    pub population: u32,
    // NSGA-II generations (the range from schema::ranges, the budget from schema::optimization).
    #[arg(long, env = "WETCLUTCH_GENERATIONS", default_value_t = defaults().generations,
        help = format!("NSGA-II generations ({}; population × generations ≤ {MAX_SURROGATE_BUDGET} surrogate, ≤ {MAX_DIRECT_BUDGET} direct)",
            span(field_range!(Optimization, "generations"))))]
    pub generations: u32,
    /// Seed of every random choice.
    #[arg(long, env = "WETCLUTCH_SEED", default_value_t = defaults().seed)]
    pub seed: u64,
    /// Two or three objectives, comma-separated: peak_low_speed_torque, torque_high,
    /// mean_power_loss, critical_rubbing_speed.
    #[arg(long, env = "WETCLUTCH_OBJECTIVES", value_delimiter = ',', value_parser = parse_objective,
          default_values_t = defaults().objectives.names)]
    pub objectives: Vec<Objective>,
    /// Least first-contact speed of the optimum [rpm], or `off` (the default).
    #[arg(long, env = "WETCLUTCH_CRITICAL_RUBBING_MIN_RPM", value_parser = parse_optional_rpm,
          default_value = "off")]
    pub critical_rubbing_min_rpm: OptionalRpm,
    /// Least sustained rubbing speed of the optimum [rpm], `base_design` (the default: the base
    /// design's own, with its own grooves) or `off`.
    #[arg(long, env = "WETCLUTCH_SUSTAINED_RUBBING_MIN_RPM", value_parser = parse_base_design_limit,
          default_value = "base_design")]
    pub sustained_rubbing_min_rpm: BaseDesignLimit,
    /// Largest total width of the optimum's transient contact bands (those that close below
    /// max_rpm) [rpm], `base_design` (the default: the larger of the base design's own and
    /// 25 rpm) or `off`.
    #[arg(long, env = "WETCLUTCH_TRANSIENT_CONTACT_MAX_RPM", value_parser = parse_base_design_limit,
          default_value = "base_design")]
    pub transient_contact_max_rpm: BaseDesignLimit,
    /// json: the whole result with every artefact; csv: the Pareto fronts.
    #[arg(long, env = "WETCLUTCH_FORMAT", value_enum, default_value_t = Format::Json)]
    pub format: Format,
}

fn parse_objective(s: &str) -> Result<Objective, String> {
    Objective::from_name(s.trim()).ok_or_else(|| {
        let names: Vec<&str> = Objective::ALL.iter().map(|o| o.name()).collect();
        format!("unknown objective {s:?}; one of {}", names.join(", "))
    })
}

fn parse_rpm(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| format!("{s:?} is not a speed in rpm"))
}

/// A limit that may be switched off (`off`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptionalRpm(pub Option<f64>);

fn parse_optional_rpm(s: &str) -> Result<OptionalRpm, String> {
    match s.trim() {
        "off" => Ok(OptionalRpm(None)),
        other => parse_rpm(other).map(|rpm| OptionalRpm(Some(rpm))),
    }
}

fn parse_base_design_limit(s: &str) -> Result<BaseDesignLimit, String> {
    match s.trim() {
        "off" => Ok(BaseDesignLimit::Off),
        "base_design" => Ok(BaseDesignLimit::BaseDesign),
        other => parse_rpm(other).map(BaseDesignLimit::Rpm),
    }
}

/// Settings fields that are command-line flags are named as flags in errors.
fn flag_name(e: FieldError) -> FieldError {
    let flag = match e.field.as_str() {
        "samples" | "population" | "generations" | "seed" | "strategy" | "mode" => {
            format!("--{}", e.field)
        }
        "objectives.names" => "--objectives".into(),
        "constraints.critical_rubbing_min_rpm" => "--critical-rubbing-min-rpm".into(),
        "constraints.sustained_rubbing_min_rpm" => "--sustained-rubbing-min-rpm".into(),
        "constraints.transient_contact_max_rpm" => "--transient-contact-max-rpm".into(),
        _ => return e,
    };
    FieldError {
        field: flag,
        message: e.message,
    }
}

/// Logs progress to stderr at most every two seconds, and at every change of step.
struct StderrProgress {
    last: Mutex<(Instant, String)>,
}

impl PipelineObserver for StderrProgress {
    fn progress(&self, fraction: f64, report: &Report<'_>) {
        let message = report.message;
        let Ok(mut last) = self.last.lock() else {
            return;
        };
        // The step is the message up to its counter ("structure samples: 3 of 40 …").
        let step = message.split(':').next().unwrap_or(message).to_string();
        if last.0.elapsed() >= Duration::from_secs(2) || step != last.1 {
            tracing::info!(percent = (100.0 * fraction).round() as u32, "{message}");
            *last = (Instant::now(), step);
        }
    }
}

/// Runs the optimisation and renders it.
pub fn run_optimize(args: &OptimizeArgs) -> Result<String, CliError> {
    let (spec, source_name) = super::load_design(args.design.as_deref(), args.preset)?;
    let settings = OptimizationSettings {
        strategy: args.strategy,
        mode: args.mode,
        samples: args.samples,
        population: args.population,
        generations: args.generations,
        seed: args.seed,
        objectives: ObjectivesSpec {
            names: args.objectives.clone(),
            ..ObjectivesSpec::default()
        },
        constraints: ConstraintsSpec {
            critical_rubbing_min_rpm: args.critical_rubbing_min_rpm.0,
            sustained_rubbing_min_rpm: SustainedLimitSpec(args.sustained_rubbing_min_rpm),
            transient_contact_max_rpm: TransientLimitSpec(args.transient_contact_max_rpm),
            ..ConstraintsSpec::default()
        },
        ..OptimizationSettings::default()
    };
    let invalid = |errors: Vec<FieldError>| CliError::Invalid {
        source_name: format!("optimisation of the {source_name}"),
        errors: errors.into_iter().map(flag_name).collect(),
    };
    let base = spec.engine_design().map_err(|mut errs| {
        errs.extend(settings.validate());
        invalid(errs)
    })?;
    let request = settings.to_pipeline(base, None).map_err(invalid)?;
    tracing::info!(
        strategy = ?request.strategy,
        mode = ?request.mode,
        samples = request.samples,
        population = request.population,
        generations = request.generations,
        seed = request.seed,
        "optimisation started"
    );
    let observer = StderrProgress {
        last: Mutex::new((Instant::now(), String::new())),
    };
    let result = wetclutch_groove::optimize(&request, &observer).map_err(|e| match e {
        PipelineError::Invalid { .. } => invalid(vec![pipeline_field_error(&e)]),
        other => CliError::Engine(other.to_string()),
    })?;
    tracing::info!(
        true_evaluations = result.true_evaluations,
        "optimisation finished"
    );
    Ok(match args.format {
        Format::Csv => pareto_csv(&result),
        Format::Json => {
            let mut s = serde_json::to_string_pretty(&result)
                .map_err(|e| CliError::Engine(e.to_string()))?;
            s.push('\n');
            s
        }
    })
}
