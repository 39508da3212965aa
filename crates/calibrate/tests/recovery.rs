//! Recovery of known coefficients from synthetic rig curves (issue 15): two plates, 60 speeds,
//! 2 % Gaussian noise, fitted for pump and wobble from the engine defaults.

mod common;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use common::*;
use wetclutch_calibrate::{calibrate, CalibrationObserver, Parameter, Stage};
use wetclutch_engine::{Design, Grooves, Pack};

/// Records the stages and the last evaluation count reported.
#[derive(Default)]
struct Recorder {
    stages: Mutex<Vec<Stage>>,
    evaluations: AtomicUsize,
}

impl CalibrationObserver for Recorder {
    fn stage_started(&self, stage: Stage) {
        self.stages.lock().expect("not poisoned").push(stage);
    }
    fn evaluations_done(&self, evaluations: usize) {
        self.evaluations.fetch_max(evaluations, Ordering::Relaxed);
    }
}

const TRUTH: [(Parameter, f64); 2] = [
    (Parameter::PumpCoefficient, TRUE_PUMP),
    (Parameter::WobbleMrad, TRUE_WOBBLE_MRAD),
];

/// The premise of using the coarse test model: on the 60 speeds it rubs where the default
/// numerics rub, and its torques agree (measured: 0.1 % without contact, 1.5 % at worst just
/// above `spiral70`'s rubbing onset).
#[test]
fn the_coarse_test_model_behaves_like_the_default_numerics() {
    for grooves in [Grooves::radial(), Grooves::spiral70()] {
        let coarse = Pack::new(&truth(&plate(grooves.clone()))).expect("valid");
        let default = Pack::new(&truth(&Design {
            grooves: Some(grooves),
            ..Design::default()
        }))
        .expect("valid");
        for n in speeds() {
            let (a, b) = (
                coarse.evaluate(n).expect("engine"),
                default.evaluate(n).expect("engine"),
            );
            assert_eq!(a.contact, b.contact, "{n} rpm");
            let tolerance = if a.contact { 0.03 } else { 0.005 };
            let deviation = (a.torque_total_nm / b.torque_total_nm - 1.0).abs();
            assert!(deviation < tolerance, "{n} rpm: {deviation}");
        }
    }
}

#[test]
fn recovers_pump_and_wobble_within_three_standard_errors() {
    let request = two_plate_request(1);
    let recorder = Recorder::default();
    let result = calibrate(&request, &recorder).expect("calibrates");
    assert!(result.convergence.converged, "{:?}", result.convergence);
    assert!(result.warnings.is_empty(), "{:?}", result.warnings);
    for (parameter, truth) in TRUTH {
        let p = result.parameter(parameter).expect("fitted");
        let se = p.standard_error.expect("identifiable");
        eprintln!("{parameter}: {:.5} ± {se:.5} (truth {truth})", p.value);
        assert!(p.identifiable);
        assert!(
            (p.value - truth).abs() < 3.0 * se,
            "{parameter}: {} ± {se}",
            p.value
        );
        // A confident fit: 120 points at 2 % pin both to a few per cent.
        assert!(se < 0.05 * truth, "{parameter}: ± {se}");
    }
    // The scatter about the fit is the noise: s/σ has a standard deviation of
    // 1/√(2·118) = 6.5 %, the per-curve RMS (60 points) of 9 %.
    let s = result.residuals.residual_variance.sqrt();
    assert!((s / NOISE - 1.0).abs() < 0.15, "s = {s}");
    assert_eq!(result.residuals.degrees_of_freedom, 118);
    for fit in &result.experiments {
        assert!(
            (fit.rms_relative_residual / NOISE - 1.0).abs() < 0.25,
            "{}",
            fit.rms_relative_residual
        );
    }

    // Every reported model torque is the engine's at the fitted design.
    let designs = result.fitted_designs(&request.experiments);
    assert_eq!(
        designs[1].model.pump_coefficient,
        result.parameters[0].value
    );
    assert_eq!(
        designs[1].dynamics.wobble_rad,
        result.parameters[1].value * 1e-3
    );
    for ((fit, design), experiment) in result
        .experiments
        .iter()
        .zip(&designs)
        .zip(&request.experiments)
    {
        let pack = Pack::new(design).expect("valid fitted design");
        assert_eq!(fit.points.len(), experiment.measurements.len());
        for (point, m) in fit.points.iter().zip(&experiment.measurements) {
            let engine = pack.evaluate(point.speed_rpm).expect("engine");
            assert_eq!(point.model_nm, engine.torque_total_nm);
            assert_eq!(point.contact, engine.contact);
            assert_eq!(point.measured_nm, m.torque_nm);
            assert_eq!(point.residual_nm, point.model_nm - point.measured_nm);
        }
        assert_eq!(fit.curve.len(), 100);
        assert_eq!(fit.curve[0].speed_rpm, 100.0);
        assert_eq!(fit.curve[99].speed_rpm, 6000.0);
        for c in fit.curve.iter().step_by(33) {
            let engine = pack.evaluate(c.speed_rpm).expect("engine");
            assert_eq!(c.torque_nm, engine.torque_total_nm);
        }
    }

    // The observer saw every stage in order and every evaluation.
    let stages = recorder.stages.lock().expect("not poisoned").clone();
    assert_eq!(
        stages,
        vec![
            Stage::GlobalStart { candidates: 9 },
            Stage::LocalFit {
                start: 1,
                starts: 2
            },
            Stage::LocalFit {
                start: 2,
                starts: 2
            },
            Stage::Uncertainty,
            Stage::Curves,
        ]
    );
    assert_eq!(
        recorder.evaluations.load(Ordering::Relaxed),
        result.engine_evaluations
    );
    // At least: 9 candidates and 2 Jacobian columns at the optimum on 120 points, and the
    // two 100-point plotting curves.
    assert!(result.engine_evaluations >= 9 * 120 + 2 * 120 + 200);
    eprintln!(
        "{} engine evaluations ({} rubbing), {} iterations",
        result.engine_evaluations, result.engine_rubbing_evaluations, result.iterations
    );
}

#[test]
fn standard_errors_match_the_scatter_over_twenty_seeds() {
    let fits: Vec<_> = (1..=20)
        .map(|seed| calibrate(&two_plate_request(seed), &()).expect("calibrates"))
        .collect();
    assert!(fits.iter().all(|f| f.convergence.converged));
    for (k, (parameter, truth)) in TRUTH.into_iter().enumerate() {
        let values: Vec<f64> = fits.iter().map(|f| f.parameters[k].value).collect();
        let errors: Vec<f64> = fits
            .iter()
            .map(|f| f.parameters[k].standard_error.expect("identifiable"))
            .collect();
        let (mean, spread) = mean_and_sd(&values);
        let (reported, _) = mean_and_sd(&errors);
        let ratio = reported / spread;
        eprintln!(
            "{parameter}: mean {mean:.5} (truth {truth}), spread {spread:.5}, mean reported \
             standard error {reported:.5}, ratio {ratio:.3}"
        );
        assert!((0.5..=2.0).contains(&ratio), "{parameter}: ratio {ratio}");
        // No bias beyond what 20 draws allow: the mean is within 3 standard errors of the
        // mean (spread/√20) of the truth.
        assert!(
            (mean - truth).abs() < 3.0 * spread / 20f64.sqrt(),
            "{parameter}: mean {mean} vs {truth}"
        );
    }
}
