//! Optimisation jobs (docs/model.md §7): submission, the stored artefacts of every stage, and saving
//! a front design as a stored design. An optimisation's id is its job's id.

use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::Response;
use axum::Json;
use serde::Serialize;
use utoipa::ToSchema;

use super::artefacts::{
    self, ComparisonView, HistoryView, ParetoView, SamplesView, SensitivitiesView,
};
use super::auth::Caller;
use super::blocking::run_blocking;
use super::download::{self, attachment};
use super::error::{ApiError, ApiResult, Problem};
use super::extract::ApiJson;
use super::submit::{idempotency_key, normalise, submit};
use super::succeeded::{lost_results, readable_request, succeeded_job};
use super::views::DesignView;
use super::AppState;
use crate::report::pareto::OptimizationSummary;
use crate::schema::JobKind;
use crate::schema::{DesignSource, OptimizationJobRequest, OptimizationRequestBody};
use crate::store::designs::FrontDesignSource;
use crate::store::jobs::JobRow;
use crate::store::jobs::JobState;
use crate::store::optimizations::{RunArtefact, StageArtefact, StageRow};

/// Links to every artefact of an optimisation.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct OptimizationLinks {
    #[serde(rename = "self")]
    pub self_: String,
    pub job: String,
    pub samples: String,
    pub sensitivity: String,
    pub pareto: String,
    pub pareto_csv: String,
    pub pareto_svg: String,
    pub history: String,
    pub comparison: String,
    pub comparison_svg: String,
    /// POST here to save the knee as a stored design; null when the final stage has no
    /// feasible verified design.
    pub save_knee: Option<String>,
}

/// A finished optimisation: settings, per-stage summary with surrogate quality, the knee
/// design with its true metrics, the comparison in brief, and links to the full artefacts.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct OptimizationView {
    pub id: String,
    pub state: JobState,
    /// The request the run ran, as stored: its base design complete, where that came from
    /// (`preset` or `design_id`, neither for an inline design) and the settings with every
    /// default filled in. Absent only for a run stored by a version whose request this one
    /// cannot read.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub request: Option<OptimizationJobRequest>,
    #[serde(flatten)]
    pub summary: OptimizationSummary,
    pub links: OptimizationLinks,
}

/// Queues an optimisation. Answers 202 with the job and `Location: /v1/jobs/{id}`; a repeated
/// `Idempotency-Key` with the same request answers with the existing job.
#[utoipa::path(post, path = "/v1/optimizations", tag = "optimizations",
    request_body = OptimizationRequestBody,
    params(("Idempotency-Key" = Option<String>, Header, description = "Repeat-safe submission key")),
    responses(
        (status = 202, body = super::views::JobView, headers(("Location" = String, description = "/v1/jobs/{id}"))),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 413, body = Problem, content_type = "application/problem+json"),
        (status = 415, body = Problem, content_type = "application/problem+json"),
        (status = 422, body = Problem, content_type = "application/problem+json",
            description = crate::schema::optimization::limits_description()),
        (status = 503, body = Problem, content_type = "application/problem+json",
            description = "The database cannot take the job now (disk full, I/O errors, locked); nothing was queued",
            headers(("Retry-After" = String, description = "Seconds to wait before retrying"))),
    ))]
pub async fn create_optimization(
    State(state): State<AppState>,
    caller: Caller,
    headers: HeaderMap,
    ApiJson(req): ApiJson<OptimizationRequestBody>,
) -> ApiResult<Response> {
    let key = idempotency_key(&headers)?;
    let source = DesignSource::from_fields(req.design.clone(), req.design_id.clone(), req.preset);
    let job = normalise(&state, source, |design| req.clone().normalise(design)).await;
    // Fields the settings ignore in their context: a 422 before (or beside) the others.
    let body_errors: Vec<_> = req
        .direct_samples_error()
        .into_iter()
        .chain(req.tolerance_samples_errors())
        .collect();
    let job = match (job, body_errors.is_empty()) {
        (Ok(job), true) => job,
        (Ok(_), false) => return Err(ApiError::Invalid(body_errors)),
        (Err(ApiError::Invalid(errors)), false) => {
            return Err(ApiError::Invalid(
                body_errors.into_iter().chain(errors).collect(),
            ));
        }
        (Err(e), _) => return Err(e),
    };
    submit(&state, &headers, &caller, key, job).await
}

/// The job of a succeeded optimisation (see [`succeeded_job`]).
async fn succeeded(state: &AppState, id: &str) -> ApiResult<JobRow> {
    succeeded_job(state, id, JobKind::Optimization).await
}

async fn run_artefact(state: &AppState, id: &str, what: RunArtefact) -> ApiResult<String> {
    succeeded(state, id).await?;
    state
        .store
        .get_optimization_artefact(id, what)
        .await?
        .ok_or_else(|| lost_results(id, JobKind::Optimization))
}

async fn stages(state: &AppState, id: &str, what: StageArtefact) -> ApiResult<Vec<StageRow>> {
    succeeded(state, id).await?;
    let rows = state.store.get_optimization_stages(id, what).await?;
    if rows.is_empty() {
        return Err(lost_results(id, JobKind::Optimization));
    }
    Ok(rows)
}

fn links(id: &str) -> OptimizationLinks {
    let base = format!("/v1/optimizations/{id}");
    OptimizationLinks {
        job: format!("/v1/jobs/{id}"),
        samples: format!("{base}/samples"),
        sensitivity: format!("{base}/sensitivity"),
        pareto: format!("{base}/pareto"),
        pareto_csv: format!("{base}/pareto.csv"),
        pareto_svg: format!("{base}/pareto.svg"),
        history: format!("{base}/history"),
        comparison: format!("{base}/comparison"),
        comparison_svg: format!("{base}/comparison.svg"),
        save_knee: None,
        self_: base,
    }
}

/// Summary of a finished optimisation: per stage the front size, screened-out samples and
/// surrogate quality (cross-validated R², RMSE), the knee design with its variables and true
/// metrics, the comparison in brief, true-model evaluations spent, and links.
#[utoipa::path(get, path = "/v1/optimizations/{id}", tag = "optimizations",
    params(("id" = String, Path, description = "Optimisation (job) id")),
    responses(
        (status = 200, body = OptimizationView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json", description = "Not succeeded (yet); the detail names the state"),
    ))]
pub async fn get_optimization(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<OptimizationView>> {
    let job_state = succeeded(&state, &id).await?.state;
    let mut summary = state
        .store
        .get_optimization_summary(&id)
        .await?
        .ok_or_else(|| lost_results(&id, JobKind::Optimization))?;
    let hinted = summary.hint.iter_mut().flat_map(|h| h.violated.iter_mut());
    for name in summary.constraints.iter_mut().chain(hinted) {
        *name = artefacts::constraint_name(name);
    }
    let mut links = links(&id);
    links.save_knee = summary
        .knee
        .as_ref()
        .and_then(|k| k.index)
        .map(|k| format!("/v1/optimizations/{id}/pareto/{k}/design"));
    let request: Option<OptimizationJobRequest> = readable_request(&state, &id).await?;
    Ok(Json(OptimizationView {
        id,
        state: job_state,
        request,
        summary,
        links,
    }))
}

/// The Latin-hypercube samples of every stage with their true-model metrics (empty in direct
/// mode) and the number screened out by geometry.
#[utoipa::path(get, path = "/v1/optimizations/{id}/samples", tag = "optimizations",
    params(("id" = String, Path, description = "Optimisation (job) id")),
    responses(
        (status = 200, body = SamplesView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_samples(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<SamplesView>> {
    let rows = stages(&state, &id, StageArtefact::Samples).await?;
    let stages = rows
        .into_iter()
        .map(artefacts::samples)
        .collect::<Result<_, _>>()?;
    Ok(Json(SamplesView { id, stages }))
}

/// Sensitivity of each objective to each variable of every stage: standardised regression
/// coefficients and Spearman rank correlations (null in direct mode).
#[utoipa::path(get, path = "/v1/optimizations/{id}/sensitivity", tag = "optimizations",
    params(("id" = String, Path, description = "Optimisation (job) id")),
    responses(
        (status = 200, body = SensitivitiesView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_sensitivity(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<SensitivitiesView>> {
    let rows = stages(&state, &id, StageArtefact::Sensitivity).await?;
    let stages = rows
        .into_iter()
        .map(artefacts::sensitivity)
        .collect::<Result<_, _>>()?;
    Ok(Json(SensitivitiesView { id, stages }))
}

/// The verified Pareto front of every stage: variables, true metrics (objectives, constraints,
/// n_c, mean power loss), surrogate objectives and relative error (null in direct mode), rank
/// and crowding (null: infinite, an end of the front); plus the knee index, the hypervolume
/// reference and the island-GA optima of the scalarisations.
#[utoipa::path(get, path = "/v1/optimizations/{id}/pareto", tag = "optimizations",
    params(("id" = String, Path, description = "Optimisation (job) id")),
    responses(
        (status = 200, body = ParetoView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_pareto(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<ParetoView>> {
    let rows = stages(&state, &id, StageArtefact::Pareto).await?;
    let request: Option<OptimizationJobRequest> = readable_request(&state, &id).await?;
    let stages = rows
        .into_iter()
        .map(|row| artefacts::front(row, request.as_ref()))
        .collect::<Result<_, _>>()?;
    Ok(Json(ParetoView { id, stages }))
}

/// Per NSGA-II generation of every stage: evaluations, feasible designs, front size and
/// hypervolume.
#[utoipa::path(get, path = "/v1/optimizations/{id}/history", tag = "optimizations",
    params(("id" = String, Path, description = "Optimisation (job) id")),
    responses(
        (status = 200, body = HistoryView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_history(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<HistoryView>> {
    let rows = stages(&state, &id, StageArtefact::History).await?;
    let stages = rows
        .into_iter()
        .map(artefacts::history)
        .collect::<Result<_, _>>()?;
    Ok(Json(HistoryView { id, stages }))
}

/// The knee design's sweep against the base design, `radial`, `spiral70` and five random
/// feasible samples (paper Table 4, Figure 12): metrics, curves and the % change of the
/// optimum against each (null without an optimum).
#[utoipa::path(get, path = "/v1/optimizations/{id}/comparison", tag = "optimizations",
    params(("id" = String, Path, description = "Optimisation (job) id")),
    responses(
        (status = 200, body = ComparisonView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_comparison(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<ComparisonView>> {
    let text = run_artefact(&state, &id, RunArtefact::Comparison).await?;
    let comparison = artefacts::comparison(&text)?;
    Ok(Json(ComparisonView { id, comparison }))
}

/// Every stage's front as CSV, one row per design in the order of `/pareto`: stage, index, the
/// eight variables, true and surrogate T_s and T_high with relative errors (empty in direct
/// mode), constraint values, rank, crowding (`inf` at the ends), n_c (empty if none), mean
/// power loss, feasible.
#[utoipa::path(get, path = "/v1/optimizations/{id}/pareto.csv", tag = "optimizations",
    params(("id" = String, Path, description = "Optimisation (job) id")),
    responses(
        (status = 200, body = String, content_type = "text/csv"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_pareto_csv(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let csv = run_artefact(&state, &id, RunArtefact::ParetoCsv).await?;
    Ok(attachment(
        "text/csv; charset=utf-8",
        &format!("pareto-{id}.csv"),
        csv,
    ))
}

/// The final front as points (T_s against T_high) with the stage's feasible samples, `radial`,
/// `spiral70` and the knee marked.
#[utoipa::path(get, path = "/v1/optimizations/{id}/pareto.svg", tag = "optimizations",
    params(("id" = String, Path, description = "Optimisation (job) id")),
    responses(
        (status = 200, body = String, content_type = "image/svg+xml"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_pareto_svg(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let svg = run_artefact(&state, &id, RunArtefact::ParetoSvg).await?;
    Ok(download::svg(svg))
}

/// Total drag torque against speed of the optimum, `radial`, `spiral70` and the random
/// feasible designs.
#[utoipa::path(get, path = "/v1/optimizations/{id}/comparison.svg", tag = "optimizations",
    params(("id" = String, Path, description = "Optimisation (job) id")),
    responses(
        (status = 200, body = String, content_type = "image/svg+xml"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_comparison_svg(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let svg = run_artefact(&state, &id, RunArtefact::ComparisonSvg).await?;
    Ok(download::svg(svg))
}

/// Saves design `k` of the final stage's front (the base design with that groove) as a stored
/// design, which can then be swept with `POST /v1/sweeps {"design_id": …}`. Saving the same
/// front design again answers 200 with the design stored the first time.
#[utoipa::path(post, path = "/v1/optimizations/{id}/pareto/{k}/design", tag = "optimizations",
    params(
        ("id" = String, Path, description = "Optimisation (job) id"),
        ("k" = usize, Path, description = "Index in the final stage's front (0-based)"),
    ),
    responses(
        (status = 201, body = DesignView, description = "Stored now", headers(("Location" = String, description = "/v1/designs/{id}"))),
        (status = 200, body = DesignView, description = "Stored before: the same design", headers(("Location" = String, description = "/v1/designs/{id}"))),
        (status = 404, body = Problem, content_type = "application/problem+json", description = "No such optimisation, or k out of range"),
        (status = 409, body = Problem, content_type = "application/problem+json", description = "Not succeeded (yet), or the final stage's front is empty (outcome `no_feasible_design`)"),
    ))]
pub async fn save_front_design(
    State(state): State<AppState>,
    caller: Caller,
    Path((id, k)): Path<(String, String)>,
) -> ApiResult<(StatusCode, HeaderMap, Json<DesignView>)> {
    let rows = stages(&state, &id, StageArtefact::Pareto).await?;
    let last = rows
        .into_iter()
        .last()
        .ok_or_else(|| lost_results(&id, JobKind::Optimization))?;
    let stage = last.name.clone();
    let request: Option<OptimizationJobRequest> = readable_request(&state, &id).await?;
    // The design served in `/pareto`, read the same way.
    let front = artefacts::front(last, request.as_ref())?.pareto;
    if front.is_empty() {
        return Err(ApiError::Conflict(format!(
            "the front of stage {stage} of optimisation `{id}` is empty: no verified design met \
             every constraint (outcome no_feasible_design), so there is no front design to save; \
             the summary's hint is the least-violating design"
        )));
    }
    let out_of_range = || ApiError::NotFound(format!("front design `{k}` of optimisation `{id}`"));
    let index: usize = k.parse().map_err(|_| out_of_range())?;
    let entry = front.into_iter().nth(index).ok_or_else(out_of_range)?;
    let design = entry
        .design
        .ok_or_else(|| lost_results(&id, JobKind::Optimization))?;
    let checked = design.clone();
    run_blocking("the engine", move || checked.checked_engine_design())
        .await?
        .map_err(ApiError::Invalid)?;
    let name = format!("optimisation {id} front design {index}");
    let source = FrontDesignSource { job_id: &id, index };
    let saved = state
        .store
        .save_front_design(&name, &design, source, caller.submitter())
        .await?;
    let mut headers = HeaderMap::new();
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/designs/{}", saved.row.id)) {
        headers.insert(header::LOCATION, v);
    }
    let status = if saved.created {
        StatusCode::CREATED
    } else {
        StatusCode::OK
    };
    Ok((status, headers, Json(saved.row.into())))
}
