//! Tolerance-study jobs (issue 23, docs/model.md §10): submission, the results (the nominal
//! sweep, the statistics of each metric, the bands per speed, the Sobol' indices), the samples
//! table as CSV and the charts: the fan of the curve, `P_contact(n)` and the tornado of total
//! indices. A study's id is its job's id.

use std::collections::BTreeMap;

use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::Response;
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};

use super::auth::Caller;
use super::blocking::run_blocking;
use super::download::{attachment, svg};
use super::error::{ApiError, ApiResult, Problem};
use super::extract::{ApiJson, ApiQuery};
use super::submit::submit_on_design;
use super::succeeded::{lost_results, stored_request, succeeded_job};
use super::AppState;
use crate::report::plots::{contact_svg, fan_svg, tornado_svg};
use crate::report::tolerance_study::{
    MetricStatistics, Sensitivity, SensitivityIndices, SpeedBand, ToleranceStudyResult, METRICS,
};
use crate::report::SweepReport;
use crate::schema::tolerance_study::SamplingMethod;
use crate::schema::tolerances::DistributionSpec;
use crate::schema::{
    DesignSource, DesignSpec, FieldError, JobKind, Preset, ToleranceStudyJobRequest,
    ToleranceStudyRequestBody,
};

/// Queues a tolerance study. Answers 202 with the job and `Location: /v1/jobs/{id}`; a repeated
/// `Idempotency-Key` with the same request answers with the existing job. Progress (sweeps
/// done of the study's total) over `GET /v1/jobs/{id}/events`.
#[utoipa::path(post, path = "/v1/tolerance-studies", tag = "tolerance-studies",
    request_body = ToleranceStudyRequestBody,
    params(("Idempotency-Key" = Option<String>, Header, description = "Repeat-safe submission key")),
    responses(
        (status = 202, body = super::views::JobView, headers(("Location" = String, description = "/v1/jobs/{id}"))),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 413, body = Problem, content_type = "application/problem+json"),
        (status = 415, body = Problem, content_type = "application/problem+json"),
        (status = 422, body = Problem, content_type = "application/problem+json",
            description = "Invalid field: an unknown input, no inputs, a distribution's parameters, a distribution reaching outside its input's valid range, samples not a power of two with `sobol` or above 4096, a study above the speed-point budget, an invalid design or speeds"),
        (status = 503, body = Problem, content_type = "application/problem+json",
            description = "The database cannot take the job now (disk full, I/O errors, locked); nothing was queued",
            headers(("Retry-After" = String, description = "Seconds to wait before retrying"))),
    ))]
pub async fn create_tolerance_study(
    State(state): State<AppState>,
    caller: Caller,
    headers: HeaderMap,
    ApiJson(body): ApiJson<ToleranceStudyRequestBody>,
) -> ApiResult<Response> {
    let source =
        DesignSource::from_fields(body.design.clone(), body.design_id.clone(), body.preset);
    submit_on_design(&state, &headers, &caller, source, |design| {
        body.clone().normalise(design)
    })
    .await
}

/// Links to a study's artefacts.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ToleranceStudyLinks {
    #[serde(rename = "self")]
    pub self_: String,
    pub job: String,
    pub samples_csv: String,
    pub fan_svg: String,
    pub contact_svg: String,
    /// Only with sensitivity.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tornado_svg: Option<String>,
}

/// A finished tolerance study: its request (design, inputs, settings) and what it found.
// The result's fields one by one (destructured in `new`, so a field it adds fails to compile
// here), beside the request's.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ToleranceStudyView {
    pub id: String,
    pub design: DesignSpec,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    /// The inputs' distributions as requested.
    #[schema(value_type = BTreeMap<String, DistributionSpec>)]
    pub inputs: BTreeMap<String, DistributionSpec>,
    pub method: SamplingMethod,
    pub seed: u64,
    /// Samples the statistics and bands are taken over.
    pub samples: usize,
    /// Engine sweeps run, the nominal one and Saltelli's extra rows included.
    pub sweeps: usize,
    /// The input columns of the samples table.
    pub columns: Vec<String>,
    /// The nominal design's sweep: summary and points.
    pub nominal: SweepReport,
    /// Keyed by the sweep summary's metric names.
    #[schema(value_type = BTreeMap<String, MetricStatistics>)]
    pub statistics: BTreeMap<String, MetricStatistics>,
    pub bands: Vec<SpeedBand>,
    /// `sensitivity[metric][factor]`; null unless requested.
    #[schema(value_type = Option<BTreeMap<String, BTreeMap<String, SensitivityIndices>>>)]
    pub sensitivity: Option<Sensitivity>,
    pub links: ToleranceStudyLinks,
}

impl ToleranceStudyView {
    fn new(id: &str, request: ToleranceStudyJobRequest, result: ToleranceStudyResult) -> Self {
        let ToleranceStudyResult {
            samples,
            sweeps,
            columns,
            nominal,
            statistics,
            bands,
            sensitivity,
        } = result;
        let base = format!("/v1/tolerance-studies/{id}");
        let links = ToleranceStudyLinks {
            job: format!("/v1/jobs/{id}"),
            samples_csv: format!("{base}/samples.csv"),
            fan_svg: format!("{base}/fan.svg"),
            contact_svg: format!("{base}/contact.svg"),
            tornado_svg: sensitivity.as_ref().map(|_| format!("{base}/tornado.svg")),
            self_: base,
        };
        Self {
            id: id.to_string(),
            design: request.design,
            design_id: request.design_id,
            preset: request.preset,
            inputs: request.inputs,
            method: request.method,
            seed: request.seed,
            samples,
            sweeps,
            columns,
            nominal,
            statistics,
            bands,
            sensitivity,
            links,
        }
    }
}

/// The stored result of a succeeded study: 404 without such a study, 409 until it succeeded.
async fn load(state: &AppState, id: &str) -> ApiResult<ToleranceStudyResult> {
    succeeded_job(state, id, JobKind::ToleranceStudy).await?;
    state
        .store
        .get_tolerance_study_result(id)
        .await?
        .ok_or_else(|| lost_results(id, JobKind::ToleranceStudy))
}

/// A finished tolerance study: the nominal sweep; per metric (T_s and its rpm, T at the top
/// speed, mean power loss, first contact, sustained rubbing) mean, sd, min, max and
/// p05/p25/p50/p75/p95 with 90 % intervals, and P(no rubbing) for the rubbing speeds; per speed
/// the quantile bands of total, viscous and collision torque and `P_contact(n)`; with
/// sensitivity, first-order and total Sobol' indices per metric and factor.
#[utoipa::path(get, path = "/v1/tolerance-studies/{id}", tag = "tolerance-studies",
    params(("id" = String, Path, description = "Tolerance study (job) id")),
    responses(
        (status = 200, body = ToleranceStudyView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json", description = "Not succeeded (yet); the detail names the state"),
    ))]
pub async fn get_tolerance_study(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<ToleranceStudyView>> {
    let result = load(&state, &id).await?;
    let request: ToleranceStudyJobRequest =
        stored_request(&state, &id, JobKind::ToleranceStudy).await?;
    Ok(Json(ToleranceStudyView::new(&id, request, result)))
}

/// The samples table: `sample`, each input's column (its path, with its unit), then the
/// metrics; a rubbing speed that does not occur up to the top speed is an empty cell.
#[utoipa::path(get, path = "/v1/tolerance-studies/{id}/samples.csv", tag = "tolerance-studies",
    params(("id" = String, Path, description = "Tolerance study (job) id")),
    responses(
        (status = 200, body = String, content_type = "text/csv"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_samples_csv(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    succeeded_job(&state, &id, JobKind::ToleranceStudy).await?;
    let csv = state
        .store
        .get_tolerance_study_samples_csv(&id)
        .await?
        .ok_or_else(|| lost_results(&id, JobKind::ToleranceStudy))?;
    Ok(attachment(
        "text/csv; charset=utf-8",
        &format!("tolerance-study-{id}.csv"),
        csv,
    ))
}

/// The chart title's short name of a study.
fn short(id: &str) -> &str {
    &id[..id.len().min(13)]
}

/// The fan chart of the total torque: the p05–p95 and p25–p75 bands, the median and the
/// nominal curve against speed.
#[utoipa::path(get, path = "/v1/tolerance-studies/{id}/fan.svg", tag = "tolerance-studies",
    params(("id" = String, Path, description = "Tolerance study (job) id")),
    responses(
        (status = 200, body = String, content_type = "image/svg+xml"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_fan_svg(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let result = load(&state, &id).await?;
    let title = format!(
        "Drag torque over {} samples, study {}",
        result.samples,
        short(&id)
    );
    let body = run_blocking("rendering the fan chart", move || fan_svg(&result, &title))
        .await?
        .map_err(ApiError::Internal)?;
    Ok(svg(body))
}

/// `P_contact(n)`: the share of samples in contact at each sweep speed.
#[utoipa::path(get, path = "/v1/tolerance-studies/{id}/contact.svg", tag = "tolerance-studies",
    params(("id" = String, Path, description = "Tolerance study (job) id")),
    responses(
        (status = 200, body = String, content_type = "image/svg+xml"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_contact_svg(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let result = load(&state, &id).await?;
    let title = format!("Contact probability, study {}", short(&id));
    let body = run_blocking("rendering the contact chart", move || {
        contact_svg(&result, &title)
    })
    .await?
    .map_err(ApiError::Internal)?;
    Ok(svg(body))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct TornadoParams {
    /// The metric whose indices are drawn (default `peak_low_speed_torque_nm`): one of
    /// `peak_low_speed_torque_nm`, `peak_low_speed_rpm`, `torque_at_max_speed_nm`,
    /// `mean_power_loss_w`, `critical_rubbing_rpm`, `sustained_rubbing_rpm`.
    #[param(schema_with = metric_schema)]
    pub metric: Option<String>,
}

/// The metric names as the closed set they are (from [`METRICS`]), so that a client cannot
/// send one the route refuses.
fn metric_schema() -> utoipa::openapi::Object {
    utoipa::openapi::ObjectBuilder::new()
        .schema_type(utoipa::openapi::schema::Type::String)
        .enum_values(Some(METRICS))
        .build()
}

/// The tornado of one metric's total Sobol' indices, largest first, each with its 90 %
/// interval (only for a study run with sensitivity: otherwise 409).
#[utoipa::path(get, path = "/v1/tolerance-studies/{id}/tornado.svg", tag = "tolerance-studies",
    params(("id" = String, Path, description = "Tolerance study (job) id"), TornadoParams),
    responses(
        (status = 200, body = String, content_type = "image/svg+xml"),
        (status = 400, body = Problem, content_type = "application/problem+json", description = "A malformed query string (a repeated `metric`)"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json", description = "Not succeeded (yet), or run without sensitivity"),
        (status = 422, body = Problem, content_type = "application/problem+json", description = "An unknown metric"),
    ))]
pub async fn get_tornado_svg(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<TornadoParams>,
) -> ApiResult<Response> {
    let metric = q.metric.unwrap_or_else(|| METRICS[0].to_string());
    if !METRICS.contains(&metric.as_str()) {
        return Err(ApiError::Invalid(vec![FieldError::new(
            "metric",
            format!("unknown metric; the metrics are {}", METRICS.join(", ")),
        )]));
    }
    let result = load(&state, &id).await?;
    let Some(indices) = result.sensitivity.and_then(|mut s| s.remove(&metric)) else {
        return Err(ApiError::Conflict(format!(
            "tolerance study `{id}` was run without sensitivity: it has no Sobol' indices to draw (submit it with \"sensitivity\": true)"
        )));
    };
    let title = format!("Total Sobol' indices of {metric}, study {}", short(&id));
    let body = run_blocking("rendering the tornado", move || {
        tornado_svg(&indices, &title)
    })
    .await?
    .map_err(ApiError::Internal)?;
    Ok(svg(body))
}
