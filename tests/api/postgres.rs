//! What only the PostgreSQL backend does: idle workers woken by `NOTIFY` from another node,
//! maintenance passes that one node at a time runs (advisory locks), the statement timeout,
//! nodes migrating one database at once, and the refusal of a newer schema. Each test starts
//! from a fresh database of the throwaway server (`wetclutch-pgtest`).

use std::sync::Arc;
use std::time::{Duration, Instant};

use sqlx::{Connection, PgConnection};
use wetclutch::jobs::worker::{WorkerConfig, WorkerPool};
use wetclutch::jobs::{Executors, JobExecutor, JobFailure, JobResults, JobRun, Progress};
use wetclutch::schema::JobKind;
use wetclutch::store::jobs::{Enqueued, JobState, NewJob};
use wetclutch::store::queue::RetryBackoff;
use wetclutch::store::{advisory_locks, Store, StoreError, StoreOptions, WriteFailureKind};

use crate::backends::FreshDatabase;

struct Succeeds;
impl JobExecutor for Succeeds {
    fn kind(&self) -> JobKind {
        JobKind::Sweep
    }
    fn execute(&self, _: &JobRun<'_>, _: &Progress) -> Result<JobResults, JobFailure> {
        Ok(JobResults::Nothing)
    }
}

fn fresh(test: &str) -> Option<FreshDatabase> {
    wetclutch::telemetry::init_test_logs();
    FreshDatabase::postgres(test)
}

async fn enqueue(store: &Store) -> String {
    let job = NewJob {
        kind: JobKind::Sweep,
        request: "{}",
        design_id: None,
        priority: 0,
        max_attempts: 3,
        idempotency_key: None,
        request_id: None,
        submitted_by: None,
    };
    match store.enqueue(&job).await.unwrap() {
        Enqueued::Created(row) => row.id,
        other => panic!("{other:?}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idle_worker_on_one_node_wakes_when_another_node_queues_a_job() {
    let Some(db) = fresh("an_idle_worker_wakes") else {
        return;
    };
    let worker_node = db.store().await;
    let api_node = db.store().await;
    let mut executors = Executors::default();
    executors.register(Arc::new(Succeeds));
    // A poll far longer than the test: only the notification can wake the worker.
    let pool = WorkerPool::start(
        worker_node.clone(),
        executors,
        WorkerConfig {
            workers: 1,
            poll_interval: Duration::from_secs(600),
            ..WorkerConfig::default()
        },
    );
    // Let the worker find the queue empty and the listener subscribe.
    tokio::time::sleep(Duration::from_millis(500)).await;
    for _ in 0..3 {
        let queued = Instant::now();
        let id = enqueue(&api_node).await;
        loop {
            let row = api_node.get_job(&id).await.unwrap().unwrap();
            if row.state == JobState::Succeeded {
                break;
            }
            assert!(
                queued.elapsed() < Duration::from_secs(10),
                "the job was not run within 10 s of being queued on another node"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
    pool.shutdown().await;
}

/// A claim whose lease is already over, as if its worker died at once.
async fn expired_claim(store: &Store) -> String {
    let id = enqueue(store).await;
    store
        .claim(&[JobKind::Sweep], "gone", -1)
        .await
        .unwrap()
        .unwrap();
    id
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_maintenance_pass_runs_on_one_node_at_a_time() {
    let Some(db) = fresh("a_maintenance_pass_runs_on_one_node_at_a_time") else {
        return;
    };
    let store = db.store().await;
    let id = expired_claim(&store).await;
    // Another node is in the middle of its rescuer pass: it holds the key.
    let mut other = PgConnection::connect(&db.url).await.unwrap();
    let mut tx = other.begin().await.unwrap();
    sqlx::query("SELECT pg_advisory_xact_lock($1)")
        .bind(advisory_locks::RESCUER)
        .execute(&mut *tx)
        .await
        .unwrap();
    assert_eq!(store.reap(100, RetryBackoff::NONE).await.unwrap(), 0);
    assert_eq!(
        store.get_job(&id).await.unwrap().unwrap().state,
        JobState::Running,
        "a node without the key must not reap"
    );
    // The cleaner's key is another key: holding the rescuer's does not stop it.
    assert_eq!(store.delete_finished(0, 10).await.unwrap(), 0);
    tx.commit().await.unwrap();
    assert_eq!(store.reap(100, RetryBackoff::NONE).await.unwrap(), 1);
    assert_eq!(
        store.get_job(&id).await.unwrap().unwrap().state,
        JobState::Queued
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_statement_past_the_timeout_is_cancelled_and_counted_as_busy() {
    let Some(db) = fresh("a_statement_past_the_timeout") else {
        return;
    };
    let options = StoreOptions {
        statement_timeout: Duration::from_millis(300),
        ..StoreOptions::default()
    };
    let store = Store::open_with(&db.url, &options).await.unwrap();
    let id = enqueue(&store).await;
    // Another session holds the job's row lock.
    let mut other = PgConnection::connect(&db.url).await.unwrap();
    let mut tx = other.begin().await.unwrap();
    sqlx::query("SELECT 1 FROM jobs WHERE id = $1 FOR UPDATE")
        .bind(&id)
        .execute(&mut *tx)
        .await
        .unwrap();
    let started = Instant::now();
    let err: StoreError = store.cancel_job(&id).await.unwrap_err();
    let waited = started.elapsed();
    assert!(err.is_unavailable(), "{err}");
    assert_eq!(WriteFailureKind::of(&err), Some(WriteFailureKind::Busy));
    assert_eq!(store.write_failures(WriteFailureKind::Busy), 1);
    assert!(
        waited >= Duration::from_millis(300) && waited < Duration::from_secs(5),
        "cancelled after {waited:?}"
    );
    tx.rollback().await.unwrap();
    store.cancel_job(&id).await.unwrap();
    assert_eq!(
        store.get_job(&id).await.unwrap().unwrap().state,
        JobState::Cancelled
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn nodes_starting_together_migrate_the_database_once() {
    let Some(db) = fresh("nodes_starting_together_migrate_the_database_once") else {
        return;
    };
    let nodes = futures::future::join_all((0..4).map(|_| Store::open(&db.url, 1))).await;
    let nodes: Vec<Store> = nodes.into_iter().map(|n| n.expect("open")).collect();
    let mut conn = PgConnection::connect(&db.url).await.unwrap();
    let applied: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM _sqlx_migrations")
        .fetch_one(&mut conn)
        .await
        .unwrap();
    let shipped = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/migrations/postgres"))
        .unwrap()
        .count() as i64;
    assert_eq!(applied, shipped);
    let id = enqueue(&nodes[1]).await;
    assert!(nodes[3].get_job(&id).await.unwrap().is_some());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_database_migrated_by_a_newer_version_is_refused() {
    let Some(db) = fresh("a_database_migrated_by_a_newer_version_is_refused") else {
        return;
    };
    db.store().await.close().await;
    let mut conn = PgConnection::connect(&db.url).await.unwrap();
    sqlx::query(
        "INSERT INTO _sqlx_migrations (version, description, success, checksum, execution_time) \
         VALUES (99991231000000, 'from the future', TRUE, '\\x00'::bytea, 0)",
    )
    .execute(&mut conn)
    .await
    .unwrap();
    let err = Store::open(&db.url, 1).await.unwrap_err();
    assert!(matches!(err, StoreError::NewerSchema(_)), "{err}");
    assert!(err.to_string().contains("99991231000000"), "{err}");
}
