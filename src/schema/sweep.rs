//! Sweep requests: the body of `POST /v1/sweeps` and the stored, normalised request a sweep
//! job runs, with the one path from it to the engine's inputs ([`SweepJobRequest::prepare`]).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_engine::Design;

use super::source::ResolvedDesign;
use super::validate::check_grid_budget;
use super::{
    engine_verdict, DesignPatch, DesignSpec, FieldError, JobKind, JobRequest, Preset, SpeedSpec,
};

/// `POST /v1/sweeps`: a design (inline, stored or preset; default: the reference design) and
/// its speeds, either a range (default 100…6000 rpm in 100 rpm steps) or a list.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepRequest {
    /// Design fields laid over the base (`design_id`, `preset` or the reference design).
    #[schema(value_type = Option<DesignSpec>)]
    pub design: Option<DesignPatch>,
    /// Id of a stored design (the base of `design`; not with `preset`).
    pub design_id: Option<String>,
    /// A preset (the base of `design`; not with `design_id`).
    pub preset: Option<Preset>,
    /// First speed of the range [rpm].
    pub from_rpm: Option<f64>,
    /// Last speed of the range [rpm], included when on the grid.
    pub to_rpm: Option<f64>,
    /// Step of the range [rpm].
    pub step_rpm: Option<f64>,
    /// Explicit speeds [rpm] instead of a range (at most 10 000).
    pub speeds_rpm: Option<Vec<f64>>,
}

impl SweepRequest {
    /// The stored request for this body on its resolved design.
    pub fn normalise(self, resolved: ResolvedDesign) -> SweepJobRequest {
        SweepJobRequest {
            preset: resolved.preset,
            design_id: resolved.design_id,
            design: resolved.design,
            from_rpm: self.from_rpm,
            to_rpm: self.to_rpm,
            step_rpm: self.step_rpm,
            speeds_rpm: self.speeds_rpm,
        }
    }
}

/// The stored, normalised request of a sweep job: the resolved design with every default filled
/// in, where it came from, and the speeds as requested.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepJobRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    pub design: DesignSpec,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_rpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to_rpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_rpm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds_rpm: Option<Vec<f64>>,
}

/// What a sweep job runs: the engine's design and the speeds [rpm], in request order.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    pub design: Design,
    pub speeds_rpm: Vec<f64>,
}

impl SweepJobRequest {
    pub fn speed_spec(&self) -> Result<SpeedSpec, Vec<FieldError>> {
        SpeedSpec::from_parts(
            self.from_rpm,
            self.to_rpm,
            self.step_rpm,
            self.speeds_rpm.as_deref(),
        )
    }
}

impl JobRequest for SweepJobRequest {
    const KIND: JobKind = JobKind::Sweep;
    type Plan = SweepPlan;

    fn design_id(&self) -> Option<&str> {
        self.design_id.as_deref()
    }

    fn settings_errors(&self) -> Vec<FieldError> {
        self.speed_spec().err().unwrap_or_default()
    }

    /// The design's and the speeds' errors together, then the grid budget, then the engine's
    /// verdict on the design.
    fn prepare(&self) -> Result<SweepPlan, Vec<FieldError>> {
        let design = self.design.engine_design();
        let speeds = self.speed_spec();
        let (design, speeds) = match (design, speeds) {
            (Ok(d), Ok(s)) => (d, s.speeds()),
            (Err(mut errs), Err(more)) => {
                errs.extend(more);
                return Err(errs);
            }
            (Err(errs), Ok(_)) | (Ok(_), Err(errs)) => return Err(errs),
        };
        check_grid_budget(&self.design, speeds.len()).map_err(|e| vec![e])?;
        engine_verdict(&design).map_err(|e| vec![e])?;
        Ok(SweepPlan {
            design,
            speeds_rpm: speeds,
        })
    }
}
