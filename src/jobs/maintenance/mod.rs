//! The queue's maintenance services, each in one shape: a config with its interval and batch
//! size, a batched `run_once` (the unit tests and the start-up pass call), and a loop that
//! runs it every interval until shutdown (River's "maintenance services").
//!
//! - [`rescuer`]: jobs whose worker stopped heartbeating (crashed, killed, cut off from the
//!   database) go back to the queue after the retry backoff, or fail after `max_attempts`.
//! - [`cleaner`]: finished jobs older than the retention period are deleted with their results.

pub mod cleaner;
pub mod rescuer;

use std::future::Future;
use std::time::Duration;

use tokio::sync::watch;
use tokio::task::JoinHandle;

use crate::store::StoreResult;

/// Runs batches of `batch` items until one comes back short; returns the total.
async fn in_batches<F, Fut>(batch: u32, mut run: F) -> StoreResult<u64>
where
    F: FnMut() -> Fut,
    Fut: Future<Output = StoreResult<u64>>,
{
    let mut total = 0;
    loop {
        let n = run().await?;
        total += n;
        if n < u64::from(batch.max(1)) {
            return Ok(total);
        }
    }
}

/// Calls `pass` now and then every `interval` until `shutdown` becomes true.
fn every<F, Fut>(
    interval: Duration,
    mut shutdown: watch::Receiver<bool>,
    mut pass: F,
) -> JoinHandle<()>
where
    F: FnMut() -> Fut + Send + 'static,
    Fut: Future<Output = ()> + Send,
{
    tokio::spawn(async move {
        loop {
            pass().await;
            tokio::select! {
                _ = tokio::time::sleep(interval) => {}
                _ = shutdown.wait_for(|s| *s) => return,
            }
        }
    })
}
