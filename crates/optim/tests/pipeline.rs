//! The stages of MODEL.md §7 chained on test problems: Latin hypercube → true evaluations →
//! sensitivity → surrogate → NSGA-II and island GA on the surrogate → verification on the
//! true model; plus the island GA on functions with known minima.

use wetclutch_optim::testproblems::{Rosenbrock, Sphere, Zdt, ZdtKind};
use wetclutch_optim::{
    evaluate_batch, igd, island_ga, nsga2, optimal_latin_hypercube, sensitivity, Control,
    Evaluation, EvaluationError, IslandConfig, IslandResult, LhsConfig, Nsga2Config, OptimError,
    Problem, Scalarisation, Surrogate, SurrogateConfig, Variable,
};

#[test]
fn island_ga_finds_the_minimum_of_rosenbrock_and_a_shifted_sphere() {
    let unit = Scalarisation {
        weights: vec![1.0],
        ideal: vec![0.0],
        nadir: vec![1.0],
    };
    let config = IslandConfig {
        generations: 150,
        seed: 4,
        ..Default::default()
    };
    let r = island_ga(&Rosenbrock::default(), &unit, &config, &mut |_| {
        Control::Continue
    })
    .expect("valid run");
    // Rosenbrock's minimum is 0 at (1, 1).
    assert!(r.best.fitness < 1e-3, "{:?}", r.best);
    assert!(
        (r.best.x[0] - 1.0).abs() < 0.05 && (r.best.x[1] - 1.0).abs() < 0.1,
        "{:?}",
        r.best
    );
    assert_eq!(r.island_best.len(), 4);
    assert!(r.history.iter().any(|h| h.migrated));
    assert!(r
        .history
        .windows(2)
        .all(|w| w[1].best_fitness <= w[0].best_fitness));

    let sphere = Sphere::new(5, 1.5);
    let r = island_ga(&sphere, &unit, &config, &mut |_| Control::Continue).expect("valid run");
    // Minimum 0 at x_i = 1.5.
    assert!(
        r.best.x.iter().all(|x| (x - 1.5).abs() < 0.05),
        "{:?}",
        r.best
    );
}

/// f1 = x², f2 = (x − 2)² on [−4, 4]: with ideal (0, 0), nadir (4, 4) and equal weights the
/// scalarisation (x² + (x − 2)²)/8 is minimal at x = 1.
struct Schaffer {
    vars: [Variable; 1],
}

impl Problem for Schaffer {
    fn variables(&self) -> &[Variable] {
        &self.vars
    }
    fn n_objectives(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        Ok(Evaluation::unconstrained(vec![
            x[0] * x[0],
            (x[0] - 2.0).powi(2),
        ]))
    }
}

#[test]
fn island_ga_minimises_a_weighted_sum_of_normalised_objectives() {
    let problem = Schaffer {
        vars: [Variable::continuous(-4.0, 4.0)],
    };
    let s = Scalarisation {
        weights: vec![0.5, 0.5],
        ideal: vec![0.0, 0.0],
        nadir: vec![4.0, 4.0],
    };
    let config = IslandConfig {
        islands: 3,
        island_population: 10,
        generations: 60,
        ..Default::default()
    };
    let r = island_ga(&problem, &s, &config, &mut |_| Control::Continue).expect("valid run");
    assert!((r.best.x[0] - 1.0).abs() < 1e-3, "{:?}", r.best);
    assert!((r.best.fitness - 0.25).abs() < 1e-5);

    let bad = Scalarisation {
        nadir: vec![0.0, 4.0],
        ..s.clone()
    };
    assert!(island_ga(&problem, &bad, &config, &mut |_| Control::Continue).is_err());
    let bad = IslandConfig {
        island_population: 3,
        ..config.clone()
    };
    assert!(island_ga(&problem, &s, &bad, &mut |_| Control::Continue).is_err());
    let bad = IslandConfig {
        migration_rate: f64::NAN,
        ..config.clone()
    };
    assert!(island_ga(&problem, &s, &bad, &mut |_| Control::Continue).is_err());
    let stop = island_ga(&problem, &s, &config, &mut |r| {
        if r.generation == 2 {
            Control::Cancel
        } else {
            Control::Continue
        }
    });
    assert_eq!(stop, Err(OptimError::Cancelled { generation: 2 }));
    let from = Scalarisation::from_samples(vec![1.0, 1.0], &[vec![0.0, 5.0], vec![2.0, 1.0]])
        .expect("valid sample");
    assert_eq!((from.ideal, from.nadir), (vec![0.0, 1.0], vec![2.0, 5.0]));
}

/// The whole pipeline on ZDT1 with 3 variables, whose front f2 = 1 − √f1 is known.
fn pipeline(seed: u64) -> (Vec<Vec<f64>>, IslandResult) {
    let zdt = Zdt::new(ZdtKind::Zdt1, 3);
    let lhs = optimal_latin_hypercube(&LhsConfig::new(120, 3, seed)).expect("valid sizes");
    let samples = evaluate_batch(&zdt, &lhs.scale(zdt.variables()).expect("3 dims")).expect("ZDT1");
    let x: Vec<Vec<f64>> = samples.iter().map(|s| s.x.clone()).collect();
    let y: Vec<Vec<f64>> = samples.iter().map(|s| s.objectives.clone()).collect();

    let sens = sensitivity(&x, &y).expect("well-posed");
    // f1 = x1 exactly: SRC 1 on x1, Spearman 1; f2 decreases with x1 and increases with x2, x3.
    assert!((sens.src[0][0] - 1.0).abs() < 1e-9 && (sens.spearman[0][0] - 1.0).abs() < 1e-12);
    assert!(sens.src[1][0] < 0.0 && sens.src[1][1] > 0.0 && sens.src[1][2] > 0.0);

    let cfg = SurrogateConfig {
        seed,
        ..Default::default()
    };
    let surrogate = Surrogate::fit(zdt.variables(), &x, &y, &cfg).expect("well-posed fit");
    assert!(
        surrogate.quality.iter().all(|q| q.cv_r2 > 0.95),
        "{:?}",
        surrogate.quality
    );

    let model = surrogate.problem();
    let config = Nsga2Config {
        population: 40,
        generations: 60,
        seed,
        ..Default::default()
    };
    let result = nsga2(&model, &config, &mut |_| Control::Continue).expect("valid run");
    let designs: Vec<Vec<f64>> = result.pareto_front().iter().map(|i| i.x.clone()).collect();
    let verified: Vec<Vec<f64>> = evaluate_batch(&zdt, &designs)
        .expect("ZDT1")
        .into_iter()
        .map(|d| d.objectives)
        .collect();

    let s = Scalarisation::from_samples(vec![0.5, 0.5], &y).expect("valid sample");
    let island = IslandConfig {
        generations: 30,
        island_population: 10,
        seed,
        ..Default::default()
    };
    let best = island_ga(&model, &s, &island, &mut |_| Control::Continue).expect("valid run");
    (verified, best)
}

#[test]
fn surrogate_pipeline_recovers_the_zdt1_front_and_is_thread_independent() {
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("thread pool")
    };
    let (front, best) = pool(2).install(|| pipeline(5));
    let d = igd(&front, &Zdt::new(ZdtKind::Zdt1, 3).pareto_front(1000)).expect("non-empty");
    eprintln!("surrogate-pipeline ZDT1 IGD (true values) = {d:.4}");
    assert!(d < 0.05, "IGD {d}");
    assert_eq!(pool(1).install(|| pipeline(5)), (front, best));
}

/// One binary variable: two distinct designs only, fewer than islands or population.
struct Coin {
    vars: [Variable; 1],
}

impl Problem for Coin {
    fn variables(&self) -> &[Variable] {
        &self.vars
    }
    fn n_objectives(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        Ok(Evaluation::unconstrained(vec![x[0], 1.0 - x[0]]))
    }
}

#[test]
fn tiny_design_spaces_do_not_hang_or_panic() {
    let coin = Coin {
        vars: [Variable::integer(0.0, 1.0)],
    };
    let r = nsga2(
        &coin,
        &Nsga2Config {
            generations: 5,
            ..Default::default()
        },
        &mut |_| Control::Continue,
    )
    .expect("valid run");
    assert_eq!(r.population.len(), 2);
    assert_eq!(r.pareto_front().len(), 2);
    let s = Scalarisation {
        weights: vec![1.0, 0.0],
        ideal: vec![0.0, 0.0],
        nadir: vec![1.0, 1.0],
    };
    let r = island_ga(
        &coin,
        &s,
        &IslandConfig {
            generations: 5,
            ..Default::default()
        },
        &mut |_| Control::Continue,
    )
    .expect("valid run");
    assert_eq!(r.best.x, vec![0.0]);
}
