//! Multi-island genetic algorithm for single-objective scalarisations (docs/model.md §7 stage 4:
//! "multi-island GA for the single-objective scalarisations"), after the island model of
//! Whitley et al. ("The island model genetic algorithm", 1998) as found in Isight's MIGA.
//!
//! Each island is an elitist (μ+λ) GA: binary tournament by Deb's feasibility rules, SBX and
//! polynomial mutation (the operators of [`crate::nsga2`](mod@crate::nsga2)), integers rounded, offspring that
//! duplicate a member or another offspring dropped, and survival of the best μ of parents and
//! offspring. Every `migration_interval` generations each island sends copies of its best
//! `round(migration_rate · island_population)` members to the next island of a ring, where
//! they replace the worst. The offspring of all islands are evaluated in one parallel batch.
//!
//! The fitness is a weighted sum of normalised objectives, Σ w_m (f_m − ideal_m)/(nadir_m −
//! ideal_m), minimised; a design with a smaller total constraint violation is always better
//! (Deb 2000), so the fitness only ranks designs of equal violation (in practice the feasible
//! ones).

use std::cmp::Ordering;

use serde::{Deserialize, Serialize};

use crate::duplicates::is_duplicate;
use crate::error::{check_probability, invalid, OptimError};
use crate::nsga2::{random_unique_designs, Control};
use crate::operators::{PolynomialMutation, Sbx};
use crate::problem::{evaluate_prepared, validate_problem, EvaluatedDesign, Problem, Variable};
use crate::rng::Rng;

/// Bound on the matings tried per wanted child before an island gives up for a generation.
const MAX_MATINGS_PER_MEMBER: usize = 50;

/// A weighted sum of normalised objectives.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scalarisation {
    /// Non-negative weights, one per objective, not all zero.
    pub weights: Vec<f64>,
    /// Objective values mapped to 0.
    pub ideal: Vec<f64>,
    /// Objective values mapped to 1 (each above its ideal).
    pub nadir: Vec<f64>,
}

impl Scalarisation {
    /// Normalisation by the range of the objectives in a sample (for example the Latin
    /// hypercube of stage 1): ideal = minimum, nadir = maximum of each objective. An objective
    /// without spread gets a unit range.
    pub fn from_samples(weights: Vec<f64>, objectives: &[Vec<f64>]) -> Result<Self, OptimError> {
        let m = weights.len();
        if objectives.is_empty() || objectives.iter().any(|o| o.len() != m) {
            return Err(OptimError::InvalidData(format!(
                "a non-empty sample of {m} objectives per design is needed"
            )));
        }
        let ideal: Vec<f64> = (0..m)
            .map(|k| {
                objectives
                    .iter()
                    .map(|o| o[k])
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let nadir: Vec<f64> = (0..m)
            .map(|k| {
                let max = objectives
                    .iter()
                    .map(|o| o[k])
                    .fold(f64::NEG_INFINITY, f64::max);
                if max > ideal[k] {
                    max
                } else {
                    ideal[k] + 1.0
                }
            })
            .collect();
        let s = Self {
            weights,
            ideal,
            nadir,
        };
        s.validate(m)?;
        Ok(s)
    }

    fn validate(&self, n_obj: usize) -> Result<(), OptimError> {
        if self.weights.len() != n_obj || self.ideal.len() != n_obj || self.nadir.len() != n_obj {
            return Err(invalid(
                "scalarisation",
                format!("weights, ideal and nadir need {n_obj} values each"),
            ));
        }
        if self.weights.iter().any(|w| !(w.is_finite() && *w >= 0.0))
            || self.weights.iter().sum::<f64>() <= 0.0
        {
            return Err(invalid(
                "scalarisation.weights",
                "must be finite, ≥ 0 and not all 0",
            ));
        }
        for (k, (i, n)) in self.ideal.iter().zip(&self.nadir).enumerate() {
            if !(i.is_finite() && n.is_finite() && n > i) {
                return Err(invalid(
                    "scalarisation.nadir",
                    format!("objective {k}: nadir {n} must be finite and above ideal {i}"),
                ));
            }
        }
        Ok(())
    }

    /// The scalarised value of an objective vector.
    pub fn value(&self, objectives: &[f64]) -> f64 {
        objectives
            .iter()
            .zip(&self.weights)
            .zip(self.ideal.iter().zip(&self.nadir))
            .map(|((f, w), (i, n))| w * (f - i) / (n - i))
            .sum()
    }
}

/// Parameters of [`island_ga`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IslandConfig {
    pub islands: usize,
    /// Members per island (≥ 4).
    pub island_population: usize,
    /// Generations, the initial population counting as the first (as in [`crate::nsga2`](mod@crate::nsga2)).
    pub generations: usize,
    /// Generations between migrations (≥ 1).
    pub migration_interval: usize,
    /// Fraction of an island sent to its neighbour at each migration; the number of migrants
    /// is rounded and capped at `island_population − 1`.
    pub migration_rate: f64,
    pub seed: u64,
    pub crossover: Sbx,
    pub mutation: PolynomialMutation,
}

impl Default for IslandConfig {
    fn default() -> Self {
        Self {
            islands: 4,
            island_population: 25,
            generations: 100,
            migration_interval: 5,
            migration_rate: 0.1,
            seed: 0,
            crossover: Sbx::default(),
            mutation: PolynomialMutation::default(),
        }
    }
}

/// An evaluated design with its scalarised fitness.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScalarIndividual {
    pub x: Vec<f64>,
    pub objectives: Vec<f64>,
    pub violations: Vec<f64>,
    pub total_violation: f64,
    pub fitness: f64,
}

impl ScalarIndividual {
    fn new(d: EvaluatedDesign, s: &Scalarisation) -> Self {
        let fitness = s.value(&d.objectives);
        Self {
            x: d.x,
            objectives: d.objectives,
            violations: d.violations,
            total_violation: d.total_violation,
            fitness,
        }
    }

    /// Deb's feasibility rules: smaller violation first, then smaller fitness.
    fn compare(&self, other: &Self) -> Ordering {
        self.total_violation
            .total_cmp(&other.total_violation)
            .then(self.fitness.total_cmp(&other.fitness))
    }
}

/// Progress after one generation of all islands.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IslandRecord {
    pub generation: usize,
    pub evaluations: usize,
    /// Fitness of the best feasible member over all islands, if any is feasible.
    pub best_fitness: Option<f64>,
    /// Feasible members over all islands.
    pub feasible: usize,
    /// Whether a migration took place at the end of this generation.
    pub migrated: bool,
}

/// The best design found, the best of each island and the history.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IslandResult {
    pub best: ScalarIndividual,
    pub island_best: Vec<ScalarIndividual>,
    pub history: Vec<IslandRecord>,
    pub evaluations: usize,
    pub seed: u64,
}

fn validate_config(c: &IslandConfig) -> Result<(), OptimError> {
    if c.islands == 0 {
        return Err(invalid("islands", "must be at least 1"));
    }
    if c.island_population < 4 {
        return Err(invalid(
            "island_population",
            format!("must be at least 4, got {}", c.island_population),
        ));
    }
    if c.generations == 0 {
        return Err(invalid("generations", "must be at least 1"));
    }
    if c.migration_interval == 0 {
        return Err(invalid("migration_interval", "must be at least 1"));
    }
    check_probability("migration_rate", c.migration_rate)?;
    c.crossover.validate()?;
    c.mutation.validate()
}

/// Runs the multi-island GA on the scalarisation of `problem`. The observer is called after
/// every generation and may cancel between generations ([`OptimError::Cancelled`]). As in
/// [`crate::nsga2::nsga2`], all random numbers are drawn serially, so the result depends only
/// on the seed.
pub fn island_ga<P: Problem + ?Sized>(
    problem: &P,
    scalarisation: &Scalarisation,
    config: &IslandConfig,
    observer: &mut dyn FnMut(&IslandRecord) -> Control,
) -> Result<IslandResult, OptimError> {
    validate_problem(problem)?;
    scalarisation.validate(problem.n_objectives())?;
    validate_config(config)?;
    let vars = problem.variables();
    let mu = config.island_population;
    let migrants = ((config.migration_rate * mu as f64).round() as usize).min(mu - 1);
    let mut rng = Rng::new(config.seed);

    let initial = random_unique_designs(&mut rng, vars, config.islands * mu, true);
    let mut evaluations = initial.len();
    let mut members: Vec<ScalarIndividual> = evaluate_prepared(problem, initial)?
        .into_iter()
        .map(|d| ScalarIndividual::new(d, scalarisation))
        .collect();
    // Deal the initial designs round-robin so that a shortfall of unique designs (tiny
    // integer spaces) is spread over the islands.
    let mut islands: Vec<Vec<ScalarIndividual>> = vec![Vec::new(); config.islands];
    for (k, m) in members.drain(..).enumerate() {
        islands[k % config.islands].push(m);
    }
    for island in &mut islands {
        island.sort_by(ScalarIndividual::compare);
    }

    let mut history = Vec::with_capacity(config.generations);
    for generation in 1..=config.generations {
        if generation > 1 {
            let mut batch = Vec::new();
            let mut owner = Vec::new();
            for (i, island) in islands.iter().enumerate() {
                for child in offspring(&mut rng, vars, island, config) {
                    batch.push(child);
                    owner.push(i);
                }
            }
            let evaluated = evaluate_prepared(problem, batch)?;
            evaluations += evaluated.len();
            for (d, i) in evaluated.into_iter().zip(owner) {
                islands[i].push(ScalarIndividual::new(d, scalarisation));
            }
            for island in &mut islands {
                island.sort_by(ScalarIndividual::compare);
                island.truncate(mu);
            }
        }
        let migrated =
            config.islands > 1 && migrants > 0 && generation % config.migration_interval == 0;
        if migrated {
            migrate(&mut islands, migrants);
        }
        let record = IslandRecord {
            generation,
            evaluations,
            best_fitness: islands
                .iter()
                .filter_map(|isl| isl.first())
                .filter(|b| b.total_violation <= 0.0)
                .map(|b| b.fitness)
                .min_by(f64::total_cmp),
            feasible: islands
                .iter()
                .flatten()
                .filter(|m| m.total_violation <= 0.0)
                .count(),
            migrated,
        };
        let control = observer(&record);
        history.push(record);
        if control == Control::Cancel {
            return Err(OptimError::Cancelled { generation });
        }
    }

    let island_best: Vec<ScalarIndividual> = islands
        .iter()
        .filter_map(|isl| isl.first().cloned())
        .collect();
    let best = island_best
        .iter()
        .min_by(|a, b| a.compare(b))
        .cloned()
        .ok_or_else(|| OptimError::InvalidData("no design could be generated".into()))?;
    Ok(IslandResult {
        best,
        island_best,
        history,
        evaluations,
        seed: config.seed,
    })
}

/// Up to `island_population` children of one island (sorted best first), duplicates dropped.
fn offspring(
    rng: &mut Rng,
    vars: &[Variable],
    island: &[ScalarIndividual],
    config: &IslandConfig,
) -> Vec<Vec<f64>> {
    let n = island.len();
    if n == 0 {
        // Only possible when the design space holds fewer distinct designs than islands.
        return Vec::new();
    }
    let tournament = |rng: &mut Rng| {
        let (a, b) = (rng.below(n), rng.below(n));
        match island[a].compare(&island[b]) {
            Ordering::Less => a,
            Ordering::Greater => b,
            Ordering::Equal => {
                if rng.chance(0.5) {
                    a
                } else {
                    b
                }
            }
        }
    };
    let mut children: Vec<Vec<f64>> = Vec::with_capacity(config.island_population);
    // A converged island may produce only duplicates: stop after a bounded number of matings
    // (pymoo's mating likewise gives up after 100 rounds).
    for _ in 0..MAX_MATINGS_PER_MEMBER * config.island_population {
        if children.len() >= config.island_population {
            break;
        }
        let (p1, p2) = (tournament(rng), tournament(rng));
        let (c1, c2) = config
            .crossover
            .cross(rng, vars, &island[p1].x, &island[p2].x);
        for mut c in [c1, c2] {
            config.mutation.mutate(rng, vars, &mut c);
            let duplicate = island.iter().any(|m| is_duplicate(&m.x, &c))
                || children.iter().any(|o| is_duplicate(o, &c));
            if !duplicate && children.len() < config.island_population {
                children.push(c);
            }
        }
    }
    children
}

/// Ring migration: copies of the best `migrants` of island i replace the worst of island i+1.
fn migrate(islands: &mut [Vec<ScalarIndividual>], migrants: usize) {
    let k = islands.len();
    let emigrants: Vec<Vec<ScalarIndividual>> = islands
        .iter()
        .map(|isl| isl.iter().take(migrants).cloned().collect())
        .collect();
    for (i, group) in emigrants.into_iter().enumerate() {
        let target = &mut islands[(i + 1) % k];
        let keep = target.len().saturating_sub(group.len());
        target.truncate(keep);
        target.extend(group);
        target.sort_by(ScalarIndividual::compare);
    }
}
