//! Results of `tolerance_study` jobs (docs/model.md §10): one row per study with its result
//! (JSON: the nominal sweep, statistics, bands, sensitivity) and its samples table (CSV, as
//! rendered at completion), so that each retrieval route reads only what it serves. The charts
//! are drawn from the result when asked for.

use super::error::{StoreError, StoreResult};
use super::statements::{
    binds, fetch_at_most_one, run, stored_json_result, Statements, Transactional,
};
use crate::report::tolerance_study::{ToleranceArtefacts, ToleranceStudyResult};

/// Writes a study's results inside the caller's transaction, on either backend. A retried job
/// overwrites the results of an earlier attempt.
pub(super) async fn write_tolerance_study_results(
    conn: &mut impl Statements,
    job_id: &str,
    attempt: i64,
    a: &ToleranceArtefacts,
) -> StoreResult<()> {
    run(
        conn,
        "DELETE FROM tolerance_study_results WHERE job_id = $1",
        binds![job_id],
    )
    .await?;
    let result =
        serde_json::to_string(&a.result).map_err(|e| StoreError::Corrupt(e.to_string()))?;
    run(
        conn,
        "INSERT INTO tolerance_study_results (job_id, attempt, samples, sweeps, result, \
             samples_csv, created_at) \
         VALUES ($1, $2, $3, $4, $5, $6, {now})",
        binds![
            job_id,
            attempt,
            a.result.samples as i64,
            a.result.sweeps as i64,
            &result,
            &a.samples_csv,
        ],
    )
    .await?;
    Ok(())
}

/// The stored result, or `None` if the job has none (yet).
pub(super) async fn get_tolerance_study_result(
    conn: &mut impl Transactional,
    job_id: &str,
) -> StoreResult<Option<ToleranceStudyResult>> {
    stored_json_result(conn, "tolerance_study_results", "tolerance study", job_id).await
}

/// The samples table as CSV text, or `None` if the job has none (yet).
pub(super) async fn get_tolerance_study_samples_csv(
    conn: &mut impl Transactional,
    job_id: &str,
) -> StoreResult<Option<String>> {
    let row: Option<(String,)> = fetch_at_most_one(
        conn,
        "SELECT samples_csv FROM tolerance_study_results WHERE job_id = $1",
        binds![job_id],
    )
    .await?;
    Ok(row.map(|(text,)| text))
}
