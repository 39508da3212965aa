//! The `map` job kind (docs/model.md §11, issue 24): one engine sweep (§6) per (oil
//! temperature, supply flow) slice, the slices in parallel and collected in slice order, so a
//! map is the same on any number of threads and each slice is, bit for bit, the sweep of the
//! design with its two inputs set.
//!
//! A slice whose sweep fails (a non-finite value, the engine refusing the design) fails the
//! whole job, naming the slice: a map with a hole is no table a simulation tool can read.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use wetclutch_engine::SweepError;

use super::{
    prepare_stored, JobError, JobExecutor, JobFailure, JobResults, JobRun, Progress, ProgressDetail,
};
use crate::report::map::{MapResult, MapSlice};
use crate::report::SweepReport;
use crate::schema::map::MapSlicePlan;
use crate::schema::{JobKind, MapJobRequest, MapPlan};
use crate::telemetry::metrics;

/// Why a map produced no result.
#[derive(Debug)]
pub enum MapError {
    /// [`Progress::should_stop`] said so.
    Stopped,
    /// A slice's sweep failed; the message says which and why.
    Failed(String),
}

/// Relays a slice's engine evaluations to the metrics and the job's stop flag to the engine;
/// progress is counted in whole slices by [`run_map`].
struct SliceObserver<'a>(&'a Progress);

impl wetclutch_engine::SweepObserver for SliceObserver<'_> {
    fn point_done(&self, _done: usize, _total: usize) {
        metrics().add_engine_evaluations(1);
    }
    fn cancelled(&self) -> bool {
        self.0.should_stop()
    }
}

/// One slice's sweep, as the sweep job reports it; `Err(None)` when stopped.
fn sweep_slice(
    slice: &MapSlicePlan,
    speeds: &[f64],
    progress: &Progress,
) -> Result<SweepReport, Option<String>> {
    match wetclutch_engine::sweep(&slice.design, speeds, &SliceObserver(progress)) {
        Ok(sweep) => {
            let report = SweepReport::from(&sweep);
            if report.points.len() != speeds.len() {
                return Err(Some(format!(
                    "the engine returned {} points for {} speeds",
                    report.points.len(),
                    speeds.len()
                )));
            }
            match report.non_finite() {
                Some(what) => Err(Some(format!(
                    "the engine produced a non-finite value: {what}"
                ))),
                None => Ok(report),
            }
        }
        Err(SweepError::Cancelled) => Err(None),
        Err(SweepError::Invalid(e)) => {
            Err(Some(format!("invalid design: {}: {}", e.field, e.message)))
        }
        Err(e) => Err(Some(e.to_string())),
    }
}

/// Runs the map of `plan`, reporting progress in slices done and stopping between slices (and
/// between a slice's speed points) when `progress` says so.
pub fn run_map(plan: &MapPlan, progress: &Progress) -> Result<MapResult, MapError> {
    let total = plan.slices.len();
    let done = AtomicUsize::new(0);
    // Progress as data: slices done of the map's total.
    let report = |k: usize| {
        let detail = ProgressDetail {
            step: Some(k as i64),
            of: Some(total as i64),
            unit: Some("slice".into()),
            ..ProgressDetail::default()
        };
        progress.report(
            k as f64 / total as f64,
            &format!("{k}/{total} slices"),
            detail,
        );
    };
    report(0);
    // Every slice is run to its end (or skipped once a stop is requested), then the first
    // failure in slice order is the one reported: deterministic on any thread count.
    let outcomes: Vec<Result<SweepReport, Option<String>>> = plan
        .slices
        .par_iter()
        .map(|slice| {
            if progress.should_stop() {
                return Err(None);
            }
            let sweep = sweep_slice(slice, &plan.speeds_rpm, progress)?;
            report(done.fetch_add(1, Ordering::Relaxed) + 1);
            Ok(sweep)
        })
        .collect();
    if progress.should_stop() {
        return Err(MapError::Stopped);
    }
    let mut slices = Vec::with_capacity(total);
    for (slice, outcome) in plan.slices.iter().zip(outcomes) {
        match outcome {
            Ok(sweep) => slices.push(MapSlice::new(
                slice.oil_temperature_c,
                slice.supply_flow_l_min,
                sweep,
            )),
            Err(None) => return Err(MapError::Stopped),
            Err(Some(m)) => {
                return Err(MapError::Failed(format!(
                    "the sweep of the slice at {} °C, {} L/min failed: {m}",
                    slice.oil_temperature_c, slice.supply_flow_l_min
                )))
            }
        }
    }
    Ok(MapResult {
        speeds_rpm: plan.speeds_rpm.clone(),
        oil_temperatures_c: plan.oil_temperatures_c.clone(),
        supply_flows_l_min: plan.supply_flows_l_min.clone(),
        slices,
    })
}

pub struct MapExecutor;

impl JobExecutor for MapExecutor {
    fn kind(&self) -> JobKind {
        JobKind::Map
    }

    fn execute(&self, run: &JobRun<'_>, progress: &Progress) -> Result<JobResults, JobFailure> {
        let (_, plan) = prepare_stored::<MapJobRequest>(run.request, "invalid map request")?;
        match run_map(&plan, progress) {
            Ok(map) => Ok(JobResults::Map(Box::new(map))),
            Err(MapError::Stopped) => Err(progress.stopped()),
            Err(MapError::Failed(message)) => {
                Err(JobFailure::Permanent(JobError::message(message)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::{DesignSpec, JobRequest};

    #[test]
    fn progress_counts_slices_and_a_stop_stops() {
        let request = MapJobRequest {
            preset: None,
            design_id: None,
            design: DesignSpec::default(),
            from_rpm: None,
            to_rpm: None,
            step_rpm: None,
            speeds_rpm: Some(vec![500.0, 1000.0, 2000.0]),
            oil_temperatures_c: vec![30.0, 50.0],
            supply_flows_l_min: Some(vec![1.0, 2.0]),
        };
        let plan = request.prepare().unwrap();
        let progress = Progress::default();
        let map = run_map(&plan, &progress).unwrap();
        assert_eq!(map.slices.len(), 4);
        let last = progress.snapshot();
        assert_eq!(last.fraction, 1.0);
        assert_eq!(last.message, "4/4 slices");
        assert_eq!(last.detail.unit.as_deref(), Some("slice"));
        assert_eq!((last.detail.step, last.detail.of), (Some(4), Some(4)));
        let stopped = Progress::default();
        stopped.request_cancel();
        assert!(matches!(run_map(&plan, &stopped), Err(MapError::Stopped)));
    }
}
