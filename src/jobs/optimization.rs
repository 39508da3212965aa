//! The `optimization` job kind: the groove optimisation of docs/model.md §7 run by
//! `wetclutch_groove::optimize`, with every artefact stored for audit.

use wetclutch_engine::SweepError;
use wetclutch_groove::{PipelineError, RunOutcome};

use super::{
    fan_out, prepare_stored, JobError, JobExecutor, JobFailure, JobResults, JobRun, Progress,
    ProgressObserver,
};
use crate::report::pareto::Artefacts;
use crate::schema::optimization::pipeline_field_error;
use crate::schema::JobKind;
use crate::schema::{FieldError, OptimizationJobRequest};

pub struct OptimizationExecutor {
    /// Designs per evaluation part when the run's batches are fanned out to any worker;
    /// `None`: every batch is evaluated here.
    pub evaluation_part_size: Option<usize>,
}

impl JobExecutor for OptimizationExecutor {
    fn kind(&self) -> JobKind {
        JobKind::Optimization
    }

    fn resumes(&self) -> bool {
        self.evaluation_part_size.is_some()
    }

    /// Runs the pipeline; fanned out, it runs from the start with the stored batch results
    /// and, at the first batch without one, suspends and fans the batch out.
    fn execute(&self, run: &JobRun<'_>, progress: &Progress) -> Result<JobResults, JobFailure> {
        let (_, pipeline) =
            prepare_stored::<OptimizationJobRequest>(run.request, "invalid optimisation request")?;
        let observer = ProgressObserver(progress);
        let (Some(part_size), Some(evaluations)) = (self.evaluation_part_size, run.resume) else {
            progress.set_fraction(0.0, "starting");
            let outcome = wetclutch_groove::optimize(&pipeline, &observer)
                .map(|r| RunOutcome::Finished(Box::new(r)));
            return finish(outcome, progress);
        };
        let stored = fan_out::batch_results(evaluations)?;
        match wetclutch_groove::resume(&pipeline, &stored, &observer) {
            Ok(RunOutcome::Suspended(s)) => Err(JobFailure::Suspended(Box::new(fan_out::fan_out(
                run.job_id,
                run.request,
                &s,
                part_size,
            )?))),
            other => finish(other, progress),
        }
    }
}

/// The job's verdict on a finished (or failed) run.
fn finish(
    outcome: Result<RunOutcome, PipelineError>,
    progress: &Progress,
) -> Result<JobResults, JobFailure> {
    let permanent = |message: String, errors: Vec<FieldError>| {
        JobFailure::Permanent(JobError::invalid(message, errors))
    };
    match outcome {
        Ok(RunOutcome::Suspended(s)) => Err(permanent(
            format!("the run waits for batch {} where it cannot", s.batch.id),
            vec![],
        )),
        Ok(RunOutcome::Finished(result)) => {
            let artefacts = Artefacts::new(&result)
                .map_err(|e| permanent(format!("rendering the artefacts: {e}"), vec![]))?;
            Ok(JobResults::Optimization(Box::new(artefacts)))
        }
        Err(PipelineError::Cancelled) => Err(progress.stopped()),
        Err(e @ PipelineError::Invalid { .. }) => Err(permanent(
            format!("invalid optimisation request: {e}"),
            vec![pipeline_field_error(&e)],
        )),
        Err(PipelineError::Model(SweepError::Invalid(d))) => Err(permanent(
            format!("invalid design: {}: {}", d.field, d.message),
            vec![d.clone().prefixed("design")],
        )),
        Err(e) => Err(permanent(e.to_string(), vec![])),
    }
}
