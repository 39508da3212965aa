//! A stage in direct mode (MODEL.md §7): NSGA-II on the true model, then the full metrics of
//! its first front.

use std::sync::atomic::Ordering;

use wetclutch_engine::Grooves;

use super::{ParetoDesign, PipelineError, Run, StageSearch};
use crate::metrics::Detail;
use crate::problem::GrooveProblem;

/// NSGA-II on the true model for one stage. Its evaluations compute what the formulation needs
/// (T_s, T_high and the sustained rubbing speed unless the mean power loss or the first
/// contact is asked for); the front then gets the full metrics.
pub(super) fn search(
    run: &Run,
    problem: &GrooveProblem,
    name: &str,
    seed: u64,
    span: (f64, f64),
) -> Result<StageSearch, PipelineError> {
    let f = run.formulation;
    let at = |fraction: f64| span.0 + (span.1 - span.0) * fraction;
    // Without samples, a reference from the radial preset keeps the hypervolume history
    // meaningful: each minimised objective of radial plus its magnitude (twice a torque).
    let radial = run.baseline(Grooves::radial(), Detail::Search)?;
    let reference: Vec<f64> = f
        .minimised(&f.values(&radial))
        .iter()
        .map(|v| v + v.abs())
        .collect();
    let (front, history, evaluations) =
        run.nsga(problem, seed, &reference, (at(0.0), at(0.7)), name)?;
    run.evaluations.fetch_add(evaluations, Ordering::Relaxed);
    let front_x: Vec<Vec<f64>> = front.iter().map(|i| i.x.clone()).collect();
    let verified = run.evaluate_all(
        problem,
        &front_x,
        Detail::Search,
        (at(0.7), at(1.0)),
        &format!("{name} front metrics"),
    )?;
    let candidates = front
        .iter()
        .zip(verified)
        .map(|(ind, design)| ParetoDesign {
            design,
            surrogate_objectives: None,
            relative_error: None,
            surrogate_rubbing_rpm: None,
            rank: ind.rank,
            crowding: ind.crowding,
            rejected: None,
        })
        .collect();
    Ok(StageSearch {
        samples: Vec::new(),
        screened_out: 0,
        sensitivity: None,
        surrogate: None,
        candidates,
        history,
        hypervolume_reference: reference,
        scalarised: Vec::new(),
    })
}
