//! Claiming and leasing (at-least-once execution, exactly-once results).
//!
//! - **Claim**: one atomic `UPDATE … WHERE seq = (SELECT … LIMIT 1) RETURNING`, which moves the
//!   oldest highest-priority queued job of a kind this worker can run to `running`, increments
//!   `attempt` and sets the lease, committed with the attempt's audit row in one transaction.
//! - **Heartbeat**: while the job runs its lease is extended and its progress persisted; the
//!   same statement reads `cancel_requested`. A heartbeat that matches no row means the lease
//!   was lost (reaped), and the worker abandons the run.
//! - **Finish**: every final update is conditional on the lease (`lease_owner` and `attempt`), so
//!   a worker that lost its lease can never overwrite the verdict of a later attempt. Results
//!   are written in the same transaction as `succeeded`.
//! - **Reaper**: expired leases go back to the queue until `max_attempts` is reached, then fail.
//!
//! Every transition reports its commit's outcome (the rule of [`crate::store::writes`]): a
//! claim or heartbeat that was not committed must never look like one that was, or two workers
//! could believe they own one job.

use serde_json::json;
use sqlx::{Connection, Row, SqliteConnection};

use super::{JobError, JobOutput};
use crate::store::writes::{returning, returning_at_most_one};
use crate::store::{now_ms, Store, StoreResult, NOW};

/// The lease predicate of every write a worker makes to its running job: the row must still be
/// running under this worker's lease and attempt. Binds, in order: id, owner, attempt.
const HELD: &str = "id = ? AND state = 'running' AND lease_owner = ? AND attempt = ?";

/// A job this worker holds the lease of.
#[derive(Debug, Clone)]
pub struct Claimed {
    pub id: String,
    pub kind: String,
    pub request: String,
    pub attempt: i64,
    pub max_attempts: i64,
    pub owner: String,
    /// The `x-request-id` of the submission, for the job's log lines.
    pub request_id: Option<String>,
}

/// Claims the next queued job among `kinds`, leasing it to `owner` for `lease_ms`.
pub async fn claim(
    store: &Store,
    kinds: &[&str],
    owner: &str,
    lease_ms: i64,
) -> StoreResult<Option<Claimed>> {
    let mut conn = store.write_connection().await?;
    let outcome = claim_next(&mut conn, kinds, owner, lease_ms).await;
    conn.settle(outcome)
}

async fn claim_next(
    conn: &mut SqliteConnection,
    kinds: &[&str],
    owner: &str,
    lease_ms: i64,
) -> StoreResult<Option<Claimed>> {
    let kinds_json = serde_json::to_string(kinds).unwrap_or_else(|_| "[]".into());
    let mut tx = conn.begin().await?;
    let row = returning_at_most_one(
        sqlx::query(&format!(
            "UPDATE jobs SET state = 'running', attempt = attempt + 1, lease_owner = ?, lease_until = ?, \
                    started_at = COALESCE(started_at, {NOW}), updated_at = {NOW}, progress = 0, \
                    progress_message = 'started', error = NULL \
             WHERE seq = (SELECT seq FROM jobs WHERE state = 'queued' AND kind IN (SELECT value FROM json_each(?)) \
                          ORDER BY priority DESC, seq LIMIT 1) \
               AND state = 'queued' \
             RETURNING id, kind, request, attempt, max_attempts, request_id"
        ))
        .bind(owner)
        .bind(now_ms() + lease_ms)
        .bind(kinds_json),
        &mut *tx,
    )
    .await?;
    let Some(row) = row else {
        tx.rollback().await?;
        return Ok(None);
    };
    let claimed = Claimed {
        id: row.try_get("id")?,
        kind: row.try_get("kind")?,
        request: row.try_get("request")?,
        attempt: row.try_get("attempt")?,
        max_attempts: row.try_get("max_attempts")?,
        owner: owner.to_string(),
        request_id: row.try_get("request_id")?,
    };
    sqlx::query(&format!(
        "INSERT INTO job_attempts (job_id, attempt, worker, started_at) VALUES (?, ?, ?, {NOW}) \
         ON CONFLICT (job_id, attempt) DO UPDATE SET worker = excluded.worker, started_at = excluded.started_at, \
             finished_at = NULL, outcome = NULL, error = NULL"
    ))
    .bind(&claimed.id)
    .bind(claimed.attempt)
    .bind(owner)
    .execute(&mut *tx)
    .await?;
    tx.commit().await?;
    Ok(Some(claimed))
}

/// Outcome of a heartbeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Beat {
    /// Lease extended; `cancel` tells whether the user asked to cancel.
    Held { cancel: bool },
    /// The lease is gone (reaped or finished elsewhere): stop working on this attempt.
    Lost,
}

/// Extends the lease and persists progress.
pub async fn heartbeat(
    store: &Store,
    job: &Claimed,
    lease_ms: i64,
    fraction: f64,
    message: &str,
) -> StoreResult<Beat> {
    let row = store
        .observed(returning_at_most_one(
            sqlx::query(&format!(
                "UPDATE jobs SET lease_until = ?, progress = ?, progress_message = ?, updated_at = {NOW} \
                 WHERE {HELD} RETURNING cancel_requested"
            ))
            .bind(now_ms() + lease_ms)
            .bind(fraction)
            .bind(message)
            .bind(&job.id)
            .bind(&job.owner)
            .bind(job.attempt),
            store.writer(),
        ))
        .await?;
    Ok(match row {
        Some(r) => Beat::Held {
            cancel: r.try_get::<i64, _>("cancel_requested")? != 0,
        },
        None => Beat::Lost,
    })
}

async fn finish_attempt(
    conn: &mut sqlx::SqliteConnection,
    job: &Claimed,
    outcome: &str,
    error: Option<&str>,
) -> StoreResult<()> {
    sqlx::query(&format!(
        "UPDATE job_attempts SET finished_at = {NOW}, outcome = ?, error = ? WHERE job_id = ? AND attempt = ?"
    ))
    .bind(outcome)
    .bind(error)
    .bind(&job.id)
    .bind(job.attempt)
    .execute(conn)
    .await?;
    Ok(())
}

/// Marks the job succeeded and writes its results, in one transaction. Returns false (and
/// writes nothing) if this worker no longer holds the lease.
pub async fn succeed(store: &Store, job: &Claimed, output: &dyn JobOutput) -> StoreResult<bool> {
    let mut conn = store.write_connection().await?;
    let outcome = commit_success(&mut conn, job, output).await;
    conn.settle(outcome)
}

async fn commit_success(
    conn: &mut SqliteConnection,
    job: &Claimed,
    output: &dyn JobOutput,
) -> StoreResult<bool> {
    let mut tx = conn.begin().await?;
    let updated = sqlx::query(&format!(
        "UPDATE jobs SET state = 'succeeded', progress = 1, progress_message = 'done', lease_owner = NULL, \
                lease_until = NULL, error = NULL, finished_at = {NOW}, updated_at = {NOW} \
         WHERE {HELD}"
    ))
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
    output.write(&mut tx, &job.id, job.attempt).await?;
    finish_attempt(&mut tx, job, "succeeded", None).await?;
    tx.commit().await?;
    Ok(true)
}

/// Ends the job in a terminal state other than success (`failed` or `cancelled`).
async fn end(
    store: &Store,
    job: &Claimed,
    state: &str,
    message: &str,
    error: Option<&JobError>,
) -> StoreResult<bool> {
    let mut conn = store.write_connection().await?;
    let outcome = commit_end(&mut conn, job, state, message, error).await;
    conn.settle(outcome)
}

async fn commit_end(
    conn: &mut SqliteConnection,
    job: &Claimed,
    state: &str,
    message: &str,
    error: Option<&JobError>,
) -> StoreResult<bool> {
    let error_json = error.map(|e| {
        serde_json::to_string(e).unwrap_or_else(|_| json!({"message": e.message}).to_string())
    });
    let mut tx = conn.begin().await?;
    let updated = sqlx::query(&format!(
        "UPDATE jobs SET state = ?, progress_message = ?, error = ?, lease_owner = NULL, lease_until = NULL, \
                finished_at = {NOW}, updated_at = {NOW} \
         WHERE {HELD}"
    ))
    .bind(state)
    .bind(message)
    .bind(&error_json)
    .bind(&job.id)
    .bind(&job.owner)
    .bind(job.attempt)
    .execute(&mut *tx)
    .await?
    .rows_affected();
    if updated == 1 {
        finish_attempt(&mut tx, job, state, error_json.as_deref()).await?;
    }
    tx.commit().await?;
    Ok(updated == 1)
}

pub async fn fail(store: &Store, job: &Claimed, error: &JobError) -> StoreResult<bool> {
    end(store, job, "failed", "failed", Some(error)).await
}

pub async fn cancelled(store: &Store, job: &Claimed) -> StoreResult<bool> {
    end(store, job, "cancelled", "cancelled while running", None).await
}

/// A transient failure: back to the queue while attempts remain, else failed.
pub async fn retry_or_fail(store: &Store, job: &Claimed, message: &str) -> StoreResult<bool> {
    if job.attempt >= job.max_attempts {
        let err = JobError {
            message: format!("{message} (after {} attempts)", job.attempt),
            errors: vec![],
        };
        return fail(store, job, &err).await;
    }
    let mut conn = store.write_connection().await?;
    let outcome = commit_requeue(&mut conn, job, message).await;
    conn.settle(outcome)
}

async fn commit_requeue(
    conn: &mut SqliteConnection,
    job: &Claimed,
    message: &str,
) -> StoreResult<bool> {
    let mut tx = conn.begin().await?;
    let updated = sqlx::query(&format!(
        "UPDATE jobs SET state = 'queued', progress = 0, progress_message = ?, lease_owner = NULL, lease_until = NULL, \
                updated_at = {NOW} \
         WHERE {HELD}"
    ))
    .bind(format!("retrying: {message}"))
    .bind(&job.id)
    .bind(&job.owner)
    .bind(job.attempt)
    .execute(&mut *tx)
    .await?
    .rows_affected();
    if updated == 1 {
        finish_attempt(&mut tx, job, "failed", Some(message)).await?;
    }
    tx.commit().await?;
    Ok(updated == 1)
}

/// Gives an unfinished job back to the queue without counting the attempt (graceful shutdown).
pub async fn release(store: &Store, job: &Claimed) -> StoreResult<bool> {
    let mut conn = store.write_connection().await?;
    let outcome = commit_release(&mut conn, job).await;
    conn.settle(outcome)
}

async fn commit_release(conn: &mut SqliteConnection, job: &Claimed) -> StoreResult<bool> {
    let mut tx = conn.begin().await?;
    let updated = sqlx::query(&format!(
        "UPDATE jobs SET state = CASE WHEN cancel_requested = 1 THEN 'cancelled' ELSE 'queued' END, \
                finished_at = CASE WHEN cancel_requested = 1 THEN {NOW} ELSE NULL END, \
                attempt = MAX(attempt - 1, 0), progress = 0, progress_message = 'released at shutdown', \
                lease_owner = NULL, lease_until = NULL, updated_at = {NOW} \
         WHERE {HELD}"
    ))
    .bind(&job.id)
    .bind(&job.owner)
    .bind(job.attempt)
    .execute(&mut *tx)
    .await?
    .rows_affected();
    if updated == 1 {
        finish_attempt(&mut tx, job, "released", None).await?;
    }
    tx.commit().await?;
    Ok(updated == 1)
}

/// Requeues (or fails, after `max_attempts`; or cancels, if asked) every running job whose
/// lease has expired. Returns how many jobs it touched.
pub async fn reap(store: &Store) -> StoreResult<u64> {
    let mut conn = store.write_connection().await?;
    let outcome = commit_reap(&mut conn).await;
    conn.settle(outcome)
}

async fn commit_reap(conn: &mut SqliteConnection) -> StoreResult<u64> {
    let now = now_ms();
    let mut tx = conn.begin().await?;
    let rows = returning(
        sqlx::query(&format!(
        "UPDATE jobs SET \
            state = CASE WHEN cancel_requested = 1 THEN 'cancelled' \
                         WHEN attempt >= max_attempts THEN 'failed' ELSE 'queued' END, \
            error = CASE WHEN cancel_requested = 0 AND attempt >= max_attempts \
                         THEN json_object('message', 'the lease expired on each of ' || attempt \
                                                     || ' attempts (the worker stopped responding, or the database refused its writes)') \
                         ELSE error END, \
            finished_at = CASE WHEN cancel_requested = 1 OR attempt >= max_attempts THEN {NOW} ELSE NULL END, \
            progress_message = CASE WHEN cancel_requested = 1 THEN 'cancelled' \
                                    WHEN attempt >= max_attempts THEN 'failed' \
                                    ELSE 'requeued after an expired lease' END, \
            lease_owner = NULL, lease_until = NULL, updated_at = {NOW} \
         WHERE state = 'running' AND lease_until < ? \
         RETURNING id, attempt"
    ))
    .bind(now),
        &mut *tx,
    )
    .await?;
    for r in &rows {
        let id: String = r.try_get("id")?;
        let attempt: i64 = r.try_get("attempt")?;
        sqlx::query(&format!(
            "UPDATE job_attempts SET finished_at = {NOW}, outcome = 'expired' \
             WHERE job_id = ? AND attempt = ? AND finished_at IS NULL"
        ))
        .bind(&id)
        .bind(attempt)
        .execute(&mut *tx)
        .await?;
    }
    tx.commit().await?;
    Ok(rows.len() as u64)
}
