//! Jobs of every kind: state, listing, cancellation and a Server-Sent Events stream.

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::Json;
use futures::Stream;
use serde::Deserialize;
use tokio_stream::wrappers::ReceiverStream;
use utoipa::IntoParams;

use super::error::{ApiError, ApiResult, Problem};
use super::extract::ApiQuery;
use super::views::{JobPage, JobView};
use super::{page_params, AppState};
use crate::store::jobs::{CancelOutcome, JobFilter, JobState};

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
    /// Job kind, e.g. `sweep`.
    pub kind: Option<String>,
    /// Page size, 1..=100 (default 20).
    #[param(value_type = Option<u32>, minimum = 1, maximum = 100)]
    pub limit: Option<String>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

/// Jobs, newest first, optionally filtered by state and kind.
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
    let job_state = match q.state.as_deref() {
        None | Some("") => None,
        Some(s) => match JobState::parse(s) {
            Some(st) => Some(st),
            None => {
                errors.push(crate::spec::FieldError::new(
                    "state",
                    "must be one of queued, running, succeeded, failed, cancelled",
                ));
                None
            }
        },
    };
    let kind = q.kind.as_deref().filter(|k| !k.is_empty());
    if let Some(k) = kind {
        if k.len() > 64 {
            errors.push(crate::spec::FieldError::new(
                "kind",
                "at most 64 characters",
            ));
        }
    }
    let page = page_params(q.limit.as_deref(), q.cursor.as_deref());
    let (limit, before) = match page {
        Ok(p) if errors.is_empty() => p,
        Ok(_) => return Err(ApiError::Invalid(errors)),
        Err(ApiError::Invalid(more)) => {
            errors.extend(more);
            return Err(ApiError::Invalid(errors));
        }
        Err(e) => return Err(e),
    };
    let filter = JobFilter {
        state: job_state,
        kind,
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
    Path(id): Path<String>,
) -> ApiResult<Response> {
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

/// Progress and state changes as Server-Sent Events (`event: state` / `event: progress`, data:
/// the job). The stream ends after the event of a terminal state.
#[utoipa::path(get, path = "/v1/jobs/{id}/events", tag = "jobs",
    params(("id" = String, Path, description = "Job id")),
    responses(
        (status = 200, description = "An event stream; each event's data is a JobView", content_type = "text/event-stream", body = String),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn job_events(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Sse<impl Stream<Item = Result<Event, Infallible>>>> {
    let first = state
        .store
        .get_job(&id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("job `{id}`")))?;
    let (tx, rx) = tokio::sync::mpsc::channel::<Result<Event, Infallible>>(16);
    let store = state.store.clone();
    let mut shutdown = state.shutdown.clone();
    let poll = state.events_poll;
    tokio::spawn(async move {
        let mut last = first;
        let to_event = |name: &str, row: &crate::store::jobs::JobRow| {
            let view = JobView::from(row);
            Event::default()
                .event(name)
                .id(row.updated_at.clone())
                .json_data(&view)
                .unwrap_or_else(|_| Event::default().comment("serialisation failed"))
        };
        if tx.send(Ok(to_event("state", &last))).await.is_err() || last.state.is_terminal() {
            return;
        }
        loop {
            tokio::select! {
                _ = tokio::time::sleep(poll) => {}
                _ = shutdown.wait_for(|s| *s) => return,
                _ = tx.closed() => return,
            }
            let row = match store.get_job(&id).await {
                Ok(Some(row)) => row,
                Ok(None) => return,
                Err(e) => {
                    tracing::warn!(error = %e, "events: job lookup failed");
                    continue;
                }
            };
            let name = if row.state != last.state {
                "state"
            } else if row.progress != last.progress
                || row.progress_message != last.progress_message
                || row.attempt != last.attempt
            {
                "progress"
            } else {
                continue;
            };
            let terminal = row.state.is_terminal();
            if tx.send(Ok(to_event(name, &row))).await.is_err() || terminal {
                return;
            }
            last = row;
        }
    });
    Ok(Sse::new(ReceiverStream::new(rx))
        .keep_alive(KeepAlive::new().interval(Duration::from_secs(15))))
}
