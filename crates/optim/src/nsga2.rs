//! NSGA-II (Deb, Pratap, Agarwal & Meyarivan 2002) with pymoo 0.6's defaults and details
//! (docs/model.md §7 stage 4): population 100, random initial sampling, binary tournament on
//! constraint violation → Pareto dominance → crowding distance, SBX η=15 p=0.9, polynomial
//! mutation η=20 p=1/n_var, rounding of integer variables, duplicate elimination, and
//! survival by non-dominated sorting and crowding distance with constraint-domination.
//!
//! Generations are counted as pymoo's `n_gen`: the evaluated initial population is
//! generation 1, so `generations = 250` means 250 × `population` evaluations at most.

use serde::{Deserialize, Serialize};
use std::convert::Infallible;

use crate::duplicates::DesignSet;
use crate::error::{invalid, OptimError};
use crate::indicators::hypervolume_of;
use crate::nondominated::{non_dominated_fronts, total_order_key};
use crate::operators::{crowding_distance, PolynomialMutation, Sbx};
use crate::problem::{
    check_outcomes, evaluate_each, validate_problem, BatchEvaluator, EvaluatedDesign, Problem,
    Variable,
};
use crate::rng::Rng;

/// pymoo's `Mating(n_max_iterations=100)`: how many rounds of mating are tried to fill the
/// offspring with designs that are not duplicates.
const MAX_MATING_ROUNDS: usize = 100;

/// Parameters of [`nsga2`]; `Default` gives pymoo 0.6's defaults with 200 generations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Nsga2Config {
    /// Population size, also the number of offspring per generation (pymoo `pop_size`).
    pub population: usize,
    /// Number of generations, the initial population counting as the first (pymoo `n_gen`).
    pub generations: usize,
    pub seed: u64,
    pub crossover: Sbx,
    pub mutation: PolynomialMutation,
    /// Drop offspring identical to a member of the population or to another offspring
    /// (pymoo `eliminate_duplicates=True`).
    pub eliminate_duplicates: bool,
    /// Reference point of the per-generation hypervolume, one coordinate per objective (two
    /// or three objectives: the exact hypervolume of [`crate::indicators::hypervolume`]).
    pub hypervolume_reference: Option<Vec<f64>>,
    /// Designs placed first in the initial population, the rest drawn at random: a known
    /// design (the one being improved) then takes part in the search from the start, and
    /// elitist survival keeps it, or what dominates it, to the end. Each must have one value
    /// per variable inside its bounds; integer variables are rounded. At most `population`.
    #[serde(default)]
    pub seeds: Vec<Vec<f64>>,
}

impl Default for Nsga2Config {
    fn default() -> Self {
        Self {
            population: 100,
            generations: 200,
            seed: 0,
            crossover: Sbx::default(),
            mutation: PolynomialMutation::default(),
            eliminate_duplicates: true,
            hypervolume_reference: None,
            seeds: Vec::new(),
        }
    }
}

/// A member of the population after survival.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Individual {
    /// Design as evaluated (integer variables rounded).
    pub x: Vec<f64>,
    pub objectives: Vec<f64>,
    pub violations: Vec<f64>,
    pub total_violation: f64,
    /// Non-domination rank, 0 for the first front. Under constraint-domination the infeasible
    /// members rank after all feasible fronts, in order of increasing total violation (equal
    /// violations share a rank).
    pub rank: usize,
    /// Crowding distance inside the member's front (pymoo's definition; boundary points get
    /// [`crate::operators::BOUNDARY_CROWDING`]); 0 for infeasible members.
    pub crowding: f64,
}

impl Individual {
    pub fn is_feasible(&self) -> bool {
        self.total_violation <= 0.0
    }

    fn from_design(d: EvaluatedDesign) -> Self {
        Self {
            x: d.x,
            objectives: d.objectives,
            violations: d.violations,
            total_violation: d.total_violation,
            rank: 0,
            crowding: 0.0,
        }
    }
}

/// Progress after one generation, as given to the observer and kept in the history.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationRecord {
    /// 1 for the initial population.
    pub generation: usize,
    /// Evaluations so far.
    pub evaluations: usize,
    /// Feasible members of the population.
    pub feasible: usize,
    /// Members of the first feasible front.
    pub front_size: usize,
    /// Hypervolume of the first feasible front, if a reference point was given.
    pub hypervolume: Option<f64>,
}

/// What the observer wants after a generation. Cancellation is cooperative: it takes effect
/// between generations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Continue,
    Cancel,
}

/// The final population with rank and crowding, and the history of every generation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Nsga2Result {
    pub population: Vec<Individual>,
    pub history: Vec<GenerationRecord>,
    pub evaluations: usize,
    pub seed: u64,
}

impl Nsga2Result {
    /// The feasible members of rank 0: the approximation of the Pareto front.
    pub fn pareto_front(&self) -> Vec<&Individual> {
        self.population
            .iter()
            .filter(|i| i.rank == 0 && i.is_feasible())
            .collect()
    }
}

fn validate_config(
    config: &Nsga2Config,
    vars: &[Variable],
    n_obj: usize,
) -> Result<(), OptimError> {
    if config.population < 4 {
        return Err(invalid(
            "population",
            format!("must be at least 4, got {}", config.population),
        ));
    }
    if config.generations == 0 {
        return Err(invalid("generations", "must be at least 1"));
    }
    config.crossover.validate()?;
    config.mutation.validate()?;
    validate_seeds(&config.seeds, vars, config.population)?;
    if let Some(r) = &config.hypervolume_reference {
        if !(2..=3).contains(&n_obj) {
            return Err(invalid(
                "hypervolume_reference",
                format!(
                    "the exact hypervolume needs two or three objectives, the problem has {n_obj}"
                ),
            ));
        }
        if r.len() != n_obj || r.iter().any(|v| !v.is_finite()) {
            return Err(invalid(
                "hypervolume_reference",
                format!(
                    "must be {n_obj} finite numbers, one per objective, got {}",
                    r.len()
                ),
            ));
        }
    }
    Ok(())
}

fn validate_seeds(
    seeds: &[Vec<f64>],
    vars: &[Variable],
    population: usize,
) -> Result<(), OptimError> {
    if seeds.len() > population {
        return Err(invalid(
            "seeds",
            format!(
                "at most the population ({population}) can be seeded, got {}",
                seeds.len()
            ),
        ));
    }
    for (k, x) in seeds.iter().enumerate() {
        if x.len() != vars.len() {
            return Err(invalid(
                "seeds",
                format!(
                    "seed {k} has {} values for {} variables",
                    x.len(),
                    vars.len()
                ),
            ));
        }
        if let Some(i) = x
            .iter()
            .zip(vars)
            .position(|(&v, var)| !(v >= var.lower && v <= var.upper))
        {
            return Err(invalid(
                "seeds",
                format!(
                    "seed {k}: variable {i} = {} lies outside [{}, {}]",
                    x[i], vars[i].lower, vars[i].upper
                ),
            ));
        }
    }
    Ok(())
}

/// Why [`nsga2_batched`] stopped without a result.
#[derive(Clone, Debug, PartialEq)]
pub enum BatchedError<I> {
    /// The optimiser's own error: an invalid configuration or problem, a failed evaluation,
    /// cancellation by the observer.
    Optim(OptimError),
    /// The batch evaluator interrupted the run: it could not answer a batch (for example
    /// because the batch is being evaluated elsewhere and the run will be resumed later).
    Interrupted(I),
}

impl<I> From<OptimError> for BatchedError<I> {
    fn from(e: OptimError) -> Self {
        BatchedError::Optim(e)
    }
}

/// Runs NSGA-II on `problem`. After every generation (the initial population included) the
/// observer receives the [`GenerationRecord`]; returning [`Control::Cancel`] stops the run
/// with [`OptimError::Cancelled`]. Random numbers are drawn serially from one [`Rng`] seeded
/// with `config.seed`, and each generation's offspring are evaluated in parallel, so the
/// result depends on the seed only, never on the number of rayon threads.
///
/// The run ends early, with a shorter history, if a generation cannot produce a single
/// offspring that is not a duplicate (a design space with fewer distinct designs than the
/// population).
pub fn nsga2<P: Problem + ?Sized>(
    problem: &P,
    config: &Nsga2Config,
    observer: &mut dyn FnMut(&GenerationRecord) -> Control,
) -> Result<Nsga2Result, OptimError> {
    let mut in_process =
        |designs: &[Vec<f64>]| Ok::<_, Infallible>(evaluate_each(problem, designs));
    nsga2_batched(problem, config, &mut in_process, observer).map_err(|e| match e {
        BatchedError::Optim(e) => e,
        BatchedError::Interrupted(never) => match never {},
    })
}

/// [`nsga2`] with the evaluations of each generation asked of `evaluate`, one batch per
/// generation (the initial population first): the designs, integer variables rounded and
/// inside the bounds, and one [`Outcome`] back for each, in their order. `problem` supplies
/// the variables, objectives and constraints; its `evaluate` is not called.
///
/// The evaluator may interrupt the run by returning `Err`; the run then stops with
/// [`BatchedError::Interrupted`]. Because the run is a deterministic function of the seed and
/// of the batch answers, a run that is started again with an evaluator that replays the same
/// answers reaches the interrupted batch in the same state, asks for the same designs, and
/// then continues exactly as an uninterrupted run would.
pub fn nsga2_batched<P: Problem + ?Sized, I>(
    problem: &P,
    config: &Nsga2Config,
    evaluate: &mut BatchEvaluator<'_, I>,
    observer: &mut dyn FnMut(&GenerationRecord) -> Control,
) -> Result<Nsga2Result, BatchedError<I>> {
    validate_problem(problem)?;
    validate_config(config, problem.variables(), problem.n_objectives())?;
    let vars = problem.variables();
    let mut rng = Rng::new(config.seed);
    let mut evaluate_checked =
        |designs: Vec<Vec<f64>>| -> Result<Vec<Individual>, BatchedError<I>> {
            let outcomes = evaluate(&designs).map_err(BatchedError::Interrupted)?;
            Ok(check_outcomes(problem, designs, outcomes)?
                .into_iter()
                .map(Individual::from_design)
                .collect())
        };

    let mut initial: Vec<Vec<f64>> = config
        .seeds
        .iter()
        .map(|x| x.iter().zip(vars).map(|(&v, var)| var.repair(v)).collect())
        .collect();
    initial.extend(random_unique_designs(
        &mut rng,
        vars,
        config.population - initial.len(),
        config.eliminate_duplicates,
    ));
    let members = evaluate_checked(initial)?;
    let mut evaluations = members.len();
    let n = members.len();
    let mut population = survive(members, n, &mut rng);
    let mut history = Vec::with_capacity(config.generations);

    for generation in 1..=config.generations {
        if generation > 1 {
            let offspring = mate(&mut rng, vars, &population, config);
            if offspring.is_empty() {
                // Every candidate was a duplicate: the population has converged to fewer
                // distinct designs than needed, and further generations cannot change it.
                break;
            }
            let evaluated = evaluate_checked(offspring)?;
            evaluations += evaluated.len();
            population.extend(evaluated);
            population = survive(population, config.population, &mut rng);
        }
        let record = record(generation, evaluations, &population, config)?;
        let control = observer(&record);
        history.push(record);
        if control == Control::Cancel {
            return Err(OptimError::Cancelled { generation }.into());
        }
    }
    Ok(Nsga2Result {
        population,
        history,
        evaluations,
        seed: config.seed,
    })
}

fn record(
    generation: usize,
    evaluations: usize,
    population: &[Individual],
    config: &Nsga2Config,
) -> Result<GenerationRecord, OptimError> {
    let front: Vec<&[f64]> = population
        .iter()
        .filter(|i| i.rank == 0 && i.is_feasible())
        .map(|i| i.objectives.as_slice())
        .collect();
    let hypervolume = match &config.hypervolume_reference {
        Some(r) => Some(hypervolume_of(&front, r)?),
        None => None,
    };
    Ok(GenerationRecord {
        generation,
        evaluations,
        feasible: population.iter().filter(|i| i.is_feasible()).count(),
        front_size: front.len(),
        hypervolume,
    })
}

/// `count` uniform random designs (pymoo's `FloatRandomSampling`; integers rounded), with
/// duplicates redrawn when `unique` (at most
/// [`MAX_MATING_ROUNDS`] rounds, so a tiny integer space cannot loop forever).
pub(crate) fn random_unique_designs(
    rng: &mut Rng,
    vars: &[Variable],
    count: usize,
    unique: bool,
) -> Vec<Vec<f64>> {
    let mut designs: Vec<Vec<f64>> = Vec::with_capacity(count);
    let mut drawn = DesignSet::new(vars, count);
    for _ in 0..MAX_MATING_ROUNDS {
        while designs.len() < count {
            let x: Vec<f64> = vars.iter().map(|v| v.from_unit(rng.next_f64())).collect();
            if unique {
                if drawn.contains(&x) {
                    break;
                }
                drawn.insert(&x);
            }
            designs.push(x);
        }
        if designs.len() == count {
            break;
        }
    }
    designs
}

/// pymoo's `binary_tournament` for NSGA-II: the smaller constraint violation wins if either is
/// infeasible; otherwise the dominating design wins, then the larger crowding distance; ties
/// are broken at random.
pub(crate) fn tournament_winner(rng: &mut Rng, pop: &[Individual], a: usize, b: usize) -> usize {
    let (pa, pb) = (&pop[a], &pop[b]);
    let pick_random = |rng: &mut Rng| if rng.chance(0.5) { a } else { b };
    if pa.total_violation > 0.0 || pb.total_violation > 0.0 {
        return match pa.total_violation.total_cmp(&pb.total_violation) {
            std::cmp::Ordering::Less => a,
            std::cmp::Ordering::Greater => b,
            std::cmp::Ordering::Equal => pick_random(rng),
        };
    }
    if crate::problem::dominates(&pa.objectives, &pb.objectives) {
        return a;
    }
    if crate::problem::dominates(&pb.objectives, &pa.objectives) {
        return b;
    }
    match pa.crowding.total_cmp(&pb.crowding) {
        std::cmp::Ordering::Greater => a,
        std::cmp::Ordering::Less => b,
        std::cmp::Ordering::Equal => pick_random(rng),
    }
}

/// Parent pairs for `n_matings` matings (pymoo `TournamentSelection(pressure=2)`): the
/// competitors are taken from concatenated random permutations of the population.
fn select_parents(rng: &mut Rng, pop: &[Individual], n_matings: usize) -> Vec<(usize, usize)> {
    let needed = n_matings * 4;
    let mut competitors = Vec::with_capacity(needed + pop.len());
    while competitors.len() < needed {
        competitors.extend(rng.permutation(pop.len()));
    }
    let winners: Vec<usize> = competitors[..needed]
        .chunks_exact(2)
        .map(|c| tournament_winner(rng, pop, c[0], c[1]))
        .collect();
    winners.chunks_exact(2).map(|w| (w[0], w[1])).collect()
}

/// pymoo's `Mating` loop: select, cross (all first children, then all second children, as
/// pymoo orders them), mutate and round, drop duplicates, and repeat until `population`
/// offspring exist or [`MAX_MATING_ROUNDS`] rounds have passed. A child is a duplicate if it
/// duplicates a member of the population, an offspring of an earlier round or an earlier
/// child of its own round; all of them are in one [`DesignSet`].
fn mate(
    rng: &mut Rng,
    vars: &[Variable],
    pop: &[Individual],
    config: &Nsga2Config,
) -> Vec<Vec<f64>> {
    let target = config.population;
    let mut offspring: Vec<Vec<f64>> = Vec::with_capacity(target);
    let mut seen = DesignSet::new(vars, pop.len() + 2 * target);
    if config.eliminate_duplicates {
        seen.extend(pop.iter().map(|p| p.x.as_slice()));
    }
    for _ in 0..MAX_MATING_ROUNDS {
        let remaining = target - offspring.len();
        let parents = select_parents(rng, pop, remaining.div_ceil(2));
        let mut firsts = Vec::with_capacity(parents.len());
        let mut seconds = Vec::with_capacity(parents.len());
        for (a, b) in parents {
            let (c1, c2) = config.crossover.cross(rng, vars, &pop[a].x, &pop[b].x);
            firsts.push(c1);
            seconds.push(c2);
        }
        firsts.extend(seconds);
        let mut batch = firsts;
        for child in &mut batch {
            config.mutation.mutate(rng, vars, child);
        }
        if config.eliminate_duplicates {
            batch.retain(|child| {
                let duplicate = seen.contains(child);
                if !duplicate {
                    seen.insert(child);
                }
                !duplicate
            });
        }
        // Children kept beyond `remaining` were in `seen` while later children of the same
        // round were checked, as when each child was compared with the kept ones before it;
        // this round then fills the offspring and is the last.
        batch.truncate(remaining);
        offspring.extend(batch);
        if offspring.len() >= target {
            break;
        }
    }
    offspring
}

/// pymoo's `RankAndCrowding` survival with constraint-domination: the feasible members are
/// sorted into fronts and taken front by front; the front that does not fit is cut by
/// descending crowding distance with random tie-breaks; remaining places go to infeasible
/// members by increasing total violation.
pub(crate) fn survive(pop: Vec<Individual>, n: usize, rng: &mut Rng) -> Vec<Individual> {
    let (feasible, mut infeasible): (Vec<usize>, Vec<usize>) =
        (0..pop.len()).partition(|&i| pop[i].is_feasible());
    infeasible.sort_by(|&a, &b| pop[a].total_violation.total_cmp(&pop[b].total_violation));

    let mut chosen: Vec<(usize, usize, f64)> = Vec::with_capacity(n);
    let keep_feasible = n.min(feasible.len());
    let objectives: Vec<&[f64]> = feasible
        .iter()
        .map(|&i| pop[i].objectives.as_slice())
        .collect();
    let fronts = if keep_feasible > 0 {
        non_dominated_fronts(&objectives, keep_feasible)
    } else {
        Vec::new()
    };
    let mut used_fronts = 0;
    for (rank, front) in fronts.iter().enumerate() {
        if chosen.len() >= keep_feasible {
            break;
        }
        used_fronts = rank + 1;
        let front_objectives: Vec<&[f64]> = front.iter().map(|&k| objectives[k]).collect();
        let cd = crowding_distance(&front_objectives);
        let room = keep_feasible - chosen.len();
        let order: Vec<usize> = if front.len() > room {
            // Descending crowding, ties in the order of a random permutation (a stable sort
            // of the permutation, done as an unstable sort on (key, position) pairs).
            let permutation = rng.permutation(front.len());
            let mut keyed: Vec<(u64, usize)> = permutation
                .iter()
                .enumerate()
                .map(|(position, &j)| (!total_order_key(cd[j]), position))
                .collect();
            keyed.sort_unstable();
            keyed
                .into_iter()
                .take(room)
                .map(|(_, position)| permutation[position])
                .collect()
        } else {
            (0..front.len()).collect()
        };
        chosen.extend(order.into_iter().map(|j| (feasible[front[j]], rank, cd[j])));
    }
    let mut rank = used_fronts;
    let mut previous_violation = None;
    for &i in infeasible.iter().take(n - chosen.len()) {
        let v = pop[i].total_violation;
        if previous_violation.is_some_and(|p| p < v) {
            rank += 1;
        }
        previous_violation = Some(v);
        chosen.push((i, rank, 0.0));
    }
    let mut slots: Vec<Option<Individual>> = pop.into_iter().map(Some).collect();
    chosen
        .into_iter()
        .filter_map(|(i, rank, crowding)| {
            // Each index appears once in `chosen` (it comes from a partition of 0..len).
            slots[i].take().map(|mut ind| {
                ind.rank = rank;
                ind.crowding = crowding;
                ind
            })
        })
        .collect()
}

#[cfg(test)]
mod reference_tests;

#[cfg(test)]
mod tests {
    use super::*;

    fn member(objectives: [f64; 3], total_violation: f64) -> Individual {
        Individual {
            x: vec![objectives[0]],
            objectives: objectives.to_vec(),
            violations: vec![total_violation],
            total_violation,
            rank: usize::MAX,
            crowding: -1.0,
        }
    }

    #[test]
    fn survival_with_three_objectives_and_constraint_domination() {
        // Feasible: a = (0, 1, 1), b = (1, 0, 1), c = (1, 1, 0) are mutually non-dominated;
        // d = (1, 1, 1) is dominated by each of them; e = (2, 2, 2) by d. Infeasible: f and g
        // violate by 0.5, h by 2, and each would dominate every feasible point.
        let pop = vec![
            member([1.0, 1.0, 1.0], 0.0),
            member([-9.0, -9.0, -9.0], 2.0),
            member([0.0, 1.0, 1.0], 0.0),
            member([-9.0, -8.0, -9.0], 0.5),
            member([1.0, 0.0, 1.0], 0.0),
            member([2.0, 2.0, 2.0], 0.0),
            member([-8.0, -9.0, -9.0], 0.5),
            member([1.0, 1.0, 0.0], 0.0),
        ];
        let mut rng = Rng::new(1);
        let kept = survive(pop.clone(), 8, &mut rng);
        let ranks: Vec<(Vec<f64>, usize)> = kept
            .iter()
            .map(|i| (i.objectives.clone(), i.rank))
            .collect();
        // Feasible fronts first, in index order within a front; then the infeasible members
        // by violation, equal violations sharing a rank.
        assert_eq!(
            ranks,
            vec![
                (vec![0.0, 1.0, 1.0], 0),
                (vec![1.0, 0.0, 1.0], 0),
                (vec![1.0, 1.0, 0.0], 0),
                (vec![1.0, 1.0, 1.0], 1),
                (vec![2.0, 2.0, 2.0], 2),
                (vec![-9.0, -8.0, -9.0], 3),
                (vec![-8.0, -9.0, -9.0], 3),
                (vec![-9.0, -9.0, -9.0], 4),
            ]
        );
        // A front of three is all boundary points; single-member fronts too; infeasible 0.
        let crowding: Vec<f64> = kept.iter().map(|i| i.crowding).collect();
        assert_eq!(&crowding[..5], &[crate::operators::BOUNDARY_CROWDING; 5]);
        assert_eq!(&crowding[5..], &[0.0; 3]);
        // With room for two, the first front is cut; with room for six, one infeasible member
        // with the smallest violation enters (the earlier of the tie after the stable sort).
        let two = survive(pop.clone(), 2, &mut rng);
        assert!(two.iter().all(|i| i.rank == 0 && i.is_feasible()));
        let six = survive(pop, 6, &mut rng);
        assert_eq!(six[5].objectives, vec![-9.0, -8.0, -9.0]);
    }
}
