//! Resolving the design of a request: the one source that needs the store, a stored design's
//! id. The choice of source itself is the schema's ([`DesignSource`]).

use super::error::{ApiError, ApiResult};
use super::AppState;
use crate::schema::{DesignSource, ResolvedDesign};

/// The design a source names; an unknown stored id is an invalid `design_id`.
pub async fn resolve(state: &AppState, source: DesignSource) -> ApiResult<ResolvedDesign> {
    let id = match source {
        DesignSource::Stored(id) => id,
        other => {
            return ResolvedDesign::without_lookup(other)
                .ok_or_else(|| ApiError::Internal("a stored design needs a lookup".into()))
        }
    };
    match state.store.get_design(&id).await? {
        Some(row) => Ok(ResolvedDesign {
            design: row.design,
            design_id: Some(id),
            preset: None,
        }),
        None => Err(ApiError::invalid_field(
            "design_id",
            format!("no stored design has id `{id}`"),
        )),
    }
}
