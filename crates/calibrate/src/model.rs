//! Engine evaluations for the fit: the pack of every experiment at given parameter values,
//! evaluated at exactly the speeds asked for, in parallel, in a fixed order.
//!
//! Every speed point is independent (`Pack::evaluate`), so a batch of points of several
//! parameter vectors runs as one rayon job list; the collection keeps the query order, so the
//! result is bit-identical whatever the number of threads. Per-point evaluation rather than
//! `Pack::sweep`: a sweep also computes its summary (the T_s scan and the bisection of n_c),
//! which the fit does not need.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use wetclutch_engine::{Pack, SpeedPoint, SweepError};

use crate::error::CalibrationError;
use crate::observer::CalibrationObserver;
use crate::validate::Problem;

/// The film of a point's first gap (docs/model.md §4): `full` (r_e = r_o), `ruptured`
/// (r_i < r_e < r_o) or `aerated` (r_e = r_i, the whole gap two-phase).
// At equilibrium; the same words in results, the fit CSV and the service's document.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum FilmState {
    /// r_e = r_o: full film.
    Full,
    /// r_i < r_e < r_o.
    Ruptured,
    /// r_e = r_i: the whole gap is two-phase.
    Aerated,
}

impl FilmState {
    /// The word results use (the serde name).
    pub fn name(self) -> &'static str {
        match self {
            FilmState::Full => "full",
            FilmState::Ruptured => "ruptured",
            FilmState::Aerated => "aerated",
        }
    }
}

/// What the model is doing at a point: the torque is smooth in the parameters while the
/// regime stays the same, and may jump or kink where it changes (docs/model.md §4: the rupture
/// fold; §5.3: contact).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Regime {
    pub film: FilmState,
    pub contact: bool,
}

impl Regime {
    fn of(point: &SpeedPoint, inner_radius_m: f64, outer_radius_m: f64) -> Self {
        // r_e is r_o or r_i exactly in the full and aerated regimes; the tolerance only
        // absorbs the grid's rounding of the end nodes.
        let tolerance = 1e-9 * (outer_radius_m - inner_radius_m);
        let film = if point.rupture_radius_m >= outer_radius_m - tolerance {
            FilmState::Full
        } else if point.rupture_radius_m <= inner_radius_m + tolerance {
            FilmState::Aerated
        } else {
            FilmState::Ruptured
        };
        Self {
            film,
            contact: point.contact,
        }
    }
}

/// The model at one speed: total torque of the pack and its regime.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ModelPoint {
    pub torque_nm: f64,
    pub regime: Regime,
}

/// Model values at every measured point: `[experiment][point]`, in measurement order.
pub(crate) type Curves = Vec<Vec<ModelPoint>>;

/// One speed to evaluate: experiment `experiment` with parameter vector `candidate` of the
/// batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Query {
    pub candidate: usize,
    pub experiment: usize,
    pub speed_rpm: f64,
}

/// Evaluates the engine for a problem, counting evaluations and polling for cancellation.
pub(crate) struct Model<'a> {
    pub problem: &'a Problem,
    observer: &'a dyn CalibrationObserver,
    evaluations: AtomicUsize,
    rubbing: AtomicUsize,
}

impl<'a> Model<'a> {
    pub fn new(problem: &'a Problem, observer: &'a dyn CalibrationObserver) -> Self {
        Self {
            problem,
            observer,
            evaluations: AtomicUsize::new(0),
            rubbing: AtomicUsize::new(0),
        }
    }

    /// Engine speed-point evaluations so far.
    pub fn evaluations(&self) -> usize {
        self.evaluations.load(Ordering::Relaxed)
    }

    /// Of [`Self::evaluations`], those with contact: the costly ones (docs/model.md §5.3 step 3).
    pub fn rubbing_evaluations(&self) -> usize {
        self.rubbing.load(Ordering::Relaxed)
    }

    pub fn check_cancelled(&self) -> Result<(), CalibrationError> {
        if self.observer.cancelled() {
            Err(CalibrationError::Cancelled)
        } else {
            Ok(())
        }
    }

    /// The model at each query, in query order.
    pub fn evaluate(
        &self,
        candidates: &[Vec<f64>],
        queries: &[Query],
    ) -> Result<Vec<ModelPoint>, CalibrationError> {
        let experiments = self.problem.experiments.len();
        let mut packs: Vec<Option<Pack>> = vec![None; candidates.len() * experiments];
        for q in queries {
            let slot = &mut packs[q.candidate * experiments + q.experiment];
            if slot.is_none() {
                let design = self.problem.design(q.experiment, &candidates[q.candidate]);
                *slot = Some(Pack::new(&design).map_err(|e| CalibrationError::Engine {
                    experiment: q.experiment,
                    error: SweepError::Invalid(e),
                })?);
            }
        }
        let points = queries
            .par_iter()
            .map(|q| {
                self.check_cancelled()?;
                let pack = packs[q.candidate * experiments + q.experiment]
                    .as_ref()
                    .expect("a pack was built above for every query");
                let point =
                    pack.evaluate(q.speed_rpm)
                        .map_err(|error| CalibrationError::Engine {
                            experiment: q.experiment,
                            error,
                        })?;
                if point.contact {
                    self.rubbing.fetch_add(1, Ordering::Relaxed);
                }
                let done = self.evaluations.fetch_add(1, Ordering::Relaxed) + 1;
                self.observer.evaluations_done(done);
                let g = &pack.design().geometry;
                Ok(ModelPoint {
                    torque_nm: point.torque_total_nm,
                    regime: Regime::of(&point, g.inner_radius_m, g.outer_radius_m),
                })
            })
            .collect::<Result<Vec<_>, CalibrationError>>()?;
        self.check_cancelled()?;
        Ok(points)
    }

    /// Every measured point of every experiment, for each candidate parameter vector.
    pub fn curves(&self, candidates: &[Vec<f64>]) -> Result<Vec<Curves>, CalibrationError> {
        let queries: Vec<Query> = (0..candidates.len())
            .flat_map(|candidate| {
                self.problem
                    .experiments
                    .iter()
                    .enumerate()
                    .flat_map(move |(experiment, e)| {
                        e.points.iter().map(move |p| Query {
                            candidate,
                            experiment,
                            speed_rpm: p.speed_rpm,
                        })
                    })
            })
            .collect();
        let mut values = self.evaluate(candidates, &queries)?.into_iter();
        Ok((0..candidates.len())
            .map(|_| {
                self.problem
                    .experiments
                    .iter()
                    .map(|e| values.by_ref().take(e.points.len()).collect())
                    .collect()
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::FilmState;

    #[test]
    fn a_films_name_is_its_serde_word() {
        for film in [FilmState::Full, FilmState::Ruptured, FilmState::Aerated] {
            let word = serde_json::to_value(film).expect("serialisable");
            assert_eq!(word, film.name());
        }
    }
}
