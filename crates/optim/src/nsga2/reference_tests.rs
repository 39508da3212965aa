//! Bit-identity of NSGA-II with the straightforward implementation that the fast
//! non-dominated sort, the sorted duplicate set and the sort-based duplicate filter of the
//! crowding distance replaced (issue 9, part 5). The functions prefixed `reference_` are that
//! implementation as it was, kept as the oracle: Deb's sort with the full table of dominance
//! relations, and duplicate checks that compare a design (or objective vector) with every
//! other one. Everything they share with the production code (tournament, crossover,
//! mutation, evaluation, records) did not change.

use super::*;
use crate::duplicates::DesignSet;
use crate::operators::BOUNDARY_CROWDING;
use crate::problem::{dominates, evaluate_prepared, Evaluation, EvaluationError};
use crate::testproblems::{Dtlz2, Srn, Zdt, ZdtKind};

fn reference_is_duplicate(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() <= 1e-32
}

fn reference_fronts(objectives: &[&[f64]], stop_after: usize) -> Vec<Vec<usize>> {
    let n = objectives.len();
    let mut dominated_by_count = vec![0usize; n];
    let mut dominates_list: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in (i + 1)..n {
            if dominates(objectives[i], objectives[j]) {
                dominates_list[i].push(j);
                dominated_by_count[j] += 1;
            } else if dominates(objectives[j], objectives[i]) {
                dominates_list[j].push(i);
                dominated_by_count[i] += 1;
            }
        }
    }
    let mut fronts = Vec::new();
    let mut current: Vec<usize> = (0..n).filter(|&i| dominated_by_count[i] == 0).collect();
    let mut ranked = 0;
    while !current.is_empty() {
        ranked += current.len();
        let mut next = Vec::new();
        for &i in &current {
            for &j in &dominates_list[i] {
                dominated_by_count[j] -= 1;
                if dominated_by_count[j] == 0 {
                    next.push(j);
                }
            }
        }
        next.sort_unstable();
        fronts.push(current);
        if ranked >= stop_after {
            break;
        }
        current = next;
    }
    fronts
}

fn reference_crowding_distance(objectives: &[&[f64]]) -> Vec<f64> {
    let n = objectives.len();
    if n <= 2 {
        return vec![BOUNDARY_CROWDING; n];
    }
    let unique: Vec<usize> = (0..n)
        .filter(|&i| (0..i).all(|j| objectives[i] != objectives[j]))
        .collect();
    let m = objectives[0].len();
    let mut cd = vec![0.0; unique.len()];
    let columns = (0..m).map(|k| {
        unique
            .iter()
            .map(|&i| objectives[i][k])
            .collect::<Vec<f64>>()
    });
    for column in columns {
        let mut order: Vec<usize> = (0..column.len()).collect();
        order.sort_by(|&a, &b| column[a].total_cmp(&column[b]));
        let value = |pos: usize| column[order[pos]];
        let norm = value(order.len() - 1) - value(0);
        for pos in 0..order.len() {
            let gap = if norm <= 0.0 {
                0.0
            } else if pos == 0 || pos + 1 == order.len() {
                f64::INFINITY
            } else {
                (value(pos + 1) - value(pos - 1)) / norm
            };
            cd[order[pos]] += gap;
        }
    }
    let mut out = vec![0.0; n];
    for (u, &i) in unique.iter().enumerate() {
        let d = cd[u] / m as f64;
        out[i] = if d.is_finite() { d } else { BOUNDARY_CROWDING };
    }
    out
}

fn reference_random_unique_designs(
    rng: &mut Rng,
    vars: &[Variable],
    count: usize,
    unique: bool,
) -> Vec<Vec<f64>> {
    let mut designs: Vec<Vec<f64>> = Vec::with_capacity(count);
    for _ in 0..MAX_MATING_ROUNDS {
        while designs.len() < count {
            let x: Vec<f64> = vars.iter().map(|v| v.from_unit(rng.next_f64())).collect();
            if unique && designs.iter().any(|d| reference_is_duplicate(d, &x)) {
                break;
            }
            designs.push(x);
        }
        if designs.len() == count {
            break;
        }
    }
    designs
}

fn reference_mate(
    rng: &mut Rng,
    vars: &[Variable],
    pop: &[Individual],
    config: &Nsga2Config,
) -> Vec<Vec<f64>> {
    let target = config.population;
    let mut offspring: Vec<Vec<f64>> = Vec::with_capacity(target);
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
            let mut kept: Vec<Vec<f64>> = Vec::with_capacity(batch.len());
            for child in batch {
                let duplicate = kept.iter().any(|k| reference_is_duplicate(k, &child))
                    || pop.iter().any(|p| reference_is_duplicate(&p.x, &child))
                    || offspring.iter().any(|o| reference_is_duplicate(o, &child));
                if !duplicate {
                    kept.push(child);
                }
            }
            batch = kept;
        }
        batch.truncate(remaining);
        offspring.extend(batch);
        if offspring.len() >= target {
            break;
        }
    }
    offspring
}

fn reference_survive(pop: Vec<Individual>, n: usize, rng: &mut Rng) -> Vec<Individual> {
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
        reference_fronts(&objectives, keep_feasible)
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
        let cd = reference_crowding_distance(&front_objectives);
        let room = keep_feasible - chosen.len();
        let order: Vec<usize> = if front.len() > room {
            let mut order = rng.permutation(front.len());
            order.sort_by(|&a, &b| cd[b].total_cmp(&cd[a]));
            order.truncate(room);
            order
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
            slots[i].take().map(|mut ind| {
                ind.rank = rank;
                ind.crowding = crowding;
                ind
            })
        })
        .collect()
}

fn reference_nsga2<P: Problem + ?Sized>(
    problem: &P,
    config: &Nsga2Config,
) -> Result<Nsga2Result, OptimError> {
    validate_problem(problem)?;
    validate_config(config, problem.variables(), problem.n_objectives())?;
    assert!(config.seeds.is_empty(), "the reference runs unseeded");
    let vars = problem.variables();
    let mut rng = Rng::new(config.seed);

    let initial = reference_random_unique_designs(
        &mut rng,
        vars,
        config.population,
        config.eliminate_duplicates,
    );
    let evaluated = evaluate_prepared(problem, initial)?;
    let mut evaluations = evaluated.len();
    let members = evaluated
        .into_iter()
        .map(Individual::from_design)
        .collect::<Vec<_>>();
    let n = members.len();
    let mut population = reference_survive(members, n, &mut rng);
    let mut history = Vec::with_capacity(config.generations);

    for generation in 1..=config.generations {
        if generation > 1 {
            let offspring = reference_mate(&mut rng, vars, &population, config);
            if offspring.is_empty() {
                break;
            }
            let evaluated = evaluate_prepared(problem, offspring)?;
            evaluations += evaluated.len();
            population.extend(evaluated.into_iter().map(Individual::from_design));
            population = reference_survive(population, config.population, &mut rng);
        }
        history.push(record(generation, evaluations, &population, config)?);
    }
    Ok(Nsga2Result {
        population,
        history,
        evaluations,
        seed: config.seed,
    })
}

/// Objective vectors on a coarse grid, so that ties in single objectives and whole duplicate
/// points are frequent, with −0 next to +0.
fn grid_points(rng: &mut Rng, n: usize, m: usize, levels: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|_| {
            (0..m)
                .map(|_| match rng.below(levels + 1) {
                    0 => -0.0,
                    l => l as f64 - 1.0,
                })
                .collect()
        })
        .collect()
}

#[test]
fn fronts_match_the_full_dominance_table() {
    let mut rng = Rng::new(91);
    let mut cases = 0;
    for m in 1..=4 {
        for &n in &[0, 1, 2, 3, 7, 40, 200] {
            for levels in [2, 5, 1000] {
                for _ in 0..4 {
                    let points = if levels == 1000 {
                        (0..n)
                            .map(|_| (0..m).map(|_| rng.next_f64()).collect())
                            .collect()
                    } else {
                        grid_points(&mut rng, n, m, levels)
                    };
                    let refs: Vec<&[f64]> = points.iter().map(|p| p.as_slice()).collect();
                    for stop_after in [0, 1, n / 2, n, usize::MAX] {
                        assert_eq!(
                            non_dominated_fronts(&refs, stop_after),
                            reference_fronts(&refs, stop_after),
                            "m {m}, n {n}, levels {levels}, stop after {stop_after}: {points:?}"
                        );
                        cases += 1;
                    }
                }
            }
        }
    }
    assert_eq!(cases, 4 * 7 * 3 * 4 * 5);
}

#[test]
fn crowding_matches_the_pairwise_duplicate_filter() {
    let mut rng = Rng::new(5);
    for m in 1..=3 {
        for &n in &[0, 1, 2, 3, 5, 30, 150] {
            for levels in [1, 3, 1000] {
                let mut points = if levels == 1000 {
                    (0..n)
                        .map(|_| (0..m).map(|_| rng.next_f64()).collect())
                        .collect()
                } else {
                    grid_points(&mut rng, n, m, levels)
                };
                if n > 3 {
                    // A NaN equals nothing, not even an identical copy of its own point.
                    points[1][0] = f64::NAN;
                    points[3] = points[1].clone();
                }
                let refs: Vec<&[f64]> = points.iter().map(|p| p.as_slice()).collect();
                let fast = crate::operators::crowding_distance(&refs);
                let reference = reference_crowding_distance(&refs);
                assert_eq!(format!("{fast:?}"), format!("{reference:?}"), "{points:?}");
            }
        }
    }
}

#[test]
fn design_set_and_pairwise_test_answer_as_the_linear_scan() {
    let mut rng = Rng::new(17);
    // Perturbations around and across the threshold of a distance of 1e-16, subnormal ones,
    // and coordinates where the spacing of doubles is coarser (1e4) or comparable to the
    // threshold itself (1e-16).
    let steps = [
        0.0,
        5e-324,
        1e-310,
        1e-17,
        5e-17,
        7.07e-17,
        1e-16,
        1.0000001e-16,
        2e-16,
        1e-12,
        0.3,
    ];
    let scales = [1.0, 1e4, 1e-16];
    let (mut duplicates, mut distinct) = (0, 0);
    for integer_first in [false, true] {
        let vars = if integer_first {
            vec![
                Variable::integer(0.0, 3.0),
                Variable::continuous(-1.0, 1.0),
                Variable::continuous(-1.0, 1.0),
            ]
        } else {
            vec![Variable::continuous(-1.0, 1.0); 3]
        };
        for &scale in &scales {
            // The set starts from a bulk of designs (some repeated), as mating's does from the
            // population, and then grows one design at a time.
            let mut members: Vec<Vec<f64>> = (0..40)
                .map(|_| {
                    vars.iter()
                        .map(|v| {
                            if v.integer {
                                rng.below(4) as f64
                            } else {
                                scale * (2.0 * rng.next_f64() - 1.0)
                            }
                        })
                        .collect()
                })
                .collect();
            members.extend(members[..10].to_vec());
            let mut set = DesignSet::new(&vars, 0);
            set.extend(members.iter().map(|m| m.as_slice()));
            for _ in 0..600 {
                let candidate: Vec<f64> = if rng.chance(0.2) {
                    vars.iter()
                        .map(|v| {
                            if v.integer {
                                rng.below(4) as f64
                            } else {
                                scale * (2.0 * rng.next_f64() - 1.0)
                            }
                        })
                        .collect()
                } else {
                    let mut c = members[rng.below(members.len())].clone();
                    for (x, v) in c.iter_mut().zip(&vars) {
                        if !v.integer && rng.chance(0.5) {
                            let step = steps[rng.below(steps.len())];
                            *x += if rng.chance(0.5) { step } else { -step };
                            if *x == 0.0 && rng.chance(0.5) {
                                *x = -0.0;
                            }
                        }
                    }
                    c
                };
                // The pairwise test itself (which the island GA uses directly) agrees too.
                for m in &members {
                    assert_eq!(
                        crate::duplicates::is_duplicate(m, &candidate),
                        reference_is_duplicate(m, &candidate)
                    );
                }
                let expected = members
                    .iter()
                    .any(|m| reference_is_duplicate(m, &candidate));
                assert_eq!(set.contains(&candidate), expected, "{candidate:?}");
                if expected {
                    duplicates += 1;
                } else {
                    distinct += 1;
                }
                set.insert(&candidate);
                members.push(candidate);
            }
        }
    }
    // Both answers must occur often for the comparison to mean anything.
    assert!(
        duplicates > 500 && distinct > 500,
        "{duplicates} / {distinct}"
    );
}

/// Three integer variables with five values each: 125 designs, so that duplicate elimination
/// decides much of every generation and a population of 100 exhausts the space. One
/// constraint, violated below x0 + x1 = 2.
struct IntegerGrid {
    vars: [Variable; 3],
}

impl Problem for IntegerGrid {
    fn variables(&self) -> &[Variable] {
        &self.vars
    }
    fn n_objectives(&self) -> usize {
        2
    }
    fn n_constraints(&self) -> usize {
        1
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        Ok(Evaluation::new(
            vec![x[0] + 0.5 * x[2], (4.0 - x[0]) * (1.0 + x[1]) - x[2]],
            vec![(2.0 - x[0] - x[1]).max(0.0)],
        ))
    }
}

/// An integer and a continuous variable with three objectives and a constraint that cuts the
/// front: f = ((n − 2)² + y², (y − 1)² + n, |y| + 0.1 n), violated when n + y > 5.
struct MixedThree {
    vars: [Variable; 2],
}

impl Problem for MixedThree {
    fn variables(&self) -> &[Variable] {
        &self.vars
    }
    fn n_objectives(&self) -> usize {
        3
    }
    fn n_constraints(&self) -> usize {
        1
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        let (n, y) = (x[0], x[1]);
        Ok(Evaluation::new(
            vec![
                (n - 2.0).powi(2) + y * y,
                (y - 1.0).powi(2) + n,
                y.abs() + 0.1 * n,
            ],
            vec![(n + y - 5.0).max(0.0)],
        ))
    }
}

fn assert_bit_identical(problem: &dyn Problem, config: &Nsga2Config) {
    let fast = nsga2(problem, config, &mut |_| Control::Continue).expect("valid run");
    let reference = reference_nsga2(problem, config).expect("valid run");
    // Debug prints every f64 in its shortest round-trip form: equal strings mean equal bits.
    assert_eq!(format!("{fast:?}"), format!("{reference:?}"), "{config:?}");
}

#[test]
fn nsga2_is_bit_identical_to_the_reference() {
    let zdt1 = Zdt::new(ZdtKind::Zdt1, 30);
    let zdt3 = Zdt::new(ZdtKind::Zdt3, 10);
    let srn = Srn::default();
    let dtlz2 = Dtlz2::new(3, 12);
    let grid = IntegerGrid {
        vars: [Variable::integer(0.0, 4.0); 3],
    };
    let mixed = MixedThree {
        vars: [Variable::integer(0.0, 6.0), Variable::continuous(-3.0, 3.0)],
    };
    let sized = |population: usize, generations: usize, reference: Option<Vec<f64>>| Nsga2Config {
        population,
        generations,
        hypervolume_reference: reference,
        ..Default::default()
    };
    let cases: [(&dyn Problem, Nsga2Config); 6] = [
        (&zdt1, sized(100, 80, Some(vec![1.1, 1.1]))),
        (&zdt3, sized(40, 60, None)),
        (&srn, sized(60, 60, Some(vec![300.0, 100.0]))),
        (&dtlz2, sized(92, 60, Some(vec![1.5, 1.5, 1.5]))),
        (&grid, sized(100, 30, Some(vec![10.0, 30.0]))),
        (&mixed, sized(30, 60, Some(vec![30.0, 20.0, 5.0]))),
    ];
    for (problem, sizes) in cases {
        for seed in [1, 2, 3] {
            let config = Nsga2Config {
                seed,
                ..sizes.clone()
            };
            assert_bit_identical(problem, &config);
            // Without duplicate elimination the same code paths decide alone.
            let keep_duplicates = Nsga2Config {
                eliminate_duplicates: false,
                generations: 10,
                ..config
            };
            assert_bit_identical(problem, &keep_duplicates);
        }
    }
}
