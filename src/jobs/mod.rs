//! Durable background jobs: the queue (claiming, leasing, heartbeat, reaper), the worker pool
//! and one executor per job kind.
//!
//! A kind is a string in the `jobs` table (`sweep`, `optimization`). Adding one means writing a
//! [`JobExecutor`] (how to run the request, and how to write its results, in their own table,
//! inside the success transaction) and registering it in [`Executors`].

pub mod lease;
pub mod optimization;
pub mod prune;
pub mod queue;
pub mod sweep;
pub mod worker;

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use futures::future::BoxFuture;
use serde::Serialize;
use sqlx::SqliteConnection;

use crate::schema::FieldError;
use crate::store::StoreResult;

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
}

/// The stored error of a failed job: a message and, for invalid input, the fields.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct JobError {
    pub message: String,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldErrorDto>,
}

/// `{field, message}` in a stored job error.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct FieldErrorDto {
    pub field: String,
    pub message: String,
}

impl From<FieldError> for FieldErrorDto {
    fn from(e: FieldError) -> Self {
        Self {
            field: e.field,
            message: e.message,
        }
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
}

/// A job's results, written by the queue inside the transaction that marks it succeeded.
pub trait JobOutput: Send + Sync {
    fn write<'a>(
        &'a self,
        conn: &'a mut SqliteConnection,
        job_id: &'a str,
        attempt: i64,
    ) -> BoxFuture<'a, StoreResult<()>>;
}

/// Runs jobs of one kind. `execute` is synchronous and CPU-bound: the worker calls it on a
/// blocking thread, inside `catch_unwind`.
pub trait JobExecutor: Send + Sync + 'static {
    fn kind(&self) -> &'static str;
    fn execute(&self, request: &str, progress: &Progress)
        -> Result<Box<dyn JobOutput>, JobFailure>;
}

/// The registry of executors by kind.
#[derive(Clone, Default)]
pub struct Executors(BTreeMap<&'static str, Arc<dyn JobExecutor>>);

impl Executors {
    /// Every kind this build can run.
    pub fn standard() -> Self {
        let mut e = Executors::default();
        e.register(Arc::new(sweep::SweepExecutor));
        e.register(Arc::new(optimization::OptimizationExecutor));
        e
    }

    pub fn register(&mut self, exec: Arc<dyn JobExecutor>) {
        self.0.insert(exec.kind(), exec);
    }

    pub fn get(&self, kind: &str) -> Option<&Arc<dyn JobExecutor>> {
        self.0.get(kind)
    }

    pub fn kinds(&self) -> Vec<&'static str> {
        self.0.keys().copied().collect()
    }
}
