//! The HTTP API (axum 0.8): routes under `/v1`, RFC 9457 errors, OpenAPI 3.1 generated from
//! the handlers (utoipa), served at `/openapi.json` with a Scalar docs page at `/docs`.

pub mod auth;
pub mod design_source;
pub mod designs;
pub mod error;
pub mod evaluate;
pub mod extract;
pub mod health;
pub mod integrity;
pub mod jobs;
pub mod limits;
pub mod metrics;
pub mod openapi_extras;
pub mod optimizations;
pub mod presets;
pub mod sweeps;
pub mod views;
mod workbench;

use std::sync::Arc;
use std::time::Duration;

use axum::body::Body;
use axum::extract::{DefaultBodyLimit, Request};
use axum::http::{header, HeaderName, HeaderValue, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::Router;
use tokio::sync::{watch, Notify};
use tower_http::compression::CompressionLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::{DefaultOnResponse, TraceLayer};
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use utoipa_scalar::{Scalar, Servable};

use self::error::{problem_response, ApiError, ApiResult, PROBLEM_JSON};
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

#[derive(OpenApi)]
#[openapi(
    info(
        title = "wetclutch",
        description = "Wet-clutch drag-torque prediction service: designs, speed sweeps as durable jobs, results as JSON, CSV and SVG. Errors are RFC 9457 problem documents.",
        license(name = "MIT", identifier = "MIT"),
    ),
    tags(
        (name = "health", description = "Liveness and readiness"),
        (name = "designs", description = "Presets and stored designs"),
        (name = "sweeps", description = "Speed sweeps and single-speed evaluation"),
        (name = "jobs", description = "Durable jobs of every kind"),
        (name = "optimizations", description = "Groove optimisation jobs (MODEL.md §7) and their stored artefacts"),
    ),
    components(schemas(error::Problem, error::ProblemField))
)]
struct ApiDoc;

fn api_router() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(health::healthz))
        .routes(routes!(health::readyz))
        .routes(routes!(presets::list_presets))
        .routes(routes!(presets::get_preset))
        .routes(routes!(designs::create_design, designs::list_designs))
        .routes(routes!(designs::get_design))
        .routes(routes!(evaluate::evaluate))
        .routes(routes!(sweeps::create_sweep))
        .routes(routes!(sweeps::get_sweep))
        .routes(routes!(sweeps::get_sweep_csv))
        .routes(routes!(sweeps::get_sweep_svg))
        .routes(routes!(jobs::list_jobs))
        .routes(routes!(jobs::get_job))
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
}

/// The OpenAPI document, as generated from the handlers.
pub fn openapi() -> utoipa::openapi::OpenApi {
    let mut doc = api_router().split_for_parts().1;
    document_hardening(&mut doc);
    doc
}

/// Adds what the handlers' annotations do not state: the bearer scheme with its 401s, the
/// 429/503/504 answers of the budgets, the job links and the event schema.
fn document_hardening(doc: &mut utoipa::openapi::OpenApi) {
    auth::document_security(doc);
    limits::document_limits(doc);
    openapi_extras::document_extras(doc);
}

/// The document as committed in `openapi/openapi.json` (pretty JSON, trailing newline).
pub fn openapi_json() -> String {
    let s = serde_json::to_string_pretty(&openapi()).unwrap_or_default();
    let mut s = openapi_extras::fix_link_keys(&s);
    s.push('\n');
    s
}

/// Turns bare error responses of middleware and axum rejections (404, 405, 408, 413, …) into
/// problem documents, so every error of the API has the same shape.
async fn problem_for_bare_errors(req: Request, next: Next) -> Response {
    let resp = next.run(req).await;
    let status = resp.status();
    if !(status.is_client_error() || status.is_server_error()) {
        return resp;
    }
    let is_problem = resp
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with(PROBLEM_JSON));
    if is_problem {
        return resp;
    }
    let title = status.canonical_reason().unwrap_or("Error");
    let detail = match status {
        StatusCode::NOT_FOUND => Some("no such route".to_string()),
        StatusCode::METHOD_NOT_ALLOWED => Some("method not allowed on this route".to_string()),
        StatusCode::PAYLOAD_TOO_LARGE => Some("the request body exceeds 1 MiB".to_string()),
        StatusCode::REQUEST_TIMEOUT => Some("the request took too long".to_string()),
        _ => None,
    };
    let slug = title.to_ascii_lowercase().replace(' ', "-");
    let mut out = problem_response(status, &slug, title, detail, vec![]);
    for name in [header::ALLOW, header::RETRY_AFTER, header::WWW_AUTHENTICATE] {
        if let Some(v) = resp.headers().get(&name) {
            out.headers_mut().insert(name, v.clone());
        }
    }
    out
}

async fn not_found() -> ApiError {
    ApiError::NotFound("route".into())
}

/// The complete application router with every layer.
pub fn router(state: AppState, http: &HttpConfig) -> Router {
    let (router, mut doc) = api_router().split_for_parts();
    document_hardening(&mut doc);
    let doc_json = openapi_json();
    let x_request_id = HeaderName::from_static("x-request-id");
    let mut app = router
        .route(
            "/openapi.json",
            axum::routing::get(move || {
                let body = doc_json.clone();
                async move { ([(header::CONTENT_TYPE, "application/json")], body).into_response() }
            }),
        )
        .merge(Scalar::with_url("/docs", doc))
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
        .layer(axum::middleware::from_fn(problem_for_bare_errors))
        .layer(axum::middleware::from_fn_with_state(
            http.tokens.clone(),
            auth::require_token,
        ))
        .layer(CompressionLayer::new())
        .layer(axum::middleware::from_fn(metrics::record))
        .layer(axum::middleware::from_fn(scope_request_id));
    if !http.cors_origins.is_empty() {
        let origins: Vec<HeaderValue> = http
            .cors_origins
            .iter()
            .filter_map(|o| HeaderValue::from_str(o).ok())
            .collect();
        app = app.layer(
            CorsLayer::new()
                .allow_origin(AllowOrigin::list(origins))
                .allow_methods([Method::GET, Method::POST])
                .allow_headers([
                    header::CONTENT_TYPE,
                    header::AUTHORIZATION,
                    HeaderName::from_static("idempotency-key"),
                ])
                .expose_headers([header::LOCATION, x_request_id.clone()]),
        );
    }
    let trace = TraceLayer::new_for_http()
        .make_span_with(request_span)
        .on_response(DefaultOnResponse::new().level(tracing::Level::INFO));
    app.layer(PropagateRequestIdLayer::new(x_request_id.clone()))
        .layer(trace)
        .layer(SetRequestIdLayer::new(x_request_id, MakeRequestUuid))
}

/// The span of one request: its id (from `x-request-id`), method and path, so every log line
/// of the request carries them.
fn request_span(req: &axum::http::Request<Body>) -> tracing::Span {
    let id = req
        .headers()
        .get("x-request-id")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-");
    tracing::info_span!("http", request_id = %id, method = %req.method(), path = %req.uri().path())
}

/// Runs the request with its `x-request-id` in [`crate::store::jobs::REQUEST_ID`], so a job it
/// creates stores the id and the job's log lines can be linked to the request.
async fn scope_request_id(req: Request, next: Next) -> Response {
    let id = req
        .headers()
        .get("x-request-id")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-")
        .to_string();
    crate::store::jobs::REQUEST_ID
        .scope(id, next.run(req))
        .await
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
