//! Wall time of NSGA-II on ZDT1 (30 variables, population 100, 250 generations: issue 9's
//! target is ≤ 35 ms per run in release), as the median of repeated runs over several seeds.
//! Run with `cargo bench -p wetclutch-optim`; `RUNS=<n>` changes the number of runs.

use std::time::Instant;

use wetclutch_optim::testproblems::{Zdt, ZdtKind};
use wetclutch_optim::{nsga2, Control, Nsga2Config, Problem};

/// Median and spread (min, max) of the wall time in milliseconds of `runs` NSGA-II runs, seeds
/// cycling over 1..=5, after one warm-up run.
fn time_runs(problem: &dyn Problem, config: &Nsga2Config, runs: usize) -> (f64, f64, f64) {
    let run = |seed: u64| {
        let config = Nsga2Config {
            seed,
            ..config.clone()
        };
        let start = Instant::now();
        let result = nsga2(problem, &config, &mut |_| Control::Continue).expect("valid run");
        let elapsed = start.elapsed().as_secs_f64() * 1e3;
        std::hint::black_box(result);
        elapsed
    };
    run(0);
    let mut times: Vec<f64> = (0..runs).map(|i| run(1 + (i % 5) as u64)).collect();
    times.sort_by(f64::total_cmp);
    (times[runs / 2], times[0], times[runs - 1])
}

fn main() {
    let runs: usize = std::env::var("RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or(21);
    println!(
        "rayon threads: {}, {runs} runs per case",
        rayon::current_num_threads()
    );
    let zdt1 = Zdt::new(ZdtKind::Zdt1, 30);
    let config = Nsga2Config {
        population: 100,
        generations: 250,
        ..Default::default()
    };
    let (median, min, max) = time_runs(&zdt1, &config, runs);
    println!("nsga2 ZDT1 30 vars 100 x 250: median {median:.2} ms (min {min:.2}, max {max:.2})");
}
