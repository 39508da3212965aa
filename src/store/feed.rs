//! One change feed per store for the jobs that event streams follow, instead of one database
//! poll per stream.
//!
//! Every poll interval the feed asks whether anything was committed since it last read, and
//! only then reads the followed jobs, all in one query, and hands each changed row to the
//! streams following it through a `watch` channel (a stream sees the latest row; intermediate
//! progress may be skipped, the final state never is). With nothing committed, a thousand idle
//! streams cost one tiny check per interval; with no stream left the feed stops and closes its
//! connection.
//!
//! How it knows that something was committed depends on the backend. On SQLite it has its own
//! read-only connection and asks it for `PRAGMA data_version`, which changes whenever another
//! connection (this process's writer, or a worker process on the same file) has committed. On
//! PostgreSQL it listens on `wetclutch_job_changed`, which the `jobs` table's trigger notifies
//! with the job's id on every committed change by any node; it then reads only when a followed
//! job was notified, and every [`SAFETY_POLL`] in case a notification was lost with a dropped
//! listener connection.

use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use sqlx::postgres::{PgListener, PgPool};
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

/// Longest the PostgreSQL feed goes without reading the followed jobs, notified or not.
pub const SAFETY_POLL: Duration = Duration::from_secs(5);

/// Where the feed reads from.
#[derive(Debug, Clone)]
pub enum FeedSource {
    /// The options of the read-only connection it opens on demand.
    Sqlite(Box<SqliteConnectOptions>),
    /// The store's pool, and the pool of its listening connection.
    Postgres(PgPool, PgPool),
}

/// The change feed of one store.
#[derive(Debug)]
pub struct JobFeed {
    followed: Mutex<Followed>,
    source: FeedSource,
}

impl JobFeed {
    pub fn new(source: FeedSource) -> Self {
        Self {
            followed: Mutex::new(Followed::default()),
            source,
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
            match &self.source {
                FeedSource::Sqlite(options) => {
                    tokio::spawn(sqlite_loop(self.clone(), (**options).clone(), poll));
                }
                FeedSource::Postgres(pool, listen) => {
                    tokio::spawn(postgres_loop(
                        self.clone(),
                        pool.clone(),
                        listen.clone(),
                        poll,
                    ));
                }
            }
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
        let mut seen = HashSet::with_capacity(rows.len());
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

async fn sqlite_loop(feed: Arc<JobFeed>, options: SqliteConnectOptions, poll: Duration) {
    let mut conn: Option<SqliteConnection> = None;
    let mut seen_version = None;
    loop {
        tokio::time::sleep(poll).await;
        let Some((ids, added)) = feed.to_read() else {
            return;
        };
        if conn.is_none() {
            match options.connect().await {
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
        match read_sqlite_jobs(c, &ids).await {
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

async fn read_sqlite_jobs(conn: &mut SqliteConnection, ids: &[String]) -> StoreResult<Vec<JobRow>> {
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

/// The PostgreSQL feed: the ids notified since the last read decide whether to read, with the
/// listener run beside it so notifications are collected while the loop sleeps.
async fn postgres_loop(feed: Arc<JobFeed>, pool: PgPool, listen: PgPool, poll: Duration) {
    let notified: Arc<Mutex<Notified>> = Arc::default();
    let listener = tokio::spawn(listen_for_changes(listen, notified.clone()));
    let mut last_read: Option<Instant> = None;
    loop {
        tokio::time::sleep(poll).await;
        let Some((ids, added)) = feed.to_read() else {
            listener.abort();
            return;
        };
        let changed = {
            let mut n = notified.lock().unwrap_or_else(|e| e.into_inner());
            let lost = std::mem::take(&mut n.lost);
            let hit = ids.iter().any(|id| n.ids.contains(id));
            n.ids.clear();
            lost || hit
        };
        let due = last_read.is_none_or(|t| t.elapsed() >= SAFETY_POLL);
        if !(added || changed || due) {
            continue;
        }
        match super::postgres::read_jobs(&pool, &ids).await {
            Ok(rows) => {
                last_read = Some(Instant::now());
                feed.publish(&ids, rows);
            }
            Err(e) => tracing::warn!(error = %e, "job feed: reading the followed jobs failed"),
        }
    }
}

/// Ids notified on `wetclutch_job_changed` since the feed last looked.
#[derive(Debug, Default)]
struct Notified {
    ids: HashSet<String>,
    /// The listening connection dropped: notifications may have been missed.
    lost: bool,
}

async fn listen_for_changes(pool: PgPool, notified: Arc<Mutex<Notified>>) {
    while !pool.is_closed() {
        let mut listener = match PgListener::connect_with(&pool).await {
            Ok(l) => l,
            Err(e) => {
                tracing::warn!(error = %e, "job feed: cannot open its listening connection");
                tokio::time::sleep(SAFETY_POLL).await;
                continue;
            }
        };
        if let Err(e) = listener.listen(super::postgres::JOB_CHANGED).await {
            tracing::warn!(error = %e, "job feed: LISTEN failed");
            tokio::time::sleep(SAFETY_POLL).await;
            continue;
        }
        loop {
            // `try_recv` gives `None` when the connection dropped (it reconnects on the next
            // call); whatever was notified meanwhile is lost, so the next read is forced.
            match listener.try_recv().await {
                Ok(Some(n)) => {
                    let mut set = notified.lock().unwrap_or_else(|e| e.into_inner());
                    set.ids.insert(n.payload().to_string());
                }
                Ok(None) => {
                    notified.lock().unwrap_or_else(|e| e.into_inner()).lost = true;
                }
                Err(e) => {
                    tracing::warn!(error = %e, "job feed: the listening connection failed");
                    notified.lock().unwrap_or_else(|e| e.into_inner()).lost = true;
                    break;
                }
            }
        }
    }
}
