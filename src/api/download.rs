//! The two shapes a stored artefact's bytes are answered in, the same for every job kind: a file
//! to save (`Content-Disposition: attachment` with the name a browser saves it under: the
//! workbench's download links and `curl -OJ` read it), and an SVG chart to show inline.

use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};

/// `body` as a download of type `content_type` named `filename`. The name is the service's own
/// (a fixed stem, the job id, an extension); were it ever not a valid header value, the body is
/// still answered, only without the suggested name.
pub fn attachment(content_type: &'static str, filename: &str, body: impl IntoResponse) -> Response {
    let mut resp = ([(header::CONTENT_TYPE, content_type)], body).into_response();
    if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{filename}\"")) {
        resp.headers_mut().insert(header::CONTENT_DISPOSITION, v);
    }
    resp
}

/// An SVG chart, shown in place (no `Content-Disposition`).
pub fn svg(body: String) -> Response {
    ([(header::CONTENT_TYPE, "image/svg+xml")], body).into_response()
}
