//! One design at one speed, synchronously.

use axum::extract::State;
use axum::Json;
use wetclutch_engine::SweepError;

use super::design_source::resolve;
use super::error::{ApiError, ApiResult, Problem};
use super::extract::ApiJson;
use super::views::{EvaluateRequest, EvaluateResponse};
use super::AppState;
use crate::report::PointRecord;
use crate::schema::validate::check_evaluation_speed;
use crate::schema::DesignSource;
use crate::telemetry::metrics;

/// Evaluates the pack at one speed (docs/model.md §5.3, §6) and answers with the point. The engine
/// runs on a blocking thread under the evaluation budget (`--evaluate-timeout-s`).
#[utoipa::path(post, path = "/v1/evaluate", tag = "sweeps", request_body = EvaluateRequest,
    responses(
        (status = 200, body = EvaluateResponse),
        (status = 400, body = Problem, content_type = "application/problem+json"),
        (status = 415, body = Problem, content_type = "application/problem+json"),
        (status = 422, body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn evaluate(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<EvaluateRequest>,
) -> ApiResult<Json<EvaluateResponse>> {
    let rpm = req.speed_rpm;
    let speed_error = check_evaluation_speed(rpm).err();
    let resolved = match DesignSource::from_fields(req.design, req.design_id, req.preset) {
        Ok(source) => resolve(&state, source).await,
        Err(errors) => Err(ApiError::Invalid(errors)),
    };
    let design = resolved.and_then(|r| r.design.engine_design().map_err(ApiError::Invalid));
    let design = match (design, speed_error) {
        (Ok(d), None) => d,
        (Ok(_), Some(error)) => return Err(ApiError::Invalid(vec![error])),
        (Err(ApiError::Invalid(mut errs)), Some(error)) => {
            errs.push(error);
            return Err(ApiError::Invalid(errs));
        }
        (Err(e), _) => return Err(e),
    };
    let result = state
        .limits
        .run_evaluation(move || wetclutch_engine::evaluate_speed(&design, rpm))
        .await?;
    metrics().add_engine_evaluations(1);
    match result {
        Ok(p) => {
            let point = PointRecord::from(&p);
            if let Some(col) = point.non_finite_column() {
                return Err(ApiError::invalid_field(
                    "design",
                    format!("the model produced a non-finite {col} for this design"),
                ));
            }
            Ok(Json(EvaluateResponse { point }))
        }
        Err(SweepError::Invalid(e)) => Err(ApiError::Invalid(vec![e.prefixed("design")])),
        Err(e @ SweepError::NonFinite { .. }) => {
            Err(ApiError::invalid_field("design", e.to_string()))
        }
        Err(SweepError::Cancelled) => Err(ApiError::Internal("evaluation cancelled".into())),
    }
}
