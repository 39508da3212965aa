//! Drag maps (issue 24, docs/model.md §11): the whole `map` job's computation
//! ([`wetclutch::jobs::map::run_map`]: one engine sweep per slice, the slices in parallel) of
//! the reference design (`radial`) over the default 60-speed grid (100…6000 rpm), as a
//! 5-temperature map (target ≤ 2 s) and a 7-temperature × 4-flow map (target ≤ 6 s), on the
//! machine's cores (rayon's pool: `RAYON_NUM_THREADS` to pin it).
//!
//! ```sh
//! BENCH_RUNS=5 cargo bench --bench map
//! ```
//!
//! Prints each map's median, min and max wall time over `BENCH_RUNS` runs (default 5) after
//! one warm-up run, with the core count and the load average at the start.

use std::time::Instant;

use wetclutch::jobs::map::run_map;
use wetclutch::jobs::Progress;
use wetclutch::schema::{JobRequest, MapJobRequest, Preset};

fn request(temperatures: &[f64], flows: Option<&[f64]>) -> MapJobRequest {
    MapJobRequest {
        preset: Some(Preset::Radial),
        design_id: None,
        design: Preset::Radial.design(),
        from_rpm: None,
        to_rpm: None,
        step_rpm: None,
        speeds_rpm: None,
        oil_temperatures_c: temperatures.to_vec(),
        supply_flows_l_min: flows.map(<[f64]>::to_vec),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

fn main() {
    let runs: usize = std::env::var("BENCH_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5)
        .max(1);
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "cores: {}, rayon threads: {}, load average: {}",
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        rayon::current_num_threads(),
        load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
    );
    let cases = [
        (
            "60 speeds × 5 temperatures",
            request(&[20.0, 40.0, 60.0, 80.0, 100.0], None),
            2.0,
        ),
        (
            "60 speeds × 7 temperatures × 4 flows",
            request(
                &[20.0, 35.0, 50.0, 65.0, 80.0, 95.0, 110.0],
                Some(&[0.5, 1.0, 1.5, 2.5]),
            ),
            6.0,
        ),
    ];
    for (name, req, target_s) in cases {
        let plan = req.prepare().expect("a valid map");
        let mut times = Vec::with_capacity(runs);
        for run in 0..=runs {
            let start = Instant::now();
            let map = run_map(&plan, &Progress::default()).expect("the map runs");
            let t = start.elapsed().as_secs_f64();
            assert_eq!(map.slices.len(), plan.slices.len());
            if run > 0 {
                times.push(t);
            }
        }
        let min = times.iter().copied().fold(f64::INFINITY, f64::min);
        let max = times.iter().copied().fold(0.0, f64::max);
        println!(
            "{name}: median {:.3} s (min {min:.3}, max {max:.3}, {runs} runs; target ≤ {target_s} s)",
            median(times)
        );
    }
}
