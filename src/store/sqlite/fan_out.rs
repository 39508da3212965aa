//! SQLite's own step of the fan-out (see [`crate::store::fan_out`]): its JSON functions are
//! `json_object` and `json_extract`.

use sqlx::SqliteConnection;

use crate::store::error::StoreResult;
use crate::store::statements::{binds, run};

/// If job `id` is a part that has just failed for good, fails its optimisation and cancels the
/// part's queued siblings (a running sibling stops at its next heartbeat, which sees its
/// optimisation ended).
pub(crate) async fn end_optimisation_of_failed_part(
    conn: &mut SqliteConnection,
    id: &str,
) -> StoreResult<()> {
    let failed = run(
        conn,
        "UPDATE jobs SET state = 'failed', pending_parts = 0, finished_at = {now}, updated_at = {now}, \
             progress_message = 'failed', \
             error = json_object('message', 'an evaluation part of this optimisation failed: ' || \
                 COALESCE(json_extract((SELECT error FROM jobs WHERE id = $1), '$.message'), 'unknown error')) \
         WHERE state = 'queued' AND pending_parts > 0 \
           AND id = (SELECT parent_id FROM jobs WHERE id = $1 AND state = 'failed')",
        binds![id],
    )
    .await?;
    if failed == 1 {
        run(
            conn,
            "UPDATE jobs SET state = 'cancelled', cancel_requested = TRUE, finished_at = {now}, \
                 updated_at = {now}, progress_message = 'cancelled: another part of its optimisation failed' \
             WHERE state = 'queued' AND parent_id = (SELECT parent_id FROM jobs WHERE id = $1)",
            binds![id],
        )
        .await?;
    }
    Ok(())
}
