//! The worker pool: `workers` tasks that claim jobs and run them, a heartbeat per running job,
//! and the reaper. Engine work runs on blocking threads (the engine itself uses the rayon
//! pool), never on the async reactor, and inside `catch_unwind`, so a panicking job fails
//! alone and the worker survives.

use std::panic::AssertUnwindSafe;
use std::sync::Arc;
use std::time::Duration;

use tokio::sync::{watch, Notify};
use tokio::task::JoinHandle;
use tracing::{error, info, warn, Instrument};

use super::queue::{self, Beat, Claimed};
use super::{Executors, JobError, JobFailure, Progress};
use crate::store::Store;

/// Tuning of the pool.
#[derive(Debug, Clone)]
pub struct WorkerConfig {
    pub workers: usize,
    /// How long a claim is valid without a heartbeat.
    pub lease: Duration,
    /// Heartbeat and progress persistence interval (at most one second).
    pub heartbeat: Duration,
    /// How often the reaper looks for expired leases.
    pub reap_interval: Duration,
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
            reap_interval: Duration::from_secs(5),
            poll_interval: Duration::from_millis(500),
            shutdown_grace: Duration::from_secs(30),
        }
    }
}

/// Handle to the running pool.
pub struct WorkerPool {
    workers: Vec<JoinHandle<()>>,
    reaper: JoinHandle<()>,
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
    kinds: Arc<Vec<&'static str>>,
    cfg: WorkerConfig,
    notify: Arc<Notify>,
    stop: watch::Receiver<bool>,
    abort: watch::Receiver<bool>,
}

impl WorkerPool {
    /// Reaps leases left by a crash, then starts the workers and the periodic reaper.
    pub async fn start(
        store: Store,
        executors: Executors,
        cfg: WorkerConfig,
    ) -> crate::store::StoreResult<WorkerPool> {
        let reaped = queue::reap(&store).await?;
        if reaped > 0 {
            info!(
                reaped,
                "requeued jobs whose lease expired before this start"
            );
        }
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
        // Zero workers is an API-only process: jobs wait for a pool elsewhere on the database.
        let workers = (0..cfg.workers)
            .map(|i| {
                let owner = format!("{}:{}:{i}", std::process::id(), &process[..12]);
                let ctx = ctx.clone();
                tokio::spawn(async move { worker_loop(ctx, owner).await })
            })
            .collect();
        let reaper = tokio::spawn(reaper_loop(ctx));
        info!(
            workers = cfg.workers,
            lease_s = cfg.lease.as_secs_f64(),
            "worker pool started"
        );
        Ok(WorkerPool {
            workers,
            reaper,
            stop,
            abort,
            notify,
            grace: cfg.shutdown_grace,
        })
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
        self.reaper.abort();
        info!("worker pool stopped");
    }
}

async fn reaper_loop(ctx: Ctx) {
    let mut stop = ctx.stop.clone();
    loop {
        tokio::select! {
            _ = tokio::time::sleep(ctx.cfg.reap_interval) => {}
            _ = stop.wait_for(|s| *s) => return,
        }
        match queue::reap(&ctx.store).await {
            Ok(0) => {}
            Ok(n) => {
                info!(requeued_or_failed = n, "reaped expired leases");
                ctx.notify.notify_waiters();
            }
            Err(e) => warn!(error = %e, "reaper failed"),
        }
    }
}

async fn worker_loop(ctx: Ctx, owner: String) {
    let mut stop = ctx.stop.clone();
    loop {
        if *stop.borrow() {
            return;
        }
        match queue::claim(
            &ctx.store,
            &ctx.kinds,
            &owner,
            ctx.cfg.lease.as_millis() as i64,
        )
        .await
        {
            Ok(Some(job)) => {
                let span = tracing::info_span!("job", job_id = %job.id, kind = %job.kind, attempt = job.attempt,
                    request_id = job.request_id.as_deref().unwrap_or("-"));
                run_job(&ctx, job).instrument(span).await;
                continue;
            }
            Ok(None) => {}
            Err(e) => warn!(error = %e, worker = %owner, "claim failed"),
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

async fn run_job(ctx: &Ctx, job: Claimed) {
    info!("job started");
    let started = std::time::Instant::now();
    let progress = Arc::new(Progress::default());
    let heartbeat = tokio::spawn(heartbeat_loop(ctx.clone(), job.clone(), progress.clone()));
    let result = match ctx.executors.get(&job.kind).cloned() {
        None => Err(JobFailure::Transient(format!(
            "no executor for kind `{}`",
            job.kind
        ))),
        Some(exec) => {
            let p = progress.clone();
            let request = job.request.clone();
            let joined = tokio::task::spawn_blocking(move || {
                std::panic::catch_unwind(AssertUnwindSafe(|| exec.execute(&request, &p)))
            })
            .await;
            match joined {
                Ok(Ok(r)) => r,
                Ok(Err(payload)) => Err(JobFailure::Permanent(JobError {
                    message: format!("the engine panicked: {}", panic_message(payload.as_ref())),
                    errors: vec![],
                })),
                Err(e) => Err(JobFailure::Permanent(JobError {
                    message: format!("the job task failed: {e}"),
                    errors: vec![],
                })),
            }
        }
    };
    heartbeat.abort();
    let elapsed_s = started.elapsed().as_secs_f64();
    let verdict = match result {
        Ok(output) => queue::succeed(&ctx.store, &job, output.as_ref())
            .await
            .map(|ok| (ok, "succeeded")),
        Err(JobFailure::Cancelled) => queue::cancelled(&ctx.store, &job)
            .await
            .map(|ok| (ok, "cancelled")),
        Err(JobFailure::Permanent(err)) => {
            warn!(error = %err.message, "job failed");
            queue::fail(&ctx.store, &job, &err)
                .await
                .map(|ok| (ok, "failed"))
        }
        Err(JobFailure::Transient(msg)) => queue::retry_or_fail(&ctx.store, &job, &msg)
            .await
            .map(|ok| (ok, "retry")),
        Err(JobFailure::Aborted) => {
            if *ctx.abort.borrow() {
                queue::release(&ctx.store, &job)
                    .await
                    .map(|ok| (ok, "released"))
            } else {
                Ok((false, "abandoned"))
            }
        }
    };
    if let Ok((_, outcome)) = &verdict {
        crate::api::metrics::metrics().record_job(&job.kind, outcome, elapsed_s);
    }
    match verdict {
        Ok((true, outcome)) => info!(outcome, elapsed_s, "job finished"),
        Ok((false, outcome)) => warn!(
            outcome,
            elapsed_s, "lease lost before the verdict; another attempt owns the job"
        ),
        Err(e) => {
            error!(error = %e, elapsed_s, "could not record the job's verdict; the reaper will requeue it")
        }
    }
}

async fn heartbeat_loop(ctx: Ctx, job: Claimed, progress: Arc<Progress>) {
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
        let (fraction, message) = progress.snapshot();
        match queue::heartbeat(
            &ctx.store,
            &job,
            ctx.cfg.lease.as_millis() as i64,
            fraction,
            &message,
        )
        .await
        {
            Ok(Beat::Held { cancel }) => {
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
            Err(e) => warn!(error = %e, "heartbeat failed"),
        }
    }
}
