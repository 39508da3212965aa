//! `wetclutch sweep`: one sweep of a preset or a design file, written to stdout as CSV or JSON.
//! [`optimize`]: `wetclutch optimize`; [`calibrate`]: `wetclutch calibrate`; [`backup`]:
//! `wetclutch backup`; [`token`]: `wetclutch token new`; [`tolerance`]: `wetclutch tolerance`.

pub mod backup;
pub mod calibrate;
pub mod map;
pub mod optimize;
pub mod token;
pub mod tolerance;

use std::path::PathBuf;

use crate::report::{csv::to_csv, SweepReport};
use crate::schema::{
    parse_design_json, DesignSpec, FieldError, Preset, SpeedFieldNames, SpeedSpec,
};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Csv,
    Json,
}

/// Arguments of `wetclutch sweep`; every flag is also a `WETCLUTCH_*` environment variable.
#[derive(Debug, Clone, clap::Args)]
pub struct SweepArgs {
    /// A named design: smooth, radial or spiral70 (default: the reference design, radial).
    #[arg(long, env = "WETCLUTCH_PRESET", conflicts_with = "design")]
    pub preset: Option<Preset>,
    /// A design JSON file (the API's `design` object; missing fields take the reference values).
    #[arg(long, env = "WETCLUTCH_DESIGN")]
    pub design: Option<PathBuf>,
    /// First speed [rpm] (default 100).
    #[arg(long, env = "WETCLUTCH_FROM_RPM", allow_negative_numbers = true)]
    pub from_rpm: Option<f64>,
    /// Last speed [rpm] (default 6000).
    #[arg(long, env = "WETCLUTCH_TO_RPM", allow_negative_numbers = true)]
    pub to_rpm: Option<f64>,
    /// Speed step [rpm] (default 100).
    #[arg(long, env = "WETCLUTCH_STEP_RPM", allow_negative_numbers = true)]
    pub step_rpm: Option<f64>,
    /// Output format.
    #[arg(long, env = "WETCLUTCH_FORMAT", value_enum, default_value_t = Format::Csv)]
    pub format: Format,
}

/// Why the CLI sweep produced no output.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The input is wrong; every offending field is named. Exit code 2.
    #[error("invalid input")]
    Invalid {
        source_name: String,
        errors: Vec<FieldError>,
    },
    /// Reading the design file failed. Exit code 2.
    #[error("cannot read {path}: {error}")]
    Read { path: String, error: std::io::Error },
    /// The engine failed. Exit code 1.
    #[error("{0}")]
    Engine(String),
    /// The command cannot do what was asked (a backup onto an existing file, of a database
    /// that does not exist or is not SQLite). Exit code 2.
    #[error("{0}")]
    Refused(String),
    /// The database failed. Exit code 1.
    #[error("{0}")]
    Database(String),
    /// The operating system's random number generator failed. Exit code 1.
    #[error("no random bytes from the operating system: {0}")]
    Random(String),
}

impl CliError {
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Invalid { .. } | CliError::Read { .. } | CliError::Refused(_) => 2,
            CliError::Engine(_) | CliError::Database(_) | CliError::Random(_) => 1,
        }
    }

    /// The lines to print on stderr.
    pub fn lines(&self) -> Vec<String> {
        match self {
            CliError::Invalid {
                source_name,
                errors,
            } => {
                let mut v = vec![format!("error: invalid {source_name}:")];
                v.extend(errors.iter().map(|e| format!("  {e}")));
                v
            }
            other => vec![format!("error: {other}")],
        }
    }
}

/// The design of a `--design` file, else of a `--preset`, else the reference design, with a
/// name for error messages.
pub(crate) fn load_design(
    design: Option<&std::path::Path>,
    preset: Option<Preset>,
) -> Result<(DesignSpec, String), CliError> {
    match (design, preset) {
        (Some(path), _) => {
            let text = std::fs::read_to_string(path).map_err(|error| CliError::Read {
                path: path.display().to_string(),
                error,
            })?;
            let name = format!("design file {}", path.display());
            let spec = parse_design_json(&text).map_err(|e| CliError::Invalid {
                source_name: name.clone(),
                errors: vec![e],
            })?;
            Ok((spec, name))
        }
        (None, Some(p)) => Ok((p.design(), format!("preset {p}"))),
        (None, None) => Ok((Preset::Radial.design(), "reference design".to_string())),
    }
}

/// Runs the sweep and renders it.
pub fn run_sweep(args: &SweepArgs) -> Result<String, CliError> {
    let (spec, source_name) = load_design(args.design.as_deref(), args.preset)?;
    let speeds = SpeedSpec::from_named_parts(
        args.from_rpm,
        args.to_rpm,
        args.step_rpm,
        None,
        SpeedFieldNames::FLAGS,
    );
    let design = spec.to_engine();
    let (design, speeds) = match (design, speeds) {
        (Ok(d), Ok(s)) => (d, s.speeds()),
        (d, s) => {
            let mut errors: Vec<FieldError> = d.err().unwrap_or_default();
            errors.extend(s.err().unwrap_or_default());
            return Err(CliError::Invalid {
                source_name,
                errors,
            });
        }
    };
    let sweep = wetclutch_engine::sweep(&design, &speeds, &()).map_err(|e| match e {
        wetclutch_engine::SweepError::Invalid(de) => CliError::Invalid {
            source_name: source_name.clone(),
            errors: vec![FieldError::new(de.field, de.reason)],
        },
        other => CliError::Engine(other.to_string()),
    })?;
    let report = SweepReport::from(&sweep);
    if let Some(what) = report.non_finite() {
        return Err(CliError::Engine(format!(
            "the engine produced a non-finite value: {what}"
        )));
    }
    Ok(match args.format {
        Format::Csv => to_csv(&report.points),
        Format::Json => {
            let mut s = serde_json::to_string_pretty(&report)
                .map_err(|e| CliError::Engine(e.to_string()))?;
            s.push('\n');
            s
        }
    })
}
