//! Request-wide middleware: every error answered as a problem document, and the log span of
//! each request.

use axum::body::Body;
use axum::extract::Request;
use axum::http::{header, HeaderMap, StatusCode};
use axum::middleware::Next;
use axum::response::Response;

use super::error::{problem_response, PROBLEM_JSON};

/// Turns bare error responses of middleware and axum rejections (404, 405, 408, 413, …) into
/// problem documents, so every error of the API has the same shape.
pub(super) async fn problem_for_bare_errors(req: Request, next: Next) -> Response {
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

/// The span of one request: its id (from `x-request-id`), method and path, so every log line
/// of the request carries them.
pub(super) fn request_span(req: &axum::http::Request<Body>) -> tracing::Span {
    let id = request_id(req.headers()).unwrap_or("-");
    tracing::info_span!("http", request_id = %id, method = %req.method(), path = %req.uri().path())
}

/// The request's `x-request-id` (always set: the outermost layer makes one when the client
/// sent none).
pub(super) fn request_id(headers: &HeaderMap) -> Option<&str> {
    headers.get(X_REQUEST_ID).and_then(|v| v.to_str().ok())
}

/// The header that identifies a request in logs and in the jobs it creates.
pub(super) const X_REQUEST_ID: &str = "x-request-id";
