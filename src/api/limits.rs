//! Backpressure and compute budgets: a bounded job queue (429 when full, or when one named
//! token holds its share of it, so one pipeline cannot starve the others) and a time and
//! concurrency budget for the synchronous `/v1/evaluate`, so no request can tie up the machine
//! or the async reactor. (The grid budget of a job is a user range, checked by
//! [`crate::schema::validate`].)

use std::sync::Arc;
use std::time::Duration;

use axum::extract::{MatchedPath, Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use tokio::sync::Semaphore;

use super::auth::Caller;
use super::blocking::run_blocking;
use super::error::{problem_response, ApiError, ApiResult};
use super::AppState;
use crate::store::StoreResult;

/// Routes (templates) whose POST queues a job.
pub const ENQUEUE_ROUTES: [&str; 5] = [
    "/v1/sweeps",
    "/v1/optimizations",
    "/v1/calibrations",
    "/v1/tolerance-studies",
    "/v1/maps",
];

/// Seconds a client is told to wait when the queue is full.
pub const QUEUE_FULL_RETRY_AFTER_S: u64 = 5;

/// The service's budgets.
#[derive(Debug, Clone)]
pub struct Limits {
    /// Jobs in state `queued` at which new submissions are refused.
    pub max_queued: i64,
    /// Jobs in state `queued` at which new submissions of one named token are refused.
    pub max_queued_per_token: i64,
    /// Wall-clock budget of one `/v1/evaluate`.
    pub evaluate_timeout: Duration,
    /// Evaluations that may run at once; more are refused with 503 rather than queued, since a
    /// synchronous caller is better served by a quick "retry later" than by a long wait.
    pub evaluations: Arc<Semaphore>,
}

impl Limits {
    /// The budgets, with each named token's share of the queue the whole of it.
    pub fn new(max_queued: i64, evaluate_timeout: Duration, concurrent_evaluations: usize) -> Self {
        Self {
            max_queued,
            max_queued_per_token: max_queued,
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
/// `max_queued` jobs wait, or while `max_queued_per_token` of its named token's jobs do (the
/// unnamed `--api-token` tokens, operators', meet the global bound only). The counts are read
/// before the insert, so concurrent submissions can overshoot a bound by at most the number of
/// requests in flight.
pub async fn queue_guard(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let enqueues = req.method() == axum::http::Method::POST
        && req
            .extensions()
            .get::<MatchedPath>()
            .is_some_and(|m| ENQUEUE_ROUTES.contains(&m.as_str()));
    if !enqueues {
        return next.run(req).await;
    }
    match refusal(&state, req.extensions().get::<Caller>()).await {
        Ok(None) => next.run(req).await,
        Ok(Some(refused)) => {
            crate::telemetry::metrics().add_queue_rejection();
            refused
        }
        Err(e) => ApiError::from(e).into_response(),
    }
}

/// The 429 of a submission over the global bound or its token's share, if it is.
async fn refusal(state: &AppState, caller: Option<&Caller>) -> StoreResult<Option<Response>> {
    if state.store.count_queued().await? >= state.limits.max_queued {
        return Ok(Some(
            ApiError::QueueFull {
                max_queued: state.limits.max_queued,
                retry_after_s: QUEUE_FULL_RETRY_AFTER_S,
            }
            .into_response(),
        ));
    }
    let Some(name) = caller.and_then(Caller::submitter) else {
        return Ok(None);
    };
    let max = state.limits.max_queued_per_token;
    if state.store.count_queued_by(name).await? < max {
        return Ok(None);
    }
    let mut refused = problem_response(
        StatusCode::TOO_MANY_REQUESTS,
        "token-quota",
        "Token's share of the queue used",
        Some(format!(
            "the token `{name}` has {max} jobs queued (--max-queued-per-token); retry in {QUEUE_FULL_RETRY_AFTER_S} s"
        )),
        vec![],
    );
    refused.headers_mut().insert(
        header::RETRY_AFTER,
        HeaderValue::from(QUEUE_FULL_RETRY_AFTER_S),
    );
    Ok(Some(refused))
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
