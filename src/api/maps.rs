//! Drag-map jobs (issue 24, docs/model.md §11): submission, the map as JSON (axes and one
//! sweep per slice), the long-form CSV and the Modelica table text. A map's id is its job's id.

use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::Response;
use axum::Json;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::auth::Caller;
use super::download::attachment;
use super::error::{ApiError, ApiResult, Problem};
use super::extract::ApiJson;
use super::submit::submit_on_design;
use super::succeeded::{lost_results, stored_request, succeeded_job};
use super::AppState;
use crate::report::map::{map_csv, map_fmu, modelica_tables, MapResult, MapSlice};
use crate::schema::{DesignSource, DesignSpec, JobKind, MapJobRequest, MapRequestBody, Preset};

/// Queues a drag map. Answers 202 with the job and `Location: /v1/jobs/{id}`; a repeated
/// `Idempotency-Key` with the same request answers with the existing job. Progress (slices
/// done of the map's total) over `GET /v1/jobs/{id}/events`.
#[utoipa::path(post, path = "/v1/maps", tag = "maps",
    request_body = MapRequestBody,
    params(("Idempotency-Key" = Option<String>, Header, description = "Repeat-safe submission key")),
    responses(
        (status = 202, body = super::views::JobView, headers(("Location" = String, description = "/v1/jobs/{id}"))),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 413, body = Problem, content_type = "application/problem+json"),
        (status = 415, body = Problem, content_type = "application/problem+json"),
        (status = 422, body = Problem, content_type = "application/problem+json",
            description = "Invalid field: an axis unsorted or with a duplicate value, no temperatures, a temperature or flow outside its design field's range (or where the oil grade has no finite viscosity), a grid above the grid-point budget, an invalid design or speeds"),
        (status = 503, body = Problem, content_type = "application/problem+json",
            description = "The database cannot take the job now (disk full, I/O errors, locked); nothing was queued",
            headers(("Retry-After" = String, description = "Seconds to wait before retrying"))),
    ))]
pub async fn create_map(
    State(state): State<AppState>,
    caller: Caller,
    headers: HeaderMap,
    ApiJson(body): ApiJson<MapRequestBody>,
) -> ApiResult<Response> {
    let source =
        DesignSource::from_fields(body.design.clone(), body.design_id.clone(), body.preset);
    submit_on_design(&state, &headers, &caller, source, |design| {
        body.clone().normalise(design)
    })
    .await
}

/// Links to a map's artefacts.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct MapLinks {
    #[serde(rename = "self")]
    pub self_: String,
    pub job: String,
    pub map_csv: String,
    pub modelica_txt: String,
    pub drag_fmu: String,
}

/// A finished drag map: its design, its axes and one slice per (temperature, flow),
/// temperature outer and flow inner, each a sweep's summary and points.
// The result's fields one by one (destructured in `new`, so a field it adds fails to compile
// here), beside the request's.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct MapView {
    pub map_id: String,
    /// The design every slice sweeps, its temperature and flow set by the slice.
    pub design: DesignSpec,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    /// Speeds [rpm], strictly increasing.
    pub speeds_rpm: Vec<f64>,
    /// Oil temperatures [°C], strictly increasing.
    pub oil_temperatures_c: Vec<f64>,
    /// Supply flows [L/min], strictly increasing; null without a flow axis.
    pub supply_flows_l_min: Option<Vec<f64>>,
    /// Slice `k = i_t · n_f + i_f` (n_f = 1 without a flow axis).
    pub slices: Vec<MapSlice>,
    pub links: MapLinks,
}

impl MapView {
    fn new(id: &str, request: MapJobRequest, result: MapResult) -> Self {
        let MapResult {
            speeds_rpm,
            oil_temperatures_c,
            supply_flows_l_min,
            slices,
        } = result;
        let base = format!("/v1/maps/{id}");
        let links = MapLinks {
            job: format!("/v1/jobs/{id}"),
            map_csv: format!("{base}/map.csv"),
            modelica_txt: format!("{base}/modelica.txt"),
            drag_fmu: format!("{base}/drag.fmu"),
            self_: base,
        };
        Self {
            map_id: id.to_string(),
            design: request.design,
            design_id: request.design_id,
            preset: request.preset,
            speeds_rpm,
            oil_temperatures_c,
            supply_flows_l_min,
            slices,
            links,
        }
    }
}

/// The stored result of a succeeded map: 404 without such a map, 409 until it succeeded.
pub async fn load_map(state: &AppState, id: &str) -> ApiResult<MapResult> {
    succeeded_job(state, id, JobKind::Map).await?;
    state
        .store
        .get_map_result(id)
        .await?
        .ok_or_else(|| lost_results(id, JobKind::Map))
}

/// A finished drag map: the axes and, per (temperature, flow) slice, the sweep's summary (T_s,
/// contact bands, rubbing speeds) and its points, as a sweep of the design with those inputs.
#[utoipa::path(get, path = "/v1/maps/{id}", tag = "maps",
    params(("id" = String, Path, description = "Map (job) id")),
    responses(
        (status = 200, body = MapView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json", description = "Not succeeded (yet); the detail names the state"),
    ))]
pub async fn get_map(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<MapView>> {
    let result = load_map(&state, &id).await?;
    let request: MapJobRequest = stored_request(&state, &id, JobKind::Map).await?;
    Ok(Json(MapView::new(&id, request, result)))
}

/// The name a map's download is saved under.
fn filename(id: &str, extension: &str) -> String {
    format!("wetclutch-map-{id}.{extension}")
}

/// The map in long form: one row per grid point, `oil_temperature_c`, `supply_flow_l_min`,
/// then a sweep CSV's columns (units in the names), slices in order and speeds within each.
#[utoipa::path(get, path = "/v1/maps/{id}/map.csv", tag = "maps",
    params(("id" = String, Path, description = "Map (job) id")),
    responses(
        (status = 200, body = String, content_type = "text/csv"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_map_csv(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let map = load_map(&state, &id).await?;
    Ok(attachment(
        "text/csv; charset=utf-8",
        &filename(&id, "csv"),
        map_csv(&map),
    ))
}

/// The Modelica table text file (docs/model.md §11) for `CombiTable2Ds` (`CombiTable1Ds` with
/// one temperature): `#1`, then per supply flow `drag_torque_nm` and `power_loss_w` tables
/// (`…_flow1`, `…_flow2`, … with a flow axis) with the speeds [rpm] in the first column and
/// the temperatures [°C] in the first row.
#[utoipa::path(get, path = "/v1/maps/{id}/modelica.txt", tag = "maps",
    params(("id" = String, Path, description = "Map (job) id")),
    responses(
        (status = 200, body = String, content_type = "text/plain"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_modelica_tables(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let map = load_map(&state, &id).await?;
    Ok(attachment(
        "text/plain; charset=utf-8",
        &filename(&id, "txt"),
        modelica_tables(&map),
    ))
}

/// The map as an FMI 2.0 co-simulation unit (docs/model.md §11), model identifier
/// `wetclutch_drag`, for x86_64 Linux: inputs `speed` [rad/s] and `oil_temperature` [K]
/// (parameter `supply_flow` [m³/s] with a flow axis), outputs `drag_torque` [N·m],
/// `power_loss` [W], `in_contact` and `out_of_range`; bilinear (trilinear with flow) between
/// grid points, clamped to the grid's edge outside it, T(−ω) = −T(ω). Its table, the design
/// and the provenance are under `resources/`.
#[utoipa::path(get, path = "/v1/maps/{id}/drag.fmu", tag = "maps",
    params(("id" = String, Path, description = "Map (job) id")),
    responses(
        (status = 200, description = "The FMU (a zip archive)", content_type = "application/octet-stream"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_drag_fmu(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Response> {
    let map = load_map(&state, &id).await?;
    let request: MapJobRequest = stored_request(&state, &id, JobKind::Map).await?;
    let fmu = map_fmu(&map, &request.design, Some(&id))
        .map_err(|e| ApiError::Internal(format!("map {id}: {e}")))?;
    Ok(attachment(
        "application/octet-stream",
        &filename(&id, "fmu"),
        fmu,
    ))
}
