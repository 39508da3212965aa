//! The `optimization` job kind: the groove optimisation of docs/model.md §7 run by
//! `wetclutch_groove::optimize`, with every artefact stored for audit.

use wetclutch_engine::SweepError;
use wetclutch_groove::robust::study_fronts;
use wetclutch_groove::{OptimizationRequest, OptimizationResult, PipelineError, RunOutcome};

use super::{
    fan_out, prepare_stored, JobError, JobExecutor, JobFailure, JobResults, JobRun, Progress,
    ProgressObserver,
};
use crate::report::pareto::Artefacts;
use crate::schema::optimization::pipeline_field_error;
use crate::schema::robust::sample_bases;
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
        let (stored_request, pipeline) =
            prepare_stored::<OptimizationJobRequest>(run.request, "invalid optimisation request")?;
        let studied = Studied {
            request: &stored_request,
            pipeline: &pipeline,
        };
        let observer = ProgressObserver(progress);
        let (Some(part_size), Some(evaluations)) = (self.evaluation_part_size, run.resume) else {
            progress.set_fraction(0.0, "starting");
            let outcome = wetclutch_groove::optimize(&pipeline, &observer)
                .map(|r| RunOutcome::Finished(Box::new(r)));
            return finish(outcome, &studied, progress);
        };
        let stored = fan_out::batch_results(evaluations)?;
        match wetclutch_groove::resume(&pipeline, &stored, &observer) {
            Ok(RunOutcome::Suspended(s)) => Err(JobFailure::Suspended(Box::new(fan_out::fan_out(
                run.job_id,
                run.request,
                &s,
                part_size,
            )?))),
            other => finish(other, &studied, progress),
        }
    }
}

/// What a finished run's front studies need: the stored request (its design and tolerances)
/// and the pipeline's request.
struct Studied<'a> {
    request: &'a OptimizationJobRequest,
    pipeline: &'a OptimizationRequest,
}

impl Studied<'_> {
    /// A robust run's full study of every served front design (docs/model.md §10), on
    /// `tolerances_study_samples` points of their own: seeded apart from the search's sample
    /// ([`STUDY_SEED_SALT`]), so that the study checks the search's estimates out of sample.
    fn study(&self, result: &mut OptimizationResult, progress: &Progress) -> Result<(), String> {
        let Some(t) = &self.request.settings.tolerances else {
            return Ok(());
        };
        progress.set_fraction(1.0, "tolerance studies of the front designs");
        let seed = self.request.settings.seed ^ STUDY_SEED_SALT;
        let samples = sample_bases(&t.inputs, &self.request.design, t.study_samples, seed)
            .map_err(|errors| {
                let first = errors
                    .first()
                    .map(|e| format!("{}: {}", e.field, e.message));
                format!("the front studies' samples: {}", first.unwrap_or_default())
            })?;
        study_fronts(self.pipeline, result, &samples, self.request.settings.seed)
    }
}

/// Moves the front studies' seed away from the search's (any fixed odd constant would do).
const STUDY_SEED_SALT: u64 = 0x5354_5544_5900_0001;

/// The job's verdict on a finished (or failed) run.
fn finish(
    outcome: Result<RunOutcome, PipelineError>,
    studied: &Studied<'_>,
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
        Ok(RunOutcome::Finished(mut result)) => {
            studied
                .study(&mut result, progress)
                .map_err(|e| permanent(e, vec![]))?;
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
