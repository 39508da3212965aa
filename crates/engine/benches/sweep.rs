//! `cargo bench -p wetclutch-engine`: wall time of the reference sweep (MODEL.md §8, `radial`,
//! 100…6000 rpm in 100 rpm steps, 60 points including the rubbing ones) on 1 and 2 threads,
//! and of its parts. Prints medians over repeated runs; no external harness, so it builds
//! with the project's own dependencies only.

use std::hint::black_box;
use std::time::{Duration, Instant};
use wetclutch_engine::{speed_grid, Design, Grooves, Pack};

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

fn main() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("machine: {cores} logical cores");
    let speeds = speed_grid(100.0, 6000.0, 100.0);
    for (name, grooves) in [
        ("radial", Some(Grooves::radial())),
        ("spiral70", Some(Grooves::spiral70())),
        ("smooth", None),
    ] {
        let design = Design {
            grooves,
            ..Design::default()
        };
        let pack = Pack::new(&design).expect("reference design is valid");
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            let (median, min) = time(15, || {
                pool.install(|| black_box(pack.sweep(&speeds, &()).expect("sweep")));
            });
            println!(
                "{name:9} sweep 60 points, {threads} thread(s): median {median:?}, min {min:?}"
            );
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("pool");
        pool.install(|| {
            let (scan, _) = time(15, || {
                black_box(pack.peak_low_speed());
            });
            let (calm, _) = time(15, || {
                black_box(pack.evaluate(1000.0).expect("point"));
            });
            let (rub, _) = time(15, || {
                black_box(pack.evaluate(5000.0).expect("point"));
            });
            println!(
                "{name:9} parts (1 thread): T_s scan {scan:?}, point without rubbing (1000 rpm) {calm:?}, point at 5000 rpm {rub:?}"
            );
        });
    }
}
