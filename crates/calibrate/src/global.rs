//! The global start: the given start plus an optimal Latin hypercube over the bounds
//! (`wetclutch_optim::optimal_latin_hypercube`), all evaluated in one parallel batch and ranked
//! by their sum of squares. The drag curve's jumps make the sum of squares multimodal in the
//! wobble (which points rub) and in the parameters that move the rupture fold, so a local fit
//! from one start can stop at the edge of the wrong branch; a few spread candidates find the
//! right basin for a handful of extra curve evaluations.

use wetclutch_optim::{optimal_latin_hypercube, LhsConfig};

use crate::error::CalibrationError;
use crate::local::Evaluated;
use crate::model::Model;

/// The candidates, best (smallest sum of squares) first; ties keep the order start, then
/// hypercube points.
pub(crate) fn global_start(model: &Model) -> Result<Vec<Evaluated>, CalibrationError> {
    let candidates = candidates(model);
    let curves = model.curves(&candidates)?;
    let mut evaluated: Vec<Evaluated> = candidates
        .into_iter()
        .zip(curves)
        .map(|(x, c)| Evaluated::new(model, x, c))
        .collect();
    evaluated.sort_by(|a, b| a.rss().total_cmp(&b.rss()));
    Ok(evaluated)
}

/// The start, then the hypercube points mapped onto the bounds.
pub(crate) fn candidates(model: &Model) -> Vec<Vec<f64>> {
    let problem = model.problem;
    let mut all = vec![problem.start()];
    if problem.global_samples >= 2 {
        let config = LhsConfig::new(
            problem.global_samples,
            problem.parameters.len(),
            problem.seed,
        );
        let lhs = optimal_latin_hypercube(&config)
            .expect("validated: at least 2 samples and at least 1 parameter");
        all.extend(lhs.points.iter().map(|unit| {
            unit.iter()
                .zip(&problem.parameters)
                .map(|(&u, p)| p.lower + u * p.range())
                .collect::<Vec<f64>>()
        }));
    }
    all
}
