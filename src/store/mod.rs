//! All SQL of the service: designs, durable jobs, the queue's transitions and each kind's
//! results, on SQLite (the embedded default) or PostgreSQL (several nodes on one database).
//!
//! The rest of the crate sees [`Store`]'s methods and plain row types, never a `sqlx` type.
//! [`Store`] is one interface over two backends with the same behaviour and guarantees; its
//! methods are listed below, each with what it promises. A statement whose SQL is the same on
//! both dialects is written once, in the module of its table ([`jobs`], [`queue`],
//! [`fan_out`], [`designs`], each kind's results module, …), against the connections of
//! [`connection`]. `sqlite/` and `postgres/` hold each backend's connections and what is its
//! own, with the reason beside it: the deletions' order of statements, the start-up schema
//! check, and PostgreSQL's locks.
//!
//! Every write reports its commit's outcome (see [`writes`] for the rule and why), and its
//! failures are counted by kind for `/metrics`.

pub mod backup;
pub mod calibrations;
mod connection;
pub mod deletion;
pub mod designs;
mod error;
pub mod fan_out;
mod feed;
pub mod jobs;
mod lease;
mod maintenance;
pub mod maps;
pub mod optimizations;
mod postgres;
pub mod queue;
mod results;
mod rows;
mod sqlite;
mod statements;
pub mod sweeps;
pub mod tolerance_studies;
pub mod writes;

use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use tokio::sync::Notify;

use connection::{Pooled, WriteConn};
pub use error::{StoreError, StoreResult};
pub use maintenance::advisory_locks;
use postgres::Postgres;
use sqlite::Sqlite;
use statements::run;
pub use writes::{Writability, WriteFailureKind, WriteOutcome};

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

/// Milliseconds since the Unix epoch (lease clock).
pub fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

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

/// The interface: every method of the store, each running the shared statements of its
/// module on a connection of the store's backend (or, where a backend has its own way, that
/// backend's).
impl Store {
    /// The database answers a query.
    pub async fn ping(&self) -> StoreResult<()> {
        run(&mut self.read_conn().await?, "SELECT 1", &[]).await?;
        Ok(())
    }

    /// Enqueues a job, or finds the one its idempotency key names.
    pub async fn enqueue(&self, job: &jobs::NewJob<'_>) -> StoreResult<jobs::Enqueued> {
        self.write(async |c| jobs::enqueue(c, job).await).await
    }

    /// A job users see (not an evaluation part), without its request.
    pub async fn get_job(&self, id: &str) -> StoreResult<Option<jobs::JobRow>> {
        jobs::get_job(&mut self.read_conn().await?, id).await
    }

    /// The stored request JSON of a job.
    pub async fn get_job_request(&self, id: &str) -> StoreResult<Option<String>> {
        jobs::get_job_request(&mut self.read_conn().await?, id).await
    }

    /// Jobs users see, newest first.
    pub async fn list_jobs(&self, filter: &jobs::JobFilter<'_>) -> StoreResult<Vec<jobs::JobRow>> {
        jobs::list_jobs(&mut self.read_conn().await?, filter).await
    }

    /// Cancels a queued job at once, or flags a running one for cooperative cancellation.
    pub async fn cancel_job(&self, id: &str) -> StoreResult<jobs::CancelOutcome> {
        self.write(async |c| jobs::cancel_job(c, id).await).await
    }

    /// Number of jobs per state (evaluation parts, which are internal, left out).
    pub async fn count_jobs_by_state(&self) -> StoreResult<Vec<(String, i64)>> {
        jobs::count_jobs_by_state(&mut self.read_conn().await?).await
    }

    /// Claims the next queued job among `kinds` whose retry backoff has passed (see [`queue`]).
    pub async fn claim(
        &self,
        kinds: &[crate::schema::JobKind],
        owner: &str,
        lease_ms: i64,
    ) -> StoreResult<Option<queue::Claimed>> {
        self.write(async |c| queue::claim(c, kinds, owner, lease_ms).await)
            .await
    }

    /// Extends the lease and persists progress.
    pub async fn heartbeat(
        &self,
        job: &queue::Claimed,
        lease_ms: i64,
        progress: &jobs::ProgressReport,
    ) -> StoreResult<queue::Beat> {
        self.write(async |c| queue::heartbeat(c, job, lease_ms, progress).await)
            .await
    }

    /// Marks the job succeeded and writes its results, in one transaction; false (and
    /// nothing written) if this worker no longer holds the lease.
    pub async fn succeed(
        &self,
        job: &queue::Claimed,
        results: &queue::JobResults,
    ) -> StoreResult<bool> {
        self.write(async |c| queue::transition(c, job, queue::Verdict::succeeded(results)).await)
            .await
    }

    /// Ends the job as failed with `error`.
    pub async fn fail(&self, job: &queue::Claimed, error: &jobs::JobError) -> StoreResult<bool> {
        let json = error.to_json();
        self.write(async |c| queue::transition(c, job, queue::Verdict::failed(&json)).await)
            .await
    }

    /// Ends a running job whose user asked to cancel it, once its run has stopped.
    pub async fn cancel_running(&self, job: &queue::Claimed) -> StoreResult<bool> {
        self.write(async |c| queue::transition(c, job, queue::Verdict::cancelled()).await)
            .await
    }

    /// A transient failure: back to the queue after the backoff while attempts remain, else
    /// failed.
    pub async fn retry(
        &self,
        job: &queue::Claimed,
        message: &str,
        backoff: queue::RetryBackoff,
    ) -> StoreResult<bool> {
        self.write(async |c| queue::retry(c, job, message, backoff).await)
            .await
    }

    /// Gives an unfinished job back to the queue without counting the attempt (graceful
    /// shutdown); a job whose user asked to cancel it is cancelled instead.
    pub async fn release(&self, job: &queue::Claimed) -> StoreResult<bool> {
        self.write(async |c| queue::transition(c, job, queue::Verdict::released()).await)
            .await
    }

    /// Requeues, fails or cancels up to `batch` running jobs whose lease has expired.
    pub async fn reap(&self, batch: u32, backoff: queue::RetryBackoff) -> StoreResult<u64> {
        self.write(async |c| queue::reap(c, batch, backoff).await)
            .await
    }

    /// Jobs waiting for a worker.
    pub async fn count_queued(&self) -> StoreResult<i64> {
        maintenance::count_queued(&mut self.read_conn().await?).await
    }

    /// Jobs waiting for a worker that the token named `submitted_by` submitted.
    pub async fn count_queued_by(&self, submitted_by: &str) -> StoreResult<i64> {
        maintenance::count_queued_by(&mut self.read_conn().await?, submitted_by).await
    }

    /// Why a succeeded sweep's stored results are unusable, or `None` if they are complete.
    pub async fn sweep_results_problem(&self, job_id: &str) -> StoreResult<Option<String>> {
        maintenance::sweep_results_problem(&mut self.read_conn().await?, job_id).await
    }

    /// Deletes up to `batch` finished jobs older than `retain_days` (see the cleaner).
    pub async fn delete_finished(&self, retain_days: u32, batch: u32) -> StoreResult<u64> {
        self.write(async |c| maintenance::delete_finished(c, retain_days, batch).await)
            .await
    }

    /// Stores a design under a new id.
    pub async fn insert_design(
        &self,
        name: Option<&str>,
        design: &crate::schema::DesignSpec,
        submitted_by: Option<&str>,
    ) -> StoreResult<designs::DesignRow> {
        self.write(async |c| designs::insert_design(c, name, design, submitted_by).await)
            .await
    }

    /// Stores design `source.index` of an optimisation's final front, once.
    pub async fn save_front_design(
        &self,
        name: &str,
        design: &crate::schema::DesignSpec,
        source: designs::FrontDesignSource<'_>,
        submitted_by: Option<&str>,
    ) -> StoreResult<designs::SavedFrontDesign> {
        self.write(async |c| {
            designs::save_front_design(c, name, design, source, submitted_by).await
        })
        .await
    }

    pub async fn get_design(&self, id: &str) -> StoreResult<Option<designs::DesignRow>> {
        designs::get_design(&mut self.read_conn().await?, id).await
    }

    /// Newest first; `before_seq` is the cursor (exclusive); only those `submitted_by` a token if given.
    pub async fn list_designs(
        &self,
        limit: u32,
        before_seq: Option<i64>,
        submitted_by: Option<&str>,
    ) -> StoreResult<Vec<designs::DesignRow>> {
        designs::list_designs(
            &mut self.read_conn().await?,
            limit,
            before_seq,
            submitted_by,
        )
        .await
    }

    /// Deletes a finished job with its results, unless a stored design was saved from it (see [`deletion`]).
    pub async fn delete_job(&self, id: &str) -> StoreResult<deletion::JobDeletion> {
        self.write(async |c| c.delete_job(id).await).await
    }

    /// Deletes a stored design no job names (see [`deletion`]).
    pub async fn delete_design(&self, id: &str) -> StoreResult<deletion::DesignDeletion> {
        self.write(async |c| c.delete_design(id).await).await
    }

    /// The stored results of a sweep job, or `None` if it has none (yet).
    pub async fn get_sweep_report(
        &self,
        job_id: &str,
    ) -> StoreResult<Option<crate::report::SweepReport>> {
        sweeps::get_sweep_report(&mut self.read_conn().await?, job_id).await
    }

    /// The stored summary, or `None` if the job has no results (yet).
    pub async fn get_optimization_summary(
        &self,
        job_id: &str,
    ) -> StoreResult<Option<crate::report::pareto::OptimizationSummary>> {
        optimizations::get_optimization_summary(&mut self.read_conn().await?, job_id).await
    }

    /// One stored artefact of the run as text.
    pub async fn get_optimization_artefact(
        &self,
        job_id: &str,
        what: optimizations::RunArtefact,
    ) -> StoreResult<Option<String>> {
        optimizations::get_optimization_artefact(&mut self.read_conn().await?, job_id, what).await
    }

    /// One artefact of every stage, in run order.
    pub async fn get_optimization_stages(
        &self,
        job_id: &str,
        what: optimizations::StageArtefact,
    ) -> StoreResult<Vec<optimizations::StageRow>> {
        optimizations::get_optimization_stages(&mut self.read_conn().await?, job_id, what).await
    }

    /// The stored calibration result, or `None` if the job has none (yet).
    pub async fn get_calibration_result(
        &self,
        job_id: &str,
    ) -> StoreResult<Option<wetclutch_calibrate::CalibrationResult>> {
        calibrations::get_calibration_result(&mut self.read_conn().await?, job_id).await
    }

    /// One rendered artefact of a calibration as text.
    pub async fn get_calibration_artefact(
        &self,
        job_id: &str,
        what: calibrations::CalibrationArtefact,
    ) -> StoreResult<Option<String>> {
        calibrations::get_calibration_artefact(&mut self.read_conn().await?, job_id, what).await
    }

    /// The stored result of a tolerance study, or `None` if the job has none (yet).
    pub async fn get_tolerance_study_result(
        &self,
        job_id: &str,
    ) -> StoreResult<Option<crate::report::tolerance_study::ToleranceStudyResult>> {
        tolerance_studies::get_tolerance_study_result(&mut self.read_conn().await?, job_id).await
    }

    /// The samples table of a tolerance study as CSV text, or `None` if the job has none (yet).
    pub async fn get_tolerance_study_samples_csv(
        &self,
        job_id: &str,
    ) -> StoreResult<Option<String>> {
        tolerance_studies::get_tolerance_study_samples_csv(&mut self.read_conn().await?, job_id)
            .await
    }

    /// The stored result of a drag map (its axes, slices and grid points), or `None` if the
    /// job has none (yet).
    pub async fn get_map_result(
        &self,
        job_id: &str,
    ) -> StoreResult<Option<crate::report::map::MapResult>> {
        maps::get_map_result(&mut self.read_conn().await?, job_id).await
    }

    /// Suspends a running optimisation at a batch fanned out as part jobs (see [`fan_out`]);
    /// false if this worker no longer holds the lease.
    pub async fn suspend(
        &self,
        job: &queue::Claimed,
        fan_out: &fan_out::FanOut,
    ) -> StoreResult<bool> {
        self.write(async |c| fan_out::suspend(c, job, fan_out).await)
            .await
    }

    /// The batches of a fanned-out optimisation with the parts evaluated so far.
    pub async fn get_evaluations(&self, job_id: &str) -> StoreResult<Vec<fan_out::StoredBatch>> {
        fan_out::get_evaluations(&mut self.read_conn().await?, job_id).await
    }

    /// Closes the store's connections (SQLite first checkpoints its log into the main file).
    pub async fn close(&self) {
        match &self.backend {
            Backend::Sqlite(db) => db.close().await,
            Backend::Postgres(db) => db.close().await,
        }
    }
}

/// The connections of the interface's methods.
impl Store {
    /// A connection for reads.
    async fn read_conn(&self) -> StoreResult<Pooled> {
        Ok(match &self.backend {
            Backend::Sqlite(db) => Pooled::Sqlite(db.reader().acquire().await?),
            Backend::Postgres(db) => Pooled::Postgres(db.pool().acquire().await?),
        })
    }

    /// Runs one write of the service on the writer and settles its outcome (see
    /// [`WriteConn::settle`]).
    async fn write<T: WriteOutcome>(
        &self,
        write: impl AsyncFnOnce(&mut WriteConn) -> StoreResult<T>,
    ) -> StoreResult<T> {
        // Waiting for the writer counts as a write: a writer that stays taken is a busy
        // database, a pool that gives no connection an unreachable one.
        let health = self.write_health();
        let taken = match &self.backend {
            Backend::Sqlite(db) => health
                .observe(db.writer().acquire())
                .await
                .map(Pooled::Sqlite),
            Backend::Postgres(db) => health
                .observe(db.pool().acquire())
                .await
                .map(Pooled::Postgres),
        };
        let mut conn = WriteConn::new(taken?, Arc::clone(health));
        let outcome = write(&mut conn).await;
        conn.settle(outcome)
    }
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
            let db = Postgres::open(url, options.pool_size, options.statement_timeout).await?;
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

    fn write_health(&self) -> &Arc<writes::WriteHealth> {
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
