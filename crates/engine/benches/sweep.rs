//! `cargo bench -p wetclutch-engine`: wall time of the reference sweeps (docs/model.md §8, 100…6000
//! rpm in 100 rpm steps, 60 points, contact bands included) of the three presets and of the
//! `radial` preset with an axial force of 5 N at the plate speed, on 1 and 2 threads, with the
//! fast paths of §5.3 steps 3a and 3b (`auto`) and without them (`simulate`) side by side, and
//! of the parts: the grid points by path, the simulations left in the band search, a rubbing
//! point at 5000 rpm and a point in the rupture-fold band.
//! Prints medians over repeated runs; no external harness, so it builds with the project's own
//! dependencies only.

use std::hint::black_box;
use std::time::{Duration, Instant};
use wetclutch_engine::{speed_grid, Design, Grooves, Pack, RubSolver};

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
    // (name, grooves, axial force in N, a speed in the rupture-fold band)
    for (name, grooves, axial_force_n, fold_rpm) in [
        ("radial", Some(Grooves::radial()), 0.0, 620.0),
        ("spiral70", Some(Grooves::spiral70()), 0.0, 550.0),
        ("smooth", None, 0.0, 1500.0),
        ("radial F_a 5 N", Some(Grooves::radial()), 5.0, 620.0),
    ] {
        for solver in [RubSolver::Auto, RubSolver::Simulate] {
            let mut design = Design {
                grooves: grooves.clone(),
                ..Design::default()
            };
            design.dynamics.axial_force_n = axial_force_n;
            design.model.rub_solver = solver;
            let pack = Pack::new(&design).expect("reference design is valid");
            let label = format!("{name} {solver:?}").to_lowercase();
            for threads in [1, 2] {
                let pool = pool(threads);
                let (median, min) = time(runs, || {
                    pool.install(|| black_box(pack.sweep(&speeds, &()).expect("sweep")));
                });
                println!(
                    "{label:24} sweep 60 points + bands, {threads} thread(s): median {median:?}, min {min:?}"
                );
            }
            pool(1).install(|| {
                let sweep = pack.sweep(&speeds, &()).expect("sweep");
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
                let (fold, _) = time(runs, || {
                    black_box(pack.evaluate(fold_rpm).expect("point"));
                });
                let paths = sweep.summary.rub_paths;
                println!(
                    "{label:24} parts (1 thread): 60 grid points {grid:?} ({} none, {} steady whirl, {} periodic orbit, {} simulated), T_s scan {scan:?}, point at 5000 rpm {rub:?} ({}), fold-band point at {fold_rpm} rpm {fold:?} ({}); band search: {} simulations; bands {:?}",
                    paths.none,
                    paths.steady_whirl,
                    paths.periodic_orbit,
                    paths.simulated,
                    pack.evaluate(5000.0).expect("point").rub_solver.as_str(),
                    pack.evaluate(fold_rpm).expect("point").rub_solver.as_str(),
                    sweep.summary.band_search_simulations,
                    sweep.summary.contact_bands
                );
            });
        }
        let mut calm_design = Design {
            grooves: grooves.clone(),
            ..Design::default()
        };
        calm_design.dynamics.axial_force_n = axial_force_n;
        let pack = Pack::new(&calm_design).expect("valid");
        let (calm, _) = pool(1).install(|| {
            time(runs, || {
                black_box(pack.evaluate(1000.0).expect("point"));
            })
        });
        println!("{name:24} point without rubbing (1000 rpm, 1 thread): {calm:?}");
    }
}
