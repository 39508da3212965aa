//! Wall time of the drag FMU (MODEL.md §11) at the issue's largest map, 60 speeds × 7
//! temperatures × 4 flows: packaging the `.fmu` (`report::fmu::drag_fmu`: validation, resource
//! text, modelDescription.xml, the stored zip with the embedded binary; budget 100 ms) and one
//! `DragTable::evaluate`, the whole of an FMU step (budget 1 µs), over inputs spread across the
//! grid. Medians of repeated runs, single-threaded.
//! Run with `cargo bench --bench drag_fmu`; `RUNS=<n>` changes the number of runs.

use std::hint::black_box;
use std::time::Instant;

use wetclutch::report::fmu::{drag_fmu, FmuProvenance};
use wetclutch_fmu::{celsius_to_k, l_min_to_m3_s, rpm_to_rad_s, DragTable};

/// Median, min and max in seconds of `runs` timings of `f`, after one warm-up call.
fn time(runs: usize, mut f: impl FnMut()) -> (f64, f64, f64) {
    f();
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    (times[runs / 2], times[0], times[runs - 1])
}

fn table() -> DragTable {
    let speeds_rpm: Vec<f64> = (1..=60).map(|i| 100.0 * f64::from(i)).collect();
    let temperatures_c = vec![20.0, 30.0, 40.0, 60.0, 80.0, 100.0, 120.0];
    let flows_l_min = vec![0.5, 1.0, 2.0, 4.0];
    let n = speeds_rpm.len() * temperatures_c.len() * flows_l_min.len();
    DragTable {
        speeds_rpm,
        temperatures_c,
        flows_l_min,
        torque_nm: (0..n).map(|k| 1.0 + (k as f64 * 0.01).sin()).collect(),
        power_loss_w: (0..n).map(|k| 10.0 * k as f64).collect(),
        in_contact: (0..n).map(|k| k % 7 == 0).collect(),
    }
}

fn main() {
    let runs: usize = std::env::var("RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or(51);
    println!(
        "cores: {}",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    let t = table();
    let provenance = FmuProvenance {
        job_id: Some("bench".to_string()),
        service_version: env!("CARGO_PKG_VERSION").to_string(),
        model_version: "bench".to_string(),
        design_json: r#"{"preset": "radial"}"#.to_string(),
    };
    let (median, min, max) = time(runs, || {
        black_box(drag_fmu(black_box(&t), &provenance).unwrap());
    });
    let size = drag_fmu(&t, &provenance).unwrap().len();
    println!(
        "drag_fmu 60x7x4 ({size} bytes): median {:.2} ms (min {:.2}, max {:.2}; budget 100 ms)",
        median * 1e3,
        min * 1e3,
        max * 1e3
    );
    // 4096 inputs spread over and beyond the grid, both signs; one timing is all of them.
    let inputs: Vec<(f64, f64, f64)> = (0..4096)
        .map(|k| {
            let x = f64::from(k) / 4096.0;
            (
                rpm_to_rad_s(6500.0 * ((x * 7.3).fract() - 0.1)),
                celsius_to_k(10.0 + 120.0 * (x * 3.1).fract()),
                l_min_to_m3_s(0.3 + 4.0 * (x * 5.7).fract()),
            )
        })
        .collect();
    let (median, min, max) = time(runs, || {
        for &(w, c, q) in &inputs {
            black_box(t.evaluate(black_box(w), c, q));
        }
    });
    let per = |s: f64| s / inputs.len() as f64 * 1e9;
    println!(
        "evaluate 60x7x4: median {:.1} ns per call (min {:.1}, max {:.1}; budget 1000 ns)",
        per(median),
        per(min),
        per(max)
    );
}
