//! The `tolerance_study` job kind (docs/model.md §10, issue 23): the unit sample of
//! `wetclutch_tolerance` mapped to designs, one engine sweep per sample (in parallel, collected
//! in sample order), then the statistics, bands and Sobol' indices of the samples.
//!
//! A sample whose sweep fails (the engine rejects its design, or produces a non-finite value)
//! fails the whole job, naming the sample and its inputs: a study whose statistics silently
//! left samples out would describe another distribution than the one requested.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use wetclutch_engine::{Design, SweepError};
use wetclutch_tolerance::{unit_sample, SaltelliPlan};

use super::{
    prepare_stored, JobError, JobExecutor, JobFailure, JobResults, JobRun, Progress, ProgressDetail,
};
use crate::report::tolerance_study::{
    bands, capped, metrics_of, samples_csv, statistics, SampleOutcome, Sensitivity,
    ToleranceArtefacts, ToleranceStudyResult, METRICS,
};
use crate::report::SweepReport;
use crate::schema::{JobKind, TolerancePlan, ToleranceStudyJobRequest};
use crate::telemetry::metrics;

/// Why a study produced no result.
#[derive(Debug)]
pub enum StudyError {
    /// [`Progress::should_stop`] said so.
    Stopped,
    /// The nominal sweep or a sample's sweep failed; the message says which and why.
    Failed(String),
}

fn failed(message: String) -> StudyError {
    StudyError::Failed(message)
}

/// Relays a sample's engine evaluations to the metrics and the job's stop flag to the engine;
/// progress is counted in whole sweeps by [`run_study`].
struct StudyObserver<'a>(&'a Progress);

impl wetclutch_engine::SweepObserver for StudyObserver<'_> {
    fn point_done(&self, _done: usize, _total: usize) {
        metrics().add_engine_evaluations(1);
    }
    fn cancelled(&self) -> bool {
        self.0.should_stop()
    }
}

/// One sweep of `design` over `speeds`, as the sweep job reports it.
fn sweep_report(
    design: &Design,
    speeds: &[f64],
    progress: &Progress,
) -> Result<SweepReport, String> {
    match wetclutch_engine::sweep(design, speeds, &StudyObserver(progress)) {
        Ok(sweep) => {
            let report = SweepReport::from(&sweep);
            match report.non_finite() {
                Some(what) => Err(format!("the engine produced a non-finite value: {what}")),
                None => Ok(report),
            }
        }
        Err(SweepError::Cancelled) => Err(String::new()),
        Err(SweepError::Invalid(e)) => Err(format!("invalid design: {}: {}", e.field, e.message)),
        Err(e) => Err(e.to_string()),
    }
}

/// The unit rows a study evaluates: the plain sample, or Saltelli's A, B and A_B rows with
/// sensitivity (A being the plain sample's rows, first).
fn unit_rows(plan: &TolerancePlan) -> Result<(Vec<Vec<f64>>, Option<SaltelliPlan>), String> {
    let method = plan.method.into();
    match &plan.factors {
        None => unit_sample(method, plan.dims, plan.samples, plan.seed)
            .map(|rows| (rows, None))
            .map_err(|e| e.to_string()),
        Some(factors) => {
            let columns = factors.iter().map(|f| f.columns.clone()).collect();
            let saltelli = SaltelliPlan::new(method, plan.dims, plan.samples, plan.seed, columns)
                .map_err(|e| e.to_string())?;
            Ok((saltelli.rows(), Some(saltelli)))
        }
    }
}

/// Runs the study of `plan`, reporting progress in sweeps done and stopping between samples
/// when `progress` says so. The same plan gives the same result on any number of threads.
pub fn run_study(
    plan: &TolerancePlan,
    progress: &Progress,
) -> Result<ToleranceArtefacts, StudyError> {
    let (rows, saltelli) = unit_rows(plan).map_err(failed)?;
    let total = rows.len() + 1;
    let done = AtomicUsize::new(0);
    // Progress as data: sweeps done of the study's total (the nominal one included).
    let report = |k: usize| {
        let detail = ProgressDetail {
            step: Some(k as i64),
            of: Some(total as i64),
            unit: Some("sweep".into()),
            ..ProgressDetail::default()
        };
        progress.report(
            k as f64 / total as f64,
            &format!("{k}/{total} sweeps"),
            detail,
        );
    };
    let report_done = || report(done.fetch_add(1, Ordering::Relaxed) + 1);
    report(0);
    let nominal = sweep_report(&plan.nominal, &plan.speeds_rpm, progress).map_err(|m| {
        if progress.should_stop() {
            StudyError::Stopped
        } else {
            failed(format!("the nominal sweep failed: {m}"))
        }
    })?;
    report_done();
    let columns = plan.column_names();
    // Every row is run to its end (or skipped once a stop is requested), then the first
    // failure in sample order is the one reported: deterministic on any thread count.
    let outcomes: Vec<Result<SampleOutcome, String>> = rows
        .par_iter()
        .map(|row| {
            if progress.should_stop() {
                return Err(String::new());
            }
            let values = plan.values(row);
            let spec = plan.sample_design(&values);
            let design = spec.engine_design().map_err(|errs| {
                let first = errs.first().map(|e| format!("{}: {}", e.field, e.message));
                format!("invalid design: {}", first.unwrap_or_default())
            })?;
            let sweep = sweep_report(&design, &plan.speeds_rpm, progress)?;
            report_done();
            Ok(SampleOutcome { values, sweep })
        })
        .collect();
    if progress.should_stop() {
        return Err(StudyError::Stopped);
    }
    let mut samples = Vec::with_capacity(outcomes.len());
    for (i, outcome) in outcomes.into_iter().enumerate() {
        match outcome {
            Ok(s) => samples.push(s),
            Err(m) => {
                let values = plan.values(&rows[i]);
                let inputs: Vec<String> = columns
                    .iter()
                    .zip(&values)
                    .map(|(c, v)| format!("{c} = {v}"))
                    .collect();
                return Err(failed(format!(
                    "the sweep of sample {i} ({}) failed: {m}",
                    inputs.join(", ")
                )));
            }
        }
    }
    let top_rpm = plan
        .speeds_rpm
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let sensitivity = match &saltelli {
        Some(s) => Some(sensitivity(plan, s, &samples, top_rpm).map_err(failed)?),
        None => None,
    };
    samples.truncate(plan.samples);
    let result = ToleranceStudyResult {
        samples: samples.len(),
        sweeps: total,
        columns: columns.clone(),
        statistics: statistics(&samples, plan.seed).map_err(failed)?,
        bands: bands(&samples),
        nominal,
        sensitivity,
    };
    Ok(ToleranceArtefacts {
        samples_csv: samples_csv(&columns, &samples),
        result,
    })
}

/// `sensitivity[metric][factor]` from the outputs of every Saltelli row.
fn sensitivity(
    plan: &TolerancePlan,
    saltelli: &SaltelliPlan,
    outcomes: &[SampleOutcome],
    top_rpm: f64,
) -> Result<Sensitivity, String> {
    let factors = plan.factors.as_deref().unwrap_or_default();
    let capped: Vec<[f64; 6]> = outcomes
        .iter()
        .map(|o| capped(&metrics_of(&o.sweep), top_rpm))
        .collect();
    let mut out = Sensitivity::new();
    for (m, name) in METRICS.iter().enumerate() {
        let outputs: Vec<f64> = capped.iter().map(|v| v[m]).collect();
        let indices = saltelli
            .indices(&outputs, plan.seed)
            .map_err(|e| format!("sensitivity of {name}: {e}"))?;
        let by_factor = factors
            .iter()
            .zip(&indices)
            .map(|(f, i)| (f.name.clone(), i.into()))
            .collect();
        out.insert(name.to_string(), by_factor);
    }
    Ok(out)
}

pub struct ToleranceStudyExecutor;

impl JobExecutor for ToleranceStudyExecutor {
    fn kind(&self) -> JobKind {
        JobKind::ToleranceStudy
    }

    fn execute(&self, run: &JobRun<'_>, progress: &Progress) -> Result<JobResults, JobFailure> {
        let request = run.request;
        let (_, plan) =
            prepare_stored::<ToleranceStudyJobRequest>(request, "invalid tolerance study request")?;
        match run_study(&plan, progress) {
            Ok(artefacts) => Ok(JobResults::ToleranceStudy(Box::new(artefacts))),
            Err(StudyError::Stopped) => Err(progress.stopped()),
            Err(StudyError::Failed(message)) => {
                Err(JobFailure::Permanent(JobError::message(message)))
            }
        }
    }
}
