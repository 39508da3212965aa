//! The one door to the true model: every true-model evaluation of a run goes through
//! [`Batches::ask`], which numbers the batches, asks the evaluator, checks its answers and
//! counts the evaluations, so that a replayed run asks for the same batches in the same order.

use std::sync::atomic::{AtomicUsize, Ordering};

use super::progress::SpanObserver;
use super::run::{Halt, Suspension};
use super::{
    BatchStep, Evaluated, EvaluationBatch, Evaluator, GrooveSource, OptimizationRequest,
    PipelineError, PipelineObserver,
};
use crate::metrics::{Detail, RubbingLimits};

/// The one door to the true model: numbers the batches of a run in the order it asks for
/// them, asks the evaluator, checks the answers and counts the evaluations.
pub(super) struct Batches<'a> {
    pub(super) request: &'a OptimizationRequest,
    pub(super) evaluator: &'a dyn Evaluator,
    pub(super) observer: &'a dyn PipelineObserver,
    pub(super) next_ordinal: AtomicUsize,
    pub(super) evaluations: AtomicUsize,
}

impl Batches<'_> {
    /// The figures of `designs` at `detail`, over `span` of the run's progress. An empty
    /// batch is answered at once, without an ordinal (it has nothing to evaluate anywhere).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn ask(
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
            stage,
            generation: match step {
                BatchStep::Generation { generation } => {
                    Some((generation, self.request.generations))
                }
                _ => None,
            },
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
