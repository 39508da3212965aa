//! The optimisation pipeline of MODEL.md §7 (paper §4.3–4.4). Every stage leaves an artefact
//! in [`OptimizationResult`], so a decision can be audited later:
//!
//! 1. optimal Latin hypercube, each sample evaluated on the true model (full metrics);
//! 2. sensitivity (standardised regression coefficients, Spearman) of each variable;
//! 3. elliptical-basis surrogates, one per objective and one per constrained rubbing speed,
//!    with k-fold cross-validated R² and RMSE;
//! 4. NSGA-II on the surrogates (geometry constraints exact, rubbing constraints from their
//!    surrogates) for the Pareto front, and the multi-island GA for single-objective
//!    scalarisations;
//! 5. verification: every candidate re-evaluated on the true model, which decides feasibility;
//!    the served front is the non-dominated subset of the feasible verified designs, and the
//!    others are kept, marked.
//!
//! Strategy `sequential` runs stages 1–5 on the structure [N_g, h_g, w_g, δ_r] with the base
//! design's initial profile θ⁰ and zero offsets (radial unless the base has another), then again on the profile [φ₁..φ₄] with the structure of the first knee fixed;
//! `joint` runs them once on all eight variables. Mode `direct` replaces 1–4 by NSGA-II on the
//! true model. Finally the knee design is swept against `radial`, `spiral70` and five random
//! feasible samples (paper Table 4, Figure 12).
//!
//! The rubbing threshold (MODEL.md §7): every true-model evaluation yields its contact bands up
//! to max_rpm, hence the first-contact speed n_c and the sustained rubbing speed. By default
//! the optimum may not start rubbing earlier than the base design with its own grooves (that
//! speed is computed once per run and reported); the first-contact limit is off by default.
//!
//! Determinism: every random choice comes from the request's seed, drawn serially; designs are
//! evaluated in parallel with order-preserving collection, so the result is the same on any
//! number of threads.
//!
//! Module map: [`results`] (the artefact types), `surrogate` and `direct` (the two searches
//! of a stage), `front` (verification and the knee), `comparison` (paper Table 4).

mod comparison;
mod direct;
mod front;
pub mod results;
mod surrogate;

use crate::metrics::{self, DesignMetrics, Detail, ObjectiveSettings, RubbingLimits};
use crate::objectives::{validate_objectives, Objective, DEFAULT_OBJECTIVES};
use crate::problem::{Formulation, GrooveProblem, Stage};
use crate::variables::GrooveBounds;
use rayon::prelude::*;
pub use results::{
    ChangePct, ComparisonEntry, CurvePoint, EvaluatedGroove, LimitSource, OptimizationResult,
    ParetoDesign, Rejection, RubbingLimitsReport, ScalarisedOptimum, SensitivityReport,
    StageResult, SurrogateOutput, SurrogateReport, VerificationSummary,
};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};
use wetclutch_engine::groove::GrooveLimits;
use wetclutch_engine::{Design, Grooves, InitialProfile, Pack, SweepError};
use wetclutch_optim::{
    nsga2, Control, GenerationRecord, Individual, Nsga2Config, OptimError, Problem,
};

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

/// Island GA settings for the scalarisations (MODEL.md §7 stage 4).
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

/// A rubbing-threshold limit as requested (MODEL.md §7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LimitRequest {
    /// The default: the base design's own sustained rubbing speed; off for first contact.
    Default,
    /// Switched off (`null`).
    Off,
    /// At least this speed [rpm].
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
    /// Two or three objectives (MODEL.md §7); default T_s and T_high.
    pub objectives: Vec<Objective>,
    /// On the first-contact speed; default off.
    pub critical_rubbing_min_rpm: LimitRequest,
    /// On the sustained rubbing speed; default the base design's own.
    pub sustained_rubbing_min_rpm: LimitRequest,
    pub strategy: Strategy,
    pub mode: Mode,
    pub samples: usize,
    pub population: usize,
    pub generations: usize,
    pub islands: IslandSettings,
    pub seed: u64,
}

impl Default for OptimizationRequest {
    /// MODEL.md §7 defaults on the reference design.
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
            strategy: Strategy::default(),
            mode: Mode::default(),
            samples: 150,
            population: 100,
            generations: 200,
            islands: IslandSettings::default(),
            seed: 1,
        }
    }
}

/// Progress and cooperative cancellation of a run (called from worker threads).
pub trait PipelineObserver: Sync {
    /// `fraction` of the whole run is done; `message` says what is running.
    fn progress(&self, _fraction: f64, _message: &str) {}
    fn cancelled(&self) -> bool {
        false
    }
}

impl PipelineObserver for () {}

/// Why a run stopped without a result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PipelineError {
    #[error("{field}: {reason}")]
    Invalid { field: String, reason: String },
    #[error("cancelled")]
    Cancelled,
    #[error("optimiser: {0}")]
    Optimiser(OptimError),
    #[error("model: {0}")]
    Model(#[from] SweepError),
}

impl From<OptimError> for PipelineError {
    fn from(e: OptimError) -> Self {
        match e {
            OptimError::Cancelled { .. } => PipelineError::Cancelled,
            other => PipelineError::Optimiser(other),
        }
    }
}

const RANDOM_BASELINES: usize = 5;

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
    Pack::new(&request.base).map_err(|e| invalid(&format!("design.{}", e.field), e.reason))?;
    Ok(())
}

/// Resolves the requested rubbing limits against the base design's own figures.
fn rubbing_limits(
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
    (
        RubbingLimits {
            critical_min_rpm: critical,
            sustained_min_rpm: sustained,
        },
        RubbingLimitsReport {
            critical_rubbing_min_rpm: critical,
            critical_source,
            sustained_rubbing_min_rpm: sustained,
            sustained_source,
        },
    )
}

/// Runs the pipeline (module documentation).
pub fn optimize(
    request: &OptimizationRequest,
    observer: &dyn PipelineObserver,
) -> Result<OptimizationResult, PipelineError> {
    validate(request)?;
    observer.progress(0.0, "the base design with its own grooves");
    let mut base_design = request.base.clone();
    base_design.model.low_speed_max_rpm = request.settings.low_speed_max_rpm;
    let base = metrics::evaluate_metrics(
        &base_design,
        &request.settings,
        &request.limits,
        &RubbingLimits::default(),
        Detail::Report,
    )?;
    let (rubbing, rubbing_limits) = rubbing_limits(request, &base);
    let formulation = Formulation {
        objectives: request.objectives.clone(),
        settings: request.settings,
        limits: request.limits,
        rubbing,
    };
    let run = Run {
        request,
        formulation: &formulation,
        observer,
        evaluations: AtomicUsize::new(1),
    };
    let stages = match request.strategy {
        Strategy::Joint => vec![run.stage("joint", Stage::Joint, (0.0, 0.9))?],
        Strategy::Sequential => {
            let structure = run.stage("structure", Stage::Structure, (0.0, 0.45))?;
            let knee = structure.answer().design.variables.0;
            let fixed = [knee[0], knee[1], knee[2], knee[3]];
            let profile = run.stage("profile", Stage::Profile { structure: fixed }, (0.45, 0.9))?;
            vec![structure, profile]
        }
    };
    let knee = stages.last().expect("one stage at least").answer().clone();
    observer.progress(
        0.9,
        "comparison with radial, spiral70 and random feasible designs",
    );
    let comparison = comparison::compare(&run, &knee, &stages)?;
    observer.progress(1.0, "done");
    Ok(OptimizationResult {
        strategy: request.strategy,
        mode: request.mode,
        seed: request.seed,
        objectives: request.objectives.clone(),
        settings: request.settings,
        constraints: formulation.constraint_names(),
        rubbing_limits,
        base,
        stages,
        knee,
        comparison,
        true_evaluations: run.evaluations.into_inner(),
    })
}

/// What one stage's search leaves behind, before verification (`surrogate` or `direct`).
struct StageSearch {
    samples: Vec<EvaluatedGroove>,
    screened_out: usize,
    sensitivity: Option<SensitivityReport>,
    surrogate: Option<SurrogateReport>,
    /// The search's first front, verified on the true model (not yet classified).
    candidates: Vec<ParetoDesign>,
    history: Vec<GenerationRecord>,
    hypervolume_reference: Vec<f64>,
    scalarised: Vec<ScalarisedOptimum>,
}

/// State shared by the stages of one run.
struct Run<'a> {
    request: &'a OptimizationRequest,
    formulation: &'a Formulation,
    observer: &'a dyn PipelineObserver,
    evaluations: AtomicUsize,
}

impl Run<'_> {
    fn check_cancel(&self) -> Result<(), PipelineError> {
        if self.observer.cancelled() {
            Err(PipelineError::Cancelled)
        } else {
            Ok(())
        }
    }

    fn problem(&self, stage: Stage) -> GrooveProblem {
        let r = self.request;
        GrooveProblem::new(
            &r.base,
            r.initial.clone(),
            &r.bounds,
            self.formulation.clone(),
            stage,
        )
    }

    /// True-model metrics of many designs at `detail` or more (the formulation's), in
    /// parallel (order kept), with progress over `span` of the run.
    fn evaluate_all(
        &self,
        problem: &GrooveProblem,
        designs: &[Vec<f64>],
        detail: Detail,
        span: (f64, f64),
        what: &str,
    ) -> Result<Vec<EvaluatedGroove>, PipelineError> {
        let done = AtomicUsize::new(0);
        let total = designs.len().max(1);
        designs
            .par_iter()
            .map(|x| {
                self.check_cancel()?;
                let out = self.evaluate_one(problem, x, detail);
                let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                let fraction = span.0 + (span.1 - span.0) * k as f64 / total as f64;
                self.observer.progress(
                    fraction,
                    &format!("{what}: {k} of {total} designs on the true model"),
                );
                Ok(out)
            })
            .collect()
    }

    fn evaluate_one(&self, problem: &GrooveProblem, x: &[f64], detail: Detail) -> EvaluatedGroove {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let variables = problem.stage.full(x);
        self.evaluate_design(&problem.design(x), variables, detail)
    }

    /// The metrics of one design in the run's formulation, at `detail` or more.
    fn evaluate_design(
        &self,
        design: &Design,
        variables: crate::variables::GrooveVector,
        detail: Detail,
    ) -> EvaluatedGroove {
        let f = self.formulation;
        match f.metrics(design, detail) {
            Ok(m) => EvaluatedGroove {
                variables,
                objectives: Some(f.values(&m)),
                metrics: Some(m),
                error: None,
            },
            Err(e) => EvaluatedGroove {
                variables,
                metrics: None,
                objectives: None,
                error: Some(e.to_string()),
            },
        }
    }

    /// Stages 1–5 for one group of variables, over `span` of the run's progress.
    fn stage(
        &self,
        name: &str,
        stage: Stage,
        span: (f64, f64),
    ) -> Result<StageResult, PipelineError> {
        self.check_cancel()?;
        let problem = self.problem(stage);
        let names: Vec<String> = crate::variables::VARIABLE_NAMES[stage.indices()]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let seed = self.request.seed ^ stage_salt(name);
        let search = match self.request.mode {
            Mode::Surrogate => surrogate::search(self, &problem, name, &names, seed, span)?,
            Mode::Direct => direct::search(self, &problem, name, seed, span)?,
        };
        let mut verified = front::classify(search.candidates, self.formulation);
        // The designs the stage reports as its answer get the reporting sweep.
        self.observer.progress(
            span.1,
            &format!("{name}: contact bands of the front designs"),
        );
        let with_sweep = |designs: &mut Vec<ParetoDesign>| -> Result<(), PipelineError> {
            let xs: Vec<Vec<f64>> = designs
                .iter()
                .map(|p| p.design.variables.0[stage.indices()].to_vec())
                .collect();
            let reported = self.evaluate_all(
                &problem,
                &xs,
                Detail::Report,
                (span.1, span.1),
                &format!("{name} front"),
            )?;
            for (p, r) in designs.iter_mut().zip(reported) {
                p.design = r;
            }
            Ok(())
        };
        with_sweep(&mut verified.front)?;
        if let Some(fallback) = verified.fallback.take() {
            let mut one = vec![fallback];
            with_sweep(&mut one)?;
            verified.fallback = one.pop();
        }
        Ok(StageResult {
            name: name.into(),
            variables: names,
            samples: search.samples,
            screened_out: search.screened_out,
            sensitivity: search.sensitivity,
            surrogate: search.surrogate,
            pareto: verified.front,
            rejected: verified.rejected,
            verification: verified.summary,
            history: search.history,
            hypervolume_reference: search.hypervolume_reference,
            scalarised: search.scalarised,
            knee: verified.knee,
            fallback: verified.fallback,
        })
    }

    /// NSGA-II with progress per generation and cancellation between generations. Returns
    /// the unique members of the first front (the feasible ones, or, when none is feasible,
    /// the least-violating rank), the history and the evaluations spent.
    fn nsga(
        &self,
        problem: &dyn Problem,
        seed: u64,
        reference: &[f64],
        span: (f64, f64),
        name: &str,
    ) -> Result<(Vec<Individual>, Vec<GenerationRecord>, usize), PipelineError> {
        let r = self.request;
        let config = Nsga2Config {
            population: r.population,
            generations: r.generations,
            seed,
            hypervolume_reference: Some(reference.to_vec()),
            ..Nsga2Config::default()
        };
        let generations = r.generations as f64;
        let result = nsga2(problem, &config, &mut |g| {
            let f = span.0 + (span.1 - span.0) * g.generation as f64 / generations;
            self.observer.progress(
                f,
                &format!(
                    "{name}: NSGA-II generation {} of {}",
                    g.generation, r.generations
                ),
            );
            if self.observer.cancelled() {
                Control::Cancel
            } else {
                Control::Continue
            }
        })?;
        let feasible = result.pareto_front();
        let first: Vec<&Individual> = if feasible.is_empty() {
            result.population.iter().filter(|i| i.rank == 0).collect()
        } else {
            feasible
        };
        let mut front: Vec<Individual> = Vec::new();
        for ind in first {
            if !front.iter().any(|f| f.x == ind.x) {
                front.push(ind.clone());
            }
        }
        front.sort_by(|a, b| a.objectives[0].total_cmp(&b.objectives[0]));
        Ok((front, result.history, result.evaluations))
    }

    /// The metrics of the base design with `grooves`, at `detail` or more.
    fn baseline(&self, grooves: Grooves, detail: Detail) -> Result<DesignMetrics, PipelineError> {
        let f = self.formulation;
        let mut d = self.request.base.clone();
        d.model.low_speed_max_rpm = f.settings.low_speed_max_rpm;
        d.grooves = Some(grooves);
        Ok(f.metrics(&d, detail)?)
    }
}

/// A salt per stage so that stages draw independent random streams from one seed.
fn stage_salt(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Hypervolume reference point in minimised objectives: beyond the worst value of each by a
/// tenth of its magnitude (1.1 × the worst torque; for a negated rubbing speed, 0.9 × it).
fn hypervolume_reference(minimised: &[Vec<f64>]) -> Vec<f64> {
    let m = minimised.first().map_or(0, Vec::len);
    (0..m)
        .map(|k| {
            let worst = minimised
                .iter()
                .map(|o| o[k])
                .fold(f64::NEG_INFINITY, f64::max);
            worst + 0.1 * worst.abs()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_point_lies_beyond_every_sample() {
        let samples = vec![vec![2.0, -3000.0], vec![4.0, -1000.0]];
        let r = hypervolume_reference(&samples);
        assert!(
            (r[0] - 4.4).abs() < 1e-12 && (r[1] + 900.0).abs() < 1e-9,
            "{r:?}"
        );
    }
}
