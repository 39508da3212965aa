//! Request and response bodies of the API (their OpenAPI schemas come from these types).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::report::{PointRecord, SummaryRecord};
use crate::schema::{DesignPatch, DesignSpec, JobKind, Preset};
use crate::store::designs::DesignRow;
use crate::store::jobs::{JobError, JobRow, JobState, ProgressDetail};

/// `POST /v1/evaluate`: one design at one speed, answered synchronously.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EvaluateRequest {
    /// Design fields laid over the base (`design_id`, `preset` or the reference design).
    #[schema(value_type = Option<DesignSpec>)]
    pub design: Option<DesignPatch>,
    /// Id of a stored design (the base of `design`; not with `preset`).
    pub design_id: Option<String>,
    /// A preset (the base of `design`; not with `design_id`).
    pub preset: Option<Preset>,
    /// Friction-plate speed [rpm].
    pub speed_rpm: f64,
}

#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct EvaluateResponse {
    pub point: PointRecord,
}

/// `POST /v1/designs`.
#[derive(Debug, Clone, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateDesignRequest {
    /// A label for people (at most 200 characters).
    pub name: Option<String>,
    /// The design's fields, laid over `preset` or the reference design.
    #[schema(value_type = Option<DesignSpec>)]
    pub design: Option<DesignPatch>,
    /// The preset the design starts from.
    pub preset: Option<Preset>,
}

#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct DesignView {
    pub id: String,
    pub name: Option<String>,
    /// The design with every default filled in.
    pub design: DesignSpec,
    /// RFC 3339 UTC.
    pub created_at: String,
    /// The name of the token that stored the design; null without a named token.
    pub submitted_by: Option<String>,
}

impl From<DesignRow> for DesignView {
    fn from(r: DesignRow) -> Self {
        Self {
            id: r.id,
            name: r.name,
            design: r.design,
            created_at: r.created_at,
            submitted_by: r.submitted_by,
        }
    }
}

#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct DesignPage {
    pub items: Vec<DesignView>,
    /// Pass as `cursor` for the next (older) page; null on the last page.
    pub next_cursor: Option<String>,
}

#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct PresetView {
    pub name: Preset,
    pub design: DesignSpec,
}

#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct ProgressView {
    /// Completed fraction in [0, 1].
    pub fraction: f64,
    /// What is running, for people. Programs read the same from the fields beside it.
    pub message: String,
    /// The message's parts as data: `stage`, `step` of `of`, `hypervolume`, each present
    /// only where the running job says it.
    #[serde(flatten)]
    pub detail: ProgressDetail,
}

/// Hypermedia links of a job.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobLinks {
    #[serde(rename = "self")]
    pub self_: String,
    pub events: String,
    pub cancel: String,
    /// The results, once the job succeeded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub result: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub csv: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub svg: Option<String>,
}

/// A job of any kind.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobView {
    pub id: String,
    pub kind: JobKind,
    pub state: JobState,
    pub progress: ProgressView,
    /// Attempts started so far (a crashed worker's attempt counts).
    pub attempt: i64,
    pub max_attempts: i64,
    pub cancel_requested: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    /// Why the job failed.
    pub error: Option<JobError>,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub updated_at: String,
    /// The name of the token that submitted the job; null without a named token.
    pub submitted_by: Option<String>,
    pub links: JobLinks,
}

impl From<&JobRow> for JobView {
    fn from(r: &JobRow) -> Self {
        let base = format!("/v1/jobs/{}", r.id);
        let succeeded = r.state == JobState::Succeeded;
        let (result, csv, svg) = match (r.kind, succeeded) {
            (JobKind::Sweep, true) => (
                Some(format!("/v1/sweeps/{}", r.id)),
                Some(format!("/v1/sweeps/{}/curve.csv", r.id)),
                Some(format!("/v1/sweeps/{}/curve.svg", r.id)),
            ),
            (JobKind::Optimization, true) => (
                Some(format!("/v1/optimizations/{}", r.id)),
                Some(format!("/v1/optimizations/{}/pareto.csv", r.id)),
                Some(format!("/v1/optimizations/{}/pareto.svg", r.id)),
            ),
            (JobKind::Calibration, true) => (
                Some(format!("/v1/calibrations/{}", r.id)),
                Some(format!("/v1/calibrations/{}/fit.csv", r.id)),
                Some(format!("/v1/calibrations/{}/fit.svg", r.id)),
            ),
            (JobKind::ToleranceStudy, true) => (
                Some(format!("/v1/tolerance-studies/{}", r.id)),
                Some(format!("/v1/tolerance-studies/{}/samples.csv", r.id)),
                Some(format!("/v1/tolerance-studies/{}/fan.svg", r.id)),
            ),
            (JobKind::Map, true) => (
                Some(format!("/v1/maps/{}", r.id)),
                Some(format!("/v1/maps/{}/map.csv", r.id)),
                None,
            ),
            _ => (None, None, None),
        };
        let error = r.error.as_deref().map(JobError::from_column);
        Self {
            id: r.id.clone(),
            kind: r.kind,
            state: r.state,
            progress: ProgressView {
                fraction: r.progress,
                message: r.progress_message.clone(),
                detail: r.progress_detail.clone(),
            },
            attempt: r.attempt,
            max_attempts: r.max_attempts,
            cancel_requested: r.cancel_requested,
            design_id: r.design_id.clone(),
            error,
            created_at: r.created_at.clone(),
            started_at: r.started_at.clone(),
            finished_at: r.finished_at.clone(),
            updated_at: r.updated_at.clone(),
            submitted_by: r.submitted_by.clone(),
            links: JobLinks {
                events: format!("{base}/events"),
                cancel: format!("{base}/cancel"),
                self_: base,
                result,
                csv,
                svg,
            },
        }
    }
}

#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct JobPage {
    pub items: Vec<JobView>,
    /// Pass as `cursor` for the next (older) page; null on the last page.
    pub next_cursor: Option<String>,
}

/// A finished sweep: its design, speeds, summary and points (same fields as the CSV).
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct SweepView {
    pub id: String,
    pub design: DesignSpec,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    pub summary: SummaryRecord,
    pub points: Vec<PointRecord>,
}

/// What `/healthz` and `/readyz` answer with 200: the process answers (`ok`), the database
/// answers and takes writes (`ready`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum HealthStatus {
    Ok,
    Ready,
}

#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Health {
    pub status: HealthStatus,
}
