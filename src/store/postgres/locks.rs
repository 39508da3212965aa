//! PostgreSQL's locks, which SQLite (one writer at a time) does without: the row locks that
//! order a cancellation against a part's verdict, and the advisory lock that lets one node at a
//! time run a maintenance pass.

use sqlx::PgConnection;

use crate::store::error::StoreResult;
use crate::store::statements::{binds, run};

/// Locks the unfinished parts of optimisation `id`, before the optimisation's own row: the
/// order a part's verdict locks them in, so a cancellation and a verdict never deadlock.
pub(crate) async fn lock_parts_of(conn: &mut PgConnection, id: &str) -> StoreResult<()> {
    run(
        conn,
        "SELECT 1 FROM jobs WHERE parent_id = $1 AND state IN ('queued', 'running') \
         ORDER BY seq FOR UPDATE",
        binds![id],
    )
    .await?;
    Ok(())
}

/// Takes the transaction-level advisory lock `key` if no other session holds it: true means
/// this node runs the pass, and the lock is released at the transaction's end, whatever it is.
pub(crate) async fn lead(conn: &mut PgConnection, key: i64) -> StoreResult<bool> {
    Ok(sqlx::query_scalar("SELECT pg_try_advisory_xact_lock($1)")
        .bind(key)
        .fetch_one(conn)
        .await?)
}
