//! `POST /v1/comparisons` (issue 22): stored sweeps side by side, for a CI job as for the
//! workbench's overlay. Nothing is stored or computed beyond the alignment: the answer is
//! made from the sweeps' stored results (see [`crate::report::comparison`]).
//!
//! One route, three representations chosen by `Accept`, as a client asks for one resource in
//! the form it reads: `text/csv`, `image/svg+xml`, else JSON.

use axum::extract::State;
use axum::http::{header, HeaderMap};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Deserialize;
use utoipa::ToSchema;

use super::blocking::run_blocking;
use super::download::{self, attachment};
use super::error::{ApiError, ApiResult, Problem};
use super::extract::ApiJson;
use super::sweeps::{stored_sweep, StoredSweepJob};
use super::AppState;
use crate::report::comparison::{Comparison, StoredSweep, COMPARED_SWEEPS};
use crate::schema::FieldError;

/// The body of `POST /v1/comparisons`.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ComparisonRequest {
    /// Ids of 2 to 8 succeeded sweeps, each once; the first is the reference of the %
    /// differences.
    #[schema(min_items = 2, max_items = 8)]
    pub sweeps: Vec<String>,
}

/// The representation `Accept` asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Representation {
    Json,
    Csv,
    Svg,
}

impl Representation {
    /// The one of `application/json`, `text/csv` and `image/svg+xml` that `Accept` names
    /// first; JSON when it names none (`*/*`, no `Accept` at all).
    fn of(headers: &HeaderMap) -> Self {
        let accept = headers
            .get(header::ACCEPT)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_ascii_lowercase();
        [
            ("application/json", Representation::Json),
            ("text/csv", Representation::Csv),
            ("image/svg+xml", Representation::Svg),
        ]
        .into_iter()
        .filter_map(|(media, r)| accept.find(media).map(|at| (at, r)))
        .min_by_key(|&(at, _)| at)
        .map_or(Representation::Json, |(_, r)| r)
    }
}

/// Compares 2 to 8 succeeded sweeps: their curves on the speeds every one of them has (the
/// common speeds; sweeps without one are a 422), each one's stored summary, and % differences
/// against the first, 100·(this − first)/first (null where the first is 0 or either side has
/// no value). `Accept: text/csv` answers one row per sweep and common speed, `Accept:
/// image/svg+xml` the total-torque curves; anything else JSON.
#[utoipa::path(post, path = "/v1/comparisons", tag = "sweeps",
    request_body = ComparisonRequest,
    responses(
        (status = 200, description = "The comparison, in the representation `Accept` asks for",
            content(
                (Comparison = "application/json"),
                (String = "text/csv"),
                (String = "image/svg+xml"),
            )),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 404, body = Problem, content_type = "application/problem+json",
            description = "A listed sweep does not exist; the detail names its id and place"),
        (status = 409, body = Problem, content_type = "application/problem+json",
            description = "A listed sweep's stored results are damaged"),
        (status = 415, body = Problem, content_type = "application/problem+json"),
        (status = 422, body = Problem, content_type = "application/problem+json",
            description = "`sweeps` lists fewer than 2 or more than 8 ids, an id twice, a sweep that has not succeeded (`sweeps[k]`), or sweeps without a common speed"),
    ))]
pub async fn create_comparison(
    State(state): State<AppState>,
    headers: HeaderMap,
    ApiJson(body): ApiJson<ComparisonRequest>,
) -> ApiResult<Response> {
    let (min, max) = COMPARED_SWEEPS;
    let n = body.sweeps.len();
    if !(min..=max).contains(&n) {
        return Err(ApiError::Invalid(vec![FieldError::new(
            "sweeps",
            format!("must list {min} to {max} sweep ids, got {n}"),
        )]));
    }
    let mut errors = Vec::new();
    for (k, id) in body.sweeps.iter().enumerate() {
        if let Some(j) = body.sweeps[..k].iter().position(|other| other == id) {
            errors.push(FieldError::new(
                format!("sweeps[{k}]"),
                format!("repeats sweeps[{j}] (`{id}`)"),
            ));
        }
    }
    let mut sweeps = Vec::with_capacity(n);
    for (k, id) in body.sweeps.iter().enumerate() {
        match load(&state, k, id).await? {
            Ok(sweep) => sweeps.push(sweep),
            Err(error) => errors.push(error),
        }
    }
    if !errors.is_empty() {
        return Err(ApiError::Invalid(errors));
    }
    let comparison = Comparison::new(sweeps).ok_or_else(|| {
        ApiError::Invalid(vec![FieldError::new(
            "sweeps",
            "the sweeps have no speed in common; sweep them at shared speeds to compare them",
        )])
    })?;
    Ok(match Representation::of(&headers) {
        Representation::Json => Json(comparison).into_response(),
        Representation::Csv => attachment(
            "text/csv; charset=utf-8",
            "comparison.csv",
            comparison.to_csv(),
        ),
        Representation::Svg => {
            let svg = run_blocking("rendering the comparison", move || comparison.to_svg())
                .await?
                .map_err(ApiError::Internal)?;
            download::svg(svg)
        }
    })
}

/// Sweep `id`, listed at `sweeps[k]`, with its stored results: a 404 naming it when there is
/// no such sweep, its field error when it has not succeeded.
async fn load(state: &AppState, k: usize, id: &str) -> ApiResult<Result<StoredSweep, FieldError>> {
    match stored_sweep(state, id).await? {
        StoredSweepJob::Missing => Err(ApiError::NotFound(format!("sweep `{id}` (sweeps[{k}])"))),
        StoredSweepJob::Unfinished(job_state) => Ok(Err(FieldError::new(
            format!("sweeps[{k}]"),
            format!(
                "sweep `{id}` is {}; only succeeded sweeps can be compared",
                job_state.as_str()
            ),
        ))),
        StoredSweepJob::Done(stored) => {
            let (request, report) = *stored;
            Ok(Ok(StoredSweep {
                id: id.to_string(),
                design_id: request.design_id,
                preset: request.preset,
                report,
            }))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    fn accepting(accept: Option<&'static str>) -> Representation {
        let mut headers = HeaderMap::new();
        if let Some(a) = accept {
            headers.insert(header::ACCEPT, HeaderValue::from_static(a));
        }
        Representation::of(&headers)
    }

    #[test]
    fn accept_chooses_the_representation() {
        assert_eq!(accepting(None), Representation::Json);
        assert_eq!(accepting(Some("*/*")), Representation::Json);
        assert_eq!(accepting(Some("text/csv")), Representation::Csv);
        assert_eq!(accepting(Some("image/svg+xml")), Representation::Svg);
        assert_eq!(
            accepting(Some("image/svg+xml, text/csv;q=0.5")),
            Representation::Svg
        );
        assert_eq!(
            accepting(Some("application/json, text/csv")),
            Representation::Json
        );
        assert_eq!(
            accepting(Some("text/csv, application/json")),
            Representation::Csv
        );
    }
}
