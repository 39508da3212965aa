//! PostgreSQL's own step of a cancellation (see [`crate::store::jobs`]).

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
