//! A tolerance study's fan chart, contact probability and tornado of Sobol' indices
//! (docs/model.md §10).

use plotters::prelude::*;

use super::{err, finite, line, render, Frame, Legend};
use std::collections::BTreeMap;

use crate::report::tolerance_study::{SensitivityIndices, SpeedBand, ToleranceStudyResult};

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
    let frame = Frame::against_speed(
        title,
        x,
        (0.0, y1),
        "drag torque [N·m]",
        SeriesLabelPosition::UpperRight,
    );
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
    let frame = Frame::against_speed(
        title,
        speed_range(&result.bands),
        (0.0, 1.05),
        "share of samples in contact",
        SeriesLabelPosition::UpperLeft,
    );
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
