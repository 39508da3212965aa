//! The artefacts of a calibration, rendered once when the job succeeds: the fitted curves
//! against the measurements as CSV and as SVG (in the style of the sweep chart of
//! [`super::plots`]: same size, fonts, axes and legend).

use std::fmt::Write;

use plotters::prelude::*;
use wetclutch_calibrate::{CalibrationResult, FilmState};

/// What a calibration job stores: the fitter's result and the rendered artefacts.
#[derive(Debug, Clone)]
pub struct CalibrationArtefacts {
    pub result: CalibrationResult,
    pub fit_csv: String,
    pub fit_svg: String,
}

impl CalibrationArtefacts {
    /// Renders the artefacts of `result`; `labels` name the experiments in the chart's legend
    /// (in experiment order).
    pub fn new(result: CalibrationResult, labels: &[String]) -> Result<Self, String> {
        let fit_csv = fit_csv(&result);
        let fit_svg = fit_svg(
            &result,
            labels,
            "Calibration: fitted drag curves and measurements",
        )?;
        Ok(Self {
            result,
            fit_csv,
            fit_svg,
        })
    }
}

/// The header of the fit CSV.
pub const FIT_CSV_HEADER: &str =
    "experiment,series,speed_rpm,measured_nm,model_nm,residual_nm,relative_residual,weight,film,contact";

fn film_name(film: FilmState) -> &'static str {
    match film {
        FilmState::Full => "full",
        FilmState::Ruptured => "ruptured",
        FilmState::Aerated => "aerated",
    }
}

/// Per experiment, every measured point (`series` = `measured`: the model at its speed and the
/// residuals) and then the fitted curve on its plotting grid (`series` = `fit`: the measured,
/// residual and weight cells empty). Numbers in Rust's shortest round-trip form.
pub fn fit_csv(result: &CalibrationResult) -> String {
    let mut out = String::from(FIT_CSV_HEADER);
    out.push('\n');
    for (k, e) in result.experiments.iter().enumerate() {
        for p in &e.points {
            let _ = writeln!(
                out,
                "{k},measured,{},{},{},{},{},{},{},{}",
                p.speed_rpm,
                p.measured_nm,
                p.model_nm,
                p.residual_nm,
                p.relative_residual,
                p.weight,
                film_name(p.film),
                u8::from(p.contact)
            );
        }
        for c in &e.curve {
            let _ = writeln!(
                out,
                "{k},fit,{},,{},,,,{},{}",
                c.speed_rpm,
                c.torque_nm,
                film_name(c.film),
                u8::from(c.contact)
            );
        }
    }
    out
}

/// Colours of the experiments, in turn.
const COLOURS: [RGBColor; 6] = [
    BLACK,
    BLUE,
    RGBColor(200, 120, 0),
    RGBColor(0, 140, 70),
    RGBColor(130, 0, 130),
    RED,
];

fn finite(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

fn err(e: &dyn std::fmt::Display) -> String {
    e.to_string()
}

/// Drag torque against speed: per experiment its measured points (circles) and its fitted
/// curve (a line, or the model at the measured speeds when no plotting grid was asked for),
/// in one colour, with the residual RMS in the legend.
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
    let (x0, x1) = if x0.is_finite() && x1 > x0 {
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
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (900, 540)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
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
            .y_desc("drag torque [N·m]")
            .draw()
            .map_err(|e| err(&e))?;
        for (k, e) in result.experiments.iter().enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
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
            chart
                .draw_series(LineSeries::new(fitted, colour.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(format!("{name}: fit (RMS {:.3} N·m)", e.rms_residual_nm))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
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
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(out)
}
