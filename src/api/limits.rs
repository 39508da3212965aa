//! Backpressure and compute budgets: a bounded job queue (429 when full) and a time and
//! concurrency budget for the synchronous `/v1/evaluate`, so no request can tie up the machine
//! or the async reactor. (The grid budget of a job is a user range, checked by
//! [`crate::schema::validate`].)

use std::sync::Arc;
use std::time::Duration;

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use tokio::sync::Semaphore;

use super::blocking::run_blocking;
use super::error::{ApiError, ApiResult};
use super::AppState;

/// Routes (templates) whose POST queues a job.
pub const ENQUEUE_ROUTES: [&str; 2] = ["/v1/sweeps", "/v1/optimizations"];

/// Seconds a client is told to wait when the queue is full.
pub const QUEUE_FULL_RETRY_AFTER_S: u64 = 5;

/// The service's budgets.
#[derive(Debug, Clone)]
pub struct Limits {
    /// Jobs in state `queued` at which new submissions are refused.
    pub max_queued: i64,
    /// Wall-clock budget of one `/v1/evaluate`.
    pub evaluate_timeout: Duration,
    /// Evaluations that may run at once; more are refused with 503 rather than queued, since a
    /// synchronous caller is better served by a quick "retry later" than by a long wait.
    pub evaluations: Arc<Semaphore>,
}

impl Limits {
    pub fn new(max_queued: i64, evaluate_timeout: Duration, concurrent_evaluations: usize) -> Self {
        Self {
            max_queued,
            evaluate_timeout,
            evaluations: Arc::new(Semaphore::new(concurrent_evaluations.max(1))),
        }
    }

    /// Runs engine work on a blocking thread under the evaluation budget: 503 if every
    /// evaluation slot is taken, 504 if it takes longer than `evaluate_timeout`. On a timeout
    /// the computation cannot be interrupted (the engine has no cancellation point inside one
    /// speed), so it finishes in the background and keeps its slot until then; that is what
    /// bounds the threads a stream of slow requests can occupy.
    pub async fn run_evaluation<T: Send + 'static>(
        &self,
        work: impl FnOnce() -> T + Send + 'static,
    ) -> ApiResult<T> {
        let permit =
            self.evaluations.clone().try_acquire_owned().map_err(|_| {
                ApiError::Busy("every evaluation slot is in use; retry shortly".into())
            })?;
        let task = run_blocking("the evaluation", move || {
            let out = work();
            drop(permit);
            out
        });
        match tokio::time::timeout(self.evaluate_timeout, task).await {
            Ok(out) => out,
            Err(_) => Err(ApiError::Timeout(format!(
                "the evaluation exceeded its budget of {} s (--evaluate-timeout-s); use a coarser model or a sweep job",
                self.evaluate_timeout.as_secs_f64()
            ))),
        }
    }
}

/// Middleware: a POST that would queue a job is answered 429 with `Retry-After` while
/// `max_queued` jobs wait. The count is read before the insert, so concurrent submissions can
/// overshoot the bound by at most the number of requests in flight.
pub async fn queue_guard(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let enqueues = req.method() == axum::http::Method::POST
        && req
            .extensions()
            .get::<MatchedPath>()
            .is_some_and(|m| ENQUEUE_ROUTES.contains(&m.as_str()));
    if !enqueues {
        return next.run(req).await;
    }
    match state.store.count_queued().await {
        Ok(n) if n >= state.limits.max_queued => {
            crate::telemetry::metrics().add_queue_rejection();
            ApiError::QueueFull {
                max_queued: state.limits.max_queued,
                retry_after_s: QUEUE_FULL_RETRY_AFTER_S,
            }
            .into_response()
        }
        Ok(_) => next.run(req).await,
        Err(e) => ApiError::from(e).into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn evaluation_budget_times_out_and_refuses_when_saturated() {
        let limits = Limits::new(10, Duration::from_millis(50), 1);
        let slow = limits.run_evaluation(|| std::thread::sleep(Duration::from_millis(400)));
        assert!(matches!(slow.await, Err(ApiError::Timeout(_))));
        // The timed-out work still holds the only slot.
        assert!(matches!(
            limits.run_evaluation(|| ()).await,
            Err(ApiError::Busy(_))
        ));
        tokio::time::sleep(Duration::from_millis(500)).await;
        assert!(limits.run_evaluation(|| 7).await.is_ok());
    }
}
