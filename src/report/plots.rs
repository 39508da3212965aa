//! The SVG charts of the service (plotters), drawn in one frame: the drag-torque curve of a
//! sweep, the Pareto front of an optimisation and its comparison curves, and a calibration's
//! fitted curves against its measurements.
//!
//! [`Frame`] holds what every chart shares — size, title, axes and their ranges, the legend's
//! corner — and [`render`] draws it and hands the chart to a closure for the series.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use wetclutch_calibrate::CalibrationResult;
use wetclutch_groove::{ComparisonEntry, DesignMetrics, Objective, OptimizationResult};

use super::{PointRecord, SummaryRecord};

/// A chart of the service's plots.
pub(crate) type Chart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// What every chart shares.
struct Frame<'t> {
    size: (u32, u32),
    title: &'t str,
    x: (f64, f64),
    y: (f64, f64),
    x_desc: String,
    y_desc: String,
    legend: SeriesLabelPosition,
    /// Width of a panel right of the chart (a colour bar); 0 for none.
    side_panel: u32,
}

fn err(e: &dyn std::fmt::Display) -> String {
    e.to_string()
}

/// Draws `frame`, lets `series` draw into the chart (and the side panel, if any), then the
/// legend; returns the SVG document.
fn render(
    frame: Frame,
    series: impl FnOnce(&mut Chart, &DrawingArea<SVGBackend, Shift>) -> Result<(), String>,
) -> Result<String, String> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, frame.size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let (plot, side) = root.split_horizontally(frame.size.0 - frame.side_panel);
        let mut chart = ChartBuilder::on(&plot)
            .caption(frame.title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(frame.x.0..frame.x.1, frame.y.0..frame.y.1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(frame.x_desc)
            .y_desc(frame.y_desc)
            .draw()
            .map_err(|e| err(&e))?;
        series(&mut chart, &side)?;
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(frame.legend)
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(out)
}

/// A line series with its legend entry.
fn line(
    chart: &mut Chart,
    points: impl IntoIterator<Item = (f64, f64)>,
    colour: RGBColor,
    width: u32,
    label: String,
) -> Result<(), String> {
    chart
        .draw_series(LineSeries::new(points, colour.stroke_width(width)))
        .map_err(|e| err(&e))?
        .label(label)
        .legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(width))
        });
    Ok(())
}

/// Replaces a non-finite value by 0, so that a broken value cannot break a plot.
fn finite(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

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
    let frame = Frame {
        size: (900, 540),
        title,
        x: (x0, x1),
        y: (0.0, y1),
        x_desc: "friction plate speed [rpm]".into(),
        y_desc: "drag torque [N·m]".into(),
        legend: SeriesLabelPosition::UpperRight,
        side_panel: 0,
    };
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

/// A short label of an objective.
fn label(o: Objective) -> &'static str {
    match o {
        Objective::PeakLowSpeedTorque => "T_s",
        Objective::TorqueHigh => "T_high",
        Objective::MeanPowerLoss => "mean power loss",
        Objective::CriticalRubbingSpeed => "n_c",
    }
}

/// The Pareto chart's title for these objectives.
pub fn pareto_title(objectives: &[Objective]) -> String {
    match objectives {
        [a, b, c] => format!(
            "Pareto front: {} against {}, coloured by {}",
            label(*a),
            label(*b),
            label(*c)
        ),
        [a, b, ..] => format!("Pareto front: {} against {}", label(*a), label(*b)),
        _ => "Pareto front".to_string(),
    }
}

/// An axis title: what the objective is, and its unit.
fn axis_title(o: Objective) -> String {
    let what = match o {
        Objective::PeakLowSpeedTorque => "T_s, peak low-speed viscous torque",
        Objective::TorqueHigh => "T_high, total torque at max speed",
        Objective::MeanPowerLoss => "mean power loss",
        Objective::CriticalRubbingSpeed => "n_c, first-contact speed (higher is better)",
    };
    format!("{what} [{}]", o.unit())
}

/// A colour on a perceptually ordered blue → yellow scale (viridis' ends and middle).
fn scale_colour(t: f64) -> RGBColor {
    let stops = [
        (68.0, 1.0, 84.0),
        (33.0, 145.0, 140.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * 2.0;
    let (i, f) = if t >= 2.0 {
        (1, 1.0)
    } else {
        (t as usize, t.fract())
    };
    let (a, b) = (stops[i], stops[i + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A design's objectives in their units, in the run's order.
fn plotted(r: &OptimizationResult, m: &DesignMetrics) -> Vec<f64> {
    r.objectives
        .iter()
        .map(|o| o.value(m, r.settings.max_rpm))
        .collect()
}

/// The final front of the first two objectives, zoomed on the front (with the feasible
/// samples that fall in the window): `radial` and `spiral70` are drawn where they are when
/// they fall in the window, and otherwise as arrows at its edge pointing at them, with their
/// values in the legend. With three objectives the front's colour is the third, with a colour
/// bar.
pub fn pareto_svg(r: &OptimizationResult, title: &str) -> Result<String, String> {
    let last = r.final_stage();
    let front: Vec<Vec<f64>> = last
        .pareto
        .iter()
        .filter_map(|p| p.design.metrics.as_ref().map(|m| plotted(r, m)))
        .collect();
    let knee = r.knee.design.metrics.as_ref().map(|m| plotted(r, m));
    let samples: Vec<Vec<f64>> = last
        .samples
        .iter()
        .filter(|s| s.feasible())
        .filter_map(|s| s.metrics.as_ref().map(|m| plotted(r, m)))
        .collect();
    let baseline = |name: &str| {
        r.comparison
            .iter()
            .find(|c| c.label == name)
            .map(|c| plotted(r, &c.metrics))
    };
    // The window: the front and the knee, padded; a single point gets a window of its own size.
    let focus: Vec<&Vec<f64>> = front.iter().chain(knee.iter()).collect();
    let span = |k: usize| {
        let lo = focus.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
        let hi = focus.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
        if !(lo.is_finite() && hi.is_finite()) {
            return (0.0, 1.0);
        }
        let pad = ((hi - lo) * 0.15).max(hi.abs() * 0.05).max(1e-6);
        (lo - pad, hi + pad)
    };
    let (x, y) = (span(0), span(1));
    let inside = |p: &[f64]| (x.0..=x.1).contains(&p[0]) && (y.0..=y.1).contains(&p[1]);
    let third = if r.objectives.len() == 3 {
        colour_range(front.iter().map(|p| p[2]))
    } else {
        None
    };
    let frame = Frame {
        size: (960, 600),
        title,
        x,
        y,
        x_desc: axis_title(r.objectives[0]),
        y_desc: axis_title(r.objectives[1]),
        legend: SeriesLabelPosition::UpperRight,
        side_panel: if third.is_some() { 100 } else { 0 },
    };
    render(frame, |chart, side| {
        let grey = RGBColor(170, 170, 170);
        chart
            .draw_series(
                samples
                    .iter()
                    .filter(|p| inside(p))
                    .map(|p| Circle::new((p[0], p[1]), 2, grey.filled())),
            )
            .map_err(|e| err(&e))?
            .label(format!("feasible samples ({})", last.name))
            .legend(move |(x, y)| Circle::new((x + 9, y), 2, grey.filled()));
        let colour = |p: &[f64]| match third {
            Some((lo, hi)) => scale_colour((p[2] - lo) / (hi - lo)),
            None => BLUE,
        };
        chart
            .draw_series(
                front
                    .iter()
                    .map(|p| Circle::new((p[0], p[1]), 5, colour(p).filled())),
            )
            .map_err(|e| err(&e))?
            .label(format!("verified Pareto front ({} designs)", front.len()))
            .legend(|(x, y)| Circle::new((x + 9, y), 4, BLUE.filled()));
        let units = [r.objectives[0].unit(), r.objectives[1].unit()];
        for (name, colour) in [("radial", BLACK), ("spiral70", RGBColor(0, 140, 0))] {
            let Some(p) = baseline(name) else { continue };
            if inside(&p) {
                chart
                    .draw_series(std::iter::once(TriangleMarker::new(
                        (p[0], p[1]),
                        8,
                        colour.filled(),
                    )))
                    .map_err(|e| err(&e))?
                    .label(name)
                    .legend(move |(x, y)| TriangleMarker::new((x + 9, y), 6, colour.filled()));
                continue;
            }
            // An arrow from inside the window to its edge, in the baseline's direction.
            let centre = ((x.0 + x.1) / 2.0, (y.0 + y.1) / 2.0);
            let (dx, dy) = (
                (p[0] - centre.0) / (x.1 - x.0),
                (p[1] - centre.1) / (y.1 - y.0),
            );
            let reach = 0.47 / dx.abs().max(dy.abs()).max(1e-12);
            let at = |f: f64| {
                (
                    centre.0 + dx * reach * f * (x.1 - x.0),
                    centre.1 + dy * reach * f * (y.1 - y.0),
                )
            };
            let (tail, tip) = (at(0.8), at(1.0));
            line(
                chart,
                [tail, tip],
                colour,
                2,
                format!(
                    "{name} at ({:.3} {}, {:.3} {}), outside: arrow",
                    p[0], units[0], p[1], units[1]
                ),
            )?;
            chart
                .draw_series(std::iter::once(TriangleMarker::new(
                    tip,
                    6,
                    colour.filled(),
                )))
                .map_err(|e| err(&e))?;
            chart
                .draw_series(std::iter::once(Text::new(
                    name.to_string(),
                    tail,
                    ("sans-serif", 14).into_font().color(&colour),
                )))
                .map_err(|e| err(&e))?;
        }
        if let Some(k) = &knee {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (k[0], k[1]),
                    9,
                    RED.stroke_width(3),
                )))
                .map_err(|e| err(&e))?
                .label("knee")
                .legend(|(x, y)| Circle::new((x + 9, y), 6, RED.stroke_width(2)));
        }
        if let Some((lo, hi)) = third {
            colour_bar(side, r.objectives[2], lo, hi)?;
        }
        Ok(())
    })
}

/// The range the colour scale of the third objective spans: that of the front's values, one
/// unit wide for a single value, and none for an empty front (nothing to colour; an infinite
/// range would also send the plotting library's axis into an endless loop).
fn colour_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return None;
    }
    Some((lo, if hi > lo { hi } else { lo + 1.0 }))
}

/// A vertical colour bar of the third objective from `lo` to `hi`, with its unit.
fn colour_bar(
    area: &DrawingArea<SVGBackend, Shift>,
    o: Objective,
    lo: f64,
    hi: f64,
) -> Result<(), String> {
    let mut bar = ChartBuilder::on(area)
        .margin_top(60)
        .margin_bottom(60)
        .margin_right(8)
        .y_label_area_size(60)
        .caption(format!("{} [{}]", label(o), o.unit()), ("sans-serif", 14))
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(|e| err(&e))?;
    bar.configure_mesh()
        .disable_x_mesh()
        .disable_x_axis()
        .y_labels(6)
        .draw()
        .map_err(|e| err(&e))?;
    let steps = 64;
    bar.draw_series((0..steps).map(|i| {
        let (a, b) = (i as f64 / steps as f64, (i + 1) as f64 / steps as f64);
        Rectangle::new(
            [(0.0, lo + a * (hi - lo)), (1.0, lo + b * (hi - lo))],
            scale_colour(a).filled(),
        )
    }))
    .map_err(|e| err(&e))?;
    Ok(())
}

/// Total drag torque against speed of every comparison entry (paper Figure 12): the optimum
/// thick, the presets in colour, the random feasible designs thin and grey.
pub fn comparison_svg(entries: &[ComparisonEntry], title: &str) -> Result<String, String> {
    let points = || entries.iter().flat_map(|c| c.curve.iter());
    let x0 = points()
        .map(|p| finite(p.speed_rpm))
        .fold(f64::INFINITY, f64::min);
    let x1 = points()
        .map(|p| finite(p.speed_rpm))
        .fold(f64::NEG_INFINITY, f64::max);
    let x = if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        (0.0, 1.0)
    };
    let y1 = points()
        .map(|p| finite(p.torque_total_nm))
        .fold(0.0_f64, f64::max)
        .max(1e-6)
        * 1.08;
    let frame = Frame {
        size: (900, 560),
        title,
        x,
        y: (0.0, y1),
        x_desc: "friction plate speed [rpm]".into(),
        y_desc: "total drag torque [N·m]".into(),
        legend: SeriesLabelPosition::UpperRight,
        side_panel: 0,
    };
    render(frame, |chart, _| {
        let mut random_labelled = false;
        // Random designs first, so the optimum and the presets are drawn on top.
        let order = entries
            .iter()
            .filter(|c| c.label.starts_with("random"))
            .chain(entries.iter().filter(|c| !c.label.starts_with("random")));
        for c in order {
            let (colour, width) = match c.label.as_str() {
                "optimum" => (RED, 3),
                "radial" => (BLACK, 2),
                "spiral70" => (RGBColor(0, 140, 0), 2),
                _ => (RGBColor(170, 170, 170), 1),
            };
            let pts = c
                .curve
                .iter()
                .map(|p| (finite(p.speed_rpm), finite(p.torque_total_nm)));
            if c.label.starts_with("random") {
                if random_labelled {
                    chart
                        .draw_series(LineSeries::new(pts, colour.stroke_width(width)))
                        .map_err(|e| err(&e))?;
                    continue;
                }
                random_labelled = true;
                line(chart, pts, colour, width, "random feasible designs".into())?;
            } else {
                line(chart, pts, colour, width, c.label.clone())?;
            }
        }
        Ok(())
    })
}

/// Colours of a calibration's experiments, in turn.
const EXPERIMENT_COLOURS: [RGBColor; 6] = [
    BLACK,
    BLUE,
    RGBColor(200, 120, 0),
    RGBColor(0, 140, 70),
    RGBColor(130, 0, 130),
    RED,
];

/// A calibration's fit: drag torque against speed, per experiment its measured points
/// (circles) and its fitted curve (a line, or the model at the measured speeds when no
/// plotting grid was asked for), in one colour, with the residual RMS in the legend. `labels`
/// name the experiments, in order.
pub fn fit_svg(
    result: &CalibrationResult,
    labels: &[String],
    title: &str,
) -> Result<String, String> {
    let speeds = result
        .experiments
        .iter()
        .flat_map(|e| e.points.iter().map(|p| finite(p.speed_rpm)));
    let x0 = speeds.clone().fold(f64::INFINITY, f64::min);
    let x1 = speeds.fold(f64::NEG_INFINITY, f64::max);
    let x = if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        (0.0, x0.max(0.0) + 1.0)
    };
    let y1 = result
        .experiments
        .iter()
        .flat_map(|e| {
            e.points
                .iter()
                .flat_map(|p| [p.measured_nm, p.model_nm])
                .chain(e.curve.iter().map(|c| c.torque_nm))
        })
        .map(finite)
        .fold(0.0_f64, f64::max)
        .max(1e-6)
        * 1.08;
    let frame = Frame {
        size: (900, 540),
        title,
        x,
        y: (0.0, y1),
        x_desc: "friction plate speed [rpm]".into(),
        y_desc: "drag torque [N·m]".into(),
        legend: SeriesLabelPosition::UpperLeft,
        side_panel: 0,
    };
    render(frame, |chart, _| {
        for (k, e) in result.experiments.iter().enumerate() {
            let colour = EXPERIMENT_COLOURS[k % EXPERIMENT_COLOURS.len()];
            let name = labels
                .get(k)
                .cloned()
                .unwrap_or_else(|| format!("experiment {k}"));
            let fitted: Vec<(f64, f64)> = if e.curve.is_empty() {
                e.points
                    .iter()
                    .map(|p| (finite(p.speed_rpm), finite(p.model_nm)))
                    .collect()
            } else {
                e.curve
                    .iter()
                    .map(|c| (finite(c.speed_rpm), finite(c.torque_nm)))
                    .collect()
            };
            line(
                chart,
                fitted,
                colour,
                2,
                format!("{name}: fit (RMS {:.3} N·m)", e.rms_residual_nm),
            )?;
            chart
                .draw_series(e.points.iter().map(|p| {
                    Circle::new(
                        (finite(p.speed_rpm), finite(p.measured_nm)),
                        3,
                        colour.stroke_width(1),
                    )
                }))
                .map_err(|e| err(&e))?
                .label(format!("{name}: measured ({} points)", e.points.len()))
                .legend(move |(x, y)| Circle::new((x + 9, y), 3, colour.stroke_width(1)));
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{ContactBandRecord, RubSolverCounts, RubSolverUsed};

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
        let svg = curve_svg(&pts, &summary, "test").unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..40.min(svg.len())]);
        assert!(svg.contains("first contact n_c = 150 rpm"));
        assert!(svg.contains("sustained rubbing = 300 rpm"));
        // One shaded rectangle per band besides the legend's.
        let shaded = svg.matches(r##"fill="#FFAAAA""##).count();
        assert!(shaded >= 2, "{shaded} shaded rectangles");
        assert!(curve_svg(&[], &summary, "empty").is_ok());
    }

    #[test]
    fn an_empty_comparison_renders() {
        let svg = comparison_svg(&[], "empty").unwrap();
        assert!(svg.starts_with("<svg"));
    }

    #[test]
    fn the_colour_range_of_an_empty_front_is_none_and_of_one_design_a_unit() {
        assert_eq!(colour_range(std::iter::empty()), None);
        assert_eq!(colour_range([f64::NAN].into_iter()), None);
        assert_eq!(colour_range([250.0].into_iter()), Some((250.0, 251.0)));
        assert_eq!(
            colour_range([300.0, 250.0, f64::INFINITY, 280.0].into_iter()),
            Some((250.0, 300.0))
        );
    }

    #[test]
    fn the_colour_scale_runs_from_dark_blue_to_yellow() {
        assert_eq!(scale_colour(0.0), RGBColor(68, 1, 84));
        assert_eq!(scale_colour(1.0), RGBColor(253, 231, 37));
        assert_eq!(scale_colour(0.5), RGBColor(33, 145, 140));
        assert_eq!(scale_colour(-1.0), scale_colour(0.0));
    }
}
