//! The RETURNING pattern at the store level, on a real full filesystem.
//!
//! sqlx hands back the first row of `INSERT/UPDATE … RETURNING` read with `fetch_one` or
//! `fetch_optional` before SQLite has finished the statement, and an error from the commit is
//! dropped (sqlx issue #2099). In WAL mode a full disk shows up exactly there: the changed
//! pages are appended to the write-ahead log at commit, and the log cannot grow. Every write of
//! the store that returns rows must therefore report that error to its caller, and must leave
//! nothing behind. And once space is back, the writer connection must commit for real: after a
//! failed COMMIT, sqlx's bookkeeping of open transactions on that connection is off by one, and
//! a connection kept in that state holds every later "committed" write in a transaction that
//! never ends (the claim below would look committed to the writer and not to anyone else).

use sqlx::Row;
use wetclutch::schema::JobKind;
use wetclutch::store::jobs::{CancelOutcome, Enqueued, JobState, NewJob, ProgressReport};
use wetclutch::store::queue::{Beat, JobResults};
use wetclutch::store::{Store, StoreError, Writability, WriteFailureKind};

use crate::tmpfs::{Tmpfs, MIB};

fn new_job(request: &str) -> NewJob<'_> {
    NewJob {
        kind: JobKind::Sweep,
        request,
        design_id: None,
        priority: 0,
        max_attempts: 3,
        idempotency_key: None,
        request_id: None,
        submitted_by: None,
    }
}

async fn enqueued(store: &Store, request: &str) -> String {
    match store.enqueue(&new_job(request)).await.expect("enqueue") {
        Enqueued::Created(row) => row.id,
        other => panic!("{other:?}"),
    }
}

async fn count(db: &sqlx::SqlitePool, table: &str) -> i64 {
    sqlx::query_scalar(&format!("SELECT COUNT(*) FROM {table}"))
        .fetch_one(db)
        .await
        .expect("count")
}

/// The error is a full disk, as the operator would be told.
fn assert_full<T: std::fmt::Debug>(what: &str, r: Result<T, StoreError>) {
    match r {
        Err(e) => assert_eq!(
            WriteFailureKind::of(&e),
            Some(WriteFailureKind::Full),
            "{what}: {e}"
        ),
        Ok(v) => panic!("{what} reported success on a full disk: {v:?}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_returning_write_reports_a_failed_commit_and_leaves_nothing_behind() {
    let Some(fs) = Tmpfs::mount(8 * MIB, "store RETURNING regression") else {
        return;
    };
    let store = Store::open(&fs.db_url("faults.db"), 2).await.expect("open");
    let db = crate::helpers::raw_db(&fs.db_url("faults.db")).await;
    let running_id = enqueued(&store, r#"{"n":1}"#).await;
    let running = store
        .claim(&[JobKind::Sweep], "w", 60_000)
        .await
        .unwrap()
        .expect("claimed");
    assert_eq!(running.id, running_id);
    let queued = enqueued(&store, r#"{"n":2}"#).await;
    let jobs_before = count(&db, "jobs").await;
    let designs_before = count(&db, "designs").await;

    let (filler, filled) = fs.fill("filler");
    assert!(filled > 0, "the filler took the free space");

    // The raw pattern: the row comes back although the commit failed and nothing was stored.
    // This is what makes the test a regression test: the fault really sits at the commit.
    let raw = sqlx::query(
        "INSERT INTO designs (id, name, spec, created_at) VALUES ('raw-pattern', NULL, '{}', 'now') \
         RETURNING id",
    )
    .fetch_optional(&db)
    .await
    .map(|row| row.map(|r| r.get::<String, _>("id")));
    let stored: Option<String> =
        sqlx::query_scalar("SELECT id FROM designs WHERE id = 'raw-pattern'")
            .fetch_optional(&db)
            .await
            .unwrap();
    assert!(stored.is_none(), "the raw insert was not stored");
    assert!(
        matches!(&raw, Ok(Some(id)) if id == "raw-pattern"),
        "sqlx #2099: fetch_optional on a RETURNING insert whose commit fails returns the row \
         (if sqlx now reports the error, this assertion can go): {raw:?}"
    );

    assert_full(
        "enqueue",
        store.enqueue(&new_job(r#"{"n":4}"#)).await.map(|_| ()),
    );
    assert_full(
        "insert_design",
        store
            .insert_design(Some("x"), &wetclutch::schema::DesignSpec::default(), None)
            .await
            .map(|_| ()),
    );
    assert_full(
        "cancel a queued job",
        store.cancel_job(&queued).await.map(|_| ()),
    );
    assert_full(
        "cancel a running job",
        store.cancel_job(&running.id).await.map(|_| ()),
    );
    assert_full(
        "claim",
        store
            .claim(&[JobKind::Sweep], "other", 60_000)
            .await
            .map(|c| c.map(|c| c.id)),
    );
    assert_full(
        "heartbeat",
        store
            .heartbeat(&running, 60_000, &ProgressReport::says(0.5, "half"))
            .await,
    );

    assert_full(
        "succeed",
        store.succeed(&running, &JobResults::Nothing).await,
    );
    assert_eq!(
        store.writability().await.reason().as_deref(),
        Some("the database cannot take writes: the disk is full"),
        "the write probe fails as the writes did"
    );
    assert!(
        store.write_failures(WriteFailureKind::Full) >= 7,
        "every failed write was counted as full: {}",
        store.write_failures(WriteFailureKind::Full)
    );

    // Nothing of it is in the database.
    assert_eq!(count(&db, "jobs").await, jobs_before);
    assert_eq!(count(&db, "designs").await, designs_before);
    let q = store.get_job(&queued).await.unwrap().unwrap();
    assert_eq!((q.state, q.cancel_requested), (JobState::Queued, false));
    let r = store.get_job(&running.id).await.unwrap().unwrap();
    assert_eq!(
        (r.state, r.progress, r.cancel_requested),
        (JobState::Running, 0.0, false)
    );
    let running_jobs: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE state = 'running'")
        .fetch_one(&db)
        .await
        .unwrap();
    assert_eq!(running_jobs, 1, "the failed claim left no job running");

    // Space again: the same writes succeed.
    std::fs::remove_file(&filler).unwrap();
    tokio::time::sleep(wetclutch::store::writes::PROBE_REUSE).await;
    assert_eq!(store.writability().await, Writability::Writable);
    assert_eq!(
        store
            .heartbeat(&running, 60_000, &ProgressReport::says(0.5, "half"))
            .await
            .unwrap(),
        Beat::Held { cancel: false }
    );
    let claimed = store
        .claim(&[JobKind::Sweep], "other", 60_000)
        .await
        .unwrap()
        .expect("a queued job to claim");
    assert_eq!(
        store.get_job(&claimed.id).await.unwrap().unwrap().state,
        JobState::Running
    );
    assert!(matches!(
        store.cancel_job(&running.id).await.unwrap(),
        CancelOutcome::Requested(_)
    ));
    assert!(matches!(
        store.enqueue(&new_job(r#"{"n":4}"#)).await.unwrap(),
        Enqueued::Created(_)
    ));
    store
        .insert_design(Some("x"), &wetclutch::schema::DesignSpec::default(), None)
        .await
        .unwrap();
    assert_eq!(count(&db, "jobs").await, jobs_before + 1);
    assert_eq!(count(&db, "designs").await, designs_before + 1);
    store.close().await;
}
