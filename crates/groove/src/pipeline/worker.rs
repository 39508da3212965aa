//! The evaluation of a batch, or of a part of one: what any worker does with a batch, and what
//! the in-process evaluator does with every batch. Each design's figures are a pure function
//! of the request and the batch, evaluated in parallel (rayon) and collected in order, so a
//! batch has the same result on any machine, any number of threads, cut into any parts.

use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use wetclutch_engine::{Design, Pack, SweepError};

use super::batch::{BatchPart, BatchResult, Evaluated, EvaluationBatch, ModelFailure};
use super::progress::Report;
use super::{CurvePoint, OptimizationRequest, PipelineError, PipelineObserver};
use crate::metrics::{evaluate_metrics, evaluate_metrics_with, DesignMetrics};
use crate::robust::{robust_figures, rubbing_probability, sample_metrics};

/// The whole of `batch`, on the current rayon pool, without progress or cancellation.
/// `request` is the request of the run the batch belongs to.
pub fn evaluate_batch(
    request: &OptimizationRequest,
    batch: &EvaluationBatch,
) -> Result<BatchResult, PipelineError> {
    let part = evaluate_part(request, batch, 0..batch.len(), &())?;
    BatchResult::assemble(batch, vec![part])
}

/// The designs `range` of `batch` (see [`EvaluationBatch::part_ranges`]). The observer gets
/// the fraction of the part done after each design ("k of n designs on the true model") and
/// is asked before each design whether to stop, which ends the part with
/// [`PipelineError::Cancelled`]. A batch whose content does not match its identity is refused
/// ([`PipelineError::BatchMismatch`]).
pub fn evaluate_part(
    request: &OptimizationRequest,
    batch: &EvaluationBatch,
    range: Range<usize>,
    observer: &dyn PipelineObserver,
) -> Result<BatchPart, PipelineError> {
    batch.verify()?;
    let Some(designs) = batch.designs.get(range.clone()) else {
        return Err(PipelineError::Invalid {
            field: "range".into(),
            reason: format!(
                "designs {}..{} are not in a batch of {}",
                range.start,
                range.end,
                batch.len()
            ),
        });
    };
    let mut base = request.base.clone();
    base.model.low_speed_max_rpm = request.settings.low_speed_max_rpm;
    let done = AtomicUsize::new(0);
    let total = designs.len();
    let items = designs
        .par_iter()
        .map(|source| {
            if observer.cancelled() {
                return Err(PipelineError::Cancelled);
            }
            let item = evaluate_one(request, batch, &source.design(&base, &request.initial));
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            observer.progress(
                k as f64 / total as f64,
                &Report::says(&format!("{k} of {total} designs on the true model"))
                    .at(k, total, "design"),
            );
            Ok(item)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(BatchPart {
        id: batch.id.clone(),
        start: range.start,
        items,
    })
}

fn evaluate_one(
    request: &OptimizationRequest,
    batch: &EvaluationBatch,
    design: &Design,
) -> Evaluated {
    let figures = design_metrics(request, batch, design).and_then(|m| {
        let curve = if batch.curves {
            Some(curve(design, request)?)
        } else {
            None
        };
        Ok((m, curve))
    });
    match figures {
        Ok((m, curve)) => Evaluated {
            metrics: Ok(m),
            curve,
        },
        Err(e) => Evaluated {
            metrics: Err(ModelFailure::from(&e)),
            curve: None,
        },
    }
}

/// The figures of `design` at the batch's detail and limits; in a robust run also over the
/// tolerance samples (docs/model.md §10), which come first, since the chance constraint checks
/// their share of early sustained rubbing. A sample the model rejects makes the candidate
/// fail as a whole: its statistics would describe other tolerances than those requested.
fn design_metrics(
    request: &OptimizationRequest,
    batch: &EvaluationBatch,
    design: &Design,
) -> Result<DesignMetrics, SweepError> {
    let Some(robustness) = &request.robust else {
        return evaluate_metrics(
            design,
            &request.settings,
            &request.limits,
            &batch.rubbing,
            batch.detail,
        );
    };
    let samples = sample_metrics(
        design.grooves.as_ref(),
        &robustness.samples,
        &request.settings,
        &request.limits,
        robustness.sample_detail(&request.objectives),
    )?;
    let probability = rubbing_probability(&samples, batch.rubbing.sustained_min_rpm);
    let mut m = evaluate_metrics_with(
        design,
        &request.settings,
        &request.limits,
        &batch.rubbing,
        batch.detail,
        probability,
    )?;
    m.robust = Some(robust_figures(
        robustness,
        &request.objectives,
        request.settings.max_rpm,
        &m,
        &samples,
        probability,
    ));
    Ok(m)
}

/// The torque curve of `design` on the reporting grid (paper Figure 12).
fn curve(design: &Design, request: &OptimizationRequest) -> Result<Vec<CurvePoint>, SweepError> {
    let sweep = Pack::new(design)?.sweep(&request.settings.report_grid(), &())?;
    Ok(sweep
        .points
        .iter()
        .map(|p| CurvePoint {
            speed_rpm: p.speed_rpm,
            torque_total_nm: p.torque_total_nm,
            torque_viscous_nm: p.torque_viscous_nm,
            torque_collision_nm: p.torque_collision_nm,
        })
        .collect())
}
