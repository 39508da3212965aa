//! The `jobs` table: one durable row per job of any kind (state machine
//! queued → running → succeeded | failed | cancelled). Claiming, leasing and the verdicts live
//! in [`super::queue`]; this module holds creation, lookup, listing and cancellation by users.

use serde::{Deserialize, Serialize};
use sqlx::FromRow;
use utoipa::ToSchema;

use super::error::{StoreError, StoreResult};
use super::statements::{
    binds, fetch_all, fetch_at_most_one, fetch_exactly_one, run, Statements, Transaction,
    Transactional, TOP_LEVEL,
};
use super::writes::WriteOutcome;
use crate::schema::{FieldError, JobKind};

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
    #[sqlx(try_from = "String")]
    pub kind: JobKind,
    #[sqlx(try_from = "String")]
    pub state: JobState,
    pub design_id: Option<String>,
    pub progress: f64,
    pub progress_message: String,
    #[sqlx(flatten)]
    pub progress_detail: ProgressDetail,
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
    "seq, id, kind, state, design_id, progress, progress_message, progress_stage, progress_step, \
     progress_of, progress_unit, progress_hypervolume, attempt, max_attempts, cancel_requested, error, \
     created_at, started_at, finished_at, updated_at, submitted_by";

/// The assignments that clear a job's [`ProgressDetail`]: every write that ends a run, or
/// puts the job back in the queue, says the job is no longer at any step.
pub(super) const NO_PROGRESS_DETAIL: &str = "progress_stage = NULL, progress_step = NULL, \
     progress_of = NULL, progress_unit = NULL, progress_hypervolume = NULL";

/// What a heartbeat stores of a running job's progress.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ProgressReport {
    /// Completed fraction in [0, 1].
    pub fraction: f64,
    /// What is running, for people.
    pub message: String,
    /// The message's parts as data.
    pub detail: ProgressDetail,
}

impl ProgressReport {
    /// A report that is only a fraction and a sentence.
    pub fn says(fraction: f64, message: impl Into<String>) -> Self {
        ProgressReport {
            fraction,
            message: message.into(),
            detail: ProgressDetail::default(),
        }
    }
}

/// A running job's progress as data, beside its sentence (`progress_message`), so that no
/// client parses the sentence: the stage it is in, the step it has reached of how many, and
/// figures of its kind (an optimisation's hypervolume). Each part is absent where the job does
/// not say; a job that is not running says none.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, FromRow, ToSchema)]
pub struct ProgressDetail {
    /// The stage of the run (an optimisation's `structure`, `profile` or `joint`; a
    /// calibration's `global` or `local`).
    #[sqlx(rename = "progress_stage")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stage: Option<String>,
    /// The count the current step has reached: a speed point, a generation, a design on the
    /// true model, an evaluation part.
    #[sqlx(rename = "progress_step")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<i64>,
    /// … out of this many.
    #[sqlx(rename = "progress_of")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub of: Option<i64>,
    /// What `step` counts: `speed_point`, `generation`, `design`, `part` (of a fanned-out
    /// batch), `fit` (a calibration's local fits), `sweep` (a tolerance study's sweeps) or
    /// `slice` (a drag map's (temperature, flow) slices).
    #[sqlx(rename = "progress_unit")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    /// The hypervolume of an optimisation's front after its last NSGA-II generation.
    #[sqlx(rename = "progress_hypervolume")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hypervolume: Option<f64>,
}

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
    pub kind: JobKind,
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
    pub kind: Option<JobKind>,
    pub submitted_by: Option<&'a str>,
    pub limit: u32,
    /// Exclusive upper bound on `seq` (the cursor); newest first.
    pub before_seq: Option<i64>,
}

/// A job row with its stored request, as an idempotent replay compares it.
#[derive(FromRow)]
struct JobWithRequest {
    #[sqlx(flatten)]
    job: JobRow,
    request: String,
}

/// Enqueues a job, or finds the one its idempotency key names.
pub(super) async fn enqueue(
    conn: &mut impl Transactional,
    job: &NewJob<'_>,
) -> StoreResult<Enqueued> {
    let id = uuid::Uuid::now_v7().to_string();
    let created: Option<JobRow> = fetch_at_most_one(
        conn,
        &format!(
            "INSERT INTO jobs (id, kind, state, priority, request, design_id, max_attempts, idempotency_key, \
                               created_at, updated_at, progress_message, request_id, submitted_by) \
             VALUES ($1, $2, 'queued', $3, $4, $5, $6, $7, {{now}}, {{now}}, 'queued', $8, $9) \
             ON CONFLICT (idempotency_key) DO NOTHING RETURNING {JOB_COLUMNS}"
        ),
        binds![
            &id,
            job.kind.as_str(),
            job.priority,
            job.request,
            job.design_id,
            job.max_attempts,
            job.idempotency_key,
            job.request_id,
            job.submitted_by,
        ],
    )
    .await?;
    if let Some(row) = created {
        return Ok(Enqueued::Created(row));
    }
    let key = job
        .idempotency_key
        .ok_or_else(|| StoreError::Corrupt("insert ignored without a key".into()))?;
    let JobWithRequest {
        job: existing,
        request,
    } = fetch_exactly_one(
        conn,
        &format!("SELECT {JOB_COLUMNS}, request FROM jobs WHERE idempotency_key = $1"),
        binds![key],
    )
    .await?;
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

/// A job users see (not an evaluation part).
pub(super) async fn get_job(conn: &mut impl Statements, id: &str) -> StoreResult<Option<JobRow>> {
    fetch_at_most_one(
        conn,
        &format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1 AND {TOP_LEVEL}"),
        binds![id],
    )
    .await
}

/// The stored request JSON of a job.
pub(super) async fn get_job_request(
    conn: &mut impl Transactional,
    id: &str,
) -> StoreResult<Option<String>> {
    let row: Option<(String,)> =
        fetch_at_most_one(conn, "SELECT request FROM jobs WHERE id = $1", binds![id]).await?;
    Ok(row.map(|(request,)| request))
}

/// Newest first.
pub(super) async fn list_jobs(
    conn: &mut impl Transactional,
    f: &JobFilter<'_>,
) -> StoreResult<Vec<JobRow>> {
    fetch_all(
        conn,
        &format!(
            "SELECT {JOB_COLUMNS} FROM jobs WHERE seq < $1 AND {TOP_LEVEL} \
                 AND ($2 IS NULL OR state = $2) AND ($3 IS NULL OR kind = $3) \
                 AND ($4 IS NULL OR submitted_by = $4) \
             ORDER BY seq DESC LIMIT $5"
        ),
        binds![
            f.before_seq.unwrap_or(i64::MAX),
            f.state.map(JobState::as_str),
            f.kind.map(JobKind::as_str),
            f.submitted_by,
            i64::from(f.limit),
        ],
    )
    .await
}

/// Cancels a queued job at once, or flags a running one for cooperative cancellation, with
/// its evaluation parts; one transaction, so the outcome reported is the one committed.
pub(super) async fn cancel_job(
    conn: &mut impl Transactional,
    id: &str,
) -> StoreResult<CancelOutcome> {
    let mut tx = conn.begin().await?;
    tx.lock_parts_of(id).await?;
    let queued: Option<JobRow> = fetch_at_most_one(
        &mut tx,
        &format!(
            "UPDATE jobs SET state = 'cancelled', cancel_requested = TRUE, finished_at = {{now}}, \
                    updated_at = {{now}}, progress_message = 'cancelled before it started', \
                    {NO_PROGRESS_DETAIL} \
             WHERE id = $1 AND state = 'queued' AND {TOP_LEVEL} RETURNING {JOB_COLUMNS}"
        ),
        binds![id],
    )
    .await?;
    let outcome = match queued {
        Some(row) => CancelOutcome::Cancelled(row),
        None => {
            let running: Option<JobRow> = fetch_at_most_one(
                &mut tx,
                &format!(
                    "UPDATE jobs SET cancel_requested = TRUE, updated_at = {{now}} \
                     WHERE id = $1 AND state = 'running' AND {TOP_LEVEL} RETURNING {JOB_COLUMNS}"
                ),
                binds![id],
            )
            .await?;
            match running {
                Some(row) => CancelOutcome::Requested(row),
                None => match get_job(&mut tx, id).await? {
                    Some(row) => CancelOutcome::AlreadyFinished(row),
                    None => CancelOutcome::NotFound,
                },
            }
        }
    };
    if outcome.changed() {
        run(
            &mut tx,
            "UPDATE jobs SET state = CASE WHEN state = 'queued' THEN 'cancelled' ELSE state END, \
                    finished_at = CASE WHEN state = 'queued' THEN {now} ELSE finished_at END, \
                    cancel_requested = TRUE, updated_at = {now} \
             WHERE parent_id = $1 AND state IN ('queued', 'running')",
            binds![id],
        )
        .await?;
    }
    tx.commit().await?;
    Ok(outcome)
}

/// Number of jobs per state (evaluation parts left out).
pub(super) async fn count_jobs_by_state(
    conn: &mut impl Transactional,
) -> StoreResult<Vec<(String, i64)>> {
    fetch_all(
        conn,
        &format!("SELECT state, COUNT(*) AS n FROM jobs WHERE {TOP_LEVEL} GROUP BY state"),
        &[],
    )
    .await
}
