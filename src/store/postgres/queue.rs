//! The job queue's transitions on PostgreSQL (the statements of [`crate::store::queue`], whose
//! documentation states what each one guarantees; the guarantees are the same here).

use sqlx::{PgConnection, Row};

use super::fan_out::end_optimisation_of_failed_part;
use super::Postgres;
use crate::store::jobs::JobError;
use crate::store::queue::RESUMED;
use crate::store::queue::{AttemptEnd, Beat, Claimed, JobResults, RetryBackoff};
use crate::store::writes::returning_at_most_one;
use crate::store::{advisory_locks, StoreResult};

/// The lease predicate of every write a worker makes to its running job. Binds $1 id, $2 owner,
/// $3 attempt; a transition's own binds start at $4.
const HELD: &str = "id = $1 AND state = 'running' AND lease_owner = $2 AND attempt = $3";

/// What a heartbeat reads back: the user asked to cancel the job, or the job is a part whose
/// optimisation has ended (failed or cancelled), so its evaluation is no longer wanted.
const CANCEL_ASKED: &str =
    "cancel_requested OR EXISTS (SELECT 1 FROM jobs p WHERE p.id = jobs.parent_id \
     AND p.state IN ('failed', 'cancelled'))";

/// The earliest claim time [Unix ms] of a job requeued after its `attempt`-th attempt: the
/// backoff `first` doubling per attempt, at most `max`, from the database server's clock (as
/// every lease time here is, so nodes whose clocks disagree still agree on leases). `first`
/// and `max` are the binds `$<k>` and `$<k+1>`.
fn run_after(k: usize) -> String {
    format!(
        "wetclutch_now_ms() + LEAST(${k} * (1::bigint << LEAST(GREATEST(attempt - 1, 0), 30)::int), ${})",
        k + 1
    )
}

impl Postgres {
    pub async fn claim(
        &self,
        kinds: &[&str],
        owner: &str,
        lease_ms: i64,
    ) -> StoreResult<Option<Claimed>> {
        self.observed(self.claim_next(kinds, owner, lease_ms)).await
    }

    async fn claim_next(
        &self,
        kinds: &[&str],
        owner: &str,
        lease_ms: i64,
    ) -> StoreResult<Option<Claimed>> {
        let kinds: Vec<String> = kinds.iter().map(|k| k.to_string()).collect();
        let mut tx = self.pool.begin().await?;
        let sql = format!(
            "WITH next AS ( \
                 SELECT seq FROM jobs WHERE state = 'queued' AND pending_parts = 0 AND kind = ANY($3) \
                   AND (run_after IS NULL OR run_after <= wetclutch_now_ms()) \
                 ORDER BY priority DESC, seq LIMIT 1 FOR UPDATE SKIP LOCKED) \
             UPDATE jobs SET state = 'running', attempt = attempt + 1, lease_owner = $1, \
                    lease_until = wetclutch_now_ms() + $2, \
                    started_at = COALESCE(started_at, wetclutch_now()), updated_at = wetclutch_now(), \
                    progress = CASE WHEN {RESUMED} THEN progress ELSE 0 END, \
                    progress_message = CASE WHEN {RESUMED} THEN progress_message ELSE 'started' END, \
                    error = NULL, run_after = NULL \
             FROM next WHERE jobs.seq = next.seq AND jobs.state = 'queued' \
             RETURNING id, kind, request, attempt, max_attempts, request_id, cancel_requested, progress"
        );
        let statement = sqlx::query(&sql).bind(owner).bind(lease_ms).bind(&kinds);
        let row = returning_at_most_one(statement, &mut *tx).await?;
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
        sqlx::query(
            "INSERT INTO job_attempts (job_id, attempt, worker, started_at) VALUES ($1, $2, $3, wetclutch_now()) \
             ON CONFLICT (job_id, attempt) DO UPDATE SET worker = excluded.worker, started_at = excluded.started_at, \
                 finished_at = NULL, outcome = NULL, error = NULL",
        )
        .bind(&claimed.id)
        .bind(claimed.attempt)
        .bind(owner)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(Some(claimed))
    }

    pub async fn heartbeat(
        &self,
        job: &Claimed,
        lease_ms: i64,
        fraction: f64,
        message: &str,
    ) -> StoreResult<Beat> {
        let sql = format!(
            "UPDATE jobs SET lease_until = wetclutch_now_ms() + $4, progress = $5, \
                    progress_message = $6, updated_at = wetclutch_now() \
             WHERE {HELD} RETURNING {CANCEL_ASKED} AS cancel"
        );
        let statement = sqlx::query(&sql)
            .bind(&job.id)
            .bind(&job.owner)
            .bind(job.attempt)
            .bind(lease_ms)
            .bind(fraction)
            .bind(message);
        let row = self
            .observed(returning_at_most_one(statement, &self.pool))
            .await?;
        Ok(match row {
            Some(r) => Beat::Held {
                cancel: r.try_get::<bool, _>("cancel")?,
            },
            None => Beat::Lost,
        })
    }

    pub async fn succeed(&self, job: &Claimed, results: &JobResults) -> StoreResult<bool> {
        self.transition(
            job,
            Verdict {
                set: "state = 'succeeded', progress = 1, progress_message = 'done', error = NULL, \
                      finished_at = wetclutch_now()",
                text: None,
                backoff: None,
                attempt: AttemptEnd {
                    outcome: "succeeded",
                    error: None,
                },
                results: Some(results),
            },
        )
        .await
    }

    pub async fn fail(&self, job: &Claimed, error: &JobError) -> StoreResult<bool> {
        let json = error.to_json();
        self.transition(
            job,
            Verdict {
                set: "state = 'failed', progress_message = 'failed', error = $4, \
                      finished_at = wetclutch_now()",
                text: Some(&json),
                backoff: None,
                attempt: AttemptEnd {
                    outcome: "failed",
                    error: Some(&json),
                },
                results: None,
            },
        )
        .await
    }

    pub async fn cancel_running(&self, job: &Claimed) -> StoreResult<bool> {
        self.transition(
            job,
            Verdict {
                set: "state = 'cancelled', progress_message = 'cancelled while running', \
                      error = NULL, finished_at = wetclutch_now()",
                text: None,
                backoff: None,
                attempt: AttemptEnd {
                    outcome: "cancelled",
                    error: None,
                },
                results: None,
            },
        )
        .await
    }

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
        let set = format!(
            "state = 'queued', progress = 0, progress_message = $4, run_after = {}",
            run_after(5)
        );
        self.transition(
            job,
            Verdict {
                set: &set,
                text: Some(&progress),
                backoff: Some(backoff),
                attempt: AttemptEnd {
                    outcome: "failed",
                    error: Some(message),
                },
                results: None,
            },
        )
        .await
    }

    pub async fn release(&self, job: &Claimed) -> StoreResult<bool> {
        self.transition(
            job,
            Verdict {
                set: "state = CASE WHEN cancel_requested THEN 'cancelled' ELSE 'queued' END, \
                      finished_at = CASE WHEN cancel_requested THEN wetclutch_now() ELSE NULL END, \
                      attempt = GREATEST(attempt - 1, 0), progress = 0, \
                      progress_message = 'released at shutdown'",
                text: None,
                backoff: None,
                attempt: AttemptEnd {
                    outcome: "released",
                    error: None,
                },
                results: None,
            },
        )
        .await
    }

    /// One transaction that updates the job only if `job`'s lease still holds (clearing the
    /// lease), writes the verdict's results and closes the attempt's audit row.
    async fn transition(&self, job: &Claimed, verdict: Verdict<'_>) -> StoreResult<bool> {
        self.observed(async {
            let mut tx = self.pool.begin().await?;
            let ok = commit_transition(&mut tx, job, &verdict).await?;
            if ok {
                tx.commit().await?;
            } else {
                tx.rollback().await?;
            }
            Ok(ok)
        })
        .await
    }

    pub async fn reap(&self, batch: u32, backoff: RetryBackoff) -> StoreResult<u64> {
        self.observed(async {
            let mut tx = self.pool.begin().await?;
            if !super::maintenance::lead(&mut tx, advisory_locks::RESCUER).await? {
                tx.rollback().await?;
                return Ok(0);
            }
            let reaped = reap_expired(&mut tx, batch, backoff).await?;
            tx.commit().await?;
            Ok(reaped)
        })
        .await
    }
}

/// A verdict: its `SET` list (binds from $4: `text`, then the backoff's first and max as $5,
/// $6), the results
/// it writes and how it closes the attempt.
struct Verdict<'a> {
    set: &'a str,
    text: Option<&'a str>,
    backoff: Option<RetryBackoff>,
    attempt: AttemptEnd<'a>,
    results: Option<&'a JobResults>,
}

/// The statements of a verdict inside the caller's transaction; false if the lease is gone
/// (nothing is written then, and the caller rolls back).
async fn commit_transition(
    conn: &mut PgConnection,
    job: &Claimed,
    verdict: &Verdict<'_>,
) -> StoreResult<bool> {
    let sql = format!(
        "UPDATE jobs SET {}, lease_owner = NULL, lease_until = NULL, updated_at = wetclutch_now() \
         WHERE {HELD}",
        verdict.set
    );
    let mut query = sqlx::query(&sql)
        .bind(&job.id)
        .bind(&job.owner)
        .bind(job.attempt);
    if let Some(text) = verdict.text {
        query = query.bind(text);
    }
    if let Some(backoff) = verdict.backoff {
        let [_, first, max] = backoff.binds(0);
        query = query.bind(first).bind(max);
    }
    if query.execute(&mut *conn).await?.rows_affected() != 1 {
        return Ok(false);
    }
    if let Some(results) = verdict.results {
        results.write(&mut *conn, &job.id, job.attempt).await?;
    }
    end_optimisation_of_failed_part(conn, &job.id).await?;
    sqlx::query(
        "UPDATE job_attempts SET finished_at = wetclutch_now(), outcome = $1, error = $2 \
         WHERE job_id = $3 AND attempt = $4",
    )
    .bind(verdict.attempt.outcome)
    .bind(verdict.attempt.error)
    .bind(&job.id)
    .bind(job.attempt)
    .execute(&mut *conn)
    .await?;
    Ok(true)
}

/// Expired leases back to the queue (after the backoff), failed after `max_attempts`, or
/// cancelled if asked, up to `batch` of them, each with its attempt closed as expired.
async fn reap_expired(
    conn: &mut PgConnection,
    batch: u32,
    backoff: RetryBackoff,
) -> StoreResult<u64> {
    let [_, first, max] = backoff.binds(0);
    let rows = sqlx::query(&format!(
        "WITH expired AS ( \
             SELECT seq FROM jobs WHERE state = 'running' AND lease_until < wetclutch_now_ms() \
             ORDER BY lease_until LIMIT $1 FOR UPDATE SKIP LOCKED) \
         UPDATE jobs SET \
            state = CASE WHEN cancel_requested THEN 'cancelled' \
                         WHEN attempt >= max_attempts THEN 'failed' ELSE 'queued' END, \
            error = CASE WHEN NOT cancel_requested AND attempt >= max_attempts \
                         THEN json_build_object('message', 'the lease expired on each of ' || attempt \
                              || ' attempts (the worker stopped responding, or the database refused its writes)')::text \
                         ELSE error END, \
            finished_at = CASE WHEN cancel_requested OR attempt >= max_attempts THEN wetclutch_now() ELSE NULL END, \
            progress_message = CASE WHEN cancel_requested THEN 'cancelled' \
                                    WHEN attempt >= max_attempts THEN 'failed' \
                                    ELSE 'requeued after an expired lease' END, \
            run_after = CASE WHEN NOT cancel_requested AND attempt < max_attempts \
                             THEN {} ELSE NULL END, \
            lease_owner = NULL, lease_until = NULL, updated_at = wetclutch_now() \
         FROM expired WHERE jobs.seq = expired.seq \
         RETURNING id, attempt",
        run_after(2)
    ))
    .bind(i64::from(batch.max(1)))
    .bind(first)
    .bind(max)
    .fetch_all(&mut *conn)
    .await?;
    for r in &rows {
        let id: String = r.try_get("id")?;
        sqlx::query(
            "UPDATE job_attempts SET finished_at = wetclutch_now(), outcome = 'expired' \
             WHERE job_id = $1 AND attempt = $2 AND finished_at IS NULL",
        )
        .bind(&id)
        .bind(r.try_get::<i64, _>("attempt")?)
        .execute(&mut *conn)
        .await?;
        end_optimisation_of_failed_part(conn, &id).await?;
    }
    Ok(rows.len() as u64)
}
