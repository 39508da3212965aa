//! `wetclutch tolerance`: the tolerance study of `POST /v1/tolerance-studies` run locally, with
//! the same request type, validation and study (docs/model.md §10). Each `--input
//! PATH=DISTRIBUTION` names a design field and its distribution; stdout gets a table of each
//! metric's statistics, `--json` the whole result and `--csv` the samples table.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::PathBuf;

use super::{load_design, CliError};
use crate::jobs::tolerance_study::{run_study, StudyError};
use crate::jobs::Progress;
use crate::report::tolerance_study::METRICS;
use crate::schema::tolerance_study::{SamplingMethod, DEFAULT_SAMPLES, DEFAULT_SEED};
use crate::schema::tolerances::DistributionSpec;
use crate::schema::{FieldError, JobRequest, Preset, ToleranceStudyJobRequest};

/// Arguments of `wetclutch tolerance`.
#[derive(Debug, Clone, clap::Args)]
pub struct ToleranceArgs {
    /// A named design: smooth, radial or spiral70 (default: the reference design, radial).
    #[arg(long, env = "WETCLUTCH_PRESET", conflicts_with = "design")]
    pub preset: Option<Preset>,
    /// A design JSON file (the API's `design` object; missing fields take the reference values).
    #[arg(long, env = "WETCLUTCH_DESIGN")]
    pub design: Option<PathBuf>,
    /// An input and its distribution, `PATH=normal:MEAN:SD`, `PATH=uniform:LOW:HIGH`,
    /// `PATH=triangular:LOW:MODE:HIGH` or `PATH=lognormal:MEDIAN:SIGMA_LOG` (an empty MEAN or
    /// MEDIAN is the design's value), PATH one of the API's input keys (e.g.
    /// `geometry.clearance_mm`, `oil.temperature_c`). Repeat for each input.
    #[arg(long = "input", required = true, value_name = "PATH=DISTRIBUTION")]
    pub inputs: Vec<String>,
    /// Number of samples (a power of two with `sobol`, at most 4096).
    #[arg(long, default_value_t = DEFAULT_SAMPLES)]
    pub samples: u32,
    /// How the unit sample is drawn.
    #[arg(long, value_enum, default_value_t = Method::Sobol)]
    pub method: Method,
    /// Seed of the scrambling, the random draws and the bootstrap.
    #[arg(long, env = "WETCLUTCH_SEED", default_value_t = DEFAULT_SEED)]
    pub seed: u64,
    /// Also compute first-order and total Sobol' indices (N·(factors + 2) sweeps).
    #[arg(long)]
    pub sensitivity: bool,
    /// First speed [rpm] (default 100).
    #[arg(long, allow_negative_numbers = true)]
    pub from_rpm: Option<f64>,
    /// Last speed [rpm] (default 6000).
    #[arg(long, allow_negative_numbers = true)]
    pub to_rpm: Option<f64>,
    /// Speed step [rpm] (default 100).
    #[arg(long, allow_negative_numbers = true)]
    pub step_rpm: Option<f64>,
    /// Write the whole result (the API's result fields) as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the samples table (one row per sample: inputs and metrics) to this file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

/// `--method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    Sobol,
    Random,
}

impl From<Method> for SamplingMethod {
    fn from(m: Method) -> Self {
        match m {
            Method::Sobol => SamplingMethod::Sobol,
            Method::Random => SamplingMethod::Random,
        }
    }
}

/// One `--input PATH=DISTRIBUTION`, parsed into the API's key and distribution.
pub fn parse_input(arg: &str) -> Result<(String, DistributionSpec), FieldError> {
    let field = format!("--input {arg}");
    let bad = |m: &str| FieldError::new(field.clone(), m.to_string());
    let (path, distribution) = arg
        .split_once('=')
        .ok_or_else(|| bad("expected PATH=DISTRIBUTION, e.g. oil.temperature_c=normal:40:2"))?;
    let mut parts = distribution.split(':');
    let kind = parts.next().unwrap_or_default();
    let args: Vec<&str> = parts.collect();
    let number = |s: &str| -> Result<f64, FieldError> {
        s.trim()
            .parse::<f64>()
            .map_err(|_| bad(&format!("`{s}` is not a number")))
    };
    let optional = |s: &str| -> Result<Option<f64>, FieldError> {
        if s.trim().is_empty() {
            Ok(None)
        } else {
            number(s).map(Some)
        }
    };
    let arity = |n: usize, form: &str| -> Result<(), FieldError> {
        if args.len() == n {
            Ok(())
        } else {
            Err(bad(&format!("expected {form}")))
        }
    };
    let spec = match kind {
        "normal" => {
            arity(2, "normal:MEAN:SD")?;
            DistributionSpec::Normal {
                mean: optional(args[0])?,
                sd: number(args[1])?,
            }
        }
        "uniform" => {
            arity(2, "uniform:LOW:HIGH")?;
            DistributionSpec::Uniform {
                low: number(args[0])?,
                high: number(args[1])?,
            }
        }
        "triangular" => {
            arity(3, "triangular:LOW:MODE:HIGH")?;
            DistributionSpec::Triangular {
                low: number(args[0])?,
                mode: number(args[1])?,
                high: number(args[2])?,
            }
        }
        "lognormal" => {
            arity(2, "lognormal:MEDIAN:SIGMA_LOG")?;
            DistributionSpec::Lognormal {
                median: optional(args[0])?,
                sigma_log: number(args[1])?,
            }
        }
        other => {
            return Err(bad(&format!(
                "unknown distribution `{other}` (normal, uniform, triangular, lognormal)"
            )))
        }
    };
    Ok((path.trim().to_string(), spec))
}

/// Logs the study's progress to stderr.
fn log_progress(progress: &Progress) {
    let report = progress.snapshot();
    tracing::info!(fraction = report.fraction, "{}", report.message);
}

/// A number of a table cell, or `—` for a null.
fn cell(v: Option<f64>) -> String {
    v.map_or_else(|| "—".into(), |v| format!("{v:.6}"))
}

/// Runs the study, writes the files asked for and renders the statistics table.
pub fn run_tolerance(args: &ToleranceArgs) -> Result<String, CliError> {
    let (design, source_name) = load_design(args.design.as_deref(), args.preset)?;
    let mut inputs = BTreeMap::new();
    let mut errors = Vec::new();
    for arg in &args.inputs {
        match parse_input(arg) {
            Ok((path, spec)) => {
                if inputs.insert(path.clone(), spec).is_some() {
                    errors.push(FieldError::new(format!("--input {arg}"), "given twice"));
                }
            }
            Err(e) => errors.push(e),
        }
    }
    let invalid = |errors| CliError::Invalid {
        source_name: format!("tolerance study of {source_name}"),
        errors,
    };
    if !errors.is_empty() {
        return Err(invalid(errors));
    }
    let request = ToleranceStudyJobRequest {
        preset: args.preset,
        design_id: None,
        design,
        from_rpm: args.from_rpm,
        to_rpm: args.to_rpm,
        step_rpm: args.step_rpm,
        speeds_rpm: None,
        inputs,
        samples: args.samples,
        method: args.method.into(),
        seed: args.seed,
        sensitivity: args.sensitivity,
    };
    let plan = request.prepare().map_err(invalid)?;
    let progress = Progress::default();
    let artefacts = std::thread::scope(|scope| {
        let study = scope.spawn(|| run_study(&plan, &progress));
        while !study.is_finished() {
            std::thread::sleep(std::time::Duration::from_millis(500));
            log_progress(&progress);
        }
        study.join()
    })
    .map_err(|_| CliError::Engine("the study panicked".into()))?
    .map_err(|e| match e {
        StudyError::Stopped => CliError::Engine("the study was stopped".into()),
        StudyError::Failed(m) => CliError::Engine(m),
    })?;
    let write = |path: &PathBuf, text: &str| {
        std::fs::write(path, text)
            .map_err(|e| CliError::Engine(format!("writing {}: {e}", path.display())))
    };
    if let Some(path) = &args.json {
        let mut text = serde_json::to_string_pretty(&artefacts.result)
            .map_err(|e| CliError::Engine(e.to_string()))?;
        text.push('\n');
        write(path, &text)?;
    }
    if let Some(path) = &args.csv {
        write(path, &artefacts.samples_csv)?;
    }
    let r = &artefacts.result;
    let mut out = format!(
        "{} samples, {} sweeps\nmetric,mean,sd,p05,p50,p95,no_rubbing_probability\n",
        r.samples, r.sweeps
    );
    for name in METRICS {
        if let Some(s) = r.statistics.get(name) {
            let _ = writeln!(
                out,
                "{name},{},{},{},{},{},{}",
                cell(s.mean),
                cell(s.sd),
                cell(s.p05),
                cell(s.p50),
                cell(s.p95),
                s.no_rubbing_probability
                    .map_or(String::new(), |p| p.to_string()),
            );
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_parse_into_the_apis_distributions() {
        let (path, spec) = parse_input("oil.temperature_c=normal:40:2").unwrap();
        assert_eq!(path, "oil.temperature_c");
        assert_eq!(
            spec,
            DistributionSpec::Normal {
                mean: Some(40.0),
                sd: 2.0
            }
        );
        let (_, spec) = parse_input("geometry.clearance_mm=uniform:0.18:0.22").unwrap();
        assert_eq!(
            spec,
            DistributionSpec::Uniform {
                low: 0.18,
                high: 0.22
            }
        );
        let (_, spec) = parse_input("dynamics.wobble_mrad=lognormal::0.1").unwrap();
        assert_eq!(
            spec,
            DistributionSpec::Lognormal {
                median: None,
                sigma_log: 0.1
            }
        );
        let (_, spec) = parse_input("model.pump_coefficient=triangular:0.04:0.06:0.1").unwrap();
        assert_eq!(
            spec,
            DistributionSpec::Triangular {
                low: 0.04,
                mode: 0.06,
                high: 0.1
            }
        );
    }

    #[test]
    fn a_malformed_input_names_the_flag() {
        for bad in [
            "oil.temperature_c",
            "oil.temperature_c=normal:40",
            "oil.temperature_c=gamma:1:2",
            "oil.temperature_c=uniform:a:2",
        ] {
            let e = parse_input(bad).unwrap_err();
            assert_eq!(e.field, format!("--input {bad}"), "{e}");
        }
    }
}
