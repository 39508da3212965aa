//! Wall time of NSGA-II on ZDT1 (30 variables, population 100, 250 generations: issue 9's
//! target is ≤ 35 ms per run in release) and on DTLZ2 (3 objectives, 12 variables, with the
//! per-generation 3-D hypervolume), as the median of repeated runs over several seeds, and of
//! the sort and crowding distance of one survival step (200 points).
//! Run with `cargo bench -p wetclutch-optim`; `RUNS=<n>` changes the number of runs, and
//! `cargo bench -p wetclutch-optim -- zdt1` (or `dtlz2`, `survival`) runs one case.

use std::time::Instant;

use wetclutch_optim::operators::{crowding_distance, non_dominated_fronts};
use wetclutch_optim::testproblems::{Dtlz2, Zdt, ZdtKind};
use wetclutch_optim::{nsga2, Control, Nsga2Config, Problem, Rng};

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
    // Case filters as with other bench harnesses (`cargo bench -p wetclutch-optim -- zdt1`);
    // cargo's own `--bench` flag is not one.
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let selected = |case: &str| filters.is_empty() || filters.iter().any(|f| case.contains(f));
    println!(
        "rayon threads: {}, {runs} runs per case",
        rayon::current_num_threads()
    );
    let config = Nsga2Config {
        population: 100,
        generations: 250,
        ..Default::default()
    };
    if selected("zdt1") {
        let (median, min, max) = time_runs(&Zdt::new(ZdtKind::Zdt1, 30), &config, runs);
        println!(
            "zdt1: nsga2 ZDT1 30 vars 100 x 250: median {median:.2} ms \
             (min {min:.2}, max {max:.2})"
        );
    }
    if selected("dtlz2") {
        let config = Nsga2Config {
            hypervolume_reference: Some(vec![1.5; 3]),
            ..config
        };
        let (median, min, max) = time_runs(&Dtlz2::new(3, 12), &config, runs);
        println!(
            "dtlz2: nsga2 DTLZ2 3 obj 12 vars 100 x 250 with hypervolume: median {median:.2} ms \
             (min {min:.2}, max {max:.2})"
        );
    }
    if selected("survival") {
        for m in [2, 3] {
            let (sort, crowding) = time_survival_parts(m, 2000);
            println!(
                "survival: 200 random points, {m} objectives: non-dominated sort {sort:.2} µs, \
                 crowding distance of all {crowding:.2} µs (medians)"
            );
        }
    }
}

/// Median microseconds of sorting 200 uniformly random points into fronts and of the
/// crowding distance over all of them, each repeated `repeats` times on fresh points.
fn time_survival_parts(m: usize, repeats: usize) -> (f64, f64) {
    let mut rng = Rng::new(1);
    let mut sort = Vec::with_capacity(repeats);
    let mut crowding = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        let points: Vec<Vec<f64>> = (0..200)
            .map(|_| (0..m).map(|_| rng.next_f64()).collect())
            .collect();
        let refs: Vec<&[f64]> = points.iter().map(|p| p.as_slice()).collect();
        let start = Instant::now();
        std::hint::black_box(non_dominated_fronts(&refs, 100));
        sort.push(start.elapsed().as_secs_f64() * 1e6);
        let start = Instant::now();
        std::hint::black_box(crowding_distance(&refs));
        crowding.push(start.elapsed().as_secs_f64() * 1e6);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (median(&mut sort), median(&mut crowding))
}
