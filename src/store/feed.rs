//! One change feed per store for the jobs that event streams follow, instead of one database
//! poll per stream.
//!
//! The feed has its own read-only connection and, every poll interval, asks it for
//! `PRAGMA data_version`, which changes whenever another connection (this process's writer, or
//! a worker process on the same database) has committed. Only then does it read the followed
//! jobs, all in one query, and hand each changed row to the streams following it through a
//! `watch` channel (a stream sees the latest row; intermediate progress may be skipped, the
//! final state never is). With nothing committed, a thousand idle streams cost one tiny query
//! per interval; with no stream left the feed stops and closes its connection.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use sqlx::sqlite::SqliteConnectOptions;
use sqlx::{ConnectOptions, SqliteConnection};
use tokio::sync::watch;

use super::jobs::{JobRow, JOB_COLUMNS};
use super::StoreResult;

/// The followed jobs and the state of the polling task.
#[derive(Debug, Default)]
struct Followed {
    jobs: HashMap<String, watch::Sender<Arc<JobRow>>>,
    /// The polling task runs.
    polling: bool,
    /// A job was added since the last read: read even if nothing was committed.
    added: bool,
}

/// The change feed of one store.
#[derive(Debug)]
pub struct JobFeed {
    followed: Mutex<Followed>,
    options: SqliteConnectOptions,
}

impl JobFeed {
    /// A feed reading the database of `options` (a read-only connection is opened on demand).
    pub fn new(options: SqliteConnectOptions) -> Self {
        Self {
            followed: Mutex::new(Followed::default()),
            options,
        }
    }

    /// Follows the job of `current` (as just read by the caller), polling every `poll`: the
    /// receiver holds the job's latest row, and is closed if the job disappears.
    pub fn follow(
        self: &Arc<Self>,
        current: JobRow,
        poll: Duration,
    ) -> watch::Receiver<Arc<JobRow>> {
        let mut followed = self.followed.lock().unwrap_or_else(|e| e.into_inner());
        let rx = match followed.jobs.get(&current.id) {
            Some(tx) => tx.subscribe(),
            None => {
                let id = current.id.clone();
                let (tx, rx) = watch::channel(Arc::new(current));
                followed.jobs.insert(id, tx);
                rx
            }
        };
        followed.added = true;
        if !followed.polling {
            followed.polling = true;
            tokio::spawn(poll_loop(self.clone(), poll));
        }
        rx
    }

    /// The ids to read, and whether one was added; `None` (and the task ends) when no stream
    /// follows any job any more.
    fn to_read(&self) -> Option<(Vec<String>, bool)> {
        let mut followed = self.followed.lock().unwrap_or_else(|e| e.into_inner());
        followed.jobs.retain(|_, tx| !tx.is_closed());
        if followed.jobs.is_empty() {
            followed.polling = false;
            return None;
        }
        let added = std::mem::take(&mut followed.added);
        Some((followed.jobs.keys().cloned().collect(), added))
    }

    /// Hands the rows read to their followers; jobs in `ids` not read are gone.
    fn publish(&self, ids: &[String], rows: Vec<JobRow>) {
        let mut followed = self.followed.lock().unwrap_or_else(|e| e.into_inner());
        let mut seen = std::collections::HashSet::with_capacity(rows.len());
        for row in rows {
            seen.insert(row.id.clone());
            if let Some(tx) = followed.jobs.get(&row.id) {
                tx.send_if_modified(|latest| {
                    let changed = **latest != row;
                    if changed {
                        *latest = Arc::new(row);
                    }
                    changed
                });
            }
        }
        for id in ids.iter().filter(|id| !seen.contains(*id)) {
            followed.jobs.remove(id);
        }
    }
}

async fn poll_loop(feed: Arc<JobFeed>, poll: Duration) {
    let mut conn: Option<SqliteConnection> = None;
    let mut seen_version = None;
    loop {
        tokio::time::sleep(poll).await;
        let Some((ids, added)) = feed.to_read() else {
            return;
        };
        if conn.is_none() {
            match feed.options.connect().await {
                Ok(c) => conn = Some(c),
                Err(e) => {
                    tracing::warn!(error = %e, "job feed: cannot open its connection");
                    continue;
                }
            }
        }
        let Some(c) = conn.as_mut() else { continue };
        let version: Result<i64, _> = sqlx::query_scalar("PRAGMA data_version")
            .fetch_one(&mut *c)
            .await;
        let version = match version {
            Ok(v) => v,
            Err(e) => {
                tracing::warn!(error = %e, "job feed: data_version failed");
                conn = None;
                continue;
            }
        };
        if !added && seen_version == Some(version) {
            continue;
        }
        match read_jobs(c, &ids).await {
            Ok(rows) => {
                seen_version = Some(version);
                feed.publish(&ids, rows);
            }
            Err(e) => {
                tracing::warn!(error = %e, "job feed: reading the followed jobs failed");
                seen_version = None;
            }
        }
    }
}

async fn read_jobs(conn: &mut SqliteConnection, ids: &[String]) -> StoreResult<Vec<JobRow>> {
    let ids_json = serde_json::to_string(ids).unwrap_or_else(|_| "[]".into());
    let rows = sqlx::query(&format!(
        "SELECT {JOB_COLUMNS} FROM jobs WHERE id IN (SELECT value FROM json_each(?))"
    ))
    .bind(ids_json)
    .fetch_all(conn)
    .await?;
    Ok(rows
        .iter()
        .map(sqlx::FromRow::from_row)
        .collect::<Result<_, _>>()?)
}
