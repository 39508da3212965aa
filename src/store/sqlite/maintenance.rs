//! SQLite's start-up schema check (see [`crate::store::maintenance::newer_schema_error`]):
//! its catalogue is `sqlite_master`.

use crate::store::error::StoreResult;
use crate::store::maintenance::newer_schema_error;

/// Versions of the migrations compiled into this binary.
fn known_versions() -> Vec<i64> {
    sqlx::migrate!("./migrations/sqlite")
        .iter()
        .map(|m| m.version)
        .collect()
}

/// Refuses a database written by a newer wetclutch: one that records a migration this binary
/// does not know. Running on it could corrupt data the newer schema relies on, and migrations
/// are forward-only, so the only safe answer is to stop with a clear message. (Changed
/// checksums of known migrations are refused by sqlx itself.)
pub(super) async fn check_not_newer(pool: &sqlx::SqlitePool) -> StoreResult<()> {
    let has_table: i64 = sqlx::query_scalar(
        "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = '_sqlx_migrations'",
    )
    .fetch_one(pool)
    .await?;
    if has_table == 0 {
        return Ok(());
    }
    let applied: Vec<i64> = sqlx::query_scalar("SELECT version FROM _sqlx_migrations")
        .fetch_all(pool)
        .await?;
    let known = known_versions();
    newer_schema_error(&applied, &known).map_or(Ok(()), Err)
}
