//! One optimisation on many workers (issue 13): the optimisation's side (run from the stored
//! evaluations, suspend at the first batch without them) and the `evaluation` kind that
//! evaluates one part of a batch on any worker. The store's side is [`crate::store::fan_out`].
//!
//! The optimisation's result does not depend on how its batches were cut or spread: the
//! pipeline is deterministic given its request and its batches' results, each design's
//! figures are a pure function of the request and the batch, and every result crosses the
//! database as JSON that gives back the same `f64`s (`float_roundtrip`). So it is
//! byte-identical to the in-process run, on any number of workers.

use std::collections::BTreeMap;
use std::ops::Range;

use serde::{Deserialize, Serialize};
use wetclutch_groove::{
    evaluate_part, BatchPart, BatchResult, EvaluationBatch, OptimizationRequest, PipelineError,
    Suspension,
};

use super::{
    prepare_stored, JobError, JobExecutor, JobFailure, JobResults, JobRun, Progress,
    ProgressObserver,
};
use crate::schema::JobKind;
use crate::schema::OptimizationJobRequest;
use crate::store::fan_out::{EvaluatedPart, FanOut, StoredBatch};

/// The request of a part job: everything its worker needs, so it reads nothing else.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PartRequest {
    /// The optimisation the part belongs to.
    pub job_id: String,
    /// The optimisation's stored request (JSON): the batch's designs are evaluated under it.
    pub request: String,
    pub batch: EvaluationBatch,
    /// The designs of the batch this part evaluates.
    pub range: Range<usize>,
}

fn unreadable(what: &str, e: impl std::fmt::Display) -> JobFailure {
    JobFailure::Permanent(JobError::message(format!("{what} is unreadable: {e}")))
}

/// The batch results of a fanned-out optimisation so far, by ordinal.
pub fn batch_results(stored: &[StoredBatch]) -> Result<BTreeMap<usize, BatchResult>, JobFailure> {
    let mut results = BTreeMap::new();
    for b in stored {
        let batch: EvaluationBatch =
            serde_json::from_str(&b.batch).map_err(|e| unreadable("a stored batch", e))?;
        let parts: Vec<BatchPart> = b
            .parts
            .iter()
            .map(|p| serde_json::from_str(p).map_err(|e| unreadable("a stored part", e)))
            .collect::<Result<_, _>>()?;
        // An optimisation runs again only once all its parts are stored, so a batch short of
        // parts is damage, not work in progress (assembling it says what is missing).
        let result = BatchResult::assemble(&batch, parts).map_err(|e| {
            JobFailure::Permanent(JobError::message(format!("stored evaluations: {e}")))
        })?;
        results.insert(batch.id.ordinal, result);
    }
    Ok(results)
}

/// What a suspended optimisation stores and enqueues: its batch cut into parts of at most
/// `part_size` designs.
pub fn fan_out(
    job_id: &str,
    request: &str,
    suspension: &Suspension,
    part_size: usize,
) -> Result<FanOut, JobFailure> {
    let batch = &suspension.batch;
    let parts = batch
        .part_ranges(part_size)
        .into_iter()
        .map(|range| {
            serde_json::to_string(&PartRequest {
                job_id: job_id.to_string(),
                request: request.to_string(),
                batch: batch.clone(),
                range,
            })
            .map_err(|e| unreadable("a part request", e))
        })
        .collect::<Result<_, _>>()?;
    Ok(FanOut {
        ordinal: batch.id.ordinal as i64,
        batch: serde_json::to_string(batch).map_err(|e| unreadable("a batch", e))?,
        parts,
        progress_from: suspension.progress_from,
        progress_to: suspension.progress_to,
        message: suspension.message.clone(),
        stage: batch.id.stage.clone(),
    })
}

/// Evaluates one part of a fanned-out optimisation's batch.
pub struct EvaluationExecutor;

impl JobExecutor for EvaluationExecutor {
    fn kind(&self) -> JobKind {
        JobKind::Evaluation
    }

    fn execute(&self, run: &JobRun<'_>, progress: &Progress) -> Result<JobResults, JobFailure> {
        let part: PartRequest =
            serde_json::from_str(run.request).map_err(|e| unreadable("the part request", e))?;
        let (_, pipeline): (_, OptimizationRequest) = prepare_stored::<OptimizationJobRequest>(
            &part.request,
            "invalid optimisation request",
        )?;
        let start = part.range.start;
        match evaluate_part(
            &pipeline,
            &part.batch,
            part.range,
            &ProgressObserver(progress),
        ) {
            Ok(evaluated) => Ok(JobResults::EvaluationPart(EvaluatedPart {
                parent_id: part.job_id,
                ordinal: part.batch.id.ordinal as i64,
                start: start as i64,
                part: serde_json::to_string(&evaluated)
                    .map_err(|e| unreadable("an evaluated part", e))?,
            })),
            Err(PipelineError::Cancelled) => Err(progress.stopped()),
            Err(e) => Err(JobFailure::Permanent(JobError::message(e.to_string()))),
        }
    }
}
