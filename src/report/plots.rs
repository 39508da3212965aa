//! The SVG charts of the service (plotters), drawn in one frame: the drag-torque curve of a
//! sweep, the Pareto front of an optimisation and its comparison curves, and a calibration's
//! fitted curves against its measurements, and a tolerance study's fan chart, contact
//! probability and tornado of Sobol' indices.
//!
//! [`Frame`] holds what every chart shares — size, title, axes and their ranges, where the legend
//! goes — and [`render`] draws it and hands the chart to a closure for the series. Charts whose
//! data can fill any corner (the Pareto front, the comparison) draw their legend beside the
//! plotting area ([`Legend::Beside`]), so that it never covers a point or a curve.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use wetclutch_calibrate::CalibrationResult;
use wetclutch_groove::{ComparisonEntry, DesignMetrics, Objective, OptimizationResult};

use std::collections::BTreeMap;

use super::tolerance_study::{SensitivityIndices, SpeedBand, ToleranceStudyResult};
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
    legend: Legend,
    /// Width of a panel right of the chart (the legend beside it, a colour bar); 0 for none.
    side_panel: u32,
}

/// Where a chart's legend goes.
enum Legend {
    /// In a corner of the plotting area, from the series' labels.
    Inside(SeriesLabelPosition),
    /// In the side panel, above whatever else the panel holds, clear of the data.
    Beside(Vec<LegendEntry>),
}

/// One entry of a legend beside the chart.
struct LegendEntry {
    label: String,
    colour: RGBColor,
    mark: Mark,
}

impl LegendEntry {
    fn new(label: impl Into<String>, colour: RGBColor, mark: Mark) -> Self {
        Self {
            label: label.into(),
            colour,
            mark,
        }
    }
}

/// How a legend entry is drawn: as its series is.
#[derive(Clone, Copy)]
enum Mark {
    /// A filled dot of this radius.
    Dot(i32),
    /// A hollow dot (a ring) of this radius and stroke width.
    Ring(i32, u32),
    Triangle,
    /// A line of this width.
    Line(u32),
}

/// Height of one legend entry beside a chart [px].
const LEGEND_ROW: i32 = 22;

/// Draws `entries` top-down in `area`, each its mark and its label.
fn legend_beside(
    area: &DrawingArea<SVGBackend, Shift>,
    entries: &[LegendEntry],
) -> Result<(), String> {
    let font = ("sans-serif", 13).into_font();
    for (i, e) in entries.iter().enumerate() {
        let y = 60 + LEGEND_ROW * i as i32;
        let c = e.colour;
        let result = match e.mark {
            Mark::Dot(r) => area.draw(&Circle::new((16, y), r, c.filled())),
            Mark::Ring(r, w) => area.draw(&Circle::new((16, y), r, c.stroke_width(w))),
            Mark::Triangle => area.draw(&TriangleMarker::new((16, y), 6, c.filled())),
            Mark::Line(w) => area.draw(&PathElement::new(vec![(6, y), (26, y)], c.stroke_width(w))),
        };
        result.map_err(|e| err(&e))?;
        area.draw(&Text::new(e.label.clone(), (34, y - 7), font.clone()))
            .map_err(|e| err(&e))?;
    }
    Ok(())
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
        let side = match &frame.legend {
            Legend::Beside(entries) => {
                let height = 60 + LEGEND_ROW as u32 * entries.len() as u32;
                let (legend, rest) = side.split_vertically(height.min(frame.size.1));
                legend_beside(&legend, entries)?;
                rest
            }
            Legend::Inside(_) => side,
        };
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
        if let Legend::Inside(corner) = frame.legend {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(corner)
                .draw()
                .map_err(|e| err(&e))?;
        }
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
        legend: Legend::Inside(SeriesLabelPosition::UpperRight),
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

/// Width of the panel beside the Pareto and comparison charts that holds their legend [px].
const LEGEND_PANEL: u32 = 300;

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

/// Colour and line width of a comparison curve.
fn comparison_style(label: &str) -> (RGBColor, u32) {
    match label {
        "optimum" => (RED, 3),
        "base" => (RGBColor(130, 0, 130), 2),
        "radial" => (BLACK, 2),
        "spiral70" => (RGBColor(0, 140, 0), 2),
        _ => (RGBColor(170, 170, 170), 1),
    }
}

/// Total drag torque against speed of every comparison entry (paper Figure 12, docs/model.md §7):
/// the optimum thick, the base design and the presets in colour, the random feasible designs
/// thin and grey. The torque axis is scaled to the optimum, the base and the presets: a random
/// design beyond it is clipped at the top, its clipped points marked there and its peak named
/// in the legend (beside the chart), so that one odd design cannot flatten the curves that
/// matter.
pub fn comparison_svg(entries: &[ComparisonEntry], title: &str) -> Result<String, String> {
    let random = |c: &&ComparisonEntry| c.label.starts_with("random");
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
    let peak = |c: &ComparisonEntry| {
        c.curve
            .iter()
            .map(|p| finite(p.torque_total_nm))
            .fold(0.0_f64, f64::max)
    };
    let scaled_to = entries
        .iter()
        .filter(|c| !random(c))
        .map(peak)
        .fold(0.0_f64, f64::max);
    // Without a reference curve (never in a run's comparison), every curve sets the scale.
    let top = if scaled_to > 0.0 {
        scaled_to
    } else {
        entries.iter().map(peak).fold(0.0_f64, f64::max)
    };
    let y1 = top.max(1e-6) * 1.08;
    let clipped: Vec<&ComparisonEntry> = entries
        .iter()
        .filter(|c| random(c) && peak(c) > y1)
        .collect();
    let mut legend: Vec<LegendEntry> = entries
        .iter()
        .filter(|c| !random(c))
        .map(|c| {
            let (colour, width) = comparison_style(&c.label);
            LegendEntry::new(c.label.clone(), colour, Mark::Line(width))
        })
        .collect();
    let (grey, _) = comparison_style("random");
    if entries.iter().any(|c| random(&c)) {
        legend.push(LegendEntry::new(
            "random feasible designs",
            grey,
            Mark::Line(1),
        ));
    }
    for c in &clipped {
        legend.push(LegendEntry::new(
            format!("{} off scale (peak {:.2} N·m)", c.label, peak(c)),
            grey,
            Mark::Triangle,
        ));
    }
    let frame = Frame {
        size: (900 + LEGEND_PANEL, 560),
        title,
        x,
        y: (0.0, y1),
        x_desc: "friction plate speed [rpm]".into(),
        y_desc: "total drag torque [N·m]".into(),
        legend: Legend::Beside(legend),
        side_panel: LEGEND_PANEL,
    };
    render(frame, |chart, _| {
        // Random designs first, so the optimum and the references are drawn on top.
        let order = entries
            .iter()
            .filter(random)
            .chain(entries.iter().filter(|c| !random(c)));
        for c in order {
            let (colour, width) = comparison_style(&c.label);
            let pts = c
                .curve
                .iter()
                .map(|p| (finite(p.speed_rpm), finite(p.torque_total_nm).min(y1)));
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(width)))
                .map_err(|e| err(&e))?;
        }
        for c in &clipped {
            chart
                .draw_series(
                    c.curve
                        .iter()
                        .filter(|p| finite(p.torque_total_nm) > y1)
                        .map(|p| TriangleMarker::new((finite(p.speed_rpm), y1), 5, grey.filled())),
                )
                .map_err(|e| err(&e))?;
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
    let name = |k: usize| {
        labels
            .get(k)
            .cloned()
            .unwrap_or_else(|| format!("experiment {k}"))
    };
    let colour = |k: usize| EXPERIMENT_COLOURS[k % EXPERIMENT_COLOURS.len()];
    // The legend beside the chart: inside, it covers the drag peaks it is about.
    let legend = result
        .experiments
        .iter()
        .enumerate()
        .flat_map(|(k, e)| {
            [
                LegendEntry::new(
                    format!("{}: fit (RMS {:.3} N·m)", name(k), e.rms_residual_nm),
                    colour(k),
                    Mark::Line(2),
                ),
                LegendEntry::new(
                    format!("{}: measured ({} points)", name(k), e.points.len()),
                    colour(k),
                    Mark::Ring(3, 1),
                ),
            ]
        })
        .collect();
    let frame = Frame {
        size: (900 + LEGEND_PANEL, 540),
        title,
        x,
        y: (0.0, y1),
        x_desc: "friction plate speed [rpm]".into(),
        y_desc: "drag torque [N·m]".into(),
        legend: Legend::Beside(legend),
        side_panel: LEGEND_PANEL,
    };
    render(frame, |chart, _| {
        for (k, e) in result.experiments.iter().enumerate() {
            let colour = colour(k);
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
            chart
                .draw_series(LineSeries::new(fitted, colour.stroke_width(2)))
                .map_err(|e| err(&e))?;
            chart
                .draw_series(e.points.iter().map(|p| {
                    Circle::new(
                        (finite(p.speed_rpm), finite(p.measured_nm)),
                        3,
                        colour.stroke_width(1),
                    )
                }))
                .map_err(|e| err(&e))?;
        }
        Ok(())
    })
}

/// The x range of a study's sweep speeds (a single speed gets a range 1 rpm wide).
fn speed_range(bands: &[SpeedBand]) -> (f64, f64) {
    let x0 = bands.first().map_or(0.0, |b| finite(b.speed_rpm));
    let x1 = bands.last().map_or(1.0, |b| finite(b.speed_rpm));
    if x1 > x0 {
        (x0, x1)
    } else {
        (x0 - 0.5, x0 + 0.5)
    }
}

/// The fan chart of a tolerance study (docs/model.md §10): the total torque's p05–p95 and
/// p25–p75 bands shaded, its median and mean over the samples, and the nominal design's curve.
pub fn fan_svg(result: &ToleranceStudyResult, title: &str) -> Result<String, String> {
    let bands = &result.bands;
    let x = speed_range(bands);
    let y1 = bands
        .iter()
        .map(|b| finite(b.torque_total_nm.p95))
        .chain(
            result
                .nominal
                .points
                .iter()
                .map(|p| finite(p.torque_total_nm)),
        )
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
        legend: Legend::Inside(SeriesLabelPosition::UpperRight),
        side_panel: 0,
    };
    render(frame, |chart, _| {
        type Edge = fn(&SpeedBand) -> (f64, f64);
        let shades: [(&str, f64, Edge); 2] = [
            ("p05–p95", 0.25, |b| {
                (b.torque_total_nm.p05, b.torque_total_nm.p95)
            }),
            ("p25–p75", 0.45, |b| {
                (b.torque_total_nm.p25, b.torque_total_nm.p75)
            }),
        ];
        for (label, alpha, edge) in shades {
            let fill = BLUE.mix(alpha);
            let outline: Vec<(f64, f64)> = bands
                .iter()
                .map(|b| (finite(b.speed_rpm), finite(edge(b).1)))
                .chain(
                    bands
                        .iter()
                        .rev()
                        .map(|b| (finite(b.speed_rpm), finite(edge(b).0))),
                )
                .collect();
            chart
                .draw_series(std::iter::once(Polygon::new(outline, fill.filled())))
                .map_err(|e| err(&e))?
                .label(label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], fill.filled()));
        }
        let median = bands
            .iter()
            .map(|b| (finite(b.speed_rpm), finite(b.torque_total_nm.p50)));
        line(chart, median, BLUE, 2, "median".into())?;
        let mean = bands
            .iter()
            .map(|b| (finite(b.speed_rpm), finite(b.torque_total_nm.mean)));
        line(chart, mean, RGBColor(0, 140, 70), 1, "mean".into())?;
        let nominal = result
            .nominal
            .points
            .iter()
            .map(|p| (finite(p.speed_rpm), finite(p.torque_total_nm)));
        line(chart, nominal, BLACK, 2, "nominal design".into())
    })
}

/// `P_contact(n)` of a tolerance study: the share of samples in contact at each sweep speed.
pub fn contact_svg(result: &ToleranceStudyResult, title: &str) -> Result<String, String> {
    let frame = Frame {
        size: (900, 540),
        title,
        x: speed_range(&result.bands),
        y: (0.0, 1.05),
        x_desc: "friction plate speed [rpm]".into(),
        y_desc: "share of samples in contact".into(),
        legend: Legend::Inside(SeriesLabelPosition::UpperLeft),
        side_panel: 0,
    };
    render(frame, |chart, _| {
        let points = result
            .bands
            .iter()
            .map(|b| (finite(b.speed_rpm), finite(b.contact_probability)));
        line(
            chart,
            points.clone(),
            RED,
            2,
            format!("P_contact(n), {} samples", result.samples),
        )?;
        chart
            .draw_series(points.map(|p| Circle::new(p, 3, RED.filled())))
            .map_err(|e| err(&e))?;
        Ok(())
    })
}

/// The tornado of one metric's total Sobol' indices (docs/model.md §10): one bar per factor,
/// largest on top, its 90 % interval as a whisker, its name and value beside it.
pub fn tornado_svg(
    indices: &BTreeMap<String, SensitivityIndices>,
    title: &str,
) -> Result<String, String> {
    let mut rows: Vec<(&String, &SensitivityIndices)> = indices.iter().collect();
    let total = |i: &SensitivityIndices| i.total.unwrap_or(0.0);
    rows.sort_by(|a, b| total(b.1).total_cmp(&total(a.1)).then(a.0.cmp(b.0)));
    let x1 = rows
        .iter()
        .flat_map(|(_, i)| [i.total, i.total_ci.high])
        .flatten()
        .map(finite)
        .fold(1.0_f64, f64::max)
        * 1.35;
    let n = rows.len().max(1) as f64;
    let frame = Frame {
        size: (900, (120 + 34 * rows.len()).clamp(240, 1400) as u32),
        title,
        x: (0.0, x1),
        y: (0.0, n),
        x_desc: "total Sobol' index S_T (bar) with its 90 % interval".into(),
        y_desc: "factor (largest on top)".into(),
        legend: Legend::Inside(SeriesLabelPosition::LowerRight),
        side_panel: 0,
    };
    render(frame, |chart, _| {
        let font = ("sans-serif", 13).into_font();
        for (k, (name, i)) in rows.iter().enumerate() {
            let y = n - k as f64 - 0.5;
            let value = finite(total(i)).max(0.0);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(0.0, y - 0.3), (value, y + 0.3)],
                    BLUE.mix(0.6).filled(),
                )))
                .map_err(|e| err(&e))?;
            if let (Some(lo), Some(hi)) = (i.total_ci.low, i.total_ci.high) {
                chart
                    .draw_series(LineSeries::new(
                        [(finite(lo), y), (finite(hi), y)],
                        BLACK.stroke_width(1),
                    ))
                    .map_err(|e| err(&e))?;
            }
            let text = match i.total {
                Some(t) => format!("{name}: {t:.3}"),
                None => format!("{name}: undefined"),
            };
            let at = finite(i.total_ci.high.unwrap_or(value)).max(value) + x1 * 0.01;
            chart
                .draw_series(std::iter::once(Text::new(
                    text,
                    (at, y + 0.15),
                    font.clone(),
                )))
                .map_err(|e| err(&e))?;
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

    fn entry(label: &str, peak: f64) -> ComparisonEntry {
        use wetclutch_groove::{CurvePoint, DesignMetrics};
        ComparisonEntry {
            label: label.into(),
            variables: None,
            metrics: DesignMetrics {
                peak_low_speed_torque_nm: peak,
                peak_low_speed_rpm: 600.0,
                torque_high_nm: 1.0,
                sustained_rubbing_rpm: None,
                sweep: None,
                transient_contact_width_rpm: None,
                transient_contact_width_is_bound: false,
                contact_area_coefficient: 0.8,
                constraints: Vec::new(),
                feasible: true,
                robust: None,
            },
            curve: [(100.0, 0.5 * peak), (600.0, peak), (1000.0, 0.8 * peak)]
                .into_iter()
                .map(|(speed_rpm, torque_total_nm)| CurvePoint {
                    speed_rpm,
                    torque_total_nm,
                    torque_viscous_nm: torque_total_nm,
                    torque_collision_nm: 0.0,
                })
                .collect(),
            optimum_change_pct: None,
        }
    }

    /// The x positions of the SVG's text elements that say `needle`.
    fn text_x(svg: &str, needle: &str) -> Vec<f64> {
        let doc = roxmltree::Document::parse(svg).unwrap();
        doc.descendants()
            .filter(|n| n.has_tag_name("text") && n.text().is_some_and(|t| t.contains(needle)))
            .filter_map(|n| n.attribute("x").and_then(|x| x.parse().ok()))
            .collect()
    }

    #[test]
    fn a_random_design_off_the_references_scale_is_clipped_and_named() {
        let entries = [
            entry("base", 4.2),
            entry("radial", 4.2),
            entry("spiral70", 3.9),
            entry("random-1", 3.0),
            entry("random-2", 14.0),
        ];
        let svg = comparison_svg(&entries, "clipped").unwrap();
        assert!(svg.contains("random-2 off scale (peak 14.00 N·m)"), "{svg}");
        assert!(!svg.contains("random-1 off scale"));
        // The torque axis ends at 1.08 × the largest reference peak (4.2 N·m): its last tick
        // label is at most 4.536, and no label reaches the random design's 14 N·m.
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let ticks: Vec<f64> = doc
            .descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text().and_then(|t| t.trim().parse::<f64>().ok()))
            .filter(|v| *v < 100.0)
            .collect();
        assert!(ticks.iter().all(|&t| t <= 4.2 * 1.08), "{ticks:?}");
        // The legend is beside the plotting area (which ends at 900 px), not on the curves.
        for label in ["base", "random feasible designs"] {
            let xs = text_x(&svg, label);
            assert!(
                !xs.is_empty() && xs.iter().all(|&x| x >= 900.0),
                "{label}: {xs:?}"
            );
        }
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
