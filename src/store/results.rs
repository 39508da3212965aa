//! A succeeded job's results, written in the transaction that marks it succeeded, each kind in
//! its own tables (its module: [`super::sweeps`], [`super::optimizations`],
//! [`super::calibrations`], [`super::tolerance_studies`], [`super::maps`], [`super::fan_out`]).

use super::calibrations::write_calibration_results;
use super::error::StoreResult;
use super::fan_out::{write_evaluation_part, EvaluatedPart};
use super::maps::write_map_results;
use super::optimizations::write_optimization_results;
use super::statements::Statements;
use super::sweeps::write_sweep_results;
use super::tolerance_studies::write_tolerance_study_results;
use crate::report::calibration::CalibrationArtefacts;
use crate::report::map::MapResult;
use crate::report::pareto::Artefacts;
use crate::report::tolerance_study::ToleranceArtefacts;
use crate::report::SweepReport;

/// A succeeded job's results.
#[derive(Debug, Clone)]
pub enum JobResults {
    Sweep(SweepReport),
    Optimization(Box<Artefacts>),
    Calibration(Box<CalibrationArtefacts>),
    ToleranceStudy(Box<ToleranceArtefacts>),
    Map(Box<MapResult>),
    /// An evaluation part of a fanned-out optimisation (see [`super::fan_out`]).
    EvaluationPart(EvaluatedPart),
    /// A kind with no results of its own (the success is the job's row alone).
    Nothing,
}

impl From<EvaluatedPart> for JobResults {
    fn from(part: EvaluatedPart) -> Self {
        JobResults::EvaluationPart(part)
    }
}

impl JobResults {
    /// Writes the results inside the caller's transaction, on either backend.
    pub(super) async fn write(
        &self,
        conn: &mut impl Statements,
        job_id: &str,
        attempt: i64,
    ) -> StoreResult<()> {
        match self {
            JobResults::Sweep(report) => write_sweep_results(conn, job_id, attempt, report).await,
            JobResults::Optimization(a) => {
                write_optimization_results(conn, job_id, attempt, a).await
            }
            JobResults::Calibration(a) => write_calibration_results(conn, job_id, attempt, a).await,
            JobResults::ToleranceStudy(a) => {
                write_tolerance_study_results(conn, job_id, attempt, a).await
            }
            JobResults::Map(map) => write_map_results(conn, job_id, attempt, map).await,
            JobResults::EvaluationPart(part) => write_evaluation_part(conn, part).await,
            JobResults::Nothing => Ok(()),
        }
    }
}
