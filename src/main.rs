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
    /// Sweep one design over a speed range and print the curve (CSV or JSON) on stdout.
    Sweep(wetclutch::cli::SweepArgs),
    /// Optimise the grooves of a design (docs/model.md §7) and print the result (JSON or Pareto CSV).
    Optimize(wetclutch::cli::optimize::OptimizeArgs),
    /// Print the OpenAPI document on stdout.
    Openapi,
}

fn main() {
    let cli = Cli::parse();
    init_logs(&cli.log, cli.log_format);
    let code = match cli.command {
        Command::Serve(cfg) => serve(cfg),
        Command::Sweep(args) => emit(wetclutch::cli::run_sweep(&args)),
        Command::Optimize(args) => emit(wetclutch::cli::optimize::run_optimize(&args)),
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

fn serve(cfg: wetclutch::server::ServeConfig) -> i32 {
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("error: starting the runtime: {e}");
            return 1;
        }
    };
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
