//! The artefacts of a calibration, rendered once when the job succeeds: the fitted curves
//! against the measurements as CSV, and as SVG in the charts' common frame
//! ([`super::plots::fit_svg`]).

use std::fmt::Write;

use wetclutch_calibrate::CalibrationResult;

use super::plots::fit_svg;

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
                p.film.name(),
                u8::from(p.contact)
            );
        }
        for c in &e.curve {
            let _ = writeln!(
                out,
                "{k},fit,{},,{},,,,{},{}",
                c.speed_rpm,
                c.torque_nm,
                c.film.name(),
                u8::from(c.contact)
            );
        }
    }
    out
}
