//! Backpressure and compute budgets: a bounded job queue (429 when full), a grid budget per
//! sweep (422 naming the limit), and a time and concurrency budget for the synchronous
//! `/v1/evaluate`, so no request can tie up the machine or the async reactor.

use std::sync::Arc;
use std::time::Duration;

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use tokio::sync::Semaphore;

use super::error::{ApiError, ApiResult};
use super::AppState;
use crate::schema::{DesignSpec, FieldError};

/// Largest radial_nodes × strips × speed points of one sweep. The engine's work per speed point
/// grows with the grid, so this bounds a job's cost: the reference grid (201 × 36) may sweep up
/// to ~13 800 speeds (the 10 000-point limit binds first), the finest grid (4001 × 720) ~34.
pub const MAX_GRID_WORK: u64 = 100_000_000;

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
        let task = tokio::task::spawn_blocking(move || {
            let out = work();
            drop(permit);
            out
        });
        match tokio::time::timeout(self.evaluate_timeout, task).await {
            Ok(Ok(out)) => Ok(out),
            Ok(Err(e)) => Err(ApiError::Internal(format!("evaluation task: {e}"))),
            Err(_) => Err(ApiError::Timeout(format!(
                "the evaluation exceeded its budget of {} s (--evaluate-timeout-s); use a coarser model or a sweep job",
                self.evaluate_timeout.as_secs_f64()
            ))),
        }
    }
}

/// The grid budget of a sweep of `points` speeds: a 422 naming the limit if it is exceeded.
pub fn check_grid_budget(design: &DesignSpec, points: usize) -> ApiResult<()> {
    let work = u64::from(design.model.radial_nodes)
        .saturating_mul(u64::from(design.model.strips))
        .saturating_mul(points as u64);
    if work > MAX_GRID_WORK {
        return Err(ApiError::Invalid(vec![FieldError::new(
            "design.model",
            format!(
                "radial_nodes × strips × speed points is {work}; the limit is {MAX_GRID_WORK} (use fewer speeds or a coarser grid)"
            ),
        )]));
    }
    Ok(())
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
            super::metrics::metrics().add_queue_rejection();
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

/// Documents 429 on the operations that queue jobs, and 503/504 on `/v1/evaluate`.
pub fn document_limits(doc: &mut utoipa::openapi::OpenApi) {
    use super::auth::{operations_mut, problem_doc};
    for (path, method, op) in operations_mut(doc) {
        if method == "post" && ENQUEUE_ROUTES.contains(&path) {
            op.responses.responses.insert(
                "429".into(),
                problem_doc(
                    "The job queue is full (--max-queued)",
                    &[("Retry-After", "Seconds to wait before retrying")],
                )
                .into(),
            );
        }
        if method == "post" && path == "/v1/evaluate" {
            op.responses.responses.insert(
                "503".into(),
                problem_doc(
                    "Every evaluation slot is in use",
                    &[("Retry-After", "Seconds to wait before retrying")],
                )
                .into(),
            );
            op.responses.responses.insert(
                "504".into(),
                problem_doc("The evaluation exceeded --evaluate-timeout-s", &[]).into(),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_budget_names_the_limit() {
        let mut d = DesignSpec::default();
        assert!(check_grid_budget(&d, 10_000).is_ok());
        d.model.radial_nodes = 4001;
        d.model.strips = 720;
        assert!(check_grid_budget(&d, 34).is_ok());
        match check_grid_budget(&d, 35) {
            Err(ApiError::Invalid(errs)) => {
                assert_eq!(errs[0].field, "design.model");
                assert!(errs[0].message.contains("100000000"), "{}", errs[0].message);
            }
            other => panic!("{other:?}"),
        }
    }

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
