//! Scale-out on PostgreSQL (issue 13), as real processes of the built binary on one throwaway
//! database: two API nodes (`serve --workers 0`) take 300 small sweeps, alternately, each
//! under an `Idempotency-Key`, and three `wetclutch worker` processes run them; one worker is
//! SIGKILLed twice in the middle of a job and restarted each time. Afterwards every
//! acknowledged job has succeeded exactly once with its whole curve, the attempts table shows
//! no job on two workers at once, a key repeated through the other node named the same job,
//! and an event stream opened on node A followed a job submitted through node B, run by a
//! worker, from its queued state through its progress to its end.
//!
//! Without PostgreSQL server binaries the test prints `SKIPPED` and passes; under `CI=true`
//! it fails instead (`wetclutch_pgtest::shared_or_skip`). Loopback only, bounded in time.

mod nodes;

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use futures::StreamExt;
use nodes::{api_node_args, free_ports, pid_of, text, worker_node_args, Database, Processes};
use serde_json::{json, Value};
use tokio::sync::mpsc;

/// The whole test must finish within this (it takes well under a minute).
const BUDGET: Duration = Duration::from_secs(150);
const SWEEPS: usize = 300;
/// The sweeps go in this many batches; the victim is killed after each batch but the last, so
/// there is always queued work for it to be caught in and for its restart to take.
const BATCHES: usize = 3;
/// Every this many sweeps, one is submitted again (same key, same body) through the other node.
const REPLAY_EVERY: usize = 30;
const WORKERS: [&str; 3] = ["worker-0", "worker-1", "worker-2"];
/// The worker that is SIGKILLed (and restarted) twice.
const VICTIM: &str = "worker-0";
/// Short, so that a killed worker's job is rescued within seconds.
const LEASE_S: &str = "2";
/// How long a frozen worker is left before the database is read: whatever it had sent before
/// it froze has reached the database by then.
const SETTLE: Duration = Duration::from_millis(200);
const A: usize = 0;
const B: usize = 1;

/// The small sweeps' design: the coarse grid of the service tests (tests/api/helpers.rs
/// `small_design`) with the rub-impact simulation at every point, so that a point takes tens
/// of milliseconds: while work is queued, a worker is inside a job nearly all the time, which
/// is where [`kill_mid_job`] catches it.
fn small_design() -> Value {
    json!({"model": {"radial_nodes": 51, "strips": 12, "revolutions": 80, "rub_solver": "simulate"}})
}

/// The speeds of the `n`th small sweep: one or two, ascending, from 4000 rpm up (where the
/// simulation costs most), the first one of its own, so that no two requests are equal.
fn small_sweep_speeds(n: usize) -> Vec<f64> {
    (0..1 + n % 2)
        .map(|k| 4000.0 + 5.0 * n as f64 + 400.0 * k as f64)
        .collect()
}

fn sweep_body(speeds: &[f64]) -> Value {
    json!({"design": small_design(), "speeds_rpm": speeds})
}

/// The speeds of the followed sweep: 400 points, each simulated on the full design, a few
/// seconds of work, so that its worker's heartbeats report progress while it runs.
fn followed_sweep_speeds() -> Vec<f64> {
    (0..400).map(|k| 3000.0 + 4.0 * k as f64).collect()
}

fn followed_sweep_body(speeds: &[f64]) -> Value {
    json!({"design": {"model": {"rub_solver": "simulate"}}, "speeds_rpm": speeds})
}

fn key(n: usize) -> String {
    format!("scale-out-{n}")
}

/// An acknowledged submission.
struct Accepted {
    id: String,
    replayed: bool,
}

/// The two API nodes over HTTP.
struct Api {
    client: reqwest::Client,
    bases: [String; 2],
}

impl Api {
    fn url(&self, node: usize, path: &str) -> String {
        format!("{}{path}", self.bases[node])
    }

    /// Waits until `node` answers `/healthz`; fails at once, with its log, if it exits.
    async fn wait_healthy(
        &self,
        node: usize,
        name: &str,
        processes: &mut Processes,
        started: Instant,
    ) {
        nodes::wait_healthy(
            &self.client,
            &self.bases[node],
            name,
            processes,
            started + BUDGET,
        )
        .await;
    }

    /// POST /v1/sweeps through `node` under the idempotency key `key`; it must be answered 202.
    async fn submit(&self, node: usize, body: &Value, key: &str) -> Accepted {
        let r = self
            .client
            .post(self.url(node, "/v1/sweeps"))
            .header("Idempotency-Key", key)
            .json(body)
            .send()
            .await
            .expect("POST /v1/sweeps");
        let status = r.status();
        let replayed = r
            .headers()
            .get("idempotent-replayed")
            .is_some_and(|v| v == "true");
        let text = r.text().await.expect("body");
        assert_eq!(status, 202, "POST /v1/sweeps ({key}): {text}");
        let job: Value = serde_json::from_str(&text).expect("job json");
        Accepted {
            id: job["id"].as_str().expect("id").to_string(),
            replayed,
        }
    }

    /// GET /v1/sweeps/{id} through `node`: the finished sweep.
    async fn sweep(&self, node: usize, id: &str) -> Value {
        let r = self
            .client
            .get(self.url(node, &format!("/v1/sweeps/{id}")))
            .send()
            .await
            .expect("GET sweep");
        let status = r.status();
        let text = r.text().await.expect("body");
        assert_eq!(status, 200, "GET /v1/sweeps/{id}: {text}");
        serde_json::from_str(&text).expect("sweep json")
    }
}

/// Follows the event stream at `url`, sending each event's name and data to `events` as it
/// arrives, until the server ends the stream (or the budget runs out). The channel closes when
/// this returns.
async fn follow_events(
    url: String,
    events: mpsc::UnboundedSender<(String, Value)>,
    deadline: Instant,
) {
    // No total timeout: the stream lasts as long as the job.
    let client = reqwest::Client::builder()
        .connect_timeout(Duration::from_secs(10))
        .build()
        .expect("client");
    let r = client.get(&url).send().await.expect("GET events");
    assert_eq!(r.status(), 200, "GET {url}");
    let mut body = r.bytes_stream();
    let mut buf = String::new();
    while let Ok(Some(chunk)) = tokio::time::timeout_at(deadline.into(), body.next()).await {
        let Ok(chunk) = chunk else { return };
        buf.push_str(&String::from_utf8_lossy(&chunk));
        while let Some(end) = buf.find("\n\n") {
            let block: String = buf.drain(..end + 2).collect();
            let name = block.lines().find_map(|l| l.strip_prefix("event:"));
            let data = block.lines().find_map(|l| l.strip_prefix("data:"));
            if let (Some(name), Some(data)) = (name, data) {
                let job = serde_json::from_str(data.trim()).expect("event data json");
                let _ = events.send((name.trim().to_string(), job));
            }
        }
    }
}

/// SIGKILLs the worker `name` in the middle of a job and returns the owner name of the attempt
/// it cut short with the attempt's job. A small sweep runs for tens of milliseconds, so the
/// moment is made exact instead of hoped for: the worker is frozen (SIGSTOP), the database is
/// read once what the worker had sent has landed, and the worker is killed only if it holds an
/// unfinished attempt; otherwise it is thawed and caught again a moment later. While frozen it
/// can finish nothing, so the attempt it holds is the one the kill interrupts.
async fn kill_mid_job(
    processes: &mut Processes,
    name: &str,
    db: &Database<'_>,
    started: Instant,
) -> (String, String) {
    let pid = processes.pid(name);
    loop {
        processes.signal(name, libc::SIGSTOP);
        tokio::time::sleep(SETTLE).await;
        let held = db
            .rows(format!(
                "SELECT worker, job_id FROM job_attempts \
                 WHERE worker LIKE '{pid}:%' AND finished_at IS NULL"
            ))
            .await;
        if let Some(row) = held.first() {
            processes.kill(name);
            return (text(row, 0).to_string(), text(row, 1).to_string());
        }
        processes.signal(name, libc::SIGCONT);
        let unfinished = db
            .rows("SELECT COUNT(*) FROM jobs WHERE state IN ('queued', 'running')".into())
            .await;
        assert_ne!(
            text(&unfinished[0], 0),
            "0",
            "the queue ran dry before {name} (pid {pid}) was caught running a job"
        );
        assert!(
            started.elapsed() < BUDGET,
            "{name} (pid {pid}) was never caught running a job"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// One row of `job_attempts`.
struct Attempt {
    worker: String,
    outcome: Option<String>,
    finished: bool,
}

/// Every job ran exactly once to success, and only on worker processes: its last attempt, and
/// no other, succeeded; every other attempt was cut short by one of the kills (`expired`, on
/// a killed process); each kill's interrupted job is among them; and no two attempts of a job
/// overlap in time, so no job ran on two workers at once.
async fn check_attempts(
    db: &Database<'_>,
    acknowledged: &BTreeSet<String>,
    worker_pids: &BTreeSet<u32>,
    interrupted: &[(String, String)],
) {
    let mut attempts: BTreeMap<String, Vec<Attempt>> = BTreeMap::new();
    let rows = db
        .rows(
            "SELECT job_id, worker, outcome, finished_at FROM job_attempts ORDER BY job_id, attempt"
                .into(),
        )
        .await;
    for row in &rows {
        attempts
            .entry(text(row, 0).to_string())
            .or_default()
            .push(Attempt {
                worker: text(row, 1).to_string(),
                outcome: row[2].clone(),
                finished: row[3].is_some(),
            });
    }
    assert_eq!(
        attempts.keys().cloned().collect::<BTreeSet<_>>(),
        *acknowledged,
        "attempts of jobs nobody submitted, or jobs that never ran"
    );
    let killed: BTreeSet<u32> = interrupted.iter().map(|(w, _)| pid_of(w)).collect();
    for (job, runs) in &attempts {
        for run in runs {
            assert!(
                run.finished,
                "{job}: an attempt never ended: {}",
                run.worker
            );
            assert!(
                worker_pids.contains(&pid_of(&run.worker)),
                "{job} ran on {}, not a worker node",
                run.worker
            );
        }
        let (last, earlier) = runs.split_last().expect("at least one attempt");
        assert_eq!(
            last.outcome.as_deref(),
            Some("succeeded"),
            "{job}: last attempt"
        );
        for run in earlier {
            assert_eq!(
                run.outcome.as_deref(),
                Some("expired"),
                "{job}: an attempt before the successful one on {}",
                run.worker
            );
            assert!(
                killed.contains(&pid_of(&run.worker)),
                "{job}: the lease of {} expired, but that process was never killed",
                run.worker
            );
        }
    }
    for (worker, job) in interrupted {
        let runs = &attempts[job];
        assert!(
            runs.iter()
                .any(|r| &r.worker == worker && r.outcome.as_deref() == Some("expired")),
            "{job}: the attempt the kill of {worker} interrupted is not expired"
        );
        let last = runs.last().expect("an attempt");
        assert_ne!(
            pid_of(&last.worker),
            pid_of(worker),
            "{job} succeeded on the process that was killed running it"
        );
    }
    nodes::assert_no_overlapping_attempts(db).await;
}

/// The followed job's stream on node A: its queued state first (read before any worker
/// existed), then what it heard of the worker's run through the database, progress
/// included, and last its success, after which the server ended the stream.
fn check_followed_events(id: &str, events: &[(String, Value)]) {
    let names_and_states: Vec<(&str, &str)> = events
        .iter()
        .map(|(name, job)| (name.as_str(), job["state"].as_str().unwrap_or("")))
        .collect();
    for (_, job) in events {
        assert_eq!(job["id"], id, "an event of another job: {job}");
    }
    let (last, before) = names_and_states.split_last().expect("events");
    assert_eq!(
        *last,
        ("state", "succeeded"),
        "the stream must end with the job's terminal state: {names_and_states:?}"
    );
    assert!(
        before
            .iter()
            .all(|(_, s)| !matches!(*s, "succeeded" | "failed" | "cancelled")),
        "a terminal state before the last event: {names_and_states:?}"
    );
    assert!(
        before.contains(&("progress", "running")),
        "no progress of the running job reached node A: {names_and_states:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_api_nodes_and_three_workers_on_postgres_run_every_job_once() {
    let Some(server) = wetclutch_pgtest::shared_or_skip("scale_out") else {
        return;
    };
    let started = Instant::now();
    let deadline = started + BUDGET;
    let db = Database {
        server,
        db: server
            .create_database()
            .expect("a database of the test's own"),
    };
    let mut processes = Processes::new();
    let ports = free_ports(2);
    let (port_a, port_b) = (ports[0], ports[1]);
    let api = Api {
        client: reqwest::Client::builder()
            .timeout(Duration::from_secs(20))
            .build()
            .expect("client"),
        bases: [port_a, port_b].map(|p| format!("http://127.0.0.1:{p}")),
    };
    // Node A first, so that the schema is migrated once before the others start.
    processes.start("api-a", &api_node_args(db.url(), port_a, LEASE_S), "warn");
    api.wait_healthy(A, "api-a", &mut processes, started).await;
    processes.start("api-b", &api_node_args(db.url(), port_b, LEASE_S), "warn");
    api.wait_healthy(B, "api-b", &mut processes, started).await;

    // The followed job is queued through B before any worker exists, so the stream on A begins
    // with its queued state, and all it shows after that it learned from other processes.
    let followed_speeds = followed_sweep_speeds();
    let followed = api
        .submit(
            B,
            &followed_sweep_body(&followed_speeds),
            "scale-out-followed",
        )
        .await
        .id;
    let followed_curve = (followed.clone(), followed_speeds);
    let (events_tx, mut events_rx) = mpsc::unbounded_channel();
    tokio::spawn(follow_events(
        api.url(A, &format!("/v1/jobs/{followed}/events")),
        events_tx,
        deadline,
    ));
    let first = tokio::time::timeout_at(deadline.into(), events_rx.recv())
        .await
        .expect("the stream on A sent nothing")
        .expect("the stream on A ended before its first event");
    assert_eq!(
        (first.0.as_str(), first.1["state"].as_str()),
        ("state", Some("queued")),
        "first event: {first:?}"
    );
    let mut events = vec![first];

    let mut worker_pids = BTreeSet::new();
    for name in WORKERS {
        worker_pids.insert(processes.start(name, &worker_node_args(db.url(), LEASE_S), "info"));
    }

    // The sweeps, alternately through A and B, in batches; after each batch but the last the
    // victim is killed in the middle of a job and restarted.
    let mut sweeps: Vec<(String, Vec<f64>)> = vec![];
    let mut interrupted = vec![];
    for batch in 0..BATCHES {
        for n in batch * SWEEPS / BATCHES..(batch + 1) * SWEEPS / BATCHES {
            let speeds = small_sweep_speeds(n);
            let accepted = api.submit(n % 2, &sweep_body(&speeds), &key(n)).await;
            assert!(!accepted.replayed, "{} is a new key", key(n));
            sweeps.push((accepted.id, speeds));
        }
        if batch + 1 < BATCHES {
            interrupted.push(kill_mid_job(&mut processes, VICTIM, &db, started).await);
            worker_pids.insert(processes.start(
                VICTIM,
                &worker_node_args(db.url(), LEASE_S),
                "info",
            ));
        }
    }
    // A key repeated through the other node names the same job (queued, running or done).
    for n in (0..SWEEPS).step_by(REPLAY_EVERY) {
        let again = api
            .submit(1 - n % 2, &sweep_body(&sweeps[n].1), &key(n))
            .await;
        assert_eq!(
            again.id,
            sweeps[n].0,
            "{} replayed on the other node",
            key(n)
        );
        assert!(again.replayed, "{}: Idempotent-Replayed", key(n));
    }

    let acknowledged: BTreeSet<String> = sweeps
        .iter()
        .map(|(id, _)| id.clone())
        .chain([followed.clone()])
        .collect();
    assert_eq!(acknowledged.len(), SWEEPS + 1, "two keys got one job");
    nodes::wait_all_succeeded(&db, acknowledged.len(), deadline).await;
    let jobs: BTreeSet<String> = db
        .rows("SELECT id FROM jobs".into())
        .await
        .iter()
        .map(|r| text(r, 0).to_string())
        .collect();
    assert_eq!(jobs, acknowledged, "one job per key, and no other");
    check_attempts(&db, &acknowledged, &worker_pids, &interrupted).await;

    // Every curve is complete, read through either node.
    for (n, (id, speeds)) in sweeps.iter().chain([&followed_curve]).enumerate() {
        let sweep = api.sweep(n % 2, id).await;
        let points: Vec<f64> = sweep["points"]
            .as_array()
            .expect("points")
            .iter()
            .map(|p| p["speed_rpm"].as_f64().expect("speed_rpm"))
            .collect();
        assert_eq!(&points, speeds, "{id}: the curve's speeds");
    }

    while let Some(event) = tokio::time::timeout_at(deadline.into(), events_rx.recv())
        .await
        .expect("the stream on A did not end after the job had")
    {
        events.push(event);
    }
    check_followed_events(&followed, &events);

    processes.stop_all(deadline).await;
    eprintln!(
        "scale_out: {} jobs, {} interrupted by SIGKILL, {:.1} s",
        acknowledged.len(),
        interrupted.len(),
        started.elapsed().as_secs_f64()
    );
}
