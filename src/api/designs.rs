//! Stored designs.

use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::Json;
use serde::Deserialize;
use utoipa::IntoParams;

use super::auth::Caller;
use super::blocking::run_blocking;
use super::error::{ApiError, ApiResult, Problem};
use super::extract::{ApiJson, ApiQuery};
use super::views::{CreateDesignRequest, DesignPage, DesignView};
use super::{page_after, submitted_by_param, AppState};
use crate::schema::{DesignSource, FieldError};
use crate::store::deletion::DesignDeletion;

/// Stores a design (validated, every default filled in).
#[utoipa::path(post, path = "/v1/designs", tag = "designs", request_body = CreateDesignRequest,
    responses(
        (status = 201, body = DesignView, headers(("Location" = String, description = "/v1/designs/{id}"))),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 415, body = Problem, content_type = "application/problem+json"),
        (status = 422, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn create_design(
    State(state): State<AppState>,
    caller: Caller,
    ApiJson(req): ApiJson<CreateDesignRequest>,
) -> ApiResult<(StatusCode, HeaderMap, Json<DesignView>)> {
    let mut errors = vec![];
    if req.name.as_ref().is_some_and(|n| n.chars().count() > 200) {
        errors.push(FieldError::new("name", "at most 200 characters"));
    }
    let design = DesignSource::from_fields(req.design, None, req.preset)
        .and_then(|source| source.resolve(None))
        .map_err(|e| errors.extend(e));
    let design = match design {
        Ok(resolved) if errors.is_empty() => resolved.design,
        _ => return Err(ApiError::Invalid(errors)),
    };
    let checked = design.clone();
    run_blocking("the engine", move || checked.checked_engine_design())
        .await?
        .map_err(ApiError::Invalid)?;
    let row = state
        .store
        .insert_design(req.name.as_deref(), &design, caller.submitter())
        .await?;
    let mut headers = HeaderMap::new();
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/designs/{}", row.id)) {
        headers.insert(header::LOCATION, v);
    }
    Ok((StatusCode::CREATED, headers, Json(row.into())))
}

/// One stored design.
#[utoipa::path(get, path = "/v1/designs/{id}", tag = "designs",
    params(("id" = String, Path, description = "Design id")),
    responses(
        (status = 200, body = DesignView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_design(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<DesignView>> {
    let row = state
        .store
        .get_design(&id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("design `{id}`")))?;
    Ok(Json(row.into()))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct DesignListParams {
    /// Page size, 1..=100 (default 20).
    #[param(value_type = Option<u32>, minimum = 1, maximum = 100)]
    pub limit: Option<String>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
    /// Only designs stored by the token of this name.
    #[param(pattern = r"^[A-Za-z0-9._-]{1,64}$")]
    pub submitted_by: Option<String>,
}

/// Stored designs, newest first, optionally only those one token stored.
#[utoipa::path(get, path = "/v1/designs", tag = "designs", params(DesignListParams),
    responses(
        (status = 200, body = DesignPage),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 422, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn list_designs(
    State(state): State<AppState>,
    ApiQuery(q): ApiQuery<DesignListParams>,
) -> ApiResult<Json<DesignPage>> {
    let errors = submitted_by_param(q.submitted_by.as_deref()).err();
    let (limit, before) = page_after(
        errors.into_iter().collect(),
        q.limit.as_deref(),
        q.cursor.as_deref(),
    )?;
    let submitted_by = q.submitted_by.as_deref();
    let mut rows = state
        .store
        .list_designs(limit + 1, before, submitted_by)
        .await?;
    let next_cursor = if rows.len() > limit as usize {
        rows.truncate(limit as usize);
        rows.last().map(|r| r.seq.to_string())
    } else {
        None
    };
    Ok(Json(DesignPage {
        items: rows.into_iter().map(DesignView::from).collect(),
        next_cursor,
    }))
}

/// Deletes a stored design: the token that stored it may, and any `admin` token. A design a
/// job names (its `design_id`, or a calibration experiment's) stays, so every job's request
/// can still be traced to its design: 409 naming the job.
#[utoipa::path(delete, path = "/v1/designs/{id}", tag = "designs",
    params(("id" = String, Path, description = "Design id")),
    responses(
        (status = 204, description = "Deleted"),
        (status = 404, body = Problem, content_type = "application/problem+json"),
        (status = 409, body = Problem, content_type = "application/problem+json", description = "A job names the design"),
    ))]
pub async fn delete_design(
    State(state): State<AppState>,
    caller: Caller,
    Path(id): Path<String>,
) -> ApiResult<StatusCode> {
    let row = state
        .store
        .get_design(&id)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("design `{id}`")))?;
    caller.may_change(&format!("design `{id}`"), row.submitted_by.as_deref())?;
    match state.store.delete_design(&id).await? {
        DesignDeletion::Deleted => Ok(StatusCode::NO_CONTENT),
        DesignDeletion::NotFound => Err(ApiError::NotFound(format!("design `{id}`"))),
        DesignDeletion::UsedBy(job) => Err(ApiError::Conflict(format!(
            "design `{id}` is used by job `{job}`; delete the job first"
        ))),
    }
}
