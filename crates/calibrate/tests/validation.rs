//! Bad input: every error names its field in the API's path style, and nothing is evaluated.

mod common;

use common::*;
use wetclutch_calibrate::{
    calibrate, validate, CalibrationError, CalibrationOptions, CalibrationRequest, Experiment,
    Measurement, ParameterSpec,
};
use wetclutch_engine::Grooves;

/// A small valid request: two curves of five points, two parameters.
fn valid() -> CalibrationRequest {
    let experiment = |g: Grooves| Experiment {
        design: plate(g),
        measurements: [500.0, 1000.0, 1500.0, 2000.0, 2500.0]
            .iter()
            .map(|&n| Measurement::new(n, 2.0))
            .collect(),
    };
    CalibrationRequest {
        experiments: vec![
            experiment(Grooves::radial()),
            experiment(Grooves::spiral70()),
        ],
        parameters: vec![
            ParameterSpec::new("viscosity_factor"),
            ParameterSpec::new("contact_angle_deg"),
        ],
        options: CalibrationOptions::default(),
    }
}

/// The fields of the errors `request` is rejected with, by `calibrate`; `validate` (which
/// a service runs at submission) must reject it with the very same errors.
fn rejected(request: &CalibrationRequest) -> Vec<(String, String)> {
    let checked = validate(request);
    match calibrate(request, &()) {
        Err(CalibrationError::Invalid(errors)) => {
            assert_eq!(checked, Err(CalibrationError::Invalid(errors.clone())));
            errors.into_iter().map(|e| (e.field, e.message)).collect()
        }
        other => panic!("expected a validation error, got {other:?}"),
    }
}

#[test]
fn validate_accepts_a_valid_request_without_running_it() {
    assert_eq!(validate(&valid()), Ok(()));
}

/// `request` is rejected with exactly one error, on `field`, whose message contains `words`.
fn assert_rejected(request: &CalibrationRequest, field: &str, words: &str) {
    let errors = rejected(request);
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert_eq!(errors[0].0, field, "{errors:?}");
    assert!(errors[0].1.contains(words), "{errors:?}");
}

#[test]
fn bad_speeds_name_their_point() {
    for bad in [f64::NAN, f64::INFINITY, -100.0, 0.0] {
        let mut r = valid();
        r.experiments[1].measurements[3].speed_rpm = bad;
        assert_rejected(
            &r,
            "experiments[1].measurements[3].speed_rpm",
            "must be positive and finite",
        );
    }
}

#[test]
fn bad_torques_and_weights_name_their_point() {
    for bad in [f64::NAN, -0.5, f64::INFINITY] {
        let mut r = valid();
        r.experiments[0].measurements[2].torque_nm = bad;
        assert_rejected(
            &r,
            "experiments[0].measurements[2].torque_nm",
            "non-negative and finite",
        );
        let mut r = valid();
        r.experiments[0].measurements[4].weight = Some(bad);
        assert_rejected(
            &r,
            "experiments[0].measurements[4].weight",
            "non-negative and finite",
        );
    }
    // Zero is a valid torque and a valid weight.
    let mut r = valid();
    r.experiments[0].measurements[2].torque_nm = 0.0;
    r.experiments[0].measurements[4].weight = Some(0.0);
    r.options.global_samples = Some(0);
    r.options.local_starts = 1;
    r.options.max_iterations = 1;
    r.options.curve_points = 0;
    assert!(calibrate(&r, &()).is_ok());
}

#[test]
fn duplicate_speeds_name_the_repeat_and_the_first() {
    let mut r = valid();
    r.experiments[1].measurements[3].speed_rpm = 1000.0;
    assert_rejected(
        &r,
        "experiments[1].measurements[3].speed_rpm",
        "duplicates experiments[1].measurements[1]",
    );
    // The same speed in two experiments is fine: they are different curves.
    let mut r = valid();
    r.experiments[1].measurements = r.experiments[0].measurements.clone();
    r.options.global_samples = Some(0);
    r.options.local_starts = 1;
    r.options.max_iterations = 1;
    r.options.curve_points = 0;
    assert!(calibrate(&r, &()).is_ok());
}

#[test]
fn fewer_points_than_parameters_are_rejected() {
    let mut r = valid();
    r.experiments.truncate(1);
    r.experiments[0].measurements.truncate(2);
    assert_rejected(&r, "experiments", "needs at least 3");
    // Zero-weight points do not count.
    let mut r = valid();
    for m in r
        .experiments
        .iter_mut()
        .flat_map(|e| e.measurements.iter_mut())
        .skip(2)
    {
        m.weight = Some(0.0);
    }
    assert_rejected(&r, "experiments", "2 measured points with positive weight");
}

#[test]
fn empty_experiment_lists_and_empty_curves_are_rejected() {
    let mut r = valid();
    r.experiments.clear();
    assert_rejected(&r, "experiments", "at least one measured curve");
    let mut r = valid();
    r.experiments[1].measurements.clear();
    assert_rejected(&r, "experiments[1].measurements", "at least one point");
    let mut r = valid();
    for m in &mut r.experiments[0].measurements {
        m.torque_nm = 0.0;
    }
    assert_rejected(&r, "experiments[0].measurements", "positive torque");
}

#[test]
fn invalid_designs_name_the_design_field() {
    let mut r = valid();
    r.experiments[1].design.geometry.clearance_m = -1.0;
    assert_rejected(
        &r,
        "experiments[1].design.geometry.clearance_mm",
        "positive",
    );
}

#[test]
fn unknown_and_repeated_parameters_are_rejected() {
    let mut r = valid();
    r.parameters[1].name = "viscosity".into();
    assert_rejected(&r, "parameters[1].name", "unknown parameter \"viscosity\"");
    let mut r = valid();
    r.parameters.push(ParameterSpec::new("viscosity_factor"));
    assert_rejected(&r, "parameters[2].name", "repeats parameters[0]");
    let mut r = valid();
    r.parameters.clear();
    assert_rejected(&r, "parameters", "at least one parameter");
}

#[test]
fn bad_bounds_and_starts_are_rejected() {
    let spec = |lower: Option<f64>, upper: Option<f64>, start: Option<f64>| ParameterSpec {
        name: "wobble_mrad".into(),
        lower,
        upper,
        start,
    };
    let with = |p: ParameterSpec| {
        let mut r = valid();
        r.parameters[1] = p;
        r
    };
    assert_rejected(
        &with(spec(Some(10.0), Some(2.0), Some(5.0))),
        "parameters[1].upper",
        "must be greater than lower",
    );
    assert_rejected(
        &with(spec(Some(4.0), Some(4.0), Some(4.0))),
        "parameters[1].upper",
        "must be greater than lower",
    );
    assert_rejected(
        &with(spec(Some(f64::NEG_INFINITY), None, None)),
        "parameters[1].lower",
        "must be finite",
    );
    assert_rejected(
        &with(spec(None, Some(f64::NAN), None)),
        "parameters[1].upper",
        "must be finite",
    );
    assert_rejected(
        &with(spec(Some(-1.0), None, None)),
        "parameters[1].lower",
        "wobble_mrad must be at least 0",
    );
    assert_rejected(
        &with(spec(Some(1.0), Some(5.0), Some(6.0))),
        "parameters[1].start",
        "the start 6 is outside the bounds [1, 5]",
    );
    assert_rejected(
        &with(spec(None, None, Some(f64::NAN))),
        "parameters[1].start",
        "must be finite",
    );
    // The default start (the design's 8 mrad) outside given bounds.
    assert_rejected(
        &with(spec(Some(1.0), Some(5.0), None)),
        "parameters[1].start",
        "the first experiment's design value 8 is outside the bounds [1, 5]",
    );
    let mut r = valid();
    r.parameters[0].lower = Some(0.0);
    assert_rejected(
        &r,
        "parameters[0].lower",
        "viscosity_factor must be greater than 0",
    );
}

#[test]
fn bad_options_are_rejected() {
    let mut r = valid();
    r.options.local_starts = 0;
    assert_rejected(&r, "options.local_starts", "at least 1");
    let mut r = valid();
    r.options.max_iterations = 0;
    assert_rejected(&r, "options.max_iterations", "at least 1");
    let mut r = valid();
    r.options.global_samples = Some(1);
    assert_rejected(&r, "options.global_samples", "at least 2");
    let mut r = valid();
    r.options.curve_points = 1;
    assert_rejected(&r, "options.curve_points", "at least 2");
}

#[test]
fn every_bad_field_is_reported_at_once() {
    let mut r = valid();
    r.experiments[0].measurements[0].speed_rpm = f64::NAN;
    r.experiments[1].measurements[1].torque_nm = -1.0;
    r.parameters[1].name = "nope".into();
    let fields: Vec<String> = rejected(&r).into_iter().map(|(f, _)| f).collect();
    assert_eq!(
        fields,
        [
            "experiments[0].measurements[0].speed_rpm",
            "experiments[1].measurements[1].torque_nm",
            "parameters[1].name",
        ]
    );
    // The error prints every field too.
    let message = calibrate(&r, &()).expect_err("invalid").to_string();
    assert!(
        message.contains("parameters[1].name: unknown parameter"),
        "{message}"
    );
}
