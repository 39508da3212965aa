//! Statements written once for both backends: the writes whose SQL is the same on SQLite and
//! PostgreSQL once placeholders are numbered (`$1`, `$2`, …, which both accept) and the
//! current time is the backend's own expression (`{now}` in the text). The result writers and
//! the fan-out's writes are such statements; where the dialects differ (the queue's claims and
//! reaper, JSON functions, `RETURNING` on SQLite, sqlx #2099), each backend keeps its own.

use std::future::Future;

use sqlx::{PgConnection, SqliteConnection};

use super::StoreResult;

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

/// A connection (or transaction) of either backend that runs shared statements.
pub(crate) trait Statements: Send {
    /// The backend's SQL expression of the current time as RFC 3339 text with milliseconds.
    const NOW: &'static str;

    /// Runs `sql` with `binds` and returns the rows it affected.
    fn run(
        &mut self,
        sql: &str,
        binds: &[Bind<'_>],
    ) -> impl Future<Output = StoreResult<u64>> + Send;
}

/// Runs a shared statement, its `{now}` replaced by the backend's.
pub(crate) async fn run<C: Statements>(
    conn: &mut C,
    sql: &str,
    binds: &[Bind<'_>],
) -> StoreResult<u64> {
    conn.run(&sql.replace("{now}", C::NOW), binds).await
}

macro_rules! statements_for {
    ($conn:ty, $now:expr) => {
        impl Statements for $conn {
            const NOW: &'static str = $now;

            async fn run(&mut self, sql: &str, binds: &[Bind<'_>]) -> StoreResult<u64> {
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
        }
    };
}

statements_for!(SqliteConnection, super::NOW);
statements_for!(PgConnection, "wetclutch_now()");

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

#[cfg(test)]
mod tests {
    use super::values_list;

    #[test]
    fn a_values_list_numbers_every_placeholder_once_in_order() {
        assert_eq!(values_list(1, 2, 3), "($1, $2, $3), ($4, $5, $6)");
        assert_eq!(values_list(4, 1, 2), "($4, $5)");
    }
}
