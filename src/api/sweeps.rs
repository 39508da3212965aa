//! Sweep jobs: submission and results (JSON, CSV, SVG). A sweep's id is its job's id.

use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderName, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;

use super::design_source::{engine_check, resolve, to_engine};
use super::error::{ApiError, ApiResult, Problem};
use super::extract::ApiJson;
use super::views::{JobView, SweepRequest, SweepView};
use super::AppState;
use crate::jobs::sweep::{SweepJobRequest, KIND};
use crate::report::{csv::to_csv, plots::curve_svg, SweepReport};
use crate::schema::SpeedSpec;
use crate::store::jobs::{Enqueued, JobState, NewJob};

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

/// Queues a sweep. Answers 202 with the job and `Location: /v1/jobs/{id}`; a repeated
/// `Idempotency-Key` with the same request answers with the existing job.
#[utoipa::path(post, path = "/v1/sweeps", tag = "sweeps", request_body = SweepRequest,
    params(("Idempotency-Key" = Option<String>, Header, description = "Repeat-safe submission key")),
    responses(
        (status = 202, body = JobView, headers(("Location" = String, description = "/v1/jobs/{id}"))),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 413, body = Problem, content_type = "application/problem+json"),
        (status = 415, body = Problem, content_type = "application/problem+json"),
        (status = 422, body = Problem, content_type = "application/problem+json"),
        (status = 503, body = Problem, content_type = "application/problem+json",
            description = "The database cannot take the job now (disk full, I/O errors, locked); nothing was queued",
            headers(("Retry-After" = String, description = "Seconds to wait before retrying"))),
    ))]
pub async fn create_sweep(
    State(state): State<AppState>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<SweepRequest>,
) -> ApiResult<Response> {
    let key = idempotency_key(&headers)?;
    let speeds = SpeedSpec::from_parts(
        req.from_rpm,
        req.to_rpm,
        req.step_rpm,
        req.speeds_rpm.as_deref(),
    );
    let points = speeds.as_ref().map_or(0, |s| s.speeds().len());
    let resolved = resolve(&state, req.design, req.design_id, req.preset).await;
    let design = resolved.and_then(|r| to_engine(&r.design).map(|d| (r, d)));
    let (resolved, engine_design) = match (design, speeds) {
        (Ok(d), Ok(_)) => d,
        (Err(ApiError::Invalid(mut errs)), Err(more)) => {
            errs.extend(more);
            return Err(ApiError::Invalid(errs));
        }
        (Ok(_), Err(errs)) => return Err(ApiError::Invalid(errs)),
        (Err(e), _) => return Err(e),
    };
    super::limits::check_grid_budget(&resolved.design, points)?;
    let stored = SweepJobRequest {
        preset: resolved.preset,
        design_id: resolved.design_id.clone(),
        design: resolved.design,
        from_rpm: req.from_rpm,
        to_rpm: req.to_rpm,
        step_rpm: req.step_rpm,
        speeds_rpm: req.speeds_rpm,
    };
    let request = serde_json::to_string(&stored).map_err(|e| ApiError::Internal(e.to_string()))?;
    if let Some(k) = &key {
        // A replay must not pay for the engine check again.
        if let Some(existing) = state.store.find_by_idempotency_key(k).await? {
            return replay(&state, existing, KIND, &request).await;
        }
    }
    engine_check(engine_design).await?;
    enqueue(
        &state,
        KIND,
        &request,
        resolved.design_id.as_deref(),
        key.as_deref(),
    )
    .await
}

/// Queues a job of `kind` for the normalised `request` and answers 202 with it and its
/// `Location`. A repeated Idempotency-Key returns the job it first created (checked again here,
/// atomically with the insert, for submissions that race); the same key with another request is
/// a conflict.
pub(crate) async fn enqueue(
    state: &AppState,
    kind: &'static str,
    request: &str,
    design_id: Option<&str>,
    key: Option<&str>,
) -> ApiResult<Response> {
    let new = NewJob {
        kind,
        request,
        design_id,
        priority: 0,
        max_attempts: state.max_attempts,
        idempotency_key: key,
    };
    let (row, replayed) = match state.store.enqueue(&new).await? {
        Enqueued::Created(row) => {
            state.notify.notify_one();
            (row, false)
        }
        Enqueued::Replayed(row) => (row, true),
        Enqueued::KeyConflict(_) => return Err(key_conflict()),
    };
    Ok(accepted(&row, replayed))
}

fn key_conflict() -> ApiError {
    ApiError::invalid_field(
        "Idempotency-Key",
        "was already used for a different request",
    )
}

pub(crate) async fn replay(
    state: &AppState,
    id: String,
    kind: &str,
    request: &str,
) -> ApiResult<Response> {
    let row = state
        .store
        .get_job(&id)
        .await?
        .ok_or_else(|| ApiError::Internal("idempotent job vanished".into()))?;
    let stored = state.store.get_job_request(&id).await?.unwrap_or_default();
    if row.kind != kind || stored != request {
        return Err(key_conflict());
    }
    Ok(accepted(&row, true))
}

fn accepted(row: &crate::store::jobs::JobRow, replayed: bool) -> Response {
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

/// Loads the results of a succeeded sweep job.
async fn load(state: &AppState, id: &str) -> ApiResult<(SweepJobRequest, SweepReport)> {
    let job = state
        .store
        .get_job(id)
        .await?
        .filter(|j| j.kind == KIND)
        .ok_or_else(|| ApiError::NotFound(format!("sweep `{id}`")))?;
    if job.state != JobState::Succeeded {
        return Err(ApiError::Conflict(format!(
            "sweep `{id}` is {}; results exist once it has succeeded",
            job.state.as_str()
        )));
    }
    if let Some(problem) = state.store.sweep_results_problem(id).await? {
        return Err(ApiError::Conflict(format!("sweep `{id}`: {problem}")));
    }
    let report = state
        .store
        .get_sweep_report(id)
        .await?
        .ok_or_else(|| ApiError::Conflict(format!("sweep `{id}` has no stored results")))?;
    let request = state.store.get_job_request(id).await?.unwrap_or_default();
    let request: SweepJobRequest = serde_json::from_str(&request)
        .map_err(|e| ApiError::Internal(format!("sweep request: {e}")))?;
    Ok((request, report))
}

/// A finished sweep: design, summary and points.
#[utoipa::path(get, path = "/v1/sweeps/{id}", tag = "sweeps",
    params(("id" = String, Path, description = "Sweep (job) id")),
    responses(
        (status = 200, body = SweepView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json", description = "Not finished (yet)"),
    ))]
pub async fn get_sweep(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<SweepView>> {
    let (req, report) = load(&state, &id).await?;
    Ok(Json(SweepView {
        id,
        design: req.design,
        design_id: req.design_id,
        preset: req.preset,
        summary: report.summary,
        points: report.points,
    }))
}

/// The curve as CSV (the header of `wetclutch sweep --format csv`).
#[utoipa::path(get, path = "/v1/sweeps/{id}/curve.csv", tag = "sweeps",
    params(("id" = String, Path, description = "Sweep (job) id")),
    responses(
        (status = 200, body = String, content_type = "text/csv"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_sweep_csv(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let (_, report) = load(&state, &id).await?;
    let disposition = format!("attachment; filename=\"sweep-{id}.csv\"");
    let mut resp = (
        [(header::CONTENT_TYPE, "text/csv; charset=utf-8")],
        to_csv(&report.points),
    )
        .into_response();
    if let Ok(v) = HeaderValue::from_str(&disposition) {
        resp.headers_mut().insert(header::CONTENT_DISPOSITION, v);
    }
    Ok(resp)
}

/// The curve as SVG: total, viscous and collision torque against speed, n_c marked.
#[utoipa::path(get, path = "/v1/sweeps/{id}/curve.svg", tag = "sweeps",
    params(("id" = String, Path, description = "Sweep (job) id")),
    responses(
        (status = 200, body = String, content_type = "image/svg+xml"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_sweep_svg(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let (_, report) = load(&state, &id).await?;
    let title = format!("Drag torque, sweep {}", &id[..id.len().min(13)]);
    let svg =
        tokio::task::spawn_blocking(move || curve_svg(&report.points, &report.summary, &title))
            .await
            .map_err(|e| ApiError::Internal(e.to_string()))?
            .map_err(ApiError::Internal)?;
    Ok(([(header::CONTENT_TYPE, "image/svg+xml")], svg).into_response())
}
