//! `cargo bench -p wetclutch-design`: wall time of the optimisation pipeline of MODEL.md §7 on
//! the reference design, end to end: the default surrogate run (sequential, 150 samples,
//! population 100, 200 generations, verification of every front design) and a direct run
//! (population 64, 50 generations). Each configuration runs `BENCH_RUNS` times (default 1;
//! a run takes minutes on two cores) and the median is printed, with the figures of the knee.

use std::time::{Duration, Instant};
use wetclutch_design::{optimize, Mode, OptimizationRequest, OptimizationResult, Strategy};

fn median(mut d: Vec<Duration>) -> Duration {
    d.sort();
    d[d.len() / 2]
}

fn report(name: &str, request: &OptimizationRequest, runs: usize) {
    let mut times = Vec::new();
    let mut last: Option<OptimizationResult> = None;
    for _ in 0..runs {
        let start = Instant::now();
        let result = optimize(request, &()).expect("the default request is valid");
        times.push(start.elapsed());
        last = Some(result);
    }
    let result = last.expect("at least one run");
    println!(
        "{name}: median {:?} over {runs} run(s), {} true-model evaluations",
        median(times),
        result.true_evaluations
    );
    for c in &result.comparison {
        println!(
            "  {:9} T_s {:.3} N·m  T(5000) {:.3} N·m  n_c {:>8}  feasible {}  optimum vs this: T_s {:+.1} %, T_high {:+.1} %",
            c.label,
            c.metrics.peak_low_speed_torque_nm,
            c.metrics.torque_high_nm,
            c.metrics.critical_rubbing_rpm.map_or("none".to_string(), |n| format!("{n:.0} rpm")),
            c.metrics.feasible,
            c.optimum_change_pct.peak_low_speed_torque,
            c.optimum_change_pct.torque_high,
        );
    }
    for s in &result.stages {
        let quality = s.surrogate.as_ref().map(|q| {
            q.quality
                .iter()
                .map(|x| format!("R² {:.3} RMSE {:.4}", x.cv_r2, x.cv_rmse))
                .collect::<Vec<_>>()
                .join(", ")
        });
        println!(
            "  stage {:9} front {:3} designs, screened out {:5}, surrogate {}",
            s.name,
            s.pareto.len(),
            s.screened_out,
            quality.unwrap_or_else(|| "none".into())
        );
    }
    println!("  knee variables {:?}", result.knee.design.variables.0);
}

fn main() {
    let runs = std::env::var("BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("machine: {cores} logical cores");
    report(
        "surrogate (sequential, defaults)",
        &OptimizationRequest::default(),
        runs,
    );
    let direct = OptimizationRequest {
        strategy: Strategy::Joint,
        mode: Mode::Direct,
        population: 64,
        generations: 50,
        ..OptimizationRequest::default()
    };
    report(
        "direct (joint, population 64, 50 generations)",
        &direct,
        runs,
    );
}
