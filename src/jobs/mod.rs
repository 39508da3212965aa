//! Running durable jobs: the worker pool, one executor per job kind, and the maintenance
//! services (the rescuer of expired leases, the cleaner of old jobs). The queue's transitions
//! themselves are SQL, in [`crate::store::queue`].
//!
//! A kind is a [`JobKind`], stored by name in the `jobs` table. Adding one means writing a
//! stored request type ([`crate::schema::JobRequest`]), a [`JobExecutor`] that runs it and
//! returns its results, the store's writing of those results, and registering the executor in
//! [`Executors`].

pub mod calibration;
pub mod fan_out;
pub mod lease;
pub mod maintenance;
pub mod map;
pub mod optimization;
pub mod sweep;
pub mod tolerance_study;
pub mod worker;

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use crate::schema::{FieldError, JobKind, JobRequest};
pub use crate::store::jobs::{JobError, ProgressDetail, ProgressReport};
pub use crate::store::queue::JobResults;

/// Shared between a running job's engine thread and its heartbeat: progress out, stop in.
#[derive(Debug, Default)]
pub struct Progress {
    done: AtomicUsize,
    total: AtomicUsize,
    /// The last report's message (see [`Progress::report`]).
    message: Mutex<String>,
    /// Progress of a job not counted in speed points (an optimisation): a fraction in [0, 1]
    /// that replaces `done / total` and the speed-point wording of the message.
    fraction: Mutex<Option<f64>>,
    /// The last report's parts as data (its stage, step, hypervolume), with the fraction.
    detail: Mutex<ProgressDetail>,
    /// The user asked to cancel (set by the heartbeat from `jobs.cancel_requested`).
    cancel: AtomicBool,
    /// The worker must stop without a verdict (shutdown past its grace, or the lease was lost).
    abort: AtomicBool,
}

impl Progress {
    pub fn set_total(&self, total: usize) {
        self.total.store(total, Ordering::Relaxed);
    }

    pub fn point_done(&self, done: usize, total: usize) {
        self.done.fetch_max(done, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }

    /// Reports progress as a fraction with its message alone.
    pub fn set_fraction(&self, fraction: f64, msg: &str) {
        self.report(fraction, msg, ProgressDetail::default());
    }

    /// Reports progress as a fraction with its message and the message's parts as data.
    /// Reports from parallel threads may arrive out of order, so the fraction never goes back
    /// (a late report is dropped whole, its detail with its message).
    pub fn report(&self, fraction: f64, msg: &str, detail: ProgressDetail) {
        if let Ok(mut f) = self.fraction.lock() {
            let next = fraction.clamp(0.0, 1.0);
            if f.is_none_or(|prev| next >= prev) {
                *f = Some(next);
                if let Ok(mut m) = self.message.lock() {
                    *m = msg.to_string();
                }
                if let Ok(mut d) = self.detail.lock() {
                    *d = detail;
                }
            }
        }
    }

    /// The fraction in [0, 1], a message for people and its parts as data. A job counted
    /// in speed points is at step `done` of `total`.
    pub fn snapshot(&self) -> ProgressReport {
        // Read under the fraction's lock, which every report holds while it writes, so that
        // the message and its detail are of the same report.
        if let Ok(guard) = self.fraction.lock() {
            if let Some(fraction) = *guard {
                let message = self.message.lock().map(|m| m.clone()).unwrap_or_default();
                let detail = self.detail.lock().map(|d| d.clone()).unwrap_or_default();
                return ProgressReport {
                    fraction,
                    message,
                    detail,
                };
            }
        }
        let done = self.done.load(Ordering::Relaxed);
        let total = self.total.load(Ordering::Relaxed);
        let fraction = if total == 0 {
            0.0
        } else {
            (done as f64 / total as f64).clamp(0.0, 1.0)
        };
        // Not reported as a fraction: counted in speed points (or not started).
        let message = if total == 0 {
            String::new()
        } else {
            format!("{done}/{total} speed points")
        };
        let detail = ProgressDetail {
            step: (total > 0).then_some(done as i64),
            of: (total > 0).then_some(total as i64),
            unit: (total > 0).then(|| "speed_point".into()),
            ..ProgressDetail::default()
        };
        ProgressReport {
            fraction,
            message,
            detail,
        }
    }

    pub fn request_cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    pub fn request_abort(&self) {
        self.abort.store(true, Ordering::Relaxed);
    }

    pub fn cancel_requested(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    pub fn abort_requested(&self) -> bool {
        self.abort.load(Ordering::Relaxed)
    }

    /// Should the computation stop at the next opportunity?
    pub fn should_stop(&self) -> bool {
        self.cancel_requested() || self.abort_requested()
    }

    /// What a run that stopped because [`Progress::should_stop`] said so ends as: cancelled if
    /// its user asked, else aborted (shutdown, a lost lease), the job going back to the queue.
    pub fn stopped(&self) -> JobFailure {
        if self.cancel_requested() {
            JobFailure::Cancelled
        } else {
            JobFailure::Aborted
        }
    }
}

/// Relays a run's progress to its job's [`Progress`] and the job's stop flag to the run: the
/// one adapter for the engine's sweeps and the groove pipeline (a calibration also tracks its
/// stages, see [`calibration`]).
pub struct ProgressObserver<'a>(pub &'a Progress);

impl wetclutch_engine::SweepObserver for ProgressObserver<'_> {
    fn point_done(&self, done: usize, total: usize) {
        crate::telemetry::metrics().add_engine_evaluations(1);
        self.0.point_done(done, total);
    }
    fn cancelled(&self) -> bool {
        self.0.should_stop()
    }
}

impl wetclutch_groove::PipelineObserver for ProgressObserver<'_> {
    fn progress(&self, fraction: f64, report: &wetclutch_groove::Report<'_>) {
        let detail = ProgressDetail {
            stage: report.stage.map(str::to_string),
            step: report.step.map(|s| s as i64),
            of: report.of.map(|s| s as i64),
            unit: report.unit.map(str::to_string),
            hypervolume: report.hypervolume,
        };
        self.0.report(fraction, report.message, detail);
    }
    fn cancelled(&self) -> bool {
        self.0.should_stop()
    }
}

/// Why a job run produced no result.
#[derive(Debug)]
pub enum JobFailure {
    /// Cooperative cancellation took effect.
    Cancelled,
    /// Stopped without a verdict (shutdown, lost lease): the job goes back to the queue.
    Aborted,
    /// A permanent failure: retrying gives the same answer (invalid design, panic, NaN).
    Permanent(JobError),
    /// A transient failure: the job is retried while attempts remain.
    Transient(String),
    /// Not a failure: the optimisation waits, holding no worker, for a batch of evaluations
    /// fanned out to other workers (see [`fan_out`]).
    Suspended(Box<crate::store::fan_out::FanOut>),
}

/// The stored request of a job, parsed and prepared through the one path submission used
/// ([`JobRequest::prepare`]). A request that no longer prepares (it was stored by another
/// version, or edited) fails permanently, naming its fields.
pub fn prepare_stored<R: JobRequest>(
    request: &str,
    what: &str,
) -> Result<(R, R::Plan), JobFailure> {
    let req: R = serde_json::from_str(request).map_err(|e| {
        JobFailure::Permanent(JobError::message(format!(
            "stored request is unreadable: {e}"
        )))
    })?;
    let plan = req.prepare().map_err(|errors: Vec<FieldError>| {
        JobFailure::Permanent(JobError::invalid(what, errors))
    })?;
    Ok((req, plan))
}

/// What one run of a job is given: its id, its stored request and, for a kind that resumes
/// (see [`JobExecutor::resumes`]), the evaluations stored for it so far.
#[derive(Clone, Copy, Debug)]
pub struct JobRun<'a> {
    pub job_id: &'a str,
    pub request: &'a str,
    /// `Some` exactly when the executor [`resumes`](JobExecutor::resumes): what other workers
    /// evaluated for this job so far (empty on its first run).
    pub resume: Option<&'a [crate::store::fan_out::StoredBatch]>,
}

impl<'a> JobRun<'a> {
    /// A first run of `request`, with nothing to resume from.
    pub fn fresh(job_id: &'a str, request: &'a str) -> Self {
        JobRun {
            job_id,
            request,
            resume: None,
        }
    }
}

/// Runs jobs of one kind. `execute` is synchronous and CPU-bound: the worker calls it on a
/// blocking thread, inside `catch_unwind`.
pub trait JobExecutor: Send + Sync + 'static {
    fn kind(&self) -> JobKind;

    /// Whether a run of this kind continues from the evaluations stored for its job (a
    /// fanned-out optimisation): the worker then reads them into [`JobRun::resume`].
    fn resumes(&self) -> bool {
        false
    }

    fn execute(&self, run: &JobRun<'_>, progress: &Progress) -> Result<JobResults, JobFailure>;
}

/// The registry of executors by kind.
#[derive(Clone, Default)]
pub struct Executors(BTreeMap<JobKind, Arc<dyn JobExecutor>>);

impl Executors {
    /// Every kind this build can run. `evaluation_part_size`: fan an optimisation's batches
    /// out as parts of at most this many designs for any worker to evaluate; `None` evaluates
    /// them in the worker that runs the optimisation.
    pub fn standard(evaluation_part_size: Option<usize>) -> Self {
        let mut e = Executors::default();
        e.register(Arc::new(sweep::SweepExecutor));
        e.register(Arc::new(optimization::OptimizationExecutor {
            evaluation_part_size,
        }));
        e.register(Arc::new(calibration::CalibrationExecutor));
        e.register(Arc::new(tolerance_study::ToleranceStudyExecutor));
        e.register(Arc::new(map::MapExecutor));
        e.register(Arc::new(fan_out::EvaluationExecutor));
        e
    }

    pub fn register(&mut self, exec: Arc<dyn JobExecutor>) {
        self.0.insert(exec.kind(), exec);
    }

    pub fn get(&self, kind: JobKind) -> Option<&Arc<dyn JobExecutor>> {
        self.0.get(&kind)
    }

    pub fn kinds(&self) -> Vec<JobKind> {
        self.0.keys().copied().collect()
    }
}
