//! `GET /metrics` and the middleware that records every request; the registry itself is
//! [`crate::telemetry`]'s.

use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::http::{header, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::error::ApiError;
use super::AppState;
use crate::store::{Writability, WriteFailureKind};
use crate::telemetry::{metrics, DatabaseGauges, METRICS_CONTENT_TYPE};

/// Middleware: counts every response by method, route template and status, and observes its
/// latency. Requests that matched no route are labelled `unmatched`.
pub async fn record(req: Request, next: Next) -> Response {
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |m| m.as_str().to_string());
    let method = req.method().as_str().to_string();
    let start = Instant::now();
    let resp = next.run(req).await;
    metrics().record_request(
        &method,
        &route,
        resp.status().as_u16(),
        start.elapsed().as_secs_f64(),
    );
    resp
}

/// `GET /metrics`: the process's series and the database's gauges, read now.
pub async fn serve_metrics(State(state): State<AppState>) -> Response {
    let jobs_by_state = match state.store.count_jobs_by_state().await {
        Ok(by_state) => by_state,
        Err(e) => return ApiError::from(e).into_response(),
    };
    let db = DatabaseGauges {
        jobs_by_state,
        write_failures: WriteFailureKind::ALL
            .iter()
            .map(|k| (k.as_str(), state.store.write_failures(*k)))
            .collect(),
        writable: state.store.writability().await == Writability::Writable,
    };
    (
        StatusCode::OK,
        [(header::CONTENT_TYPE, METRICS_CONTENT_TYPE)],
        metrics().render(&db),
    )
        .into_response()
}
