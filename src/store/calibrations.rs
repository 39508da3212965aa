//! Results of `calibration` jobs: one row with the fitter's result (JSON) and the rendered CSV
//! and SVG of the fitted curves, so each retrieval route reads only what it serves.

use sqlx::Row;
use wetclutch_calibrate::CalibrationResult;

use super::statements::{binds, run, Statements};
use super::{Sqlite, StoreError, StoreResult};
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
    pub(super) fn column(self) -> &'static str {
        match self {
            CalibrationArtefact::FitCsv => "fit_csv",
            CalibrationArtefact::FitSvg => "fit_svg",
        }
    }
}

impl Sqlite {
    /// The stored result, or `None` if the job has none (yet).
    pub async fn get_calibration_result(
        &self,
        job_id: &str,
    ) -> StoreResult<Option<CalibrationResult>> {
        let row = sqlx::query("SELECT result FROM calibration_results WHERE job_id = ?")
            .bind(job_id)
            .fetch_optional(self.reader())
            .await?;
        row.map(|r| {
            let text: String = r.try_get("result")?;
            serde_json::from_str(&text)
                .map_err(|e| StoreError::Corrupt(format!("calibration {job_id} result: {e}")))
        })
        .transpose()
    }

    /// One rendered artefact as text, or `None` if the job has none (yet).
    pub async fn get_calibration_artefact(
        &self,
        job_id: &str,
        what: CalibrationArtefact,
    ) -> StoreResult<Option<String>> {
        let row = sqlx::query(&format!(
            "SELECT {} AS v FROM calibration_results WHERE job_id = ?",
            what.column()
        ))
        .bind(job_id)
        .fetch_optional(self.reader())
        .await?;
        row.map(|r| r.try_get::<String, _>("v").map_err(StoreError::from))
            .transpose()
    }
}
