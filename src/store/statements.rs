//! Statements written once for both backends. SQL whose text is the same on SQLite and
//! PostgreSQL once placeholders are numbered (`$1`, `$2`, …, which both accept, by number) and
//! a few expressions are the dialect's own (the `{now}`, `{now_ms}` and `{json}` tokens, and
//! [`Dialect`]'s JSON functions) is written once, in the module of its table, and runs on any
//! connection that implements [`Statements`] (a transaction: [`Transaction`], whose few
//! dialect steps, such as `FOR UPDATE SKIP LOCKED` or the maintenance lock, `connection.rs`
//! implements). What cannot be written so, the deletions' order of statements, lives in
//! `sqlite/` and `postgres/`, with the reason beside it.

use std::future::Future;

use serde::de::DeserializeOwned;
use sqlx::postgres::PgRow;
use sqlx::sqlite::SqliteRow;
use sqlx::{FromRow, PgConnection, SqliteConnection};

use super::error::{StoreError, StoreResult};

/// The predicate of a job users see: not an evaluation part of a fanned-out optimisation
/// (parts are internal; see [`super::fan_out`]).
pub(crate) const TOP_LEVEL: &str = "parent_id IS NULL";

/// The SQL dialect of a connection, and its spelling of the few expressions the dialects
/// write differently.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Dialect {
    Sqlite,
    Postgres,
}

impl Dialect {
    /// The current time as RFC 3339 UTC text with milliseconds (`{now}`); PostgreSQL's is the
    /// migration's `wetclutch_now()`.
    fn now(self) -> &'static str {
        match self {
            Dialect::Sqlite => "strftime('%Y-%m-%dT%H:%M:%fZ','now')",
            Dialect::Postgres => "wetclutch_now()",
        }
    }

    /// The lease clock, Unix milliseconds as an integer (`{now_ms}`): the database's clock,
    /// so nodes whose clocks disagree still agree on leases.
    fn now_ms(self) -> &'static str {
        match self {
            Dialect::Sqlite => "CAST((julianday('now') - 2440587.5) * 86400000 AS INTEGER)",
            Dialect::Postgres => "wetclutch_now_ms()",
        }
    }

    /// What follows a text placeholder bound to a JSON column (`{json}`): PostgreSQL's columns
    /// are `json` and take no text without a cast; SQLite's are text.
    fn json_cast(self) -> &'static str {
        match self {
            Dialect::Sqlite => "",
            Dialect::Postgres => "::json",
        }
    }

    /// The `message` of the JSON error document in the text expression `error`.
    pub(crate) fn json_message_of(self, error: &str) -> String {
        match self {
            Dialect::Sqlite => format!("json_extract({error}, '$.message')"),
            Dialect::Postgres => format!("(({error})::json ->> 'message')"),
        }
    }

    /// A JSON error document (text) whose `message` is the text expression `message`.
    pub(crate) fn json_error(self, message: &str) -> String {
        match self {
            Dialect::Sqlite => format!("json_object('message', {message})"),
            Dialect::Postgres => format!("json_build_object('message', {message})::text"),
        }
    }

    /// `sql` with the dialect's expressions in place of the tokens.
    pub(crate) fn expand(self, sql: &str) -> String {
        sql.replace("{now_ms}", self.now_ms())
            .replace("{now}", self.now())
            .replace("{json}", self.json_cast())
    }
}

/// A value bound to a placeholder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Bind<'a> {
    Int(Option<i64>),
    Real(Option<f64>),
    Text(Option<&'a str>),
}

impl From<i64> for Bind<'_> {
    fn from(v: i64) -> Self {
        Bind::Int(Some(v))
    }
}

impl From<Option<i64>> for Bind<'_> {
    fn from(v: Option<i64>) -> Self {
        Bind::Int(v)
    }
}

impl From<f64> for Bind<'_> {
    fn from(v: f64) -> Self {
        Bind::Real(Some(v))
    }
}

impl From<Option<f64>> for Bind<'_> {
    fn from(v: Option<f64>) -> Self {
        Bind::Real(v)
    }
}

impl<'a> From<&'a str> for Bind<'a> {
    fn from(v: &'a str) -> Self {
        Bind::Text(Some(v))
    }
}

impl<'a> From<Option<&'a str>> for Bind<'a> {
    fn from(v: Option<&'a str>) -> Self {
        Bind::Text(v)
    }
}

impl<'a> From<&'a String> for Bind<'a> {
    fn from(v: &'a String) -> Self {
        Bind::Text(Some(v))
    }
}

/// `[a, b, …]` as a slice of [`Bind`]s.
macro_rules! binds {
    ($($v:expr),* $(,)?) => {
        &[$($crate::store::statements::Bind::from($v)),*]
    };
}
pub(crate) use binds;

/// A type read from a row of either backend (anything that derives `FromRow`, and tuples).
pub(crate) trait Record:
    for<'r> FromRow<'r, SqliteRow> + for<'r> FromRow<'r, PgRow> + Send + Unpin
{
}

impl<T> Record for T where
    T: for<'r> FromRow<'r, SqliteRow> + for<'r> FromRow<'r, PgRow> + Send + Unpin
{
}

/// A connection (or transaction) of either backend that runs shared statements. Use the free
/// functions [`run`], [`fetch_all`], [`fetch_at_most_one`] and [`fetch_exactly_one`], which
/// expand the dialect's tokens first.
pub(crate) trait Statements: Send {
    /// The connection's dialect.
    fn dialect(&self) -> Dialect;

    /// Runs `sql` (tokens already expanded) with `binds`; the rows it affected.
    fn execute_expanded(
        &mut self,
        sql: &str,
        binds: &[Bind<'_>],
    ) -> impl Future<Output = StoreResult<u64>> + Send;

    /// Runs `sql` (tokens already expanded) with `binds` and reads every row it returns to the
    /// statement's end, so a writing statement's late error is never dropped
    /// ([`super::writes`]' rule).
    fn fetch_expanded<T: Record>(
        &mut self,
        sql: &str,
        binds: &[Bind<'_>],
    ) -> impl Future<Output = StoreResult<Vec<T>>> + Send;
}

/// A connection on which shared statements open transactions (the writer of one write, or a
/// reader).
pub(crate) trait Transactional: Statements {
    type Tx<'c>: Transaction
    where
        Self: 'c;

    /// A transaction; dropped without [`Transaction::commit`], it rolls back.
    fn begin(&mut self) -> impl Future<Output = StoreResult<Self::Tx<'_>>> + Send;

    /// A read-only transaction that sees one snapshot of the database.
    fn snapshot(&mut self) -> impl Future<Output = StoreResult<Self::Tx<'_>>> + Send;
}

/// A transaction of either backend, with the few steps of a shared write that each dialect
/// takes its own way (implemented in `connection.rs` by the dialects' modules).
pub(crate) trait Transaction: Statements + Sized {
    /// Commits, and reports the commit's error (where a full disk shows up).
    fn commit(self) -> impl Future<Output = StoreResult<()>> + Send;

    fn rollback(self) -> impl Future<Output = StoreResult<()>> + Send;

    /// Commits if `keep`, else rolls back.
    fn commit_if(self, keep: bool) -> impl Future<Output = StoreResult<()>> + Send {
        async move {
            if keep {
                self.commit().await
            } else {
                self.rollback().await
            }
        }
    }

    /// Locks the unfinished evaluation parts of optimisation `id` before the optimisation's
    /// own row is written, the order a part's verdict locks them in.
    fn lock_parts_of(&mut self, id: &str) -> impl Future<Output = StoreResult<()>> + Send;

    /// Takes the maintenance pass `key` for this transaction; false: another node runs it.
    fn lead(&mut self, key: i64) -> impl Future<Output = StoreResult<bool>> + Send;

    /// What ends the choice of rows a claim or the rescuer takes (after its `LIMIT`).
    fn skip_locked(&self) -> &'static str;
}

/// Runs a shared statement; the rows it affected.
pub(crate) async fn run<C: Statements>(
    conn: &mut C,
    sql: &str,
    binds: &[Bind<'_>],
) -> StoreResult<u64> {
    let sql = conn.dialect().expand(sql);
    conn.execute_expanded(&sql, binds).await
}

/// Every row of a shared statement (a read, or a write's `RETURNING`).
pub(crate) async fn fetch_all<T: Record, C: Statements>(
    conn: &mut C,
    sql: &str,
    binds: &[Bind<'_>],
) -> StoreResult<Vec<T>> {
    let sql = conn.dialect().expand(sql);
    conn.fetch_expanded(&sql, binds).await
}

/// The row of a shared statement that returns at most one (corrupt data if more). Unlike
/// sqlx's `fetch_optional`, which resets a statement after its first row and so drops the error
/// of an autocommit's commit (sqlx #2099), this reads the statement to its end
/// ([`fetch_all`]): a write's `RETURNING` row is only ever seen once its commit succeeded.
pub(crate) async fn fetch_at_most_one<T: Record, C: Statements>(
    conn: &mut C,
    sql: &str,
    binds: &[Bind<'_>],
) -> StoreResult<Option<T>> {
    let mut rows = fetch_all(conn, sql, binds).await?;
    if rows.len() > 1 {
        return Err(StoreError::Corrupt(format!(
            "a single-row statement returned {} rows",
            rows.len()
        )));
    }
    Ok(rows.pop())
}

/// The one row of a shared statement that always returns one, read to the statement's end as
/// [`fetch_at_most_one`] is.
pub(crate) async fn fetch_exactly_one<T: Record, C: Statements>(
    conn: &mut C,
    sql: &str,
    binds: &[Bind<'_>],
) -> StoreResult<T> {
    fetch_at_most_one(conn, sql, binds)
        .await?
        .ok_or_else(|| StoreError::Corrupt("a statement returned no row".into()))
}

macro_rules! statements_for {
    ($conn:ty, $dialect:expr) => {
        impl Statements for $conn {
            fn dialect(&self) -> Dialect {
                $dialect
            }

            async fn execute_expanded(
                &mut self,
                sql: &str,
                binds: &[Bind<'_>],
            ) -> StoreResult<u64> {
                let mut query = sqlx::query(sql);
                for b in binds {
                    query = match *b {
                        Bind::Int(v) => query.bind(v),
                        Bind::Real(v) => query.bind(v),
                        Bind::Text(v) => query.bind(v),
                    };
                }
                Ok(query.execute(&mut *self).await?.rows_affected())
            }

            async fn fetch_expanded<T: Record>(
                &mut self,
                sql: &str,
                binds: &[Bind<'_>],
            ) -> StoreResult<Vec<T>> {
                let mut query = sqlx::query_as::<_, T>(sql);
                for b in binds {
                    query = match *b {
                        Bind::Int(v) => query.bind(v),
                        Bind::Real(v) => query.bind(v),
                        Bind::Text(v) => query.bind(v),
                    };
                }
                Ok(query.fetch_all(&mut *self).await?)
            }
        }
    };
}

statements_for!(SqliteConnection, Dialect::Sqlite);
statements_for!(PgConnection, Dialect::Postgres);

/// `($k, …, $k+width-1), …` for `rows` rows from placeholder `$first`: a multi-row VALUES list.
pub(crate) fn values_list(first: usize, rows: usize, width: usize) -> String {
    (0..rows)
        .map(|r| {
            let cols: Vec<String> = (0..width)
                .map(|c| format!("${}", first + r * width + c))
                .collect();
            format!("({})", cols.join(", "))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The JSON `result` column of `table`'s row for `job_id` (a kind that stores its result as
/// one document), read as `T`; `None` if the job has none (yet). An unreadable document is
/// corrupt data, named by `what` and the job.
pub(super) async fn stored_json_result<T: DeserializeOwned>(
    conn: &mut impl Transactional,
    table: &'static str,
    what: &str,
    job_id: &str,
) -> StoreResult<Option<T>> {
    let row: Option<(String,)> = fetch_at_most_one(
        conn,
        &format!("SELECT result FROM {table} WHERE job_id = $1"),
        binds![job_id],
    )
    .await?;
    row.map(|(text,)| {
        serde_json::from_str(&text)
            .map_err(|e| StoreError::Corrupt(format!("{what} {job_id} result: {e}")))
    })
    .transpose()
}

#[cfg(test)]
mod tests {
    use super::{values_list, Dialect};

    #[test]
    fn a_values_list_numbers_every_placeholder_once_in_order() {
        assert_eq!(values_list(1, 2, 3), "($1, $2, $3), ($4, $5, $6)");
        assert_eq!(values_list(4, 1, 2), "($4, $5)");
    }

    #[test]
    fn the_lease_clock_token_is_not_taken_for_the_time_token() {
        let sql = "SELECT {now_ms}, {now}, $1{json}";
        assert_eq!(
            Dialect::Postgres.expand(sql),
            "SELECT wetclutch_now_ms(), wetclutch_now(), $1::json"
        );
        assert!(!Dialect::Sqlite.expand(sql).contains('{'));
    }
}
