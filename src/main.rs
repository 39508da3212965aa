//! The `wetclutch` binary: parses the command line and calls into the library. Results go to
//! stdout, logs to stderr.

use clap::{Parser, Subcommand};
use wetclutch::telemetry::{init_logs, LogFormat};

#[derive(Parser)]
#[command(
    name = "wetclutch",
    version,
    about = "Wet-clutch drag-torque prediction: CLI and HTTP service"
)]
struct Cli {
    /// Log filter (tracing EnvFilter syntax), e.g. `info` or `wetclutch=debug`.
    #[arg(long, env = "WETCLUTCH_LOG", default_value = "info", global = true)]
    log: String,
    /// Log line format: `text` for people, `json` (one object per line) for log collectors.
    #[arg(long, env = "WETCLUTCH_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text, global = true)]
    log_format: LogFormat,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the HTTP service and its job workers.
    Serve(wetclutch::server::ServeConfig),
    /// Run jobs from the service's database, without an HTTP server (beside any number of
    /// `serve` nodes, e.g. `serve --workers 0`, on the same database).
    Worker(wetclutch::server::worker_node::WorkerNodeConfig),
    /// Sweep one design over a speed range and print the curve (CSV or JSON) on stdout.
    Sweep(wetclutch::cli::SweepArgs),
    /// Optimise the grooves of a design (docs/model.md §7) and print the result (JSON or Pareto CSV).
    Optimize(wetclutch::cli::optimize::OptimizeArgs),
    /// Fit the model's coefficients to measured drag curves and print the fit (JSON or CSV).
    Calibrate(wetclutch::cli::calibrate::CalibrateArgs),
    /// Propagate tolerances through sweeps (docs/model.md §10) and print each metric's
    /// statistics; `--json` and `--csv` write the whole result and the samples table.
    Tolerance(wetclutch::cli::tolerance::ToleranceArgs),
    /// Map drag over speed × oil temperature [× supply flow] (docs/model.md §11), one sweep per
    /// slice; `--modelica`, `--csv` and `--json` write the Modelica tables, the long-form CSV
    /// and the whole map.
    Map(wetclutch::cli::map::MapArgs),
    /// Copy a live SQLite database consistently while the service runs (restore: start `serve`
    /// on the copy).
    Backup(wetclutch::cli::backup::BackupArgs),
    /// Print the OpenAPI document on stdout.
    Openapi,
    /// API tokens: `token new NAME --scopes read,submit` prints a fresh token and its line
    /// for --api-tokens-file.
    Token(wetclutch::cli::token::TokenArgs),
}

fn main() {
    let cli = Cli::parse();
    init_logs(&cli.log, cli.log_format);
    let code = match cli.command {
        Command::Serve(cfg) => serve(cfg),
        Command::Worker(cfg) => work(cfg),
        Command::Sweep(args) => emit(wetclutch::cli::run_sweep(&args)),
        Command::Optimize(args) => emit(wetclutch::cli::optimize::run_optimize(&args)),
        Command::Calibrate(args) => emit(wetclutch::cli::calibrate::run_calibrate(&args)),
        Command::Tolerance(args) => emit(wetclutch::cli::tolerance::run_tolerance(&args)),
        Command::Map(args) => emit(wetclutch::cli::map::run_map_command(&args)),
        Command::Backup(args) => emit(wetclutch::cli::backup::run_backup(&args)),
        Command::Token(args) => emit(wetclutch::cli::token::run_token(&args)),
        Command::Openapi => {
            print!("{}", wetclutch::api::openapi_json());
            0
        }
    };
    std::process::exit(code);
}

/// Writes a command's output to stdout, or its error to stderr; returns the exit code.
fn emit(result: Result<String, wetclutch::cli::CliError>) -> i32 {
    use std::io::Write;
    match result {
        Ok(out) => {
            let mut stdout = std::io::stdout().lock();
            match stdout
                .write_all(out.as_bytes())
                .and_then(|_| stdout.flush())
            {
                Ok(()) => 0,
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => 0,
                Err(e) => {
                    eprintln!("error: writing the output: {e}");
                    1
                }
            }
        }
        Err(e) => {
            for line in e.lines() {
                eprintln!("{line}");
            }
            e.exit_code()
        }
    }
}

fn runtime() -> Option<tokio::runtime::Runtime> {
    match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => Some(rt),
        Err(e) => {
            eprintln!("error: starting the runtime: {e}");
            None
        }
    }
}

fn work(cfg: wetclutch::server::worker_node::WorkerNodeConfig) -> i32 {
    let Some(runtime) = runtime() else { return 1 };
    runtime.block_on(async move {
        let node = wetclutch::server::worker_node::run_worker_node(
            &cfg,
            wetclutch::server::shutdown_signal(),
        );
        match node.await {
            Ok(()) => 0,
            Err(e) => {
                tracing::error!(error = format!("{e:#}"), "worker node failed");
                1
            }
        }
    })
}

fn serve(cfg: wetclutch::server::ServeConfig) -> i32 {
    let Some(runtime) = runtime() else { return 1 };
    runtime.block_on(async move {
        let app = match wetclutch::server::Application::build(&cfg).await {
            Ok(app) => app,
            Err(e) => {
                tracing::error!(error = format!("{e:#}"), "startup failed");
                return 1;
            }
        };
        match app.run_until(wetclutch::server::shutdown_signal()).await {
            Ok(()) => 0,
            Err(e) => {
                tracing::error!(error = format!("{e:#}"), "server failed");
                1
            }
        }
    })
}
