//! Results of `optimization` jobs: a row with the summary, knee, comparison and rendered
//! CSV/SVG, and one row per pipeline stage with its JSON artefacts, so each retrieval route
//! reads only what it serves.

use sqlx::FromRow;

use super::error::{StoreError, StoreResult};
use super::rows::{corrupt, StoreRow};
use super::statements::{binds, fetch_all, fetch_at_most_one, run, Statements, Transactional};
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
}

/// A stage's row as [`get_optimization_stages`] selects it, the requested artefact as `v`.
struct StoredStage(StageRow);

impl<'r, R: StoreRow> FromRow<'r, R> for StoredStage {
    fn from_row(r: &'r R) -> sqlx::Result<Self> {
        let json = |column: &str| {
            serde_json::from_str::<serde_json::Value>(&r.text(column)?)
                .map_err(|e| corrupt(column, e))
        };
        // Only a front is served with its extras (they are read for every artefact, but cheap).
        let extra = match r.text("artefact")?.as_str() {
            "pareto" => Some(ParetoExtras {
                rejected: json("rejected")?,
                hypervolume_reference: json("hypervolume_reference")?,
                scalarised: json("scalarised")?,
            }),
            _ => None,
        };
        Ok(StoredStage(StageRow {
            name: r.text("name")?,
            variables: json("variables")?,
            screened_out: r.int("screened_out")?,
            knee: r.int_or_null("knee")?,
            value: json("v")?,
            extra,
        }))
    }
}

/// The stored summary, or `None` if the job has no results (yet).
pub(super) async fn get_optimization_summary(
    conn: &mut impl Transactional,
    job_id: &str,
) -> StoreResult<Option<OptimizationSummary>> {
    let row: Option<(String,)> = fetch_at_most_one(
        conn,
        "SELECT summary FROM optimization_results WHERE job_id = $1",
        binds![job_id],
    )
    .await?;
    row.map(|(text,)| {
        serde_json::from_str(&text)
            .map_err(|e| StoreError::Corrupt(format!("optimisation summary: {e}")))
    })
    .transpose()
}

/// One stored artefact of the run as text.
pub(super) async fn get_optimization_artefact(
    conn: &mut impl Transactional,
    job_id: &str,
    what: RunArtefact,
) -> StoreResult<Option<String>> {
    let row: Option<(String,)> = fetch_at_most_one(
        conn,
        &format!(
            "SELECT {} FROM optimization_results WHERE job_id = $1",
            what.column()
        ),
        binds![job_id],
    )
    .await?;
    Ok(row.map(|(text,)| text))
}

/// One artefact of every stage, in run order.
pub(super) async fn get_optimization_stages(
    conn: &mut impl Transactional,
    job_id: &str,
    what: StageArtefact,
) -> StoreResult<Vec<StageRow>> {
    let rows: Vec<StoredStage> = fetch_all(
        conn,
        &format!(
            "SELECT name, variables, screened_out, knee, rejected, hypervolume_reference, scalarised, \
                 {column} AS v, '{column}' AS artefact \
             FROM optimization_stages WHERE job_id = $1 ORDER BY idx",
            column = what.column()
        ),
        binds![job_id],
    )
    .await?;
    Ok(rows.into_iter().map(|StoredStage(stage)| stage).collect())
}
