//! The `jobs` table on PostgreSQL: creation, lookup, listing and cancellation by users (the
//! statements of [`crate::store::jobs`]).

use sqlx::{FromRow, Row};

use super::Postgres;
use crate::store::jobs::{
    CancelOutcome, Enqueued, JobFilter, JobRow, JobState, NewJob, JOB_COLUMNS,
};
use crate::store::writes::returning_at_most_one;
use crate::store::{StoreError, StoreResult};

impl Postgres {
    pub async fn enqueue(&self, job: &NewJob<'_>) -> StoreResult<Enqueued> {
        self.observed(self.insert_job(job)).await
    }

    async fn insert_job(&self, job: &NewJob<'_>) -> StoreResult<Enqueued> {
        let id = uuid::Uuid::now_v7().to_string();
        let sql = format!(
            "INSERT INTO jobs (id, kind, state, priority, request, design_id, max_attempts, idempotency_key, \
                               created_at, updated_at, progress_message, request_id, submitted_by) \
             VALUES ($1, $2, 'queued', $3, $4, $5, $6, $7, wetclutch_now(), wetclutch_now(), 'queued', $8, $9) \
             ON CONFLICT (idempotency_key) DO NOTHING RETURNING {JOB_COLUMNS}"
        );
        let statement = sqlx::query(&sql)
            .bind(&id)
            .bind(job.kind)
            .bind(job.priority)
            .bind(job.request)
            .bind(job.design_id)
            .bind(job.max_attempts)
            .bind(job.idempotency_key)
            .bind(job.request_id)
            .bind(job.submitted_by);
        let row = returning_at_most_one(statement, &self.pool).await?;
        if let Some(row) = row {
            return Ok(Enqueued::Created(JobRow::from_row(&row)?));
        }
        let key = job
            .idempotency_key
            .ok_or_else(|| StoreError::Corrupt("insert ignored without a key".into()))?;
        let row = sqlx::query(&format!(
            "SELECT {JOB_COLUMNS}, request FROM jobs WHERE idempotency_key = $1"
        ))
        .bind(key)
        .fetch_one(&self.pool)
        .await?;
        let request: String = row.try_get("request")?;
        let existing = JobRow::from_row(&row)?;
        // A key names one submission of one submitter: another token's key is not replayed.
        if existing.kind == job.kind
            && request == job.request
            && existing.submitted_by.as_deref() == job.submitted_by
        {
            Ok(Enqueued::Replayed(existing))
        } else {
            Ok(Enqueued::KeyConflict(existing))
        }
    }

    pub async fn get_job(&self, id: &str) -> StoreResult<Option<JobRow>> {
        let row = sqlx::query(&format!(
            "SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1 AND parent_id IS NULL"
        ))
        .bind(id)
        .fetch_optional(&self.pool)
        .await?;
        Ok(row.as_ref().map(JobRow::from_row).transpose()?)
    }

    pub async fn get_job_request(&self, id: &str) -> StoreResult<Option<String>> {
        Ok(sqlx::query_scalar("SELECT request FROM jobs WHERE id = $1")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?)
    }

    pub async fn list_jobs(&self, f: &JobFilter<'_>) -> StoreResult<Vec<JobRow>> {
        let rows = sqlx::query(&format!(
            "SELECT {JOB_COLUMNS} FROM jobs WHERE seq < $1 AND parent_id IS NULL AND ($2::text IS NULL OR state = $2) \
                 AND ($3::text IS NULL OR kind = $3) AND ($5::text IS NULL OR submitted_by = $5) \
             ORDER BY seq DESC LIMIT $4"
        ))
        .bind(f.before_seq.unwrap_or(i64::MAX))
        .bind(f.state.map(JobState::as_str))
        .bind(f.kind)
        .bind(i64::from(f.limit))
        .bind(f.submitted_by)
        .fetch_all(&self.pool)
        .await?;
        Ok(rows
            .iter()
            .map(JobRow::from_row)
            .collect::<Result<_, _>>()?)
    }

    pub async fn cancel_job(&self, id: &str) -> StoreResult<CancelOutcome> {
        self.observed(self.cancel(id)).await
    }

    /// One transaction, so the outcome reported is the one committed.
    async fn cancel(&self, id: &str) -> StoreResult<CancelOutcome> {
        let mut tx = self.pool.begin().await?;
        // Parts before their optimisation, the order a part's verdict locks them in, so the
        // two never deadlock.
        sqlx::query(
            "SELECT 1 FROM jobs WHERE parent_id = $1 AND state IN ('queued', 'running') \
             ORDER BY seq FOR UPDATE",
        )
        .bind(id)
        .execute(&mut *tx)
        .await?;
        let sql = format!(
            "UPDATE jobs SET state = 'cancelled', cancel_requested = TRUE, finished_at = wetclutch_now(), \
                    updated_at = wetclutch_now(), progress_message = 'cancelled before it started' \
             WHERE id = $1 AND state = 'queued' AND parent_id IS NULL RETURNING {JOB_COLUMNS}"
        );
        let statement = sqlx::query(&sql).bind(id);
        let queued = returning_at_most_one(statement, &mut *tx).await?;
        let outcome = if let Some(row) = queued {
            CancelOutcome::Cancelled(JobRow::from_row(&row)?)
        } else {
            let running = returning_at_most_one(
                sqlx::query(&format!(
                    "UPDATE jobs SET cancel_requested = TRUE, updated_at = wetclutch_now() \
                 WHERE id = $1 AND state = 'running' AND parent_id IS NULL RETURNING {JOB_COLUMNS}"
                ))
                .bind(id),
                &mut *tx,
            )
            .await?;
            match running {
                Some(row) => CancelOutcome::Requested(JobRow::from_row(&row)?),
                None => {
                    let row = sqlx::query(&format!(
                        "SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1 AND parent_id IS NULL"
                    ))
                    .bind(id)
                    .fetch_optional(&mut *tx)
                    .await?;
                    match row {
                        Some(row) => CancelOutcome::AlreadyFinished(JobRow::from_row(&row)?),
                        None => CancelOutcome::NotFound,
                    }
                }
            }
        };
        if matches!(
            outcome,
            CancelOutcome::Cancelled(_) | CancelOutcome::Requested(_)
        ) {
            sqlx::query(
                "UPDATE jobs SET state = CASE WHEN state = 'queued' THEN 'cancelled' ELSE state END, \
                        finished_at = CASE WHEN state = 'queued' THEN wetclutch_now() ELSE finished_at END, \
                        cancel_requested = TRUE, updated_at = wetclutch_now() \
                 WHERE parent_id = $1 AND state IN ('queued', 'running')",
            )
            .bind(id)
            .execute(&mut *tx)
            .await?;
        }
        tx.commit().await?;
        Ok(outcome)
    }

    pub async fn count_jobs_by_state(&self) -> StoreResult<Vec<(String, i64)>> {
        let rows = sqlx::query(
            "SELECT state, COUNT(*) AS n FROM jobs WHERE parent_id IS NULL GROUP BY state",
        )
        .fetch_all(&self.pool)
        .await?;
        rows.iter()
            .map(|r| Ok((r.try_get("state")?, r.try_get("n")?)))
            .collect()
    }
}
