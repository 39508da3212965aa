//! The HTTP API (axum 0.8): routes under `/v1`, RFC 9457 errors, OpenAPI 3.1 generated from
//! the handlers (utoipa), served at `/openapi.json` (as this server's configuration makes it) with
//! a Swagger UI page at `/docs` whose assets are in the binary.

pub mod artefacts;
pub mod auth;
mod blocking;
pub mod calibrations;
pub mod comparisons;
pub mod design_source;
pub mod designs;
mod download;
pub mod error;
pub mod evaluate;
pub mod extract;
pub mod health;
pub mod integrity;
pub mod jobs;
pub mod limits;
pub mod maps;
pub mod metrics;
mod middleware;
pub mod openapi;
pub mod optimizations;
pub mod presets;
mod submit;
mod succeeded;
pub mod sweeps;
pub mod tolerance_studies;
pub mod views;
mod workbench;

pub use openapi::{openapi, openapi_for, openapi_json, openapi_json_for, Access};

use std::sync::Arc;
use std::time::Duration;

use axum::extract::DefaultBodyLimit;
use axum::http::{header, HeaderName, HeaderValue, Method, StatusCode};
use axum::response::IntoResponse;
use axum::Router;
use tokio::sync::{watch, Notify};
use tower_http::compression::CompressionLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use utoipa::OpenApi as _;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use utoipa_swagger_ui::{Config as DocsConfig, SwaggerUi};

use self::error::{ApiError, ApiResult};
use crate::store::Store;

/// Largest accepted request body.
pub const BODY_LIMIT_BYTES: usize = 1024 * 1024;

/// What every handler can reach.
#[derive(Clone)]
pub struct AppState {
    pub store: Store,
    /// Wakes an idle worker when a job is queued.
    pub notify: Arc<Notify>,
    /// Becomes true when the server shuts down (ends event streams).
    pub shutdown: watch::Receiver<bool>,
    pub max_attempts: i64,
    /// How often an event stream looks for changes.
    pub events_poll: Duration,
    /// Queue bound and compute budgets.
    pub limits: limits::Limits,
}

/// HTTP-layer settings.
#[derive(Debug, Clone)]
pub struct HttpConfig {
    /// Allowed CORS origins; empty: no CORS headers at all.
    pub cors_origins: Vec<String>,
    pub request_timeout: Duration,
    /// Bearer tokens of the `/v1` routes; empty: no access control.
    pub tokens: auth::ApiTokens,
}

fn api_router() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(openapi::ApiDoc::openapi())
        .routes(routes!(health::healthz))
        .routes(routes!(health::readyz))
        .routes(routes!(presets::list_presets))
        .routes(routes!(presets::get_preset))
        .routes(routes!(designs::create_design, designs::list_designs))
        .routes(routes!(designs::get_design, designs::delete_design))
        .routes(routes!(evaluate::evaluate))
        .routes(routes!(sweeps::create_sweep))
        .routes(routes!(sweeps::get_sweep))
        .routes(routes!(sweeps::get_sweep_csv))
        .routes(routes!(sweeps::get_sweep_svg))
        .routes(routes!(comparisons::create_comparison))
        .routes(routes!(jobs::list_jobs))
        .routes(routes!(jobs::get_job, jobs::delete_job))
        .routes(routes!(jobs::cancel_job))
        .routes(routes!(jobs::job_events))
        .routes(routes!(optimizations::create_optimization))
        .routes(routes!(optimizations::get_optimization))
        .routes(routes!(optimizations::get_samples))
        .routes(routes!(optimizations::get_sensitivity))
        .routes(routes!(optimizations::get_pareto))
        .routes(routes!(optimizations::get_pareto_csv))
        .routes(routes!(optimizations::get_pareto_svg))
        .routes(routes!(optimizations::get_history))
        .routes(routes!(optimizations::get_comparison))
        .routes(routes!(optimizations::get_comparison_svg))
        .routes(routes!(optimizations::save_front_design))
        .routes(routes!(calibrations::create_calibration))
        .routes(routes!(calibrations::get_calibration))
        .routes(routes!(calibrations::get_fit_csv))
        .routes(routes!(calibrations::get_fit_svg))
        .routes(routes!(calibrations::save_calibrated_design))
        .routes(routes!(tolerance_studies::create_tolerance_study))
        .routes(routes!(tolerance_studies::get_tolerance_study))
        .routes(routes!(tolerance_studies::get_samples_csv))
        .routes(routes!(tolerance_studies::get_fan_svg))
        .routes(routes!(tolerance_studies::get_contact_svg))
        .routes(routes!(tolerance_studies::get_tornado_svg))
        .routes(routes!(maps::create_map))
        .routes(routes!(maps::get_map))
        .routes(routes!(maps::get_map_csv))
        .routes(routes!(maps::get_modelica_tables))
        .routes(routes!(maps::get_drag_fmu))
}

async fn not_found() -> ApiError {
    ApiError::NotFound("route".into())
}

/// The complete application router with every layer.
pub fn router(state: AppState, http: &HttpConfig) -> Router {
    let router = api_router().split_for_parts().0;
    let access = if http.tokens.is_enabled() {
        Access::Token
    } else {
        Access::Open
    };
    let doc_json = openapi_json_for(access);
    let x_request_id = HeaderName::from_static("x-request-id");
    let mut app = router
        .route(
            "/openapi.json",
            axum::routing::get(move || {
                let body = doc_json.clone();
                async move { ([(header::CONTENT_TYPE, "application/json")], body).into_response() }
            }),
        )
        // Swagger UI from the binary (assets vendored at build time), reading /openapi.json;
        // the online validator badge is off, so the page makes no request off this server.
        .merge(
            SwaggerUi::new("/docs")
                .config(DocsConfig::new(["/openapi.json"]).validator_url("none")),
        )
        .merge(workbench::routes())
        .route("/metrics", axum::routing::get(metrics::serve_metrics))
        .fallback(not_found)
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            limits::queue_guard,
        ))
        .with_state(state)
        .layer(DefaultBodyLimit::max(BODY_LIMIT_BYTES))
        .layer(tower_http::limit::RequestBodyLimitLayer::new(
            BODY_LIMIT_BYTES,
        ))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            http.request_timeout,
        ))
        // Outside the layers that answer on their own (413, 408), inside compression.
        .layer(axum::middleware::from_fn(
            middleware::problem_for_bare_errors,
        ))
        .layer(axum::middleware::from_fn_with_state(
            http.tokens.clone(),
            auth::require_token,
        ))
        .layer(CompressionLayer::new())
        .layer(axum::middleware::from_fn(metrics::record));
    if !http.cors_origins.is_empty() {
        let origins: Vec<HeaderValue> = http
            .cors_origins
            .iter()
            .filter_map(|o| HeaderValue::from_str(o).ok())
            .collect();
        app = app.layer(cors(origins));
    }
    let trace = TraceLayer::new_for_http()
        .make_span_with(middleware::request_span)
        .on_response(DefaultOnResponse::new().level(tracing::Level::INFO));
    app.layer(PropagateRequestIdLayer::new(x_request_id.clone()))
        .layer(trace)
        .layer(SetRequestIdLayer::new(x_request_id, MakeRequestUuid))
}

/// How long a browser may cache a preflight answer.
pub const CORS_MAX_AGE: Duration = Duration::from_secs(3600);

/// CORS for the configured origins: the request headers a front end sends (the bearer token,
/// `Idempotency-Key`, `x-request-id`, and `Last-Event-ID`, which an `EventSource` sends on
/// reconnecting) and the response headers it needs to read.
fn cors(origins: Vec<HeaderValue>) -> CorsLayer {
    let name = HeaderName::from_static;
    CorsLayer::new()
        .allow_origin(AllowOrigin::list(origins))
        .allow_methods([Method::GET, Method::POST, Method::DELETE])
        .allow_headers([
            header::CONTENT_TYPE,
            header::AUTHORIZATION,
            name("idempotency-key"),
            name("x-request-id"),
            name("last-event-id"),
        ])
        .expose_headers([
            header::LOCATION,
            header::RETRY_AFTER,
            header::CONTENT_DISPOSITION,
            name("idempotent-replayed"),
            name("x-request-id"),
        ])
        .max_age(CORS_MAX_AGE)
}

/// The `submitted_by` filter of a listing: a token name, since no other name is ever recorded.
pub fn submitted_by_param(value: Option<&str>) -> Result<(), crate::schema::FieldError> {
    match value {
        None => Ok(()),
        Some(name) => auth::tokens::check_name(name)
            .map_err(|why| crate::schema::FieldError::new("submitted_by", why)),
    }
}

/// [`page_params`] of a listing whose other parameters had `errors`: 422 with all of them.
pub fn page_after(
    mut errors: Vec<crate::schema::FieldError>,
    limit: Option<&str>,
    cursor: Option<&str>,
) -> ApiResult<(u32, Option<i64>)> {
    match page_params(limit, cursor) {
        Ok(page) if errors.is_empty() => Ok(page),
        Ok(_) => Err(ApiError::Invalid(errors)),
        Err(ApiError::Invalid(more)) => {
            errors.extend(more);
            Err(ApiError::Invalid(errors))
        }
        Err(e) => Err(e),
    }
}

/// `limit` (1..=100, default 20) and `cursor` (an opaque position from `next_cursor`).
pub fn page_params(limit: Option<&str>, cursor: Option<&str>) -> ApiResult<(u32, Option<i64>)> {
    let mut errors = vec![];
    let limit = match limit.filter(|s| !s.is_empty()) {
        None => 20,
        Some(s) => match s.parse::<u32>() {
            Ok(n) if (1..=100).contains(&n) => n,
            _ => {
                errors.push(crate::schema::FieldError::new(
                    "limit",
                    "must be an integer between 1 and 100",
                ));
                20
            }
        },
    };
    let before = match cursor.filter(|s| !s.is_empty()) {
        None => None,
        Some(s) => match s.parse::<i64>() {
            Ok(n) if n > 0 => Some(n),
            _ => {
                errors.push(crate::schema::FieldError::new(
                    "cursor",
                    "is not a cursor this API returned",
                ));
                None
            }
        },
    };
    if errors.is_empty() {
        Ok((limit, before))
    } else {
        Err(ApiError::Invalid(errors))
    }
}
