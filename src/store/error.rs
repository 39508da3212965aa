//! The errors of the storage layer.

use super::writes::WriteFailureKind;

/// Errors of the storage layer.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database error: {0}")]
    Sqlx(#[from] sqlx::Error),
    #[error("migration failed: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    #[error("stored data is corrupt: {0}")]
    Corrupt(String),
    /// The database records migrations this binary does not know.
    #[error("{0}")]
    NewerSchema(String),
    /// The database URL names no backend this binary has.
    #[error("unsupported database URL {0:?}: use sqlite://path.db or postgres://user@host/db")]
    UnsupportedUrl(String),
}

impl StoreError {
    /// The database is busy, locked, full or unreachable: a temporary condition (503), not a bug.
    pub fn is_unavailable(&self) -> bool {
        WriteFailureKind::of(self).is_some()
            || matches!(self, StoreError::Sqlx(sqlx::Error::PoolClosed))
    }

    /// A UNIQUE constraint failed.
    pub fn is_unique_violation(&self) -> bool {
        matches!(self, StoreError::Sqlx(sqlx::Error::Database(db)) if db.is_unique_violation())
    }
}

pub type StoreResult<T> = Result<T, StoreError>;
