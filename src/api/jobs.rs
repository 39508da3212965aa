//! Jobs of every kind: state, listing, cancellation and a Server-Sent Events stream.

use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Deserialize;
use utoipa::IntoParams;

use super::auth::Caller;
use super::error::{ApiError, ApiResult, Problem};
use super::extract::ApiQuery;
use super::views::{JobPage, JobView};
use super::{page_after, submitted_by_param, AppState};
use crate::schema::JobKind;
use crate::store::deletion::JobDeletion;
use crate::store::jobs::{CancelOutcome, JobFilter, JobRow, JobState};

/// A job's state, progress, attempt, timestamps, error and links.
#[utoipa::path(get, path = "/v1/jobs/{id}", tag = "jobs",
    params(("id" = String, Path, description = "Job id")),
    responses(
        (status = 200, body = JobView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_job(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<JobView>> {
    let row = state
        .store
        .get_job(&id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("job `{id}`")))?;
    let row = super::integrity::checked(&state, row).await?;
    Ok(Json(JobView::from(&row)))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct JobListParams {
    /// Only jobs in this state.
    #[param(value_type = Option<JobState>)]
    pub state: Option<String>,
    /// Only jobs of this kind.
    #[param(value_type = Option<JobKind>)]
    pub kind: Option<String>,
    /// Page size, 1..=100 (default 20).
    #[param(value_type = Option<u32>, minimum = 1, maximum = 100)]
    pub limit: Option<String>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
    /// Only jobs submitted with the token of this name.
    #[param(pattern = r"^[A-Za-z0-9._-]{1,64}$")]
    pub submitted_by: Option<String>,
}

/// Jobs, newest first, optionally filtered by state, kind and submitter.
#[utoipa::path(get, path = "/v1/jobs", tag = "jobs", params(JobListParams),
    responses(
        (status = 200, body = JobPage),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 422, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn list_jobs(
    State(state): State<AppState>,
    ApiQuery(q): ApiQuery<JobListParams>,
) -> ApiResult<Json<JobPage>> {
    let mut errors = vec![];
    // An empty value is not one of the enum's: 422, as the document says.
    let job_state = match q.state.as_deref() {
        None => None,
        Some(s) => match JobState::parse(s) {
            Some(st) => Some(st),
            None => {
                errors.push(crate::schema::FieldError::new(
                    "state",
                    "must be one of queued, running, succeeded, failed, cancelled",
                ));
                None
            }
        },
    };
    let kind = match q.kind.as_deref() {
        None => None,
        Some(k) => match JobKind::parse_public(k) {
            Some(kind) => Some(kind),
            None => {
                let names: Vec<&str> = JobKind::PUBLIC.iter().map(|k| k.as_str()).collect();
                errors.push(crate::schema::FieldError::new(
                    "kind",
                    format!("must be one of {}", names.join(", ")),
                ));
                None
            }
        },
    };
    errors.extend(submitted_by_param(q.submitted_by.as_deref()).err());
    let (limit, before) = page_after(errors, q.limit.as_deref(), q.cursor.as_deref())?;
    let filter = JobFilter {
        state: job_state,
        kind,
        submitted_by: q.submitted_by.as_deref(),
        limit: limit + 1,
        before_seq: before,
    };
    let mut rows = state.store.list_jobs(&filter).await?;
    let next_cursor = if rows.len() > limit as usize {
        rows.truncate(limit as usize);
        rows.last().map(|r| r.seq.to_string())
    } else {
        None
    };
    Ok(Json(JobPage {
        items: rows.iter().map(JobView::from).collect(),
        next_cursor,
    }))
}

/// Cancels a job: a queued job at once (200), a running one at its next speed point (202).
/// The token that submitted the job may cancel it, and any `admin` token.
#[utoipa::path(post, path = "/v1/jobs/{id}/cancel", tag = "jobs",
    params(("id" = String, Path, description = "Job id")),
    responses(
        (status = 200, body = JobView, description = "Cancelled (or already cancelled)"),
        (status = 202, body = JobView, description = "Cancellation requested; the job stops at its next speed point"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json", description = "Already succeeded or failed"),
    ))]
pub async fn cancel_job(
    State(state): State<AppState>,
    caller: Caller,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let owner = owner_of(&state, &id).await?;
    caller.may_change(&format!("job `{id}`"), owner.as_deref())?;
    match state.store.cancel_job(&id).await? {
        CancelOutcome::Cancelled(row) => {
            Ok((StatusCode::OK, Json(JobView::from(&row))).into_response())
        }
        CancelOutcome::Requested(row) => {
            Ok((StatusCode::ACCEPTED, Json(JobView::from(&row))).into_response())
        }
        CancelOutcome::AlreadyFinished(row) if row.state == JobState::Cancelled => {
            Ok((StatusCode::OK, Json(JobView::from(&row))).into_response())
        }
        CancelOutcome::AlreadyFinished(row) => Err(ApiError::Conflict(format!(
            "job `{id}` already {}",
            row.state.as_str()
        ))),
        CancelOutcome::NotFound => Err(ApiError::NotFound(format!("job `{id}`"))),
    }
}

/// The token name a job records, or 404 for an unknown job.
async fn owner_of(state: &AppState, id: &str) -> ApiResult<Option<String>> {
    let row = state
        .store
        .get_job(id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("job `{id}`")))?;
    Ok(row.submitted_by)
}

/// Deletes a finished job with its results (the token that submitted it may, and any `admin`
/// token). A queued or running job is cancelled first (409), and an optimisation a stored
/// design was saved from stays while that design does (409 naming it).
#[utoipa::path(delete, path = "/v1/jobs/{id}", tag = "jobs",
    params(("id" = String, Path, description = "Job id")),
    responses(
        (status = 204, description = "Deleted, with its results"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json", description = "The job is queued or running, or a stored design was saved from it"),
    ))]
pub async fn delete_job(
    State(state): State<AppState>,
    caller: Caller,
    Path(id): Path<String>,
) -> ApiResult<StatusCode> {
    let owner = owner_of(&state, &id).await?;
    caller.may_change(&format!("job `{id}`"), owner.as_deref())?;
    match state.store.delete_job(&id).await? {
        JobDeletion::Deleted => Ok(StatusCode::NO_CONTENT),
        JobDeletion::NotFound => Err(ApiError::NotFound(format!("job `{id}`"))),
        JobDeletion::Unfinished(st) => Err(ApiError::Conflict(format!(
            "job `{id}` is {}; cancel it and delete it once it has stopped",
            st.as_str()
        ))),
        JobDeletion::SourceOf(design) => Err(ApiError::Conflict(format!(
            "the stored design `{design}` was saved from job `{id}`; delete that design first"
        ))),
    }
}

/// Progress and state changes as Server-Sent Events (`event: state` / `event: progress`, data:
/// the job; `id`: the job's `updated_at`). The stream ends after the event of a terminal
/// state. A reconnect whose `Last-Event-ID` is that final event is answered 204, which tells
/// a browser's `EventSource` to stop instead of receiving the final state again.
#[utoipa::path(get, path = "/v1/jobs/{id}/events", tag = "jobs",
    params(
        ("id" = String, Path, description = "Job id"),
        ("Last-Event-ID" = Option<String>, Header, description = "The `id` of the last event received (sent by an EventSource when it reconnects)"),
    ),
    responses(
        (status = 200, description = "An event stream; each event's data is a JobView", content_type = "text/event-stream", body = String),
        (status = 204, description = "The job has finished and `Last-Event-ID` is its final event: nothing more will come"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn job_events(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> ApiResult<Response> {
    let first = state
        .store
        .get_job(&id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("job `{id}`")))?;
    let last_seen = headers.get(LAST_EVENT_ID).and_then(|v| v.to_str().ok());
    if first.state.is_terminal() && last_seen == Some(first.updated_at.as_str()) {
        return Ok(StatusCode::NO_CONTENT.into_response());
    }
    let follow = Follow {
        rx: state.store.follow_job(first.clone(), state.events_poll),
        shutdown: state.shutdown.clone(),
        last: None,
        pending: Some(first),
    };
    let events = futures::stream::unfold(follow, |mut f| async move {
        let (name, row) = f.next().await?;
        Some((Ok::<_, Infallible>(to_event(name, &row)), f))
    });
    Ok(Sse::new(events)
        .keep_alive(KeepAlive::new().interval(Duration::from_secs(15)))
        .into_response())
}

/// The header an `EventSource` sends on reconnecting: the `id` of the last event it received.
const LAST_EVENT_ID: &str = "last-event-id";

/// One event stream: the rows of the store's change feed, turned into events.
struct Follow {
    rx: tokio::sync::watch::Receiver<Arc<JobRow>>,
    shutdown: tokio::sync::watch::Receiver<bool>,
    /// The row of the last event sent; `None` before the first.
    last: Option<JobRow>,
    /// The row of the first event, read by the handler.
    pending: Option<JobRow>,
}

impl Follow {
    /// The next event's name and row, or `None` when the stream ends: after a terminal
    /// state, when the job disappears, or at shutdown.
    async fn next(&mut self) -> Option<(&'static str, JobRow)> {
        if self.last.as_ref().is_some_and(|l| l.state.is_terminal()) {
            return None;
        }
        if let Some(first) = self.pending.take() {
            self.last = Some(first.clone());
            return Some(("state", first));
        }
        loop {
            tokio::select! {
                changed = self.rx.changed() => changed.ok()?,
                _ = self.shutdown.wait_for(|s| *s) => return None,
            }
            let row = JobRow::clone(&self.rx.borrow_and_update());
            let last = self.last.as_ref()?;
            let name = if row.state != last.state {
                "state"
            } else if row.progress != last.progress
                || row.progress_message != last.progress_message
                || row.progress_detail != last.progress_detail
                || row.attempt != last.attempt
            {
                "progress"
            } else {
                continue;
            };
            self.last = Some(row.clone());
            return Some((name, row));
        }
    }
}

fn to_event(name: &str, row: &JobRow) -> Event {
    Event::default()
        .event(name)
        .id(row.updated_at.clone())
        .json_data(JobView::from(row))
        .unwrap_or_else(|_| Event::default().comment("serialisation failed"))
}
