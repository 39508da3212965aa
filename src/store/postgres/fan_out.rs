//! Fanned-out optimisations on PostgreSQL (the statements of [`crate::store::fan_out`], whose
//! documentation says what each one guarantees).

use sqlx::{PgConnection, Row};

use super::Postgres;
use crate::store::fan_out::{stored_batches, write_suspension, FanOut, StoredBatch};
use crate::store::queue::Claimed;
use crate::store::StoreResult;

/// Run in every verdict's transaction (and the rescuer's): if job `id` is a part that has
/// just failed for good, fails its optimisation and cancels the part's queued siblings that no
/// claim is taking at this moment (a sibling being claimed, or running, stops at its next
/// heartbeat, which sees its optimisation ended). Rows are locked part first, then
/// optimisation, as everywhere else, so this never deadlocks with a cancellation.
pub(super) async fn end_optimisation_of_failed_part(
    conn: &mut PgConnection,
    id: &str,
) -> StoreResult<()> {
    let failed = sqlx::query(
        "UPDATE jobs SET state = 'failed', pending_parts = 0, finished_at = wetclutch_now(), \
             updated_at = wetclutch_now(), progress_message = 'failed', \
             error = json_build_object('message', 'an evaluation part of this optimisation failed: ' || \
                 COALESCE((SELECT error::json ->> 'message' FROM jobs WHERE id = $1), 'unknown error'))::text \
         WHERE state = 'queued' AND pending_parts > 0 \
           AND id = (SELECT parent_id FROM jobs WHERE id = $1 AND state = 'failed')",
    )
    .bind(id)
    .execute(&mut *conn)
    .await?
    .rows_affected();
    if failed == 1 {
        sqlx::query(
            "UPDATE jobs SET state = 'cancelled', cancel_requested = TRUE, finished_at = wetclutch_now(), \
                 updated_at = wetclutch_now(), progress_message = 'cancelled: another part of its optimisation failed' \
             WHERE seq IN (SELECT seq FROM jobs WHERE state = 'queued' \
                           AND parent_id = (SELECT parent_id FROM jobs WHERE id = $1) \
                           FOR UPDATE SKIP LOCKED)",
        )
        .bind(id)
        .execute(&mut *conn)
        .await?;
    }
    Ok(())
}

impl Postgres {
    pub async fn suspend(&self, job: &Claimed, fan_out: &FanOut) -> StoreResult<bool> {
        self.observed(async {
            let mut tx = self.pool.begin().await?;
            let ok = write_suspension(&mut *tx, job, fan_out).await?;
            if ok {
                tx.commit().await?;
            } else {
                tx.rollback().await?;
            }
            Ok(ok)
        })
        .await
    }

    pub async fn get_evaluations(&self, job_id: &str) -> StoreResult<Vec<StoredBatch>> {
        let mut tx = self.pool.begin().await?;
        sqlx::query("SET TRANSACTION ISOLATION LEVEL REPEATABLE READ, READ ONLY")
            .execute(&mut *tx)
            .await?;
        let batches = sqlx::query(
            "SELECT ordinal, batch FROM evaluation_batches WHERE job_id = $1 ORDER BY ordinal",
        )
        .bind(job_id)
        .fetch_all(&mut *tx)
        .await?;
        let parts = sqlx::query(
            "SELECT ordinal, part FROM evaluation_parts WHERE job_id = $1 ORDER BY ordinal, start",
        )
        .bind(job_id)
        .fetch_all(&mut *tx)
        .await?;
        tx.commit().await?;
        stored_batches(
            batches
                .iter()
                .map(|r| Ok((r.try_get("ordinal")?, r.try_get("batch")?)))
                .collect::<StoreResult<_>>()?,
            parts
                .iter()
                .map(|r| Ok((r.try_get("ordinal")?, r.try_get("part")?)))
                .collect::<StoreResult<_>>()?,
        )
    }
}
