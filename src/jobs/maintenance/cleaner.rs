//! The cleaner (`--retain-days`): finished jobs older than the retention period are deleted
//! with their results, so a long-running service's database stops growing without bound. Off
//! by default: nothing is ever deleted unless asked for. An optimisation that a saved design
//! came from is kept.

use std::time::Duration;

use tokio::sync::watch;
use tokio::task::JoinHandle;
use tracing::{info, warn};

use crate::store::{Store, StoreResult};

#[derive(Debug, Clone, Copy)]
pub struct CleanerConfig {
    /// Finished jobs are kept this many days.
    pub retain_days: u32,
    /// How often a retention pass runs.
    pub interval: Duration,
    /// Jobs deleted per statement, so the writer is never held for long.
    pub batch: u32,
}

impl CleanerConfig {
    pub fn retaining(retain_days: u32) -> Self {
        Self {
            retain_days,
            interval: Duration::from_secs(3600),
            batch: 500,
        }
    }
}

/// Deletes every finished job past retention, in batches; returns how many.
pub async fn run_once(store: &Store, cfg: &CleanerConfig) -> StoreResult<u64> {
    super::in_batches(cfg.batch, || {
        store.delete_finished(cfg.retain_days, cfg.batch)
    })
    .await
}

/// Runs [`run_once`] now and every interval until `shutdown`.
pub fn spawn(store: Store, cfg: CleanerConfig, shutdown: watch::Receiver<bool>) -> JoinHandle<()> {
    super::every(cfg.interval, shutdown, move || {
        let store = store.clone();
        async move {
            match run_once(&store, &cfg).await {
                Ok(0) => {}
                Ok(jobs) => info!(jobs, retain_days = cfg.retain_days, "deleted finished jobs"),
                Err(e) => {
                    warn!(error = %e, "deleting finished jobs failed; retrying next interval")
                }
            }
        }
    })
}
