//! The drag-torque curve as SVG (plotters): total, viscous and collision torque against speed,
//! the contact bands shaded, the critical rubbing speed n_c (first contact) and the sustained
//! rubbing speed marked (MODEL.md §5.3 step 4).

use plotters::prelude::*;

use super::{PointRecord, SummaryRecord};

/// Renders the curve. An empty point list gives an empty, labelled chart.
pub fn to_svg(
    points: &[PointRecord],
    summary: &SummaryRecord,
    title: &str,
) -> Result<String, String> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (900, 540)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        let x_min = points.first().map_or(0.0, |p| finite(p.speed_rpm));
        let mut x_max = points.last().map_or(1.0, |p| finite(p.speed_rpm));
        if x_max <= x_min {
            x_max = x_min + 1.0;
        }
        let y_max = points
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
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x_min..x_max, 0.0..y_max)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("friction plate speed [rpm]")
            .y_desc("drag torque [N·m]")
            .draw()
            .map_err(|e| e.to_string())?;
        // Contact bands behind the curves; a band a few rpm wide still gets a visible sliver.
        let band_fill = RGBColor(255, 170, 170).mix(0.45);
        let min_width = (x_max - x_min) / 300.0;
        let bands = summary
            .contact_bands
            .iter()
            .filter(|b| b.from_rpm.is_finite() && b.to_rpm.is_finite())
            .map(|b| {
                let to = b.to_rpm.max(b.from_rpm + min_width);
                Rectangle::new([(b.from_rpm, 0.0), (to, y_max)], band_fill.filled())
            });
        if !summary.contact_bands.is_empty() {
            chart
                .draw_series(bands)
                .map_err(|e| e.to_string())?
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
        for (label, color, f) in series {
            chart
                .draw_series(LineSeries::new(
                    points.iter().map(|p| (finite(p.speed_rpm), finite(f(p)))),
                    color.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        let marks = [
            (summary.critical_rubbing_rpm, "first contact n_c", RED),
            (
                summary.sustained_rubbing_rpm,
                "sustained rubbing",
                RGBColor(130, 0, 130),
            ),
        ];
        for (speed, name, color) in marks {
            let Some(rpm) = speed.filter(|v| v.is_finite()) else {
                continue;
            };
            chart
                .draw_series(LineSeries::new(
                    [(rpm, 0.0), (rpm, y_max)],
                    color.stroke_width(1),
                ))
                .map_err(|e| e.to_string())?
                .label(format!("{name} = {rpm:.0} rpm"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(1))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{ContactBandRecord, RubSolverUsed};

    #[test]
    fn renders_an_svg_document() {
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
        };
        let pts: Vec<PointRecord> = [100.0, 200.0, 400.0]
            .iter()
            .map(|&s| PointRecord {
                speed_rpm: s,
                torque_total_nm: s / 100.0,
                torque_viscous_nm: s / 200.0,
                torque_film_nm: 0.0,
                torque_two_phase_nm: 0.0,
                torque_collision_nm: 0.1,
                torque_collision_peak_nm: 0.2,
                power_loss_w: 0.0,
                rupture_radius_mm: 100.0,
                inlet_pressure_pa: 0.0,
                air_fraction_outer: 0.0,
                rim_approach_um: 0.0,
                stability_margin_per_s: 0.0,
                contact: 0,
                k_zz_n_m: 0.0,
                c_zz_n_s_m: 0.0,
                k_aa_nm_rad: 0.0,
                c_aa_nm_s_rad: 0.0,
                rub_solver: RubSolverUsed::None,
            })
            .collect();
        let svg = to_svg(&pts, &summary, "test").unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..40.min(svg.len())]);
        assert!(svg.contains("first contact n_c = 150 rpm"));
        assert!(svg.contains("sustained rubbing = 300 rpm"));
        // One shaded rectangle per band besides the legend's.
        let shaded = svg.matches(r##"fill="#FFAAAA""##).count();
        assert!(shaded >= 2, "{shaded} shaded rectangles");
        assert!(to_svg(&[], &summary, "empty").is_ok());
    }
}
