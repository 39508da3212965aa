//! `cargo bench -p wetclutch-calibrate`: wall time of the calibration issue 15 sets a target
//! for (two experiments, `radial` and `spiral70`, 60 speeds from 100 to 6000 rpm each, fitted
//! for pump coefficient and wobble from the engine defaults, 2 % noise), on the engine's
//! default numerics (201 radial nodes, 36 strips, 40 revolutions), on 2 threads. Prints the
//! median and minimum of `BENCH_RUNS` runs (default 3), the engine evaluations and how many
//! of them rub, and the single-thread cost of a calm and of a rubbing point, from which the
//! time on a faster engine can be read off. No external harness.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::{Duration, Instant};

use wetclutch_calibrate::{
    calibrate, CalibrationOptions, CalibrationRequest, Experiment, ParameterSpec,
};
use wetclutch_engine::{Design, Grooves, Pack};
use wetclutch_optim::Rng;

/// Median and minimum of `runs` timings of `f` (after one warm-up run).
fn time<T>(runs: usize, mut f: impl FnMut() -> T) -> (Duration, Duration, T) {
    let mut last = f();
    let mut samples: Vec<Duration> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            last = f();
            start.elapsed()
        })
        .collect();
    samples.sort();
    (samples[runs / 2], samples[0], last)
}

fn request() -> CalibrationRequest {
    let mut rng = Rng::new(1);
    let experiments = [Grooves::radial(), Grooves::spiral70()]
        .into_iter()
        .map(|g| {
            let design = Design {
                grooves: Some(g),
                ..Design::default()
            };
            let measurements = common::measure(
                &common::truth(&design),
                &common::speeds(),
                common::NOISE,
                &mut rng,
            );
            Experiment {
                design,
                measurements,
            }
        })
        .collect();
    CalibrationRequest {
        experiments,
        parameters: vec![
            ParameterSpec::new("pump_coefficient"),
            ParameterSpec::new("wobble_mrad"),
        ],
        options: CalibrationOptions::default(),
    }
}

fn main() {
    let runs: usize = std::env::var("BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("machine: {cores} logical cores");
    let request = request();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    let (median, min, result) = time(runs, || {
        pool.install(|| black_box(calibrate(&request, &()).expect("calibrates")))
    });
    println!(
        "calibration, 2 experiments x 60 points, 2 parameters, 2 threads: median {median:?}, \
         min {min:?} ({runs} runs)"
    );
    println!(
        "  {} engine evaluations ({} rubbing), {} Levenberg-Marquardt iterations, converged: {}",
        result.engine_evaluations,
        result.engine_rubbing_evaluations,
        result.iterations,
        result.convergence.converged
    );
    for p in &result.parameters {
        println!(
            "  {} = {:.5} ± {:.5}",
            p.name,
            p.value,
            p.standard_error.unwrap_or(f64::NAN)
        );
    }

    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let radial = Pack::new(&common::truth(&request.experiments[0].design)).expect("valid");
    single.install(|| {
        let (calm, _, _) = time(15, || black_box(radial.evaluate(2000.0).expect("point")));
        let (rubbing, _, point) = time(15, || black_box(radial.evaluate(5000.0).expect("point")));
        assert!(point.contact);
        println!(
            "one thread, radial: a calm point (2000 rpm) {calm:?}, a rubbing point (5000 rpm) \
             {rubbing:?}"
        );
    });
}
