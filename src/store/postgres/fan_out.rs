//! PostgreSQL's own step of the fan-out (see [`crate::store::fan_out`]): its JSON functions
//! are `json_build_object` and `->>`, and the siblings it cancels are those no claim holds.

use sqlx::PgConnection;

use crate::store::error::StoreResult;
use crate::store::statements::{binds, run};

/// If job `id` is a part that has just failed for good, fails its optimisation and cancels the
/// part's queued siblings that no claim is taking at this moment (a sibling being claimed, or
/// running, stops at its next heartbeat, which sees its optimisation ended). Rows are locked
/// part first, then optimisation, as everywhere else, so this never deadlocks with a
/// cancellation.
pub(crate) async fn end_optimisation_of_failed_part(
    conn: &mut PgConnection,
    id: &str,
) -> StoreResult<()> {
    let failed = run(
        conn,
        "UPDATE jobs SET state = 'failed', pending_parts = 0, finished_at = {now}, \
             updated_at = {now}, progress_message = 'failed', \
             error = json_build_object('message', 'an evaluation part of this optimisation failed: ' || \
                 COALESCE((SELECT error::json ->> 'message' FROM jobs WHERE id = $1), 'unknown error'))::text \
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
             WHERE seq IN (SELECT seq FROM jobs WHERE state = 'queued' \
                           AND parent_id = (SELECT parent_id FROM jobs WHERE id = $1) \
                           FOR UPDATE SKIP LOCKED)",
            binds![id],
        )
        .await?;
    }
    Ok(())
}
