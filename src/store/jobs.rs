//! The `jobs` table: one durable row per job of any kind (state machine
//! queued → running → succeeded | failed | cancelled). Claiming, leasing and the verdicts live
//! in [`super::queue`]; this module holds creation, lookup, listing and cancellation by users.

use serde::{Deserialize, Serialize};
use sqlx::{Connection, FromRow, Row, SqliteConnection};
use utoipa::ToSchema;

use super::writes::{returning_at_most_one, WriteOutcome};
use super::{Sqlite, StoreError, StoreResult, NOW};
use crate::schema::FieldError;

/// Lifecycle state of a job.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobState {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobState {
    pub const ALL: [JobState; 5] = [
        JobState::Queued,
        JobState::Running,
        JobState::Succeeded,
        JobState::Failed,
        JobState::Cancelled,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Succeeded => "succeeded",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }

    pub fn parse(s: &str) -> Option<JobState> {
        JobState::ALL.into_iter().find(|st| st.as_str() == s)
    }

    /// Succeeded, failed or cancelled: the job will not change any more.
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            JobState::Succeeded | JobState::Failed | JobState::Cancelled
        )
    }
}

/// A `state` column holding none of [`JobState`]'s names.
#[derive(Debug, thiserror::Error)]
#[error("unknown job state {0:?}")]
pub struct UnknownJobState(String);

/// The `state` column is text on both backends.
impl TryFrom<String> for JobState {
    type Error = UnknownJobState;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        JobState::parse(&s).ok_or(UnknownJobState(s))
    }
}

/// A job as stored, without its request body.
#[derive(Debug, Clone, PartialEq, FromRow)]
pub struct JobRow {
    pub seq: i64,
    pub id: String,
    pub kind: String,
    #[sqlx(try_from = "String")]
    pub state: JobState,
    pub design_id: Option<String>,
    pub progress: f64,
    pub progress_message: String,
    pub attempt: i64,
    pub max_attempts: i64,
    pub cancel_requested: bool,
    /// JSON `{"message": …, "errors": [...]}` when the job failed.
    pub error: Option<String>,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub updated_at: String,
    /// The name of the token that submitted the job (`None` without a named token).
    pub submitted_by: Option<String>,
}

/// The columns of [`JobRow`].
pub(crate) const JOB_COLUMNS: &str =
    "seq, id, kind, state, design_id, progress, progress_message, attempt, \
     max_attempts, cancel_requested, error, created_at, started_at, finished_at, updated_at, \
     submitted_by";

/// The stored error of a failed job: a message and, for invalid input, the fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobError {
    pub message: String,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldError>,
}

impl JobError {
    /// An error without fields.
    pub fn message(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            errors: vec![],
        }
    }

    /// An invalid request: `message` and the offending fields.
    pub fn invalid(message: impl Into<String>, errors: Vec<FieldError>) -> Self {
        Self {
            message: message.into(),
            errors,
        }
    }

    /// The column's JSON.
    pub(super) fn to_json(&self) -> String {
        serde_json::to_string(self)
            .unwrap_or_else(|_| serde_json::json!({ "message": self.message }).to_string())
    }

    /// Reads the column; text that is not an error document (written by hand, or by an old
    /// version) is kept as the message.
    pub fn from_column(text: &str) -> Self {
        serde_json::from_str(text).unwrap_or_else(|_| JobError::message(text))
    }
}

/// A job to enqueue.
#[derive(Debug, Clone)]
pub struct NewJob<'a> {
    pub kind: &'a str,
    /// Normalised request JSON; for an idempotent replay it must equal the stored one.
    pub request: &'a str,
    pub design_id: Option<&'a str>,
    pub priority: i64,
    pub max_attempts: i64,
    pub idempotency_key: Option<&'a str>,
    /// The `x-request-id` of the submission, kept so the job's log lines can be linked to it.
    pub request_id: Option<&'a str>,
    /// The name of the submitting token, if it has one.
    pub submitted_by: Option<&'a str>,
}

/// What enqueueing did.
#[derive(Debug)]
pub enum Enqueued {
    Created(JobRow),
    /// The idempotency key was seen before with the same request: the existing job.
    Replayed(JobRow),
    /// The idempotency key was seen before with a different request.
    KeyConflict(JobRow),
}

impl WriteOutcome for Enqueued {
    fn changed(&self) -> bool {
        matches!(self, Enqueued::Created(_))
    }
}

/// What a cancellation request did.
#[derive(Debug)]
pub enum CancelOutcome {
    /// A queued job, now cancelled.
    Cancelled(JobRow),
    /// A running job, asked to stop; its worker ends it at the next speed point.
    Requested(JobRow),
    /// Already finished; nothing changed.
    AlreadyFinished(JobRow),
    NotFound,
}

impl WriteOutcome for CancelOutcome {
    fn changed(&self) -> bool {
        matches!(
            self,
            CancelOutcome::Cancelled(_) | CancelOutcome::Requested(_)
        )
    }
}

/// Filter and page of `GET /v1/jobs`.
#[derive(Debug, Clone, Default)]
pub struct JobFilter<'a> {
    pub state: Option<JobState>,
    pub kind: Option<&'a str>,
    pub submitted_by: Option<&'a str>,
    pub limit: u32,
    /// Exclusive upper bound on `seq` (the cursor); newest first.
    pub before_seq: Option<i64>,
}

impl Sqlite {
    pub async fn enqueue(&self, job: &NewJob<'_>) -> StoreResult<Enqueued> {
        self.observed(self.insert_job(job)).await
    }

    async fn insert_job(&self, job: &NewJob<'_>) -> StoreResult<Enqueued> {
        let id = uuid::Uuid::now_v7().to_string();
        let row = returning_at_most_one(
            sqlx::query(&format!(
                "INSERT INTO jobs (id, kind, state, priority, request, design_id, max_attempts, idempotency_key, \
                                   created_at, updated_at, progress_message, request_id, submitted_by) \
                 VALUES (?, ?, 'queued', ?, ?, ?, ?, ?, {NOW}, {NOW}, 'queued', ?, ?) \
                 ON CONFLICT (idempotency_key) DO NOTHING RETURNING {JOB_COLUMNS}"
            ))
            .bind(&id)
            .bind(job.kind)
            .bind(job.priority)
            .bind(job.request)
            .bind(job.design_id)
            .bind(job.max_attempts)
            .bind(job.idempotency_key)
            .bind(job.request_id)
            .bind(job.submitted_by),
            self.writer(),
        )
        .await?;
        if let Some(row) = row {
            return Ok(Enqueued::Created(JobRow::from_row(&row)?));
        }
        let key = job
            .idempotency_key
            .ok_or_else(|| StoreError::Corrupt("insert ignored without a key".into()))?;
        let row = sqlx::query(&format!(
            "SELECT {JOB_COLUMNS}, request FROM jobs WHERE idempotency_key = ?"
        ))
        .bind(key)
        .fetch_one(self.writer())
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
            "SELECT {JOB_COLUMNS} FROM jobs WHERE id = ? AND parent_id IS NULL"
        ))
        .bind(id)
        .fetch_optional(self.reader())
        .await?;
        Ok(row.as_ref().map(JobRow::from_row).transpose()?)
    }

    /// The stored request JSON of a job.
    pub async fn get_job_request(&self, id: &str) -> StoreResult<Option<String>> {
        Ok(sqlx::query_scalar("SELECT request FROM jobs WHERE id = ?")
            .bind(id)
            .fetch_optional(self.reader())
            .await?)
    }

    /// Newest first.
    pub async fn list_jobs(&self, f: &JobFilter<'_>) -> StoreResult<Vec<JobRow>> {
        let rows = sqlx::query(&format!(
            "SELECT {JOB_COLUMNS} FROM jobs WHERE seq < ? AND parent_id IS NULL \
                 AND (? IS NULL OR state = ?) AND (? IS NULL OR kind = ?) \
                 AND (? IS NULL OR submitted_by = ?) \
             ORDER BY seq DESC LIMIT ?"
        ))
        .bind(f.before_seq.unwrap_or(i64::MAX))
        .bind(f.state.map(JobState::as_str))
        .bind(f.state.map(JobState::as_str))
        .bind(f.kind)
        .bind(f.kind)
        .bind(f.submitted_by)
        .bind(f.submitted_by)
        .bind(i64::from(f.limit))
        .fetch_all(self.reader())
        .await?;
        Ok(rows
            .iter()
            .map(JobRow::from_row)
            .collect::<Result<_, _>>()?)
    }

    /// Cancels a queued job at once, or flags a running one for cooperative cancellation.
    pub async fn cancel_job(&self, id: &str) -> StoreResult<CancelOutcome> {
        let mut conn = self.write_connection().await?;
        let outcome = cancel(&mut conn, id).await;
        conn.settle(outcome)
    }
}

/// One transaction, so the outcome reported is the one committed.
async fn cancel(conn: &mut SqliteConnection, id: &str) -> StoreResult<CancelOutcome> {
    let mut tx = conn.begin().await?;
    let queued = returning_at_most_one(
            sqlx::query(&format!(
                "UPDATE jobs SET state = 'cancelled', cancel_requested = 1, finished_at = {NOW}, updated_at = {NOW}, \
                        progress_message = 'cancelled before it started' \
                 WHERE id = ? AND state = 'queued' AND parent_id IS NULL RETURNING {JOB_COLUMNS}"
            ))
            .bind(id),
            &mut *tx,
        )
        .await?;
    let outcome = if let Some(row) = queued {
        CancelOutcome::Cancelled(JobRow::from_row(&row)?)
    } else {
        let running = returning_at_most_one(
            sqlx::query(&format!(
                "UPDATE jobs SET cancel_requested = 1, updated_at = {NOW} \
                     WHERE id = ? AND state = 'running' AND parent_id IS NULL RETURNING {JOB_COLUMNS}"
            ))
            .bind(id),
            &mut *tx,
        )
        .await?;
        match running {
            Some(row) => CancelOutcome::Requested(JobRow::from_row(&row)?),
            None => {
                let row = sqlx::query(&format!(
                    "SELECT {JOB_COLUMNS} FROM jobs WHERE id = ? AND parent_id IS NULL"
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
        cancel_parts(&mut tx, id).await?;
    }
    tx.commit().await?;
    Ok(outcome)
}

/// Cancels the evaluation parts of an optimisation being cancelled: queued ones at once,
/// running ones at their worker's next check.
async fn cancel_parts(conn: &mut SqliteConnection, parent_id: &str) -> StoreResult<()> {
    sqlx::query(&format!(
        "UPDATE jobs SET state = CASE WHEN state = 'queued' THEN 'cancelled' ELSE state END, \
                finished_at = CASE WHEN state = 'queued' THEN {NOW} ELSE finished_at END, \
                cancel_requested = 1, updated_at = {NOW} \
         WHERE parent_id = ? AND state IN ('queued', 'running')"
    ))
    .bind(parent_id)
    .execute(conn)
    .await?;
    Ok(())
}

impl Sqlite {
    /// Number of jobs per state.
    pub async fn count_jobs_by_state(&self) -> StoreResult<Vec<(String, i64)>> {
        let rows = sqlx::query(
            "SELECT state, COUNT(*) AS n FROM jobs WHERE parent_id IS NULL GROUP BY state",
        )
        .fetch_all(self.reader())
        .await?;
        rows.iter()
            .map(|r| Ok((r.try_get("state")?, r.try_get("n")?)))
            .collect()
    }
}
