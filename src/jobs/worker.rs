//! The worker pool: `workers` tasks that claim jobs and run them, and a heartbeat per running
//! job. Engine work runs on blocking threads (the engine itself uses the rayon
//! pool), never on the async reactor, and inside `catch_unwind`, so a panicking job fails
//! alone and the worker survives.
//!
//! When the database cannot take writes (disk full, I/O errors, locked): a failed claim is
//! retried with a backoff; a run whose heartbeats keep failing stops before its lease runs out
//! ([`super::lease`]) and is run again once the rescuer can requeue it; a verdict that cannot be
//! written is retried with a backoff, heartbeating in between, while the lease is held, and
//! otherwise left to the rescuer ([`super::maintenance::rescuer`]). A job is therefore never marked succeeded without its results
//! (they are one transaction), never lost, and never run by two workers at once.

use std::panic::AssertUnwindSafe;
use std::sync::Arc;
use std::time::Duration;

use tokio::sync::{watch, Notify};
use tokio::task::JoinHandle;
use tracing::{error, info, warn, Instrument};

use super::lease::{Backoff, LeaseClock};
use super::{Executors, JobError, JobFailure, JobResults, JobRun, Progress, ProgressReport};
use crate::schema::JobKind;
use crate::store::queue::{Beat, Claimed, RetryBackoff};
use crate::store::{now_ms, Store, StoreError, StoreResult, WriteFailureKind};
use crate::telemetry::metrics;

/// First delay before a failed claim or verdict write is retried; it doubles up to
/// [`WRITE_RETRY_MAX`].
const WRITE_RETRY_FIRST: Duration = Duration::from_millis(250);
/// Longest delay between retries of a failed claim or verdict write.
const WRITE_RETRY_MAX: Duration = Duration::from_secs(4);

/// Tuning of the pool.
#[derive(Debug, Clone)]
pub struct WorkerConfig {
    pub workers: usize,
    /// How long a claim is valid without a heartbeat.
    pub lease: Duration,
    /// Heartbeat and progress persistence interval (at most one second).
    pub heartbeat: Duration,
    /// When a job that failed transiently may run again.
    pub retry_backoff: RetryBackoff,
    /// Fallback poll for new jobs when no notification arrives.
    pub poll_interval: Duration,
    /// How long running jobs may continue after shutdown starts.
    pub shutdown_grace: Duration,
}

impl Default for WorkerConfig {
    fn default() -> Self {
        Self {
            workers: std::thread::available_parallelism().map_or(1, |n| n.get()),
            lease: Duration::from_secs(30),
            heartbeat: Duration::from_secs(1),
            retry_backoff: RetryBackoff::default(),
            poll_interval: Duration::from_millis(500),
            shutdown_grace: Duration::from_secs(30),
        }
    }
}

/// Handle to the running pool.
pub struct WorkerPool {
    workers: Vec<JoinHandle<()>>,
    /// true: stop claiming new jobs.
    stop: watch::Sender<bool>,
    /// true: abandon running jobs (after the grace period) and release them.
    abort: watch::Sender<bool>,
    notify: Arc<Notify>,
    grace: Duration,
}

#[derive(Clone)]
struct Ctx {
    store: Store,
    executors: Executors,
    kinds: Arc<Vec<JobKind>>,
    cfg: WorkerConfig,
    notify: Arc<Notify>,
    stop: watch::Receiver<bool>,
    abort: watch::Receiver<bool>,
}

impl WorkerPool {
    /// Starts the workers. Leases left by a crash are the rescuer's to return to the queue.
    pub fn start(store: Store, executors: Executors, cfg: WorkerConfig) -> WorkerPool {
        let (stop, stop_rx) = watch::channel(false);
        let (abort, abort_rx) = watch::channel(false);
        let notify = Arc::new(Notify::new());
        let process = uuid::Uuid::new_v4().simple().to_string();
        let ctx = Ctx {
            store: store.clone(),
            kinds: Arc::new(executors.kinds()),
            executors,
            cfg: cfg.clone(),
            notify: notify.clone(),
            stop: stop_rx,
            abort: abort_rx,
        };
        if cfg.workers > 0 {
            store.wake_on_queued(notify.clone());
        }
        // Zero workers is an API-only process: jobs wait for a pool elsewhere on the database.
        let workers = (0..cfg.workers)
            .map(|i| {
                let owner = format!("{}:{}:{i}", std::process::id(), &process[..12]);
                let ctx = ctx.clone();
                tokio::spawn(async move { worker_loop(ctx, owner).await })
            })
            .collect();
        info!(
            workers = cfg.workers,
            lease_s = cfg.lease.as_secs_f64(),
            "worker pool started"
        );
        WorkerPool {
            workers,
            stop,
            abort,
            notify,
            grace: cfg.shutdown_grace,
        }
    }

    /// Wakes an idle worker (a job was queued).
    pub fn notifier(&self) -> Arc<Notify> {
        self.notify.clone()
    }

    /// Stops claiming, lets running jobs finish within the grace period, then stops the rest
    /// at their next speed point and gives them back to the queue.
    pub async fn shutdown(self) {
        let _ = self.stop.send(true);
        self.notify.notify_waiters();
        let mut workers = self.workers;
        let all_done = async {
            for w in workers.iter_mut() {
                let _ = w.await;
            }
        };
        if tokio::time::timeout(self.grace, all_done).await.is_err() {
            warn!(
                grace_s = self.grace.as_secs_f64(),
                "jobs still running after the grace period; releasing them"
            );
            let _ = self.abort.send(true);
            for w in workers {
                let _ = w.await;
            }
        }
        info!("worker pool stopped");
    }
}

async fn worker_loop(ctx: Ctx, owner: String) {
    let mut stop = ctx.stop.clone();
    let lease_ms = ctx.cfg.lease.as_millis() as i64;
    let mut backoff = Backoff::new(WRITE_RETRY_FIRST, WRITE_RETRY_MAX);
    loop {
        if *stop.borrow() {
            return;
        }
        // The claim sets the lease from its own, later clock reading: this bound is safe.
        let until = now_ms() + lease_ms;
        match ctx.store.claim(&ctx.kinds, &owner, lease_ms).await {
            Ok(Some(job)) => {
                backoff.reset();
                let span = tracing::info_span!("job", job_id = %job.id, kind = %job.kind, attempt = job.attempt,
                    request_id = job.request_id.as_deref().unwrap_or("-"));
                let lease = Arc::new(LeaseClock::new(until, lease_ms));
                run_job(&ctx, job, lease).instrument(span).await;
                continue;
            }
            Ok(None) => backoff.reset(),
            Err(e) => {
                let delay = backoff.next_delay();
                warn!(error = %e, worker = %owner, retry_in_s = delay.as_secs_f64(), "claim failed");
                tokio::select! {
                    _ = tokio::time::sleep(delay) => continue,
                    _ = stop.wait_for(|s| *s) => return,
                }
            }
        }
        tokio::select! {
            _ = ctx.notify.notified() => {}
            _ = tokio::time::sleep(ctx.cfg.poll_interval) => {}
            _ = stop.wait_for(|s| *s) => return,
        }
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    }
}

async fn run_job(ctx: &Ctx, job: Claimed, lease: Arc<LeaseClock>) {
    info!("job started");
    let started = std::time::Instant::now();
    let progress = Arc::new(Progress::default());
    // A resumed optimisation carries on from where it had got to (its replay's own reports
    // start lower and are dropped), and stops at once if its cancellation was asked meanwhile.
    if job.progress > 0.0 {
        progress.set_fraction(job.progress, "resuming with the evaluations done so far");
    }
    if job.cancel_requested {
        progress.request_cancel();
    }
    let heartbeat = tokio::spawn(heartbeat_loop(
        ctx.clone(),
        job.clone(),
        progress.clone(),
        lease.clone(),
    ));
    let result = match ctx.executors.get(job.kind).cloned() {
        None => Err(JobFailure::Transient(format!(
            "no executor for kind `{}`",
            job.kind
        ))),
        Some(exec) => {
            // A resumed run reads what other workers evaluated for it so far.
            let evaluations = if exec.resumes() {
                ctx.store
                    .get_evaluations(&job.id)
                    .await
                    .map(Some)
                    .map_err(|e| {
                        JobFailure::Transient(format!("reading the stored evaluations: {e}"))
                    })
            } else {
                Ok(None)
            };
            let p = progress.clone();
            let request = job.request.clone();
            let job_id = job.id.clone();
            let joined = tokio::task::spawn_blocking(move || {
                std::panic::catch_unwind(AssertUnwindSafe(|| {
                    let stored = evaluations?;
                    let run = JobRun {
                        job_id: &job_id,
                        request: &request,
                        resume: stored.as_deref(),
                    };
                    exec.execute(&run, &p)
                }))
            })
            .await;
            match joined {
                Ok(Ok(r)) => r,
                Ok(Err(payload)) => Err(JobFailure::Permanent(JobError::message(format!(
                    "the engine panicked: {}",
                    panic_message(payload.as_ref())
                )))),
                Err(e) => Err(JobFailure::Permanent(JobError::message(format!(
                    "the job task failed: {e}"
                )))),
            }
        }
    };
    heartbeat.abort();
    if let Err(JobFailure::Permanent(err)) = &result {
        warn!(error = %err.message, "job failed");
    }
    let verdict = record_verdict(ctx, &job, &result, &lease).await;
    let elapsed_s = started.elapsed().as_secs_f64();
    if let Ok((_, outcome)) = &verdict {
        metrics().record_job(job.kind.as_str(), outcome, elapsed_s);
    }
    match verdict {
        Ok((true, outcome)) => info!(outcome, elapsed_s, "job finished"),
        Ok((false, "abandoned")) => warn!(
            elapsed_s,
            "run stopped without a verdict; the job runs again once its lease expires"
        ),
        Ok((false, outcome)) => warn!(
            outcome,
            elapsed_s, "lease lost before the verdict; another attempt owns the job"
        ),
        Err(e) => {
            error!(error = %e, elapsed_s, "could not record the job's verdict; the rescuer will requeue it")
        }
    }
}

/// Writes the verdict of a run; returns whether it was recorded and the outcome's name. A
/// write the database refused (full, I/O, busy) is retried with a backoff while the lease is
/// held, extending the lease between tries; a success that cannot be stored for another
/// reason is a failed attempt, retried within `max_attempts`.
async fn record_verdict(
    ctx: &Ctx,
    job: &Claimed,
    result: &Result<JobResults, JobFailure>,
    lease: &LeaseClock,
) -> StoreResult<(bool, &'static str)> {
    let mut backoff = Backoff::new(WRITE_RETRY_FIRST, WRITE_RETRY_MAX);
    loop {
        let e = match write_verdict(ctx, job, result).await {
            Err(e) if WriteFailureKind::of(&e).is_some() => e,
            Err(e) if result.is_ok() => {
                error!(error = %e, "the results could not be stored; retrying the job");
                let message = format!("the results could not be stored: {e}");
                return ctx
                    .store
                    .retry(job, &message, ctx.cfg.retry_backoff)
                    .await
                    .map(|ok| (ok, "retry"));
            }
            other => return other,
        };
        let delay = backoff.next_delay();
        if *ctx.abort.borrow() || lease.remaining_ms() <= delay.as_millis() as i64 {
            return Err(e);
        }
        warn!(error = %e, retry_in_s = delay.as_secs_f64(), "the database refused the verdict; retrying");
        tokio::time::sleep(delay).await;
        let until = now_ms() + lease.lease_ms();
        match ctx
            .store
            .heartbeat(
                job,
                lease.lease_ms(),
                &ProgressReport::says(1.0, "storing the results"),
            )
            .await
        {
            Ok(Beat::Held { .. }) => lease.confirm(until),
            Ok(Beat::Lost) => return Ok((false, "lost")),
            Err(_) => {}
        }
    }
}

/// One try at writing the verdict of `result`.
async fn write_verdict(
    ctx: &Ctx,
    job: &Claimed,
    result: &Result<JobResults, JobFailure>,
) -> Result<(bool, &'static str), StoreError> {
    let store = &ctx.store;
    match result {
        Ok(results @ JobResults::EvaluationPart(_)) => {
            let ok = store.succeed(job, results).await?;
            // The last part makes its optimisation claimable again.
            ctx.notify.notify_waiters();
            Ok((ok, "succeeded"))
        }
        Ok(results) => store
            .succeed(job, results)
            .await
            .map(|ok| (ok, "succeeded")),
        Err(JobFailure::Cancelled) => store.cancel_running(job).await.map(|ok| (ok, "cancelled")),
        Err(JobFailure::Permanent(err)) => store.fail(job, err).await.map(|ok| (ok, "failed")),
        Err(JobFailure::Transient(msg)) => store
            .retry(job, msg, ctx.cfg.retry_backoff)
            .await
            .map(|ok| (ok, "retry")),
        Err(JobFailure::Aborted) if *ctx.abort.borrow() => {
            store.release(job).await.map(|ok| (ok, "released"))
        }
        Err(JobFailure::Aborted) => Ok((false, "abandoned")),
        Err(JobFailure::Suspended(fan_out)) => {
            let ok = store.suspend(job, fan_out).await?;
            // The parts are claimable now: wake this node's idle workers.
            ctx.notify.notify_waiters();
            Ok((ok, "suspended"))
        }
    }
}

async fn heartbeat_loop(ctx: Ctx, job: Claimed, progress: Arc<Progress>, lease: Arc<LeaseClock>) {
    let mut abort = ctx.abort.clone();
    let period = ctx
        .cfg
        .heartbeat
        .min(Duration::from_secs(1))
        .min(ctx.cfg.lease / 3);
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    tick.tick().await;
    let mut aborting = false;
    loop {
        tokio::select! {
            _ = tick.tick() => {}
            _ = abort.wait_for(|a| *a), if !aborting => {
                // Stop the engine at its next speed point; keep beating until it is released.
                aborting = true;
                progress.request_abort();
                continue;
            }
        }
        let report = progress.snapshot();
        let until = now_ms() + lease.lease_ms();
        match ctx.store.heartbeat(&job, lease.lease_ms(), &report).await {
            Ok(Beat::Held { cancel }) => {
                lease.confirm(until);
                if cancel && !progress.cancel_requested() {
                    info!("cancellation requested");
                    progress.request_cancel();
                }
            }
            Ok(Beat::Lost) => {
                warn!("lease lost; abandoning this attempt");
                progress.request_abort();
                return;
            }
            Err(e) if lease.must_stop() => {
                warn!(error = %e, remaining_ms = lease.remaining_ms(),
                    "heartbeats keep failing and the lease is running out; stopping this attempt");
                progress.request_abort();
                return;
            }
            Err(e) => warn!(error = %e, "heartbeat failed"),
        }
    }
}
