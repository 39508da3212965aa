//! Deleting a job or a stored design on a user's request (`DELETE /v1/jobs/{id}`,
//! `DELETE /v1/designs/{id}`), never leaving a dangling reference:
//! - a job only once it has finished (its results, attempts and evaluation parts go with it,
//!   by `ON DELETE CASCADE`), and not while a stored design was saved from its front
//!   (`designs.source_job_id`), so a saved design can always be traced to its run;
//! - a design not while any job names it, as its `design_id` or anywhere in its request (a
//!   calibration's experiments each name their own).
//!
//! Each deletion is one transaction, whose order of statements is each dialect's own: SQLite's
//! (`sqlite/deletion.rs`) starts with its guarded `DELETE`, so that it holds the write lock from
//! its first statement; PostgreSQL's (`postgres/deletion.rs`) first locks the row, so that a
//! concurrent insert referencing it waits or is waited for.

use super::jobs::JobState;
use super::writes::WriteOutcome;

/// What deleting a job did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JobDeletion {
    Deleted,
    NotFound,
    /// Queued or running: it must finish, or be cancelled, first.
    Unfinished(JobState),
    /// The stored design of this id was saved from the job's front.
    SourceOf(String),
}

/// What deleting a design did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DesignDeletion {
    Deleted,
    NotFound,
    /// The job of this id names the design.
    UsedBy(String),
}

impl WriteOutcome for JobDeletion {
    fn changed(&self) -> bool {
        *self == JobDeletion::Deleted
    }
}

impl WriteOutcome for DesignDeletion {
    fn changed(&self) -> bool {
        *self == DesignDeletion::Deleted
    }
}

/// How a job's request names a design: as a JSON string (ids contain no character JSON
/// escapes, so the text is exactly this).
pub(crate) fn quoted(design_id: &str) -> String {
    format!("\"{design_id}\"")
}
