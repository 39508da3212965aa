//! The PostgreSQL backend (several API and worker nodes on one database): its connections, and
//! the few statements that are PostgreSQL's own (each module says why; `sqlite/` has the same
//! modules for SQLite's); every other statement is shared with SQLite and lives in the module
//! of its table ([`super::jobs`], [`super::queue`], …). What differs, and why:
//! - Claims and the rescuer choose rows with `FOR UPDATE SKIP LOCKED`, so concurrent nodes
//!   never wait for one another's row and never take the same job.
//! - Idle workers and event streams are woken by `LISTEN/NOTIFY` (the `jobs` trigger of the
//!   migration), not by polling; their slow polls remain as a safety net.
//! - The rescuer and the cleaner run on one node at a time: each pass holds a transaction-level
//!   advisory lock ([`locks::lead`]), and a node that does not get it skips the pass.
//! - Deletions and cancellations lock rows in a fixed order (parts before their optimisation).
//! - One pool serves reads and writes; its size and the statement timeout are flags.
//!
//! The rule of [`super::writes`] holds here too: a writing statement that returns rows is read
//! to its end, since a row can arrive before the error of the statement's end, and every
//! transaction's `COMMIT` is awaited and checked; a failed transaction is rolled back on drop.

pub(crate) mod deletion;
pub(crate) mod locks;
mod maintenance;

use std::str::FromStr;
use std::sync::Arc;
use std::time::Duration;

use sqlx::postgres::{PgConnectOptions, PgConnection, PgListener, PgPool, PgPoolOptions};
use sqlx::Connection;
use tokio::sync::Notify;

use super::error::StoreResult;
use super::jobs::{JobRow, JOB_COLUMNS};
use super::writes::WriteHealth;

/// The channel the `jobs` trigger notifies with a job's id on every committed change.
pub(super) const JOB_CHANGED: &str = "wetclutch_job_changed";
/// The channel the `jobs` trigger notifies with a job's kind when it becomes claimable.
const JOB_QUEUED: &str = "wetclutch_job_queued";

/// Handle to a PostgreSQL database.
#[derive(Clone, Debug)]
pub(crate) struct Postgres {
    pool: PgPool,
    /// The listening connections (`LISTEN` holds its connection for as long as it listens):
    /// one for idle workers, one for the change feed, outside the pool of `--db-pool-size`.
    listen: PgPool,
    pub(super) writes: Arc<WriteHealth>,
}

impl Postgres {
    /// Connects to `url` and runs the migrations of `migrations/postgres/` (sqlx takes an
    /// advisory lock around them, so nodes starting together migrate once).
    pub(super) async fn open(
        url: &str,
        pool_size: u32,
        statement_timeout: Duration,
    ) -> StoreResult<Postgres> {
        let timeout_ms = statement_timeout.as_millis().max(1).to_string();
        let connect = PgConnectOptions::from_str(url)?
            .application_name("wetclutch")
            .options([("statement_timeout", timeout_ms.as_str())]);
        {
            // Migrations run on a connection of their own, without the statement timeout (a
            // future migration may take longer than a request may).
            let mut migrating =
                PgConnection::connect_with(&connect.clone().options([("statement_timeout", "0")]))
                    .await?;
            maintenance::check_not_newer(&mut migrating).await?;
            sqlx::migrate!("./migrations/postgres")
                .run(&mut migrating)
                .await?;
            migrating.close().await?;
        }
        let pool = PgPoolOptions::new()
            .max_connections(pool_size.max(2))
            .acquire_timeout(Duration::from_secs(10))
            .connect_with(connect.clone())
            .await?;
        let listen = PgPoolOptions::new()
            .max_connections(2)
            .min_connections(0)
            .connect_lazy_with(connect);
        Ok(Postgres {
            pool,
            listen,
            // The server's disk is not this node's to inspect: a refusal stands until a write
            // or the probe succeeds.
            writes: Arc::new(WriteHealth::new(None)),
        })
    }

    pub(super) fn pool(&self) -> &PgPool {
        &self.pool
    }

    /// The pool the change feed takes its listening connection from.
    pub(super) fn listen_pool(&self) -> &PgPool {
        &self.listen
    }

    /// Commits a transaction that is given a transaction id, so its commit writes a record
    /// to the server's write-ahead log like any real write, without changing any table.
    pub(super) async fn probe_write(&self) -> StoreResult<()> {
        let mut tx = self.pool.begin().await?;
        sqlx::query("SELECT pg_current_xact_id()")
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(())
    }

    pub(super) async fn close(&self) {
        self.listen.close().await;
        self.pool.close().await;
    }

    /// Listens on [`JOB_QUEUED`] until the store is closed and wakes `idle` at each
    /// notification, reconnecting after a lost connection (waking then too, since
    /// notifications may have been missed meanwhile).
    pub(super) fn wake_on_queued(&self, idle: Arc<Notify>) {
        let pool = self.listen.clone();
        tokio::spawn(async move {
            while !pool.is_closed() {
                let listening = async {
                    let mut listener = PgListener::connect_with(&pool).await?;
                    listener.listen(JOB_QUEUED).await?;
                    loop {
                        listener.try_recv().await?;
                        idle.notify_waiters();
                    }
                };
                let outcome: Result<(), sqlx::Error> = listening.await;
                match outcome {
                    Err(_) if pool.is_closed() => return,
                    Err(e) => {
                        tracing::warn!(error = %e, "listening for queued jobs failed; retrying")
                    }
                    Ok(()) => {}
                }
                idle.notify_waiters();
                tokio::time::sleep(Duration::from_secs(1)).await;
            }
        });
    }
}

/// The followed jobs of the change feed, in one query.
pub(super) async fn read_jobs(pool: &PgPool, ids: &[String]) -> StoreResult<Vec<JobRow>> {
    let rows = sqlx::query(&format!(
        "SELECT {JOB_COLUMNS} FROM jobs WHERE id = ANY($1)"
    ))
    .bind(ids)
    .fetch_all(pool)
    .await?;
    Ok(rows
        .iter()
        .map(sqlx::FromRow::from_row)
        .collect::<Result<_, _>>()?)
}
