//! Results of `optimization` jobs: a row with the summary, knee, comparison and rendered
//! CSV/SVG, and one row per pipeline stage with its JSON artefacts, so each retrieval route
//! reads only what it serves.

use sqlx::Row;

use super::rows::StoreRow;
use super::statements::{binds, run, Statements};
use super::{Sqlite, StoreError, StoreResult};
use crate::report::pareto::{Artefacts, OptimizationSummary};

/// Writes an optimisation's artefacts inside the caller's transaction, on either backend. A
/// retried job overwrites the results of an earlier attempt (the stages go with them by
/// cascade).
pub(super) async fn write_optimization_results(
    conn: &mut impl Statements,
    job_id: &str,
    attempt: i64,
    a: &Artefacts,
) -> StoreResult<()> {
    run(
        conn,
        "DELETE FROM optimization_results WHERE job_id = $1",
        binds![job_id],
    )
    .await?;
    let summary =
        serde_json::to_string(&a.summary).map_err(|e| StoreError::Corrupt(e.to_string()))?;
    run(
        conn,
        "INSERT INTO optimization_results (job_id, attempt, strategy, mode, seed, true_evaluations, \
             stage_count, summary, knee, comparison, pareto_csv, pareto_svg, comparison_svg, created_at) \
         VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, {now})",
        binds![
            job_id,
            attempt,
            a.summary.strategy_word(),
            a.summary.mode_word(),
            // Integers are signed 64-bit on both backends: the seed is stored by its bits.
            a.summary.seed as i64,
            a.summary.true_evaluations as i64,
            a.stages.len() as i64,
            &summary,
            &a.knee_json,
            &a.comparison_json,
            &a.pareto_csv,
            &a.pareto_svg,
            &a.comparison_svg,
        ],
    )
    .await?;
    for (idx, s) in a.stages.iter().enumerate() {
        run(
            conn,
            "INSERT INTO optimization_stages (job_id, idx, name, variables, samples, screened_out, \
                 sensitivity, surrogate, pareto, rejected, history, hypervolume_reference, scalarised, knee) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14)",
            binds![
                job_id,
                idx as i64,
                &s.name,
                &s.variables_json,
                &s.samples_json,
                s.screened_out as i64,
                &s.sensitivity_json,
                &s.surrogate_json,
                &s.pareto_json,
                &s.rejected_json,
                &s.history_json,
                &s.hypervolume_reference_json,
                &s.scalarised_json,
                s.knee.map(|k| k as i64),
            ],
        )
        .await?;
    }
    Ok(())
}

/// A stored artefact of the whole run.
#[derive(Debug, Clone, Copy)]
pub enum RunArtefact {
    Knee,
    Comparison,
    ParetoCsv,
    ParetoSvg,
    ComparisonSvg,
}

impl RunArtefact {
    pub(super) fn column(self) -> &'static str {
        match self {
            RunArtefact::Knee => "knee",
            RunArtefact::Comparison => "comparison",
            RunArtefact::ParetoCsv => "pareto_csv",
            RunArtefact::ParetoSvg => "pareto_svg",
            RunArtefact::ComparisonSvg => "comparison_svg",
        }
    }
}

/// A stored JSON artefact of each stage.
#[derive(Debug, Clone, Copy)]
pub enum StageArtefact {
    Samples,
    Sensitivity,
    Pareto,
    History,
}

/// One stage's requested artefact with the stage's identity, JSON parsed.
#[derive(Debug, Clone)]
pub struct StageRow {
    pub name: String,
    pub variables: serde_json::Value,
    pub screened_out: i64,
    /// Index of the knee in the stage's front; `None` without a feasible verified design.
    pub knee: Option<i64>,
    /// The requested artefact.
    pub value: serde_json::Value,
    /// Pareto only: the rejected candidates, the hypervolume reference and the scalarised
    /// optima.
    pub extra: Option<ParetoExtras>,
}

/// What a stage's front is served with.
#[derive(Debug, Clone)]
pub struct ParetoExtras {
    pub rejected: serde_json::Value,
    pub hypervolume_reference: serde_json::Value,
    pub scalarised: serde_json::Value,
}

impl StageArtefact {
    fn column(self) -> &'static str {
        match self {
            StageArtefact::Samples => "samples",
            StageArtefact::Sensitivity => "sensitivity",
            StageArtefact::Pareto => "pareto",
            StageArtefact::History => "history",
        }
    }

    /// The query of every stage's row with this artefact as `v`, in run order; `job_id` is the
    /// backend's placeholder for the job id.
    pub(super) fn select_sql(self, job_id: &str) -> String {
        format!(
            "SELECT name, variables, screened_out, knee, rejected, hypervolume_reference, scalarised, \
                 {} AS v FROM optimization_stages WHERE job_id = {job_id} ORDER BY idx",
            self.column()
        )
    }
}

/// A stage's row as selected by [`StageArtefact::select_sql`].
pub(super) fn stage_from_row(r: &impl StoreRow, what: StageArtefact) -> StoreResult<StageRow> {
    let extra = match what {
        StageArtefact::Pareto => Some(ParetoExtras {
            rejected: parse(&r.text("rejected")?, "rejected")?,
            hypervolume_reference: parse(
                &r.text("hypervolume_reference")?,
                "hypervolume_reference",
            )?,
            scalarised: parse(&r.text("scalarised")?, "scalarised")?,
        }),
        _ => None,
    };
    Ok(StageRow {
        name: r.text("name")?,
        variables: parse(&r.text("variables")?, "variables")?,
        screened_out: r.int("screened_out")?,
        knee: r.int_or_null("knee")?,
        value: parse(&r.text("v")?, what.column())?,
        extra,
    })
}

fn parse(text: &str, what: &str) -> StoreResult<serde_json::Value> {
    serde_json::from_str(text).map_err(|e| StoreError::Corrupt(format!("{what}: {e}")))
}

impl Sqlite {
    /// The stored summary, or `None` if the job has no results (yet).
    pub async fn get_optimization_summary(
        &self,
        job_id: &str,
    ) -> StoreResult<Option<OptimizationSummary>> {
        let row = sqlx::query("SELECT summary FROM optimization_results WHERE job_id = ?")
            .bind(job_id)
            .fetch_optional(self.reader())
            .await?;
        row.map(|r| {
            let text: String = r.try_get("summary")?;
            serde_json::from_str(&text)
                .map_err(|e| StoreError::Corrupt(format!("optimisation summary: {e}")))
        })
        .transpose()
    }

    /// One stored artefact of the run as text.
    pub async fn get_optimization_artefact(
        &self,
        job_id: &str,
        what: RunArtefact,
    ) -> StoreResult<Option<String>> {
        let row = sqlx::query(&format!(
            "SELECT {} AS v FROM optimization_results WHERE job_id = ?",
            what.column()
        ))
        .bind(job_id)
        .fetch_optional(self.reader())
        .await?;
        row.map(|r| r.try_get::<String, _>("v").map_err(StoreError::from))
            .transpose()
    }

    /// One artefact of every stage, in run order.
    pub async fn get_optimization_stages(
        &self,
        job_id: &str,
        what: StageArtefact,
    ) -> StoreResult<Vec<StageRow>> {
        let rows = sqlx::query(&what.select_sql("?"))
            .bind(job_id)
            .fetch_all(self.reader())
            .await?;
        rows.iter().map(|r| stage_from_row(r, what)).collect()
    }
}
