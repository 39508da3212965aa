//! A stage in direct mode (docs/model.md §7): NSGA-II on the true model, one batch per generation,
//! then the full metrics of its first front.

use wetclutch_optim::Outcome;

use super::{BatchStep, CandidateOrigin, GrooveSource, Halt, ParetoDesign, Run, StageSearch};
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
) -> Result<StageSearch, Halt> {
    let f = run.formulation;
    let at = |fraction: f64| span.0 + (span.1 - span.0) * fraction;
    // Without samples, a reference from the radial preset keeps the hypervolume history
    // meaningful: each minimised objective of radial plus its magnitude (twice a torque).
    let radial = run
        .evaluate(
            name,
            BatchStep::Reference,
            vec![GrooveSource::Radial],
            Detail::Search,
            (at(0.0), at(0.0)),
            &format!("{name}: the radial preset"),
        )?
        .pop()
        .expect("one result per design")
        .metrics
        .map_err(|e| e.into_error())?;
    let reference: Vec<f64> = f
        .minimised(&f.values(&radial))
        .iter()
        .map(|v| v + v.abs())
        .collect();
    let generations = run.request.generations;
    let nsga_span = (at(0.0), at(0.7));
    let at_generation =
        |g: usize| nsga_span.0 + (nsga_span.1 - nsga_span.0) * g as f64 / generations as f64;
    let mut generation = 0;
    let mut evaluate = |designs: &[Vec<f64>]| -> Result<Vec<Outcome>, Halt> {
        generation += 1;
        let sources = designs
            .iter()
            .map(|x| GrooveSource::Variables(problem.stage.full(x)))
            .collect();
        let items = run.evaluate(
            name,
            BatchStep::Generation { generation },
            sources,
            Detail::Search,
            (at_generation(generation - 1), at_generation(generation)),
            &format!("{name}: NSGA-II generation {generation} of {generations}"),
        )?;
        Ok(designs
            .iter()
            .zip(items)
            .map(|(x, item)| Ok(problem.evaluation(&problem.design(x), item.metrics.ok().as_ref())))
            .collect())
    };
    let (front, history) = run.nsga(
        problem,
        problem.stage,
        &mut evaluate,
        seed,
        &reference,
        nsga_span,
        name,
    )?;
    let verified = run.evaluate_all(
        name,
        BatchStep::Verification,
        front.iter().map(|i| problem.stage.full(&i.x)).collect(),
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
            dominates_base: false,
            origin: CandidateOrigin::Search,
            study: None,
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
