//! `wetclutch map`: the drag map of `POST /v1/maps` run locally, with the same request type,
//! validation and slices (docs/model.md §11). Stdout gets one line per slice (its inputs and
//! sweep summary); `--modelica`, `--fmu`, `--csv` and `--json` write the Modelica tables, the
//! FMU, the long-form CSV and the whole map.

use std::fmt::Write;
use std::path::PathBuf;

use super::{load_design, CliError};
use crate::jobs::map::{run_map, MapError};
use crate::jobs::Progress;
use crate::report::map::{map_csv, map_fmu, modelica_tables};
use crate::schema::{FieldError, JobRequest, MapJobRequest, Preset, SpeedFieldNames};

/// Arguments of `wetclutch map`.
#[derive(Debug, Clone, clap::Args)]
pub struct MapArgs {
    /// A named design: smooth, radial or spiral70 (default: the reference design, radial).
    #[arg(long, env = "WETCLUTCH_PRESET", conflicts_with = "design")]
    pub preset: Option<Preset>,
    /// A design JSON file (the API's `design` object; missing fields take the reference values).
    #[arg(long, env = "WETCLUTCH_DESIGN")]
    pub design: Option<PathBuf>,
    /// First speed [rpm] (default 100).
    #[arg(long, allow_negative_numbers = true)]
    pub from_rpm: Option<f64>,
    /// Last speed [rpm] (default 6000).
    #[arg(long, allow_negative_numbers = true)]
    pub to_rpm: Option<f64>,
    /// Speed step [rpm] (default 100).
    #[arg(long, allow_negative_numbers = true)]
    pub step_rpm: Option<f64>,
    /// Oil temperatures of the grid [°C], comma-separated, strictly increasing.
    #[arg(
        long,
        required = true,
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    pub temperatures: Vec<f64>,
    /// Supply flows of the grid [L/min], comma-separated, strictly increasing (default: no
    /// flow axis, the design's flow).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub flows: Option<Vec<f64>>,
    /// Write the Modelica table text file (CombiTable2Ds/1Ds) to this file.
    #[arg(long)]
    pub modelica: Option<PathBuf>,
    /// Write the map as an FMI 2.0 co-simulation FMU (x86_64 Linux) to this file.
    #[arg(long)]
    pub fmu: Option<PathBuf>,
    /// Write the long-form CSV (one row per grid point) to this file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the whole map (axes and slices, as `GET /v1/maps/{id}` has them) as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// The request's field names as the flags that set them.
fn flag_names(mut e: FieldError) -> FieldError {
    let names = SpeedFieldNames::FLAGS;
    for (field, flag) in [
        ("oil_temperatures_c", "--temperatures"),
        ("supply_flows_l_min", "--flows"),
        ("speeds_rpm", names.list),
        ("from_rpm", names.from),
        ("to_rpm", names.to),
        ("step_rpm", names.step),
    ] {
        if let Some(rest) = e.field.strip_prefix(field) {
            e.field = format!("{flag}{rest}");
            break;
        }
    }
    e
}

/// Logs the map's progress to stderr.
fn log_progress(progress: &Progress) {
    let report = progress.snapshot();
    tracing::info!(fraction = report.fraction, "{}", report.message);
}

/// A rubbing speed's cell: its value, or empty when nothing rubs.
fn cell(v: Option<f64>) -> String {
    v.map_or_else(String::new, |v| v.to_string())
}

/// Runs the map, writes the files asked for and renders one line per slice.
pub fn run_map_command(args: &MapArgs) -> Result<String, CliError> {
    let (design, source_name) = load_design(args.design.as_deref(), args.preset)?;
    let request = MapJobRequest {
        preset: args.preset,
        design_id: None,
        design,
        from_rpm: args.from_rpm,
        to_rpm: args.to_rpm,
        step_rpm: args.step_rpm,
        speeds_rpm: None,
        oil_temperatures_c: args.temperatures.clone(),
        supply_flows_l_min: args.flows.clone(),
    };
    let plan = request.prepare().map_err(|errors| CliError::Invalid {
        source_name: format!("map of {source_name}"),
        errors: errors.into_iter().map(flag_names).collect(),
    })?;
    let progress = Progress::default();
    // Polled often so that the command ends as soon as the map does; logged twice a second.
    let map = std::thread::scope(|scope| {
        let run = scope.spawn(|| run_map(&plan, &progress));
        let mut polls = 0u32;
        while !run.is_finished() {
            std::thread::sleep(std::time::Duration::from_millis(10));
            polls += 1;
            if polls.is_multiple_of(50) {
                log_progress(&progress);
            }
        }
        run.join()
    })
    .map_err(|_| CliError::Engine("the map panicked".into()))?
    .map_err(|e| match e {
        MapError::Stopped => CliError::Engine("the map was stopped".into()),
        MapError::Failed(m) => CliError::Engine(m),
    })?;
    let write = |path: &PathBuf, bytes: &[u8]| {
        std::fs::write(path, bytes)
            .map_err(|e| CliError::Engine(format!("writing {}: {e}", path.display())))
    };
    if let Some(path) = &args.modelica {
        write(path, modelica_tables(&map).as_bytes())?;
    }
    if let Some(path) = &args.csv {
        write(path, map_csv(&map).as_bytes())?;
    }
    if let Some(path) = &args.json {
        let mut text =
            serde_json::to_string_pretty(&map).map_err(|e| CliError::Engine(e.to_string()))?;
        text.push('\n');
        write(path, text.as_bytes())?;
    }
    if let Some(path) = &args.fmu {
        let fmu = map_fmu(&map, &request.design, None)
            .map_err(|e| CliError::Engine(format!("the FMU: {e}")))?;
        write(path, &fmu)?;
    }
    let mut out = String::from(
        "oil_temperature_c,supply_flow_l_min,peak_low_speed_torque_nm,peak_low_speed_rpm,torque_at_max_speed_nm,mean_power_loss_w,critical_rubbing_rpm,sustained_rubbing_rpm\n",
    );
    for s in &map.slices {
        let m = &s.summary;
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{}",
            s.oil_temperature_c,
            s.supply_flow_l_min,
            m.peak_low_speed_torque_nm,
            m.peak_low_speed_rpm,
            m.torque_at_max_speed_nm,
            m.mean_power_loss_w,
            cell(m.critical_rubbing_rpm),
            cell(m.sustained_rubbing_rpm),
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_flags() {
        for (field, flag) in [
            ("oil_temperatures_c[2]", "--temperatures[2]"),
            ("supply_flows_l_min", "--flows"),
            ("step_rpm", "--step-rpm"),
            ("design.model", "design.model"),
        ] {
            assert_eq!(flag_names(FieldError::new(field, "x")).field, flag);
        }
    }
}
