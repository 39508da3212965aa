//! The drag-torque curve of a sweep.

use plotters::prelude::*;

use super::{err, finite, line, render, Frame};
use crate::report::{PointRecord, SummaryRecord};

/// The drag-torque curve of a sweep: total, viscous and collision torque against speed, the
/// contact bands shaded, the first-contact speed n_c and the sustained rubbing speed marked
/// (docs/model.md §5.3 step 4). An empty point list gives an empty, labelled chart.
pub fn curve_svg(
    points: &[PointRecord],
    summary: &SummaryRecord,
    title: &str,
) -> Result<String, String> {
    let x0 = points.first().map_or(0.0, |p| finite(p.speed_rpm));
    let mut x1 = points.last().map_or(1.0, |p| finite(p.speed_rpm));
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let y1 = points
        .iter()
        .flat_map(|p| {
            [
                p.torque_total_nm,
                p.torque_viscous_nm,
                p.torque_collision_nm,
            ]
        })
        .map(finite)
        .fold(0.0_f64, f64::max)
        .max(1e-6)
        * 1.08;
    let frame = Frame::against_speed(
        title,
        (x0, x1),
        (0.0, y1),
        "drag torque [N·m]",
        SeriesLabelPosition::UpperRight,
    );
    render(frame, |chart, _| {
        // Contact bands behind the curves; a band a few rpm wide still gets a visible sliver.
        let band_fill = RGBColor(255, 170, 170).mix(0.45);
        let min_width = (x1 - x0) / 300.0;
        if !summary.contact_bands.is_empty() {
            let bands = summary
                .contact_bands
                .iter()
                .filter(|b| b.from_rpm.is_finite() && b.to_rpm.is_finite())
                .map(|b| {
                    let to = b.to_rpm.max(b.from_rpm + min_width);
                    Rectangle::new([(b.from_rpm, 0.0), (to, y1)], band_fill.filled())
                });
            chart
                .draw_series(bands)
                .map_err(|e| err(&e))?
                .label("contact bands")
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 18, y + 5)], band_fill.filled())
                });
        }
        type Column = fn(&PointRecord) -> f64;
        let series: [(&str, RGBColor, Column); 3] = [
            ("total", BLACK, |p| p.torque_total_nm),
            ("viscous", BLUE, |p| p.torque_viscous_nm),
            ("collision (mean)", RGBColor(200, 120, 0), |p| {
                p.torque_collision_nm
            }),
        ];
        for (label, colour, f) in series {
            let pts = points.iter().map(|p| (finite(p.speed_rpm), finite(f(p))));
            line(chart, pts, colour, 2, label.into())?;
        }
        let marks = [
            (summary.critical_rubbing_rpm, "first contact n_c", RED),
            (
                summary.sustained_rubbing_rpm,
                "sustained rubbing",
                RGBColor(130, 0, 130),
            ),
        ];
        for (speed, name, colour) in marks {
            if let Some(rpm) = speed.filter(|v| v.is_finite()) {
                line(
                    chart,
                    [(rpm, 0.0), (rpm, y1)],
                    colour,
                    1,
                    format!("{name} = {rpm:.0} rpm"),
                )?;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{ContactBandRecord, RubSolverCounts};

    #[test]
    fn the_curve_renders_with_bands_and_both_rubbing_speeds() {
        let summary = SummaryRecord {
            peak_low_speed_torque_nm: 1.0,
            peak_low_speed_rpm: 500.0,
            critical_rubbing_rpm: Some(150.0),
            sustained_rubbing_rpm: Some(300.0),
            contact_bands: vec![
                ContactBandRecord {
                    from_rpm: 150.0,
                    to_rpm: 160.0,
                },
                ContactBandRecord {
                    from_rpm: 300.0,
                    to_rpm: 400.0,
                },
            ],
            torque_at_max_speed_nm: 0.5,
            mean_power_loss_w: 10.0,
            contact_area_coefficient: 0.8,
            rub_solver_counts: RubSolverCounts::default(),
        };
        let pts: Vec<PointRecord> = [100.0, 200.0, 400.0]
            .iter()
            .map(|&s| PointRecord {
                torque_total_nm: s / 100.0,
                torque_viscous_nm: s / 200.0,
                torque_collision_nm: 0.1,
                torque_collision_peak_nm: 0.2,
                rupture_radius_mm: 100.0,
                ..PointRecord::zero_at(s)
            })
            .collect();
        let svg = curve_svg(&pts, &summary, "test").unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..40.min(svg.len())]);
        assert!(svg.contains("first contact n_c = 150 rpm"));
        assert!(svg.contains("sustained rubbing = 300 rpm"));
        // One shaded rectangle per band besides the legend's.
        let shaded = svg.matches(r##"fill="#FFAAAA""##).count();
        assert!(shaded >= 2, "{shaded} shaded rectangles");
        assert!(curve_svg(&[], &summary, "empty").is_ok());
    }
}
