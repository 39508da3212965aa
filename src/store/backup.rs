//! Online backups of a live SQLite database (`wetclutch backup`).
//!
//! A file copy of a database in WAL mode is not a backup while the service writes: the main
//! file and its log are copied at different moments, and the copy may miss committed
//! transactions or hold half of a checkpoint. `VACUUM INTO` writes a consistent snapshot of
//! the database as one read transaction sees it, while other connections go on writing (it
//! takes no write lock). The snapshot is written beside the target under a temporary name and
//! renamed into place once it has passed `PRAGMA integrity_check`, so the target is either
//! absent or a whole, checked backup.
//!
//! PostgreSQL has its own tools for this (`pg_dump`/`pg_restore`, README "Backups").

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

use serde::Serialize;
use sqlx::sqlite::SqliteConnectOptions;
use sqlx::{ConnectOptions, Connection, Row};

use super::StoreError;

/// What a finished backup holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct BackupSummary {
    /// The backup file.
    pub path: String,
    pub bytes: u64,
    /// Jobs in the snapshot (evaluation parts included), and how many were queued or running
    /// at the moment it was taken: those run again when a server starts on the backup.
    pub jobs: u64,
    pub unfinished_jobs: u64,
    pub designs: u64,
    /// `PRAGMA integrity_check` of the backup: always `ok` (anything else is an error).
    pub integrity: String,
}

/// Why a backup was not made.
#[derive(Debug, thiserror::Error)]
pub enum BackupError {
    #[error("{0}")]
    Refused(String),
    #[error("{context}: {source}")]
    Io {
        context: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Store(#[from] StoreError),
}

impl From<sqlx::Error> for BackupError {
    fn from(e: sqlx::Error) -> Self {
        BackupError::Store(StoreError::Sqlx(e))
    }
}

/// Copies the SQLite database at `url` (`sqlite://path.db`, as `serve --database` takes it)
/// to the new file `to`, consistently, while the service may be writing to it.
pub async fn backup_sqlite(url: &str, to: &Path) -> Result<BackupSummary, BackupError> {
    if url.starts_with("postgres:") || url.starts_with("postgresql:") {
        return Err(BackupError::Refused(
            "wetclutch backup copies SQLite databases; back up PostgreSQL with pg_dump (README, Backups)"
                .into(),
        ));
    }
    if !url.starts_with("sqlite:") {
        return Err(StoreError::UnsupportedUrl(url.to_string()).into());
    }
    let source = SqliteConnectOptions::from_str(url)?
        .create_if_missing(false)
        .busy_timeout(Duration::from_secs(5));
    let source_path = source.get_filename().to_path_buf();
    if !source_path.is_file() {
        return Err(BackupError::Refused(format!(
            "no database at {}",
            source_path.display()
        )));
    }
    if to.exists() {
        return Err(BackupError::Refused(format!(
            "{} exists already; a backup never overwrites a file",
            to.display()
        )));
    }
    let partial = partial_path(to);
    let _ = std::fs::remove_file(&partial);
    let outcome = snapshot(&source, &partial).await;
    let summary = match outcome {
        Ok(()) => check(&partial, to).await,
        Err(e) => Err(e),
    };
    match summary {
        Ok(summary) => {
            std::fs::rename(&partial, to).map_err(|source| BackupError::Io {
                context: format!("renaming {} to {}", partial.display(), to.display()),
                source,
            })?;
            Ok(summary)
        }
        Err(e) => {
            let _ = std::fs::remove_file(&partial);
            Err(e)
        }
    }
}

/// `<to>.partial`: where the snapshot is written before it is checked.
fn partial_path(to: &Path) -> PathBuf {
    let mut name = to.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    to.with_file_name(name)
}

/// `VACUUM INTO` the new file `into`, on a connection of its own to the live database.
async fn snapshot(source: &SqliteConnectOptions, into: &Path) -> Result<(), BackupError> {
    let into = into
        .to_str()
        .ok_or_else(|| BackupError::Refused(format!("{} is not a UTF-8 path", into.display())))?;
    let mut conn = source.connect().await?;
    sqlx::query("VACUUM INTO ?")
        .bind(into)
        .execute(&mut conn)
        .await?;
    conn.close().await?;
    Ok(())
}

/// Opens the snapshot at `path` on its own, checks its integrity and counts what it holds.
async fn check(path: &Path, shown_as: &Path) -> Result<BackupSummary, BackupError> {
    let mut conn = SqliteConnectOptions::new()
        .filename(path)
        .read_only(true)
        .connect()
        .await?;
    let integrity: String = sqlx::query("PRAGMA integrity_check")
        .fetch_one(&mut conn)
        .await?
        .try_get(0)?;
    if integrity != "ok" {
        return Err(BackupError::Refused(format!(
            "the snapshot failed its integrity check: {integrity}"
        )));
    }
    let count = |sql: &'static str| sqlx::query_scalar::<_, i64>(sql);
    let jobs = count("SELECT COUNT(*) FROM jobs")
        .fetch_one(&mut conn)
        .await?;
    let unfinished = count("SELECT COUNT(*) FROM jobs WHERE state IN ('queued', 'running')")
        .fetch_one(&mut conn)
        .await?;
    let designs = count("SELECT COUNT(*) FROM designs")
        .fetch_one(&mut conn)
        .await?;
    conn.close().await?;
    let bytes = std::fs::metadata(path)
        .map_err(|source| BackupError::Io {
            context: format!("reading {}", path.display()),
            source,
        })?
        .len();
    Ok(BackupSummary {
        path: shown_as.display().to_string(),
        bytes,
        jobs: jobs as u64,
        unfinished_jobs: unfinished as u64,
        designs: designs as u64,
        integrity,
    })
}
