//! The queue and worker pool below the HTTP layer: kind dispatch, a panicking job, the rescuer
//! and `max_attempts`, the retry backoff, and a worker that lost its lease; each on SQLite and
//! on PostgreSQL.

use std::sync::Arc;
use std::time::{Duration, Instant};

use wetclutch::jobs::worker::{WorkerConfig, WorkerPool};
use wetclutch::jobs::{Executors, JobExecutor, JobFailure, JobResults, JobRun, Progress};
use wetclutch::schema::JobKind;
use wetclutch::store::jobs::{
    Enqueued, JobError, JobState, NewJob, ProgressDetail, ProgressReport,
};
use wetclutch::store::queue::{Beat, RetryBackoff};
use wetclutch::store::Store;

use crate::backends::FreshDatabase;

/// Runs the calibration kind by panicking.
struct Panics;
impl JobExecutor for Panics {
    fn kind(&self) -> JobKind {
        JobKind::Calibration
    }
    fn execute(&self, _: &JobRun<'_>, _: &Progress) -> Result<JobResults, JobFailure> {
        panic!("deliberate test panic")
    }
}

/// Runs the sweep kind by succeeding with no results.
struct Succeeds;
impl JobExecutor for Succeeds {
    fn kind(&self) -> JobKind {
        JobKind::Sweep
    }
    fn execute(&self, _: &JobRun<'_>, _: &Progress) -> Result<JobResults, JobFailure> {
        Ok(JobResults::Nothing)
    }
}

async fn enqueue(store: &Store, kind: JobKind, max_attempts: i64) -> String {
    let job = NewJob {
        kind,
        request: "{}",
        design_id: None,
        priority: 0,
        max_attempts,
        idempotency_key: None,
        request_id: None,
        submitted_by: None,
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

async fn a_panicking_job_fails_alone_and_the_worker_keeps_working(db: FreshDatabase) {
    let store = db.store().await;
    let mut executors = Executors::default();
    executors.register(Arc::new(Panics));
    executors.register(Arc::new(Succeeds));
    let bad = enqueue(&store, JobKind::Calibration, 3).await;
    let good = enqueue(&store, JobKind::Sweep, 3).await;
    let unknown = enqueue(&store, JobKind::Optimization, 3).await;
    let cfg = WorkerConfig {
        workers: 1,
        poll_interval: Duration::from_millis(20),
        ..WorkerConfig::default()
    };
    let pool = WorkerPool::start(store.clone(), executors, cfg);
    let failed = wait_state(&store, &bad, JobState::Failed).await;
    let error = failed.error.unwrap();
    assert!(error.contains("deliberate test panic"), "{error}");
    assert_eq!(failed.attempt, 1, "a panic is permanent, not retried");
    wait_state(&store, &good, JobState::Succeeded).await;
    // Kinds without an executor on this node are left in the queue for a node that has one.
    assert_eq!(
        store.get_job(&unknown).await.unwrap().unwrap().state,
        JobState::Queued
    );
    pool.shutdown().await;
}

async fn expired_leases_are_requeued_until_max_attempts_then_failed(db: FreshDatabase) {
    let store = db.store().await;
    let id = enqueue(&store, JobKind::Sweep, 2).await;
    // A claim whose lease is already over, as if the worker died at once.
    let first = store
        .claim(&[JobKind::Sweep], "w1", -1)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(first.attempt, 1);
    assert!(
        store
            .claim(&[JobKind::Sweep], "w2", 10_000)
            .await
            .unwrap()
            .is_none(),
        "claimed twice"
    );
    assert_eq!(store.reap(500, RetryBackoff::NONE).await.unwrap(), 1);
    let row = store.get_job(&id).await.unwrap().unwrap();
    assert_eq!(row.state, JobState::Queued);
    let second = store
        .claim(&[JobKind::Sweep], "w2", -1)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(second.attempt, 2);
    assert_eq!(store.reap(500, RetryBackoff::NONE).await.unwrap(), 1);
    let row = store.get_job(&id).await.unwrap().unwrap();
    assert_eq!(row.state, JobState::Failed);
    assert!(row.error.unwrap().contains("lease expired"));
    assert!(store
        .claim(&[JobKind::Sweep], "w3", 10_000)
        .await
        .unwrap()
        .is_none());
}

async fn a_worker_that_lost_its_lease_cannot_record_a_verdict(db: FreshDatabase) {
    let store = db.store().await;
    let id = enqueue(&store, JobKind::Sweep, 3).await;
    let stale = store
        .claim(&[JobKind::Sweep], "slow-worker", -1)
        .await
        .unwrap()
        .unwrap();
    store.reap(500, RetryBackoff::NONE).await.unwrap();
    let fresh = store
        .claim(&[JobKind::Sweep], "new-worker", 10_000)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(
        store
            .heartbeat(&stale, 10_000, &ProgressReport::says(0.5, "x"))
            .await
            .unwrap(),
        Beat::Lost
    );
    assert_eq!(
        store
            .heartbeat(&fresh, 10_000, &ProgressReport::says(0.5, "halfway"))
            .await
            .unwrap(),
        Beat::Held { cancel: false }
    );
    assert!(
        !store.succeed(&stale, &JobResults::Nothing).await.unwrap(),
        "stale verdict refused"
    );
    assert!(!store.fail(&stale, &JobError::message("x")).await.unwrap());
    let row = store.get_job(&id).await.unwrap().unwrap();
    assert_eq!((row.state, row.progress), (JobState::Running, 0.5));
    assert_eq!(row.progress_message, "halfway");
    assert!(store.succeed(&fresh, &JobResults::Nothing).await.unwrap());
    assert_eq!(
        store.get_job(&id).await.unwrap().unwrap().state,
        JobState::Succeeded
    );
}

async fn a_requeued_job_waits_out_its_backoff_before_it_is_claimed_again(db: FreshDatabase) {
    let store = db.store().await;
    let id = enqueue(&store, JobKind::Sweep, 5).await;
    let backoff = RetryBackoff {
        first: Duration::from_millis(600),
        max: Duration::from_secs(60),
    };
    // The first attempt's lease is over at once, as if its worker had been killed.
    let first = store
        .claim(&[JobKind::Sweep], "w1", -1)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(first.attempt, 1);
    let rescued = Instant::now();
    assert_eq!(store.reap(500, backoff).await.unwrap(), 1);
    assert_eq!(
        store.get_job(&id).await.unwrap().unwrap().state,
        JobState::Queued
    );
    assert!(
        store
            .claim(&[JobKind::Sweep], "w2", -1)
            .await
            .unwrap()
            .is_none(),
        "claimed again before the backoff passed"
    );
    let second = loop {
        if let Some(job) = store.claim(&[JobKind::Sweep], "w2", -1).await.unwrap() {
            break job;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let waited = rescued.elapsed();
    assert_eq!(second.attempt, 2);
    // The lease clock is whole milliseconds (1 ms of slack), and SQLite computes it from
    // julianday('now') in floating point, which CAST can truncate 1 ms low when the backoff is
    // written: 2 ms of slack in all.
    assert!(waited >= Duration::from_millis(598), "waited {waited:?}");
    // After the second attempt the wait doubles (the first delay × 2^(attempt − 1)); a
    // transient failure reported by the worker waits the same way.
    let retried = Instant::now();
    assert!(store.retry(&second, "flaky", backoff).await.unwrap());
    let third = loop {
        if let Some(job) = store.claim(&[JobKind::Sweep], "w3", 60_000).await.unwrap() {
            break job;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let waited = retried.elapsed();
    assert_eq!(third.attempt, 3);
    assert!(waited >= Duration::from_millis(1199), "waited {waited:?}");
}

async fn the_rescuer_rescues_every_expired_lease_in_batches(db: FreshDatabase) {
    let store = db.store().await;
    use wetclutch::jobs::maintenance::rescuer::{self, RescuerConfig};
    for _ in 0..7 {
        enqueue(&store, JobKind::Sweep, 3).await;
    }
    for i in 0..7 {
        store
            .claim(&[JobKind::Sweep], &format!("w{i}"), -1)
            .await
            .unwrap()
            .expect("claimed");
    }
    let cfg = RescuerConfig {
        batch: 3,
        backoff: RetryBackoff::NONE,
        ..RescuerConfig::default()
    };
    // 7 expired leases in batches of 3: 3 + 3 + 1.
    assert_eq!(rescuer::run_once(&store, &cfg).await.unwrap(), 7);
    assert_eq!(rescuer::run_once(&store, &cfg).await.unwrap(), 0);
    let queued = store
        .list_jobs(&wetclutch::store::jobs::JobFilter {
            state: Some(JobState::Queued),
            limit: 100,
            ..Default::default()
        })
        .await
        .unwrap();
    assert_eq!(queued.len(), 7);
}

/// Four stores on one database, as four nodes, with three claimers each, drain 120 jobs at
/// once: every job is claimed exactly once.
async fn concurrent_claimers_on_separate_connections_never_take_one_job_twice(db: FreshDatabase) {
    let nodes: Vec<Store> = futures::future::join_all((0..4).map(|_| db.store())).await;
    let mut ids = std::collections::HashSet::new();
    for _ in 0..120 {
        ids.insert(enqueue(&nodes[0], JobKind::Sweep, 3).await);
    }
    let claimers = nodes.iter().enumerate().flat_map(|(n, node)| {
        (0..3).map(move |w| {
            let node = node.clone();
            tokio::spawn(async move {
                let owner = format!("node{n}-w{w}");
                let mut mine = vec![];
                while let Some(job) = node.claim(&[JobKind::Sweep], &owner, 60_000).await.unwrap() {
                    assert!(node.succeed(&job, &JobResults::Nothing).await.unwrap());
                    mine.push(job.id);
                }
                mine
            })
        })
    });
    let mut claimed = vec![];
    for handle in claimers.collect::<Vec<_>>() {
        claimed.extend(handle.await.unwrap());
    }
    let unique: std::collections::HashSet<_> = claimed.iter().cloned().collect();
    assert_eq!(claimed.len(), 120, "each job claimed once");
    assert_eq!(unique, ids);
    for node in &nodes {
        node.close().await;
    }
}

/// An event stream's feed on one node sees what another node commits: the claim, each
/// heartbeat's progress (the latest one, at least) and the verdict.
async fn a_change_feed_sees_the_commits_of_another_node(db: FreshDatabase) {
    let api = db.store().await;
    let worker = db.store().await;
    let id = enqueue(&api, JobKind::Sweep, 3).await;
    let row = api.get_job(&id).await.unwrap().unwrap();
    let mut rx = api.follow_job(row, Duration::from_millis(50));
    let job = worker
        .claim(&[JobKind::Sweep], "w", 60_000)
        .await
        .unwrap()
        .unwrap();
    let until = |rx: &mut tokio::sync::watch::Receiver<_>, want: &'static str| {
        let mut rx = rx.clone();
        async move {
            // Well under the PostgreSQL feed's safety poll: only a notification is this fast.
            tokio::time::timeout(
                Duration::from_secs(2),
                rx.wait_for(|r: &Arc<wetclutch::store::jobs::JobRow>| r.progress_message == want),
            )
            .await
            .unwrap_or_else(|_| panic!("the feed never showed {want:?}"))
            .map(|r| r.clone())
            .unwrap()
        }
    };
    assert_eq!(until(&mut rx, "started").await.state, JobState::Running);
    // The progress travels as data beside its sentence, and a verdict clears it.
    let detail = ProgressDetail {
        stage: Some("structure".into()),
        step: Some(3),
        of: Some(20),
        unit: Some("generation".into()),
        hypervolume: Some(0.25),
    };
    let report = ProgressReport {
        detail: detail.clone(),
        ..ProgressReport::says(0.5, "halfway")
    };
    worker.heartbeat(&job, 60_000, &report).await.unwrap();
    let halfway = until(&mut rx, "halfway").await;
    assert_eq!(halfway.progress, 0.5);
    assert_eq!(halfway.progress_detail, detail);
    assert!(worker.succeed(&job, &JobResults::Nothing).await.unwrap());
    let done = until(&mut rx, "done").await;
    assert_eq!(done.state, JobState::Succeeded);
    assert_eq!(done.progress_detail, ProgressDetail::default());
}

crate::on_both_backends!(
    a_panicking_job_fails_alone_and_the_worker_keeps_working,
    expired_leases_are_requeued_until_max_attempts_then_failed,
    a_worker_that_lost_its_lease_cannot_record_a_verdict,
    a_requeued_job_waits_out_its_backoff_before_it_is_claimed_again,
    the_rescuer_rescues_every_expired_lease_in_batches,
    concurrent_claimers_on_separate_connections_never_take_one_job_twice,
    a_change_feed_sees_the_commits_of_another_node,
);
