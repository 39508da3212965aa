//! The evaluation seam (issue 13): a run asks an [`Evaluator`] for each batch of true-model
//! evaluations, and nothing else in the pipeline touches the true model.
//!
//! - [`InProcess`] evaluates every batch at once on the current rayon pool: [`super::optimize`].
//! - [`Replay`] answers from the results of a [`BatchStore`] and has no answer for a batch it
//!   has not seen: the run then stops, [suspended](super::RunOutcome::Suspended) at that
//!   batch. A distributed run is executed from the start again each time a batch is done:
//!   the pipeline is deterministic given its request and answers, so it asks for the same
//!   batches with the same content, is answered from the store up to the first missing one,
//!   and ends, after the last batch, with the result a single process would have computed.

use std::collections::{BTreeMap, HashMap};

use super::batch::{BatchId, BatchResult, EvaluationBatch};
use super::progress::Report;
use super::worker::evaluate_part;
use super::{OptimizationRequest, PipelineError, PipelineObserver};

/// Where a run's true-model evaluations come from.
pub trait Evaluator {
    /// The result of `batch`, `Ok(None)` when it is not available yet (the run suspends), or
    /// an error that ends the run. `observer` is scoped to the batch: its fractions are the
    /// batch's own, 0 to 1. The pipeline checks that a result answers the batch.
    fn answer(
        &self,
        request: &OptimizationRequest,
        batch: &EvaluationBatch,
        observer: &dyn PipelineObserver,
    ) -> Result<Option<BatchResult>, PipelineError>;
}

/// Evaluates every batch in this process, in parallel on the current rayon pool.
pub struct InProcess;

impl Evaluator for InProcess {
    fn answer(
        &self,
        request: &OptimizationRequest,
        batch: &EvaluationBatch,
        observer: &dyn PipelineObserver,
    ) -> Result<Option<BatchResult>, PipelineError> {
        let part = evaluate_part(request, batch, 0..batch.len(), observer)?;
        BatchResult::assemble(batch, vec![part]).map(Some)
    }
}

/// The results a distributed run has so far, by batch ordinal.
pub trait BatchStore {
    /// The result stored for the batch at `id.ordinal`, whatever identity it carries: the
    /// pipeline compares that identity with `id`, so that a result of another run, or of
    /// another version of the pipeline, is an error instead of an answer.
    fn lookup(&self, id: &BatchId) -> Option<BatchResult>;
}

impl BatchStore for BTreeMap<usize, BatchResult> {
    fn lookup(&self, id: &BatchId) -> Option<BatchResult> {
        self.get(&id.ordinal).cloned()
    }
}

impl BatchStore for HashMap<usize, BatchResult> {
    fn lookup(&self, id: &BatchId) -> Option<BatchResult> {
        self.get(&id.ordinal).cloned()
    }
}

/// Answers from a [`BatchStore`]; a batch without a stored result suspends the run.
pub struct Replay<'a>(pub &'a dyn BatchStore);

impl Evaluator for Replay<'_> {
    fn answer(
        &self,
        _request: &OptimizationRequest,
        batch: &EvaluationBatch,
        observer: &dyn PipelineObserver,
    ) -> Result<Option<BatchResult>, PipelineError> {
        let found = self.0.lookup(&batch.id);
        if found.is_some() {
            observer.progress(1.0, &Report::says("evaluated earlier"));
        }
        Ok(found)
    }
}
