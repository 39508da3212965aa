//! The stages of docs/model.md §7 chained on test problems: Latin hypercube → true evaluations →
//! sensitivity → surrogate → NSGA-II and island GA on the surrogate → verification on the
//! true model; plus the island GA on functions with known minima; and the same stages with
//! three objectives (issue 9).

use wetclutch_optim::testproblems::{Dtlz2, Rosenbrock, Sphere, Zdt, ZdtKind};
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

/// f = ((x − 0)², (x − 1)², (x − 2)²) on [−4, 4]: three objectives whose weighted sum has a
/// closed-form minimum.
struct ThreeParabolas {
    vars: [Variable; 1],
}

impl Problem for ThreeParabolas {
    fn variables(&self) -> &[Variable] {
        &self.vars
    }
    fn n_objectives(&self) -> usize {
        3
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        Ok(Evaluation::unconstrained(
            (0..3).map(|c| (x[0] - c as f64).powi(2)).collect(),
        ))
    }
}

#[test]
fn island_ga_minimises_a_weighted_sum_of_three_objectives() {
    let problem = ThreeParabolas {
        vars: [Variable::continuous(-4.0, 4.0)],
    };
    // 0.5 x² + 0.25 (x − 1)² + 0.25 (x − 2)² has its minimum where x + 0.5 (x − 1) +
    // 0.5 (x − 2) = 0, i.e. x = 0.75, with value 0.28125 + 0.015625 + 0.390625 = 0.6875.
    let s = Scalarisation {
        weights: vec![0.5, 0.25, 0.25],
        ideal: vec![0.0; 3],
        nadir: vec![1.0; 3],
    };
    let config = IslandConfig {
        islands: 3,
        island_population: 10,
        generations: 60,
        ..Default::default()
    };
    let r = island_ga(&problem, &s, &config, &mut |_| Control::Continue).expect("valid run");
    assert!((r.best.x[0] - 0.75).abs() < 1e-3, "{:?}", r.best);
    assert!((r.best.fitness - 0.6875).abs() < 1e-5, "{:?}", r.best);
    assert_eq!(r.best.objectives.len(), 3);
    // A scalarisation of two weights does not fit three objectives.
    let short = Scalarisation {
        weights: vec![0.5, 0.5],
        ideal: vec![0.0; 2],
        nadir: vec![1.0; 2],
    };
    assert!(island_ga(&problem, &short, &config, &mut |_| Control::Continue).is_err());
    // Normalisation from a sample of three objectives; the constant third gets a unit range.
    let from = Scalarisation::from_samples(
        vec![1.0, 1.0, 1.0],
        &[vec![0.0, 5.0, 2.0], vec![2.0, 1.0, 2.0]],
    )
    .expect("valid sample");
    assert_eq!(from.ideal, vec![0.0, 1.0, 2.0]);
    assert_eq!(from.nadir, vec![2.0, 5.0, 3.0]);
}

#[test]
fn sensitivity_of_three_linear_objectives_is_analytic() {
    // y_m = Σ_k a_mk x_k exactly, so the SRCs are a_mk s_k / s_ym (s: sample standard
    // deviations) and the linear R² is 1 for every objective.
    let lhs = optimal_latin_hypercube(&LhsConfig::new(50, 3, 2)).expect("valid sizes");
    let x = lhs.points;
    let a = [[1.0, -2.0, 0.0], [0.0, 0.5, 3.0], [-1.0, -1.0, -1.0]];
    let y: Vec<Vec<f64>> = x
        .iter()
        .map(|p| {
            a.iter()
                .map(|row| row.iter().zip(p).map(|(c, v)| c * v).sum())
                .collect()
        })
        .collect();
    let sd = |v: &[f64]| {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    };
    let s = sensitivity(&x, &y).expect("well-posed");
    assert_eq!(
        (s.src.len(), s.spearman.len(), s.linear_r2.len()),
        (3, 3, 3)
    );
    for (m, row) in a.iter().enumerate() {
        let ym: Vec<f64> = y.iter().map(|r| r[m]).collect();
        for (k, c) in row.iter().enumerate() {
            let xk: Vec<f64> = x.iter().map(|p| p[k]).collect();
            let expected = c * sd(&xk) / sd(&ym);
            assert!((s.src[m][k] - expected).abs() < 1e-10, "{m}, {k}");
        }
        assert!((s.linear_r2[m] - 1.0).abs() < 1e-12);
    }
    // The third objective decreases in every variable: Spearman's ρ is negative for each.
    assert!(s.spearman[2].iter().all(|r| *r < 0.0));
}

/// Three-objective surrogate pipeline on DTLZ2 with 4 variables (two angles, two distance
/// variables): Latin hypercube → surrogate of each objective → NSGA-II on the surrogate with
/// a closed-form constraint → verification on the true model.
#[test]
fn surrogate_pipeline_with_three_objectives_and_a_constraint() {
    let dtlz2 = Dtlz2::new(3, 4);
    let lhs = optimal_latin_hypercube(&LhsConfig::new(150, 4, 3)).expect("valid sizes");
    let samples =
        evaluate_batch(&dtlz2, &lhs.scale(dtlz2.variables()).expect("4 dims")).expect("DTLZ2");
    let x: Vec<Vec<f64>> = samples.iter().map(|s| s.x.clone()).collect();
    let y: Vec<Vec<f64>> = samples.iter().map(|s| s.objectives.clone()).collect();
    let surrogate =
        Surrogate::fit(dtlz2.variables(), &x, &y, &SurrogateConfig::default()).expect("fit");
    assert_eq!(surrogate.quality.len(), 3);
    eprintln!("DTLZ2 surrogate quality: {:?}", surrogate.quality);
    assert!(surrogate.quality.iter().all(|q| q.cv_r2 > 0.95));
    // Keep the first angle at most 0.5, i.e. f3 = (1 + g) sin(x1 π/2) ≤ (1 + g) sin(π/4).
    let model = surrogate
        .problem()
        .with_constraints(1, |x| vec![(x[0] - 0.5).max(0.0)]);
    let config = Nsga2Config {
        population: 60,
        generations: 60,
        seed: 3,
        hypervolume_reference: Some(vec![2.0; 3]),
        ..Default::default()
    };
    let result = nsga2(&model, &config, &mut |_| Control::Continue).expect("valid run");
    assert!(result.population.iter().all(|i| i.is_feasible()));
    let designs: Vec<Vec<f64>> = result.pareto_front().iter().map(|i| i.x.clone()).collect();
    assert!(designs.iter().all(|d| d[0] <= 0.5));
    let verified = evaluate_batch(&dtlz2, &designs).expect("DTLZ2");
    // On the true model the norm of f is 1 + g, g = Σ (x_i − ½)² over the two distance
    // variables; a uniformly random design has E[g] = 2/12 ≈ 0.17. The median verified design
    // must come ten times closer to the unit sphere: the search on the surrogate found the
    // true Pareto set.
    let mut excess: Vec<f64> = verified
        .iter()
        .map(|d| d.objectives.iter().map(|f| f * f).sum::<f64>().sqrt() - 1.0)
        .collect();
    excess.sort_by(f64::total_cmp);
    eprintln!("norm excess over 1 on the true model: {excess:?}");
    assert!(excess[excess.len() / 2] < 0.02, "{excess:?}");
}
