//! Calibration jobs (issue 15): submission, the fitted coefficients with their uncertainty,
//! the fitted curves against the measurements (CSV, SVG), and saving a design with the fitted
//! coefficients. A calibration's id is its job's id.

use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::Response;
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::openapi::schema::{Object, Schema};
use utoipa::openapi::RefOr;
use utoipa::ToSchema;
use wetclutch_calibrate::{
    CalibrationResult, Candidate, Convergence, ExperimentFit, FittedParameter, JacobianDiagnostics,
    LocalFitRecord, ResidualSummary, Warning,
};

use super::auth::Caller;
use super::blocking::run_blocking;
use super::design_source::resolve;
use super::download::{self, attachment};
use super::error::{ApiError, ApiResult, Problem};
use super::extract::ApiJson;
use super::submit::{idempotency_key, submit};
use super::succeeded::{lost_results, stored_request, succeeded_job};
use super::views::DesignView;
use super::AppState;
use crate::schema::calibration::fitted_design_spec;
use crate::schema::{
    CalibrationJobRequest, CalibrationRequestBody, DesignSource, DesignSpec, FieldError, JobKind,
    JobRequest, Preset, ResolvedDesign,
};
use crate::store::calibrations::CalibrationArtefact;

/// Queues a calibration. Answers 202 with the job and `Location: /v1/jobs/{id}`; a repeated
/// `Idempotency-Key` with the same request answers with the existing job. Progress (stage and
/// engine evaluations) over `GET /v1/jobs/{id}/events`.
#[utoipa::path(post, path = "/v1/calibrations", tag = "calibrations",
    request_body = CalibrationRequestBody,
    params(("Idempotency-Key" = Option<String>, Header, description = "Repeat-safe submission key")),
    responses(
        (status = 202, body = super::views::JobView, headers(("Location" = String, description = "/v1/jobs/{id}"))),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 413, body = Problem, content_type = "application/problem+json"),
        (status = 415, body = Problem, content_type = "application/problem+json"),
        (status = 422, body = Problem, content_type = "application/problem+json",
            description = "Invalid field (fewer points than parameters + 1, a non-positive or non-finite speed, a negative or non-finite torque, a repeated speed, an unknown or repeated parameter, bounds that exclude the start, no experiments, an invalid design) or a budget limit exceeded"),
        (status = 503, body = Problem, content_type = "application/problem+json",
            description = "The database cannot take the job now (disk full, I/O errors, locked); nothing was queued",
            headers(("Retry-After" = String, description = "Seconds to wait before retrying"))),
    ))]
pub async fn create_calibration(
    State(state): State<AppState>,
    caller: Caller,
    headers: HeaderMap,
    ApiJson(body): ApiJson<CalibrationRequestBody>,
) -> ApiResult<Response> {
    let key = idempotency_key(&headers)?;
    let (designs, mut errors) = resolve_designs(&state, &body).await?;
    let job = body.normalise(designs).map_err(|mut more| {
        more.extend(errors.iter().cloned());
        ApiError::Invalid(more)
    })?;
    if !errors.is_empty() {
        // Every other mistake of the body is reported with the unresolved designs.
        let prepared = job.clone();
        if let Err(more) = run_blocking("the engine", move || prepared.prepare()).await? {
            errors.extend(more);
        }
        return Err(ApiError::Invalid(errors));
    }
    submit(&state, &headers, &caller, key, job).await
}

/// Each experiment's design; one that cannot be resolved (two sources, an unknown id) is
/// reported, named `experiments[k].…`, and stands in as the reference design so that the rest
/// of the body can still be checked.
async fn resolve_designs(
    state: &AppState,
    body: &CalibrationRequestBody,
) -> ApiResult<(Vec<ResolvedDesign>, Vec<FieldError>)> {
    let mut designs = Vec::with_capacity(body.experiments.len());
    let mut errors = Vec::new();
    for (k, e) in body.experiments.iter().enumerate() {
        let path = format!("experiments[{k}]");
        let source = DesignSource::from_fields(e.design.clone(), e.design_id.clone(), e.preset);
        let resolved = match source {
            Ok(source) => resolve(state, source).await,
            Err(errs) => Err(ApiError::Invalid(errs)),
        };
        match resolved {
            Ok(design) => designs.push(design),
            Err(ApiError::Invalid(errs)) => {
                errors.extend(errs.into_iter().map(|e| e.prefixed(&path)));
                // A stand-in, so the other experiments' errors are still found.
                designs.push(ResolvedDesign {
                    design: DesignSpec::default(),
                    design_id: None,
                    preset: None,
                });
            }
            Err(other) => return Err(other),
        }
    }
    Ok((designs, errors))
}

/// The fit of one measured curve: the library's [`ExperimentFit`] (its fields and their
/// descriptions) with where the experiment's design came from beside them.
#[derive(Debug, Clone, Serialize)]
pub struct ExperimentFitView {
    #[serde(flatten)]
    pub source: ExperimentSource,
    #[serde(flatten)]
    pub fit: ExperimentFit,
}

/// Where an experiment's design came from, as its request named it.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ExperimentSource {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
}

// One object with the properties of both parts (a derive would make the flattened fields an
// `allOf`): the fit's description and required fields, the source's two optional ones.
impl utoipa::PartialSchema for ExperimentFitView {
    fn schema() -> RefOr<Schema> {
        let mut fit = object(ExperimentFit::schema());
        let source = object(ExperimentSource::schema());
        fit.properties.extend(source.properties);
        fit.required.extend(source.required);
        Schema::Object(fit).into()
    }
}

impl ToSchema for ExperimentFitView {
    fn schemas(schemas: &mut Vec<(String, RefOr<Schema>)>) {
        ExperimentFit::schemas(schemas);
        ExperimentSource::schemas(schemas);
    }
}

/// The object schema of a derived struct (always an inline object).
fn object(schema: RefOr<Schema>) -> Object {
    match schema {
        RefOr::T(Schema::Object(object)) => object,
        _ => unreachable!("a derived struct's schema is an inline object"),
    }
}

/// Links to a calibration's artefacts.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct CalibrationLinks {
    #[serde(rename = "self")]
    pub self_: String,
    pub job: String,
    pub fit_csv: String,
    pub fit_svg: String,
    /// POST `{experiment?, name?}` here to store a design with the fitted coefficients.
    pub save_design: String,
}

/// A finished calibration.
// The library's `CalibrationResult` field by field (destructured in `new`, so a field it adds
// or renames fails to compile here), with the id, the experiments' design sources and links.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct CalibrationView {
    #[schema(required = false)]
    pub id: String,
    /// The fitted parameters, in request order.
    pub parameters: Vec<FittedParameter>,
    /// Correlation matrix in the order of `parameters`; null in the rows and columns of a
    /// parameter without a standard error.
    pub correlation: Vec<Vec<Option<f64>>>,
    pub residuals: ResidualSummary,
    /// One per experiment, in request order.
    pub experiments: Vec<ExperimentFitView>,
    pub warnings: Vec<Warning>,
    pub convergence: Convergence,
    /// Engine speed-point evaluations, all stages together.
    pub engine_evaluations: usize,
    /// Of those, the ones where the plate rubs (the costly ones).
    pub engine_rubbing_evaluations: usize,
    /// Jacobians of all local fits together.
    pub iterations: usize,
    /// The candidates of the global start, best first: `[{values, weighted_rss}]`.
    #[schema(value_type = Object)]
    #[serde(serialize_with = "sorted_keys")]
    pub global_start: Vec<Candidate>,
    /// Every Levenberg–Marquardt run: `[{start, start_weighted_rss, values, weighted_rss,
    /// iterations, converged, termination}]`.
    #[schema(value_type = Object)]
    #[serde(serialize_with = "sorted_keys")]
    pub local_fits: Vec<LocalFitRecord>,
    /// How the Jacobian at the optimum treated the jumps of the model: `{relative_step,
    /// one_sided_entries, excluded_entries}`.
    #[schema(value_type = Object)]
    #[serde(serialize_with = "sorted_keys")]
    pub jacobian: JacobianDiagnostics,
    #[schema(required = false)]
    pub links: CalibrationLinks,
}

/// Serialises `value` through a `serde_json::Value`, whose objects sort their keys: the order
/// in which the API has always answered with the diagnostics the document leaves open (the
/// CLI prints them in the library's field order).
fn sorted_keys<T: Serialize, S: serde::Serializer>(
    value: &T,
    serializer: S,
) -> Result<S::Ok, S::Error> {
    serde_json::to_value(value)
        .map_err(serde::ser::Error::custom)?
        .serialize(serializer)
}

fn links(id: &str) -> CalibrationLinks {
    let base = format!("/v1/calibrations/{id}");
    CalibrationLinks {
        job: format!("/v1/jobs/{id}"),
        fit_csv: format!("{base}/fit.csv"),
        fit_svg: format!("{base}/fit.svg"),
        save_design: format!("{base}/design"),
        self_: base,
    }
}

impl CalibrationView {
    /// The view of a stored result on its request (each experiment's design source).
    fn new(id: &str, result: CalibrationResult, request: &CalibrationJobRequest) -> Self {
        let CalibrationResult {
            parameters,
            correlation,
            residuals,
            experiments,
            warnings,
            convergence,
            engine_evaluations,
            engine_rubbing_evaluations,
            iterations,
            global_start,
            local_fits,
            jacobian,
        } = result;
        let experiments = experiments
            .into_iter()
            .zip(&request.experiments)
            .map(|(fit, experiment)| ExperimentFitView {
                source: ExperimentSource {
                    preset: experiment.preset,
                    design_id: experiment.design_id.clone(),
                },
                fit,
            })
            .collect();
        CalibrationView {
            id: id.to_string(),
            parameters,
            correlation,
            residuals,
            experiments,
            warnings,
            convergence,
            engine_evaluations,
            engine_rubbing_evaluations,
            iterations,
            global_start,
            local_fits,
            jacobian,
            links: links(id),
        }
    }
}

/// The job of a succeeded calibration (see [`succeeded_job`]).
async fn succeeded(state: &AppState, id: &str) -> ApiResult<()> {
    succeeded_job(state, id, JobKind::Calibration)
        .await
        .map(drop)
}

/// The stored result and request of a succeeded calibration.
async fn load(state: &AppState, id: &str) -> ApiResult<(CalibrationResult, CalibrationJobRequest)> {
    succeeded(state, id).await?;
    let result = state
        .store
        .get_calibration_result(id)
        .await?
        .ok_or_else(|| lost_results(id, JobKind::Calibration))?;
    let request: CalibrationJobRequest = stored_request(state, id, JobKind::Calibration).await?;
    Ok((result, request))
}

/// A finished calibration: fitted values with standard errors, the correlation matrix,
/// residual RMS and per-point residuals of every experiment, the fitted curves, warnings for
/// what the data cannot identify, convergence, engine evaluations, and links.
#[utoipa::path(get, path = "/v1/calibrations/{id}", tag = "calibrations",
    params(("id" = String, Path, description = "Calibration (job) id")),
    responses(
        (status = 200, body = CalibrationView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json", description = "Not succeeded (yet); the detail names the state"),
    ))]
pub async fn get_calibration(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<CalibrationView>> {
    let (result, request) = load(&state, &id).await?;
    Ok(Json(CalibrationView::new(&id, result, &request)))
}

async fn artefact(state: &AppState, id: &str, what: CalibrationArtefact) -> ApiResult<String> {
    succeeded(state, id).await?;
    state
        .store
        .get_calibration_artefact(id, what)
        .await?
        .ok_or_else(|| lost_results(id, JobKind::Calibration))
}

/// The fit as CSV: `experiment,series,speed_rpm,measured_nm,model_nm,residual_nm,
/// relative_residual,weight,film,contact`; per experiment its measured points (`measured`) and
/// then its fitted curve (`fit`, the measurement cells empty).
#[utoipa::path(get, path = "/v1/calibrations/{id}/fit.csv", tag = "calibrations",
    params(("id" = String, Path, description = "Calibration (job) id")),
    responses(
        (status = 200, body = String, content_type = "text/csv"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_fit_csv(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let csv = artefact(&state, &id, CalibrationArtefact::FitCsv).await?;
    Ok(attachment(
        "text/csv; charset=utf-8",
        &format!("calibration-{id}.csv"),
        csv,
    ))
}

/// The fitted curves (lines) against the measurements (circles), one colour per experiment.
#[utoipa::path(get, path = "/v1/calibrations/{id}/fit.svg", tag = "calibrations",
    params(("id" = String, Path, description = "Calibration (job) id")),
    responses(
        (status = 200, body = String, content_type = "image/svg+xml"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_fit_svg(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let svg = artefact(&state, &id, CalibrationArtefact::FitSvg).await?;
    Ok(download::svg(svg))
}

/// `POST /v1/calibrations/{id}/design`.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SaveCalibratedDesign {
    /// Whose design gets the fitted coefficients (index into `experiments`, default 0; an
    /// index the calibration does not have is a 404).
    #[schema(maximum = 19)]
    pub experiment: Option<u32>,
    /// A label for people (at most 200 characters; default names the calibration).
    #[schema(max_length = 200)]
    pub name: Option<String>,
}

/// Stores experiment `experiment`'s design with the fitted coefficients written in
/// (`viscosity_factor` fixes `oil.viscosity_pa_s` at the fitted viscosity), which sweeps and
/// optimisations then use by `design_id`.
#[utoipa::path(post, path = "/v1/calibrations/{id}/design", tag = "calibrations",
    request_body = SaveCalibratedDesign,
    params(("id" = String, Path, description = "Calibration (job) id")),
    responses(
        (status = 201, body = DesignView, headers(("Location" = String, description = "/v1/designs/{id}"))),
        (status = 400, body = Problem, content_type = "application/problem+json", description = "The body is not JSON"),
        (status = 404, body = Problem, content_type = "application/problem+json", description = "No such calibration, or no such experiment in it"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
        (status = 415, body = Problem, content_type = "application/problem+json"),
        (status = 422, body = Problem, content_type = "application/problem+json", description = "A field of the body is invalid"),
    ))]
pub async fn save_calibrated_design(
    State(state): State<AppState>,
    caller: Caller,
    Path(id): Path<String>,
    ApiJson(body): ApiJson<SaveCalibratedDesign>,
) -> ApiResult<(StatusCode, HeaderMap, Json<DesignView>)> {
    let (result, request) = load(&state, &id).await?;
    if body.name.as_ref().is_some_and(|n| n.chars().count() > 200) {
        return Err(ApiError::Invalid(vec![FieldError::new(
            "name",
            "at most 200 characters",
        )]));
    }
    let index = body.experiment.unwrap_or(0) as usize;
    if index >= request.experiments.len() {
        return Err(ApiError::NotFound(format!(
            "experiment {index} of calibration `{id}` (it has {})",
            request.experiments.len()
        )));
    }
    let design = fitted_design_spec(&request.experiments[index].design, &result.values());
    let checked = design.clone();
    run_blocking("the engine", move || checked.checked_engine_design())
        .await?
        .map_err(ApiError::Invalid)?;
    let name = body
        .name
        .unwrap_or_else(|| format!("calibration {id} experiment {index}"));
    let row = state
        .store
        .insert_design(Some(&name), &design, caller.submitter())
        .await?;
    let mut headers = HeaderMap::new();
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/designs/{}", row.id)) {
        headers.insert(header::LOCATION, v);
    }
    Ok((StatusCode::CREATED, headers, Json(row.into())))
}
