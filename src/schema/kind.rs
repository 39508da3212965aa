//! The job kinds.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// The kind of a job: which request it holds, which executor runs it and which results module
/// stores what it produces. The one list of kinds, from the `kind` column to the OpenAPI
/// document (whose schema lists the [`JobKind::PUBLIC`] ones). The set is closed: a new kind
/// comes with the migration of its results tables, and a binary refuses a database migrated by
/// a newer one, so no node ever reads a kind it does not know.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobKind {
    Sweep,
    Optimization,
    Calibration,
    /// A tolerance study (docs/model.md §10): a design's inputs sampled, one sweep per sample.
    ToleranceStudy,
    /// A drag map (docs/model.md §11): one sweep per (oil temperature, supply flow) slice.
    Map,
    /// A part of a fanned-out optimisation's evaluations: internal, never listed or served
    /// (see [`crate::store::fan_out`]).
    Evaluation,
}

impl JobKind {
    /// The kinds users submit, list and filter by.
    pub const PUBLIC: [JobKind; 5] = [
        JobKind::Sweep,
        JobKind::Optimization,
        JobKind::Calibration,
        JobKind::ToleranceStudy,
        JobKind::Map,
    ];

    /// The kind's name in the `kind` column and in the API.
    pub fn as_str(self) -> &'static str {
        match self {
            JobKind::Sweep => "sweep",
            JobKind::Optimization => "optimization",
            JobKind::Calibration => "calibration",
            JobKind::ToleranceStudy => "tolerance_study",
            JobKind::Map => "map",
            JobKind::Evaluation => "evaluation",
        }
    }

    /// What a message calls a job of the kind.
    pub fn noun(self) -> &'static str {
        match self {
            JobKind::Sweep => "sweep",
            JobKind::Optimization => "optimisation",
            JobKind::Calibration => "calibration",
            JobKind::ToleranceStudy => "tolerance study",
            JobKind::Map => "drag map",
            JobKind::Evaluation => "evaluation part",
        }
    }

    /// A kind users see, by name.
    pub fn parse_public(s: &str) -> Option<JobKind> {
        JobKind::PUBLIC.into_iter().find(|k| k.as_str() == s)
    }
}

impl std::fmt::Display for JobKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A `kind` column holding none of [`JobKind`]'s names.
#[derive(Debug, thiserror::Error)]
#[error("unknown job kind {0:?}")]
pub struct UnknownJobKind(String);

/// The `kind` column is text on both backends.
impl TryFrom<String> for JobKind {
    type Error = UnknownJobKind;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        [
            JobKind::Sweep,
            JobKind::Optimization,
            JobKind::Calibration,
            JobKind::ToleranceStudy,
            JobKind::Map,
            JobKind::Evaluation,
        ]
        .into_iter()
        .find(|k| k.as_str() == s)
        .ok_or(UnknownJobKind(s))
    }
}

/// The schema of the public kinds only (parts are internal).
impl utoipa::PartialSchema for JobKind {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        utoipa::openapi::ObjectBuilder::new()
            .schema_type(utoipa::openapi::schema::Type::String)
            .enum_values(Some(JobKind::PUBLIC.map(JobKind::as_str)))
            .description(Some(
                "The kinds of job the service runs: a closed set, so that a misspelt `?kind=` is \
                 an error\nand not an empty page.",
            ))
            .into()
    }
}

impl ToSchema for JobKind {}
