//! The job queue's transitions, one named method of [`Store`] each (at-least-once execution,
//! exactly-once results):
//!
//! - [`Store::claim`]: one atomic `UPDATE … WHERE seq = (SELECT … LIMIT 1) RETURNING`, which
//!   moves the oldest highest-priority queued job of a kind the worker can run, whose retry
//!   backoff has passed, to `running`, increments `attempt` and sets the lease, committed with
//!   the attempt's audit row in one transaction. On PostgreSQL the choice skips rows another
//!   claim has locked (`FOR UPDATE SKIP LOCKED`), so claimers on any number of nodes never
//!   wait for one another and never take the same job.
//! - [`Store::heartbeat`]: extends the lease and persists progress; the same statement reads
//!   `cancel_requested`. A heartbeat that matches no row means the lease was lost (reaped), and
//!   the worker abandons the run.
//! - [`Store::succeed`], [`Store::fail`], [`Store::cancel_running`], [`Store::retry`],
//!   [`Store::release`]: the verdicts ([`Verdict`]). Each is conditional on the lease
//!   ([`HELD`]), so a worker that lost its lease can never overwrite the verdict of a later
//!   attempt, and each closes the attempt's audit row in the same transaction. Results are
//!   written in the same transaction as `succeeded`.
//! - [`Store::reap`]: expired leases go back to the queue (after the retry backoff) until
//!   `max_attempts` is reached, then fail.
//!
//! Every transition reports its commit's outcome (the rule of [`super::writes`]): a claim or
//! heartbeat that was not committed must never look like one that was, or two workers could
//! believe they own one job. Lease times are the database's clock (`{now_ms}`).
//!
//! [`Store`]: super::Store
//! [`Store::claim`]: super::Store::claim
//! [`Store::heartbeat`]: super::Store::heartbeat
//! [`Store::succeed`]: super::Store::succeed
//! [`Store::fail`]: super::Store::fail
//! [`Store::cancel_running`]: super::Store::cancel_running
//! [`Store::retry`]: super::Store::retry
//! [`Store::release`]: super::Store::release
//! [`Store::reap`]: super::Store::reap

use sqlx::FromRow;

use super::error::StoreResult;
use super::fan_out::end_optimisation_of_failed_part;
use super::jobs::{JobError, ProgressReport, NO_PROGRESS_DETAIL};
pub use super::lease::{Claimed, RetryBackoff};
use super::lease::{HELD, RESUMED};
use super::maintenance::advisory_locks;
pub use super::results::JobResults;
use super::statements::{
    binds, fetch_all, fetch_at_most_one, run, Bind, Transaction, Transactional,
};
use super::writes::WriteOutcome;
use crate::schema::JobKind;

/// Outcome of a heartbeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Beat {
    /// Lease extended; `cancel` tells whether the user asked to cancel.
    Held { cancel: bool },
    /// The lease is gone (reaped or finished elsewhere): stop working on this attempt.
    Lost,
}

impl WriteOutcome for Beat {
    fn changed(&self) -> bool {
        matches!(self, Beat::Held { .. })
    }
}

/// How a verdict closes the attempt's audit row.
struct AttemptEnd<'a> {
    outcome: &'a str,
    error: Option<&'a str>,
}

/// A verdict on a running job: its `SET` list (its own binds from `$4`: `text`, then the
/// backoff's first and max), the results it writes and how it closes the attempt.
pub(super) struct Verdict<'a> {
    set: String,
    text: Option<&'a str>,
    backoff: Option<RetryBackoff>,
    attempt: AttemptEnd<'a>,
    results: Option<&'a JobResults>,
}

impl<'a> Verdict<'a> {
    /// Succeeded, with its results.
    pub(super) fn succeeded(results: &'a JobResults) -> Self {
        Verdict {
            set: format!(
                "state = 'succeeded', progress = 1, progress_message = 'done', error = NULL, \
                 finished_at = {{now}}, {NO_PROGRESS_DETAIL}"
            ),
            text: None,
            backoff: None,
            attempt: AttemptEnd {
                outcome: "succeeded",
                error: None,
            },
            results: Some(results),
        }
    }

    /// Failed with `error_json` (a [`JobError`]'s column).
    pub(super) fn failed(error_json: &'a str) -> Self {
        Verdict {
            set: format!(
                "state = 'failed', progress_message = 'failed', error = $4, \
                 finished_at = {{now}}, {NO_PROGRESS_DETAIL}"
            ),
            text: Some(error_json),
            backoff: None,
            attempt: AttemptEnd {
                outcome: "failed",
                error: Some(error_json),
            },
            results: None,
        }
    }

    /// Cancelled at its user's request, once its run stopped.
    pub(super) fn cancelled() -> Self {
        Verdict {
            set: format!(
                "state = 'cancelled', progress_message = 'cancelled while running', \
                 error = NULL, finished_at = {{now}}, {NO_PROGRESS_DETAIL}"
            ),
            text: None,
            backoff: None,
            attempt: AttemptEnd {
                outcome: "cancelled",
                error: None,
            },
            results: None,
        }
    }

    /// Back to the queue after `backoff`, the attempt failed with `message`; `progress` is
    /// the job's progress message meanwhile.
    pub(super) fn retried(message: &'a str, progress: &'a str, backoff: RetryBackoff) -> Self {
        Verdict {
            set: format!(
                "state = 'queued', progress = 0, progress_message = $4, run_after = {}, \
                 {NO_PROGRESS_DETAIL}",
                RetryBackoff::run_after(5)
            ),
            text: Some(progress),
            backoff: Some(backoff),
            attempt: AttemptEnd {
                outcome: "failed",
                error: Some(message),
            },
            results: None,
        }
    }

    /// Given back at shutdown without counting the attempt, or cancelled if its user asked.
    pub(super) fn released() -> Self {
        Verdict {
            set: format!(
                "state = CASE WHEN cancel_requested = TRUE THEN 'cancelled' ELSE 'queued' END, \
                 finished_at = CASE WHEN cancel_requested = TRUE THEN {{now}} ELSE NULL END, \
                 attempt = CASE WHEN attempt > 0 THEN attempt - 1 ELSE 0 END, progress = 0, \
                 progress_message = 'released at shutdown', {NO_PROGRESS_DETAIL}"
            ),
            text: None,
            backoff: None,
            attempt: AttemptEnd {
                outcome: "released",
                error: None,
            },
            results: None,
        }
    }
}

/// The columns a claim returns.
#[derive(FromRow)]
struct ClaimedRow {
    id: String,
    #[sqlx(try_from = "String")]
    kind: JobKind,
    request: String,
    attempt: i64,
    max_attempts: i64,
    request_id: Option<String>,
    cancel_requested: bool,
    progress: f64,
}

/// Claims the next queued job among `kinds` whose retry backoff has passed, leasing it to
/// `owner` for `lease_ms`, with its attempt's audit row.
pub(super) async fn claim(
    conn: &mut impl Transactional,
    kinds: &[JobKind],
    owner: &str,
    lease_ms: i64,
) -> StoreResult<Option<Claimed>> {
    if kinds.is_empty() {
        return Ok(None);
    }
    let mut tx = conn.begin().await?;
    // One placeholder per kind: the same text on both dialects (a worker runs a few kinds).
    let kind_list: Vec<String> = (0..kinds.len()).map(|i| format!("${}", i + 3)).collect();
    let skip_locked = tx.skip_locked();
    let sql = format!(
        "UPDATE jobs SET state = 'running', attempt = attempt + 1, lease_owner = $1, \
                lease_until = {{now_ms}} + $2, \
                started_at = COALESCE(started_at, {{now}}), updated_at = {{now}}, \
                progress = CASE WHEN {RESUMED} THEN progress ELSE 0 END, \
                progress_message = CASE WHEN {RESUMED} THEN progress_message ELSE 'started' END, \
                progress_stage = CASE WHEN {RESUMED} THEN progress_stage ELSE NULL END, \
                progress_step = CASE WHEN {RESUMED} THEN progress_step ELSE NULL END, \
                progress_of = CASE WHEN {RESUMED} THEN progress_of ELSE NULL END, \
                progress_unit = CASE WHEN {RESUMED} THEN progress_unit ELSE NULL END, \
                progress_hypervolume = CASE WHEN {RESUMED} THEN progress_hypervolume ELSE NULL END, \
                error = NULL, run_after = NULL \
         WHERE seq = (SELECT seq FROM jobs WHERE state = 'queued' AND pending_parts = 0 \
                      AND kind IN ({kinds}) \
                      AND (run_after IS NULL OR run_after <= {{now_ms}}) \
                      ORDER BY priority DESC, seq LIMIT 1{skip_locked}) \
           AND state = 'queued' \
         RETURNING id, kind, request, attempt, max_attempts, request_id, cancel_requested, progress",
        kinds = kind_list.join(", "),
    );
    let mut values: Vec<Bind<'_>> = binds![owner, lease_ms].to_vec();
    values.extend(kinds.iter().map(|k| Bind::from(k.as_str())));
    let Some(row) = fetch_at_most_one::<ClaimedRow, _>(&mut tx, &sql, &values).await? else {
        tx.rollback().await?;
        return Ok(None);
    };
    let claimed = Claimed {
        id: row.id,
        kind: row.kind,
        request: row.request,
        attempt: row.attempt,
        max_attempts: row.max_attempts,
        owner: owner.to_string(),
        request_id: row.request_id,
        cancel_requested: row.cancel_requested,
        progress: row.progress,
    };
    run(
        &mut tx,
        "INSERT INTO job_attempts (job_id, attempt, worker, started_at) VALUES ($1, $2, $3, {now}) \
         ON CONFLICT (job_id, attempt) DO UPDATE SET worker = excluded.worker, \
             started_at = excluded.started_at, finished_at = NULL, outcome = NULL, error = NULL",
        binds![&claimed.id, claimed.attempt, owner],
    )
    .await?;
    tx.commit().await?;
    Ok(Some(claimed))
}

/// Extends the lease and persists progress; reads whether the user asked to cancel the job,
/// or the job is a part whose optimisation has ended (so its evaluation is no longer wanted).
pub(super) async fn heartbeat(
    conn: &mut impl Transactional,
    job: &Claimed,
    lease_ms: i64,
    progress: &ProgressReport,
) -> StoreResult<Beat> {
    let detail = &progress.detail;
    let row: Option<(bool,)> = fetch_at_most_one(
        conn,
        &format!(
            "UPDATE jobs SET lease_until = {{now_ms}} + $4, progress = $5, progress_message = $6, \
                    progress_stage = $7, progress_step = $8, progress_of = $9, \
                    progress_unit = $10, progress_hypervolume = $11, updated_at = {{now}} \
             WHERE {HELD} RETURNING (cancel_requested = TRUE OR EXISTS (SELECT 1 FROM jobs p \
                 WHERE p.id = jobs.parent_id AND p.state IN ('failed', 'cancelled'))) AS cancel"
        ),
        binds![
            &job.id,
            &job.owner,
            job.attempt,
            lease_ms,
            progress.fraction,
            &progress.message,
            detail.stage.as_deref(),
            detail.step,
            detail.of,
            detail.unit.as_deref(),
            detail.hypervolume
        ],
    )
    .await?;
    Ok(match row {
        Some((cancel,)) => Beat::Held { cancel },
        None => Beat::Lost,
    })
}

/// One transaction that updates the job only if `job`'s lease still holds (clearing the
/// lease), writes the verdict's results and closes the attempt's audit row; false (and nothing
/// written) if the lease is gone.
pub(super) async fn transition(
    conn: &mut impl Transactional,
    job: &Claimed,
    verdict: Verdict<'_>,
) -> StoreResult<bool> {
    let mut tx = conn.begin().await?;
    let sql = format!(
        "UPDATE jobs SET {}, lease_owner = NULL, lease_until = NULL, updated_at = {{now}} \
         WHERE {HELD}",
        verdict.set
    );
    let mut values: Vec<Bind<'_>> = binds![&job.id, &job.owner, job.attempt].to_vec();
    if let Some(text) = verdict.text {
        values.push(text.into());
    }
    if let Some(backoff) = verdict.backoff {
        values.extend(backoff.binds().map(Bind::from));
    }
    if run(&mut tx, &sql, &values).await? != 1 {
        tx.rollback().await?;
        return Ok(false);
    }
    if let Some(results) = verdict.results {
        results.write(&mut tx, &job.id, job.attempt).await?;
    }
    end_optimisation_of_failed_part(&mut tx, &job.id).await?;
    run(
        &mut tx,
        "UPDATE job_attempts SET finished_at = {now}, outcome = $1, error = $2 \
         WHERE job_id = $3 AND attempt = $4",
        binds![
            verdict.attempt.outcome,
            verdict.attempt.error,
            &job.id,
            job.attempt
        ],
    )
    .await?;
    tx.commit().await?;
    Ok(true)
}

/// A transient failure: back to the queue after the backoff while attempts remain, else
/// failed.
pub(super) async fn retry(
    conn: &mut impl Transactional,
    job: &Claimed,
    message: &str,
    backoff: RetryBackoff,
) -> StoreResult<bool> {
    if job.attempt >= job.max_attempts {
        let error = JobError::message(format!("{message} (after {} attempts)", job.attempt));
        return transition(conn, job, Verdict::failed(&error.to_json())).await;
    }
    let progress = format!("retrying: {message}");
    transition(conn, job, Verdict::retried(message, &progress, backoff)).await
}

/// The error of a job whose lease expired on its last attempt (JSON text written by
/// concatenation, the same on both dialects; the message holds no character JSON escapes).
const EXPIRED_ERROR: &str = "'{\"message\":\"the lease expired on each of ' || attempt || \
     ' attempts (the worker stopped responding, or the database refused its writes)\"}'";

/// Requeues (after the backoff), fails (after `max_attempts`) or cancels (if asked) up to
/// `batch` running jobs whose lease has expired, each with its attempt closed as expired, on
/// one node at a time. Returns how many jobs it touched.
pub(super) async fn reap(
    conn: &mut impl Transactional,
    batch: u32,
    backoff: RetryBackoff,
) -> StoreResult<u64> {
    let mut tx = conn.begin().await?;
    if !tx.lead(advisory_locks::RESCUER).await? {
        tx.rollback().await?;
        return Ok(0);
    }
    let skip_locked = tx.skip_locked();
    let sql = format!(
        "UPDATE jobs SET \
            state = CASE WHEN cancel_requested = TRUE THEN 'cancelled' \
                         WHEN attempt >= max_attempts THEN 'failed' ELSE 'queued' END, \
            error = CASE WHEN cancel_requested = FALSE AND attempt >= max_attempts \
                         THEN {EXPIRED_ERROR} ELSE error END, \
            finished_at = CASE WHEN cancel_requested = TRUE OR attempt >= max_attempts \
                               THEN {{now}} ELSE NULL END, \
            progress_message = CASE WHEN cancel_requested = TRUE THEN 'cancelled' \
                                    WHEN attempt >= max_attempts THEN 'failed' \
                                    ELSE 'requeued after an expired lease' END, \
            run_after = CASE WHEN cancel_requested = FALSE AND attempt < max_attempts \
                             THEN {run_after} ELSE NULL END, \
            lease_owner = NULL, lease_until = NULL, updated_at = {{now}}, {NO_PROGRESS_DETAIL} \
         WHERE seq IN (SELECT seq FROM jobs WHERE state = 'running' AND lease_until < {{now_ms}} \
                       ORDER BY lease_until LIMIT $1{skip_locked}) \
         RETURNING id, attempt",
        run_after = RetryBackoff::run_after(2)
    );
    let [first, max] = backoff.binds();
    let expired: Vec<(String, i64)> =
        fetch_all(&mut tx, &sql, binds![i64::from(batch.max(1)), first, max]).await?;
    for (id, attempt) in &expired {
        run(
            &mut tx,
            "UPDATE job_attempts SET finished_at = {now}, outcome = 'expired' \
             WHERE job_id = $1 AND attempt = $2 AND finished_at IS NULL",
            binds![id, *attempt],
        )
        .await?;
        end_optimisation_of_failed_part(&mut tx, id).await?;
    }
    tx.commit().await?;
    Ok(expired.len() as u64)
}
