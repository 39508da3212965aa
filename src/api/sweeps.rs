//! Sweep jobs: submission and results (JSON, CSV, SVG). A sweep's id is its job's id.

use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::Response;
use axum::Json;

use super::auth::Caller;
use super::blocking::run_blocking;
use super::download::{self, attachment};
use super::error::{ApiError, ApiResult, Problem};
use super::extract::ApiJson;
use super::submit::submit_on_design;
use super::succeeded::{find, no_results, stored_request, KindJob};
use super::views::{JobView, SweepView};
use super::AppState;
use crate::report::{csv::to_csv, plots::curve_svg, SweepReport};
use crate::schema::{DesignSource, JobKind, SweepJobRequest, SweepRequest};
use crate::store::jobs::JobState;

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
    caller: Caller,
    headers: HeaderMap,
    ApiJson(req): ApiJson<SweepRequest>,
) -> ApiResult<Response> {
    let source = DesignSource::from_fields(req.design.clone(), req.design_id.clone(), req.preset);
    submit_on_design(&state, &headers, &caller, source, |design| {
        req.clone().normalise(design)
    })
    .await
}

/// A sweep job's stored request and results, or why it has none to give.
pub(super) enum StoredSweepJob {
    /// No sweep job has the id.
    Missing,
    /// The job has not succeeded (yet).
    Unfinished(JobState),
    Done(Box<(SweepJobRequest, SweepReport)>),
}

/// The stored request and results of sweep job `id`. A succeeded sweep whose results are
/// missing or incomplete is a 409 saying why.
pub(super) async fn stored_sweep(state: &AppState, id: &str) -> ApiResult<StoredSweepJob> {
    match find(state, id, JobKind::Sweep).await? {
        KindJob::Missing => return Ok(StoredSweepJob::Missing),
        KindJob::Unfinished(job_state) => return Ok(StoredSweepJob::Unfinished(job_state)),
        KindJob::Succeeded(_) => {}
    }
    if let Some(problem) = state.store.sweep_results_problem(id).await? {
        return Err(ApiError::Conflict(format!("sweep `{id}`: {problem}")));
    }
    let report = state
        .store
        .get_sweep_report(id)
        .await?
        .ok_or_else(|| ApiError::Conflict(format!("sweep `{id}` has no stored results")))?;
    let request: SweepJobRequest = stored_request(state, id, JobKind::Sweep).await?;
    Ok(StoredSweepJob::Done(Box::new((request, report))))
}

/// Loads the results of a succeeded sweep job.
async fn load(state: &AppState, id: &str) -> ApiResult<(SweepJobRequest, SweepReport)> {
    match stored_sweep(state, id).await? {
        StoredSweepJob::Missing => Err(no_results(id, JobKind::Sweep, None)),
        StoredSweepJob::Unfinished(job_state) => {
            Err(no_results(id, JobKind::Sweep, Some(job_state)))
        }
        StoredSweepJob::Done(stored) => Ok(*stored),
    }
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
    Ok(attachment(
        "text/csv; charset=utf-8",
        &format!("sweep-{id}.csv"),
        to_csv(&report.points),
    ))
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
    let svg = run_blocking("rendering the curve", move || {
        curve_svg(&report.points, &report.summary, &title)
    })
    .await?
    .map_err(ApiError::Internal)?;
    Ok(download::svg(svg))
}
