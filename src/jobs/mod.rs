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
pub mod optimization;
pub mod sweep;
pub mod tolerance_study;
pub mod worker;

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use crate::schema::{FieldError, JobKind, JobRequest};
pub use crate::store::jobs::JobError;
pub use crate::store::queue::JobResults;

/// Shared between a running job's engine thread and its heartbeat: progress out, stop in.
#[derive(Debug, Default)]
pub struct Progress {
    done: AtomicUsize,
    total: AtomicUsize,
    message: Mutex<String>,
    /// Progress of a job not counted in speed points (an optimisation): a fraction in [0, 1]
    /// that replaces `done / total` and the speed-point wording of the message.
    fraction: Mutex<Option<f64>>,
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

    pub fn set_message(&self, msg: impl Into<String>) {
        if let Ok(mut m) = self.message.lock() {
            *m = msg.into();
        }
    }

    /// Reports progress as a fraction with its message. Reports from parallel threads may
    /// arrive out of order, so the fraction never goes back.
    pub fn set_fraction(&self, fraction: f64, msg: &str) {
        if let Ok(mut f) = self.fraction.lock() {
            let next = fraction.clamp(0.0, 1.0);
            if f.is_none_or(|prev| next >= prev) {
                *f = Some(next);
                self.set_message(msg);
            }
        }
    }

    /// Fraction in [0, 1] and a human-readable message.
    pub fn snapshot(&self) -> (f64, String) {
        if let Some(fraction) = self.fraction.lock().ok().and_then(|f| *f) {
            let msg = self.message.lock().map(|m| m.clone()).unwrap_or_default();
            return (fraction, msg);
        }
        let done = self.done.load(Ordering::Relaxed);
        let total = self.total.load(Ordering::Relaxed);
        let fraction = if total == 0 {
            0.0
        } else {
            (done as f64 / total as f64).clamp(0.0, 1.0)
        };
        let extra = self.message.lock().map(|m| m.clone()).unwrap_or_default();
        let msg = if total == 0 {
            extra
        } else if extra.is_empty() {
            format!("{done}/{total} speed points")
        } else {
            format!("{done}/{total} speed points; {extra}")
        };
        (fraction, msg)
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
    fn progress(&self, fraction: f64, message: &str) {
        self.0.set_fraction(fraction, message);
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

/// Runs jobs of one kind. `execute` is synchronous and CPU-bound: the worker calls it on a
/// blocking thread, inside `catch_unwind`.
pub trait JobExecutor: Send + Sync + 'static {
    fn kind(&self) -> JobKind;
    fn execute(&self, request: &str, progress: &Progress) -> Result<JobResults, JobFailure>;

    /// Whether a run of this kind continues from the evaluations stored for its job (a
    /// fanned-out optimisation): the worker then reads them and calls
    /// [`JobExecutor::execute_resumed`] instead of [`JobExecutor::execute`].
    fn resumes(&self) -> bool {
        false
    }

    /// Runs the job of `job_id` given the evaluations stored for it so far.
    fn execute_resumed(
        &self,
        job_id: &str,
        request: &str,
        evaluations: &[crate::store::fan_out::StoredBatch],
        progress: &Progress,
    ) -> Result<JobResults, JobFailure> {
        let _ = (job_id, evaluations);
        self.execute(request, progress)
    }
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
