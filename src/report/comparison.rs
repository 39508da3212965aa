//! A comparison of stored sweeps (issue 22): their curves on the speeds every one of them was
//! swept at, the summary of each, and % differences against the first, as JSON, CSV and SVG.
//!
//! The curves are aligned on the *common* speeds: a speed is kept when every sweep has a point
//! there (equal to 1e-9 relative, so a range's 500 rpm and a list's 500 rpm are one speed).
//! The summaries are each sweep's own, over all of its speeds, as stored.

use std::fmt::Write;

use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::{PointRecord, SummaryRecord, SweepReport};
use crate::schema::Preset;

/// Fewest and most sweeps one comparison takes.
pub const COMPARED_SWEEPS: (usize, usize) = (2, 8);

/// A succeeded sweep as the store holds it.
#[derive(Debug, Clone)]
pub struct StoredSweep {
    pub id: String,
    pub design_id: Option<String>,
    pub preset: Option<Preset>,
    pub report: SweepReport,
}

/// % differences of one sweep against the first: 100·(this − first)/first; null where the
/// first is 0 or either side has no value (a rubbing speed of a sweep that never rubs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DifferencePct {
    pub peak_low_speed_torque: Option<f64>,
    pub torque_at_max_speed: Option<f64>,
    pub mean_power_loss: Option<f64>,
    pub critical_rubbing_speed: Option<f64>,
    pub sustained_rubbing_speed: Option<f64>,
    /// Of the total torque at each of the common speeds, in their order.
    pub torque_total: Vec<Option<f64>>,
}

/// One compared sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ComparedSweep {
    /// The sweep's (job's) id.
    pub id: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_id: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    /// The sweep's stored summary (over all of its speeds).
    pub summary: SummaryRecord,
    /// The sweep's stored points at the common speeds, in ascending speed.
    pub points: Vec<PointRecord>,
    /// Against the first sweep (all 0 or null for the first itself).
    pub difference_pct: DifferencePct,
}

/// The answer of `POST /v1/comparisons`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Comparison {
    /// The speeds every sweep has a point at, ascending [rpm].
    pub speeds_rpm: Vec<f64>,
    /// In the order of the request; the first is the reference of the differences.
    pub sweeps: Vec<ComparedSweep>,
}

/// The CSV header of a comparison: one row per sweep and common speed.
pub const COMPARISON_CSV_HEADER: &str = "sweep,sweep_id,speed_rpm,torque_total_nm,torque_viscous_nm,torque_collision_nm,power_loss_w,contact,torque_total_difference_pct";

fn same_speed(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

fn pct(value: f64, first: f64) -> Option<f64> {
    let d = 100.0 * (value - first) / first;
    (first != 0.0 && d.is_finite()).then_some(d)
}

fn pct_of(value: Option<f64>, first: Option<f64>) -> Option<f64> {
    pct(value?, first?)
}

/// The speeds of the first sweep that every other sweep has too (each sweep's points are in
/// ascending speed).
fn common_speeds(sweeps: &[StoredSweep]) -> Vec<f64> {
    let Some((first, others)) = sweeps.split_first() else {
        return Vec::new();
    };
    first
        .report
        .points
        .iter()
        .map(|p| p.speed_rpm)
        .filter(|&n| {
            others
                .iter()
                .all(|s| s.report.points.iter().any(|p| same_speed(p.speed_rpm, n)))
        })
        .collect()
}

impl Comparison {
    /// The comparison of `sweeps` (the first the reference); `None` when they share no speed.
    pub fn new(sweeps: Vec<StoredSweep>) -> Option<Self> {
        let speeds = common_speeds(&sweeps);
        if speeds.is_empty() {
            return None;
        }
        let aligned: Vec<Vec<PointRecord>> = sweeps
            .iter()
            .map(|s| {
                speeds
                    .iter()
                    .filter_map(|&n| {
                        s.report
                            .points
                            .iter()
                            .find(|p| same_speed(p.speed_rpm, n))
                            .copied()
                    })
                    .collect()
            })
            .collect();
        let first = sweeps[0].report.summary.clone();
        let first_points = aligned[0].clone();
        let entries = sweeps
            .into_iter()
            .zip(aligned)
            .map(|(s, points)| {
                let m = &s.report.summary;
                let difference_pct = DifferencePct {
                    peak_low_speed_torque: pct(
                        m.peak_low_speed_torque_nm,
                        first.peak_low_speed_torque_nm,
                    ),
                    torque_at_max_speed: pct(
                        m.torque_at_max_speed_nm,
                        first.torque_at_max_speed_nm,
                    ),
                    mean_power_loss: pct(m.mean_power_loss_w, first.mean_power_loss_w),
                    critical_rubbing_speed: pct_of(
                        m.critical_rubbing_rpm,
                        first.critical_rubbing_rpm,
                    ),
                    sustained_rubbing_speed: pct_of(
                        m.sustained_rubbing_rpm,
                        first.sustained_rubbing_rpm,
                    ),
                    torque_total: points
                        .iter()
                        .zip(&first_points)
                        .map(|(p, f)| pct(p.torque_total_nm, f.torque_total_nm))
                        .collect(),
                };
                ComparedSweep {
                    id: s.id,
                    design_id: s.design_id,
                    preset: s.preset,
                    summary: s.report.summary,
                    points,
                    difference_pct,
                }
            })
            .collect();
        Some(Comparison {
            speeds_rpm: speeds,
            sweeps: entries,
        })
    }

    /// [`COMPARISON_CSV_HEADER`] and one row per sweep (its index in the request) and common
    /// speed, numbers in shortest round-trip form (a cell parses back to the JSON's value), an
    /// empty cell for a null difference.
    pub fn to_csv(&self) -> String {
        let mut out = String::from(COMPARISON_CSV_HEADER);
        out.push('\n');
        for (k, s) in self.sweeps.iter().enumerate() {
            for (p, d) in s.points.iter().zip(&s.difference_pct.torque_total) {
                let _ = write!(
                    out,
                    "{k},{},{},{},{},{},{},{},",
                    s.id,
                    p.speed_rpm,
                    p.torque_total_nm,
                    p.torque_viscous_nm,
                    p.torque_collision_nm,
                    p.power_loss_w,
                    p.contact
                );
                if let Some(d) = d {
                    let _ = write!(out, "{d}");
                }
                out.push('\n');
            }
        }
        out
    }

    /// Total drag torque against speed of every compared sweep at the common speeds, one
    /// colour each, the legend naming each by its index and the end of its id.
    pub fn to_svg(&self) -> Result<String, String> {
        const COLOURS: [RGBColor; 8] = [
            RGBColor(31, 78, 140),
            RGBColor(214, 39, 40),
            RGBColor(44, 160, 44),
            RGBColor(255, 127, 14),
            RGBColor(148, 103, 189),
            RGBColor(140, 86, 75),
            RGBColor(23, 190, 207),
            RGBColor(80, 80, 80),
        ];
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        let x0 = self.speeds_rpm.first().copied().map_or(0.0, finite);
        let x1 = self.speeds_rpm.last().copied().map_or(1.0, finite);
        let x1 = if x1 > x0 { x1 } else { x0 + 1.0 };
        let y1 = self
            .sweeps
            .iter()
            .flat_map(|s| s.points.iter().map(|p| finite(p.torque_total_nm)))
            .fold(0.0_f64, f64::max)
            .max(1e-6)
            * 1.08;
        let err = |e: &dyn std::fmt::Display| e.to_string();
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, (900, 540)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| err(&e))?;
            let title = format!("Total drag torque of {} sweeps", self.sweeps.len());
            let mut chart = ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 20))
                .margin(16)
                .x_label_area_size(44)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, 0.0..y1)
                .map_err(|e| err(&e))?;
            chart
                .configure_mesh()
                .x_desc("friction plate speed [rpm]")
                .y_desc("total drag torque [N·m]")
                .draw()
                .map_err(|e| err(&e))?;
            for (k, s) in self.sweeps.iter().enumerate() {
                let colour = COLOURS[k % COLOURS.len()];
                let tail = &s.id[s.id.len().saturating_sub(8)..];
                let points = s
                    .points
                    .iter()
                    .map(|p| (finite(p.speed_rpm), finite(p.torque_total_nm)));
                chart
                    .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                    .map_err(|e| err(&e))?
                    .label(format!("{k}: sweep …{tail}"))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|e| err(&e))?;
            root.present().map_err(|e| err(&e))?;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(speed_rpm: f64, torque_total_nm: f64) -> PointRecord {
        PointRecord {
            torque_total_nm,
            torque_viscous_nm: torque_total_nm,
            power_loss_w: 1.0,
            rupture_radius_mm: 100.0,
            ..PointRecord::zero_at(speed_rpm)
        }
    }

    fn sweep(id: &str, points: &[(f64, f64)], rubbing: Option<f64>) -> StoredSweep {
        StoredSweep {
            id: id.into(),
            design_id: None,
            preset: None,
            report: SweepReport {
                summary: SummaryRecord {
                    peak_low_speed_torque_nm: points[0].1,
                    peak_low_speed_rpm: points[0].0,
                    critical_rubbing_rpm: rubbing,
                    sustained_rubbing_rpm: None,
                    contact_bands: vec![],
                    torque_at_max_speed_nm: points[points.len() - 1].1,
                    mean_power_loss_w: 1.0,
                    contact_area_coefficient: 1.0,
                    rub_solver_counts: Default::default(),
                },
                points: points.iter().map(|&(n, t)| point(n, t)).collect(),
            },
        }
    }

    #[test]
    fn curves_are_aligned_on_the_common_speeds_and_differ_from_the_first() {
        let a = sweep(
            "a",
            &[(100.0, 2.0), (200.0, 4.0), (300.0, 5.0)],
            Some(250.0),
        );
        // 300 + 1e-12 rpm is 300 rpm within the 1e-9 relative tolerance.
        let b = sweep("b", &[(200.0, 5.0), (300.0 + 1e-12, 4.0)], None);
        let c = Comparison::new(vec![a, b]).unwrap();
        assert_eq!(c.speeds_rpm, [200.0, 300.0]);
        assert_eq!(c.sweeps[1].points.len(), 2);
        let d = &c.sweeps[1].difference_pct;
        assert_eq!(d.torque_total, [Some(25.0), Some(-20.0)]);
        assert_eq!(d.peak_low_speed_torque, Some(150.0));
        assert_eq!(d.critical_rubbing_speed, None);
        assert_eq!(
            c.sweeps[0].difference_pct.torque_total,
            [Some(0.0), Some(0.0)]
        );
    }

    #[test]
    fn sweeps_without_a_common_speed_do_not_compare() {
        let a = sweep("a", &[(100.0, 2.0)], None);
        let b = sweep("b", &[(200.0, 2.0)], None);
        assert!(Comparison::new(vec![a, b]).is_none());
    }

    #[test]
    fn csv_and_svg_carry_every_curve() {
        let a = sweep("a", &[(100.0, 0.0), (200.0, 4.0)], None);
        let b = sweep("b", &[(100.0, 1.0), (200.0, 3.0)], None);
        let c = Comparison::new(vec![a, b]).unwrap();
        let csv = c.to_csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], COMPARISON_CSV_HEADER);
        assert_eq!(lines.len(), 5);
        // A first torque of 0 has no % difference: an empty last cell.
        assert_eq!(lines[3], "1,b,100,1,1,0,1,0,");
        assert_eq!(lines[4], "1,b,200,3,3,0,1,0,-25");
        let svg = c.to_svg().unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("1: sweep …b"));
    }
}
