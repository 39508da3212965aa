//! Fanned-out optimisations on PostgreSQL (the statements of [`crate::store::fan_out`], whose
//! documentation says what each one guarantees).

use sqlx::{PgConnection, Row};

use super::Postgres;
use crate::store::fan_out::{stored_batches, EvaluatedPart, FanOut, StoredBatch, EVALUATION_KIND};
use crate::store::queue::Claimed;
use crate::store::{StoreError, StoreResult};

/// Fails the optimisation of a part that has just failed for good (run in every verdict's
/// transaction). Binds: $1 the part's id.
pub(super) const FAIL_PARENT_OF_FAILED_PART: &str =
    "UPDATE jobs SET state = 'failed', pending_parts = 0, finished_at = wetclutch_now(), \
         updated_at = wetclutch_now(), progress_message = 'failed', \
         error = json_build_object('message', 'an evaluation part of this optimisation failed: ' || \
             COALESCE((SELECT error::json ->> 'message' FROM jobs WHERE id = $1), 'unknown error'))::text \
     WHERE state = 'queued' AND pending_parts > 0 \
       AND id = (SELECT parent_id FROM jobs WHERE id = $1 AND state = 'failed')";

impl Postgres {
    pub async fn suspend(&self, job: &Claimed, fan_out: &FanOut) -> StoreResult<bool> {
        self.observed(async {
            let mut tx = self.pool.begin().await?;
            let ok = commit_suspension(&mut tx, job, fan_out).await?;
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

async fn commit_suspension(
    conn: &mut PgConnection,
    job: &Claimed,
    fan_out: &FanOut,
) -> StoreResult<bool> {
    let count = fan_out.parts.len() as i64;
    let (progress, message) = FanOut::progress(
        fan_out.progress_from,
        fan_out.progress_to,
        &fan_out.message,
        0,
        count,
    );
    let updated = sqlx::query(
        "UPDATE jobs SET state = 'queued', pending_parts = $4, progress = $5, progress_message = $6, \
                attempt = GREATEST(attempt - 1, 0), run_after = NULL, lease_owner = NULL, \
                lease_until = NULL, updated_at = wetclutch_now() \
         WHERE id = $1 AND state = 'running' AND lease_owner = $2 AND attempt = $3",
    )
    .bind(&job.id)
    .bind(&job.owner)
    .bind(job.attempt)
    .bind(count)
    .bind(progress)
    .bind(&message)
    .execute(&mut *conn)
    .await?
    .rows_affected();
    if updated != 1 {
        return Ok(false);
    }
    sqlx::query("DELETE FROM evaluation_batches WHERE job_id = $1 AND ordinal = $2")
        .bind(&job.id)
        .bind(fan_out.ordinal)
        .execute(&mut *conn)
        .await?;
    sqlx::query(
        "INSERT INTO evaluation_batches (job_id, ordinal, batch, part_count, progress_from, progress_to, \
             message, created_at) VALUES ($1, $2, $3, $4, $5, $6, $7, wetclutch_now())",
    )
    .bind(&job.id)
    .bind(fan_out.ordinal)
    .bind(&fan_out.batch)
    .bind(count)
    .bind(fan_out.progress_from)
    .bind(fan_out.progress_to)
    .bind(&fan_out.message)
    .execute(&mut *conn)
    .await?;
    for request in &fan_out.parts {
        sqlx::query(
            "INSERT INTO jobs (id, kind, state, priority, request, max_attempts, created_at, updated_at, \
                 progress_message, parent_id, request_id) \
             SELECT $1, $2, 'queued', priority + 1, $3, max_attempts, wetclutch_now(), wetclutch_now(), \
                 'queued', id, request_id \
             FROM jobs WHERE id = $4",
        )
        .bind(uuid::Uuid::now_v7().to_string())
        .bind(EVALUATION_KIND)
        .bind(request)
        .bind(&job.id)
        .execute(&mut *conn)
        .await?;
    }
    sqlx::query(
        "UPDATE job_attempts SET finished_at = wetclutch_now(), outcome = 'suspended' \
         WHERE job_id = $1 AND attempt = $2",
    )
    .bind(&job.id)
    .bind(job.attempt)
    .execute(&mut *conn)
    .await?;
    Ok(true)
}

/// Stores a part's result inside its success's transaction and counts it on its batch and
/// optimisation (once, even if a part were evaluated twice).
pub(super) async fn write_evaluation_part(
    conn: &mut PgConnection,
    part: &EvaluatedPart,
) -> StoreResult<()> {
    let inserted = sqlx::query(
        "INSERT INTO evaluation_parts (job_id, ordinal, start, part) VALUES ($1, $2, $3, $4) \
         ON CONFLICT (job_id, ordinal, start) DO NOTHING",
    )
    .bind(&part.parent_id)
    .bind(part.ordinal)
    .bind(part.start)
    .bind(&part.part)
    .execute(&mut *conn)
    .await?
    .rows_affected();
    if inserted == 0 {
        return Ok(());
    }
    let batch = sqlx::query(
        "UPDATE evaluation_batches SET parts_done = parts_done + 1 WHERE job_id = $1 AND ordinal = $2 \
         RETURNING parts_done, part_count, progress_from, progress_to, message",
    )
    .bind(&part.parent_id)
    .bind(part.ordinal)
    .fetch_optional(&mut *conn)
    .await?
    .ok_or_else(|| StoreError::Corrupt(format!("a part of missing batch {}", part.ordinal)))?;
    let (progress, message) = FanOut::progress(
        batch.try_get("progress_from")?,
        batch.try_get("progress_to")?,
        &batch.try_get::<String, _>("message")?,
        batch.try_get("parts_done")?,
        batch.try_get("part_count")?,
    );
    sqlx::query(
        "UPDATE jobs SET pending_parts = GREATEST(pending_parts - 1, 0), progress = $1, \
                progress_message = $2, updated_at = wetclutch_now() \
         WHERE id = $3 AND state = 'queued' AND pending_parts > 0",
    )
    .bind(progress)
    .bind(message)
    .bind(&part.parent_id)
    .execute(&mut *conn)
    .await?;
    Ok(())
}
