//! Robust optimisation (docs/model.md §10) end to end on small runs: zero-width tolerances give the
//! nominal run bit for bit; a candidate's `mean` and `p95` objectives and its chance-constraint
//! probability equal what the engine gives on each sample, computed here without the crate's
//! robust code; the robust optimum's p95 is no worse than the nominal optimum's on the same
//! samples; and a robust run is bit-identical on one and two threads.

mod common;

use wetclutch_engine::{Design, Pack};
use wetclutch_groove::metrics::RUBBING_PROBABILITY_CONSTRAINT;
use wetclutch_groove::{
    optimize, EvaluatedGroove, OptimizationRequest, OptimizationResult, Robustness, Statistic,
};

/// Eight sample bases around the coarse reference design: clearance ±10 %, wobble ±25 % and
/// viscosity ±8 % on a fixed pattern (a test needs spread, not a distribution).
fn samples() -> Vec<Design> {
    let base = common::quick_base();
    let pattern = [
        (0.90, 1.25, 1.00),
        (1.10, 0.75, 0.92),
        (0.95, 1.00, 1.08),
        (1.05, 1.10, 0.96),
        (0.92, 0.80, 1.04),
        (1.08, 1.20, 1.00),
        (1.00, 0.90, 0.94),
        (0.97, 1.15, 1.06),
    ];
    pattern
        .iter()
        .map(|&(h, w, mu)| {
            let mut d = base.clone();
            d.geometry.clearance_m *= h;
            d.dynamics.wobble_rad *= w;
            d.oil.viscosity_pa_s *= mu;
            d
        })
        .collect()
}

fn robust(
    mut request: OptimizationRequest,
    samples: Vec<Design>,
    statistics: [Statistic; 2],
    rubbing_probability_max: Option<f64>,
) -> OptimizationRequest {
    request.robust = Some(Robustness {
        samples,
        statistics: statistics.to_vec(),
        rubbing_probability_max,
    });
    request
}

/// Every design of every stage that the model evaluated: the samples and the verified ones.
fn verified(result: &OptimizationResult) -> Vec<&EvaluatedGroove> {
    result
        .stages
        .iter()
        .flat_map(|s| {
            s.samples
                .iter()
                .chain(s.pareto.iter().chain(&s.rejected).map(|p| &p.design))
        })
        .filter(|d| d.metrics.is_some())
        .collect()
}

/// The candidate's design on each sample base, as the engine runs it.
fn on_samples(
    request: &OptimizationRequest,
    design: &EvaluatedGroove,
    samples: &[Design],
) -> Vec<Pack> {
    samples
        .iter()
        .map(|s| {
            let mut d = s.clone();
            d.grooves = Some(design.variables.grooves(&request.initial));
            d.model.low_speed_max_rpm = request.settings.low_speed_max_rpm;
            Pack::new(&d).expect("a verified design's samples make packs")
        })
        .collect()
}

/// numpy's linear quantile, written out: h = (n − 1)·p, x[⌊h⌋] + (h − ⌊h⌋)·(x[⌊h⌋+1] − x[⌊h⌋]).
fn numpy_quantile(values: &[f64], p: f64) -> f64 {
    let mut x = values.to_vec();
    x.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let h = (x.len() - 1) as f64 * p;
    let i = h.floor() as usize;
    if i + 1 >= x.len() {
        return x[i];
    }
    x[i] + (h - i as f64) * (x[i + 1] - x[i])
}

/// Removes every `robust` key, so that a robust run's result compares with a nominal one's.
fn without_robust(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(map) => {
            map.remove("robust");
            map.values_mut().for_each(without_robust);
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(without_robust),
        _ => {}
    }
}

#[test]
fn zero_width_tolerances_give_the_nominal_run_bit_for_bit() {
    for nominal in [common::direct_joint(), common::surrogate_sequential()] {
        let expected = optimize(&nominal, &()).expect("the nominal run completes");
        // Every sample is the base design itself: a zero-width tolerance.
        let zero = vec![nominal.base.clone(); 3];
        let request = robust(
            nominal.clone(),
            zero,
            [Statistic::Mean, Statistic::P95],
            None,
        );
        let actual = optimize(&request, &()).expect("the robust run completes");
        let figures = verified(&actual);
        assert!(!figures.is_empty());
        for d in &figures {
            let m = d.metrics.as_ref().unwrap();
            let r = m
                .robust
                .as_ref()
                .expect("a robust run's designs carry figures");
            assert_eq!(r.samples, 3);
            // The statistics of a constant sample are its value, bit for bit.
            assert_eq!(
                r.objectives[0].to_bits(),
                m.peak_low_speed_torque_nm.to_bits()
            );
            assert_eq!(r.objectives[1].to_bits(), m.torque_high_nm.to_bits());
        }
        let mut a = serde_json::to_value(&actual).unwrap();
        let mut e = serde_json::to_value(&expected).unwrap();
        without_robust(&mut a);
        without_robust(&mut e);
        assert!(a == e, "{:?} mode: the robust run differs", nominal.mode);
    }
}

#[test]
fn mean_p95_and_the_chance_constraint_are_the_samples_figures() {
    let samples = samples();
    let request = robust(
        common::surrogate_sequential(),
        samples.clone(),
        [Statistic::Mean, Statistic::P95],
        Some(0.5),
    );
    let result = optimize(&request, &()).expect("the robust run completes");
    assert!(result
        .constraints
        .iter()
        .any(|c| c == RUBBING_PROBABILITY_CONSTRAINT));
    let limit = result
        .rubbing_limits
        .sustained_rubbing_min_rpm
        .expect("the base design rubs: its sustained speed is the limit");
    let grid = request.settings.report_grid();
    let designs = verified(&result);
    assert!(designs.len() >= 40, "{} evaluated designs", designs.len());
    // Some designs rub early on some samples and not on others: the share is not all-or-nothing.
    let shares: Vec<f64> = designs
        .iter()
        .filter_map(|d| {
            d.metrics
                .as_ref()?
                .robust
                .as_ref()?
                .sustained_rubbing_probability
        })
        .collect();
    assert!(shares.iter().any(|&p| p > 0.0 && p < 1.0), "{shares:?}");
    // The full sweeps below are the slow part: every fourth design is checked.
    for d in designs.into_iter().step_by(4) {
        let m = d.metrics.as_ref().unwrap();
        let r = m.robust.as_ref().unwrap();
        let packs = on_samples(&request, d, &samples);
        let ts: Vec<f64> = packs.iter().map(|p| p.peak_low_speed().0).collect();
        let high: Vec<f64> = packs
            .iter()
            .map(|p| {
                p.evaluate(request.settings.max_rpm)
                    .unwrap()
                    .torque_total_nm
            })
            .collect();
        let mean = ts.iter().sum::<f64>() / ts.len() as f64;
        assert!(
            ((r.objectives[0] - mean) / mean).abs() < 1e-12,
            "mean T_s {} vs {mean}",
            r.objectives[0]
        );
        let p95 = numpy_quantile(&high, 0.95);
        assert!(
            ((r.objectives[1] - p95) / p95).abs() < 1e-12,
            "p95 T_high {} vs {p95}",
            r.objectives[1]
        );
        // The full sweep's sustained rubbing speed of each sample (the band search over the
        // whole grid, not the top-down search the run uses).
        let below = packs
            .iter()
            .filter(|p| {
                let s = p.sweep(&grid, &()).unwrap().summary.sustained_rubbing_rpm;
                s.is_some_and(|s| s < limit)
            })
            .count();
        let k_over_n = below as f64 / samples.len() as f64;
        let c = m
            .constraints
            .iter()
            .find(|c| c.name == RUBBING_PROBABILITY_CONSTRAINT)
            .expect("the chance constraint is checked");
        assert_eq!(c.value, Some(k_over_n));
        assert_eq!(r.sustained_rubbing_probability, Some(k_over_n));
        assert_eq!(c.violation, ((k_over_n - 0.5) / 0.5).max(0.0));
        // The nominal sustained constraint is replaced, not kept beside it.
        assert!(m
            .constraints
            .iter()
            .all(|c| c.name != "sustained_rubbing_min_rpm"));
    }
}

#[test]
fn the_robust_optimum_has_a_p95_no_worse_than_the_nominal_optimum() {
    let samples = samples();
    let nominal_request = common::surrogate_sequential();
    let robust_request = robust(
        nominal_request.clone(),
        samples.clone(),
        [Statistic::P95, Statistic::P95],
        None,
    );
    let nominal = optimize(&nominal_request, &()).expect("the nominal run completes");
    let robust = optimize(&robust_request, &()).expect("the robust run completes");
    // The best p95 of T_s on each run's served front, each design's p95 computed here on the
    // same samples.
    let best_p95 = |result: &OptimizationResult| {
        result
            .stages
            .last()
            .unwrap()
            .pareto
            .iter()
            .map(|p| {
                let ts: Vec<f64> = on_samples(&nominal_request, &p.design, &samples)
                    .iter()
                    .map(|pack| pack.peak_low_speed().0)
                    .collect();
                numpy_quantile(&ts, 0.95)
            })
            .fold(f64::INFINITY, f64::min)
    };
    let (n, r) = (best_p95(&nominal), best_p95(&robust));
    println!("best p95 T_s: nominal optimum {n} N·m, robust optimum {r} N·m");
    assert!(n.is_finite() && r.is_finite());
    assert!(r <= n, "robust {r} > nominal {n}");
}

#[test]
fn a_robust_run_is_bit_identical_on_one_and_two_threads() {
    // Each candidate on four sample bases, with a statistic per objective and the chance
    // constraint: every robust reduction (mean, quantile, rubbing share) runs on each thread
    // count, in both modes.
    let samples: Vec<Design> = samples().into_iter().take(4).collect();
    for nominal in [common::surrogate_sequential(), common::direct_joint()] {
        let request = robust(
            nominal,
            samples.clone(),
            [Statistic::Mean, Statistic::P95],
            Some(0.5),
        );
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a thread pool")
                .install(|| optimize(&request, &()).expect("the robust run completes"))
        };
        let (one, two) = (run(1), run(2));
        assert!(
            verified(&one).iter().all(|d| d
                .metrics
                .as_ref()
                .and_then(|m| m.robust.as_ref())
                .is_some_and(|r| r.samples == 4)),
            "{:?} mode: every evaluated design carries robust figures",
            request.mode
        );
        assert_eq!(
            serde_json::to_string(&one).unwrap(),
            serde_json::to_string(&two).unwrap(),
            "{:?} mode",
            request.mode
        );
    }
}
