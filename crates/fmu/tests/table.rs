//! The table against closed forms (MODEL.md §11): a function bilinear (trilinear) in the SI
//! inputs is reproduced exactly by the interpolation; a general one matches the textbook
//! four-corner formula written here; grid points are exact; outside values are clamped and
//! flagged; the torque is odd in the speed.

use std::f64::consts::PI;

use wetclutch_fmu::{DragTable, TableError};

const SPEEDS_RPM: [f64; 5] = [100.0, 250.0, 700.0, 1500.0, 3200.0];
const TEMPS_C: [f64; 3] = [20.0, 45.5, 90.0];
const FLOWS_L_MIN: [f64; 2] = [0.5, 2.0];

fn si_speed(rpm: f64) -> f64 {
    rpm * PI / 30.0
}
fn si_temp(c: f64) -> f64 {
    c + 273.15
}
fn si_flow(l: f64) -> f64 {
    l / 60_000.0
}

/// A table sampling `torque(ω, T, Q)` and `power(ω, T, Q)` (SI) on the grid; contact where
/// `contact(i_s, i_t, i_f)`.
fn sampled(
    flows: &[f64],
    torque: impl Fn(f64, f64, f64) -> f64,
    power: impl Fn(f64, f64, f64) -> f64,
    contact: impl Fn(usize, usize, usize) -> bool,
) -> DragTable {
    let n_f = flows.len().max(1);
    let mut t = DragTable {
        speeds_rpm: SPEEDS_RPM.to_vec(),
        temperatures_c: TEMPS_C.to_vec(),
        flows_l_min: flows.to_vec(),
        torque_nm: vec![],
        power_loss_w: vec![],
        in_contact: vec![],
    };
    for (i_t, &c) in TEMPS_C.iter().enumerate() {
        for i_f in 0..n_f {
            let q = flows.get(i_f).map_or(0.0, |&f| si_flow(f));
            for (i_s, &n) in SPEEDS_RPM.iter().enumerate() {
                t.torque_nm.push(torque(si_speed(n), si_temp(c), q));
                t.power_loss_w.push(power(si_speed(n), si_temp(c), q));
                t.in_contact.push(contact(i_s, i_t, i_f));
            }
        }
    }
    t.validate().unwrap();
    t
}

/// Bilinear in (ω, T) within any cell, so the interpolation must give it back everywhere.
fn bilinear(w: f64, t: f64, _q: f64) -> f64 {
    0.3 + 0.01 * w - 0.002 * t + 4e-5 * w * t
}

/// Trilinear in (ω, T, Q).
fn trilinear(w: f64, t: f64, q: f64) -> f64 {
    bilinear(w, t, q) + 900.0 * q - 3.0 * w * q + 0.02 * w * t * q
}

/// Smooth and far from bilinear.
fn curved(w: f64, t: f64, q: f64) -> f64 {
    (w / 50.0).sin() * (t / 40.0).cos() + (1e4 * q).sqrt() + 2.0
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1.0)
}

/// Points inside the grid, between grid lines, in SI.
fn interior_points() -> Vec<(f64, f64, f64)> {
    let mut pts = vec![];
    for k in 0..37 {
        let n = 100.0 + (3200.0 - 100.0) * (k as f64 + 0.31) / 37.0;
        let c = 20.0 + 70.0 * ((k * 7 % 37) as f64 + 0.5) / 37.0;
        let l = 0.5 + 1.5 * ((k * 11 % 37) as f64 + 0.5) / 37.0;
        pts.push((si_speed(n), si_temp(c), si_flow(l)));
    }
    pts
}

#[test]
fn a_bilinear_function_is_reproduced_between_grid_points() {
    let table = sampled(
        &[],
        bilinear,
        |w, t, q| 2.0 * bilinear(w, t, q),
        |_, _, _| false,
    );
    for (w, t, q) in interior_points() {
        let out = table.evaluate(w, t, q);
        assert!(
            close(out.drag_torque_nm, bilinear(w, t, q), 1e-12),
            "{w} {t}"
        );
        assert!(close(out.power_loss_w, 2.0 * bilinear(w, t, q), 1e-12));
        assert!(!out.out_of_range);
    }
}

#[test]
fn a_trilinear_function_is_reproduced_with_a_flow_axis() {
    let table = sampled(&FLOWS_L_MIN, trilinear, trilinear, |_, _, _| false);
    for (w, t, q) in interior_points() {
        let out = table.evaluate(w, t, q);
        assert!(
            close(out.drag_torque_nm, trilinear(w, t, q), 1e-12),
            "{w} {t} {q}"
        );
        assert!(!out.out_of_range);
    }
}

/// The four-corner formula f = Σ f_ij · (1−x or x)(1−y or y), cell found by a linear scan.
fn four_corner(table: &DragTable, w: f64, t: f64) -> f64 {
    let ws: Vec<f64> = table.speeds_rpm.iter().map(|&n| si_speed(n)).collect();
    let ts: Vec<f64> = table.temperatures_c.iter().map(|&c| si_temp(c)).collect();
    let i = (0..ws.len() - 1).find(|&i| w < ws[i + 1]).unwrap();
    let j = (0..ts.len() - 1).find(|&j| t < ts[j + 1]).unwrap();
    let x = (w - ws[i]) / (ws[i + 1] - ws[i]);
    let y = (t - ts[j]) / (ts[j + 1] - ts[j]);
    let f = |a: usize, b: usize| table.torque_nm[b * ws.len() + a];
    f(i, j) * (1.0 - x) * (1.0 - y)
        + f(i + 1, j) * x * (1.0 - y)
        + f(i, j + 1) * (1.0 - x) * y
        + f(i + 1, j + 1) * x * y
}

#[test]
fn a_curved_function_is_interpolated_as_the_four_corner_formula_says() {
    let table = sampled(&[], curved, curved, |_, _, _| false);
    let mut differs_from_the_function = 0;
    for (w, t, q) in interior_points() {
        let out = table.evaluate(w, t, q);
        assert!(close(out.drag_torque_nm, four_corner(&table, w, t), 1e-12));
        if !close(out.drag_torque_nm, curved(w, t, 0.0), 1e-3) {
            differs_from_the_function += 1;
        }
    }
    // The test means something only where interpolation is not the function itself.
    assert!(
        differs_from_the_function > 30,
        "{differs_from_the_function}"
    );
}

#[test]
fn grid_points_are_exact() {
    let table = sampled(
        &FLOWS_L_MIN,
        curved,
        |w, t, q| curved(t, w, q),
        |s, t, f| (s + 2 * t + f) % 3 == 0,
    );
    for (i_t, &c) in TEMPS_C.iter().enumerate() {
        for (i_f, &l) in FLOWS_L_MIN.iter().enumerate() {
            for (i_s, &n) in SPEEDS_RPM.iter().enumerate() {
                let out = table.evaluate(si_speed(n), si_temp(c), si_flow(l));
                let k = table.index(i_s, i_t, i_f);
                assert_eq!(out.drag_torque_nm, table.torque_nm[k]);
                assert_eq!(out.power_loss_w, table.power_loss_w[k]);
                assert_eq!(out.in_contact, table.in_contact[k], "{i_s} {i_t} {i_f}");
                assert!(!out.out_of_range, "{n} rpm {c} °C {l} L/min");
            }
        }
    }
}

#[test]
fn contact_is_the_lower_corners_flag() {
    // Contact only at grid speed index 2 (700 rpm), every temperature.
    let table = sampled(&[], curved, curved, |s, _, _| s == 2);
    let at = |rpm: f64, c: f64| table.evaluate(si_speed(rpm), si_temp(c), 0.0).in_contact;
    assert!(!at(699.0, 30.0));
    assert!(at(700.0, 30.0));
    assert!(at(1499.0, 89.0));
    assert!(!at(1500.0, 30.0));
    // Clamped above the grid: the last point's flag.
    assert!(!at(5000.0, 30.0));
}

#[test]
fn outside_the_grid_inputs_are_clamped_and_flagged() {
    let table = sampled(&FLOWS_L_MIN, curved, trilinear, |s, _, _| s == 4);
    let (w_max, w_min) = (si_speed(3200.0), si_speed(100.0));
    let (t_min, t_max) = (si_temp(20.0), si_temp(90.0));
    let (q_min, q_max) = (si_flow(0.5), si_flow(2.0));
    let cases = [
        // (outside point, the edge point it clamps to)
        (
            (2.0 * w_max, si_temp(50.0), si_flow(1.0)),
            (w_max, si_temp(50.0), si_flow(1.0)),
        ),
        (
            (0.5 * w_min, si_temp(50.0), si_flow(1.0)),
            (w_min, si_temp(50.0), si_flow(1.0)),
        ),
        (
            (300.0, t_min - 15.0, si_flow(1.0)),
            (300.0, t_min, si_flow(1.0)),
        ),
        (
            (300.0, t_max + 1.0, si_flow(1.0)),
            (300.0, t_max, si_flow(1.0)),
        ),
        ((300.0, si_temp(50.0), 0.0), (300.0, si_temp(50.0), q_min)),
        ((300.0, si_temp(50.0), 1.0), (300.0, si_temp(50.0), q_max)),
        ((1e9, 1e9, 1e9), (w_max, t_max, q_max)),
    ];
    for (outside, edge) in cases {
        let out = table.evaluate(outside.0, outside.1, outside.2);
        let at_edge = table.evaluate(edge.0, edge.1, edge.2);
        assert!(out.out_of_range, "{outside:?}");
        assert!(!at_edge.out_of_range, "{edge:?}");
        assert_eq!(out.drag_torque_nm, at_edge.drag_torque_nm, "{outside:?}");
        assert_eq!(out.power_loss_w, at_edge.power_loss_w);
        assert_eq!(out.in_contact, at_edge.in_contact);
    }
    assert!(table.evaluate(f64::NAN, t_min, q_min).out_of_range);
    assert!(table.evaluate(w_min, f64::NAN, q_min).out_of_range);
}

#[test]
fn without_a_flow_axis_the_flow_input_is_ignored() {
    let table = sampled(&[], curved, curved, |_, _, _| false);
    let a = table.evaluate(300.0, si_temp(50.0), 0.0);
    let b = table.evaluate(300.0, si_temp(50.0), 7.0);
    assert_eq!(a, b);
    assert!(!a.out_of_range);
}

#[test]
fn the_torque_is_odd_and_the_power_loss_even_in_the_speed() {
    let table = sampled(&FLOWS_L_MIN, curved, trilinear, |s, _, _| s >= 3);
    for (w, t, q) in interior_points().into_iter().chain([
        (1e5, si_temp(50.0), si_flow(1.0)),
        (1.0, si_temp(50.0), si_flow(1.0)),
    ]) {
        let pos = table.evaluate(w, t, q);
        let neg = table.evaluate(-w, t, q);
        assert_eq!(neg.drag_torque_nm, -pos.drag_torque_nm);
        assert_eq!(neg.power_loss_w, pos.power_loss_w);
        assert_eq!(neg.in_contact, pos.in_contact);
        assert_eq!(neg.out_of_range, pos.out_of_range);
        assert!(pos.drag_torque_nm > 0.0);
    }
    // At rest oddness forces zero torque (the grid itself starts at 100 rpm).
    let rest = table.evaluate(0.0, si_temp(50.0), si_flow(1.0));
    assert_eq!((rest.drag_torque_nm, rest.power_loss_w), (0.0, 0.0));
    assert!(rest.out_of_range);
}

#[test]
fn one_temperature_is_a_one_dimensional_table() {
    let mut table = sampled(&[], curved, curved, |_, _, _| false);
    let n_s = SPEEDS_RPM.len();
    table.temperatures_c.truncate(1);
    table.torque_nm.truncate(n_s);
    table.power_loss_w.truncate(n_s);
    table.in_contact.truncate(n_s);
    table.validate().unwrap();
    let (w0, w1) = (si_speed(250.0), si_speed(700.0));
    let w = 0.25 * w0 + 0.75 * w1;
    let expected = 0.25 * table.torque_nm[1] + 0.75 * table.torque_nm[2];
    let on = table.evaluate(w, si_temp(20.0), 0.0);
    assert!(close(on.drag_torque_nm, expected, 1e-12));
    assert!(!on.out_of_range);
    let off = table.evaluate(w, si_temp(60.0), 0.0);
    assert_eq!(off.drag_torque_nm, on.drag_torque_nm);
    assert!(off.out_of_range);
}

#[test]
fn validation_names_what_is_wrong() {
    let good = sampled(&FLOWS_L_MIN, curved, curved, |_, _, _| false);
    let broken = |f: &dyn Fn(&mut DragTable)| {
        let mut t = good.clone();
        f(&mut t);
        t.validate().unwrap_err()
    };
    assert_eq!(
        broken(&|t| t.speeds_rpm.clear()),
        TableError::Empty {
            field: "speeds_rpm"
        }
    );
    assert_eq!(
        broken(&|t| t.temperatures_c[2] = 45.5),
        TableError::NotIncreasing {
            field: "temperatures_c",
            index: 2
        }
    );
    assert_eq!(
        broken(&|t| t.flows_l_min[0] = f64::NAN),
        TableError::NonFinite {
            field: "flows_l_min",
            index: 0
        }
    );
    assert_eq!(
        broken(&|t| t.speeds_rpm[0] = 0.0),
        TableError::NotPositive {
            field: "speeds_rpm",
            index: 0
        }
    );
    assert_eq!(
        broken(&|t| {
            t.power_loss_w.pop();
        }),
        TableError::Size {
            field: "power_loss_w",
            expected: 30,
            actual: 29
        }
    );
    assert_eq!(
        broken(&|t| t.torque_nm[7] = f64::INFINITY),
        TableError::NonFinite {
            field: "torque_nm",
            index: 7
        }
    );
    let e = broken(&|t| t.in_contact.push(true));
    assert_eq!(
        e.to_string(),
        "in_contact: has 31 values, the axes give 30 grid points"
    );
    assert_eq!(
        broken(&|t| t.speeds_rpm.swap(1, 2)).to_string(),
        "speeds_rpm[2]: must be greater than the value before it"
    );
}
