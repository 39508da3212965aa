//! The `sweep` job kind: a design swept over a list of speeds by `wetclutch_engine::sweep`.

use wetclutch_engine::SweepError;

use super::{
    prepare_stored, JobError, JobExecutor, JobFailure, JobResults, JobRun, Progress,
    ProgressObserver,
};
use crate::report::SweepReport;
use crate::schema::{JobKind, SweepJobRequest, SweepPlan};

pub struct SweepExecutor;

impl JobExecutor for SweepExecutor {
    fn kind(&self) -> JobKind {
        JobKind::Sweep
    }

    fn execute(&self, run: &JobRun<'_>, progress: &Progress) -> Result<JobResults, JobFailure> {
        let (_, SweepPlan { design, speeds_rpm }) =
            prepare_stored::<SweepJobRequest>(run.request, "invalid sweep request")?;
        let permanent = |message: String| JobFailure::Permanent(JobError::message(message));
        progress.set_total(speeds_rpm.len());
        match wetclutch_engine::sweep(&design, &speeds_rpm, &ProgressObserver(progress)) {
            Ok(sweep) => {
                let report = SweepReport::from(&sweep);
                if report.points.len() != speeds_rpm.len() {
                    return Err(permanent(format!(
                        "the engine returned {} points for {} speeds",
                        report.points.len(),
                        speeds_rpm.len()
                    )));
                }
                if let Some(what) = report.non_finite() {
                    return Err(permanent(format!(
                        "the engine produced a non-finite value: {what}"
                    )));
                }
                progress.point_done(speeds_rpm.len(), speeds_rpm.len());
                Ok(JobResults::Sweep(report))
            }
            Err(SweepError::Cancelled) => Err(progress.stopped()),
            Err(SweepError::Invalid(e)) => Err(JobFailure::Permanent(JobError::invalid(
                "invalid design",
                vec![e.prefixed("design")],
            ))),
            Err(e @ SweepError::NonFinite { .. }) => Err(permanent(e.to_string())),
        }
    }
}
