//! The SVG charts of the service (plotters), drawn in one frame: the drag-torque curve of a
//! sweep, the Pareto front of an optimisation and its comparison curves, and a calibration's
//! fitted curves against its measurements, and a tolerance study's fan chart, contact
//! probability and tornado of Sobol' indices.
//!
//! [`Frame`] holds what every chart shares — size, title, axes and their ranges, where the legend
//! goes — and [`render`] draws it and hands the chart to a closure for the series. Charts whose
//! data can fill any corner (the Pareto front, the comparison) draw their legend beside the
//! plotting area ([`Legend::Beside`]), so that it never covers a point or a curve.
//!
//! One module per family of charts, each drawing through this frame: `curve` (a sweep),
//! `pareto` and `comparison` (an optimisation), `fit` (a calibration), `tolerance` (a study).

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

mod comparison;
mod curve;
mod fit;
mod pareto;
mod tolerance;

pub use comparison::comparison_svg;
pub use curve::curve_svg;
pub use fit::fit_svg;
pub use pareto::{pareto_svg, pareto_title};
pub use tolerance::{contact_svg, fan_svg, tornado_svg};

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

/// The x axis of every chart against speed.
const SPEED_AXIS: &str = "friction plate speed [rpm]";

impl<'t> Frame<'t> {
    /// A 900 × 540 chart of `y_desc` against the friction plate's speed over `x`, with its legend
    /// inside the plotting area at `corner`: the curve, the fit and a study's charts share it.
    fn against_speed(
        title: &'t str,
        x: (f64, f64),
        y: (f64, f64),
        y_desc: &str,
        corner: SeriesLabelPosition,
    ) -> Self {
        Frame {
            size: (900, 540),
            title,
            x,
            y,
            x_desc: SPEED_AXIS.into(),
            y_desc: y_desc.into(),
            legend: Legend::Inside(corner),
            side_panel: 0,
        }
    }

    /// The same chart with its legend in a panel beside it ([`Legend::Beside`]).
    fn with_legend_beside(self, legend: Vec<LegendEntry>) -> Self {
        Frame {
            size: (self.size.0 + LEGEND_PANEL, self.size.1),
            legend: Legend::Beside(legend),
            side_panel: LEGEND_PANEL,
            ..self
        }
    }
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

/// Width of the panel beside the Pareto, comparison and fit charts that holds their legend [px].
const LEGEND_PANEL: u32 = 300;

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
