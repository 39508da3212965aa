//! NSGA-II against analytic Pareto fronts (docs/model.md §7; issue 4's bounds on the IGD, issue
//! 9's on DTLZ2 with three objectives).

use std::time::Instant;

use wetclutch_optim::testproblems::{Dtlz2, Srn, Zdt, ZdtKind};
use wetclutch_optim::{
    hypervolume, igd, nsga2, Control, Evaluation, EvaluationError, Nsga2Config, Nsga2Result,
    OptimError, Problem, Variable,
};

fn run_zdt(kind: ZdtKind, seed: u64) -> (Nsga2Result, f64) {
    let problem = Zdt::new(kind, 30);
    let config = Nsga2Config {
        population: 100,
        generations: 250,
        seed,
        hypervolume_reference: Some(vec![1.1, 1.1]),
        ..Default::default()
    };
    let result = nsga2(&problem, &config, &mut |_| Control::Continue).expect("valid run");
    let front: Vec<Vec<f64>> = result
        .pareto_front()
        .iter()
        .map(|i| i.objectives.clone())
        .collect();
    let d = igd(&front, &problem.pareto_front(1000)).expect("non-empty fronts");
    (result, d)
}

#[test]
fn zdt1_igd() {
    let start = Instant::now();
    let (result, d) = run_zdt(ZdtKind::Zdt1, 1);
    eprintln!("ZDT1 IGD = {d:.5} in {:?}", start.elapsed());
    assert!(d <= 0.006, "ZDT1 IGD {d}");
    assert_eq!(result.history.len(), 250);
    assert_eq!(result.evaluations, 25_000);
}

#[test]
fn zdt2_igd() {
    let (_, d) = run_zdt(ZdtKind::Zdt2, 1);
    eprintln!("ZDT2 IGD = {d:.5}");
    assert!(d <= 0.006, "ZDT2 IGD {d}");
}

#[test]
fn zdt3_igd() {
    let (_, d) = run_zdt(ZdtKind::Zdt3, 1);
    eprintln!("ZDT3 IGD = {d:.5}");
    assert!(d <= 0.008, "ZDT3 IGD {d}");
}

fn run_dtlz2(seed: u64) -> (Nsga2Result, f64) {
    let problem = Dtlz2::new(3, 12);
    let config = Nsga2Config {
        population: 100,
        generations: 250,
        seed,
        hypervolume_reference: Some(vec![1.1; 3]),
        ..Default::default()
    };
    let result = nsga2(&problem, &config, &mut |_| Control::Continue).expect("valid run");
    let front: Vec<Vec<f64>> = result
        .pareto_front()
        .iter()
        .map(|i| i.objectives.clone())
        .collect();
    // pymoo's reference front: 91 Das–Dennis directions (12 partitions) on the unit sphere.
    let d = igd(&front, &problem.pareto_front(12)).expect("non-empty fronts");
    (result, d)
}

#[test]
fn dtlz2_igd_with_three_objectives() {
    // Issue 9: IGD ≤ 0.08 (pymoo 0.6.2 on this machine: median 0.072 over seeds 1–11, at most
    // 0.078).
    for seed in 1..=5 {
        let (result, d) = run_dtlz2(seed);
        eprintln!("DTLZ2 seed {seed}: IGD = {d:.5}");
        assert!(d <= 0.08, "DTLZ2 seed {seed}: IGD {d}");
        assert_eq!(result.evaluations, 25_000);
        assert_eq!(result.history.len(), 250);
        // Every DTLZ2 objective vector has norm 1 + g ≥ 1, so no front dominates any point
        // inside the unit ball: the hypervolume w.r.t. (1.1, 1.1, 1.1) stays below
        // 1.1³ − π/6 (the box less an eighth of the ball), and the search must gain on the
        // random start.
        let hv: Vec<f64> = result
            .history
            .iter()
            .map(|r| r.hypervolume.expect("reference given"))
            .collect();
        assert!(hv[249] < 1.331 - std::f64::consts::PI / 6.0, "{}", hv[249]);
        assert!(hv[249] > hv[0], "{hv:?}");
        let front: Vec<Vec<f64>> = result
            .pareto_front()
            .iter()
            .map(|i| i.objectives.clone())
            .collect();
        assert_eq!(hypervolume(&front, &[1.1; 3]), Ok(hv[249]));
    }
}

fn small_zdt1_run(seed: u64) -> Nsga2Result {
    let config = Nsga2Config {
        population: 40,
        generations: 30,
        seed,
        hypervolume_reference: Some(vec![1.1, 1.1]),
        ..Default::default()
    };
    nsga2(&Zdt::new(ZdtKind::Zdt1, 10), &config, &mut |_| {
        Control::Continue
    })
    .expect("valid run")
}

#[test]
fn same_seed_same_result_with_one_and_two_threads() {
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("thread pool")
    };
    let one = pool(1).install(|| small_zdt1_run(7));
    let two = pool(2).install(|| small_zdt1_run(7));
    assert_eq!(one, two);
    // Debug prints every f64 in its shortest round-trip form: equal strings mean equal bits.
    assert_eq!(format!("{one:?}"), format!("{two:?}"));
    assert_ne!(one, small_zdt1_run(8));
}

fn small_dtlz2_run(seed: u64) -> Nsga2Result {
    let config = Nsga2Config {
        population: 40,
        generations: 30,
        seed,
        hypervolume_reference: Some(vec![1.5; 3]),
        ..Default::default()
    };
    nsga2(&Dtlz2::new(3, 12), &config, &mut |_| Control::Continue).expect("valid run")
}

#[test]
fn three_objective_run_is_the_same_with_one_and_two_threads() {
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("thread pool")
    };
    let one = pool(1).install(|| small_dtlz2_run(7));
    let two = pool(2).install(|| small_dtlz2_run(7));
    assert_eq!(format!("{one:?}"), format!("{two:?}"));
    assert!(one.history.iter().all(|r| r.hypervolume.is_some()));
    assert_ne!(one, small_dtlz2_run(8));
}

#[test]
fn history_hypervolume_grows_and_observer_can_cancel() {
    let result = small_zdt1_run(3);
    let hv: Vec<f64> = result
        .history
        .iter()
        .map(|r| r.hypervolume.expect("reference given"))
        .collect();
    // NSGA-II is elitist: the first front never loses dominated area. ZDT1's front bounds the
    // hypervolume by 1.1² − ∫₀¹ (1 − √f) df − 0.1·(1 + 0) … i.e. 1.21 − 1/3 = 0.8767.
    assert!(hv.windows(2).all(|w| w[1] >= w[0] - 1e-12), "{hv:?}");
    assert!(*hv.last().expect("30 generations") < 1.21 - 1.0 / 3.0);
    assert_eq!(
        result
            .history
            .iter()
            .map(|r| r.generation)
            .collect::<Vec<_>>(),
        (1..=30).collect::<Vec<_>>()
    );

    let mut seen = 0;
    let config = Nsga2Config {
        population: 20,
        generations: 50,
        ..Default::default()
    };
    let cancelled = nsga2(&Zdt::new(ZdtKind::Zdt1, 5), &config, &mut |r| {
        seen = r.generation;
        if r.generation == 5 {
            Control::Cancel
        } else {
            Control::Continue
        }
    });
    assert_eq!(cancelled, Err(OptimError::Cancelled { generation: 5 }));
    assert_eq!(seen, 5);
}

#[test]
fn constrained_srn_ends_feasible_on_the_known_pareto_set() {
    let config = Nsga2Config {
        population: 100,
        generations: 100,
        seed: 2,
        ..Default::default()
    };
    let result = nsga2(&Srn::default(), &config, &mut |_| Control::Continue).expect("valid run");
    assert!(
        result.history[0].feasible < 100,
        "the random start should contain infeasible designs"
    );
    assert!(result.population.iter().all(|i| i.is_feasible()));
    for i in &result.population {
        let g = Srn::constraints(&i.x);
        assert!(g[0] <= 0.0 && g[1] <= 0.0);
    }
    // Away from the constraint boundaries SRN's front is where f1 + f2 = 2 + (x1 − 2)² + 9x1
    // is minimal, i.e. the line x1 = −2.5 (Srinivas & Deb 1994; the circle x1² + x2² = 225
    // adds a boundary piece with x1 ∈ [−5, −2.5]). There f1 + f2 exceeds its minimum −0.25 by
    // (x1 + 2.5)², which must be small against the front's extent (≈ 200 in each objective):
    // below 5 everywhere (a distance of at most 1.8 % of the extent from the line) and below
    // 0.5 for the median point. The front is a line, along which dominance pushes slowly.
    let front = result.pareto_front();
    let interior: Vec<f64> = front
        .iter()
        .filter(|i| Srn::constraints(&i.x).iter().all(|g| *g < -1.0))
        .map(|i| i.objectives[0] + i.objectives[1] + 0.25)
        .collect();
    let mut excess = interior.clone();
    excess.sort_by(f64::total_cmp);
    assert!(interior.len() * 2 > front.len());
    assert!(
        excess[0] >= -1e-9 && excess[excess.len() - 1] < 5.0,
        "{excess:?}"
    );
    assert!(excess[excess.len() / 2] < 0.5, "{excess:?}");
}

struct MixedInteger {
    vars: Vec<Variable>,
}

impl Problem for MixedInteger {
    fn variables(&self) -> &[Variable] {
        &self.vars
    }
    fn n_objectives(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        // Integer count n ∈ [1, 10] and a continuous x: f1 = (n − 3.2)² + x², f2 = (x − 1)² + n.
        if x[0].fract() != 0.0 {
            return Err(EvaluationError(format!("{} is not rounded", x[0])));
        }
        Ok(Evaluation::unconstrained(vec![
            (x[0] - 3.2).powi(2) + x[1] * x[1],
            (x[1] - 1.0).powi(2) + x[0],
        ]))
    }
}

#[test]
fn integer_variables_are_rounded_and_dyn_problem_works() {
    let problem = MixedInteger {
        vars: vec![
            Variable::integer(1.0, 10.0),
            Variable::continuous(-2.0, 2.0),
        ],
    };
    let dynamic: &dyn Problem = &problem;
    let config = Nsga2Config {
        population: 24,
        generations: 20,
        ..Default::default()
    };
    let result = nsga2(dynamic, &config, &mut |_| Control::Continue).expect("valid run");
    assert!(result.population.iter().all(|i| i.x[0].fract() == 0.0));
    assert_eq!(result.population.len(), 24);
    for i in &result.population {
        assert!(i.rank < 24 && i.crowding >= 0.0);
    }
}

#[test]
fn invalid_parameters_are_typed_errors() {
    let zdt = Zdt::new(ZdtKind::Zdt1, 3);
    let run = |config: Nsga2Config| nsga2(&zdt, &config, &mut |_| Control::Continue);
    assert!(matches!(
        run(Nsga2Config {
            population: 3,
            ..Default::default()
        }),
        Err(OptimError::InvalidParameter {
            name: "population",
            ..
        })
    ));
    assert!(run(Nsga2Config {
        generations: 0,
        ..Default::default()
    })
    .is_err());
    let mut bad = Nsga2Config::default();
    bad.crossover.eta = f64::NAN;
    assert!(run(bad).is_err());
    let mut bad = Nsga2Config::default();
    bad.mutation.variable_probability = Some(1.5);
    assert!(run(bad).is_err());
    assert!(run(Nsga2Config {
        hypervolume_reference: Some(vec![1.0]),
        ..Default::default()
    })
    .is_err());
    let bad_bounds = MixedInteger {
        vars: vec![
            Variable::continuous(1.0, 0.0),
            Variable::continuous(0.0, 1.0),
        ],
    };
    assert!(matches!(
        nsga2(&bad_bounds, &Nsga2Config::default(), &mut |_| {
            Control::Continue
        }),
        Err(OptimError::InvalidVariable { index: 0, .. })
    ));
    let nan_bounds = MixedInteger {
        vars: vec![
            Variable::continuous(f64::NAN, 1.0),
            Variable::continuous(0.0, 1.0),
        ],
    };
    assert!(nsga2(&nan_bounds, &Nsga2Config::default(), &mut |_| {
        Control::Continue
    })
    .is_err());
}

#[test]
fn hypervolume_reference_must_fit_the_objectives() {
    // Three objectives need a reference of three coordinates; four objectives have no exact
    // hypervolume here.
    let dtlz2 = |m: usize, reference: Vec<f64>| {
        let config = Nsga2Config {
            hypervolume_reference: Some(reference),
            generations: 2,
            ..Default::default()
        };
        nsga2(&Dtlz2::new(m, 12), &config, &mut |_| Control::Continue)
    };
    assert!(matches!(
        dtlz2(3, vec![1.1, 1.1]),
        Err(OptimError::InvalidParameter {
            name: "hypervolume_reference",
            ..
        })
    ));
    assert!(matches!(
        dtlz2(4, vec![1.1; 4]),
        Err(OptimError::InvalidParameter {
            name: "hypervolume_reference",
            ..
        })
    ));
    assert!(dtlz2(3, vec![1.1; 3]).is_ok());
    assert!(dtlz2(4, Vec::new()).is_err());
}

/// A seed is the first member of the first batch, unchanged but for integer rounding, and
/// elitism keeps it or something that dominates it: on ZDT1 a seed on the true front
/// (x₂… = 0) is never beaten, so a short run from it keeps a front member at least as good
/// in both objectives, which random starts over 3 generations do not reach.
#[test]
fn seeds_lead_the_initial_population_and_survive() {
    let problem = Zdt::new(ZdtKind::Zdt1, 30);
    let mut seed = vec![0.0; 30];
    seed[0] = 0.25;
    // ZDT1 on the true front: f1 = x1, f2 = 1 − √x1.
    let seed_objectives = [0.25, 1.0 - 0.25f64.sqrt()];
    let config = Nsga2Config {
        population: 20,
        generations: 3,
        seed: 7,
        seeds: vec![seed.clone()],
        ..Default::default()
    };
    let mut first_batch: Option<Vec<Vec<f64>>> = None;
    let mut evaluate = |designs: &[Vec<f64>]| {
        first_batch.get_or_insert_with(|| designs.to_vec());
        Ok::<_, std::convert::Infallible>(wetclutch_optim::evaluate_each(&problem, designs))
    };
    let result = wetclutch_optim::nsga2_batched(&problem, &config, &mut evaluate, &mut |_| {
        Control::Continue
    })
    .expect("valid run");
    let first = first_batch.expect("the initial population was evaluated");
    assert_eq!(first.len(), 20);
    assert_eq!(first[0], seed);
    let at_least_as_good = result.pareto_front().iter().any(|i| {
        i.objectives
            .iter()
            .zip(seed_objectives)
            .all(|(&o, s)| o <= s + 1e-12)
    });
    assert!(
        at_least_as_good,
        "the seed or a design dominating it survives"
    );

    let unseeded = nsga2(
        &problem,
        &Nsga2Config {
            seeds: Vec::new(),
            ..config.clone()
        },
        &mut |_| Control::Continue,
    )
    .expect("valid run");
    assert!(
        !unseeded.pareto_front().iter().any(|i| i
            .objectives
            .iter()
            .zip(seed_objectives)
            .all(|(&o, s)| o <= s + 1e-12)),
        "three random generations do not reach the true front, so the seed made the difference"
    );
}

#[test]
fn seeds_outside_the_bounds_or_of_the_wrong_length_are_refused() {
    let problem = Zdt::new(ZdtKind::Zdt1, 30);
    for (seeds, what) in [
        (vec![vec![0.5; 29]], "29 values"),
        (vec![vec![1.5; 30]], "outside"),
        (vec![vec![0.5; 30]; 5], "population"),
    ] {
        let config = Nsga2Config {
            population: 4,
            generations: 1,
            seeds,
            ..Default::default()
        };
        let err = nsga2(&problem, &config, &mut |_| Control::Continue).unwrap_err();
        assert!(
            matches!(&err, OptimError::InvalidParameter { name: "seeds", .. }),
            "{what}: {err:?}"
        );
    }
}
