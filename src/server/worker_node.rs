//! `wetclutch worker`: a process that runs jobs from the database and serves no HTTP.
//!
//! Any number of worker nodes and API nodes (`serve --workers 0`, or `serve` with its own
//! workers) share one database: every claim is one atomic queue transition, so a job runs on one
//! worker at a time wherever its workers live, and the rescuer (which every node runs; its
//! requeue is a single guarded statement, so two rescuers never requeue a job twice) returns
//! the jobs of a node that died. A worker node learns of new jobs by its workers' fallback
//! poll, since submissions are made in another process.

use std::future::Future;
use std::time::Duration;

use anyhow::Context;
use tokio::sync::watch;

use super::{default_workers, parse_backoff_s, rescuer_config, retry_backoff};
use crate::jobs::maintenance::rescuer;
use crate::jobs::worker::{WorkerConfig, WorkerPool};
use crate::jobs::Executors;
use crate::store::{redacted_url, Store, StoreOptions};

/// Configuration of `wetclutch worker`; every flag is also a `WETCLUTCH_*` environment
/// variable, with the same meaning as for `wetclutch serve`.
#[derive(Debug, Clone, clap::Args)]
pub struct WorkerNodeConfig {
    /// Database URL of the service whose jobs this node runs: `sqlite://path.db` or
    /// `postgres://user:password@host:port/database`.
    #[arg(
        long,
        env = "WETCLUTCH_DATABASE",
        default_value = "sqlite://wetclutch.db"
    )]
    pub database: String,
    /// PostgreSQL: connections this node keeps to the database (for reads and writes).
    #[arg(long, env = "WETCLUTCH_DB_POOL_SIZE", default_value_t = 10, value_parser = clap::value_parser!(u32).range(2..=1000))]
    pub db_pool_size: u32,
    /// PostgreSQL: milliseconds a statement may run before the server cancels it.
    #[arg(long, env = "WETCLUTCH_DB_STATEMENT_TIMEOUT_MS", default_value_t = 30_000, value_parser = clap::value_parser!(u64).range(1..=3_600_000))]
    pub db_statement_timeout_ms: u64,
    /// Fan each optimisation's batches of true-model evaluations out as parts of at most this
    /// many designs, which any worker on any node claims; 0 evaluates them in the worker
    /// that runs the optimisation. Default: 16 on PostgreSQL, 0 on SQLite.
    #[arg(long, env = "WETCLUTCH_EVALUATION_PART_SIZE", value_parser = clap::value_parser!(u64).range(0..=100_000))]
    pub evaluation_part_size: Option<u64>,
    /// Number of job workers (default: number of cores).
    #[arg(long, env = "WETCLUTCH_WORKERS", default_value_t = default_workers(), value_parser = parse_workers)]
    pub workers: usize,
    /// Seconds running jobs may take to finish at shutdown before they are released.
    #[arg(long, env = "WETCLUTCH_SHUTDOWN_GRACE_S", default_value_t = 30)]
    pub shutdown_grace_s: u64,
    /// Seconds a job's lease lasts without a heartbeat.
    #[arg(long, env = "WETCLUTCH_LEASE_S", default_value_t = 30)]
    pub lease_s: u64,
    /// Seconds a job waits before its first retry; doubling, at most a minute.
    #[arg(long, env = "WETCLUTCH_RETRY_BACKOFF_S", default_value_t = 1.0, value_parser = parse_backoff_s)]
    pub retry_backoff_s: f64,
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
    /// Defaults with the given database (used by tests and tools).
    pub fn new(database: impl Into<String>) -> Self {
        Self {
            database: database.into(),
            db_pool_size: 10,
            db_statement_timeout_ms: 30_000,
            evaluation_part_size: None,
            workers: default_workers(),
            shutdown_grace_s: 30,
            lease_s: 30,
            retry_backoff_s: 1.0,
        }
    }
}

/// Runs jobs until `signal` completes. Then it stops claiming, lets running jobs finish within
/// the grace period, and gives the rest back to the queue.
pub async fn run_worker_node(
    cfg: &WorkerNodeConfig,
    signal: impl Future<Output = ()>,
) -> anyhow::Result<()> {
    let store = Store::open_with(
        &cfg.database,
        &StoreOptions {
            read_connections: 4,
            pool_size: cfg.db_pool_size,
            statement_timeout: Duration::from_millis(cfg.db_statement_timeout_ms),
        },
    )
    .await
    .with_context(|| format!("opening {}", redacted_url(&cfg.database)))?;
    let backoff = retry_backoff(cfg.retry_backoff_s);
    let rescue = rescuer_config(cfg.lease_s, backoff);
    let rescued = rescuer::run_once(&store, &rescue).await?;
    if rescued > 0 {
        tracing::info!(rescued, "requeued jobs whose lease expired");
    }
    let pool = WorkerPool::start(
        store.clone(),
        Executors::standard(store.evaluation_part_size(cfg.evaluation_part_size)),
        WorkerConfig {
            workers: cfg.workers,
            lease: Duration::from_secs(cfg.lease_s.max(1)),
            shutdown_grace: Duration::from_secs(cfg.shutdown_grace_s),
            retry_backoff: backoff,
            ..WorkerConfig::default()
        },
    );
    let (shutdown, _) = watch::channel(false);
    rescuer::spawn(store.clone(), rescue, pool.notifier(), shutdown.subscribe());
    tracing::info!(database = %redacted_url(&cfg.database), backend = store.backend_name(), workers = cfg.workers, "worker node running jobs");
    signal.await;
    tracing::info!("shutting down: no new jobs; running jobs get the grace period");
    let _ = shutdown.send(true);
    pool.shutdown().await;
    store.close().await;
    Ok(())
}
