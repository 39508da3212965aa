//! A calibration whose measurements are in the wrong unit (N·mm for N·m) cannot be fitted by
//! any admitted coefficient; it must say so (issue 22) instead of reporting a converged fit.

mod common;

use common::*;
use wetclutch_calibrate::{
    calibrate, CalibrationOptions, ParameterSpec, WarningKind, POOR_FIT_RELATIVE_RESIDUAL,
};

/// The two plates at eight speeds below rubbing, fitted for the pump coefficient alone on a
/// small budget (the warning is about the residual, not about how well the search went).
fn request(torque_scale: f64) -> wetclutch_calibrate::CalibrationRequest {
    let speeds: Vec<f64> = (1..=8).map(|k| 300.0 * f64::from(k)).collect();
    let mut request = two_plate_request_at(7, &speeds);
    for e in &mut request.experiments {
        for m in &mut e.measurements {
            m.torque_nm *= torque_scale;
        }
    }
    request.parameters = vec![ParameterSpec::new("pump_coefficient")];
    request.options = CalibrationOptions {
        global_samples: Some(4),
        local_starts: 1,
        max_iterations: 8,
        curve_points: 0,
        ..CalibrationOptions::default()
    };
    request
}

#[test]
fn torques_in_newton_millimetres_warn_to_check_the_units() {
    let result = calibrate(&request(1000.0), &()).expect("runs");
    let poor: Vec<_> = result
        .warnings
        .iter()
        .filter(|w| w.kind == WarningKind::PoorFit)
        .collect();
    // Both experiments: a pump coefficient in [0, 1] cannot make the model 1000× larger, so
    // each misses by nearly all of every torque (relative residual ≈ −0.999).
    assert_eq!(poor.len(), 2, "{:?}", result.warnings);
    for (k, w) in poor.iter().enumerate() {
        assert!(result.experiments[k].rms_relative_residual > POOR_FIT_RELATIVE_RESIDUAL);
        assert!(
            w.message.starts_with(&format!("experiment {k}:")),
            "{}",
            w.message
        );
        assert!(
            w.message.contains("check the units of the measurements"),
            "{}",
            w.message
        );
    }
}

#[test]
fn torques_in_newton_metres_fit_without_the_warning() {
    let result = calibrate(&request(1.0), &()).expect("runs");
    assert!(
        result
            .warnings
            .iter()
            .all(|w| w.kind != WarningKind::PoorFit),
        "{:?}",
        result.warnings
    );
    // 2 % noise on a curve the model describes: the residual is of that order.
    for e in &result.experiments {
        assert!(e.rms_relative_residual < 0.1, "{}", e.rms_relative_residual);
    }
}
