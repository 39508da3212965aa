//! Submitting a job, the same way for every kind: resolve the body's design, normalise it into
//! the stored request, prepare it once on a blocking thread (validation, budget, the engine's
//! verdict: the path the worker takes too), then enqueue it, answering 202 with the job and its
//! `Location`. [`crate::store::Store::enqueue`] alone decides whether an `Idempotency-Key` was
//! seen before: with the same request the existing job is answered (`Idempotent-Replayed:
//! true`), with another request the key is a conflict.

use axum::http::{header, HeaderMap, HeaderName, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;

use super::auth::Caller;
use super::blocking::run_blocking;
use super::design_source::resolve;
use super::error::{ApiError, ApiResult};
use super::middleware::request_id;
use super::views::JobView;
use super::AppState;
use crate::schema::{DesignSource, DesignSpec, FieldError, JobRequest, ResolvedDesign};
use crate::store::jobs::{Enqueued, JobRow, NewJob};

pub const IDEMPOTENCY_KEY: &str = "idempotency-key";

/// The `Idempotency-Key` header, if present: 1 to 255 visible ASCII characters.
pub fn idempotency_key(headers: &HeaderMap) -> ApiResult<Option<String>> {
    let Some(v) = headers.get(IDEMPOTENCY_KEY) else {
        return Ok(None);
    };
    let key = v.to_str().ok().filter(|k| {
        !k.is_empty() && k.len() <= 255 && k.bytes().all(|b| (0x21..=0x7e).contains(&b))
    });
    match key {
        Some(k) => Ok(Some(k.to_string())),
        None => Err(ApiError::invalid_field(
            "Idempotency-Key",
            "must be 1 to 255 visible ASCII characters",
        )),
    }
}

/// The stored request of a body on its resolved design. When the design cannot be resolved
/// (two sources, an unknown id), the body's other errors are reported with it, so a client
/// sees every mistake at once.
pub async fn normalise<R: JobRequest>(
    state: &AppState,
    source: Result<DesignSource, Vec<FieldError>>,
    normalise: impl Fn(ResolvedDesign) -> R,
) -> ApiResult<R> {
    let resolved = match source {
        Ok(source) => resolve(state, source).await,
        Err(errors) => Err(ApiError::Invalid(errors)),
    };
    match resolved {
        Ok(design) => Ok(normalise(design)),
        Err(ApiError::Invalid(mut errors)) => {
            let reference = ResolvedDesign {
                design: DesignSpec::default(),
                design_id: None,
                preset: None,
            };
            errors.extend(normalise(reference).settings_errors());
            Err(ApiError::Invalid(errors))
        }
        Err(e) => Err(e),
    }
}

/// Queues the job that a body naming one design (`source`) normalises to: the
/// `Idempotency-Key` checked first, then [`normalise`] and [`submit`]. Every kind whose body has
/// `design`, `design_id` and `preset` submits this way.
pub async fn submit_on_design<R: JobRequest>(
    state: &AppState,
    headers: &HeaderMap,
    caller: &Caller,
    source: Result<DesignSource, Vec<FieldError>>,
    to_job: impl Fn(ResolvedDesign) -> R,
) -> ApiResult<Response> {
    let key = idempotency_key(headers)?;
    let job = normalise(state, source, to_job).await?;
    submit(state, headers, caller, key, job).await
}

/// Prepares `job` as its worker will and queues it under the idempotency `key` (see the
/// module's notes); `headers` give the request id the job keeps, `caller` its `submitted_by`.
pub async fn submit<R: JobRequest>(
    state: &AppState,
    headers: &HeaderMap,
    caller: &Caller,
    key: Option<String>,
    job: R,
) -> ApiResult<Response> {
    let request = serde_json::to_string(&job).map_err(|e| ApiError::Internal(e.to_string()))?;
    let prepared = job.clone();
    run_blocking("the engine", move || prepared.prepare().map(drop))
        .await?
        .map_err(ApiError::Invalid)?;
    let new = NewJob {
        kind: R::KIND,
        request: &request,
        design_id: job.design_id(),
        priority: 0,
        max_attempts: state.max_attempts,
        idempotency_key: key.as_deref(),
        request_id: request_id(headers),
        submitted_by: caller.submitter(),
    };
    let (row, replayed) = match state.store.enqueue(&new).await? {
        Enqueued::Created(row) => {
            state.notify.notify_one();
            (row, false)
        }
        Enqueued::Replayed(row) => (row, true),
        Enqueued::KeyConflict(_) => {
            return Err(ApiError::invalid_field(
                "Idempotency-Key",
                "was already used for a different request",
            ))
        }
    };
    Ok(accepted(&row, replayed))
}

/// 202 with the job, its `Location`, and `Idempotent-Replayed: true` for a replay.
fn accepted(row: &JobRow, replayed: bool) -> Response {
    let view = JobView::from(row);
    let mut resp = (StatusCode::ACCEPTED, Json(view)).into_response();
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/jobs/{}", row.id)) {
        resp.headers_mut().insert(header::LOCATION, v);
    }
    if replayed {
        resp.headers_mut().insert(
            HeaderName::from_static("idempotent-replayed"),
            HeaderValue::from_static("true"),
        );
    }
    resp
}
