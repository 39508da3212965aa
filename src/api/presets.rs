//! The named designs `smooth`, `radial` and `spiral70`, every default filled in.

use axum::extract::Path;
use axum::Json;

use super::error::{ApiError, ApiResult, Problem};
use super::views::PresetView;
use crate::schema::Preset;

/// The presets.
#[utoipa::path(get, path = "/v1/presets", tag = "designs", responses((status = 200, body = Vec<PresetView>)))]
pub async fn list_presets() -> Json<Vec<PresetView>> {
    Json(
        Preset::ALL
            .into_iter()
            .map(|p| PresetView {
                name: p,
                design: p.design(),
            })
            .collect(),
    )
}

/// One preset.
#[utoipa::path(get, path = "/v1/presets/{name}", tag = "designs",
    params(("name" = String, Path, description = "smooth, radial or spiral70")),
    responses(
        (status = 200, body = PresetView),
        (status = 404, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_preset(Path(name): Path<String>) -> ApiResult<Json<PresetView>> {
    let p =
        Preset::from_name(&name).ok_or_else(|| ApiError::NotFound(format!("preset `{name}`")))?;
    Ok(Json(PresetView {
        name: p,
        design: p.design(),
    }))
}
