//! A calibration's fitted curves against its measurements.

use plotters::prelude::*;

use super::{err, finite, render, Frame, LegendEntry, Mark};
use wetclutch_calibrate::CalibrationResult;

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
    // The legend's corner is unused: it sits beside the chart.
    let frame = Frame::against_speed(
        title,
        x,
        (0.0, y1),
        "drag torque [N·m]",
        SeriesLabelPosition::UpperRight,
    )
    .with_legend_beside(legend);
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
