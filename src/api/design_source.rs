//! Resolving the design of a request (inline, stored or preset) and checking it: first the
//! schema's own validation, then the engine's verdict on the formulas (`DesignError`).

use std::panic::AssertUnwindSafe;

use wetclutch_engine::{Design, SweepError};

use super::error::{ApiError, ApiResult};
use super::AppState;
use crate::jobs::sweep::design_error_fields;
use crate::schema::{DesignSpec, FieldError, Preset};

/// Speed at which the engine is asked to judge a design: low enough that nothing rubs and the
/// evaluation is cheap. Validity of a design does not depend on speed.
const CHECK_RPM: f64 = 10.0;

/// Where the design came from.
pub struct Resolved {
    pub design: DesignSpec,
    pub design_id: Option<String>,
    pub preset: Option<Preset>,
}

/// At most one of `design`, `design_id`, `preset`; none means the reference design.
pub async fn resolve(
    state: &AppState,
    design: Option<DesignSpec>,
    design_id: Option<String>,
    preset: Option<Preset>,
) -> ApiResult<Resolved> {
    let given: Vec<&str> = [
        ("design", design.is_some()),
        ("design_id", design_id.is_some()),
        ("preset", preset.is_some()),
    ]
    .into_iter()
    .filter_map(|(n, g)| g.then_some(n))
    .collect();
    if given.len() > 1 {
        return Err(ApiError::Invalid(
            given
                .iter()
                .map(|n| FieldError::new(*n, "give only one of design, design_id and preset"))
                .collect(),
        ));
    }
    if let Some(id) = design_id {
        let row = state.store.get_design(&id).await?;
        return match row {
            Some(row) => Ok(Resolved {
                design: row.design,
                design_id: Some(id),
                preset: None,
            }),
            None => Err(ApiError::invalid_field(
                "design_id",
                format!("no stored design has id `{id}`"),
            )),
        };
    }
    if let Some(p) = preset {
        return Ok(Resolved {
            design: p.design(),
            design_id: None,
            preset: Some(p),
        });
    }
    Ok(Resolved {
        design: design.unwrap_or_default(),
        design_id: None,
        preset: None,
    })
}

/// Schema validation and conversion to SI; errors are named `design.…`.
pub fn to_engine(spec: &DesignSpec) -> ApiResult<Design> {
    spec.to_engine()
        .map_err(|errs| ApiError::Invalid(errs.into_iter().map(|e| e.prefixed("design")).collect()))
}

/// Asks the engine whether it can evaluate the design (on a blocking thread). Only an explicit
/// `DesignError` rejects it; anything else is left for the job to report.
pub async fn engine_check(design: Design) -> ApiResult<()> {
    let verdict = tokio::task::spawn_blocking(move || {
        std::panic::catch_unwind(AssertUnwindSafe(|| {
            wetclutch_engine::evaluate_speed(&design, CHECK_RPM)
        }))
    })
    .await;
    match verdict {
        Ok(Ok(Err(SweepError::Invalid(e)))) => {
            Err(ApiError::Invalid(vec![design_error_fields(&e)]))
        }
        _ => Ok(()),
    }
}
