//! A run from start to end: the entry points ([`optimize`], [`resume`], [`optimize_with`]),
//! the base design first, then the stages of the strategy, the outcome against the base, the
//! comparison, and how a run ends (finished, or suspended for want of a batch's results).

use std::sync::atomic::AtomicUsize;

use wetclutch_optim::OptimError;

use super::base;
use super::batches::Batches;
use super::comparison;
use super::progress::Report;
use super::request::{rubbing_limits, validate};
use super::stage::Run;
use super::{
    BatchStep, BatchStore, EvaluationBatch, Evaluator, GrooveSource, InProcess, ModelFailure,
    NoFeasibleHint, OptimizationRequest, OptimizationResult, Outcome, PipelineError,
    PipelineObserver, Replay, StageResult, Strategy,
};
use crate::metrics::{Detail, RubbingLimits};
use crate::problem::{Formulation, Stage};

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
    /// The batch to evaluate ([`evaluate_batch`](super::evaluate_batch) or, in parts,
    /// [`evaluate_part`](super::evaluate_part)).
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
    observer.progress(0.0, &Report::says("the base design with its own grooves"));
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
        &Report::says(
            "comparison with the base design, radial, spiral70 and random feasible designs",
        ),
    );
    let comparison = comparison::compare(&run, knee.as_ref(), &stages)?;
    observer.progress(1.0, &Report::says("done"));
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
pub(super) enum Halt {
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
