//! `wetclutch calibrate`: the calibration of `POST /v1/calibrations` run locally, with the same
//! request type, validation and fitter. Each `--experiment` pairs a design (a JSON file, or a
//! preset name) with a CSV of its measured curve; `--fit` names the coefficients to fit. The
//! result goes to stdout (the whole result as JSON, or the fit CSV), progress to stderr.

use std::path::Path;
use std::sync::Mutex;

use wetclutch_calibrate::{CalibrationObserver, Stage};

use super::{CliError, Format};
use crate::report::calibration::fit_csv;
use crate::schema::calibration::{
    parse_measurements_csv, CalibrationExperiment, CalibrationSettings,
};
use crate::schema::{CalibrationJobRequest, FieldError, JobRequest, Preset};

fn defaults() -> CalibrationSettings {
    CalibrationSettings::default()
}

/// Arguments of `wetclutch calibrate`.
#[derive(Debug, Clone, clap::Args)]
pub struct CalibrateArgs {
    /// A measured curve: `DESIGN:CSV`, DESIGN a design JSON file (the API's `design` object) or
    /// a preset (smooth, radial, spiral70), CSV a file of `speed_rpm,torque_nm[,weight]` lines
    /// (an optional header line of those names). Repeat for curves of the same rig.
    #[arg(long = "experiment", required = true, value_name = "DESIGN:CSV")]
    pub experiments: Vec<String>,
    /// The coefficients to fit, comma-separated, with their default bounds and the first
    /// design's values as start: pump_coefficient, wobble_mrad, friction_coefficient,
    /// contact_angle_deg, viscosity_factor.
    #[arg(long, required = true, value_delimiter = ',')]
    pub fit: Vec<String>,
    /// Seed of the Latin hypercube of the global start.
    #[arg(long, env = "WETCLUTCH_SEED", default_value_t = defaults().seed)]
    pub seed: u64,
    /// Latin-hypercube points of the global start (default 4 per parameter, at least 8; 0: none).
    #[arg(long)]
    pub global_samples: Option<u32>,
    /// Levenberg–Marquardt runs from the best candidates.
    #[arg(long, default_value_t = defaults().local_starts)]
    pub local_starts: u32,
    /// json: the whole result (values, standard errors, correlations, residuals, warnings,
    /// curves); csv: the measured points and fitted curves.
    #[arg(long, env = "WETCLUTCH_FORMAT", value_enum, default_value_t = Format::Json)]
    pub format: Format,
}

/// One `--experiment DESIGN:CSV`, read.
fn experiment(arg: &str, k: usize) -> Result<CalibrationExperiment, CliError> {
    let invalid = |message: String| CliError::Invalid {
        source_name: "calibration".into(),
        errors: vec![FieldError::new(format!("--experiment {arg}"), message)],
    };
    let (design, csv) = arg
        .rsplit_once(':')
        .ok_or_else(|| invalid("expected DESIGN:CSV".into()))?;
    let (spec, preset) = match Preset::from_name(design) {
        Some(p) if !Path::new(design).exists() => (p.design(), Some(p)),
        _ => (super::load_design(Some(Path::new(design)), None)?.0, None),
    };
    let text = std::fs::read_to_string(csv).map_err(|error| CliError::Read {
        path: csv.to_string(),
        error,
    })?;
    let measurements = parse_measurements_csv(&text).map_err(|e| CliError::Invalid {
        source_name: format!("measurements {csv}"),
        errors: vec![e.prefixed(&format!("experiments[{k}]"))],
    })?;
    Ok(CalibrationExperiment {
        preset,
        design_id: None,
        design: spec,
        measurements,
    })
}

/// Logs each stage to stderr.
struct StderrProgress {
    evaluations: Mutex<usize>,
}

impl CalibrationObserver for StderrProgress {
    fn stage_started(&self, stage: Stage) {
        let done = self.evaluations.lock().map_or(0, |e| *e);
        tracing::info!(evaluations = done, "{stage:?}");
    }
    fn evaluations_done(&self, evaluations: usize) {
        if let Ok(mut e) = self.evaluations.lock() {
            *e = (*e).max(evaluations);
        }
    }
}

/// Runs the calibration and renders it.
pub fn run_calibrate(args: &CalibrateArgs) -> Result<String, CliError> {
    let experiments = args
        .experiments
        .iter()
        .enumerate()
        .map(|(k, a)| experiment(a, k))
        .collect::<Result<Vec<_>, _>>()?;
    let request = CalibrationJobRequest {
        experiments,
        parameters: args
            .fit
            .iter()
            .map(|name| wetclutch_calibrate::ParameterSpec::new(name.trim()))
            .collect(),
        settings: CalibrationSettings {
            seed: args.seed,
            global_samples: args.global_samples,
            local_starts: args.local_starts,
            ..defaults()
        },
    };
    let plan = request.prepare().map_err(|errors| CliError::Invalid {
        source_name: "calibration".into(),
        errors,
    })?;
    let observer = StderrProgress {
        evaluations: Mutex::new(0),
    };
    let result = wetclutch_calibrate::calibrate(&plan, &observer)
        .map_err(|e| CliError::Engine(e.to_string()))?;
    tracing::info!(
        engine_evaluations = result.engine_evaluations,
        converged = result.convergence.converged,
        "calibration finished"
    );
    Ok(match args.format {
        Format::Csv => fit_csv(&result),
        Format::Json => {
            let mut s = serde_json::to_string_pretty(&result)
                .map_err(|e| CliError::Engine(e.to_string()))?;
            s.push('\n');
            s
        }
    })
}
