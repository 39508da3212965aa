//! One optimisation on many workers (issue 13): the batch a suspended optimisation waits for,
//! its part jobs, their results, and what the store does when a part ends.
//!
//! - [`Store::suspend`]: one transaction, under the optimisation's lease, that stores the batch,
//!   enqueues its parts as jobs of kind [`EVALUATION_KIND`] (`parent_id` the optimisation, one
//!   priority above it), puts the optimisation back in the queue with `pending_parts` set (no
//!   claim takes a job with pending parts, so it holds no worker while it waits) without
//!   spending an attempt, and closes its attempt as `suspended`.
//! - A part's success ([`JobResults::EvaluationPart`]) stores the part and, in the same
//!   transaction, counts it on its batch and its optimisation: the optimisation's progress
//!   moves by the parts done on any worker, and the last part makes it claimable again.
//! - A part that fails for good fails its optimisation (in the same transaction as the part's
//!   verdict, or the rescuer's); cancelling an optimisation cancels its parts.
//! - Part jobs are internal: listings, lookups by id and the queue bound leave them out, and
//!   they are deleted with their optimisation.
//!
//! The SQLite statements are here, the PostgreSQL ones in `postgres::fan_out`.

use sqlx::{Connection, Row, SqliteConnection};

use super::queue::{Claimed, JobResults};
use super::writes::returning_at_most_one;
use super::{Sqlite, StoreError, StoreResult, NOW};

/// The kind of a part job.
pub const EVALUATION_KIND: &str = "evaluation";

/// What a suspended optimisation stores and enqueues.
#[derive(Debug, Clone, PartialEq)]
pub struct FanOut {
    /// The batch's ordinal in the run.
    pub ordinal: i64,
    /// The batch (JSON), as the optimisation reads it back on its next run.
    pub batch: String,
    /// The request (JSON) of each part job, in order.
    pub parts: Vec<String>,
    /// The optimisation's progress when the batch was asked for, and once it is done.
    pub progress_from: f64,
    pub progress_to: f64,
    /// What the batch is, for the optimisation's progress message.
    pub message: String,
}

impl FanOut {
    /// The optimisation's progress and message with `done` of the batch's parts done.
    pub(super) fn progress(
        from: f64,
        to: f64,
        message: &str,
        done: i64,
        count: i64,
    ) -> (f64, String) {
        let share = if count > 0 {
            done as f64 / count as f64
        } else {
            1.0
        };
        (
            from + (to - from) * share,
            format!("{message}: {done} of {count} evaluation parts done"),
        )
    }
}

/// A part's result, stored by its success.
#[derive(Debug, Clone, PartialEq)]
pub struct EvaluatedPart {
    pub parent_id: String,
    pub ordinal: i64,
    /// Index in the batch of the part's first design.
    pub start: i64,
    /// The evaluated part (JSON).
    pub part: String,
}

/// A batch of an optimisation with the parts stored for it so far.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredBatch {
    pub ordinal: i64,
    pub batch: String,
    pub parts: Vec<String>,
}

impl From<EvaluatedPart> for JobResults {
    fn from(part: EvaluatedPart) -> Self {
        JobResults::EvaluationPart(part)
    }
}

/// The statement, run in every verdict's transaction, that fails the optimisation of a part
/// which has just failed for good. Binds: the part's id.
pub(super) const FAIL_PARENT_OF_FAILED_PART: &str =
    "UPDATE jobs SET state = 'failed', pending_parts = 0, finished_at = {NOW}, updated_at = {NOW}, \
         progress_message = 'failed', \
         error = json_object('message', 'an evaluation part of this optimisation failed: ' || \
             COALESCE(json_extract((SELECT error FROM jobs WHERE id = ?1), '$.message'), 'unknown error')) \
     WHERE state = 'queued' AND pending_parts > 0 \
       AND id = (SELECT parent_id FROM jobs WHERE id = ?1 AND state = 'failed')";

impl Sqlite {
    pub async fn suspend(&self, job: &Claimed, fan_out: &FanOut) -> StoreResult<bool> {
        let mut conn = self.write_connection().await?;
        let outcome = commit_suspension(&mut conn, job, fan_out).await;
        conn.settle(outcome)
    }

    pub async fn get_evaluations(&self, job_id: &str) -> StoreResult<Vec<StoredBatch>> {
        let mut conn = self.reader().acquire().await?;
        let mut tx = conn.begin().await?;
        let batches = sqlx::query(
            "SELECT ordinal, batch FROM evaluation_batches WHERE job_id = ? ORDER BY ordinal",
        )
        .bind(job_id)
        .fetch_all(&mut *tx)
        .await?;
        let parts = sqlx::query(
            "SELECT ordinal, part FROM evaluation_parts WHERE job_id = ? ORDER BY ordinal, start",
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

/// Groups parts (ordinal, part) under their batches (ordinal, batch), both in ordinal order.
pub(super) fn stored_batches(
    batches: Vec<(i64, String)>,
    parts: Vec<(i64, String)>,
) -> StoreResult<Vec<StoredBatch>> {
    let mut out: Vec<StoredBatch> = batches
        .into_iter()
        .map(|(ordinal, batch)| StoredBatch {
            ordinal,
            batch,
            parts: vec![],
        })
        .collect();
    for (ordinal, part) in parts {
        let batch = out
            .iter_mut()
            .find(|b| b.ordinal == ordinal)
            .ok_or_else(|| StoreError::Corrupt(format!("a part of missing batch {ordinal}")))?;
        batch.parts.push(part);
    }
    Ok(out)
}

async fn commit_suspension(
    conn: &mut SqliteConnection,
    job: &Claimed,
    fan_out: &FanOut,
) -> StoreResult<bool> {
    let mut tx = conn.begin().await?;
    let count = fan_out.parts.len() as i64;
    let (progress, message) = FanOut::progress(
        fan_out.progress_from,
        fan_out.progress_to,
        &fan_out.message,
        0,
        count,
    );
    let updated = sqlx::query(&format!(
        "UPDATE jobs SET state = 'queued', pending_parts = ?, progress = ?, progress_message = ?, \
                attempt = MAX(attempt - 1, 0), run_after = NULL, lease_owner = NULL, lease_until = NULL, \
                updated_at = {NOW} \
         WHERE id = ? AND state = 'running' AND lease_owner = ? AND attempt = ?"
    ))
    .bind(count)
    .bind(progress)
    .bind(&message)
    .bind(&job.id)
    .bind(&job.owner)
    .bind(job.attempt)
    .execute(&mut *tx)
    .await?
    .rows_affected();
    if updated != 1 {
        tx.rollback().await?;
        return Ok(false);
    }
    sqlx::query("DELETE FROM evaluation_batches WHERE job_id = ? AND ordinal = ?")
        .bind(&job.id)
        .bind(fan_out.ordinal)
        .execute(&mut *tx)
        .await?;
    sqlx::query(&format!(
        "INSERT INTO evaluation_batches (job_id, ordinal, batch, part_count, progress_from, progress_to, \
             message, created_at) VALUES (?, ?, ?, ?, ?, ?, ?, {NOW})"
    ))
    .bind(&job.id)
    .bind(fan_out.ordinal)
    .bind(&fan_out.batch)
    .bind(count)
    .bind(fan_out.progress_from)
    .bind(fan_out.progress_to)
    .bind(&fan_out.message)
    .execute(&mut *tx)
    .await?;
    for request in &fan_out.parts {
        sqlx::query(&format!(
            "INSERT INTO jobs (id, kind, state, priority, request, max_attempts, created_at, updated_at, \
                 progress_message, parent_id, request_id) \
             SELECT ?, ?, 'queued', priority + 1, ?, max_attempts, {NOW}, {NOW}, 'queued', id, request_id \
             FROM jobs WHERE id = ?"
        ))
        .bind(uuid::Uuid::now_v7().to_string())
        .bind(EVALUATION_KIND)
        .bind(request)
        .bind(&job.id)
        .execute(&mut *tx)
        .await?;
    }
    sqlx::query(&format!(
        "UPDATE job_attempts SET finished_at = {NOW}, outcome = 'suspended' WHERE job_id = ? AND attempt = ?"
    ))
    .bind(&job.id)
    .bind(job.attempt)
    .execute(&mut *tx)
    .await?;
    tx.commit().await?;
    Ok(true)
}

/// Stores a part's result inside its success's transaction and counts it on its batch and
/// optimisation (once, even if a part were evaluated twice).
pub(super) async fn write_evaluation_part(
    conn: &mut SqliteConnection,
    part: &EvaluatedPart,
) -> StoreResult<()> {
    let inserted = sqlx::query(
        "INSERT INTO evaluation_parts (job_id, ordinal, start, part) VALUES (?, ?, ?, ?) \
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
    let batch = returning_at_most_one(
        sqlx::query(
            "UPDATE evaluation_batches SET parts_done = parts_done + 1 WHERE job_id = ? AND ordinal = ? \
             RETURNING parts_done, part_count, progress_from, progress_to, message",
        )
        .bind(&part.parent_id)
        .bind(part.ordinal),
        &mut *conn,
    )
    .await?
    .ok_or_else(|| StoreError::Corrupt(format!("a part of missing batch {}", part.ordinal)))?;
    let (progress, message) = FanOut::progress(
        batch.try_get("progress_from")?,
        batch.try_get("progress_to")?,
        &batch.try_get::<String, _>("message")?,
        batch.try_get("parts_done")?,
        batch.try_get("part_count")?,
    );
    sqlx::query(&format!(
        "UPDATE jobs SET pending_parts = MAX(pending_parts - 1, 0), progress = ?, progress_message = ?, \
                updated_at = {NOW} \
         WHERE id = ? AND state = 'queued' AND pending_parts > 0"
    ))
    .bind(progress)
    .bind(message)
    .bind(&part.parent_id)
    .execute(&mut *conn)
    .await?;
    Ok(())
}
