//! Results of `calibration` jobs: one row with the fitter's result (JSON) and the rendered CSV
//! and SVG of the fitted curves, so each retrieval route reads only what it serves.

use wetclutch_calibrate::CalibrationResult;

use super::error::{StoreError, StoreResult};
use super::statements::{
    binds, fetch_at_most_one, run, stored_json_result, Statements, Transactional,
};
use crate::report::calibration::CalibrationArtefacts;

/// Writes a calibration's artefacts inside the caller's transaction, on either backend. A
/// retried job overwrites the results of an earlier attempt.
pub(super) async fn write_calibration_results(
    conn: &mut impl Statements,
    job_id: &str,
    attempt: i64,
    a: &CalibrationArtefacts,
) -> StoreResult<()> {
    run(
        conn,
        "DELETE FROM calibration_results WHERE job_id = $1",
        binds![job_id],
    )
    .await?;
    let result =
        serde_json::to_string(&a.result).map_err(|e| StoreError::Corrupt(e.to_string()))?;
    run(
        conn,
        "INSERT INTO calibration_results (job_id, attempt, engine_evaluations, result, fit_csv, \
             fit_svg, created_at) \
         VALUES ($1, $2, $3, $4, $5, $6, {now})",
        binds![
            job_id,
            attempt,
            a.result.engine_evaluations as i64,
            &result,
            &a.fit_csv,
            &a.fit_svg,
        ],
    )
    .await?;
    Ok(())
}

/// A rendered artefact of a calibration.
#[derive(Debug, Clone, Copy)]
pub enum CalibrationArtefact {
    FitCsv,
    FitSvg,
}

impl CalibrationArtefact {
    fn column(self) -> &'static str {
        match self {
            CalibrationArtefact::FitCsv => "fit_csv",
            CalibrationArtefact::FitSvg => "fit_svg",
        }
    }
}

/// The stored result, or `None` if the job has none (yet).
pub(super) async fn get_calibration_result(
    conn: &mut impl Transactional,
    job_id: &str,
) -> StoreResult<Option<CalibrationResult>> {
    stored_json_result(conn, "calibration_results", "calibration", job_id).await
}

/// One rendered artefact as text, or `None` if the job has none (yet).
pub(super) async fn get_calibration_artefact(
    conn: &mut impl Transactional,
    job_id: &str,
    what: CalibrationArtefact,
) -> StoreResult<Option<String>> {
    let row: Option<(String,)> = fetch_at_most_one(
        conn,
        &format!(
            "SELECT {} FROM calibration_results WHERE job_id = $1",
            what.column()
        ),
        binds![job_id],
    )
    .await?;
    Ok(row.map(|(text,)| text))
}
