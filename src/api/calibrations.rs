//! Calibration jobs (issue 15): submission, the fitted coefficients with their uncertainty,
//! the fitted curves against the measurements (CSV, SVG), and saving a design with the fitted
//! coefficients. A calibration's id is its job's id.

use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::openapi::schema::{ObjectBuilder, Schema, Type};
use utoipa::openapi::RefOr;
use utoipa::ToSchema;
use wetclutch_calibrate::{CalibrationResult, Parameter};

use super::auth::Caller;
use super::blocking::run_blocking;
use super::design_source::resolve;
use super::error::{ApiError, ApiResult, Problem};
use super::extract::ApiJson;
use super::submit::{idempotency_key, submit};
use super::succeeded::succeeded_job;
use super::views::DesignView;
use super::AppState;
use crate::report::calibration::FilmState;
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

/// A coefficient a calibration can fit, by the name requests and results use (the keys of a
/// request's `parameters`): the library's [`Parameter`], its schema listing [`Parameter::ALL`]
/// (the schema's description is written in `schema` below).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ParameterName(pub Parameter);

impl utoipa::PartialSchema for ParameterName {
    fn schema() -> RefOr<Schema> {
        ObjectBuilder::new()
            .schema_type(Type::String)
            .enum_values(Some(Parameter::ALL.iter().map(|p| p.name())))
            .description(Some(
                "A coefficient a calibration can fit (a key of the request's `parameters`).",
            ))
            .into()
    }
}

impl ToSchema for ParameterName {}

/// A fitted coefficient, in its unit (`wobble_mrad` in mrad, `contact_angle_deg` in degrees).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct FittedParameterView {
    pub name: ParameterName,
    pub value: f64,
    /// One standard error, linearised at the optimum; null where the data cannot determine
    /// the parameter (see the warnings).
    pub standard_error: Option<f64>,
    pub lower: f64,
    pub upper: f64,
    pub start: f64,
    /// RMS relative change of the model across the whole range [lower, upper], linearised.
    pub sensitivity: f64,
    /// False when a `not_identifiable` warning names the parameter.
    pub identifiable: bool,
}

/// The weighted sum of squares of the relative residuals at the optimum.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ResidualSummaryView {
    pub weighted_rss: f64,
    /// Points with positive weight.
    pub points: usize,
    pub degrees_of_freedom: usize,
    /// s² = weighted_rss / degrees_of_freedom.
    pub residual_variance: f64,
}

/// Model against measurement at one measured speed.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct PointFitView {
    pub speed_rpm: f64,
    pub measured_nm: f64,
    pub model_nm: f64,
    /// model − measured [N·m].
    pub residual_nm: f64,
    /// (model − measured) / measured, the measured torque floored at 1 % of the curve's
    /// largest.
    pub relative_residual: f64,
    pub weight: f64,
    /// The film of the first gap (docs/model.md §4).
    pub film: FilmState,
    /// The plate rubs at this speed in the fitted model.
    pub contact: bool,
}

/// The fitted model at one speed of the plotting grid.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct CurvePointView {
    pub speed_rpm: f64,
    pub torque_nm: f64,
    pub film: FilmState,
    pub contact: bool,
}

/// The fit of one measured curve.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ExperimentFitView {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    /// RMS of model − measured over the curve's points [N·m] (weights ignored).
    pub rms_residual_nm: f64,
    /// RMS of the relative residuals over the curve's points (weights ignored).
    pub rms_relative_residual: f64,
    /// Every measured point, in measurement order.
    pub points: Vec<PointFitView>,
    /// The fitted model on an even grid over the measured speeds.
    pub curve: Vec<CurvePointView>,
}

/// What a calibration warns about before its numbers are trusted.
// `wetclutch_calibrate::WarningKind` with a schema: the same variants and words (the
// conversion is exhaustive, and a test compares the words).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum WarningKind {
    /// The data cannot determine the parameter (or the parameters only in combination).
    NotIdentifiable,
    /// |correlation| > 0.95.
    StronglyCorrelated,
    /// The value ended on a bound.
    AtBound,
    /// The best local fit did not meet its convergence tests.
    NotConverged,
    /// An experiment's RMS relative residual stays above
    /// `wetclutch_calibrate::POOR_FIT_RELATIVE_RESIDUAL`: most often the measurements are in
    /// other units (N·mm for N·m, rad/s for rpm).
    PoorFit,
}

impl From<wetclutch_calibrate::WarningKind> for WarningKind {
    fn from(kind: wetclutch_calibrate::WarningKind) -> Self {
        use wetclutch_calibrate::WarningKind as Library;
        match kind {
            Library::NotIdentifiable => WarningKind::NotIdentifiable,
            Library::StronglyCorrelated => WarningKind::StronglyCorrelated,
            Library::AtBound => WarningKind::AtBound,
            Library::NotConverged => WarningKind::NotConverged,
            Library::PoorFit => WarningKind::PoorFit,
        }
    }
}

/// Something to know before trusting the numbers.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct WarningView {
    pub kind: WarningKind,
    /// The parameters it concerns (`poor_fit`: every fitted one, none of which can help).
    pub parameters: Vec<ParameterName>,
    pub message: String,
}

#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct ConvergenceView {
    pub converged: bool,
    /// Why the best local fit stopped, in words for people (not a closed set: some reasons
    /// carry the optimiser's own detail).
    pub termination: String,
    /// Jacobians of the best local fit.
    pub iterations: usize,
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
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct CalibrationView {
    #[serde(default)]
    pub id: String,
    /// The fitted parameters, in request order.
    pub parameters: Vec<FittedParameterView>,
    /// Correlation matrix in the order of `parameters`; null in the rows and columns of a
    /// parameter without a standard error.
    pub correlation: Vec<Vec<Option<f64>>>,
    pub residuals: ResidualSummaryView,
    /// One per experiment, in request order.
    pub experiments: Vec<ExperimentFitView>,
    pub warnings: Vec<WarningView>,
    pub convergence: ConvergenceView,
    /// Engine speed-point evaluations, all stages together.
    pub engine_evaluations: usize,
    /// Of those, the ones where the plate rubs (the costly ones).
    pub engine_rubbing_evaluations: usize,
    /// Jacobians of all local fits together.
    pub iterations: usize,
    /// The candidates of the global start, best first: `[{values, weighted_rss}]`.
    #[schema(value_type = Object)]
    pub global_start: serde_json::Value,
    /// Every Levenberg–Marquardt run: `[{start, start_weighted_rss, values, weighted_rss,
    /// iterations, converged, termination}]`.
    #[schema(value_type = Object)]
    pub local_fits: serde_json::Value,
    /// How the Jacobian at the optimum treated the jumps of the model: `{relative_step,
    /// one_sided_entries, excluded_entries}`.
    #[schema(value_type = Object)]
    pub jacobian: serde_json::Value,
    #[serde(default = "no_links")]
    pub links: CalibrationLinks,
}

fn no_links() -> CalibrationLinks {
    links("")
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
    /// The view of a stored result (the fitter's field names are the view's) on its request.
    fn new(
        id: &str,
        result: &CalibrationResult,
        request: &CalibrationJobRequest,
    ) -> ApiResult<Self> {
        let value = serde_json::to_value(result)
            .map_err(|e| ApiError::Internal(format!("calibration result: {e}")))?;
        let mut view: CalibrationView = serde_json::from_value(value)
            .map_err(|e| ApiError::Internal(format!("calibration view: {e}")))?;
        for (fit, experiment) in view.experiments.iter_mut().zip(&request.experiments) {
            fit.preset = experiment.preset;
            fit.design_id = experiment.design_id.clone();
        }
        view.id = id.to_string();
        view.links = links(id);
        Ok(view)
    }
}

/// The job of a succeeded calibration (see [`succeeded_job`]).
async fn succeeded(state: &AppState, id: &str) -> ApiResult<()> {
    succeeded_job(state, id, JobKind::Calibration)
        .await
        .map(drop)
}

fn missing(id: &str) -> ApiError {
    ApiError::Internal(format!("succeeded calibration {id} has no stored results"))
}

/// The stored result and request of a succeeded calibration.
async fn load(state: &AppState, id: &str) -> ApiResult<(CalibrationResult, CalibrationJobRequest)> {
    succeeded(state, id).await?;
    let result = state
        .store
        .get_calibration_result(id)
        .await?
        .ok_or_else(|| missing(id))?;
    let request = state
        .store
        .get_job_request(id)
        .await?
        .ok_or_else(|| missing(id))?;
    let request: CalibrationJobRequest = serde_json::from_str(&request)
        .map_err(|e| ApiError::Internal(format!("calibration request: {e}")))?;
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
    Ok(Json(CalibrationView::new(&id, &result, &request)?))
}

async fn artefact(state: &AppState, id: &str, what: CalibrationArtefact) -> ApiResult<String> {
    succeeded(state, id).await?;
    state
        .store
        .get_calibration_artefact(id, what)
        .await?
        .ok_or_else(|| missing(id))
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
    let mut resp = ([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], csv).into_response();
    if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"calibration-{id}.csv\""))
    {
        resp.headers_mut().insert(header::CONTENT_DISPOSITION, v);
    }
    Ok(resp)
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
    Ok(([(header::CONTENT_TYPE, "image/svg+xml")], svg).into_response())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_warning_kind_has_the_libraries_word() {
        use wetclutch_calibrate::WarningKind as Library;
        for kind in [
            Library::NotIdentifiable,
            Library::StronglyCorrelated,
            Library::AtBound,
            Library::NotConverged,
            Library::PoorFit,
        ] {
            assert_eq!(
                serde_json::to_value(kind).unwrap(),
                serde_json::to_value(WarningKind::from(kind)).unwrap()
            );
        }
    }

    #[test]
    fn a_parameter_name_is_the_word_its_schema_lists() {
        for p in Parameter::ALL {
            let word = serde_json::to_value(ParameterName(p)).unwrap();
            assert_eq!(word, p.name());
            let back: ParameterName = serde_json::from_value(word).unwrap();
            assert_eq!(back, ParameterName(p));
        }
    }
}
