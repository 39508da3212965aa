//! The client the crate checks readiness and runs statements with: sqlx's PostgreSQL
//! connection, one per call, with trust authentication and no TLS. The crate's API is
//! synchronous, and its callers are synchronous tests, async tests inside a runtime, and the
//! server's own start-up; so each call runs on a thread of its own with a small current-thread
//! tokio runtime (a runtime cannot be started on a thread that runs one already).
//!
//! Statements go by the simple query protocol (`sqlx::raw_sql`), so that one call may hold
//! several statements; every value comes back as text (or `None` for NULL). sqlx starts each
//! session with `DateStyle=ISO, MDY`, `client_encoding=UTF8` and `TimeZone=UTC`, so
//! timestamps come back in UTC.

use std::time::Duration;

use sqlx::postgres::{PgConnectOptions, PgConnection, PgRow, PgSslMode};
use sqlx::{ConnectOptions, Connection, Row as _, ValueRef};

use crate::error::{failed, PgError};

/// How long connecting, and then running the statements, may take.
const TIMEOUT: Duration = Duration::from_secs(60);

/// A row of a result, each column as text.
pub type Row = Vec<Option<String>>;

/// Connects to `database` on `127.0.0.1:port` as `user` (trust authentication), runs `sql`
/// with the simple query protocol and returns the rows its statements gave.
pub fn simple_query(port: u16, user: &str, database: &str, sql: &str) -> Result<Vec<Row>, PgError> {
    std::thread::scope(|scope| {
        let call = scope.spawn(|| {
            tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .map_err(|e| failed("starting the client's runtime", e))?
                .block_on(query(port, user, database, sql))
        });
        call.join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}

async fn query(port: u16, user: &str, database: &str, sql: &str) -> Result<Vec<Row>, PgError> {
    let connecting = format!("connecting to 127.0.0.1:{port}");
    let options = PgConnectOptions::new_without_pgpass()
        .host("127.0.0.1")
        .port(port)
        .username(user)
        .database(database)
        .ssl_mode(PgSslMode::Disable)
        // The server's own default, as a client that sends no such parameter gets.
        .extra_float_digits(None)
        .disable_statement_logging();
    let mut connection = tokio::time::timeout(TIMEOUT, PgConnection::connect_with(&options))
        .await
        .map_err(|_| failed(&connecting, format!("no answer within {TIMEOUT:?}")))?
        .map_err(|e| from_sqlx(&connecting, e))?;
    let rows =
        match tokio::time::timeout(TIMEOUT, sqlx::raw_sql(sql).fetch_all(&mut connection)).await {
            Ok(Ok(rows)) => rows.iter().map(text_row).collect(),
            Ok(Err(e)) => Err(from_sqlx("reading from the server", e)),
            Err(_) => Err(failed(
                "reading from the server",
                format!("no answer within {TIMEOUT:?}"),
            )),
        };
    // Terminate; the server closes the connection, whatever happened to the statements.
    let _ = connection.close().await;
    rows
}

/// A statement the server refused, with its SQLSTATE code and message; else a failure to
/// reach the server while `doing` something.
fn from_sqlx(doing: &str, e: sqlx::Error) -> PgError {
    match e {
        sqlx::Error::Database(e) => PgError::Server {
            code: e.code().map(|c| c.into_owned()).unwrap_or_default(),
            message: e.message().to_string(),
        },
        other => failed(doing, other),
    }
}

/// Every column of `row` as the text the server sent.
fn text_row(row: &PgRow) -> Result<Row, PgError> {
    (0..row.len())
        .map(|i| {
            let value = row
                .try_get_raw(i)
                .map_err(|e| failed("reading a column", e))?;
            if value.is_null() {
                return Ok(None);
            }
            let text = value
                .as_str()
                .map_err(|e| failed("reading a column as text", e))?;
            Ok(Some(text.to_string()))
        })
        .collect()
}
