//! The artefacts of a calibration, rendered once when the job succeeds: the fitted curves
//! against the measurements as CSV, and as SVG in the charts' common frame
//! ([`super::plots::fit_svg`]).

use std::fmt::Write;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_calibrate::CalibrationResult;

use super::plots::fit_svg;

/// The film of a point's first gap (docs/model.md §4): `full` (r_e = r_o), `ruptured`
/// (r_i < r_e < r_o) or `aerated` (r_e = r_i, the whole gap two-phase).
// `wetclutch_calibrate::FilmState` with a schema: the same variants and words (the conversion
// below is exhaustive, and a test compares the words), so that the fit CSV, the calibration
// view and the document name the film alike.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FilmState {
    Full,
    Ruptured,
    Aerated,
}

impl FilmState {
    pub fn as_str(self) -> &'static str {
        match self {
            FilmState::Full => "full",
            FilmState::Ruptured => "ruptured",
            FilmState::Aerated => "aerated",
        }
    }
}

impl From<wetclutch_calibrate::FilmState> for FilmState {
    fn from(film: wetclutch_calibrate::FilmState) -> Self {
        use wetclutch_calibrate::FilmState as Library;
        match film {
            Library::Full => FilmState::Full,
            Library::Ruptured => FilmState::Ruptured,
            Library::Aerated => FilmState::Aerated,
        }
    }
}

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

fn film_name(film: wetclutch_calibrate::FilmState) -> &'static str {
    FilmState::from(film).as_str()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_film_has_the_libraries_words() {
        use wetclutch_calibrate::FilmState as Library;
        for film in [Library::Full, Library::Ruptured, Library::Aerated] {
            let ours = FilmState::from(film);
            assert_eq!(
                serde_json::to_value(film).unwrap(),
                serde_json::to_value(ours).unwrap()
            );
            assert_eq!(serde_json::to_value(ours).unwrap(), ours.as_str());
        }
    }
}
