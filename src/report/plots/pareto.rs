//! The Pareto front of an optimisation, coloured by its third objective when it has one.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{err, render, Frame, Legend, LegendEntry, Mark, LEGEND_PANEL};
use wetclutch_groove::{DesignMetrics, Objective, OptimizationResult};

/// A short label of an objective.
fn label(o: Objective) -> &'static str {
    match o {
        Objective::PeakLowSpeedTorque => "T_s",
        Objective::TorqueHigh => "T_high",
        Objective::MeanPowerLoss => "mean power loss",
        Objective::CriticalRubbingSpeed => "n_c",
        Objective::SustainedRubbingSpeed => "sustained rubbing",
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
        Objective::SustainedRubbingSpeed => "sustained rubbing speed (higher is better)",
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

/// The reference designs of a Pareto chart: label in the comparison and colour.
const REFERENCES: [(&str, RGBColor); 3] = [
    ("base", RGBColor(130, 0, 130)),
    ("radial", BLACK),
    ("spiral70", RGBColor(0, 140, 0)),
];

/// Colour of the infeasible samples, drawn hollow: distinct from the grey feasible ones, which
/// they must never be mistaken for (an infeasible sample can look better than the front).
const INFEASIBLE: RGBColor = RGBColor(230, 120, 0);

/// The final front of the first two objectives, zoomed on the verified front (with the samples
/// that fall in the window: feasible ones grey, infeasible ones hollow orange): the base design,
/// `radial` and `spiral70` are drawn where they are when they fall in the window, and otherwise
/// as arrows at its edge pointing at them, with their values in the legend, which sits beside
/// the chart. With three objectives the front's colour is the third, with a colour bar under
/// the legend. Without a feasible front the window is the least-violating design's.
pub fn pareto_svg(r: &OptimizationResult, title: &str) -> Result<String, String> {
    let last = r.final_stage();
    let front: Vec<Vec<f64>> = last
        .pareto
        .iter()
        .filter_map(|p| p.design.metrics.as_ref().map(|m| plotted(r, m)))
        .collect();
    let knee = r
        .knee
        .as_ref()
        .and_then(|k| k.design.metrics.as_ref())
        .map(|m| plotted(r, m));
    let hint = r
        .hint
        .as_ref()
        .and_then(|h| h.design.design.metrics.as_ref())
        .map(|m| plotted(r, m));
    let samples = |feasible: bool| -> Vec<Vec<f64>> {
        last.samples
            .iter()
            .filter(|s| s.feasible() == feasible)
            .filter_map(|s| s.metrics.as_ref().map(|m| plotted(r, m)))
            .collect()
    };
    let (feasible, infeasible) = (samples(true), samples(false));
    let baseline = |name: &str| {
        r.comparison
            .iter()
            .find(|c| c.label == name)
            .map(|c| plotted(r, &c.metrics))
    };
    // The window: the front and the knee (or the hint), padded; a single point gets a window
    // of its own size.
    let focus: Vec<&Vec<f64>> = front.iter().chain(knee.iter()).chain(hint.iter()).collect();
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
    let units = [r.objectives[0].unit(), r.objectives[1].unit()];
    let grey = RGBColor(170, 170, 170);
    let mut legend = vec![
        LegendEntry::new(
            format!("feasible samples ({})", last.name),
            grey,
            Mark::Dot(2),
        ),
        LegendEntry::new(
            format!("infeasible samples ({})", infeasible.len()),
            INFEASIBLE,
            Mark::Ring(3, 1),
        ),
        LegendEntry::new(
            format!("verified Pareto front ({} designs)", front.len()),
            BLUE,
            Mark::Dot(4),
        ),
    ];
    if knee.is_some() {
        legend.push(LegendEntry::new("knee", RED, Mark::Ring(6, 2)));
    } else if hint.is_some() {
        legend.push(LegendEntry::new(
            "no feasible design: the least-violating one",
            RED,
            Mark::Ring(6, 2),
        ));
    }
    for (name, colour) in REFERENCES {
        let Some(p) = baseline(name) else { continue };
        let label = if inside(&p) {
            name.to_string()
        } else {
            format!(
                "{name} ({:.3} {}, {:.3} {}): arrow",
                p[0], units[0], p[1], units[1]
            )
        };
        legend.push(LegendEntry::new(label, colour, Mark::Triangle));
    }
    let frame = Frame {
        size: (960 + LEGEND_PANEL, 600),
        title,
        x,
        y,
        x_desc: axis_title(r.objectives[0]),
        y_desc: axis_title(r.objectives[1]),
        legend: Legend::Beside(legend),
        side_panel: LEGEND_PANEL,
    };
    render(frame, |chart, side| {
        chart
            .draw_series(
                feasible
                    .iter()
                    .filter(|p| inside(p))
                    .map(|p| Circle::new((p[0], p[1]), 2, grey.filled())),
            )
            .map_err(|e| err(&e))?;
        chart
            .draw_series(
                infeasible
                    .iter()
                    .filter(|p| inside(p))
                    .map(|p| Circle::new((p[0], p[1]), 3, INFEASIBLE.stroke_width(1))),
            )
            .map_err(|e| err(&e))?;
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
            .map_err(|e| err(&e))?;
        for (name, colour) in REFERENCES {
            let Some(p) = baseline(name) else { continue };
            if inside(&p) {
                chart
                    .draw_series(std::iter::once(TriangleMarker::new(
                        (p[0], p[1]),
                        8,
                        colour.filled(),
                    )))
                    .map_err(|e| err(&e))?;
                continue;
            }
            // An arrow from inside the window to its edge, in the reference's direction.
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
            chart
                .draw_series(LineSeries::new([tail, tip], colour.stroke_width(2)))
                .map_err(|e| err(&e))?;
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
        if let Some(k) = knee.as_ref().or(hint.as_ref()) {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (k[0], k[1]),
                    9,
                    RED.stroke_width(3),
                )))
                .map_err(|e| err(&e))?;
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

#[cfg(test)]
mod tests {
    use super::*;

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
