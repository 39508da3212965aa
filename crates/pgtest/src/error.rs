//! The one error type of the crate.

use std::fmt;

/// Why there is no server, or why a statement failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PgError {
    /// This machine has no PostgreSQL server binaries, and `CI` is not `true`: the caller
    /// skips its PostgreSQL tests, loudly ([`crate::shared_or_skip`]). Under `CI=true` missing
    /// binaries are a [`PgError::Failed`] instead, so that CI never passes without them.
    Unavailable(String),
    /// The binaries are there but the server could not be set up, started or reached.
    Failed(String),
    /// The server refused a statement: its SQLSTATE code and message.
    Server { code: String, message: String },
}

impl fmt::Display for PgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PgError::Unavailable(why) => write!(f, "PostgreSQL is unavailable: {why}"),
            PgError::Failed(why) => write!(f, "{why}"),
            PgError::Server { code, message } => write!(f, "server error {code}: {message}"),
        }
    }
}

impl std::error::Error for PgError {}

/// A [`PgError::Failed`] that says what was being done.
pub(crate) fn failed(doing: &str, e: impl fmt::Display) -> PgError {
    PgError::Failed(format!("{doing}: {e}"))
}
