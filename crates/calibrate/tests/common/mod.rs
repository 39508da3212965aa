//! Synthetic rig data for the calibration tests: curves made by the engine itself (not by the
//! fitter) at known coefficients, with seeded Gaussian noise.

#![allow(dead_code)] // each test binary uses its own part of the helpers

use wetclutch_calibrate::{
    CalibrationOptions, CalibrationRequest, Experiment, Measurement, ParameterSpec,
};
use wetclutch_engine::{Design, Grooves, Pack};
use wetclutch_optim::Rng;

/// The coefficients the synthetic rig really has.
pub const TRUE_PUMP: f64 = 0.09;
pub const TRUE_WOBBLE_MRAD: f64 = 6.0;
/// Relative standard deviation of the synthetic torque noise.
pub const NOISE: f64 = 0.02;

/// The reference design (docs/model.md §8) with `grooves`, on a coarser grid that keeps the tests
/// fast (101 radial nodes, 18 strips, 20 revolutions; `recovery.rs` checks it against the
/// default numerics); the same model generates and fits the data. Its coefficients are the
/// engine defaults (pump 0.06, wobble 8 mrad): the fit's start.
pub fn plate(grooves: Grooves) -> Design {
    let mut design = Design {
        grooves: Some(grooves),
        ..Design::default()
    };
    design.model.radial_nodes = 101;
    design.model.strips = 18;
    design.model.revolutions = 20;
    design
}

/// `design` with the true coefficients.
pub fn truth(design: &Design) -> Design {
    let mut d = design.clone();
    d.model.pump_coefficient = TRUE_PUMP;
    d.dynamics.wobble_rad = TRUE_WOBBLE_MRAD * 1e-3;
    d
}

/// 60 speeds, 100 to 6000 rpm.
pub fn speeds() -> Vec<f64> {
    (1..=60).map(|k| 100.0 * f64::from(k)).collect()
}

/// A standard normal deviate by Box–Muller from two uniforms of `rng`.
pub fn gaussian(rng: &mut Rng) -> f64 {
    let u1 = 1.0 - rng.next_f64(); // in (0, 1]: ln is finite
    let u2 = rng.next_f64();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The engine's torque of `design` at `speeds`, times (1 + noise·z) with z from `rng`.
pub fn measure(design: &Design, speeds: &[f64], noise: f64, rng: &mut Rng) -> Vec<Measurement> {
    let pack = Pack::new(design).expect("valid test design");
    speeds
        .iter()
        .map(|&n| {
            let t = pack.evaluate(n).expect("engine evaluates").torque_total_nm;
            Measurement::new(n, t * (1.0 + noise * gaussian(rng)))
        })
        .collect()
}

/// Two plates (radial, spiral70) measured on the true rig at 60 speeds with 2 % noise from
/// `seed`, to be fitted for pump and wobble from the engine defaults.
pub fn two_plate_request(seed: u64) -> CalibrationRequest {
    two_plate_request_at(seed, &speeds())
}

/// [`two_plate_request`] at the given speeds.
pub fn two_plate_request_at(seed: u64, speeds: &[f64]) -> CalibrationRequest {
    let mut rng = Rng::new(seed);
    let experiments = [Grooves::radial(), Grooves::spiral70()]
        .into_iter()
        .map(|g| {
            let design = plate(g);
            let measurements = measure(&truth(&design), speeds, NOISE, &mut rng);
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

/// Sample mean and sample standard deviation (n − 1).
pub fn mean_and_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}
