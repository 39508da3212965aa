//! CPU work off the async reactor: the engine (and the renderers) run on a blocking thread
//! behind a panic guard, so a request can neither stall the reactor nor take the server down.

use std::panic::AssertUnwindSafe;

use super::error::{ApiError, ApiResult};

/// Runs `work` on a blocking thread; a panic is answered 500 (and logged by the error mapping).
pub async fn run_blocking<T: Send + 'static>(
    what: &'static str,
    work: impl FnOnce() -> T + Send + 'static,
) -> ApiResult<T> {
    let joined =
        tokio::task::spawn_blocking(move || std::panic::catch_unwind(AssertUnwindSafe(work))).await;
    match joined {
        Ok(Ok(out)) => Ok(out),
        Ok(Err(_)) => Err(ApiError::Internal(format!("{what} panicked"))),
        Err(e) => Err(ApiError::Internal(format!("{what}: {e}"))),
    }
}
