//! The one way a result route finds its job: the job of the route's kind with the path's id,
//! once it has succeeded; the request it ran, read back as the kind's type; and the one error
//! for a succeeded job whose stored results the store has lost.

use super::error::{ApiError, ApiResult};
use super::AppState;
use crate::schema::JobKind;
use crate::store::jobs::{JobRow, JobState};
use serde::de::DeserializeOwned;

/// A job of one kind, by id, as a result route sees it.
pub(super) enum KindJob {
    /// No job of the kind has the id.
    Missing,
    /// The job has not succeeded (yet).
    Unfinished(JobState),
    Succeeded(Box<JobRow>),
}

/// Job `id` if it is of `kind`.
pub(super) async fn find(state: &AppState, id: &str, kind: JobKind) -> ApiResult<KindJob> {
    Ok(match state.store.get_job(id).await? {
        Some(job) if job.kind == kind && job.state == JobState::Succeeded => {
            KindJob::Succeeded(Box::new(job))
        }
        Some(job) if job.kind == kind => KindJob::Unfinished(job.state),
        _ => KindJob::Missing,
    })
}

impl KindJob {
    /// The succeeded job: 404 if there is no job of `kind` with `id`, 409 naming its state
    /// until it has succeeded.
    pub(super) fn succeeded(self, id: &str, kind: JobKind) -> ApiResult<JobRow> {
        match self {
            KindJob::Missing => Err(no_results(id, kind, None)),
            KindJob::Unfinished(job_state) => Err(no_results(id, kind, Some(job_state))),
            KindJob::Succeeded(job) => Ok(*job),
        }
    }
}

/// Why there are no results of job `id` of `kind` to serve: 404 if there is no such job
/// (`state` is `None`), else 409 naming its state.
pub(super) fn no_results(id: &str, kind: JobKind, state: Option<JobState>) -> ApiError {
    match state {
        None => ApiError::NotFound(format!("{} `{id}`", kind.noun())),
        Some(state) => ApiError::Conflict(format!(
            "{} `{id}` is {}; its results exist once it has succeeded",
            kind.noun(),
            state.as_str()
        )),
    }
}

/// The succeeded job of `kind` with `id` (see [`KindJob::succeeded`]).
pub(super) async fn succeeded_job(state: &AppState, id: &str, kind: JobKind) -> ApiResult<JobRow> {
    find(state, id, kind).await?.succeeded(id, kind)
}

/// A succeeded job of `kind` whose stored results are not there: the job wrote them in the
/// transaction that made it succeed, so the store lost them, which is the server's fault (500).
pub(super) fn lost_results(id: &str, kind: JobKind) -> ApiError {
    ApiError::Internal(format!(
        "succeeded {} {id} has no stored results",
        kind.noun()
    ))
}

/// The request job `id` of `kind` ran, as stored, read as `R`. Every job stores its request
/// when it is submitted, so a missing or unreadable one is a 500 naming the kind.
pub(super) async fn stored_request<R: DeserializeOwned>(
    state: &AppState,
    id: &str,
    kind: JobKind,
) -> ApiResult<R> {
    let text = state
        .store
        .get_job_request(id)
        .await?
        .ok_or_else(|| lost_results(id, kind))?;
    serde_json::from_str(&text)
        .map_err(|e| ApiError::Internal(format!("{} request of `{id}`: {e}", kind.noun())))
}

/// [`stored_request`] for views that can do without it: `None` when the request is missing or
/// was stored by a version whose request this one cannot read.
pub(super) async fn readable_request<R: DeserializeOwned>(
    state: &AppState,
    id: &str,
) -> ApiResult<Option<R>> {
    let text = state.store.get_job_request(id).await?;
    Ok(text.and_then(|text| serde_json::from_str(&text).ok()))
}
