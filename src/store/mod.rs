//! All SQL of the service: designs, durable jobs, the queue's transitions and each kind's
//! results, on SQLite (sqlx).
//!
//! The rest of the crate sees [`Store`]'s methods and plain row types, never a `sqlx` type, so
//! a second backend can implement the same interface. The database runs in WAL mode with
//! foreign keys on and a busy timeout. All writes go through one single-connection pool, so the
//! service's own writers never contend for SQLite's lock; reads use a separate pool that WAL
//! lets run alongside the writer.
//!
//! Every write reports its commit's outcome (see [`writes`] for the rule and why), and goes
//! through [`Store::observed`], which counts the failures by kind for `/metrics`.

pub mod designs;
mod feed;
pub mod jobs;
mod maintenance;
pub mod optimizations;
pub mod queue;
pub mod sweeps;
pub mod writes;

use std::future::Future;
use std::str::FromStr;
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};

use writes::WriteConnection;
use writes::WriteHealth;
pub use writes::{Writability, WriteFailureKind, WriteOutcome};

/// Current time as RFC 3339 UTC with milliseconds, computed by SQLite.
pub(crate) const NOW: &str = "strftime('%Y-%m-%dT%H:%M:%fZ','now')";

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

/// The write of [`Store::probe_write`].
async fn rewrite_user_version(conn: &mut sqlx::SqliteConnection) -> StoreResult<()> {
    use sqlx::Connection;
    let mut tx = conn.begin().await?;
    let version: i64 = sqlx::query_scalar("PRAGMA user_version")
        .fetch_one(&mut *tx)
        .await?;
    sqlx::query(&format!("PRAGMA user_version = {version}"))
        .execute(&mut *tx)
        .await?;
    tx.commit().await?;
    Ok(())
}

/// Handle to the database: one writer pool and one reader pool on the same file.
#[derive(Clone, Debug)]
pub struct Store {
    write: SqlitePool,
    read: SqlitePool,
    writes: Arc<WriteHealth>,
    feed: Arc<feed::JobFeed>,
}

impl Store {
    /// Opens (creating if missing) the database at `url` (`sqlite://path.db`) and runs the
    /// migrations of `migrations/sqlite/`.
    pub async fn open(url: &str, read_connections: u32) -> StoreResult<Store> {
        let base = SqliteConnectOptions::from_str(url)?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .foreign_keys(true)
            .busy_timeout(Duration::from_secs(5));
        let dir = base.get_filename().parent().map(|d| {
            if d.as_os_str().is_empty() {
                ".".into()
            } else {
                d.to_path_buf()
            }
        });
        let write = SqlitePoolOptions::new()
            .max_connections(1)
            .acquire_timeout(Duration::from_secs(10))
            .connect_with(base.clone())
            .await?;
        maintenance::check_not_newer(&write).await?;
        sqlx::migrate!("./migrations/sqlite").run(&write).await?;
        let feed = Arc::new(feed::JobFeed::new(base.clone().read_only(true)));
        let read = SqlitePoolOptions::new()
            .max_connections(read_connections.max(1))
            .acquire_timeout(Duration::from_secs(10))
            .connect_with(base.read_only(true))
            .await?;
        Ok(Store {
            write,
            read,
            writes: Arc::new(WriteHealth::new(dir)),
            feed,
        })
    }

    /// The pool every write goes through.
    fn writer(&self) -> &SqlitePool {
        &self.write
    }

    /// The pool for reads.
    fn reader(&self) -> &SqlitePool {
        &self.read
    }

    /// Follows a job's changes through the store's one change feed (see [`feed`]), polling
    /// every `poll`; `current` is the row as the caller just read it.
    pub fn follow_job(
        &self,
        current: jobs::JobRow,
        poll: Duration,
    ) -> tokio::sync::watch::Receiver<Arc<jobs::JobRow>> {
        self.feed.follow(current, poll)
    }

    /// The database answers a query.
    pub async fn ping(&self) -> StoreResult<()> {
        sqlx::query("SELECT 1").execute(&self.read).await?;
        Ok(())
    }

    /// Awaits a write of the service and notes its outcome in the write health.
    async fn observed<T: WriteOutcome>(
        &self,
        write: impl Future<Output = StoreResult<T>>,
    ) -> StoreResult<T> {
        let outcome = write.await;
        self.writes.note(&outcome);
        outcome
    }

    /// The writer connection for one transaction (see [`WriteConnection`]).
    async fn write_connection(&self) -> StoreResult<WriteConnection> {
        let conn = self
            .observed(async { Ok(self.write.acquire().await?) })
            .await?;
        Ok(WriteConnection::new(conn, self.writes.clone()))
    }

    /// Failed writes of `kind` since the store was opened.
    pub fn write_failures(&self, kind: WriteFailureKind) -> u64 {
        self.writes.failures(kind)
    }

    /// Can the database take a write now? A real write (reused for [`writes::PROBE_REUSE`]),
    /// and the standing refusal of the service's last failed write, if not yet overcome.
    pub async fn writability(&self) -> Writability {
        self.writes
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

    /// Commits a transaction that rewrites the database header's `user_version` with its own
    /// value: the content does not change, but the page is appended to the write-ahead log
    /// like any other write's, so the probe fails exactly when real writes would.
    async fn probe_write(&self) -> StoreResult<()> {
        let mut conn = WriteConnection::new(self.write.acquire().await?, self.writes.clone());
        let outcome = rewrite_user_version(&mut conn).await;
        conn.discard_if_failed(outcome)
    }

    /// Checkpoints the WAL into the main file and closes both pools.
    pub async fn close(&self) {
        let _ = sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)")
            .execute(&self.write)
            .await;
        self.read.close().await;
        self.write.close().await;
    }
}
