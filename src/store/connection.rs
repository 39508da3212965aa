//! The connections the shared statements run on, for either backend: a pooled reader
//! ([`Pooled`]), the writer of one write ([`WriteConn`]) and a transaction on either
//! ([`AnyTx`]). Each is one enum over the two backends' sqlx types, implementing the traits of
//! [`super::statements`], so the statements of `store/` are written once; the few steps that
//! differ by dialect are dispatched here to `sqlite/` or `postgres/`, as are the deletions,
//! whose whole order of statements differs.

use std::sync::Arc;

use sqlx::pool::PoolConnection;
use sqlx::{Connection, Postgres, Sqlite, Transaction as SqlxTransaction};

use super::deletion::{DesignDeletion, JobDeletion};
use super::error::StoreResult;
use super::statements::{Bind, Dialect, Record, Statements, Transaction, Transactional};
use super::writes::{WriteHealth, WriteOutcome};
use super::{postgres, sqlite};

/// A pooled connection of either backend.
#[derive(Debug)]
pub(crate) enum Pooled {
    Sqlite(PoolConnection<Sqlite>),
    Postgres(PoolConnection<Postgres>),
}

/// [`Statements`] for an enum over the two backends' connections: each call runs on the
/// connection its variant holds.
macro_rules! statements_by_variant {
    ($enum:ident $(<$lt:lifetime>)?) => {
        impl Statements for $enum$(<$lt>)? {
            fn dialect(&self) -> Dialect {
                match self {
                    $enum::Sqlite(_) => Dialect::Sqlite,
                    $enum::Postgres(_) => Dialect::Postgres,
                }
            }

            async fn execute_expanded(&mut self, sql: &str, binds: &[Bind<'_>]) -> StoreResult<u64> {
                match self {
                    $enum::Sqlite(c) => c.execute_expanded(sql, binds).await,
                    $enum::Postgres(c) => c.execute_expanded(sql, binds).await,
                }
            }

            async fn fetch_expanded<T: Record>(
                &mut self,
                sql: &str,
                binds: &[Bind<'_>],
            ) -> StoreResult<Vec<T>> {
                match self {
                    $enum::Sqlite(c) => c.fetch_expanded(sql, binds).await,
                    $enum::Postgres(c) => c.fetch_expanded(sql, binds).await,
                }
            }
        }
    };
}

statements_by_variant!(Pooled);
statements_by_variant!(AnyTx<'_>);

impl Transactional for Pooled {
    type Tx<'c> = AnyTx<'c>;

    async fn begin(&mut self) -> StoreResult<AnyTx<'_>> {
        Ok(match self {
            Pooled::Sqlite(c) => AnyTx::Sqlite(c.begin().await?),
            Pooled::Postgres(c) => AnyTx::Postgres(c.begin().await?),
        })
    }

    /// On SQLite any transaction in WAL mode sees one snapshot (from its first read); on
    /// PostgreSQL it must be asked for.
    async fn snapshot(&mut self) -> StoreResult<AnyTx<'_>> {
        let mut tx = self.begin().await?;
        if let AnyTx::Postgres(t) = &mut tx {
            sqlx::query("SET TRANSACTION ISOLATION LEVEL REPEATABLE READ, READ ONLY")
                .execute(&mut **t)
                .await?;
        }
        Ok(tx)
    }
}

/// The connection of one write of the service (see [`super::writes`]): run the write on it,
/// then hand its outcome to [`WriteConn::settle`].
#[derive(Debug)]
pub(crate) struct WriteConn {
    conn: Pooled,
    health: Arc<WriteHealth>,
}

impl WriteConn {
    pub(crate) fn new(conn: Pooled, health: Arc<WriteHealth>) -> Self {
        Self { conn, health }
    }

    /// Returns the write's outcome, noting it in the store's write health; after a failure
    /// the connection is closed rather than returned to the pool (a SQLite connection whose
    /// COMMIT failed is not safe to reuse; see [`super::writes`]).
    pub(crate) fn settle<T: WriteOutcome>(self, outcome: StoreResult<T>) -> StoreResult<T> {
        self.health.note(&outcome);
        if outcome.is_err() {
            match self.conn {
                Pooled::Sqlite(mut c) => c.close_on_drop(),
                Pooled::Postgres(mut c) => c.close_on_drop(),
            }
        }
        outcome
    }

    /// Deletes a finished job with its results, unless a stored design was saved from it
    /// (the rules of [`super::deletion`], in each dialect's order of statements).
    pub(crate) async fn delete_job(&mut self, id: &str) -> StoreResult<JobDeletion> {
        match &mut self.conn {
            Pooled::Sqlite(c) => sqlite::deletion::delete_job(c, id).await,
            Pooled::Postgres(c) => postgres::deletion::delete_job(c, id).await,
        }
    }

    /// Deletes a stored design no job names (the rules of [`super::deletion`]).
    pub(crate) async fn delete_design(&mut self, id: &str) -> StoreResult<DesignDeletion> {
        match &mut self.conn {
            Pooled::Sqlite(c) => sqlite::deletion::delete_design(c, id).await,
            Pooled::Postgres(c) => postgres::deletion::delete_design(c, id).await,
        }
    }
}

impl Statements for WriteConn {
    fn dialect(&self) -> Dialect {
        self.conn.dialect()
    }

    async fn execute_expanded(&mut self, sql: &str, binds: &[Bind<'_>]) -> StoreResult<u64> {
        self.conn.execute_expanded(sql, binds).await
    }

    async fn fetch_expanded<T: Record>(
        &mut self,
        sql: &str,
        binds: &[Bind<'_>],
    ) -> StoreResult<Vec<T>> {
        self.conn.fetch_expanded(sql, binds).await
    }
}

impl Transactional for WriteConn {
    type Tx<'c> = AnyTx<'c>;

    async fn begin(&mut self) -> StoreResult<AnyTx<'_>> {
        self.conn.begin().await
    }

    async fn snapshot(&mut self) -> StoreResult<AnyTx<'_>> {
        self.conn.snapshot().await
    }
}

/// A transaction of either backend; dropped without [`Transaction::commit`], it rolls back.
#[derive(Debug)]
pub(crate) enum AnyTx<'c> {
    Sqlite(SqlxTransaction<'c, Sqlite>),
    Postgres(SqlxTransaction<'c, Postgres>),
}

impl Transaction for AnyTx<'_> {
    async fn commit(self) -> StoreResult<()> {
        match self {
            AnyTx::Sqlite(t) => t.commit().await?,
            AnyTx::Postgres(t) => t.commit().await?,
        }
        Ok(())
    }

    async fn rollback(self) -> StoreResult<()> {
        match self {
            AnyTx::Sqlite(t) => t.rollback().await?,
            AnyTx::Postgres(t) => t.rollback().await?,
        }
        Ok(())
    }

    /// SQLite has no row locks: its single writer already serialises every write.
    async fn lock_parts_of(&mut self, id: &str) -> StoreResult<()> {
        match self {
            AnyTx::Sqlite(_) => Ok(()),
            AnyTx::Postgres(t) => postgres::locks::lock_parts_of(t, id).await,
        }
    }

    /// On PostgreSQL an advisory lock that one node at a time holds; on SQLite always (one
    /// writer at a time, and a pass is one transaction).
    async fn lead(&mut self, key: i64) -> StoreResult<bool> {
        match self {
            AnyTx::Sqlite(_) => Ok(true),
            AnyTx::Postgres(t) => postgres::locks::lead(t, key).await,
        }
    }

    /// On PostgreSQL, skip the rows another transaction holds, so concurrent nodes never wait
    /// for one another; SQLite has one writer and no row locks.
    fn skip_locked(&self) -> &'static str {
        match self {
            AnyTx::Sqlite(_) => "",
            AnyTx::Postgres(_) => " FOR UPDATE SKIP LOCKED",
        }
    }
}
