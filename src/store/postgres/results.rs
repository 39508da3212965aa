//! Designs and each kind's results on PostgreSQL (the statements of
//! [`crate::store::designs`], [`crate::store::sweeps`], [`crate::store::optimizations`] and
//! [`crate::store::calibrations`]; the row conversions are theirs).

use sqlx::{FromRow, PgConnection, Row};
use wetclutch_calibrate::CalibrationResult;

use super::Postgres;
use crate::report::calibration::CalibrationArtefacts;
use crate::report::pareto::{Artefacts, OptimizationSummary};
use crate::report::SweepReport;
use crate::schema::DesignSpec;
use crate::store::calibrations::CalibrationArtefact;
use crate::store::designs::{DesignRow, FrontDesignSource, SavedFrontDesign};
use crate::store::optimizations::{stage_from_row, RunArtefact, StageArtefact, StageRow};
use crate::store::queue::JobResults;
use crate::store::sweeps::{bind_point, report_from_rows, INSERT_POINTS, POINTS_PER_INSERT};
use crate::store::{StoreError, StoreResult};

fn to_json<T: serde::Serialize>(value: &T) -> StoreResult<String> {
    serde_json::to_string(value).map_err(|e| StoreError::Corrupt(e.to_string()))
}

/// Writes a succeeded job's results inside the caller's transaction. A retried job overwrites
/// the results of an earlier attempt (dependent rows go with them by cascade).
pub(super) async fn write_job_results(
    conn: &mut PgConnection,
    job_id: &str,
    attempt: i64,
    results: &JobResults,
) -> StoreResult<()> {
    match results {
        JobResults::Sweep(report) => write_sweep(conn, job_id, attempt, report).await,
        JobResults::Optimization(a) => write_optimization(conn, job_id, attempt, a).await,
        JobResults::Calibration(a) => write_calibration(conn, job_id, attempt, a).await,
        JobResults::EvaluationPart(part) => super::fan_out::write_evaluation_part(conn, part).await,
        JobResults::Nothing => Ok(()),
    }
}

async fn write_sweep(
    conn: &mut PgConnection,
    job_id: &str,
    attempt: i64,
    report: &SweepReport,
) -> StoreResult<()> {
    sqlx::query("DELETE FROM sweep_results WHERE job_id = $1")
        .bind(job_id)
        .execute(&mut *conn)
        .await?;
    let s = &report.summary;
    sqlx::query(
        "INSERT INTO sweep_results (job_id, attempt, point_count, peak_low_speed_torque_nm, peak_low_speed_rpm, \
             critical_rubbing_rpm, sustained_rubbing_rpm, contact_bands, torque_at_max_speed_nm, mean_power_loss_w, \
             contact_area_coefficient, created_at) \
         VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, wetclutch_now())",
    )
    .bind(job_id)
    .bind(attempt)
    .bind(report.points.len() as i64)
    .bind(s.peak_low_speed_torque_nm)
    .bind(s.peak_low_speed_rpm)
    .bind(s.critical_rubbing_rpm)
    .bind(s.sustained_rubbing_rpm)
    .bind(to_json(&s.contact_bands)?)
    .bind(s.torque_at_max_speed_nm)
    .bind(s.mean_power_loss_w)
    .bind(s.contact_area_coefficient)
    .execute(&mut *conn)
    .await?;
    for (chunk_no, chunk) in report.points.chunks(POINTS_PER_INSERT).enumerate() {
        let mut qb = sqlx::QueryBuilder::new(INSERT_POINTS);
        qb.push_values(chunk.iter().enumerate(), |b, (i, p)| {
            bind_point(b, job_id, (chunk_no * POINTS_PER_INSERT + i) as i64, p);
        });
        qb.build().execute(&mut *conn).await?;
    }
    Ok(())
}

async fn write_optimization(
    conn: &mut PgConnection,
    job_id: &str,
    attempt: i64,
    a: &Artefacts,
) -> StoreResult<()> {
    sqlx::query("DELETE FROM optimization_results WHERE job_id = $1")
        .bind(job_id)
        .execute(&mut *conn)
        .await?;
    sqlx::query(
        "INSERT INTO optimization_results (job_id, attempt, strategy, mode, seed, true_evaluations, \
             stage_count, summary, knee, comparison, pareto_csv, pareto_svg, comparison_svg, created_at) \
         VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, wetclutch_now())",
    )
    .bind(job_id)
    .bind(attempt)
    .bind(&a.summary.strategy)
    .bind(&a.summary.mode)
    // BIGINT is signed 64-bit: the seed is stored by its bits, as on SQLite.
    .bind(a.summary.seed as i64)
    .bind(a.summary.true_evaluations as i64)
    .bind(a.stages.len() as i64)
    .bind(to_json(&a.summary)?)
    .bind(&a.knee_json)
    .bind(&a.comparison_json)
    .bind(&a.pareto_csv)
    .bind(&a.pareto_svg)
    .bind(&a.comparison_svg)
    .execute(&mut *conn)
    .await?;
    for (idx, s) in a.stages.iter().enumerate() {
        sqlx::query(
            "INSERT INTO optimization_stages (job_id, idx, name, variables, samples, screened_out, \
                 sensitivity, surrogate, pareto, rejected, history, hypervolume_reference, scalarised, knee) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14)",
        )
        .bind(job_id)
        .bind(idx as i64)
        .bind(&s.name)
        .bind(&s.variables_json)
        .bind(&s.samples_json)
        .bind(s.screened_out as i64)
        .bind(&s.sensitivity_json)
        .bind(&s.surrogate_json)
        .bind(&s.pareto_json)
        .bind(&s.rejected_json)
        .bind(&s.history_json)
        .bind(&s.hypervolume_reference_json)
        .bind(&s.scalarised_json)
        .bind(s.knee.map(|k| k as i64))
        .execute(&mut *conn)
        .await?;
    }
    Ok(())
}

async fn write_calibration(
    conn: &mut PgConnection,
    job_id: &str,
    attempt: i64,
    a: &CalibrationArtefacts,
) -> StoreResult<()> {
    sqlx::query("DELETE FROM calibration_results WHERE job_id = $1")
        .bind(job_id)
        .execute(&mut *conn)
        .await?;
    sqlx::query(
        "INSERT INTO calibration_results (job_id, attempt, engine_evaluations, result, fit_csv, \
             fit_svg, created_at) \
         VALUES ($1, $2, $3, $4, $5, $6, wetclutch_now())",
    )
    .bind(job_id)
    .bind(attempt)
    .bind(a.result.engine_evaluations as i64)
    .bind(to_json(&a.result)?)
    .bind(&a.fit_csv)
    .bind(&a.fit_svg)
    .execute(&mut *conn)
    .await?;
    Ok(())
}

impl Postgres {
    pub async fn insert_design(
        &self,
        name: Option<&str>,
        design: &DesignSpec,
    ) -> StoreResult<DesignRow> {
        let id = uuid::Uuid::now_v7().to_string();
        let spec = to_json(design)?;
        let row = self
            .observed(async {
                Ok(sqlx::query(
                    "INSERT INTO designs (id, name, spec, created_at) \
                     VALUES ($1, $2, $3::json, wetclutch_now()) RETURNING *",
                )
                .bind(&id)
                .bind(name)
                .bind(spec)
                .fetch_optional(&self.pool)
                .await?)
            })
            .await?
            .ok_or_else(|| StoreError::Corrupt("an insert returned no row".into()))?;
        Ok(DesignRow::from_row(&row)?)
    }

    pub async fn save_front_design(
        &self,
        name: &str,
        design: &DesignSpec,
        source: FrontDesignSource<'_>,
    ) -> StoreResult<SavedFrontDesign> {
        let id = uuid::Uuid::now_v7().to_string();
        let spec = to_json(design)?;
        let index = source.index as i64;
        let inserted = self
            .observed(async {
                Ok(sqlx::query(
                    "INSERT INTO designs (id, name, spec, created_at, source_job_id, source_front_index) \
                     VALUES ($1, $2, $3::json, wetclutch_now(), $4, $5) \
                     ON CONFLICT (source_job_id, source_front_index) WHERE source_job_id IS NOT NULL \
                     DO NOTHING RETURNING *",
                )
                .bind(&id)
                .bind(name)
                .bind(spec)
                .bind(source.job_id)
                .bind(index)
                .fetch_optional(&self.pool)
                .await?)
            })
            .await?;
        if let Some(row) = inserted {
            return Ok(SavedFrontDesign {
                row: DesignRow::from_row(&row)?,
                created: true,
            });
        }
        let row = sqlx::query(
            "SELECT * FROM designs WHERE source_job_id = $1 AND source_front_index = $2",
        )
        .bind(source.job_id)
        .bind(index)
        .fetch_optional(&self.pool)
        .await?
        .ok_or_else(|| StoreError::Corrupt("a conflicting front design is not there".into()))?;
        Ok(SavedFrontDesign {
            row: DesignRow::from_row(&row)?,
            created: false,
        })
    }

    pub async fn get_design(&self, id: &str) -> StoreResult<Option<DesignRow>> {
        let row = sqlx::query("SELECT * FROM designs WHERE id = $1")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?;
        Ok(row.as_ref().map(DesignRow::from_row).transpose()?)
    }

    pub async fn list_designs(
        &self,
        limit: u32,
        before_seq: Option<i64>,
    ) -> StoreResult<Vec<DesignRow>> {
        let rows = sqlx::query("SELECT * FROM designs WHERE seq < $1 ORDER BY seq DESC LIMIT $2")
            .bind(before_seq.unwrap_or(i64::MAX))
            .bind(i64::from(limit))
            .fetch_all(&self.pool)
            .await?;
        Ok(rows
            .iter()
            .map(DesignRow::from_row)
            .collect::<Result<_, _>>()?)
    }

    pub async fn get_sweep_report(&self, job_id: &str) -> StoreResult<Option<SweepReport>> {
        // One snapshot for the summary and its points.
        let mut tx = self.pool.begin().await?;
        sqlx::query("SET TRANSACTION ISOLATION LEVEL REPEATABLE READ, READ ONLY")
            .execute(&mut *tx)
            .await?;
        let Some(summary) = sqlx::query("SELECT * FROM sweep_results WHERE job_id = $1")
            .bind(job_id)
            .fetch_optional(&mut *tx)
            .await?
        else {
            return Ok(None);
        };
        let points = sqlx::query("SELECT * FROM sweep_points WHERE job_id = $1 ORDER BY idx")
            .bind(job_id)
            .fetch_all(&mut *tx)
            .await?;
        tx.commit().await?;
        report_from_rows(job_id, &summary, &points).map(Some)
    }

    pub async fn get_optimization_summary(
        &self,
        job_id: &str,
    ) -> StoreResult<Option<OptimizationSummary>> {
        let text: Option<String> =
            sqlx::query_scalar("SELECT summary FROM optimization_results WHERE job_id = $1")
                .bind(job_id)
                .fetch_optional(&self.pool)
                .await?;
        text.map(|t| {
            serde_json::from_str(&t)
                .map_err(|e| StoreError::Corrupt(format!("optimisation summary: {e}")))
        })
        .transpose()
    }

    pub async fn get_optimization_artefact(
        &self,
        job_id: &str,
        what: RunArtefact,
    ) -> StoreResult<Option<String>> {
        Ok(sqlx::query_scalar(&format!(
            "SELECT {} FROM optimization_results WHERE job_id = $1",
            what.column()
        ))
        .bind(job_id)
        .fetch_optional(&self.pool)
        .await?)
    }

    pub async fn get_optimization_stages(
        &self,
        job_id: &str,
        what: StageArtefact,
    ) -> StoreResult<Vec<StageRow>> {
        let rows = sqlx::query(&what.select_sql("$1"))
            .bind(job_id)
            .fetch_all(&self.pool)
            .await?;
        rows.iter().map(|r| stage_from_row(r, what)).collect()
    }

    pub async fn get_calibration_result(
        &self,
        job_id: &str,
    ) -> StoreResult<Option<CalibrationResult>> {
        let row = sqlx::query("SELECT result FROM calibration_results WHERE job_id = $1")
            .bind(job_id)
            .fetch_optional(&self.pool)
            .await?;
        row.map(|r| {
            let text: String = r.try_get("result")?;
            serde_json::from_str(&text)
                .map_err(|e| StoreError::Corrupt(format!("calibration {job_id} result: {e}")))
        })
        .transpose()
    }

    pub async fn get_calibration_artefact(
        &self,
        job_id: &str,
        what: CalibrationArtefact,
    ) -> StoreResult<Option<String>> {
        Ok(sqlx::query_scalar(&format!(
            "SELECT {} FROM calibration_results WHERE job_id = $1",
            what.column()
        ))
        .bind(job_id)
        .fetch_optional(&self.pool)
        .await?)
    }
}
