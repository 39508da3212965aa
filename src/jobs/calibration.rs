//! The `calibration` job kind: measured drag curves fitted by `wetclutch_calibrate::calibrate`
//! (issue 15), with the fitted curves rendered as CSV and SVG for the store.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use wetclutch_calibrate::{CalibrationError, CalibrationObserver, Stage};
use wetclutch_engine::SweepError;

use super::{
    prepare_stored, JobError, JobExecutor, JobFailure, JobResults, JobRun, Progress, ProgressDetail,
};
use crate::report::calibration::CalibrationArtefacts;
use crate::schema::calibration::CalibrationExperiment;
use crate::schema::{CalibrationJobRequest, FieldError, JobKind};
use crate::telemetry::metrics;

/// Where a stage starts on the job's progress bar: the global start is one parallel batch,
/// the local fits take most of the time, the uncertainty Jacobian and the curves little.
fn stage_fraction(stage: Stage) -> f64 {
    match stage {
        Stage::GlobalStart { .. } => 0.0,
        Stage::LocalFit { start, starts } => {
            0.15 + 0.75 * (start.saturating_sub(1)) as f64 / starts.max(1) as f64
        }
        Stage::Uncertainty => 0.9,
        Stage::Curves => 0.95,
    }
}

/// The stage as data: its name for programs and, for a local fit, its start of how many.
fn stage_detail(stage: Stage) -> ProgressDetail {
    let (name, step) = match stage {
        Stage::GlobalStart { .. } => ("global", None),
        Stage::LocalFit { start, starts } => ("local", Some((start as i64, starts as i64))),
        Stage::Uncertainty => ("uncertainty", None),
        Stage::Curves => ("curves", None),
    };
    ProgressDetail {
        stage: Some(name.into()),
        step: step.map(|s| s.0),
        of: step.map(|s| s.1),
        unit: step.map(|_| "fit".into()),
        hypervolume: None,
    }
}

fn stage_name(stage: Stage) -> String {
    match stage {
        Stage::GlobalStart { candidates } => format!("global start ({candidates} candidates)"),
        Stage::LocalFit { start, starts } => format!("Levenberg–Marquardt fit {start} of {starts}"),
        Stage::Uncertainty => "standard errors".into(),
        Stage::Curves => "fitted curves".into(),
    }
}

/// Relays the fitter's stages and engine evaluations to the job and the job's stop flag to
/// the fitter.
struct ProgressObserver<'a> {
    progress: &'a Progress,
    stage: Mutex<(f64, String, ProgressDetail)>,
    evaluations: AtomicUsize,
}

impl ProgressObserver<'_> {
    fn report(&self) {
        if let Ok(stage) = self.stage.lock() {
            let done = self.evaluations.load(Ordering::Relaxed);
            self.progress.report(
                stage.0,
                &format!("{}: {done} engine evaluations", stage.1),
                stage.2.clone(),
            );
        }
    }
}

impl CalibrationObserver for ProgressObserver<'_> {
    fn stage_started(&self, stage: Stage) {
        if let Ok(mut s) = self.stage.lock() {
            *s = (
                stage_fraction(stage),
                stage_name(stage),
                stage_detail(stage),
            );
        }
        self.report();
    }
    fn evaluations_done(&self, evaluations: usize) {
        self.evaluations.fetch_max(evaluations, Ordering::Relaxed);
        self.report();
    }
    fn cancelled(&self) -> bool {
        self.progress.should_stop()
    }
}

/// How the chart's legend names an experiment: its preset, its stored design, or its index.
fn label(k: usize, e: &CalibrationExperiment) -> String {
    match (&e.preset, &e.design_id) {
        (Some(p), _) => format!("{k}: {p}"),
        (None, Some(id)) => format!("{k}: design {}", &id[..id.len().min(13)]),
        (None, None) => format!("experiment {k}"),
    }
}

pub struct CalibrationExecutor;

impl JobExecutor for CalibrationExecutor {
    fn kind(&self) -> JobKind {
        JobKind::Calibration
    }

    fn execute(&self, run: &JobRun<'_>, progress: &Progress) -> Result<JobResults, JobFailure> {
        let (stored, plan) =
            prepare_stored::<CalibrationJobRequest>(run.request, "invalid calibration request")?;
        let permanent = |message: String, errors: Vec<FieldError>| {
            JobFailure::Permanent(JobError::invalid(message, errors))
        };
        progress.set_fraction(0.0, "starting");
        let observer = ProgressObserver {
            progress,
            stage: Mutex::new((0.0, "starting".into(), ProgressDetail::default())),
            evaluations: AtomicUsize::new(0),
        };
        match wetclutch_calibrate::calibrate(&plan, &observer) {
            Ok(result) => {
                metrics().add_engine_evaluations(result.engine_evaluations as u64);
                let labels: Vec<String> = stored
                    .experiments
                    .iter()
                    .enumerate()
                    .map(|(k, e)| label(k, e))
                    .collect();
                let artefacts = CalibrationArtefacts::new(result, &labels)
                    .map_err(|e| permanent(format!("rendering the artefacts: {e}"), vec![]))?;
                progress.set_fraction(1.0, "done");
                Ok(JobResults::Calibration(Box::new(artefacts)))
            }
            Err(CalibrationError::Cancelled) => Err(progress.stopped()),
            Err(CalibrationError::Invalid(errors)) => Err(permanent(
                "invalid calibration request".into(),
                errors
                    .into_iter()
                    .map(|e| FieldError::new(e.field, e.message))
                    .collect(),
            )),
            Err(CalibrationError::Engine {
                experiment,
                error: SweepError::Invalid(d),
            }) => Err(permanent(
                format!(
                    "invalid design of experiments[{experiment}]: {}: {}",
                    d.field, d.message
                ),
                vec![d
                    .clone()
                    .prefixed("design")
                    .prefixed(&format!("experiments[{experiment}]"))],
            )),
            Err(e) => Err(permanent(e.to_string(), vec![])),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::calibration::{CalibrationSettings, MeasurementSpec};
    use crate::schema::Preset;

    #[test]
    fn stages_and_evaluations_reach_the_jobs_progress() {
        let progress = Progress::default();
        let observer = ProgressObserver {
            progress: &progress,
            stage: Mutex::new((0.0, String::new(), ProgressDetail::default())),
            evaluations: AtomicUsize::new(0),
        };
        observer.stage_started(Stage::LocalFit {
            start: 2,
            starts: 2,
        });
        observer.evaluations_done(120);
        observer.evaluations_done(90);
        let report = progress.snapshot();
        assert_eq!(report.fraction, 0.15 + 0.75 * 0.5);
        assert_eq!(
            report.message,
            "Levenberg–Marquardt fit 2 of 2: 120 engine evaluations"
        );
        assert_eq!(report.detail.stage.as_deref(), Some("local"));
        assert_eq!((report.detail.step, report.detail.of), (Some(2), Some(2)));
        assert_eq!(report.detail.unit.as_deref(), Some("fit"));
        assert!(!observer.cancelled());
        progress.request_cancel();
        assert!(observer.cancelled());
    }

    #[test]
    fn a_cancelled_job_stops_as_cancelled() {
        let request = CalibrationJobRequest {
            experiments: vec![CalibrationExperiment {
                preset: Some(Preset::Radial),
                design_id: None,
                design: Preset::Radial.design(),
                measurements: [500.0, 1000.0, 1500.0]
                    .iter()
                    .map(|&speed_rpm| MeasurementSpec {
                        speed_rpm,
                        torque_nm: 2.0,
                        weight: None,
                    })
                    .collect(),
            }],
            parameters: vec![wetclutch_calibrate::ParameterSpec::new("wobble_mrad")],
            settings: CalibrationSettings::default(),
        };
        let text = serde_json::to_string(&request).unwrap();
        let progress = Progress::default();
        progress.request_cancel();
        let outcome = CalibrationExecutor.execute(&JobRun::fresh("test", &text), &progress);
        assert!(matches!(outcome, Err(JobFailure::Cancelled)), "{outcome:?}");
        let aborted = Progress::default();
        aborted.request_abort();
        let outcome = CalibrationExecutor.execute(&JobRun::fresh("test", &text), &aborted);
        assert!(matches!(outcome, Err(JobFailure::Aborted)), "{outcome:?}");
    }
}
