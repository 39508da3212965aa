//! The mapping from errors to HTTP: RFC 9457 `application/problem+json` with `type`, `title`,
//! `status`, `detail` and, for invalid input, an `errors` list naming each field. Server errors
//! are logged in full and answered without detail.

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::schema::FieldError;
use crate::store::{StoreError, WriteFailureKind};

pub const PROBLEM_JSON: &str = "application/problem+json";

/// Seconds a client is told to wait when the database cannot write (disk full, I/O errors):
/// space does not come back within a second.
pub const UNWRITABLE_RETRY_AFTER_S: u64 = 5;

/// An RFC 9457 problem document.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct Problem {
    /// A URI identifying the problem type.
    #[serde(rename = "type")]
    pub type_: String,
    pub title: String,
    pub status: u16,
    /// What went wrong, readable on its own: every problem has one (a validation problem's is
    /// its first error and how many more there are).
    pub detail: String,
    /// The offending fields of an invalid request.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<FieldError>,
}

/// Every error a handler can answer with.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// Malformed request (not JSON, bad query string): 400.
    #[error("bad request: {detail}")]
    BadRequest {
        detail: String,
        errors: Vec<FieldError>,
    },
    /// Well-formed but invalid content: 422 with every offending field.
    #[error("invalid request")]
    Invalid(Vec<FieldError>),
    /// The token may not do this (a missing scope, another token's job): 403.
    #[error("forbidden: {0}")]
    Forbidden(String),
    #[error("{0} not found")]
    NotFound(String),
    #[error("conflict: {0}")]
    Conflict(String),
    #[error("unsupported media type: {0}")]
    UnsupportedMediaType(String),
    #[error("request body too large")]
    PayloadTooLarge,
    /// The database is busy, locked, full or failing (`kind`, if known): 503 with `Retry-After`.
    /// `internal` is logged, never sent.
    #[error("unavailable: {internal}")]
    Unavailable {
        kind: Option<WriteFailureKind>,
        internal: String,
    },
    /// `/readyz`: the service cannot do its work; the reason is sent. 503.
    #[error("not ready: {0}")]
    NotReady(String),
    /// The job queue holds `max_queued` jobs: 429 with `Retry-After`.
    #[error("the job queue is full ({max_queued} queued)")]
    QueueFull { max_queued: i64, retry_after_s: u64 },
    /// A compute budget is exhausted for now (every evaluation slot busy): 503 with `Retry-After`.
    #[error("busy: {0}")]
    Busy(String),
    /// A synchronous computation overran its time budget: 504.
    #[error("timed out: {0}")]
    Timeout(String),
    #[error("internal error: {0}")]
    Internal(String),
}

impl ApiError {
    pub fn invalid_field(field: impl Into<String>, message: impl Into<String>) -> Self {
        ApiError::Invalid(vec![FieldError::new(field, message)])
    }

    fn parts(&self) -> (StatusCode, &'static str, &'static str) {
        match self {
            ApiError::BadRequest { .. } => {
                (StatusCode::BAD_REQUEST, "bad-request", "Malformed request")
            }
            ApiError::Invalid(_) => (
                StatusCode::UNPROCESSABLE_ENTITY,
                "validation",
                "Invalid request",
            ),
            ApiError::Forbidden(_) => (StatusCode::FORBIDDEN, "forbidden", "Forbidden"),
            ApiError::NotFound(_) => (StatusCode::NOT_FOUND, "not-found", "Not found"),
            ApiError::Conflict(_) => (StatusCode::CONFLICT, "conflict", "Conflict"),
            ApiError::UnsupportedMediaType(_) => (
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "unsupported-media-type",
                "Unsupported media type",
            ),
            ApiError::PayloadTooLarge => (
                StatusCode::PAYLOAD_TOO_LARGE,
                "payload-too-large",
                "Request body too large",
            ),
            ApiError::Unavailable { .. } => (
                StatusCode::SERVICE_UNAVAILABLE,
                "unavailable",
                "Service unavailable",
            ),
            ApiError::NotReady(_) => (StatusCode::SERVICE_UNAVAILABLE, "not-ready", "Not ready"),
            ApiError::QueueFull { .. } => (
                StatusCode::TOO_MANY_REQUESTS,
                "queue-full",
                "Job queue full",
            ),
            ApiError::Busy(_) => (StatusCode::SERVICE_UNAVAILABLE, "busy", "Busy"),
            ApiError::Timeout(_) => (
                StatusCode::GATEWAY_TIMEOUT,
                "timeout",
                "Computation timed out",
            ),
            ApiError::Internal(_) => (
                StatusCode::INTERNAL_SERVER_ERROR,
                "internal",
                "Internal server error",
            ),
        }
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        if e.is_unavailable() {
            ApiError::Unavailable {
                kind: WriteFailureKind::of(&e),
                internal: e.to_string(),
            }
        } else {
            ApiError::Internal(e.to_string())
        }
    }
}

/// Builds a problem response for a bare status (used for errors produced by middleware). With
/// no `detail`, the detail names the status, so that every problem has one.
pub fn problem_response(
    status: StatusCode,
    slug: &str,
    title: &str,
    detail: Option<String>,
    errors: Vec<FieldError>,
) -> Response {
    let body = Problem {
        type_: format!("urn:wetclutch:problem:{slug}"),
        title: title.to_string(),
        status: status.as_u16(),
        detail: detail.unwrap_or_else(|| status_detail(status)),
        errors,
    };
    let mut resp = (status, axum::Json(body)).into_response();
    resp.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
    resp
}

/// The detail of a problem that has nothing more specific to say than its status.
fn status_detail(status: StatusCode) -> String {
    match status.canonical_reason() {
        Some(reason) => format!("the request failed: {} {reason}", status.as_u16()),
        None => format!("the request failed with status {}", status.as_u16()),
    }
}

/// The detail of a 500: what failed is logged, never sent.
const INTERNAL_DETAIL: &str =
    "the server could not handle the request; the error is in its log under this request's x-request-id";

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let (status, slug, title) = self.parts();
        let retry_after = match &self {
            ApiError::QueueFull { retry_after_s, .. } => Some(*retry_after_s),
            ApiError::Unavailable {
                kind: Some(WriteFailureKind::Full | WriteFailureKind::Io),
                ..
            } => Some(UNWRITABLE_RETRY_AFTER_S),
            ApiError::Unavailable { .. } | ApiError::Busy(_) | ApiError::NotReady(_) => Some(1),
            _ => None,
        };
        let (detail, errors) = match self {
            ApiError::BadRequest { detail, errors } => (Some(detail), errors),
            ApiError::Invalid(errors) => (Some(invalid_detail(&errors)), errors),
            ApiError::NotFound(what) => (Some(format!("{what} not found")), vec![]),
            ApiError::Forbidden(d) | ApiError::Conflict(d) | ApiError::UnsupportedMediaType(d) => {
                (Some(d), vec![])
            }
            ApiError::PayloadTooLarge => (Some("the request body exceeds 1 MiB".into()), vec![]),
            ApiError::Unavailable { kind, internal } => {
                tracing::warn!(detail = %internal, "answering 503");
                let detail = match kind {
                    Some(k @ (WriteFailureKind::Full | WriteFailureKind::Io)) => format!(
                        "the database cannot take writes: {}; retry in {UNWRITABLE_RETRY_AFTER_S} s",
                        k.describe()
                    ),
                    Some(WriteFailureKind::Unreachable) => {
                        "the database server cannot be reached; retry in 1 s".into()
                    }
                    _ => "the database is temporarily unavailable; retry later".into(),
                };
                (Some(detail), vec![])
            }
            ApiError::NotReady(reason) => (Some(reason), vec![]),
            ApiError::QueueFull {
                max_queued,
                retry_after_s,
            } => (
                Some(format!(
                    "{max_queued} jobs are queued (--max-queued); retry in {retry_after_s} s"
                )),
                vec![],
            ),
            ApiError::Busy(d) | ApiError::Timeout(d) => (Some(d), vec![]),
            ApiError::Internal(d) => {
                tracing::error!(detail = %d, "internal error");
                (Some(INTERNAL_DETAIL.to_string()), vec![])
            }
        };
        let mut resp = problem_response(status, slug, title, detail, errors);
        if let Some(s) = retry_after {
            resp.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(s));
        }
        resp
    }
}

pub type ApiResult<T> = Result<T, ApiError>;

/// The `detail` of a validation problem, readable on its own: the first error as
/// "field: message", then how many more the `errors` list holds.
pub fn invalid_detail(errors: &[FieldError]) -> String {
    match errors {
        [] => "the request is invalid".into(),
        [only] => only.to_string(),
        [first, rest @ ..] => format!("{first} (and {} more)", rest.len()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The problem document of a response.
    async fn problem_of(resp: Response) -> Problem {
        let bytes = axum::body::to_bytes(resp.into_body(), 1 << 20)
            .await
            .unwrap();
        serde_json::from_slice(&bytes).unwrap()
    }

    #[tokio::test]
    async fn every_error_answers_a_detail_and_a_500_keeps_its_cause_to_the_log() {
        let errors = [
            ApiError::BadRequest {
                detail: "not JSON".into(),
                errors: vec![],
            },
            ApiError::Invalid(vec![]),
            ApiError::NotFound("job `x`".into()),
            ApiError::Conflict("already done".into()),
            ApiError::UnsupportedMediaType("text/plain".into()),
            ApiError::PayloadTooLarge,
            ApiError::Unavailable {
                kind: None,
                internal: "locked".into(),
            },
            ApiError::NotReady("no database".into()),
            ApiError::QueueFull {
                max_queued: 3,
                retry_after_s: 5,
            },
            ApiError::Busy("every slot".into()),
            ApiError::Timeout("10 s".into()),
            ApiError::Internal("secret cause".into()),
        ];
        for e in errors {
            let what = format!("{e:?}");
            let p = problem_of(e.into_response()).await;
            assert!(!p.detail.trim().is_empty(), "{what}: empty detail");
            assert!(!p.detail.contains("secret"), "{what}: {}", p.detail);
        }
    }

    #[tokio::test]
    async fn a_bare_status_without_a_detail_gets_one_naming_it() {
        let resp = problem_response(
            StatusCode::NOT_ACCEPTABLE,
            "not-acceptable",
            "Not Acceptable",
            None,
            vec![],
        );
        assert_eq!(
            problem_of(resp).await.detail,
            "the request failed: 406 Not Acceptable"
        );
    }
}
