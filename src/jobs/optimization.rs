//! The `optimization` job kind: the groove optimisation of docs/model.md §7 run by
//! `wetclutch_groove::optimize`, with every artefact stored for audit.

use wetclutch_engine::SweepError;
use wetclutch_groove::{PipelineError, PipelineObserver};

use super::{prepare_stored, JobError, JobExecutor, JobFailure, JobResults, Progress};
use crate::report::pareto::Artefacts;
use crate::schema::optimization::{pipeline_field_error, OPTIMIZATION_KIND};
use crate::schema::{FieldError, OptimizationJobRequest};

/// Relays the pipeline's progress to the job and the job's stop flag to the pipeline.
struct ProgressObserver<'a>(&'a Progress);

impl PipelineObserver for ProgressObserver<'_> {
    fn progress(&self, fraction: f64, message: &str) {
        self.0.set_fraction(fraction, message);
    }
    fn cancelled(&self) -> bool {
        self.0.should_stop()
    }
}

pub struct OptimizationExecutor;

impl JobExecutor for OptimizationExecutor {
    fn kind(&self) -> &'static str {
        OPTIMIZATION_KIND
    }

    fn execute(&self, request: &str, progress: &Progress) -> Result<JobResults, JobFailure> {
        let (_, pipeline) =
            prepare_stored::<OptimizationJobRequest>(request, "invalid optimisation request")?;
        let permanent = |message: String, errors: Vec<FieldError>| {
            JobFailure::Permanent(JobError::invalid(message, errors))
        };
        progress.set_fraction(0.0, "starting");
        match wetclutch_groove::optimize(&pipeline, &ProgressObserver(progress)) {
            Ok(result) => {
                let artefacts = Artefacts::new(&result)
                    .map_err(|e| permanent(format!("rendering the artefacts: {e}"), vec![]))?;
                Ok(JobResults::Optimization(Box::new(artefacts)))
            }
            Err(PipelineError::Cancelled) if progress.cancel_requested() => {
                Err(JobFailure::Cancelled)
            }
            Err(PipelineError::Cancelled) => Err(JobFailure::Aborted),
            Err(e @ PipelineError::Invalid { .. }) => Err(permanent(
                format!("invalid optimisation request: {e}"),
                vec![pipeline_field_error(&e)],
            )),
            Err(PipelineError::Model(SweepError::Invalid(d))) => Err(permanent(
                format!("invalid design: {}: {}", d.field, d.reason),
                vec![FieldError::from(&d)],
            )),
            Err(e) => Err(permanent(e.to_string(), vec![])),
        }
    }
}
