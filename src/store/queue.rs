//! The job queue's transitions, one named method of [`Store`] each (at-least-once execution,
//! exactly-once results):
//!
//! - [`Store::claim`]: one atomic `UPDATE … WHERE seq = (SELECT … LIMIT 1) RETURNING`, which
//!   moves the oldest highest-priority queued job of a kind the worker can run, whose retry
//!   backoff has passed, to `running`, increments `attempt` and sets the lease, committed with
//!   the attempt's audit row in one transaction.
//! - [`Store::heartbeat`]: extends the lease and persists progress; the same statement reads
//!   `cancel_requested`. A heartbeat that matches no row means the lease was lost (reaped), and
//!   the worker abandons the run.
//! - [`Store::succeed`], [`Store::fail`], [`Store::cancel_running`], [`Store::retry`],
//!   [`Store::release`]: the verdicts. Each is conditional on the lease (`lease_owner` and
//!   `attempt`), so a worker that lost its lease can never overwrite the verdict of a later
//!   attempt, and each closes the attempt's audit row in the same transaction. Results are
//!   written in the same transaction as `succeeded`.
//! - [`Store::reap`]: expired leases go back to the queue (after the retry backoff) until
//!   `max_attempts` is reached, then fail.
//!
//! Every transition reports its commit's outcome (the rule of [`super::writes`]): a claim or
//! heartbeat that was not committed must never look like one that was, or two workers could
//! believe they own one job.

use std::time::Duration;

use serde::{Deserialize, Serialize};
use sqlx::sqlite::SqliteArguments;
use sqlx::{Arguments, Connection, Row, SqliteConnection};

use super::calibrations::write_calibration_results;
use super::fan_out::{end_optimisation_of_failed_part, write_evaluation_part, EvaluatedPart};
use super::jobs::JobError;
use super::optimizations::write_optimization_results;
use super::statements::Statements;
use super::sweeps::write_sweep_results;
use super::writes::{returning, returning_at_most_one};
use super::{now_ms, Sqlite, StoreResult, NOW};
use crate::report::calibration::CalibrationArtefacts;
use crate::report::pareto::Artefacts;
use crate::report::SweepReport;

/// A claimed job that is a fanned-out optimisation resuming (it keeps its progress).
pub(super) const RESUMED: &str =
    "EXISTS (SELECT 1 FROM evaluation_batches b WHERE b.job_id = jobs.id)";

/// The lease predicate of every write a worker makes to its running job: the row must still be
/// running under this worker's lease and attempt. Binds, in order: id, owner, attempt.
const HELD: &str = "id = ? AND state = 'running' AND lease_owner = ? AND attempt = ?";

/// A job a worker holds the lease of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Claimed {
    pub id: String,
    pub kind: String,
    pub request: String,
    pub attempt: i64,
    pub max_attempts: i64,
    pub owner: String,
    /// The `x-request-id` of the submission, for the job's log lines.
    pub request_id: Option<String>,
    /// The user asked to cancel the job before this claim (a fanned-out optimisation resumed
    /// after its cancellation was requested while it ran): the run stops at once.
    pub cancel_requested: bool,
    /// The job's progress at the claim: 0, or where a resumed optimisation had got to, which
    /// its run's reports never go below.
    pub progress: f64,
}

/// Outcome of a heartbeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Beat {
    /// Lease extended; `cancel` tells whether the user asked to cancel.
    Held { cancel: bool },
    /// The lease is gone (reaped or finished elsewhere): stop working on this attempt.
    Lost,
}

/// A succeeded job's results, written in the transaction that marks it succeeded (each kind in
/// its own tables).
#[derive(Debug, Clone)]
pub enum JobResults {
    Sweep(SweepReport),
    Optimization(Box<Artefacts>),
    Calibration(Box<CalibrationArtefacts>),
    /// An evaluation part of a fanned-out optimisation (see [`super::fan_out`]).
    EvaluationPart(EvaluatedPart),
    /// A kind with no results of its own (the success is the job's row alone).
    Nothing,
}

impl JobResults {
    /// Writes the results inside the caller's transaction, on either backend.
    pub(super) async fn write(
        &self,
        conn: &mut impl Statements,
        job_id: &str,
        attempt: i64,
    ) -> StoreResult<()> {
        match self {
            JobResults::Sweep(report) => write_sweep_results(conn, job_id, attempt, report).await,
            JobResults::Optimization(a) => {
                write_optimization_results(conn, job_id, attempt, a).await
            }
            JobResults::Calibration(a) => write_calibration_results(conn, job_id, attempt, a).await,
            JobResults::EvaluationPart(part) => write_evaluation_part(conn, part).await,
            JobResults::Nothing => Ok(()),
        }
    }
}

/// How long a requeued job waits before it can be claimed again: `first` after the first
/// failed attempt, doubling with each further attempt, at most `max`. A job that crashes its
/// worker is then not retried in the same second, and a persistent fault does not spin.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RetryBackoff {
    pub first: Duration,
    pub max: Duration,
}

impl RetryBackoff {
    /// Retry at once (tests of the queue's own logic).
    pub const NONE: RetryBackoff = RetryBackoff {
        first: Duration::ZERO,
        max: Duration::ZERO,
    };

    /// The SQL expression of the earliest claim time [Unix ms] of a job requeued after its
    /// `attempt`-th attempt. Binds, in order: now, first, max (ms).
    const RUN_AFTER: &'static str = "? + MIN(? * (1 << MIN(MAX(attempt - 1, 0), 30)), ?)";

    /// The values of the expression's binds, in order: now, first, max [ms].
    pub(super) fn binds(self, now: i64) -> [i64; 3] {
        let ms = |d: Duration| i64::try_from(d.as_millis()).unwrap_or(i64::MAX);
        [now, ms(self.first), ms(self.max)]
    }

    fn bind(self, args: &mut SqliteArguments<'_>, now: i64) -> StoreResult<()> {
        for v in self.binds(now) {
            args.add(v).map_err(sqlx::Error::Encode)?;
        }
        Ok(())
    }
}

impl Default for RetryBackoff {
    fn default() -> Self {
        Self {
            first: Duration::from_secs(1),
            max: Duration::from_secs(60),
        }
    }
}

/// How a verdict closes the attempt's audit row.
pub(super) struct AttemptEnd<'a> {
    pub(super) outcome: &'a str,
    pub(super) error: Option<&'a str>,
}

impl Sqlite {
    /// Claims the next queued job among `kinds` whose retry backoff has passed, leasing it to
    /// `owner` for `lease_ms`.
    pub async fn claim(
        &self,
        kinds: &[&str],
        owner: &str,
        lease_ms: i64,
    ) -> StoreResult<Option<Claimed>> {
        let mut conn = self.write_connection().await?;
        let outcome = claim_next(&mut conn, kinds, owner, lease_ms).await;
        conn.settle(outcome)
    }

    /// Extends the lease and persists progress.
    pub async fn heartbeat(
        &self,
        job: &Claimed,
        lease_ms: i64,
        fraction: f64,
        message: &str,
    ) -> StoreResult<Beat> {
        let row = self
            .observed(returning_at_most_one(
                sqlx::query(&format!(
                    "UPDATE jobs SET lease_until = ?, progress = ?, progress_message = ?, updated_at = {NOW} \
                     WHERE {HELD} RETURNING cancel_requested OR EXISTS (SELECT 1 FROM jobs p \
                         WHERE p.id = jobs.parent_id AND p.state IN ('failed', 'cancelled')) AS cancel"
                ))
                .bind(now_ms() + lease_ms)
                .bind(fraction)
                .bind(message)
                .bind(&job.id)
                .bind(&job.owner)
                .bind(job.attempt),
                self.writer(),
            ))
            .await?;
        Ok(match row {
            Some(r) => Beat::Held {
                // The user asked to cancel, or the job is a part whose optimisation ended.
                cancel: r.try_get::<i64, _>("cancel")? != 0,
            },
            None => Beat::Lost,
        })
    }

    /// Marks the job succeeded and writes its results, in one transaction. Returns false (and
    /// writes nothing) if this worker no longer holds the lease.
    pub async fn succeed(&self, job: &Claimed, results: &JobResults) -> StoreResult<bool> {
        self.transition(
            job,
            "state = 'succeeded', progress = 1, progress_message = 'done', error = NULL, \
             finished_at = {NOW}",
            &[],
            None,
            AttemptEnd {
                outcome: "succeeded",
                error: None,
            },
            Some(results),
        )
        .await
    }

    /// Ends the job as failed with `error`.
    pub async fn fail(&self, job: &Claimed, error: &JobError) -> StoreResult<bool> {
        let json = error.to_json();
        self.transition(
            job,
            "state = 'failed', progress_message = 'failed', error = ?, finished_at = {NOW}",
            &[&json],
            None,
            AttemptEnd {
                outcome: "failed",
                error: Some(&json),
            },
            None,
        )
        .await
    }

    /// Ends a running job whose user asked to cancel it, once its run has stopped.
    pub async fn cancel_running(&self, job: &Claimed) -> StoreResult<bool> {
        self.transition(
            job,
            "state = 'cancelled', progress_message = 'cancelled while running', error = NULL, \
             finished_at = {NOW}",
            &[],
            None,
            AttemptEnd {
                outcome: "cancelled",
                error: None,
            },
            None,
        )
        .await
    }

    /// A transient failure: back to the queue after the backoff while attempts remain, else
    /// failed.
    pub async fn retry(
        &self,
        job: &Claimed,
        message: &str,
        backoff: RetryBackoff,
    ) -> StoreResult<bool> {
        if job.attempt >= job.max_attempts {
            let err = JobError::message(format!("{message} (after {} attempts)", job.attempt));
            return self.fail(job, &err).await;
        }
        let progress = format!("retrying: {message}");
        self.transition(
            job,
            "state = 'queued', progress = 0, progress_message = ?, run_after = {RUN_AFTER}",
            &[&progress],
            Some(backoff),
            AttemptEnd {
                outcome: "failed",
                error: Some(message),
            },
            None,
        )
        .await
    }

    /// Gives an unfinished job back to the queue without counting the attempt (graceful
    /// shutdown); a job whose user asked to cancel it is cancelled instead.
    pub async fn release(&self, job: &Claimed) -> StoreResult<bool> {
        self.transition(
            job,
            "state = CASE WHEN cancel_requested = 1 THEN 'cancelled' ELSE 'queued' END, \
             finished_at = CASE WHEN cancel_requested = 1 THEN {NOW} ELSE NULL END, \
             attempt = MAX(attempt - 1, 0), progress = 0, progress_message = 'released at shutdown'",
            &[],
            None,
            AttemptEnd {
                outcome: "released",
                error: None,
            },
            None,
        )
        .await
    }

    /// The shared shape of a verdict: one transaction that updates the job only if `job`'s
    /// lease still holds (clearing the lease), writes `results` and closes the attempt's audit
    /// row. `set` is the transition's own `SET` list, with `{NOW}` and `{RUN_AFTER}` (bound
    /// from `backoff`) placeholders and `binds` for its `?`s in order.
    async fn transition(
        &self,
        job: &Claimed,
        set: &str,
        binds: &[&str],
        backoff: Option<RetryBackoff>,
        attempt: AttemptEnd<'_>,
        results: Option<&JobResults>,
    ) -> StoreResult<bool> {
        let set = set
            .replace("{NOW}", NOW)
            .replace("{RUN_AFTER}", RetryBackoff::RUN_AFTER);
        let sql = format!(
            "UPDATE jobs SET {set}, lease_owner = NULL, lease_until = NULL, updated_at = {NOW} \
             WHERE {HELD}"
        );
        let mut args = SqliteArguments::default();
        for b in binds {
            args.add(*b).map_err(sqlx::Error::Encode)?;
        }
        if let Some(backoff) = backoff {
            backoff.bind(&mut args, now_ms())?;
        }
        for v in [job.id.as_str(), job.owner.as_str()] {
            args.add(v).map_err(sqlx::Error::Encode)?;
        }
        args.add(job.attempt).map_err(sqlx::Error::Encode)?;
        let mut conn = self.write_connection().await?;
        let outcome = commit_transition(&mut conn, job, &sql, args, attempt, results).await;
        conn.settle(outcome)
    }

    /// Requeues (after the backoff), fails (after `max_attempts`) or cancels (if asked) up to
    /// `batch` running jobs whose lease has expired. Returns how many jobs it touched.
    pub async fn reap(&self, batch: u32, backoff: RetryBackoff) -> StoreResult<u64> {
        let mut conn = self.write_connection().await?;
        let outcome = commit_reap(&mut conn, batch, backoff).await;
        conn.settle(outcome)
    }
}

async fn claim_next(
    conn: &mut SqliteConnection,
    kinds: &[&str],
    owner: &str,
    lease_ms: i64,
) -> StoreResult<Option<Claimed>> {
    let kinds_json = serde_json::to_string(kinds).unwrap_or_else(|_| "[]".into());
    let now = now_ms();
    let mut tx = conn.begin().await?;
    let row = returning_at_most_one(
        sqlx::query(&format!(
            "UPDATE jobs SET state = 'running', attempt = attempt + 1, lease_owner = ?, lease_until = ?, \
                    started_at = COALESCE(started_at, {NOW}), updated_at = {NOW}, \
                    progress = CASE WHEN {RESUMED} THEN progress ELSE 0 END, \
                    progress_message = CASE WHEN {RESUMED} THEN progress_message ELSE 'started' END, \
                    error = NULL, run_after = NULL \
             WHERE seq = (SELECT seq FROM jobs WHERE state = 'queued' AND pending_parts = 0 \
                          AND kind IN (SELECT value FROM json_each(?)) \
                          AND (run_after IS NULL OR run_after <= ?) \
                          ORDER BY priority DESC, seq LIMIT 1) \
               AND state = 'queued' \
             RETURNING id, kind, request, attempt, max_attempts, request_id, cancel_requested, progress",
            RESUMED = RESUMED
        ))
        .bind(owner)
        .bind(now + lease_ms)
        .bind(kinds_json)
        .bind(now),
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
        cancel_requested: row.try_get("cancel_requested")?,
        progress: row.try_get("progress")?,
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

async fn commit_transition(
    conn: &mut SqliteConnection,
    job: &Claimed,
    sql: &str,
    args: SqliteArguments<'_>,
    attempt: AttemptEnd<'_>,
    results: Option<&JobResults>,
) -> StoreResult<bool> {
    let mut tx = conn.begin().await?;
    let updated = sqlx::query_with(sql, args)
        .execute(&mut *tx)
        .await?
        .rows_affected();
    if updated != 1 {
        tx.rollback().await?;
        return Ok(false);
    }
    if let Some(results) = results {
        results.write(&mut *tx, &job.id, job.attempt).await?;
    }
    end_optimisation_of_failed_part(&mut tx, &job.id).await?;
    sqlx::query(&format!(
        "UPDATE job_attempts SET finished_at = {NOW}, outcome = ?, error = ? WHERE job_id = ? AND attempt = ?"
    ))
    .bind(attempt.outcome)
    .bind(attempt.error)
    .bind(&job.id)
    .bind(job.attempt)
    .execute(&mut *tx)
    .await?;
    tx.commit().await?;
    Ok(true)
}

async fn commit_reap(
    conn: &mut SqliteConnection,
    batch: u32,
    backoff: RetryBackoff,
) -> StoreResult<u64> {
    let now = now_ms();
    let mut args = SqliteArguments::default();
    backoff.bind(&mut args, now)?;
    args.add(now).map_err(sqlx::Error::Encode)?;
    args.add(i64::from(batch.max(1)))
        .map_err(sqlx::Error::Encode)?;
    let sql = format!(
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
            run_after = CASE WHEN cancel_requested = 0 AND attempt < max_attempts \
                             THEN {run_after} ELSE NULL END, \
            lease_owner = NULL, lease_until = NULL, updated_at = {NOW} \
         WHERE seq IN (SELECT seq FROM jobs WHERE state = 'running' AND lease_until < ? \
                       ORDER BY lease_until LIMIT ?) \
         RETURNING id, attempt",
        run_after = RetryBackoff::RUN_AFTER
    );
    let mut tx = conn.begin().await?;
    let rows = returning(sqlx::query_with(&sql, args), &mut *tx).await?;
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
        end_optimisation_of_failed_part(&mut tx, &id).await?;
    }
    tx.commit().await?;
    Ok(rows.len() as u64)
}
