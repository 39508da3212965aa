//! The optimisation pipeline of docs/model.md §7 (paper §4.3–4.4). Every stage leaves an artefact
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
//! true model. Finally the knee design is swept against the base design, `radial`, `spiral70`
//! and five random feasible samples (paper Table 4, Figure 12).
//!
//! The rubbing threshold (docs/model.md §7): every true-model evaluation yields its contact bands up
//! to max_rpm, hence the first-contact speed n_c and the sustained rubbing speed. By default
//! the optimum may not start rubbing earlier than the base design with its own grooves (that
//! speed is computed once per run and reported); the first-contact limit is off by default.
//!
//! Determinism: every random choice comes from the request's seed, drawn serially; designs are
//! evaluated in parallel with order-preserving collection, so the result is the same on any
//! number of threads.
//!
//! True-model evaluations: every one of them (the base design, the samples, each direct-mode
//! generation, every verification, the reporting sweeps, the comparison) is asked of an
//! [`Evaluator`] as an [`EvaluationBatch`]. [`optimize`] evaluates them in process;
//! [`optimize_with`] takes any evaluator, and with [`Replay`] a run can stop at a batch that
//! is not evaluated yet ([`RunOutcome::Suspended`]) and be executed again once it is, by any
//! worker ([`evaluate_part`]): the result is the same, bit for bit (issue 13).
//!
//! Module map: [`results`] (the artefact types), [`batch`] (evaluation batches and their
//! results), [`evaluator`] (the seam and its two evaluators), `worker` (the evaluation of a
//! batch), `surrogate` and `direct` (the two searches of a stage), `front` (verification and
//! the knee), `base` (the base design as a candidate and the yardstick of the outcome),
//! `comparison` (paper Table 4).

mod base;
pub mod batch;
mod comparison;
mod direct;
pub mod evaluator;
mod fingerprint;
mod front;
pub mod results;
mod surrogate;
mod worker;

use crate::metrics::{self, DesignMetrics, Detail, ObjectiveSettings, RubbingLimits};
use crate::objectives::{validate_objectives, Objective, DEFAULT_OBJECTIVES};
use crate::problem::{Formulation, GrooveProblem, Stage};
use crate::variables::{GrooveBounds, GrooveVector};
pub use batch::{
    BatchId, BatchPart, BatchResult, BatchStep, ContentHash, Evaluated, EvaluationBatch,
    GrooveSource, ModelFailure,
};
pub use evaluator::{BatchStore, Evaluator, InProcess, Replay};
pub use results::{
    BaseCandidate, CandidateOrigin, ChangePct, ComparisonEntry, CurvePoint, EvaluatedGroove,
    LimitSource, NoFeasibleHint, OptimizationResult, Outcome, ParetoDesign, Rejection,
    RubbingLimitsReport, ScalarisedOptimum, SensitivityReport, StageResult, SurrogateOutput,
    SurrogateReport, VerificationSummary,
};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};
use wetclutch_engine::groove::GrooveLimits;
use wetclutch_engine::{Design, InitialProfile, Pack, SweepError};
use wetclutch_optim::{
    nsga2_batched, BatchEvaluator, BatchedError, Control, GenerationRecord, Individual,
    Nsga2Config, OptimError, Problem,
};
pub use worker::{evaluate_batch, evaluate_part};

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
    /// A design the run cannot do without failed on the model for a reason other than an
    /// invalid design (the engine's message, as a batch result keeps it).
    #[error("model: {0}")]
    ModelFailed(String),
    /// A batch or a batch result that does not belong where it was found: a stored result of
    /// another run or of another version of the pipeline, a tampered batch, parts that do not
    /// cover their batch.
    #[error("{batch}: {reason}")]
    BatchMismatch { batch: String, reason: String },
    /// The model rejected every design a stage verified, so the stage has no answer to go on
    /// with (a budget too small to find a design whose grooves fit, most often).
    #[error(
        "the model rejects every design the {stage} stage verified ({candidates} of them: their \
         grooves do not fit or their formulas break), so it has no answer; give it more samples, \
         a larger population or more generations, or narrower bounds"
    )]
    NoValidDesign { stage: String, candidates: usize },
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
    if let LimitRequest::Rpm(rpm) = request.transient_contact_max_rpm {
        if !(rpm.is_finite() && rpm >= 0.0) {
            return Err(invalid(
                "constraints.transient_contact_max_rpm",
                "must be a width of at least 0 rpm, \"base_design\" or null".into(),
            ));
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

/// How a run with an [`Evaluator`] ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunOutcome {
    Finished(Box<OptimizationResult>),
    /// The evaluator had no answer for a batch: evaluate it and run again (module docs).
    Suspended(Box<Suspension>),
}

/// Where a run stopped for want of a batch's results.
#[derive(Debug, Clone, PartialEq)]
pub struct Suspension {
    /// The batch to evaluate ([`evaluate_batch`] or, in parts, [`evaluate_part`]).
    pub batch: EvaluationBatch,
    /// The fraction of the run done when the batch was asked for, and when it is done: the
    /// fraction after k of the batch's n designs is `from + (to − from)·k/n`.
    pub progress_from: f64,
    pub progress_to: f64,
    /// What the batch is, for a progress message ("joint: NSGA-II generation 3 of 50").
    pub message: String,
    /// True-model evaluations in the batches answered so far, counted as the result's
    /// `true_evaluations`; the run has done `evaluations_done + k` of them once k of this
    /// batch's designs are evaluated, if the batch counts ([`EvaluationBatch::counted_evaluations`]).
    pub evaluations_done: usize,
}

/// Runs the pipeline (module documentation) with every batch evaluated in process.
pub fn optimize(
    request: &OptimizationRequest,
    observer: &dyn PipelineObserver,
) -> Result<OptimizationResult, PipelineError> {
    match optimize_with(request, &InProcess, observer)? {
        RunOutcome::Finished(result) => Ok(*result),
        RunOutcome::Suspended(s) => unreachable!(
            "the in-process evaluator answers every batch, yet {} is pending",
            s.batch.id
        ),
    }
}

/// Runs the pipeline from the start with the results stored so far; the store holds what
/// the evaluations of the batches of earlier suspensions gave (module docs).
pub fn resume(
    request: &OptimizationRequest,
    store: &dyn BatchStore,
    observer: &dyn PipelineObserver,
) -> Result<RunOutcome, PipelineError> {
    optimize_with(request, &Replay(store), observer)
}

/// Runs the pipeline (module documentation), asking `evaluator` for every true-model batch.
pub fn optimize_with(
    request: &OptimizationRequest,
    evaluator: &dyn Evaluator,
    observer: &dyn PipelineObserver,
) -> Result<RunOutcome, PipelineError> {
    match run(request, evaluator, observer) {
        Ok(result) => Ok(RunOutcome::Finished(Box::new(result))),
        Err(Halt::Suspended(s)) => Ok(RunOutcome::Suspended(s)),
        Err(Halt::Failed(e)) => Err(e),
    }
}

fn run(
    request: &OptimizationRequest,
    evaluator: &dyn Evaluator,
    observer: &dyn PipelineObserver,
) -> Result<OptimizationResult, Halt> {
    validate(request)?;
    observer.progress(0.0, "the base design with its own grooves");
    let batches = Batches {
        request,
        evaluator,
        observer,
        next_ordinal: AtomicUsize::new(0),
        evaluations: AtomicUsize::new(0),
    };
    let base = batches
        .ask(
            "base",
            BatchStep::Base,
            Detail::Report,
            RubbingLimits::default(),
            false,
            vec![GrooveSource::Base],
            (0.0, 0.0),
            "the base design",
        )?
        .pop()
        .expect("one result per design")
        .metrics
        .map_err(ModelFailure::into_error)?;
    let (rubbing, rubbing_limits) = rubbing_limits(request, &base);
    let formulation = Formulation {
        objectives: request.objectives.clone(),
        settings: request.settings,
        limits: request.limits,
        rubbing,
    };
    let base_point = base::point(request);
    let base_minimised = formulation.minimised(&formulation.values(&base));
    let run = Run {
        request,
        formulation: &formulation,
        observer,
        batches,
        base_point: base_point.as_ref().ok().copied(),
        base_minimised,
    };
    let stages = match request.strategy {
        Strategy::Joint => vec![valid(run.stage("joint", Stage::Joint, (0.0, 0.9))?)?],
        Strategy::Sequential => {
            let structure = valid(run.stage("structure", Stage::Structure, (0.0, 0.45))?)?;
            let knee = structure.answer().design.variables.0;
            let fixed = [knee[0], knee[1], knee[2], knee[3]];
            let profile = run.stage("profile", Stage::Profile { structure: fixed }, (0.45, 0.9))?;
            vec![structure, valid(profile)?]
        }
    };
    let last = stages.last().expect("one stage at least");
    let knee = last.knee.map(|k| last.pareto[k].clone());
    let outcome = if last.pareto.is_empty() {
        Outcome::NoFeasibleDesign
    } else if last.pareto.iter().any(|p| p.dominates_base) {
        Outcome::Improved
    } else {
        Outcome::BaseIsBest
    };
    let hint = match &knee {
        Some(_) => None,
        None => last.fallback.clone().map(|design| NoFeasibleHint {
            violated: base::violated_constraints(&design),
            design,
        }),
    };
    observer.progress(
        0.9,
        "comparison with the base design, radial, spiral70 and random feasible designs",
    );
    let comparison = comparison::compare(&run, knee.as_ref(), &stages)?;
    observer.progress(1.0, "done");
    let base_candidate = base::candidate(&base_point, request.strategy);
    Ok(OptimizationResult {
        strategy: request.strategy,
        mode: request.mode,
        seed: request.seed,
        objectives: request.objectives.clone(),
        settings: request.settings,
        constraints: formulation.constraint_names(),
        rubbing_limits,
        base,
        base_candidate,
        stages,
        outcome,
        knee,
        hint,
        comparison,
        true_evaluations: run.batches.evaluations.into_inner(),
    })
}

/// Why a run stopped inside the pipeline: an error, or a batch without an answer yet.
enum Halt {
    Failed(PipelineError),
    Suspended(Box<Suspension>),
}

impl From<PipelineError> for Halt {
    fn from(e: PipelineError) -> Self {
        Halt::Failed(e)
    }
}

impl From<OptimError> for Halt {
    fn from(e: OptimError) -> Self {
        Halt::Failed(e.into())
    }
}

/// The one door to the true model: numbers the batches of a run in the order it asks for
/// them, asks the evaluator, checks the answers and counts the evaluations.
struct Batches<'a> {
    request: &'a OptimizationRequest,
    evaluator: &'a dyn Evaluator,
    observer: &'a dyn PipelineObserver,
    next_ordinal: AtomicUsize,
    evaluations: AtomicUsize,
}

impl Batches<'_> {
    /// The figures of `designs` at `detail`, over `span` of the run's progress. An empty
    /// batch is answered at once, without an ordinal (it has nothing to evaluate anywhere).
    #[allow(clippy::too_many_arguments)]
    fn ask(
        &self,
        stage: &str,
        step: BatchStep,
        detail: Detail,
        rubbing: RubbingLimits,
        curves: bool,
        designs: Vec<GrooveSource>,
        span: (f64, f64),
        what: &str,
    ) -> Result<Vec<Evaluated>, Halt> {
        if designs.is_empty() {
            return Ok(Vec::new());
        }
        if self.observer.cancelled() {
            return Err(PipelineError::Cancelled.into());
        }
        let ordinal = self.next_ordinal.fetch_add(1, Ordering::Relaxed);
        let batch = EvaluationBatch::new(ordinal, stage, step, detail, rubbing, curves, designs);
        let scoped = SpanObserver {
            run: self.observer,
            span,
            what,
        };
        match self.evaluator.answer(self.request, &batch, &scoped)? {
            Some(result) => {
                let items = result.answering(&batch)?;
                self.evaluations
                    .fetch_add(batch.counted_evaluations(), Ordering::Relaxed);
                Ok(items)
            }
            None => Err(Halt::Suspended(Box::new(Suspension {
                batch,
                progress_from: span.0,
                progress_to: span.1,
                message: what.to_string(),
                evaluations_done: self.evaluations.load(Ordering::Relaxed),
            }))),
        }
    }
}

/// A stage whose answer the model can evaluate, which the next stage and the comparison build
/// on; otherwise [`PipelineError::NoValidDesign`].
fn valid(stage: StageResult) -> Result<StageResult, PipelineError> {
    if stage.answer().design.metrics.is_some() {
        Ok(stage)
    } else {
        Err(PipelineError::NoValidDesign {
            stage: stage.name.clone(),
            candidates: stage.pareto.len() + stage.rejected.len(),
        })
    }
}

/// The progress message after an NSGA-II generation. It ends with the generation's
/// hypervolume when there is one (`…, hypervolume 0.0123`), so that a client can draw the
/// history live from the progress alone.
fn generation_message(stage: &str, g: &GenerationRecord, generations: usize) -> String {
    let mut message = format!(
        "{stage}: NSGA-II generation {} of {generations}",
        g.generation
    );
    if let Some(hv) = g.hypervolume {
        message.push_str(&format!(", hypervolume {hv}"));
    }
    message
}

/// The run's observer as a batch sees it: the batch's fractions mapped onto its span of the
/// run, its messages prefixed with what the batch is.
struct SpanObserver<'a> {
    run: &'a dyn PipelineObserver,
    span: (f64, f64),
    what: &'a str,
}

impl PipelineObserver for SpanObserver<'_> {
    fn progress(&self, fraction: f64, message: &str) {
        let (from, to) = self.span;
        self.run.progress(
            from + (to - from) * fraction,
            &format!("{}: {message}", self.what),
        );
    }

    fn cancelled(&self) -> bool {
        self.run.cancelled()
    }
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
    batches: Batches<'a>,
    /// The base design's variables, when they are a point of the search space.
    base_point: Option<GrooveVector>,
    /// The base design's objectives as the optimisers minimise them.
    base_minimised: Vec<f64>,
}

impl Run<'_> {
    /// The base design's variables of `stage`, when it is a point of that stage's space: every
    /// variable of a joint stage; the structure when its offsets are zero (the structure stage
    /// has none); its offsets on the profile stage's fixed structure.
    fn stage_seed(&self, stage: &Stage) -> Option<Vec<f64>> {
        base::stage_seed(&self.base_point?, stage)
    }

    /// Marks the verified designs that dominate the base design on the true model.
    fn mark_dominance(&self, designs: &mut [ParetoDesign]) {
        for p in designs {
            p.dominates_base = p.design.feasible()
                && p.design.objectives.as_ref().is_some_and(|o| {
                    base::dominates_beyond_rounding(
                        &self.formulation.minimised(o),
                        &self.base_minimised,
                    )
                });
        }
    }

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

    /// The detail an evaluation at `at_least` gets in this run: the formulation's, or the
    /// reporting sweep when asked for.
    fn detail(&self, at_least: Detail) -> Detail {
        match at_least {
            Detail::Report => Detail::Report,
            Detail::Search => self.formulation.detail(),
        }
    }

    /// The figures of the groove designs `sources` on the run's formulation at `at_least`,
    /// asked as one batch, over `span` of the run's progress.
    fn evaluate(
        &self,
        stage: &str,
        step: BatchStep,
        sources: Vec<GrooveSource>,
        at_least: Detail,
        span: (f64, f64),
        what: &str,
    ) -> Result<Vec<Evaluated>, Halt> {
        self.batches.ask(
            stage,
            step,
            self.detail(at_least),
            self.formulation.rubbing,
            false,
            sources,
            span,
            what,
        )
    }

    /// True-model figures of the designs with the full groove vectors `variables`, as
    /// artefacts (objectives in their units, or the model's refusal).
    fn evaluate_all(
        &self,
        stage: &str,
        step: BatchStep,
        variables: Vec<GrooveVector>,
        at_least: Detail,
        span: (f64, f64),
        what: &str,
    ) -> Result<Vec<EvaluatedGroove>, Halt> {
        let sources = variables
            .iter()
            .copied()
            .map(GrooveSource::Variables)
            .collect();
        let items = self.evaluate(stage, step, sources, at_least, span, what)?;
        let f = self.formulation;
        Ok(variables
            .into_iter()
            .zip(items)
            .map(|(variables, item)| match item.metrics {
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
                    error: Some(e.message),
                },
            })
            .collect())
    }

    /// Stages 1–5 for one group of variables, over `span` of the run's progress.
    fn stage(&self, name: &str, stage: Stage, span: (f64, f64)) -> Result<StageResult, Halt> {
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
        let with_sweep = |designs: &mut Vec<ParetoDesign>, step: BatchStep| -> Result<(), Halt> {
            let variables = designs.iter().map(|p| p.design.variables).collect();
            let reported = self.evaluate_all(
                name,
                step,
                variables,
                Detail::Report,
                (span.1, span.1),
                &format!("{name} front"),
            )?;
            for (p, r) in designs.iter_mut().zip(reported) {
                p.design = r;
            }
            Ok(())
        };
        with_sweep(&mut verified.front, BatchStep::FrontReport)?;
        front::recheck_on_report(&mut verified, self.formulation);
        self.mark_dominance(&mut verified.front);
        self.mark_dominance(&mut verified.rejected);
        if let Some(fallback) = verified.fallback.take() {
            let mut one = vec![fallback];
            with_sweep(&mut one, BatchStep::FallbackReport)?;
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

    /// NSGA-II with each generation's batch asked of `evaluate`, progress per generation and
    /// cancellation between generations. Returns the unique members of the first front (the
    /// feasible ones, or, when none is feasible, the least-violating rank) and the history.
    #[allow(clippy::too_many_arguments)]
    fn nsga(
        &self,
        problem: &dyn Problem,
        stage: Stage,
        evaluate: &mut BatchEvaluator<'_, Halt>,
        seed: u64,
        reference: &[f64],
        span: (f64, f64),
        name: &str,
    ) -> Result<(Vec<Individual>, Vec<GenerationRecord>), Halt> {
        let r = self.request;
        let config = Nsga2Config {
            population: r.population,
            generations: r.generations,
            seed,
            hypervolume_reference: Some(reference.to_vec()),
            seeds: self.stage_seed(&stage).into_iter().collect(),
            ..Nsga2Config::default()
        };
        let generations = r.generations as f64;
        let result = nsga2_batched(problem, &config, evaluate, &mut |g| {
            let f = span.0 + (span.1 - span.0) * g.generation as f64 / generations;
            self.observer
                .progress(f, &generation_message(name, g, r.generations));
            if self.observer.cancelled() {
                Control::Cancel
            } else {
                Control::Continue
            }
        })
        .map_err(|e| match e {
            BatchedError::Optim(e) => Halt::from(e),
            BatchedError::Interrupted(halt) => halt,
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
        Ok((front, result.history))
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

    #[test]
    fn a_generation_message_carries_its_hypervolume_when_there_is_one() {
        let mut g = GenerationRecord {
            generation: 3,
            evaluations: 120,
            feasible: 10,
            front_size: 4,
            hypervolume: Some(0.25),
        };
        assert_eq!(
            generation_message("joint", &g, 50),
            "joint: NSGA-II generation 3 of 50, hypervolume 0.25"
        );
        g.hypervolume = None;
        assert_eq!(
            generation_message("joint", &g, 50),
            "joint: NSGA-II generation 3 of 50"
        );
    }
}
