//! PostgreSQL's start-up schema check: its catalogue is `to_regclass`.

use sqlx::PgConnection;

use crate::store::error::StoreResult;
use crate::store::maintenance::newer_schema_error;

/// Refuses a database migrated by a newer wetclutch (see the SQLite check of the same name).
pub(super) async fn check_not_newer(conn: &mut PgConnection) -> StoreResult<()> {
    let has_table: bool = sqlx::query_scalar("SELECT to_regclass('_sqlx_migrations') IS NOT NULL")
        .fetch_one(&mut *conn)
        .await?;
    if !has_table {
        return Ok(());
    }
    let applied: Vec<i64> = sqlx::query_scalar("SELECT version FROM _sqlx_migrations")
        .fetch_all(&mut *conn)
        .await?;
    let known: Vec<i64> = sqlx::migrate!("./migrations/postgres")
        .iter()
        .map(|m| m.version)
        .collect();
    newer_schema_error(&applied, &known).map_or(Ok(()), Err)
}
