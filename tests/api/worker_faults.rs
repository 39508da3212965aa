//! Workers whose results cannot be written: the disk fills while sweeps run.
//!
//! The real sweep executor runs under the real worker pool, on a database on a small tmpfs. A
//! thin wrapper around the executor records when each run computes and can hold a finished run
//! back until the test has filled the disk, so each phase happens for certain:
//!
//! - **A**, full for less than a lease: the two runs' results are refused; the workers retry
//!   the write with a backoff, heartbeating in between, and store them once space is back.
//!   Expected: those jobs succeed on their first attempt.
//! - **B**, full for longer than a lease: the write is retried until the lease would run out,
//!   then given up; the job stays `running` (never `succeeded` without its rows) until, with
//!   space back, the reaper requeues it and it runs again. Expected: second attempt.
//! - **C**, full while two runs are still computing (held before the engine starts), for
//!   longer than a lease: the heartbeats fail, and the workers stop those runs before their
//!   leases run out, so that the reruns can never overlap them. Expected: the first runs end
//!   aborted at their first speed point, the second attempts succeed.
//!
//! Throughout: every job ends succeeded exactly once with all its points, within
//! `max_attempts`, and no job is ever computed by two workers at once.

use std::collections::HashMap;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};
use wetclutch::schema::JobKind;

use wetclutch::jobs::maintenance::rescuer::{self, RescuerConfig};
use wetclutch::jobs::sweep::SweepExecutor;
use wetclutch::jobs::worker::{WorkerConfig, WorkerPool};
use wetclutch::jobs::{Executors, JobExecutor, JobFailure, JobResults, JobRun, Progress};
use wetclutch::schema::{DesignSpec, SweepJobRequest};
use wetclutch::store::jobs::{Enqueued, JobState, NewJob};
use wetclutch::store::queue::RetryBackoff;
use wetclutch::store::{now_ms, Store, WriteFailureKind};

use crate::tmpfs::{Tmpfs, MIB};

const SPEEDS: [f64; 3] = [500.0, 1500.0, 3000.0];
const LEASE: Duration = Duration::from_secs(3);

/// Holds finished runs back while closed; counts the runs that reached it and passed it.
#[derive(Default)]
struct Gate {
    state: Mutex<GateState>,
    changed: Condvar,
}

#[derive(Default)]
struct GateState {
    open: bool,
    arrived: usize,
    passed: usize,
}

impl Gate {
    fn set_open(&self, open: bool) {
        self.state.lock().unwrap().open = open;
        self.changed.notify_all();
    }

    fn pass(&self) {
        let mut s = self.state.lock().unwrap();
        s.arrived += 1;
        self.changed.notify_all();
        while !s.open {
            s = self.changed.wait(s).unwrap();
        }
        s.passed += 1;
        self.changed.notify_all();
    }

    /// Waits (on a blocking thread) until `pred` holds of (arrived, passed).
    async fn wait_for(self: &Arc<Self>, what: &str, pred: fn(usize, usize) -> bool) {
        let gate = self.clone();
        let waited = tokio::task::spawn_blocking(move || {
            let s = gate.state.lock().unwrap();
            let (s, timeout) = gate
                .changed
                .wait_timeout_while(s, Duration::from_secs(60), |s| !pred(s.arrived, s.passed))
                .unwrap();
            (timeout.timed_out(), s.arrived, s.passed)
        })
        .await
        .unwrap();
        assert!(!waited.0, "gate: {what} never happened: {waited:?}");
    }
}

/// One run of the executor: its request (unique per job), when it computed, and whether the
/// engine finished (`false`: it was stopped).
type Run = (String, Instant, Instant, bool);

/// The real sweep executor, with a gate after the computation, a gate before it for the
/// requests in `held_before`, and a record of every run.
struct Instrumented {
    gate: Arc<Gate>,
    before: Arc<Gate>,
    held_before: Vec<String>,
    runs: Arc<Mutex<Vec<Run>>>,
}

impl JobExecutor for Instrumented {
    fn kind(&self) -> JobKind {
        JobKind::Sweep
    }

    fn execute(&self, run: &JobRun<'_>, progress: &Progress) -> Result<JobResults, JobFailure> {
        let request = run.request;
        if self.held_before.iter().any(|r| r == request) {
            self.before.pass();
        }
        let start = Instant::now();
        let out = SweepExecutor.execute(run, progress);
        self.gate.pass();
        self.runs
            .lock()
            .unwrap()
            .push((request.to_string(), start, Instant::now(), out.is_ok()));
        out
    }
}

fn request(i: usize) -> String {
    let mut design = DesignSpec::default();
    design.model.radial_nodes = 41;
    design.model.strips = 8;
    design.model.revolutions = 4;
    design.operation.supply_flow_l_min = 1.0 + 0.05 * i as f64;
    serde_json::to_string(&SweepJobRequest {
        preset: None,
        design_id: None,
        design,
        from_rpm: None,
        to_rpm: None,
        step_rpm: None,
        speeds_rpm: Some(SPEEDS.to_vec()),
    })
    .unwrap()
}

async fn enqueue(
    store: &Store,
    i: usize,
    ids: &mut Vec<String>,
    by_request: &mut HashMap<String, String>,
) {
    let req = request(i);
    let job = NewJob {
        kind: JobKind::Sweep,
        request: &req,
        design_id: None,
        priority: 0,
        max_attempts: 3,
        idempotency_key: None,
        request_id: None,
        submitted_by: None,
    };
    let Enqueued::Created(row) = store.enqueue(&job).await.unwrap() else {
        panic!("created")
    };
    by_request.insert(req, row.id.clone());
    ids.push(row.id);
}

async fn scalar(db: &sqlx::SqlitePool, sql: &str) -> i64 {
    sqlx::query_scalar(sql).fetch_one(db).await.expect(sql)
}

async fn wait_until(what: &str, timeout: Duration, mut cond: impl AsyncFnMut() -> bool) {
    let start = Instant::now();
    while !cond().await {
        assert!(start.elapsed() < timeout, "{what} within {timeout:?}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn results_refused_by_a_full_disk_are_stored_later_or_rerun_never_lost_or_doubled() {
    let Some(fs) = Tmpfs::mount(16 * MIB, "worker results on a full disk") else {
        return;
    };
    let store = Store::open(&fs.db_url("workers.db"), 2).await.unwrap();
    let db = crate::helpers::raw_db(&fs.db_url("workers.db")).await;
    let mut ids = vec![];
    let mut by_request = HashMap::new();
    for i in 0..6 {
        enqueue(&store, i, &mut ids, &mut by_request).await;
    }
    let gate = Arc::new(Gate::default());
    let before = Arc::new(Gate::default());
    let runs = Arc::new(Mutex::new(vec![]));
    let mut executors = Executors::default();
    executors.register(Arc::new(Instrumented {
        gate: gate.clone(),
        before: before.clone(),
        held_before: vec![request(6), request(7)],
        runs: runs.clone(),
    }));
    let cfg = WorkerConfig {
        workers: 2,
        lease: LEASE,
        heartbeat: Duration::from_millis(200),
        poll_interval: Duration::from_millis(50),
        shutdown_grace: Duration::from_secs(5),
        retry_backoff: RetryBackoff::NONE,
    };
    let pool = WorkerPool::start(store.clone(), executors, cfg);
    let (_stop_rescuer, stop) = tokio::sync::watch::channel(false);
    let rescuer = RescuerConfig {
        interval: Duration::from_millis(300),
        backoff: RetryBackoff::NONE,
        ..RescuerConfig::default()
    };
    rescuer::spawn(store.clone(), rescuer, pool.notifier(), stop);

    // Phase A: two finished runs meet a full disk for one second.
    gate.wait_for("two runs computed", |arrived, _| arrived == 2)
        .await;
    let (filler, _) = fs.fill("filler-a");
    gate.set_open(true);
    gate.wait_for("both runs handed back their results", |_, passed| {
        passed == 2
    })
    .await;
    gate.set_open(false);
    tokio::time::sleep(Duration::from_secs(1)).await;
    assert_eq!(
        scalar(&db, "SELECT COUNT(*) FROM jobs WHERE state = 'succeeded'").await,
        0,
        "nothing could be stored while the disk was full"
    );
    std::fs::remove_file(&filler).unwrap();

    // Phase B: the next two finished runs meet a full disk for longer than a lease.
    gate.wait_for("two more runs computed", |arrived, _| arrived == 4)
        .await;
    assert_eq!(
        scalar(&db, "SELECT COUNT(*) FROM jobs WHERE state = 'succeeded'").await,
        2,
        "phase A's results were stored once space was back"
    );
    let (filler, _) = fs.fill("filler-b");
    gate.set_open(true);
    wait_until("both leases lapsed", LEASE * 3, async || {
        let sql = format!(
            "SELECT COUNT(*) FROM jobs WHERE state = 'running' AND lease_until < {}",
            now_ms()
        );
        scalar(&db, &sql).await == 2
    })
    .await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    assert_eq!(
        scalar(&db, "SELECT COUNT(*) FROM jobs WHERE state = 'succeeded'").await,
        2,
        "no run was marked succeeded while its rows could not be written"
    );
    assert_eq!(
        scalar(
            &db,
            "SELECT COUNT(*) FROM jobs WHERE state = 'succeeded' AND id NOT IN (SELECT job_id FROM sweep_results)"
        )
        .await,
        0
    );
    std::fs::remove_file(&filler).unwrap();

    // Phase C: two more jobs, once the others are done; their runs are held before computing
    // while the disk is full, until less than a third of their leases is left.
    wait_until("phases A and B done", Duration::from_secs(60), async || {
        scalar(&db, "SELECT COUNT(*) FROM jobs WHERE state = 'succeeded'").await == 6
    })
    .await;
    for i in 6..8 {
        enqueue(&store, i, &mut ids, &mut by_request).await;
    }
    before
        .wait_for("the last two runs held before computing", |arrived, _| {
            arrived == 2
        })
        .await;
    let (filler, _) = fs.fill("filler-c");
    tokio::time::sleep(LEASE * 5 / 6).await;
    before.set_open(true);
    wait_until("the stopped runs' leases lapsed", LEASE * 3, async || {
        let sql = format!(
            "SELECT COUNT(*) FROM jobs WHERE state = 'running' AND lease_until < {}",
            now_ms()
        );
        scalar(&db, &sql).await == 2
    })
    .await;
    assert_eq!(
        scalar(&db, "SELECT COUNT(*) FROM jobs WHERE state = 'succeeded'").await,
        6
    );
    std::fs::remove_file(&filler).unwrap();

    // Space is back for good: every job ends succeeded, with no manual step.
    wait_until("every job succeeded", Duration::from_secs(60), async || {
        scalar(&db, "SELECT COUNT(*) FROM jobs WHERE state = 'succeeded'").await == 8
    })
    .await;
    pool.shutdown().await;

    let attempts: Vec<i64> = {
        let mut v = vec![];
        for id in &ids {
            v.push(store.get_job(id).await.unwrap().unwrap().attempt);
        }
        v
    };
    assert_eq!(
        attempts,
        [1, 1, 2, 2, 1, 1, 2, 2],
        "phase A stored its results on the first attempt, phases B and C ran again"
    );
    for id in &ids {
        let job = store.get_job(id).await.unwrap().unwrap();
        assert_eq!(job.state, JobState::Succeeded);
        assert!(job.attempt <= job.max_attempts);
        assert_eq!(store.sweep_results_problem(id).await.unwrap(), None);
        let report = store.get_sweep_report(id).await.unwrap().unwrap();
        let speeds: Vec<f64> = report.points.iter().map(|p| p.speed_rpm).collect();
        assert_eq!(speeds, SPEEDS);
        let won = scalar(
            &db,
            &format!(
                "SELECT COUNT(*) FROM job_attempts WHERE job_id = '{id}' AND outcome = 'succeeded'"
            ),
        )
        .await;
        assert_eq!(won, 1, "job {id} succeeded once");
    }
    assert_eq!(scalar(&db, "SELECT COUNT(*) FROM sweep_results").await, 8);
    assert_eq!(
        scalar(&db, "SELECT COUNT(*) FROM sweep_points").await,
        8 * SPEEDS.len() as i64
    );
    assert!(store.write_failures(WriteFailureKind::Full) > 0);

    // Phase C's first runs were stopped; every other run finished. Never two runs of one job
    // at once.
    let runs = runs.lock().unwrap().clone();
    let finished = |id: &str| -> Vec<bool> {
        runs.iter()
            .filter(|r| by_request[&r.0] == id)
            .map(|r| r.3)
            .collect()
    };
    assert_eq!(finished(&ids[6]), [false, true]);
    assert_eq!(finished(&ids[7]), [false, true]);
    assert_eq!(runs.len(), 12, "eight jobs, four of them run twice");
    for id in &ids {
        let mut mine: Vec<(Instant, Instant)> = runs
            .iter()
            .filter(|r| &by_request[&r.0] == id)
            .map(|r| (r.1, r.2))
            .collect();
        mine.sort();
        for w in mine.windows(2) {
            assert!(w[0].1 <= w[1].0, "job {id} ran twice at the same time");
        }
    }
    store.close().await;
}
