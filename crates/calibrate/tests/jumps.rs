//! A measured point next to a jump of the model (docs/model.md §5.3 step 4: the contact band just
//! below the rupture fold) does not throw the fit or its standard errors off.
//!
//! The construction: fit the noisy two-plate curves once; find, with the engine's contact
//! flag, where `spiral70`'s contact band starts at that optimum, and how far the fit's own
//! finite-difference step in the pump coefficient moves it; put one more measured point
//! between the two, with the torque the optimum predicts there. At the optimum that point
//! then sits on the branch without contact while the forward step puts it into the band,
//! where the collision torque rises by ≈ 9 N·m per rpm: a naive forward difference there is
//! more than a hundred times any real pump sensitivity (the unit test in `jacobian.rs`
//! shows it) and would make the standard error of the pump collapse. The point carries no
//! information the fit lacks (full film: its torque does not depend on the pump), so the
//! refit must land where the first fit did, with the same standard errors.

mod common;

use common::*;
use wetclutch_calibrate::{calibrate, Measurement};
use wetclutch_engine::{Design, Pack};

/// The lowest speed of [lo, hi] at which `design` rubs, by bisection on the contact flag.
fn band_start(design: &Design, mut lo: f64, mut hi: f64) -> f64 {
    let pack = Pack::new(design).expect("valid design");
    let rubs = |n: f64| pack.evaluate(n).expect("engine").contact;
    assert!(!rubs(lo) && rubs(hi), "no band start in [{lo}, {hi}]");
    while hi - lo > 1e-7 {
        let mid = 0.5 * (lo + hi);
        if rubs(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

#[test]
fn a_point_at_a_contact_onset_leaves_the_fit_and_its_errors_alone() {
    let mut request = two_plate_request(5);
    let first = calibrate(&request, &()).expect("calibrates");
    assert!(first.convergence.converged);

    let spiral = first.fitted_design(&request.experiments[1].design);
    let pump = spiral.model.pump_coefficient;
    // The fit's documented step: 1e-4 · max(|x|, 1 % of the range 0–1).
    let step = 1e-4 * pump.max(0.01);
    let mut stepped = spiral.clone();
    stepped.model.pump_coefficient += step;
    let start = band_start(&spiral, 430.0, 450.0);
    let moved = band_start(&stepped, 430.0, 450.0);
    assert!(
        moved < start - 1e-3,
        "the step moves the band: {moved} vs {start}"
    );
    let near = 0.5 * (start + moved);
    let at_optimum = Pack::new(&spiral)
        .expect("valid")
        .evaluate(near)
        .expect("engine");
    assert!(!at_optimum.contact);
    request.experiments[1]
        .measurements
        .push(Measurement::new(near, at_optimum.torque_total_nm));

    let second = calibrate(&request, &()).expect("calibrates");
    assert!(second.convergence.converged, "{:?}", second.convergence);
    assert!(
        second.jacobian.one_sided_entries >= 1,
        "the step at the optimum crossed the onset: {:?}",
        second.jacobian
    );
    assert_eq!(second.jacobian.excluded_entries, 0);
    for (a, b) in first.parameters.iter().zip(&second.parameters) {
        let se = a.standard_error.expect("identifiable");
        let se2 = b.standard_error.expect("identifiable");
        eprintln!(
            "{}: {:.6} ± {se:.6} → {:.6} ± {se2:.6}",
            a.name, a.value, b.value
        );
        assert!((a.value - b.value).abs() < 0.01 * se, "{}: moved", a.name);
        // One more degree of freedom and no information: s² changes by 118/119 at most
        // plus the tiny residual change.
        assert!((se2 / se - 1.0).abs() < 0.01, "{}: {se} → {se2}", a.name);
    }
}
