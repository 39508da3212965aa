//! The rescuer: running jobs whose lease expired (their worker crashed, was killed, or could
//! not write its heartbeats) go back to the queue after the retry backoff, or fail once they
//! have used `max_attempts`, or are cancelled if their user asked.

use std::sync::Arc;
use std::time::Duration;

use tokio::sync::{watch, Notify};
use tokio::task::JoinHandle;
use tracing::{info, warn};

use crate::store::queue::RetryBackoff;
use crate::store::{Store, StoreResult};

#[derive(Debug, Clone, Copy)]
pub struct RescuerConfig {
    /// How often expired leases are looked for.
    pub interval: Duration,
    /// Jobs rescued per transaction, so the writer is never held for long.
    pub batch: u32,
    /// When a rescued job may run again.
    pub backoff: RetryBackoff,
}

impl Default for RescuerConfig {
    fn default() -> Self {
        Self {
            interval: Duration::from_secs(5),
            batch: 500,
            backoff: RetryBackoff::default(),
        }
    }
}

/// Rescues every job whose lease has expired, in batches; returns how many.
pub async fn run_once(store: &Store, cfg: &RescuerConfig) -> StoreResult<u64> {
    super::in_batches(cfg.batch, || store.reap(cfg.batch, cfg.backoff)).await
}

/// Runs [`run_once`] now and every interval until `shutdown`; wakes idle workers after a
/// pass that requeued jobs.
pub fn spawn(
    store: Store,
    cfg: RescuerConfig,
    notify: Arc<Notify>,
    shutdown: watch::Receiver<bool>,
) -> JoinHandle<()> {
    super::every(cfg.interval, shutdown, move || {
        let store = store.clone();
        let notify = notify.clone();
        async move {
            match run_once(&store, &cfg).await {
                Ok(0) => {}
                Ok(n) => {
                    info!(requeued_or_failed = n, "rescued jobs whose lease expired");
                    notify.notify_waiters();
                }
                Err(e) => {
                    warn!(error = %e, "rescuing expired leases failed; retrying next interval")
                }
            }
        }
    })
}
