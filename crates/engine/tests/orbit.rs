//! The periodic-orbit fast path against the simulation it replaces (docs/model.md §5.3 step 3b):
//! wherever step 3's last half has settled (its mean T_c changes by less than 1e-4 between
//! N_rev = 40 and 2·N_rev), `auto` and `simulate` agree on T_c within 0.5 %, on T_c,peak within
//! 1 %, and on the contact flag. Cases: the three presets at their grid speeds and inside their
//! rupture-fold bands (unstable points: the autonomous limit cycle), the presets with axial
//! forcing (forced orbits), unequal clearances, and seeded random designs with and without axial
//! forcing. The test prints how many points take each path.

mod common;

use rayon::prelude::*;
use wetclutch_engine::{speed_grid, Design, Grooves, Pack, RubPath, RubSolver, SpeedPoint};

/// (auto, simulate with N_rev, simulate with 2·N_rev) at `rpm`.
fn three(design: &Design, rpm: f64) -> (SpeedPoint, SpeedPoint, SpeedPoint) {
    let eval = |solver: RubSolver, revolutions: u32| {
        let mut d = design.clone();
        d.model.rub_solver = solver;
        d.model.revolutions = revolutions;
        Pack::new(&d)
            .expect("valid")
            .evaluate(rpm)
            .expect("evaluates")
    };
    let n = design.model.revolutions;
    (
        eval(RubSolver::Auto, n),
        eval(RubSolver::Simulate, n),
        eval(RubSolver::Simulate, 2 * n),
    )
}

#[derive(Default, Debug)]
struct Tally {
    none: usize,
    steady_whirl: usize,
    periodic_orbit: usize,
    simulated: usize,
    /// Points whose settled simulation was compared with a fast path.
    compared_orbit: usize,
    compared_whirl: usize,
    /// Largest relative differences of T_c and of its peak among the compared points.
    worst_mean: f64,
    worst_peak: f64,
}

impl Tally {
    fn add(&mut self, o: &Tally) {
        self.none += o.none;
        self.steady_whirl += o.steady_whirl;
        self.periodic_orbit += o.periodic_orbit;
        self.simulated += o.simulated;
        self.compared_orbit += o.compared_orbit;
        self.compared_whirl += o.compared_whirl;
        self.worst_mean = self.worst_mean.max(o.worst_mean);
        self.worst_peak = self.worst_peak.max(o.worst_peak);
    }
}

fn relative(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a / b - 1.0).abs()
    }
}

fn check(design: &Design, rpm: f64, tally: &mut Tally, what: &str) {
    let (auto, sim, long) = three(design, rpm);
    assert_ne!(sim.rub_solver, RubPath::PeriodicOrbit, "{what} at {rpm}");
    match auto.rub_solver {
        RubPath::None => tally.none += 1,
        RubPath::SteadyWhirl => tally.steady_whirl += 1,
        RubPath::PeriodicOrbit => tally.periodic_orbit += 1,
        RubPath::Simulated => tally.simulated += 1,
    }
    if matches!(auto.rub_solver, RubPath::None | RubPath::Simulated) {
        // Nothing to compare: the same computation on both paths (for a pack, any plate
        // that took a fast path is compared at another point of the same kind).
        return;
    }
    let settled = relative(sim.torque_collision_nm, long.torque_collision_nm) < 1e-4;
    if !settled {
        return;
    }
    let mean = relative(auto.torque_collision_nm, sim.torque_collision_nm);
    let peak = relative(auto.torque_collision_peak_nm, sim.torque_collision_peak_nm);
    assert!(
        mean <= 5e-3 && peak <= 1e-2 && auto.contact == sim.contact,
        "{what} at {rpm} rpm ({:?}): T_c {} vs {}, peak {} vs {}, contact {} vs {}",
        auto.rub_solver,
        auto.torque_collision_nm,
        sim.torque_collision_nm,
        auto.torque_collision_peak_nm,
        sim.torque_collision_peak_nm,
        auto.contact,
        sim.contact
    );
    if auto.rub_solver == RubPath::PeriodicOrbit {
        tally.compared_orbit += 1;
    } else {
        tally.compared_whirl += 1;
    }
    tally.worst_mean = tally.worst_mean.max(mean);
    tally.worst_peak = tally.worst_peak.max(peak);
}

#[test]
fn periodic_orbits_agree_with_the_simulation_on_presets_and_random_designs() {
    let presets = [
        ("smooth", None, vec![1480.0, 1500.0, 1560.0, 1620.0, 1660.0]),
        (
            "radial",
            Some(Grooves::radial()),
            vec![619.0, 620.0, 623.0, 626.0],
        ),
        (
            "spiral70",
            Some(Grooves::spiral70()),
            vec![548.0, 550.0, 555.0, 560.0],
        ),
    ];
    let mut cases: Vec<(String, Design, f64)> = Vec::new();
    for (name, grooves, fold) in presets {
        let base = Design {
            grooves,
            ..Design::default()
        };
        for rpm in fold {
            cases.push((format!("{name} (fold)"), base.clone(), rpm));
        }
        for (force, order) in [(5.0, 1.0), (20.0, 2.0)] {
            let mut d = base.clone();
            d.dynamics.axial_force_n = force;
            d.dynamics.axial_order = order;
            for rpm in speed_grid(500.0, 6000.0, 500.0) {
                cases.push((
                    format!("{name}, F_a {force} N, n_a {order}"),
                    d.clone(),
                    rpm,
                ));
            }
        }
        let mut unequal = base.clone();
        unequal.geometry.friction_plates = 2;
        unequal.geometry.clearances_m = Some(vec![0.17e-3, 0.23e-3, 0.21e-3, 0.19e-3]);
        for rpm in speed_grid(1000.0, 6000.0, 1000.0) {
            cases.push((format!("{name}, unequal clearances"), unequal.clone(), rpm));
        }
    }
    let mut rng = common::Rng::new(0x0B17_5EED);
    for i in 0..40 {
        let mut d = common::random_design(&mut rng, 41, 12);
        if i % 2 == 0 {
            d.dynamics.axial_force_n = rng.uniform(1.0, 30.0);
            d.dynamics.axial_order = f64::from(rng.int(1, 3));
        }
        for _ in 0..3 {
            let rpm = rng.uniform(300.0, 6000.0).round();
            cases.push((format!("random design {i}"), d.clone(), rpm));
        }
    }
    let tallies: Vec<Tally> = cases
        .par_iter()
        .map(|(what, d, rpm)| {
            let mut t = Tally::default();
            check(d, *rpm, &mut t, what);
            t
        })
        .collect();
    let mut tally = Tally::default();
    for t in &tallies {
        tally.add(t);
    }
    println!("{} points; paths and agreement: {tally:?}", cases.len());
    // The comparison must have substance: settled orbits of both kinds among the points.
    assert!(tally.compared_orbit >= 20, "{tally:?}");
}

#[test]
fn sweeps_with_periodic_orbits_are_bit_identical_on_one_and_two_threads() {
    // The fold band of `radial` (autonomous cycles) and its rubbing speeds with an axial force
    // (forced orbits).
    let mut design = Design::default();
    design.dynamics.axial_force_n = 5.0;
    let pack = Pack::new(&design).expect("valid");
    let speeds = [600.0, 620.0, 700.0, 4000.0, 5000.0];
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| pack.sweep(&speeds, &()).expect("sweeps"))
    };
    let one = run(1);
    assert!(
        one.summary.rub_paths.periodic_orbit > 0,
        "{:?}",
        one.summary.rub_paths
    );
    assert_eq!(one, run(2));
}
