//! `wetclutch backup`: a consistent copy of a live SQLite database ([`crate::store::backup`]),
//! taken while the service runs; prints what the copy holds as JSON on stdout.

use std::path::PathBuf;

use super::CliError;
use crate::store::backup::{backup_sqlite, BackupError};

/// Arguments of `wetclutch backup`; every flag is also a `WETCLUTCH_*` environment variable.
#[derive(Debug, Clone, clap::Args)]
pub struct BackupArgs {
    /// The live database, as `serve --database` takes it (`sqlite://path.db`).
    #[arg(
        long,
        env = "WETCLUTCH_DATABASE",
        default_value = "sqlite://wetclutch.db"
    )]
    pub database: String,
    /// The backup file to write; it must not exist.
    #[arg(long, env = "WETCLUTCH_BACKUP_TO")]
    pub to: PathBuf,
}

/// Takes the backup and describes it.
pub fn run_backup(args: &BackupArgs) -> Result<String, CliError> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| CliError::Database(format!("starting the runtime: {e}")))?;
    let summary = runtime
        .block_on(backup_sqlite(&args.database, &args.to))
        .map_err(|e| match e {
            BackupError::Refused(why) => CliError::Refused(why),
            other => CliError::Database(other.to_string()),
        })?;
    let mut out =
        serde_json::to_string_pretty(&summary).map_err(|e| CliError::Database(e.to_string()))?;
    out.push('\n');
    Ok(out)
}
