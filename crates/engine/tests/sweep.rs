//! Whole-model tests of the sweep (docs/model.md §5.3, §6, §8): invariants, grid convergence,
//! thread-count determinism and the reference-design behaviour the issue asks for.

use wetclutch_engine::{speed_grid, sweep, Design, Grooves, ModelOptions, Pack, Sweep};

fn design(grooves: Option<Grooves>) -> Design {
    Design {
        grooves,
        ..Design::default()
    }
}

fn reference_sweep(grooves: Option<Grooves>) -> Sweep {
    sweep(&design(grooves), &speed_grid(100.0, 6000.0, 100.0), &()).expect("valid design")
}

#[test]
fn sweep_invariants_hold_for_every_preset() {
    let r_i = 0.070;
    let r_o = 0.100;
    for grooves in [None, Some(Grooves::radial()), Some(Grooves::spiral70())] {
        let smooth = grooves.is_none();
        let s = reference_sweep(grooves);
        assert_eq!(s.points.len(), 60);
        let mut last_re = f64::INFINITY;
        for p in &s.points {
            assert!((r_i..=r_o).contains(&p.rupture_radius_m), "{p:?}");
            assert!((0.0..=1.0).contains(&p.air_fraction_outer), "{p:?}");
            assert!(
                p.torque_film_nm >= 0.0 && p.torque_two_phase_nm >= 0.0,
                "{p:?}"
            );
            assert!(
                p.torque_collision_nm >= 0.0 && p.torque_collision_peak_nm >= p.torque_collision_nm
            );
            let sum = p.torque_film_nm + p.torque_two_phase_nm + p.torque_collision_nm;
            assert!((p.torque_total_nm - sum).abs() <= 1e-12 * sum);
            assert!(p.inlet_pressure_pa >= 0.0);
            if smooth {
                assert!(
                    p.rupture_radius_m <= last_re,
                    "r_e grew at {} rpm",
                    p.speed_rpm
                );
                last_re = p.rupture_radius_m;
            }
        }
        // The summary agrees with its points.
        let last = s.points.last().unwrap();
        assert_eq!(s.summary.torque_at_max_speed_nm, last.torque_total_nm);
        let mean = s.points.iter().map(|p| p.power_loss_w).sum::<f64>() / 60.0;
        assert!((s.summary.mean_power_loss_w - mean).abs() <= 1e-12 * mean);
        // Every grid point with contact lies in a band; bands are ordered and disjoint; n_c
        // is the first band's start and the sustained speed the start of a band open at the top.
        let bands = &s.summary.contact_bands;
        for p in s.points.iter().filter(|p| p.contact) {
            assert!(
                bands
                    .iter()
                    .any(|b| (b.from_rpm..=b.to_rpm).contains(&p.speed_rpm)),
                "{} rpm touches outside {bands:?}",
                p.speed_rpm
            );
        }
        for pair in bands.windows(2) {
            assert!(pair[0].to_rpm < pair[1].from_rpm, "{bands:?}");
        }
        assert_eq!(
            s.summary.critical_rubbing_rpm,
            bands.first().map(|b| b.from_rpm)
        );
        let top = bands.last().filter(|_| last.contact);
        assert_eq!(s.summary.sustained_rubbing_rpm, top.map(|b| b.from_rpm));
    }
}

#[test]
fn reference_design_behaves_as_the_paper_describes() {
    let radial = reference_sweep(Some(Grooves::radial()));
    let spiral = reference_sweep(Some(Grooves::spiral70()));
    let peak_rpm = radial.summary.peak_low_speed_rpm;
    assert!(
        (400.0..=1200.0).contains(&peak_rpm),
        "radial peak at {peak_rpm} rpm"
    );
    let ratio = spiral.summary.peak_low_speed_torque_nm / radial.summary.peak_low_speed_torque_nm;
    assert!(
        (ratio - 0.75).abs() <= 0.05,
        "spiral/radial peak ratio {ratio}"
    );
    // The paper's rubbing onset is the sustained rubbing speed (docs/model.md §5.3 step 4).
    let onset = radial
        .summary
        .sustained_rubbing_rpm
        .expect("radial rubs below 6000 rpm");
    assert!((2500.0..=4500.0).contains(&onset), "radial onset {onset}");
    // A trailing spiral pumps oil out and raises the rubbing threshold (paper §4.4).
    assert!(
        spiral
            .summary
            .sustained_rubbing_rpm
            .unwrap_or(f64::INFINITY)
            > onset
    );
}

#[test]
fn doubling_radial_nodes_changes_peak_torque_by_less_than_half_a_percent() {
    for grooves in [None, Some(Grooves::radial()), Some(Grooves::spiral70())] {
        let coarse = Pack::new(&design(grooves.clone()))
            .unwrap()
            .peak_low_speed()
            .0;
        let fine = Design {
            model: ModelOptions {
                radial_nodes: 401,
                ..ModelOptions::default()
            },
            ..design(grooves)
        };
        let fine = Pack::new(&fine).unwrap().peak_low_speed().0;
        assert!((coarse / fine - 1.0).abs() < 5e-3, "T_s {coarse} vs {fine}");
    }
}

#[test]
fn doubling_strips_changes_sustained_rubbing_speed_by_less_than_two_percent() {
    let grid = speed_grid(2000.0, 5000.0, 100.0);
    let nc = |strips: usize| {
        let d = Design {
            model: ModelOptions {
                strips,
                ..ModelOptions::default()
            },
            ..design(Some(Grooves::radial()))
        };
        sweep(&d, &grid, &())
            .unwrap()
            .summary
            .sustained_rubbing_rpm
            .expect("rubs")
    };
    let (coarse, fine) = (nc(36), nc(72));
    assert!(
        (coarse / fine - 1.0).abs() < 0.02,
        "onset {coarse} vs {fine}"
    );
}

#[test]
fn sweep_is_bit_identical_on_one_and_two_threads() {
    let d = design(Some(Grooves::spiral70()));
    let speeds = speed_grid(200.0, 6000.0, 400.0);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| sweep(&d, &speeds, &()).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one, two);
    // Bit-identical, not merely equal under PartialEq's float comparison.
    for (a, b) in one.points.iter().zip(&two.points) {
        assert_eq!(a.torque_total_nm.to_bits(), b.torque_total_nm.to_bits());
        assert_eq!(
            a.stability_margin_per_s.to_bits(),
            b.stability_margin_per_s.to_bits()
        );
    }
}

#[test]
fn identical_plates_are_counted_and_a_clearance_list_is_read_per_plate() {
    let base = design(Some(Grooves::radial()));
    let one = Design {
        geometry: wetclutch_engine::Geometry {
            friction_plates: 1,
            ..base.geometry.clone()
        },
        operation: wetclutch_engine::Operation {
            supply_flow_m3_s: base.operation.supply_flow_m3_s / 2.0,
            ..base.operation.clone()
        },
        ..base.clone()
    };
    // Two plates with half the flow each see what one plate sees with half the total flow.
    let p2 = Pack::new(&base).unwrap().evaluate(700.0).unwrap();
    let p1 = Pack::new(&one).unwrap().evaluate(700.0).unwrap();
    assert!((p2.torque_total_nm / (2.0 * p1.torque_total_nm) - 1.0).abs() < 1e-12);
    // An explicit list of equal clearances is the same pack.
    let listed = Design {
        geometry: wetclutch_engine::Geometry {
            clearances_m: Some(vec![0.2e-3; 4]),
            ..base.geometry.clone()
        },
        ..base.clone()
    };
    assert_eq!(Pack::new(&listed).unwrap().evaluate(700.0).unwrap(), p2);
    // Unequal gaps: the plate settles off-centre, toward the wider gap.
    let uneven = Design {
        geometry: wetclutch_engine::Geometry {
            clearances_m: Some(vec![0.15e-3, 0.25e-3, 0.2e-3, 0.2e-3]),
            ..base.geometry.clone()
        },
        ..base
    };
    let p = Pack::new(&uneven).unwrap().evaluate(300.0).unwrap();
    assert!(p.torque_total_nm.is_finite() && p.torque_total_nm > 0.0);
}

#[test]
fn invalid_designs_are_rejected_with_the_field_named() {
    let cases: Vec<(Design, &str)> = vec![
        (
            Design {
                geometry: wetclutch_engine::Geometry {
                    inner_radius_m: 0.1,
                    ..Default::default()
                },
                ..Design::default()
            },
            "geometry.outer_radius_mm",
        ),
        (
            Design {
                geometry: wetclutch_engine::Geometry {
                    clearance_m: -1e-4,
                    ..Default::default()
                },
                ..Design::default()
            },
            "geometry.clearance_mm",
        ),
        (
            Design {
                model: ModelOptions {
                    radial_nodes: 2,
                    ..Default::default()
                },
                ..Design::default()
            },
            "model.radial_nodes",
        ),
        (
            Design {
                oil: wetclutch_engine::Oil {
                    viscosity_pa_s: f64::NAN,
                    ..Default::default()
                },
                ..Design::default()
            },
            "oil.viscosity_pa_s",
        ),
    ];
    for (d, field) in cases {
        match Pack::new(&d) {
            Err(e) => assert_eq!(e.field, field),
            Ok(_) => panic!("{field} accepted"),
        }
    }
    let pack = Pack::new(&Design::default()).unwrap();
    assert!(pack.evaluate(f64::NAN).is_err());
    assert!(pack.sweep(&[], &()).is_err());
}
