//! All SQL of the service: designs, durable jobs, the queue's transitions and each kind's
//! results, on SQLite (the embedded default) or PostgreSQL (several nodes on one database).
//!
//! The rest of the crate sees [`Store`]'s methods and plain row types, never a `sqlx` type.
//! [`Store`] is one interface over two backends with the same behaviour and guarantees: each
//! method runs the statements of the backend the URL chose. The SQLite statements are in the
//! module of their table ([`jobs`], [`queue`], …, with the connections in [`sqlite`]); the
//! PostgreSQL ones in [`postgres`]. Row types, the conversions from rows and anything else
//! that does not depend on the dialect are written once.
//!
//! Every write reports its commit's outcome (see [`writes`] for the rule and why), and its
//! failures are counted by kind for `/metrics`.

pub mod backup;
pub mod calibrations;
pub mod deletion;
pub mod designs;
pub mod fan_out;
mod feed;
pub mod jobs;
mod maintenance;
pub mod optimizations;
mod postgres;
pub mod queue;
mod rows;
mod sqlite;
mod statements;
pub mod sweeps;
pub mod writes;

use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use tokio::sync::Notify;

use postgres::Postgres;
use sqlite::Sqlite;
pub use writes::{Writability, WriteFailureKind, WriteOutcome};

/// Current time as RFC 3339 UTC with milliseconds, computed by SQLite (on PostgreSQL the
/// migration's `wetclutch_now()` gives the same text).
pub(crate) const NOW: &str = "strftime('%Y-%m-%dT%H:%M:%fZ','now')";

/// `url` with the password of its user info, if any, replaced by `***`, for logs and errors.
pub fn redacted_url(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_string();
    };
    let authority_end = rest.find(['/', '?']).unwrap_or(rest.len());
    let Some(at) = rest[..authority_end].rfind('@') else {
        return url.to_string();
    };
    match rest[..at].split_once(':') {
        Some((user, _password)) => format!("{scheme}://{user}:***{}", &rest[at..]),
        None => url.to_string(),
    }
}

/// PostgreSQL advisory lock keys (`pg_try_advisory_xact_lock`) of the maintenance passes: a
/// node runs a pass only while it holds its key, so one node at a time reaps or cleans.
pub mod advisory_locks {
    /// The rescuer's pass ([`super::Store::reap`]).
    pub const RESCUER: i64 = 0x7765_7463_6c75_0001;
    /// The cleaner's pass ([`super::Store::delete_finished`]).
    pub const CLEANER: i64 = 0x7765_7463_6c75_0002;
}

/// Milliseconds since the Unix epoch (lease clock).
pub fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

/// Errors of the storage layer.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database error: {0}")]
    Sqlx(#[from] sqlx::Error),
    #[error("migration failed: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    #[error("stored data is corrupt: {0}")]
    Corrupt(String),
    /// The database records migrations this binary does not know.
    #[error("{0}")]
    NewerSchema(String),
    /// The database URL names no backend this binary has.
    #[error("unsupported database URL {0:?}: use sqlite://path.db or postgres://user@host/db")]
    UnsupportedUrl(String),
}

impl StoreError {
    /// The database is busy, locked, full or unreachable: a temporary condition (503), not a bug.
    pub fn is_unavailable(&self) -> bool {
        WriteFailureKind::of(self).is_some()
            || matches!(self, StoreError::Sqlx(sqlx::Error::PoolClosed))
    }

    /// A UNIQUE constraint failed.
    pub fn is_unique_violation(&self) -> bool {
        matches!(self, StoreError::Sqlx(sqlx::Error::Database(db)) if db.is_unique_violation())
    }
}

pub type StoreResult<T> = Result<T, StoreError>;

/// Designs per evaluation part on PostgreSQL unless a node says otherwise: a generation of 64
/// designs then keeps four workers busy.
pub const DEFAULT_EVALUATION_PART_SIZE: usize = 16;

/// How a store connects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StoreOptions {
    /// SQLite: connections of the reader pool (the writer is always one connection).
    pub read_connections: u32,
    /// PostgreSQL: connections of the one pool the node uses for reads and writes.
    pub pool_size: u32,
    /// PostgreSQL: longest a statement may run before the server cancels it (`statement_timeout`).
    pub statement_timeout: Duration,
}

impl Default for StoreOptions {
    fn default() -> Self {
        Self {
            read_connections: 8,
            pool_size: 10,
            statement_timeout: Duration::from_secs(30),
        }
    }
}

/// The backend a store runs on.
#[derive(Clone, Debug)]
enum Backend {
    Sqlite(Sqlite),
    Postgres(Postgres),
}

/// Handle to the database.
#[derive(Clone, Debug)]
pub struct Store {
    backend: Backend,
    feed: Arc<feed::JobFeed>,
}

/// Defines [`Store`] methods that run the same-named method of the store's backend, so the
/// interface is listed once, here, and each backend must implement all of it.
macro_rules! on_backend {
    ($(
        $(#[$doc:meta])*
        fn $name:ident(&self $(, $arg:ident: $ty:ty)* $(,)?) -> $ret:ty;
    )*) => {
        impl Store {
            $(
                $(#[$doc])*
                pub async fn $name(&self $(, $arg: $ty)*) -> $ret {
                    match &self.backend {
                        Backend::Sqlite(db) => db.$name($($arg),*).await,
                        Backend::Postgres(db) => db.$name($($arg),*).await,
                    }
                }
            )*
        }
    };
}

on_backend! {
    /// The database answers a query.
    fn ping(&self) -> StoreResult<()>;
    /// Enqueues a job, or finds the one its idempotency key names.
    fn enqueue(&self, job: &jobs::NewJob<'_>) -> StoreResult<jobs::Enqueued>;
    fn get_job(&self, id: &str) -> StoreResult<Option<jobs::JobRow>>;
    /// The stored request JSON of a job.
    fn get_job_request(&self, id: &str) -> StoreResult<Option<String>>;
    /// Newest first.
    fn list_jobs(&self, filter: &jobs::JobFilter<'_>) -> StoreResult<Vec<jobs::JobRow>>;
    /// Cancels a queued job at once, or flags a running one for cooperative cancellation.
    fn cancel_job(&self, id: &str) -> StoreResult<jobs::CancelOutcome>;
    /// Number of jobs per state (evaluation parts, which are internal, left out).
    fn count_jobs_by_state(&self) -> StoreResult<Vec<(String, i64)>>;
    /// Claims the next queued job among `kinds` whose retry backoff has passed (see [`queue`]).
    fn claim(&self, kinds: &[&str], owner: &str, lease_ms: i64) -> StoreResult<Option<queue::Claimed>>;
    /// Extends the lease and persists progress.
    fn heartbeat(&self, job: &queue::Claimed, lease_ms: i64, fraction: f64, message: &str) -> StoreResult<queue::Beat>;
    /// Marks the job succeeded and writes its results, in one transaction; false if this
    /// worker no longer holds the lease.
    fn succeed(&self, job: &queue::Claimed, results: &queue::JobResults) -> StoreResult<bool>;
    /// Ends the job as failed with `error`.
    fn fail(&self, job: &queue::Claimed, error: &jobs::JobError) -> StoreResult<bool>;
    /// Ends a running job whose user asked to cancel it, once its run has stopped.
    fn cancel_running(&self, job: &queue::Claimed) -> StoreResult<bool>;
    /// A transient failure: back to the queue after the backoff while attempts remain.
    fn retry(&self, job: &queue::Claimed, message: &str, backoff: queue::RetryBackoff) -> StoreResult<bool>;
    /// Gives an unfinished job back to the queue without counting the attempt.
    fn release(&self, job: &queue::Claimed) -> StoreResult<bool>;
    /// Requeues, fails or cancels up to `batch` running jobs whose lease has expired.
    fn reap(&self, batch: u32, backoff: queue::RetryBackoff) -> StoreResult<u64>;
    /// Jobs waiting for a worker.
    fn count_queued(&self) -> StoreResult<i64>;
    /// Jobs waiting for a worker that the token named `submitted_by` submitted.
    fn count_queued_by(&self, submitted_by: &str) -> StoreResult<i64>;
    /// Why a succeeded sweep's stored results are unusable, or `None` if they are complete.
    fn sweep_results_problem(&self, job_id: &str) -> StoreResult<Option<String>>;
    /// Deletes up to `batch` finished jobs older than `retain_days` (see the cleaner).
    fn delete_finished(&self, retain_days: u32, batch: u32) -> StoreResult<u64>;
    fn insert_design(&self, name: Option<&str>, design: &crate::schema::DesignSpec, submitted_by: Option<&str>) -> StoreResult<designs::DesignRow>;
    /// Stores design `source.index` of an optimisation's final front, once.
    fn save_front_design(&self, name: &str, design: &crate::schema::DesignSpec, source: designs::FrontDesignSource<'_>, submitted_by: Option<&str>) -> StoreResult<designs::SavedFrontDesign>;
    fn get_design(&self, id: &str) -> StoreResult<Option<designs::DesignRow>>;
    /// Newest first; `before_seq` is the cursor (exclusive); only those `submitted_by` a token if given.
    fn list_designs(&self, limit: u32, before_seq: Option<i64>, submitted_by: Option<&str>) -> StoreResult<Vec<designs::DesignRow>>;
    /// Deletes a finished job with its results, unless a stored design was saved from it (see [`deletion`]).
    fn delete_job(&self, id: &str) -> StoreResult<deletion::JobDeletion>;
    /// Deletes a stored design no job names (see [`deletion`]).
    fn delete_design(&self, id: &str) -> StoreResult<deletion::DesignDeletion>;
    /// The stored results of a sweep job, or `None` if it has none (yet).
    fn get_sweep_report(&self, job_id: &str) -> StoreResult<Option<crate::report::SweepReport>>;
    /// The stored summary, or `None` if the job has no results (yet).
    fn get_optimization_summary(&self, job_id: &str) -> StoreResult<Option<crate::report::pareto::OptimizationSummary>>;
    /// One stored artefact of the run as text.
    fn get_optimization_artefact(&self, job_id: &str, what: optimizations::RunArtefact) -> StoreResult<Option<String>>;
    /// One artefact of every stage, in run order.
    fn get_optimization_stages(&self, job_id: &str, what: optimizations::StageArtefact) -> StoreResult<Vec<optimizations::StageRow>>;
    /// The stored calibration result, or `None` if the job has none (yet).
    fn get_calibration_result(&self, job_id: &str) -> StoreResult<Option<wetclutch_calibrate::CalibrationResult>>;
    /// One rendered artefact of a calibration as text.
    fn get_calibration_artefact(&self, job_id: &str, what: calibrations::CalibrationArtefact) -> StoreResult<Option<String>>;
    /// Suspends a running optimisation at a batch fanned out as part jobs (see [`fan_out`]);
    /// false if this worker no longer holds the lease.
    fn suspend(&self, job: &queue::Claimed, fan_out: &fan_out::FanOut) -> StoreResult<bool>;
    /// The batches of a fanned-out optimisation with the parts evaluated so far.
    fn get_evaluations(&self, job_id: &str) -> StoreResult<Vec<fan_out::StoredBatch>>;
    /// Closes the store's connections (SQLite first checkpoints its log into the main file).
    fn close(&self) -> ();
}

impl Store {
    /// Opens the database at `url` with the default [`StoreOptions`] but `read_connections`.
    pub async fn open(url: &str, read_connections: u32) -> StoreResult<Store> {
        let options = StoreOptions {
            read_connections,
            ..StoreOptions::default()
        };
        Store::open_with(url, &options).await
    }

    /// Opens the database at `url` and runs its backend's migrations: `sqlite://path.db` (the
    /// file is created if missing) or `postgres://…` (the database must exist).
    pub async fn open_with(url: &str, options: &StoreOptions) -> StoreResult<Store> {
        if url.starts_with("sqlite:") {
            let (db, feed_options) = Sqlite::open(url, options.read_connections).await?;
            Ok(Store {
                backend: Backend::Sqlite(db),
                feed: Arc::new(feed::JobFeed::new(feed::FeedSource::Sqlite(Box::new(
                    feed_options,
                )))),
            })
        } else if url.starts_with("postgres:") || url.starts_with("postgresql:") {
            let db = Postgres::open(url, options).await?;
            let source = feed::FeedSource::Postgres(db.pool().clone(), db.listen_pool().clone());
            Ok(Store {
                backend: Backend::Postgres(db),
                feed: Arc::new(feed::JobFeed::new(source)),
            })
        } else {
            Err(StoreError::UnsupportedUrl(redacted_url(url)))
        }
    }

    /// The backend's name, for logs and metrics.
    pub fn backend_name(&self) -> &'static str {
        match &self.backend {
            Backend::Sqlite(_) => "sqlite",
            Backend::Postgres(_) => "postgres",
        }
    }

    /// Follows a job's changes through the store's one change feed (see [`feed`]), checking
    /// every `poll`; `current` is the row as the caller just read it.
    pub fn follow_job(
        &self,
        current: jobs::JobRow,
        poll: Duration,
    ) -> tokio::sync::watch::Receiver<Arc<jobs::JobRow>> {
        self.feed.follow(current, poll)
    }

    /// Wakes `idle` whenever another node queues a job or requeues one (PostgreSQL's
    /// `LISTEN`); on SQLite there is no such signal, and idle workers rely on their poll.
    pub fn wake_on_queued(&self, idle: Arc<Notify>) {
        if let Backend::Postgres(db) = &self.backend {
            db.wake_on_queued(idle);
        }
    }

    /// Designs per evaluation part of a fanned-out optimisation, given the node's flag (0:
    /// evaluate in process): by default, fan out on PostgreSQL, where other nodes may claim
    /// the parts, and not on SQLite, where the nodes share one machine anyway.
    pub fn evaluation_part_size(&self, flag: Option<u64>) -> Option<usize> {
        match (flag, &self.backend) {
            (Some(0), _) | (None, Backend::Sqlite(_)) => None,
            (Some(n), _) => Some(usize::try_from(n).unwrap_or(usize::MAX)),
            (None, Backend::Postgres(_)) => Some(DEFAULT_EVALUATION_PART_SIZE),
        }
    }

    /// Failed writes of `kind` since the store was opened.
    pub fn write_failures(&self, kind: WriteFailureKind) -> u64 {
        self.write_health().failures(kind)
    }

    fn write_health(&self) -> &writes::WriteHealth {
        match &self.backend {
            Backend::Sqlite(db) => &db.writes,
            Backend::Postgres(db) => &db.writes,
        }
    }

    /// Can the database take a write now? A real write (reused for [`writes::PROBE_REUSE`]),
    /// and the standing refusal of the service's last failed write, if not yet overcome.
    pub async fn writability(&self) -> Writability {
        self.write_health()
            .writability(async {
                match tokio::time::timeout(writes::PROBE_TIMEOUT, self.probe_write()).await {
                    Ok(Ok(())) => Writability::Writable,
                    Ok(Err(e)) => Writability::Refused {
                        kind: WriteFailureKind::of(&e),
                        detail: e.to_string(),
                    },
                    Err(_) => Writability::Refused {
                        kind: Some(WriteFailureKind::Busy),
                        detail: format!(
                            "the writer was not free within {} s",
                            writes::PROBE_TIMEOUT.as_secs_f64()
                        ),
                    },
                }
            })
            .await
    }

    /// A real, content-free write through the backend (see each backend's `probe_write`).
    async fn probe_write(&self) -> StoreResult<()> {
        match &self.backend {
            Backend::Sqlite(db) => db.probe_write().await,
            Backend::Postgres(db) => db.probe_write().await,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::redacted_url;

    #[test]
    fn a_urls_password_is_redacted_and_nothing_else_changes() {
        for (url, shown) in [
            (
                "postgres://app:s3cr%40t@db.example:5432/wetclutch?sslmode=require",
                "postgres://app:***@db.example:5432/wetclutch?sslmode=require",
            ),
            ("postgres://app@db/wetclutch", "postgres://app@db/wetclutch"),
            ("postgresql://u:p@h/d", "postgresql://u:***@h/d"),
            ("sqlite://data/wetclutch.db", "sqlite://data/wetclutch.db"),
            ("sqlite:wetclutch.db", "sqlite:wetclutch.db"),
            ("postgres://h/d?user=a@b", "postgres://h/d?user=a@b"),
        ] {
            assert_eq!(redacted_url(url), shown, "{url}");
        }
    }
}
