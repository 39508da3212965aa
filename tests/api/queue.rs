//! The queue and worker pool below the HTTP layer: kind dispatch, a panicking job, the reaper
//! and `max_attempts`, and a worker that lost its lease.

use std::sync::Arc;
use std::time::Duration;

use futures::future::BoxFuture;
use sqlx::SqliteConnection;
use wetclutch::jobs::queue::{self, Beat};
use wetclutch::jobs::worker::{WorkerConfig, WorkerPool};
use wetclutch::jobs::{Executors, JobExecutor, JobFailure, JobOutput, Progress};
use wetclutch::store::jobs::{Enqueued, JobState, NewJob};
use wetclutch::store::{Store, StoreResult};

struct NoOutput;
impl JobOutput for NoOutput {
    fn write<'a>(
        &'a self,
        _: &'a mut SqliteConnection,
        _: &'a str,
        _: i64,
    ) -> BoxFuture<'a, StoreResult<()>> {
        Box::pin(async { Ok(()) })
    }
}

struct Panics;
impl JobExecutor for Panics {
    fn kind(&self) -> &'static str {
        "test-panic"
    }
    fn execute(&self, _: &str, _: &Progress) -> Result<Box<dyn JobOutput>, JobFailure> {
        panic!("deliberate test panic")
    }
}

struct Succeeds;
impl JobExecutor for Succeeds {
    fn kind(&self) -> &'static str {
        "test-ok"
    }
    fn execute(&self, _: &str, _: &Progress) -> Result<Box<dyn JobOutput>, JobFailure> {
        Ok(Box::new(NoOutput))
    }
}

async fn store() -> (tempfile::TempDir, Store) {
    let dir = tempfile::tempdir().unwrap();
    let url = format!("sqlite://{}", dir.path().join("q.db").display());
    (dir, Store::open(&url, 2).await.unwrap())
}

async fn enqueue(store: &Store, kind: &str, max_attempts: i64) -> String {
    let job = NewJob {
        kind,
        request: "{}",
        design_id: None,
        priority: 0,
        max_attempts,
        idempotency_key: None,
    };
    match store.enqueue(&job).await.unwrap() {
        Enqueued::Created(row) => row.id,
        other => panic!("{other:?}"),
    }
}

async fn wait_state(store: &Store, id: &str, state: JobState) -> wetclutch::store::jobs::JobRow {
    for _ in 0..400 {
        let row = store.get_job(id).await.unwrap().unwrap();
        if row.state == state {
            return row;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    panic!("job {id} never reached {state:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_panicking_job_fails_alone_and_the_worker_keeps_working() {
    let (_dir, store) = store().await;
    let mut executors = Executors::default();
    executors.register(Arc::new(Panics));
    executors.register(Arc::new(Succeeds));
    let bad = enqueue(&store, "test-panic", 3).await;
    let good = enqueue(&store, "test-ok", 3).await;
    let unknown = enqueue(&store, "not-a-kind-this-build-runs", 3).await;
    let cfg = WorkerConfig {
        workers: 1,
        poll_interval: Duration::from_millis(20),
        ..WorkerConfig::default()
    };
    let pool = WorkerPool::start(store.clone(), executors, cfg)
        .await
        .unwrap();
    let failed = wait_state(&store, &bad, JobState::Failed).await;
    let error = failed.error.unwrap();
    assert!(error.contains("deliberate test panic"), "{error}");
    assert_eq!(failed.attempt, 1, "a panic is permanent, not retried");
    wait_state(&store, &good, JobState::Succeeded).await;
    // Kinds without an executor are left in the queue for a build that has one.
    assert_eq!(
        store.get_job(&unknown).await.unwrap().unwrap().state,
        JobState::Queued
    );
    pool.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn expired_leases_are_requeued_until_max_attempts_then_failed() {
    let (_dir, store) = store().await;
    let id = enqueue(&store, "test-ok", 2).await;
    // A claim whose lease is already over, as if the worker died at once.
    let first = queue::claim(&store, &["test-ok"], "w1", -1)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(first.attempt, 1);
    assert!(
        queue::claim(&store, &["test-ok"], "w2", 10_000)
            .await
            .unwrap()
            .is_none(),
        "claimed twice"
    );
    assert_eq!(queue::reap(&store).await.unwrap(), 1);
    let row = store.get_job(&id).await.unwrap().unwrap();
    assert_eq!(row.state, JobState::Queued);
    let second = queue::claim(&store, &["test-ok"], "w2", -1)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(second.attempt, 2);
    assert_eq!(queue::reap(&store).await.unwrap(), 1);
    let row = store.get_job(&id).await.unwrap().unwrap();
    assert_eq!(row.state, JobState::Failed);
    assert!(row.error.unwrap().contains("lease expired"));
    assert!(queue::claim(&store, &["test-ok"], "w3", 10_000)
        .await
        .unwrap()
        .is_none());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_worker_that_lost_its_lease_cannot_record_a_verdict() {
    let (_dir, store) = store().await;
    let id = enqueue(&store, "test-ok", 3).await;
    let stale = queue::claim(&store, &["test-ok"], "slow-worker", -1)
        .await
        .unwrap()
        .unwrap();
    queue::reap(&store).await.unwrap();
    let fresh = queue::claim(&store, &["test-ok"], "new-worker", 10_000)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(
        queue::heartbeat(&store, &stale, 10_000, 0.5, "x")
            .await
            .unwrap(),
        Beat::Lost
    );
    assert_eq!(
        queue::heartbeat(&store, &fresh, 10_000, 0.5, "halfway")
            .await
            .unwrap(),
        Beat::Held { cancel: false }
    );
    assert!(
        !queue::succeed(&store, &stale, &NoOutput).await.unwrap(),
        "stale verdict refused"
    );
    assert!(!queue::fail(
        &store,
        &stale,
        &wetclutch::jobs::JobError {
            message: "x".into(),
            errors: vec![]
        }
    )
    .await
    .unwrap());
    let row = store.get_job(&id).await.unwrap().unwrap();
    assert_eq!((row.state, row.progress), (JobState::Running, 0.5));
    assert_eq!(row.progress_message, "halfway");
    assert!(queue::succeed(&store, &fresh, &NoOutput).await.unwrap());
    assert_eq!(
        store.get_job(&id).await.unwrap().unwrap().state,
        JobState::Succeeded
    );
}
