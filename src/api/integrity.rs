//! What a job's stored state may claim: a succeeded job whose results are missing or partial
//! (a partial restore, a manual deletion) is reported as failed, never as an empty success.

use serde_json::json;

use super::error::ApiResult;
use super::AppState;
use crate::schema::JobKind;
use crate::store::jobs::{JobRow, JobState};

/// The job as it may be shown: `failed`, with the reason as its error, if it claims success
/// but its results are not all stored. The database is not changed, so restoring the rows
/// restores the success.
pub async fn checked(state: &AppState, mut row: JobRow) -> ApiResult<JobRow> {
    if row.state != JobState::Succeeded || row.kind != JobKind::Sweep {
        return Ok(row);
    }
    if let Some(problem) = state.store.sweep_results_problem(&row.id).await? {
        tracing::error!(job_id = %row.id, %problem, "succeeded job without its results");
        row.state = JobState::Failed;
        row.progress_message = "failed".into();
        row.error = Some(json!({ "message": problem }).to_string());
    }
    Ok(row)
}
