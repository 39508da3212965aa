//! SQLite storage (sqlx): designs, durable jobs and their kind-specific results.
//!
//! The database runs in WAL mode with foreign keys on and a busy timeout. All writes go through
//! one single-connection pool, so the service's own writers never contend for SQLite's lock;
//! reads use a separate pool that WAL lets run alongside the writer.

pub mod designs;
pub mod jobs;
pub mod maintenance;
pub mod optimizations;
pub mod sweeps;

use std::str::FromStr;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};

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
        match self {
            StoreError::Sqlx(
                sqlx::Error::PoolTimedOut | sqlx::Error::PoolClosed | sqlx::Error::Io(_),
            ) => true,
            StoreError::Sqlx(sqlx::Error::Database(db)) => {
                let code = db.code().map(|c| c.to_string()).unwrap_or_default();
                // SQLITE_BUSY (5), SQLITE_LOCKED (6), SQLITE_NOMEM (7), SQLITE_IOERR (10), SQLITE_FULL (13)
                let primary = code.parse::<i32>().map(|c| c & 0xff).unwrap_or(-1);
                matches!(primary, 5 | 6 | 7 | 10 | 13)
            }
            _ => false,
        }
    }

    /// A UNIQUE constraint failed.
    pub fn is_unique_violation(&self) -> bool {
        matches!(self, StoreError::Sqlx(sqlx::Error::Database(db)) if db.is_unique_violation())
    }
}

pub type StoreResult<T> = Result<T, StoreError>;

/// Handle to the database: one writer pool and one reader pool on the same file.
#[derive(Clone, Debug)]
pub struct Store {
    write: SqlitePool,
    read: SqlitePool,
}

impl Store {
    /// Opens (creating if missing) the database at `url` (`sqlite://path.db`) and runs the
    /// migrations of `migrations/`.
    pub async fn open(url: &str, read_connections: u32) -> StoreResult<Store> {
        let base = SqliteConnectOptions::from_str(url)?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .foreign_keys(true)
            .busy_timeout(Duration::from_secs(5));
        let write = SqlitePoolOptions::new()
            .max_connections(1)
            .acquire_timeout(Duration::from_secs(10))
            .connect_with(base.clone())
            .await?;
        maintenance::check_not_newer(&write).await?;
        sqlx::migrate!("./migrations").run(&write).await?;
        let read = SqlitePoolOptions::new()
            .max_connections(read_connections.max(1))
            .acquire_timeout(Duration::from_secs(10))
            .connect_with(base.read_only(true))
            .await?;
        Ok(Store { write, read })
    }

    /// The pool every write goes through.
    pub fn writer(&self) -> &SqlitePool {
        &self.write
    }

    /// The pool for reads.
    pub fn reader(&self) -> &SqlitePool {
        &self.read
    }

    /// Readiness: the database answers a query.
    pub async fn ping(&self) -> StoreResult<()> {
        sqlx::query("SELECT 1").execute(&self.read).await?;
        Ok(())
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
