//! Wall time of the library's share of a tolerance study at the service's largest size
//! (MODEL.md §10: N = 4096): the scrambled Sobol' sample for a Saltelli plan over 48 inputs
//! (96 dimensions), one metric's summary with its 1000 bootstrap resamples, and the indices
//! of 6 factors with theirs. Medians of repeated runs, single-threaded.
//! Run with `cargo bench -p wetclutch-tolerance`; `RUNS=<n>` changes the number of runs.

use std::hint::black_box;
use std::time::Instant;

use wetclutch_tolerance::{summarize, unit_sample, Method, SaltelliPlan};

/// Median, min and max in milliseconds of `runs` calls of `f`, after one warm-up call.
fn time(runs: usize, mut f: impl FnMut()) -> (f64, f64, f64) {
    f();
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    (times[runs / 2], times[0], times[runs - 1])
}

fn report(case: &str, (median, min, max): (f64, f64, f64)) {
    println!("{case}: median {median:.2} ms (min {min:.2}, max {max:.2})");
}

fn main() {
    let runs: usize = std::env::var("RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or(11);
    let n = 4096;
    report(
        "sobol 4096 x 96 (scrambled)",
        time(runs, || {
            black_box(unit_sample(Method::Sobol, 96, n, 1).unwrap());
        }),
    );
    let values: Vec<f64> = (0..n).map(|i| ((i * 7919) % n) as f64).collect();
    report(
        "summarize 4096 (1000 resamples)",
        time(runs, || {
            black_box(summarize(&values, 2).unwrap());
        }),
    );
    let factors: Vec<Vec<usize>> = (0..5).map(|c| vec![c]).chain([vec![0, 1]]).collect();
    let plan = SaltelliPlan::new(Method::Sobol, 5, n, 3, factors).unwrap();
    let outputs: Vec<f64> = plan
        .rows()
        .iter()
        .map(|x| x[0] + 2.0 * x[1] * x[2] + x[3].powi(2) + 0.1 * x[4])
        .collect();
    report(
        "indices 4096 x 6 factors (1000 resamples)",
        time(runs, || {
            black_box(plan.indices(&outputs, 4).unwrap());
        }),
    );
}
