//! Resolving the design of a request: the one base that needs the store, a stored design's
//! id, is looked up here; laying the request's fields over the base is the schema's
//! ([`DesignSource::resolve`]).

use super::error::{ApiError, ApiResult};
use super::AppState;
use crate::schema::{DesignSource, ResolvedDesign};

/// The design a source describes; an unknown stored id is an invalid `design_id`.
pub async fn resolve(state: &AppState, source: DesignSource) -> ApiResult<ResolvedDesign> {
    let stored = match source.stored_id() {
        Some(id) => state.store.get_design(id).await?.map(|row| row.design),
        None => None,
    };
    source.resolve(stored).map_err(ApiError::Invalid)
}
