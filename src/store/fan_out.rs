//! One optimisation on many workers (issue 13): the batch a suspended optimisation waits for,
//! its part jobs, their results, and what the store does when a part ends.
//!
//! - [`Store::suspend`]: one transaction, under the optimisation's lease, that stores the batch,
//!   enqueues its parts as jobs of kind [`JobKind::Evaluation`] (`parent_id` the optimisation, one
//!   priority above it), puts the optimisation back in the queue with `pending_parts` set (no
//!   claim takes a job with pending parts, so it holds no worker while it waits) without
//!   spending an attempt, and closes its attempt as `suspended` (the next claim reuses that
//!   attempt's audit row, so `job_attempts` shows an optimisation's latest run, and each
//!   part's own attempts). If the user asked to cancel meanwhile, it is cancelled instead.
//! - A part's success ([`JobResults::EvaluationPart`]) stores the part and, in the same
//!   transaction, counts it on its batch and its optimisation: the optimisation's progress
//!   moves by the parts done on any worker, and the last part makes it claimable again.
//! - A part that fails for good fails its optimisation and cancels its queued siblings (in the
//!   same transaction as the part's verdict, or the rescuer's); running parts of an ended
//!   optimisation are told to stop by their heartbeat. Cancelling an optimisation cancels its
//!   parts.
//! - Part jobs are internal: listings, lookups by id, counts by state and the queue bound leave
//!   them out, and they are deleted with their optimisation (the stored batches too).
//!
//! The statements are shared by both backends ([`super::statements`]).
//!
//! [`Store::suspend`]: super::Store::suspend

use super::error::{StoreError, StoreResult};
use super::jobs::NO_PROGRESS_DETAIL;
use super::lease::{Claimed, HELD};
use super::statements::{binds, fetch_all, run, Statements, Transaction, Transactional};
use crate::schema::JobKind;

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
    /// The run's stage the batch belongs to, for the optimisation's progress detail.
    pub stage: String,
}

impl FanOut {
    /// The optimisation's progress and message with `done` of the batch's parts done (the
    /// part's success computes the same in SQL).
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

/// Run in every verdict's transaction (and the rescuer's): if job `id` is a part that has
/// just failed for good, fails its optimisation and cancels the part's queued siblings that no
/// claim is taking at this moment (a sibling being claimed, or running, stops at its next
/// heartbeat, which sees its optimisation ended). On PostgreSQL rows are locked part first,
/// then optimisation, as everywhere else, so this never deadlocks with a cancellation.
pub(super) async fn end_optimisation_of_failed_part(
    tx: &mut impl Transaction,
    id: &str,
) -> StoreResult<()> {
    let dialect = tx.dialect();
    let failed = run(
        tx,
        &format!(
            "UPDATE jobs SET state = 'failed', pending_parts = 0, finished_at = {{now}}, \
                 updated_at = {{now}}, progress_message = 'failed', error = {error}, \
                 {NO_PROGRESS_DETAIL} \
             WHERE state = 'queued' AND pending_parts > 0 \
               AND id = (SELECT parent_id FROM jobs WHERE id = $1 AND state = 'failed')",
            error = dialect.json_error(&format!(
                "'an evaluation part of this optimisation failed: ' || COALESCE({}, 'unknown error')",
                dialect.json_message_of("(SELECT error FROM jobs WHERE id = $1)")
            )),
        ),
        binds![id],
    )
    .await?;
    if failed == 1 {
        let skip_locked = tx.skip_locked();
        run(
            tx,
            &format!(
                "UPDATE jobs SET state = 'cancelled', cancel_requested = TRUE, finished_at = {{now}}, \
                     updated_at = {{now}}, \
                     progress_message = 'cancelled: another part of its optimisation failed', \
                     {NO_PROGRESS_DETAIL} \
                 WHERE seq IN (SELECT seq FROM jobs WHERE state = 'queued' \
                               AND parent_id = (SELECT parent_id FROM jobs WHERE id = $1){skip_locked})"
            ),
            binds![id],
        )
        .await?;
    }
    Ok(())
}

/// Suspends a running optimisation at a batch fanned out as part jobs, in one transaction;
/// false if this worker no longer holds the lease.
pub(super) async fn suspend(
    conn: &mut impl Transactional,
    job: &Claimed,
    fan_out: &FanOut,
) -> StoreResult<bool> {
    let mut tx = conn.begin().await?;
    let ok = write_suspension(&mut tx, job, fan_out).await?;
    tx.commit_if(ok).await?;
    Ok(ok)
}

/// The batches of a fanned-out optimisation with the parts evaluated so far, from one
/// snapshot.
pub(super) async fn get_evaluations(
    conn: &mut impl Transactional,
    job_id: &str,
) -> StoreResult<Vec<StoredBatch>> {
    let mut tx = conn.snapshot().await?;
    let batches = fetch_all(
        &mut tx,
        "SELECT ordinal, batch FROM evaluation_batches WHERE job_id = $1 ORDER BY ordinal",
        binds![job_id],
    )
    .await?;
    let parts = fetch_all(
        &mut tx,
        "SELECT ordinal, part FROM evaluation_parts WHERE job_id = $1 ORDER BY ordinal, start",
        binds![job_id],
    )
    .await?;
    tx.commit().await?;
    stored_batches(batches, parts)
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

/// The writes of [`Store::suspend`] inside the caller's transaction, on either backend: false
/// (and nothing written) if `job`'s lease is gone. An optimisation whose user asked to cancel
/// it is cancelled here instead of waiting, with its run stopping at this batch.
async fn write_suspension(
    conn: &mut impl Statements,
    job: &Claimed,
    fan_out: &FanOut,
) -> StoreResult<bool> {
    let held = binds![&job.id, &job.owner, job.attempt];
    let cancelled = run(
        conn,
        &format!(
            "UPDATE jobs SET state = 'cancelled', progress_message = 'cancelled while running', \
                finished_at = {{now}}, lease_owner = NULL, lease_until = NULL, updated_at = {{now}}, \
                {NO_PROGRESS_DETAIL} \
         WHERE {HELD} AND cancel_requested = TRUE"
        ),
        held,
    )
    .await?;
    if cancelled == 1 {
        close_attempt(conn, job, "cancelled").await?;
        return Ok(true);
    }
    let count = fan_out.parts.len() as i64;
    let (progress, message) = FanOut::progress(
        fan_out.progress_from,
        fan_out.progress_to,
        &fan_out.message,
        0,
        count,
    );
    let updated = run(
        conn,
        &format!(
            "UPDATE jobs SET state = 'queued', pending_parts = $4, progress = $5, progress_message = $6, \
                progress_stage = $7, progress_step = 0, progress_of = $4, progress_unit = 'part', \
                progress_hypervolume = NULL, \
                attempt = CASE WHEN attempt > 0 THEN attempt - 1 ELSE 0 END, run_after = NULL, \
                lease_owner = NULL, lease_until = NULL, updated_at = {{now}} \
             WHERE {HELD}"
        ),
        binds![
            &job.id,
            &job.owner,
            job.attempt,
            count,
            progress,
            &message,
            &fan_out.stage
        ],
    )
    .await?;
    if updated != 1 {
        return Ok(false);
    }
    run(
        conn,
        "DELETE FROM evaluation_batches WHERE job_id = $1 AND ordinal = $2",
        binds![&job.id, fan_out.ordinal],
    )
    .await?;
    run(
        conn,
        "INSERT INTO evaluation_batches (job_id, ordinal, batch, part_count, progress_from, progress_to, \
             message, created_at) VALUES ($1, $2, $3, $4, $5, $6, $7, {now})",
        binds![
            &job.id,
            fan_out.ordinal,
            &fan_out.batch,
            count,
            fan_out.progress_from,
            fan_out.progress_to,
            &fan_out.message,
        ],
    )
    .await?;
    for request in &fan_out.parts {
        let id = uuid::Uuid::now_v7().to_string();
        run(
            conn,
            "INSERT INTO jobs (id, kind, state, priority, request, max_attempts, created_at, updated_at, \
                 progress_message, parent_id, request_id) \
             SELECT $1, $2, 'queued', priority + 1, $3, max_attempts, {now}, {now}, 'queued', id, request_id \
             FROM jobs WHERE id = $4",
            binds![&id, JobKind::Evaluation.as_str(), request, &job.id],
        )
        .await?;
    }
    close_attempt(conn, job, "suspended").await?;
    Ok(true)
}

async fn close_attempt(
    conn: &mut impl Statements,
    job: &Claimed,
    outcome: &str,
) -> StoreResult<()> {
    run(
        conn,
        "UPDATE job_attempts SET finished_at = {now}, outcome = $1 WHERE job_id = $2 AND attempt = $3",
        binds![outcome, &job.id, job.attempt],
    )
    .await?;
    Ok(())
}

/// Stores a part's result inside its success's transaction and counts it on its batch and
/// optimisation (once, even if a part were evaluated twice), on either backend.
pub(super) async fn write_evaluation_part(
    conn: &mut impl Statements,
    part: &EvaluatedPart,
) -> StoreResult<()> {
    let key = binds![&part.parent_id, part.ordinal];
    let inserted = run(
        conn,
        "INSERT INTO evaluation_parts (job_id, ordinal, start, part) VALUES ($1, $2, $3, $4) \
         ON CONFLICT (job_id, ordinal, start) DO NOTHING",
        binds![&part.parent_id, part.ordinal, part.start, &part.part],
    )
    .await?;
    if inserted == 0 {
        return Ok(());
    }
    let counted = run(
        conn,
        "UPDATE evaluation_batches SET parts_done = parts_done + 1 WHERE job_id = $1 AND ordinal = $2",
        key,
    )
    .await?;
    if counted != 1 {
        return Err(StoreError::Corrupt(format!(
            "a part of missing batch {}",
            part.ordinal
        )));
    }
    // The optimisation's progress moves from the batch's start to its end by the share of
    // parts done (FanOut::progress, in SQL).
    run(
        conn,
        "UPDATE jobs SET pending_parts = CASE WHEN pending_parts > 0 THEN pending_parts - 1 ELSE 0 END, \
                progress = (SELECT progress_from + (progress_to - progress_from) * parts_done / part_count \
                            FROM evaluation_batches WHERE job_id = $1 AND ordinal = $2), \
                progress_message = (SELECT message || ': ' || parts_done || ' of ' || part_count \
                                           || ' evaluation parts done' \
                                    FROM evaluation_batches WHERE job_id = $1 AND ordinal = $2), \
                progress_step = (SELECT parts_done FROM evaluation_batches \
                                 WHERE job_id = $1 AND ordinal = $2), \
                progress_of = (SELECT part_count FROM evaluation_batches \
                               WHERE job_id = $1 AND ordinal = $2), \
                updated_at = {now} \
         WHERE id = $1 AND state = 'queued' AND pending_parts > 0",
        key,
    )
    .await?;
    Ok(())
}
