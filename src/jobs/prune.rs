//! Retention (`--retain-days`): finished jobs older than the retention period are deleted with
//! their results, once at start and then hourly, so a long-running service's database stops
//! growing without bound. Off by default: nothing is ever deleted unless asked for.

use std::time::Duration;

use tokio::sync::watch;
use tokio::task::JoinHandle;
use tracing::{info, warn};

use crate::store::Store;

/// How often a retention pass runs.
pub const PRUNE_INTERVAL: Duration = Duration::from_secs(3600);

/// Starts the periodic pruning; it ends when `shutdown` becomes true.
pub fn spawn(
    store: Store,
    retain_days: u32,
    mut shutdown: watch::Receiver<bool>,
) -> JoinHandle<()> {
    tokio::spawn(async move {
        loop {
            match store.prune_finished(retain_days).await {
                Ok(p) if p.jobs > 0 => info!(jobs = p.jobs, retain_days, "pruned finished jobs"),
                Ok(_) => {}
                Err(e) => warn!(error = %e, "pruning finished jobs failed; retrying next period"),
            }
            tokio::select! {
                _ = tokio::time::sleep(PRUNE_INTERVAL) => {}
                _ = shutdown.wait_for(|s| *s) => return,
            }
        }
    })
}
