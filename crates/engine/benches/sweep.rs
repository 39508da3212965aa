//! `cargo bench -p wetclutch-engine`: wall time of the reference sweeps (docs/model.md §8, 100…6000
//! rpm in 100 rpm steps, 60 points, contact bands included) on 1 and 2 threads, with the
//! steady-whirl fast path (`auto`) and without it (`simulate`) side by side, and of the parts.
//! Prints medians over repeated runs; no external harness, so it builds with the project's own
//! dependencies only.

use std::hint::black_box;
use std::time::{Duration, Instant};
use wetclutch_engine::{speed_grid, Design, Grooves, Pack, RubPath, RubSolver};

/// Median and minimum of `runs` timings of `f`.
fn time(runs: usize, mut f: impl FnMut()) -> (Duration, Duration) {
    f(); // warm-up
    let mut samples: Vec<Duration> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed()
        })
        .collect();
    samples.sort();
    (samples[runs / 2], samples[0])
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool")
}

fn main() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("machine: {cores} logical cores");
    let speeds = speed_grid(100.0, 6000.0, 100.0);
    let runs: usize = std::env::var("BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(15);
    for (name, grooves) in [
        ("radial", Some(Grooves::radial())),
        ("spiral70", Some(Grooves::spiral70())),
        ("smooth", None),
    ] {
        for solver in [RubSolver::Auto, RubSolver::Simulate] {
            let mut design = Design {
                grooves: grooves.clone(),
                ..Design::default()
            };
            design.model.rub_solver = solver;
            let pack = Pack::new(&design).expect("reference design is valid");
            let label = format!("{name} {solver:?}").to_lowercase();
            for threads in [1, 2] {
                let pool = pool(threads);
                let (median, min) = time(runs, || {
                    pool.install(|| black_box(pack.sweep(&speeds, &()).expect("sweep")));
                });
                println!(
                    "{label:18} sweep 60 points + bands, {threads} thread(s): median {median:?}, min {min:?}"
                );
            }
            pool(1).install(|| {
                let sweep = pack.sweep(&speeds, &()).expect("sweep");
                let count = |p: RubPath| sweep.points.iter().filter(|s| s.rub_solver == p).count();
                let (grid, _) = time(runs, || {
                    for &rpm in &speeds {
                        black_box(pack.evaluate(rpm).expect("point"));
                    }
                });
                let (scan, _) = time(runs, || {
                    black_box(pack.peak_low_speed());
                });
                let (rub, _) = time(runs, || {
                    black_box(pack.evaluate(5000.0).expect("point"));
                });
                println!(
                    "{label:18} parts (1 thread): 60 grid points {grid:?} ({} none, {} steady whirl, {} simulated), T_s scan {scan:?}, point at 5000 rpm {rub:?}; bands {:?}",
                    count(RubPath::None),
                    count(RubPath::SteadyWhirl),
                    count(RubPath::Simulated),
                    sweep.summary.contact_bands
                );
            });
        }
        let pack = Pack::new(&Design {
            grooves: grooves.clone(),
            ..Design::default()
        })
        .expect("valid");
        let (calm, _) = pool(1).install(|| {
            time(runs, || {
                black_box(pack.evaluate(1000.0).expect("point"));
            })
        });
        println!("{name:18} point without rubbing (1000 rpm, 1 thread): {calm:?}");
    }
}
