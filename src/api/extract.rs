//! Request extractors whose rejections are problem documents naming the field.

use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::header::CONTENT_TYPE;
use axum::http::request::Parts;
use serde::de::DeserializeOwned;

use super::error::ApiError;
use crate::schema::{serde_field_error, FieldError};

/// A JSON body. Not JSON: 400; wrong type or unknown field: 422 with the field's path.
pub struct ApiJson<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequest<S> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let is_json = req
            .headers()
            .get(CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.split(';').next())
            .map(|m| {
                let m = m.trim().to_ascii_lowercase();
                m == "application/json" || (m.starts_with("application/") && m.ends_with("+json"))
            })
            .unwrap_or(false);
        if !is_json {
            return Err(ApiError::UnsupportedMediaType(
                "send the body as application/json".into(),
            ));
        }
        let bytes = Bytes::from_request(req, state).await.map_err(|rej| {
            if rej.status() == axum::http::StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::PayloadTooLarge
            } else {
                ApiError::BadRequest {
                    detail: rej.body_text(),
                    errors: vec![],
                }
            }
        })?;
        parse_json(&bytes).map(ApiJson)
    }
}

/// Parses a request body, naming the offending field of any error.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let fe = serde_field_error("", &e);
        use serde_json::error::Category;
        match e.inner().classify() {
            Category::Syntax | Category::Eof | Category::Io => ApiError::BadRequest {
                detail: format!("the body is not valid JSON: {}", e.inner()),
                errors: vec![FieldError::new(
                    if fe.field.is_empty() {
                        "body".into()
                    } else {
                        fe.field
                    },
                    fe.message,
                )],
            },
            Category::Data => ApiError::Invalid(vec![if fe.field.is_empty() {
                FieldError::new("body", fe.message)
            } else {
                fe
            }]),
        }
    })?;
    // Trailing characters after the value are a syntax error too.
    de.end().map_err(|e| ApiError::BadRequest {
        detail: format!("trailing data after the JSON value: {e}"),
        errors: vec![FieldError::new(
            "body",
            "trailing data after the JSON value",
        )],
    })?;
    Ok(value)
}

/// A query string; a malformed one is a 400 naming `query`.
pub struct ApiQuery<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequestParts<S> for ApiQuery<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, Self::Rejection> {
        axum::extract::Query::<T>::try_from_uri(&parts.uri)
            .map(|q| ApiQuery(q.0))
            .map_err(|rej| ApiError::BadRequest {
                detail: rej.body_text(),
                errors: vec![FieldError::new("query", rej.body_text())],
            })
    }
}
