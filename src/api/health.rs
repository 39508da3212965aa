//! Liveness and readiness.

use axum::extract::State;
use axum::Json;

use super::error::{ApiError, ApiResult, Problem};
use super::views::{Health, HealthStatus};
use super::AppState;
use crate::store::{Writability, WriteFailureKind};

/// Liveness: the process answers.
#[utoipa::path(get, path = "/healthz", tag = "health", responses((status = 200, body = Health)))]
pub async fn healthz() -> Json<Health> {
    Json(Health {
        status: HealthStatus::Ok,
    })
}

/// Readiness: the database answers and takes writes.
///
/// Writability is checked with a real write, at most one per second. Not ready is a 503 whose
/// `detail` gives the reason; it turns ready by itself once the database takes writes again
/// (space freed, lock released).
#[utoipa::path(get, path = "/readyz", tag = "health", responses(
    (status = 200, body = Health),
    (status = 503, body = Problem, content_type = "application/problem+json"),
))]
pub async fn readyz(State(state): State<AppState>) -> ApiResult<Json<Health>> {
    if let Err(e) = state.store.ping().await {
        tracing::warn!(error = %e, "not ready: the database cannot be read");
        let why = match WriteFailureKind::of(&e) {
            Some(kind) => format!("the database cannot be read: {}", kind.describe()),
            None => "the database cannot be read".into(),
        };
        return Err(ApiError::NotReady(why));
    }
    let writability = state.store.writability().await;
    if let (Some(reason), Writability::Refused { detail, .. }) =
        (writability.reason(), &writability)
    {
        tracing::warn!(%detail, "not ready: {reason}");
        return Err(ApiError::NotReady(reason));
    }
    Ok(Json(Health {
        status: HealthStatus::Ready,
    }))
}
