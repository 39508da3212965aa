//! Designs and each kind's results on PostgreSQL (the statements of
//! [`crate::store::designs`], [`crate::store::sweeps`], [`crate::store::optimizations`] and
//! [`crate::store::calibrations`]; the results' writes and the row conversions are theirs,
//! shared by both backends).

use sqlx::{FromRow, Row};
use wetclutch_calibrate::CalibrationResult;

use super::Postgres;
use crate::report::pareto::OptimizationSummary;
use crate::report::SweepReport;
use crate::schema::DesignSpec;
use crate::store::calibrations::CalibrationArtefact;
use crate::store::designs::{DesignRow, FrontDesignSource, SavedFrontDesign};
use crate::store::optimizations::{stage_from_row, RunArtefact, StageArtefact, StageRow};
use crate::store::sweeps::report_from_rows;
use crate::store::writes::returning_at_most_one;
use crate::store::{StoreError, StoreResult};

fn to_json<T: serde::Serialize>(value: &T) -> StoreResult<String> {
    serde_json::to_string(value).map_err(|e| StoreError::Corrupt(e.to_string()))
}

impl Postgres {
    pub async fn insert_design(
        &self,
        name: Option<&str>,
        design: &DesignSpec,
        submitted_by: Option<&str>,
    ) -> StoreResult<DesignRow> {
        let id = uuid::Uuid::now_v7().to_string();
        let spec = to_json(design)?;
        let statement = sqlx::query(
            "INSERT INTO designs (id, name, spec, created_at, submitted_by) \
             VALUES ($1, $2, $3::json, wetclutch_now(), $4) RETURNING *",
        )
        .bind(&id)
        .bind(name)
        .bind(spec)
        .bind(submitted_by);
        let row = self
            .observed(returning_at_most_one(statement, &self.pool))
            .await?
            .ok_or_else(|| StoreError::Corrupt("an insert returned no row".into()))?;
        Ok(DesignRow::from_row(&row)?)
    }

    pub async fn save_front_design(
        &self,
        name: &str,
        design: &DesignSpec,
        source: FrontDesignSource<'_>,
        submitted_by: Option<&str>,
    ) -> StoreResult<SavedFrontDesign> {
        let id = uuid::Uuid::now_v7().to_string();
        let spec = to_json(design)?;
        let index = source.index as i64;
        let statement = sqlx::query(
            "INSERT INTO designs (id, name, spec, created_at, source_job_id, source_front_index, submitted_by) \
             VALUES ($1, $2, $3::json, wetclutch_now(), $4, $5, $6) \
             ON CONFLICT (source_job_id, source_front_index) WHERE source_job_id IS NOT NULL \
             DO NOTHING RETURNING *",
        )
        .bind(&id)
        .bind(name)
        .bind(spec)
        .bind(source.job_id)
        .bind(index)
        .bind(submitted_by);
        let inserted = self
            .observed(returning_at_most_one(statement, &self.pool))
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
        submitted_by: Option<&str>,
    ) -> StoreResult<Vec<DesignRow>> {
        let rows = sqlx::query(
            "SELECT * FROM designs WHERE seq < $1 AND ($3::text IS NULL OR submitted_by = $3) \
             ORDER BY seq DESC LIMIT $2",
        )
        .bind(before_seq.unwrap_or(i64::MAX))
        .bind(i64::from(limit))
        .bind(submitted_by)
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
