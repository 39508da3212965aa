//! `cargo bench -p wetclutch-groove`: wall time of the optimisation pipeline of MODEL.md §7 on
//! the reference design, end to end: the default surrogate run (sequential, 150 samples,
//! population 100, 200 generations, verification of every front design) and a direct run
//! (population 64, 50 generations). Each configuration runs `BENCH_RUNS` times (default 1;
//! a run takes minutes on two cores) and the median is printed, with the figures of the knee.

use std::time::{Duration, Instant};
use wetclutch_groove::{optimize, Mode, OptimizationRequest, OptimizationResult, Strategy};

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
    let rpm = |v: Option<f64>| v.map_or("none".to_string(), |n| format!("{n:.0} rpm"));
    let pct = |v: Option<f64>| v.map_or("–".to_string(), |p| format!("{p:+.1} %"));
    println!(
        "  rubbing limits: sustained {} ({:?}), first contact {} ({:?})",
        rpm(result.rubbing_limits.sustained_rubbing_min_rpm),
        result.rubbing_limits.sustained_source,
        rpm(result.rubbing_limits.critical_rubbing_min_rpm),
        result.rubbing_limits.critical_source
    );
    for c in &result.comparison {
        let (m, d) = (&c.metrics, &c.optimum_change_pct);
        println!(
            "  {:9} T_s {:.3} N·m  T(5000) {:.3} N·m  P {:.0} W  n_c {:>8}  sustained {:>8}  feasible {}  optimum vs this: T_s {:+.1} %, T_high {:+.1} %, P {:+.1} %, n_c {}, sustained {}",
            c.label,
            m.peak_low_speed_torque_nm,
            m.torque_high_nm,
            m.reported().mean_power_loss_w,
            rpm(m.critical_rubbing_rpm()),
            rpm(m.sustained_rubbing_rpm),
            m.feasible,
            d.peak_low_speed_torque,
            d.torque_high,
            d.mean_power_loss,
            pct(d.critical_rubbing_speed),
            pct(d.sustained_rubbing_speed),
        );
    }
    for s in &result.stages {
        let quality = s.surrogate.as_ref().map(|q| {
            q.outputs
                .iter()
                .map(|x| {
                    format!(
                        "{} R² {:.3} RMSE {:.4}",
                        x.name, x.quality.cv_r2, x.quality.cv_rmse
                    )
                })
                .collect::<Vec<_>>()
                .join(", ")
        });
        let v = &s.verification;
        println!(
            "  stage {:9} front {:3} of {} verified ({} infeasible, {} dominated, {} invalid), screened out {:5}, surrogate {}",
            s.name,
            s.pareto.len(),
            v.candidates,
            v.infeasible,
            v.dominated,
            v.invalid,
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
