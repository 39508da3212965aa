//! The `sweep` job kind: a design swept over a list of speeds by `wetclutch_engine::sweep`.

use futures::future::BoxFuture;
use serde::{Deserialize, Serialize};
use sqlx::SqliteConnection;
use wetclutch_engine::{SweepError, SweepObserver};

use super::{FieldErrorDto, JobError, JobExecutor, JobFailure, JobOutput, Progress};
use crate::report::SweepReport;
use crate::schema::{DesignSpec, FieldError, Preset, SpeedSpec};
use crate::store::sweeps::write_sweep_results;
use crate::store::StoreResult;

pub const KIND: &str = "sweep";

/// The stored, normalised request of a sweep job: the resolved design with every default filled
/// in, where it came from, and the speeds as requested.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepJobRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    pub design: DesignSpec,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_rpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to_rpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_rpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds_rpm: Option<Vec<f64>>,
}

impl SweepJobRequest {
    pub fn speed_spec(&self) -> Result<SpeedSpec, Vec<FieldError>> {
        SpeedSpec::from_parts(
            self.from_rpm,
            self.to_rpm,
            self.step_rpm,
            self.speeds_rpm.as_deref(),
        )
    }
}

/// Maps the engine's verdict on a design to field errors in request terms (`design.…`).
pub fn design_error_fields(e: &wetclutch_engine::DesignError) -> FieldError {
    FieldError::new(e.field.clone(), e.reason.clone()).prefixed("design")
}

/// Reports speed points to the job's [`Progress`] and relays its stop flag to the engine.
pub struct ProgressObserver<'a>(pub &'a Progress);

impl SweepObserver for ProgressObserver<'_> {
    fn point_done(&self, done: usize, total: usize) {
        crate::api::metrics::metrics().add_engine_evaluations(1);
        self.0.point_done(done, total);
    }
    fn cancelled(&self) -> bool {
        self.0.should_stop()
    }
}

struct SweepOutput(SweepReport);

impl JobOutput for SweepOutput {
    fn write<'a>(
        &'a self,
        conn: &'a mut SqliteConnection,
        job_id: &'a str,
        attempt: i64,
    ) -> BoxFuture<'a, StoreResult<()>> {
        Box::pin(write_sweep_results(conn, job_id, attempt, &self.0))
    }
}

fn invalid(message: &str, errors: Vec<FieldError>) -> JobFailure {
    JobFailure::Permanent(JobError {
        message: message.to_string(),
        errors: errors.into_iter().map(FieldErrorDto::from).collect(),
    })
}

pub struct SweepExecutor;

impl JobExecutor for SweepExecutor {
    fn kind(&self) -> &'static str {
        KIND
    }

    fn execute(
        &self,
        request: &str,
        progress: &Progress,
    ) -> Result<Box<dyn JobOutput>, JobFailure> {
        let req: SweepJobRequest = serde_json::from_str(request).map_err(|e| {
            JobFailure::Permanent(JobError {
                message: format!("stored request is unreadable: {e}"),
                errors: vec![],
            })
        })?;
        let design = req.design.to_engine().map_err(|errs| {
            invalid(
                "invalid design",
                errs.into_iter().map(|e| e.prefixed("design")).collect(),
            )
        })?;
        let speeds = req
            .speed_spec()
            .map_err(|errs| invalid("invalid speeds", errs))?
            .speeds();
        progress.set_total(speeds.len());
        match wetclutch_engine::sweep(&design, &speeds, &ProgressObserver(progress)) {
            Ok(sweep) => {
                let report = SweepReport::from(&sweep);
                if report.points.len() != speeds.len() {
                    return Err(JobFailure::Permanent(JobError {
                        message: format!(
                            "the engine returned {} points for {} speeds",
                            report.points.len(),
                            speeds.len()
                        ),
                        errors: vec![],
                    }));
                }
                if let Some(what) = report.non_finite() {
                    return Err(JobFailure::Permanent(JobError {
                        message: format!("the engine produced a non-finite value: {what}"),
                        errors: vec![],
                    }));
                }
                progress.point_done(speeds.len(), speeds.len());
                Ok(Box::new(SweepOutput(report)))
            }
            Err(SweepError::Cancelled) if progress.cancel_requested() => Err(JobFailure::Cancelled),
            Err(SweepError::Cancelled) => Err(JobFailure::Aborted),
            Err(SweepError::Invalid(e)) => {
                Err(invalid("invalid design", vec![design_error_fields(&e)]))
            }
            Err(e @ SweepError::NonFinite { .. }) => Err(JobFailure::Permanent(JobError {
                message: e.to_string(),
                errors: vec![],
            })),
        }
    }
}
