//! The steady-whirl fast path against the simulation it replaces (docs/model.md §5.3 step 3a):
//! wherever `auto` takes the fast path and the simulated last half is steady
//! (peak/mean − 1 < 1e-4), T_c of `auto` and `simulate` agree within 0.5 % and the contact
//! flags are equal; presets and 200 seeded random designs, four speeds each.

mod common;

use rayon::prelude::*;
use wetclutch_engine::{speed_grid, Design, Grooves, Pack, RubPath, RubSolver, SpeedPoint};

/// (auto, simulate) at `rpm`.
fn both(design: &Design, rpm: f64) -> (SpeedPoint, SpeedPoint) {
    let mut d = design.clone();
    d.model.rub_solver = RubSolver::Auto;
    let auto = Pack::new(&d)
        .expect("valid")
        .evaluate(rpm)
        .expect("evaluates");
    d.model.rub_solver = RubSolver::Simulate;
    let sim = Pack::new(&d)
        .expect("valid")
        .evaluate(rpm)
        .expect("evaluates");
    (auto, sim)
}

#[derive(Default, Debug)]
struct Tally {
    none: usize,
    steady_whirl: usize,
    periodic_orbit: usize,
    simulated: usize,
    compared: usize,
    worst: f64,
}

fn check(design: &Design, rpm: f64, tally: &mut Tally, what: &str) {
    let (auto, sim) = both(design, rpm);
    assert_ne!(sim.rub_solver, RubPath::SteadyWhirl, "{what} at {rpm}");
    match auto.rub_solver {
        RubPath::None => tally.none += 1,
        RubPath::SteadyWhirl => tally.steady_whirl += 1,
        RubPath::PeriodicOrbit => tally.periodic_orbit += 1,
        RubPath::Simulated => tally.simulated += 1,
    }
    // Steps 1–2 are shared; a point that needs no step 3 is the same on both paths.
    assert_eq!(auto.rim_approach_m, sim.rim_approach_m, "{what} at {rpm}");
    if auto.rub_solver == RubPath::None {
        assert_eq!(
            auto,
            SpeedPoint {
                rub_solver: RubPath::None,
                ..sim
            },
            "{what} at {rpm}"
        );
        return;
    }
    // A pack of unequal plates reports the most expensive path of its plates; the plates that
    // took a fast path (the steady whirl, or the periodic orbit of step 3b) are compared here
    // too.
    let steady = sim.torque_collision_nm > 0.0
        && sim.torque_collision_peak_nm / sim.torque_collision_nm - 1.0 < 1e-4;
    if !steady {
        return;
    }
    let rel = (auto.torque_collision_nm / sim.torque_collision_nm - 1.0).abs();
    assert!(
        rel <= 5e-3,
        "{what} at {rpm} rpm: T_c auto {} vs simulate {} ({rel:e})",
        auto.torque_collision_nm,
        sim.torque_collision_nm
    );
    assert_eq!(auto.contact, sim.contact, "{what} at {rpm}");
    tally.compared += 1;
    tally.worst = tally.worst.max(rel);
}

#[test]
fn steady_whirl_agrees_with_the_simulation_on_presets_and_random_designs() {
    let mut tally = Tally::default();
    for (name, grooves) in [
        ("smooth", None),
        ("radial", Some(Grooves::radial())),
        ("spiral70", Some(Grooves::spiral70())),
    ] {
        let design = Design {
            grooves,
            ..Design::default()
        };
        for rpm in speed_grid(500.0, 6000.0, 500.0) {
            check(&design, rpm, &mut tally, name);
        }
    }
    let mut rng = common::Rng::new(0x5EED_0008);
    let cases: Vec<(Design, [f64; 4])> = (0..200)
        .map(|_| {
            let d = common::random_design(&mut rng, 61, 12);
            let speeds = std::array::from_fn(|_| rng.uniform(300.0, 6000.0));
            (d, speeds)
        })
        .collect();
    let tallies: Vec<Tally> = cases
        .par_iter()
        .enumerate()
        .map(|(i, (d, speeds))| {
            let mut t = Tally::default();
            for &rpm in speeds {
                check(d, rpm, &mut t, &format!("random design {i}"));
            }
            t
        })
        .collect();
    for t in tallies {
        tally.none += t.none;
        tally.steady_whirl += t.steady_whirl;
        tally.periodic_orbit += t.periodic_orbit;
        tally.simulated += t.simulated;
        tally.compared += t.compared;
        tally.worst = tally.worst.max(t.worst);
    }
    println!("paths and agreement: {tally:?}");
    // The comparison must have substance: a few hundred steady rubbing points.
    assert!(tally.compared >= 200, "{tally:?}");
}
