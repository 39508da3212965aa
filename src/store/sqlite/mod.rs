//! The SQLite backend (the embedded default): its connections, and the few statements that are
//! SQLite's own (each module says why); every other statement is shared with PostgreSQL and
//! lives in the module of its table ([`super::jobs`], [`super::queue`], …).
//!
//! The connections: one single-connection writer pool and one reader pool on the same file, in
//! WAL mode with foreign keys on and a busy timeout. All writes go through the one writer, so
//! the service's own writers never contend for SQLite's lock; reads use the separate pool that
//! WAL lets run alongside it.

pub(crate) mod deletion;
mod maintenance;

use std::str::FromStr;
use std::sync::Arc;
use std::time::Duration;

use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};

use super::error::StoreResult;
use super::writes::WriteHealth;

/// Handle to a SQLite database.
#[derive(Clone, Debug)]
pub(crate) struct Sqlite {
    write: SqlitePool,
    read: SqlitePool,
    pub(super) writes: Arc<WriteHealth>,
}

impl Sqlite {
    /// Opens (creating if missing) the database at `url` (`sqlite://path.db`) and runs the
    /// migrations of `migrations/sqlite/`. Also returns the options the change feed opens its
    /// own read-only connection with.
    pub(super) async fn open(
        url: &str,
        read_connections: u32,
    ) -> StoreResult<(Sqlite, SqliteConnectOptions)> {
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
        // Nodes starting together on one file take turns to open it: switching it to WAL mode
        // and migrating it need the file to themselves, and sqlx does not lock SQLite
        // migrations against other processes (each would apply the same migration).
        let _opening = OpenLock::take(base.get_filename()).await?;
        let write = SqlitePoolOptions::new()
            .max_connections(1)
            .acquire_timeout(Duration::from_secs(10))
            .connect_with(base.clone())
            .await?;
        maintenance::check_not_newer(&write).await?;
        sqlx::migrate!("./migrations/sqlite").run(&write).await?;
        let read = SqlitePoolOptions::new()
            .max_connections(read_connections.max(1))
            .acquire_timeout(Duration::from_secs(10))
            .connect_with(base.clone().read_only(true))
            .await?;
        let db = Sqlite {
            write,
            read,
            writes: Arc::new(WriteHealth::new(dir)),
        };
        Ok((db, base.read_only(true)))
    }

    /// The pool for reads.
    pub(super) fn reader(&self) -> &SqlitePool {
        &self.read
    }

    /// The pool of one connection every write goes through.
    pub(super) fn writer(&self) -> &SqlitePool {
        &self.write
    }

    /// Commits a transaction that rewrites the database header's `user_version` with its own
    /// value: the content does not change, but the page is appended to the write-ahead log
    /// like any other write's, so the probe fails exactly when real writes would.
    pub(super) async fn probe_write(&self) -> StoreResult<()> {
        let mut conn = self.write.acquire().await?;
        let outcome = rewrite_user_version(&mut conn).await;
        if outcome.is_err() {
            conn.close_on_drop();
        }
        outcome
    }

    /// Checkpoints the WAL into the main file and closes both pools.
    pub(super) async fn close(&self) {
        let _ = sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)")
            .execute(&self.write)
            .await;
        self.read.close().await;
        self.write.close().await;
    }
}

/// An exclusive `flock` on `<database>-migrate.lock` beside the database file, held while one
/// process opens the database and runs the migrations; released when dropped (or when the
/// process dies).
struct OpenLock {
    _file: std::fs::File,
}

impl OpenLock {
    async fn take(database: &std::path::Path) -> StoreResult<OpenLock> {
        let mut path = database.as_os_str().to_owned();
        path.push("-migrate.lock");
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(sqlx::Error::Io)?;
        tokio::task::spawn_blocking(move || {
            use std::os::fd::AsRawFd;
            // SAFETY: the descriptor is open for the duration of the call.
            if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX) } != 0 {
                return Err(sqlx::Error::Io(std::io::Error::last_os_error()).into());
            }
            Ok(OpenLock { _file: file })
        })
        .await
        .map_err(|e| sqlx::Error::Io(std::io::Error::other(e)))?
    }
}

/// The write of [`Sqlite::probe_write`].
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
