//! The sweep curve as CSV: [`super::CSV_HEADER`] and one row per speed point.
//!
//! Numbers are written with Rust's shortest round-trip formatting, so parsing a cell gives back
//! exactly the stored `f64`.

use std::fmt::Write;

use super::{PointRecord, CSV_HEADER};

/// Writes one CSV row (no line terminator).
pub fn write_row(out: &mut String, p: &PointRecord) {
    for (i, v) in p.values().iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        if i == 13 {
            // `contact` is an integer flag.
            let _ = write!(out, "{}", p.contact);
        } else {
            let _ = write!(out, "{v}");
        }
    }
    out.push(',');
    out.push_str(p.rub_solver.as_str());
}

/// The whole curve: header plus rows, each line ended by `\n`.
pub fn to_csv(points: &[PointRecord]) -> String {
    let mut out = String::with_capacity(64 * (points.len() + 1) * 4);
    out.push_str(CSV_HEADER);
    out.push('\n');
    for p in points {
        write_row(&mut out, p);
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::RubSolverUsed;

    fn point(speed: f64) -> PointRecord {
        PointRecord {
            speed_rpm: speed,
            torque_total_nm: 1.0 / 3.0,
            torque_viscous_nm: 0.25,
            torque_film_nm: 0.125,
            torque_two_phase_nm: 0.125,
            torque_collision_nm: 0.0,
            torque_collision_peak_nm: 0.0,
            power_loss_w: 12.5,
            rupture_radius_mm: 99.5,
            inlet_pressure_pa: 1e5,
            air_fraction_outer: 0.1,
            rim_approach_um: 150.0,
            stability_margin_per_s: -3.5,
            contact: 1,
            k_zz_n_m: 1e6,
            c_zz_n_s_m: 2e3,
            k_aa_nm_rad: 3e2,
            c_aa_nm_s_rad: 4.0,
            rub_solver: RubSolverUsed::SteadyWhirl,
        }
    }

    #[test]
    fn header_and_rows_round_trip() {
        let pts = [point(100.0), point(200.0)];
        let csv = to_csv(&pts);
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some(CSV_HEADER));
        let row: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(row.len(), 19);
        assert_eq!(row[18], "steady_whirl");
        let cells: Vec<f64> = row[..18].iter().map(|c| c.parse().unwrap()).collect();
        assert_eq!(cells, pts[0].values());
        assert_eq!(csv.lines().count(), 3);
        assert!(csv.lines().nth(1).unwrap().contains(",1,"));
    }
}
