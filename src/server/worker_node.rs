//! `wetclutch worker`: a process that runs jobs from the database and serves no HTTP.
//!
//! Any number of worker nodes and API nodes (`serve --workers 0`, or `serve` with its own
//! workers) share one database: every claim is one atomic queue transition, so a job runs on one
//! worker at a time wherever its workers live, and the rescuer (which every node runs; its
//! requeue is a single guarded statement, so two rescuers never requeue a job twice) returns
//! the jobs of a node that died. A worker node learns of new jobs by its workers' fallback
//! poll, since submissions are made in another process.

use std::future::Future;

use tokio::sync::watch;

use super::{declared_defaults, default_workers, DatabaseArgs, JobArgs};
use crate::jobs::maintenance::rescuer;
use crate::jobs::worker::WorkerPool;
use crate::store::redacted_url;

/// Configuration of `wetclutch worker`; every flag is also a `WETCLUTCH_*` environment
/// variable, with the same meaning as for `wetclutch serve` (the shared flags are declared
/// once, in [`DatabaseArgs`] and [`JobArgs`]).
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct WorkerNodeConfig {
    #[command(flatten)]
    pub store: DatabaseArgs,
    /// Number of job workers (default: number of cores).
    #[arg(long, env = "WETCLUTCH_WORKERS", default_value_t = default_workers(), value_parser = parse_workers)]
    pub workers: usize,
    #[command(flatten)]
    pub jobs: JobArgs,
}

/// A worker node without workers would do nothing: at least one.
fn parse_workers(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=1024).contains(&n) => Ok(n),
        _ => Err(format!(
            "{s:?} is not a number of workers between 1 and 1024"
        )),
    }
}

impl WorkerNodeConfig {
    /// The declared defaults with the given database (used by tests and tools).
    pub fn new(database: impl Into<String>) -> Self {
        let defaults: Self = declared_defaults();
        Self {
            store: DatabaseArgs {
                database: database.into(),
                ..defaults.store
            },
            ..defaults
        }
    }
}

/// Runs jobs until `signal` completes. Then it stops claiming, lets running jobs finish within
/// the grace period, and gives the rest back to the queue.
pub async fn run_worker_node(
    cfg: &WorkerNodeConfig,
    signal: impl Future<Output = ()>,
) -> anyhow::Result<()> {
    let store = cfg.store.open(4).await?;
    let rescue = cfg.jobs.rescuer();
    let rescued = rescuer::run_once(&store, &rescue).await?;
    if rescued > 0 {
        tracing::info!(rescued, "requeued jobs whose lease expired");
    }
    let pool = WorkerPool::start(
        store.clone(),
        cfg.store.executors(&store),
        cfg.jobs.workers(cfg.workers),
    );
    let (shutdown, _) = watch::channel(false);
    rescuer::spawn(store.clone(), rescue, pool.notifier(), shutdown.subscribe());
    tracing::info!(database = %redacted_url(&cfg.store.database), backend = store.backend_name(), workers = cfg.workers, "worker node running jobs");
    signal.await;
    tracing::info!("shutting down: no new jobs; running jobs get the grace period");
    let _ = shutdown.send(true);
    pool.shutdown().await;
    store.close().await;
    Ok(())
}
