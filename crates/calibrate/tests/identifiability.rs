//! A parameter the data cannot see is reported as such, not as a confident number.

mod common;

use common::*;
use wetclutch_calibrate::{
    calibrate, CalibrationOptions, CalibrationRequest, Experiment, Parameter, ParameterSpec,
    WarningKind,
};
use wetclutch_engine::{Grooves, Pack};
use wetclutch_optim::Rng;

/// The contact friction only enters through the collision torque (docs/model.md §5.2, Eq. 21): on
/// a curve that never rubs it has no effect at all. The oil viscosity, fitted alongside, does.
#[test]
fn friction_from_curves_that_never_rub_is_not_identifiable() {
    let design = plate(Grooves::radial());
    let mut true_design = truth(&design);
    let true_factor = 1.15;
    true_design.oil.viscosity_pa_s *= true_factor;
    let speeds: Vec<f64> = (1..=25).map(|k| 100.0 * f64::from(k)).collect();
    // The premise: the true rig does not rub at any measured speed.
    let pack = Pack::new(&true_design).expect("valid");
    for &n in &speeds {
        assert!(
            !pack.evaluate(n).expect("engine").contact,
            "rubs at {n} rpm"
        );
    }
    let request = CalibrationRequest {
        experiments: vec![Experiment {
            design,
            measurements: measure(&true_design, &speeds, NOISE, &mut Rng::new(7)),
        }],
        parameters: vec![
            ParameterSpec::new("viscosity_factor"),
            ParameterSpec::new("friction_coefficient"),
        ],
        options: CalibrationOptions::default(),
    };
    let result = calibrate(&request, &()).expect("calibrates");
    assert!(result.experiments[0].points.iter().all(|p| !p.contact));

    let friction = result
        .parameter(Parameter::FrictionCoefficient)
        .expect("fitted");
    assert!(!friction.identifiable);
    assert_eq!(friction.standard_error, None);
    assert_eq!(friction.sensitivity, 0.0);
    assert!(result.correlation[1].iter().all(Option::is_none));
    let warned: Vec<_> = result
        .warnings
        .iter()
        .filter(|w| w.kind == WarningKind::NotIdentifiable)
        .collect();
    assert_eq!(warned.len(), 1, "{:?}", result.warnings);
    assert_eq!(warned[0].parameters, vec![Parameter::FrictionCoefficient]);
    assert!(
        warned[0].message.contains("insensitive"),
        "{}",
        warned[0].message
    );

    let viscosity = result
        .parameter(Parameter::ViscosityFactor)
        .expect("fitted");
    let se = viscosity.standard_error.expect("identifiable");
    assert!(viscosity.identifiable);
    assert!(
        (viscosity.value - true_factor).abs() < 3.0 * se,
        "{} ± {se}",
        viscosity.value
    );
    assert_eq!(result.correlation[0][0], Some(1.0));
}
