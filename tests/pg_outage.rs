//! The database server going away (issue 25): two API nodes (`serve --workers 0`) and two
//! `wetclutch worker` processes on a throwaway PostgreSQL take 200 small sweeps, each under an
//! `Idempotency-Key`, while the postmaster is first SIGKILLed and restarted 10 s later, then
//! shut down fast and restarted at once (`pg_ctl restart -m fast`). During each outage the API
//! nodes answer submissions and reads 503 with `Retry-After` and a detail naming the database
//! (never a 500), and `/readyz` is 503; afterwards it is 200 again, without any process
//! restarted by hand. An event stream opened on node A for a sweep running when the server
//! went away (reopened with `Last-Event-ID` if it ends early, as an `EventSource` would) ends
//! with that sweep's success. In the end every acknowledged sweep has succeeded exactly once
//! with its whole curve, no job ran on two workers at once, and no process exited.
//!
//! The server commits synchronously (`PgServer::start_durable`): the throwaway servers of the
//! other tests acknowledge commits before their log is written, which a killed postmaster may
//! lose, and a production server does not run like that. The lease (30 s) outlasts the
//! outage, so a worker keeps a finished result and retries its write within its lease.
//!
//! Without PostgreSQL server binaries the test prints `SKIPPED` and passes; under `CI=true`
//! it fails instead. Loopback only, bounded in time.

mod nodes;

use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::{Duration, Instant};

use nodes::{api_node_args, free_ports, text, wait_healthy, worker_node_args, Database, Processes};
use serde_json::{json, Value};
use wetclutch_pgtest::{PgError, PgServer};

/// The whole test must finish within this (it takes about a minute).
const BUDGET: Duration = Duration::from_secs(240);
const SWEEPS: usize = 200;
/// Sweeps acknowledged before the first outage, and before the second.
const BEFORE_KILL: usize = 70;
const BEFORE_FAST_RESTART: usize = 140;
/// How long the killed server stays down.
const OUTAGE: Duration = Duration::from_secs(10);
/// Longer than an outage plus the pool's acquire timeout (10 s): a worker holding a finished
/// result keeps its lease through the outage.
const LEASE_S: &str = "30";
const API_NODES: [&str; 2] = ["api-a", "api-b"];
const WORKERS: [&str; 2] = ["worker-0", "worker-1"];

/// The coarse grid of the service tests with the rub-impact simulation at every point: tens of
/// milliseconds a sweep, so that workers are inside jobs when the server goes away.
fn sweep_body(n: usize) -> Value {
    json!({
        "design": {"model": {"radial_nodes": 51, "strips": 12, "revolutions": 40, "rub_solver": "simulate"}},
        "speeds_rpm": [4000.0 + 5.0 * n as f64],
    })
}

fn key(n: usize) -> String {
    format!("pg-outage-{n}")
}

/// What the API nodes answered while the server was down.
#[derive(Default)]
struct OutageAnswers {
    submissions_503: usize,
    reads_503: usize,
    not_ready: usize,
}

struct Api {
    client: reqwest::Client,
    bases: Vec<String>,
}

impl Api {
    /// One POST /v1/sweeps of sweep `n` through node `n % 2`: `Ok(id)` on 202; `Err(response)`
    /// on a 503, after checking that it is a problem naming the database with `Retry-After`.
    /// Anything else fails the test.
    async fn try_submit(&self, n: usize) -> Result<String, ()> {
        let r = self
            .client
            .post(format!("{}/v1/sweeps", self.bases[n % 2]))
            .header("Idempotency-Key", key(n))
            .json(&sweep_body(n))
            .send()
            .await
            .expect("the API node answers");
        let status = r.status().as_u16();
        let retry_after = r.headers().get("retry-after").cloned();
        let body: Value = r.json().await.expect("a JSON body");
        match status {
            202 => Ok(body["id"].as_str().expect("id").to_string()),
            503 => {
                check_unavailable(&body, retry_after.is_some(), "POST /v1/sweeps");
                Err(())
            }
            other => panic!("POST /v1/sweeps ({}): {other} {body}", key(n)),
        }
    }

    /// Submits sweep `n` until it is acknowledged (a 503 is retried after a short pause).
    async fn submit(&self, n: usize, deadline: Instant) -> String {
        loop {
            if let Ok(id) = self.try_submit(n).await {
                return id;
            }
            assert!(Instant::now() < deadline, "{} never acknowledged", key(n));
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    }

    /// GET `path` on node `node`: its status, whether it carried `Retry-After`, and its body.
    async fn get(&self, node: usize, path: &str) -> (u16, bool, Value) {
        let r = self
            .client
            .get(format!("{}{path}", self.bases[node]))
            .send()
            .await
            .unwrap_or_else(|e| panic!("GET {path}: {e}"));
        let status = r.status().as_u16();
        let retry_after = r.headers().contains_key("retry-after");
        let body = r.json().await.unwrap_or(Value::Null);
        (status, retry_after, body)
    }

    /// Waits until `/readyz` is 200 on every node.
    async fn wait_ready(&self, deadline: Instant) {
        for node in 0..self.bases.len() {
            loop {
                let (status, _, body) = self.get(node, "/readyz").await;
                if status == 200 {
                    break;
                }
                assert_eq!(status, 503, "/readyz: {body}");
                assert!(
                    Instant::now() < deadline,
                    "node {node} never ready again: {body}"
                );
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
        }
    }

    /// While `outage` runs (it takes the server down and brings it back), keeps submitting
    /// new sweeps from `*next` on, reading an earlier job and asking `/readyz` on every node,
    /// all at once (a request may wait for the pool's acquire timeout); counts the 503s. A
    /// submission acknowledged meanwhile (the server back) is kept in `acknowledged`. Any
    /// answer other than 2xx or 503 fails the test.
    async fn probe_outage(
        &self,
        next: &mut usize,
        earlier_job: &str,
        acknowledged: &mut Vec<(String, usize)>,
        outage: tokio::task::JoinHandle<()>,
    ) -> OutageAnswers {
        let mut answers = OutageAnswers::default();
        let job_path = format!("/v1/jobs/{earlier_job}");
        while !outage.is_finished() {
            let reads = futures::future::join_all(
                (0..self.bases.len()).map(|node| self.get(node, &job_path)),
            );
            let ready = futures::future::join_all(
                (0..self.bases.len()).map(|node| self.get(node, "/readyz")),
            );
            let (submitted, reads, ready) = tokio::join!(self.try_submit(*next), reads, ready);
            match submitted {
                Ok(id) => {
                    acknowledged.push((id, *next));
                    *next += 1;
                }
                Err(()) => answers.submissions_503 += 1,
            }
            for (status, retry_after, body) in reads {
                match status {
                    200 => {}
                    503 => {
                        check_unavailable(&body, retry_after, "GET /v1/jobs/{id}");
                        answers.reads_503 += 1;
                    }
                    other => panic!("GET {job_path} during the outage: {other} {body}"),
                }
            }
            for (status, _, body) in ready {
                match status {
                    200 => {}
                    503 => {
                        let detail = body["detail"].as_str().unwrap_or_default();
                        assert!(detail.contains("database"), "/readyz 503: {body}");
                        answers.not_ready += 1;
                    }
                    other => panic!("/readyz during the outage: {other} {body}"),
                }
            }
        }
        outage.await.expect("the outage task");
        answers
    }
}

/// Follows the event stream of job `id` on `base` until the job's terminal state, as an
/// `EventSource` would: a stream that ends before it is reopened with `Last-Event-ID` (a
/// reopening answered 503 while the server is down is retried). Returns every event's name
/// and state, and how many times the stream was opened.
async fn follow_through_outages(
    base: String,
    id: String,
    deadline: Instant,
) -> (Vec<(String, String)>, usize) {
    use futures::StreamExt;
    let client = reqwest::Client::builder()
        .connect_timeout(Duration::from_secs(10))
        .build()
        .expect("client");
    let (mut events, mut opened, mut last_id) = (vec![], 0, None::<String>);
    loop {
        assert!(
            Instant::now() < deadline,
            "the followed job never finished: {events:?}"
        );
        let mut request = client.get(format!("{base}/v1/jobs/{id}/events"));
        if let Some(last) = &last_id {
            request = request.header("Last-Event-ID", last);
        }
        let r = match request.send().await {
            Ok(r) => r,
            Err(e) => panic!("the API node refused the event stream: {e}"),
        };
        match r.status().as_u16() {
            200 => opened += 1,
            204 => return (events, opened),
            503 => {
                tokio::time::sleep(Duration::from_millis(200)).await;
                continue;
            }
            other => panic!("GET events: {other}"),
        }
        let mut body = r.bytes_stream();
        let mut buf = String::new();
        while let Ok(Some(Ok(chunk))) = tokio::time::timeout_at(deadline.into(), body.next()).await
        {
            buf.push_str(&String::from_utf8_lossy(&chunk));
            while let Some(end) = buf.find("\n\n") {
                let block: String = buf.drain(..end + 2).collect();
                let field = |name: &str| {
                    block
                        .lines()
                        .find_map(|l| l.strip_prefix(name))
                        .map(|v| v.trim().to_string())
                };
                if let (Some(name), Some(data)) = (field("event:"), field("data:")) {
                    let job: Value = serde_json::from_str(&data).expect("event data is a job");
                    let state = job["state"].as_str().unwrap_or_default().to_string();
                    let terminal = matches!(state.as_str(), "succeeded" | "failed" | "cancelled");
                    events.push((name, state));
                    last_id = field("id:");
                    if terminal {
                        return (events, opened);
                    }
                }
            }
        }
    }
}

/// A 503 during an outage: a problem document whose detail names the database, with
/// `Retry-After`.
fn check_unavailable(body: &Value, retry_after: bool, what: &str) {
    assert_eq!(body["status"], 503, "{what}: {body}");
    let detail = body["detail"].as_str().unwrap_or_default();
    assert!(
        detail.contains("database"),
        "{what}: the detail names the database: {body}"
    );
    assert!(retry_after, "{what}: 503 without Retry-After: {body}");
}

/// Every acknowledged job's attempts: exactly one, succeeded, on a worker (the lease outlasts
/// the outage, so none expired).
async fn check_ran_once(db: &Database<'_>, acknowledged: &BTreeSet<String>) {
    let rows = db
        .rows(
            "SELECT job_id, COUNT(*), MAX(outcome), MIN(outcome) FROM job_attempts GROUP BY job_id"
                .into(),
        )
        .await;
    let ran: BTreeSet<String> = rows.iter().map(|r| text(r, 0).to_string()).collect();
    assert_eq!(
        &ran, acknowledged,
        "jobs that never ran, or that nobody submitted"
    );
    for row in &rows {
        assert_eq!(
            (text(row, 1), text(row, 2), text(row, 3)),
            ("1", "succeeded", "succeeded"),
            "job {}: one successful attempt",
            text(row, 0)
        );
    }
    nodes::assert_no_overlapping_attempts(db).await;
}

fn server_or_skip() -> Option<PgServer> {
    match PgServer::start_durable() {
        Ok(server) => Some(server),
        Err(PgError::Unavailable(why)) => {
            eprintln!("SKIPPED pg_outage: {why}");
            None
        }
        Err(e) => panic!("pg_outage: no throwaway PostgreSQL: {e}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_acknowledged_sweep_runs_once_through_a_killed_and_a_fast_restarted_server() {
    let Some(server) = server_or_skip().map(Arc::new) else {
        return;
    };
    let started = Instant::now();
    let deadline = started + BUDGET;
    let db = Database {
        db: server.create_database().expect("a database"),
        server: server.as_ref(),
    };
    let mut processes = Processes::new();
    let ports = free_ports(API_NODES.len());
    let api = Api {
        client: reqwest::Client::builder()
            .timeout(Duration::from_secs(30))
            .build()
            .expect("client"),
        bases: ports
            .iter()
            .map(|p| format!("http://127.0.0.1:{p}"))
            .collect(),
    };
    // Node A first, so that the schema is migrated once before the others start.
    for (node, name) in API_NODES.iter().enumerate() {
        processes.start(name, &api_node_args(db.url(), ports[node], LEASE_S), "warn");
        wait_healthy(
            &api.client,
            &api.bases[node],
            name,
            &mut processes,
            deadline,
        )
        .await;
    }
    for name in WORKERS {
        processes.start(name, &worker_node_args(db.url(), LEASE_S), "info");
    }

    let mut acknowledged: Vec<(String, usize)> = vec![];
    let mut next = 0;
    while next < BEFORE_KILL {
        acknowledged.push((api.submit(next, deadline).await, next));
        next += 1;
    }
    let earlier_job = acknowledged[0].0.clone();
    // A sweep of a few seconds, running when the server goes away, followed on node A
    // through both outages.
    let followed_body = json!({
        "design": {"model": {"rub_solver": "simulate"}},
        "speeds_rpm": (0..400).map(|k| 3000.0 + 4.0 * k as f64).collect::<Vec<f64>>(),
    });
    let r = api
        .client
        .post(format!("{}/v1/sweeps", api.bases[1]))
        .json(&followed_body)
        .send()
        .await
        .expect("POST the followed sweep");
    assert_eq!(r.status(), 202);
    let followed: Value = r.json().await.expect("job");
    let followed = followed["id"].as_str().expect("id").to_string();
    loop {
        let (_, _, job) = api.get(0, &format!("/v1/jobs/{followed}")).await;
        if job["state"] == "running" {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the followed sweep never ran: {job}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let follower = tokio::spawn(follow_through_outages(
        api.bases[0].clone(),
        followed.clone(),
        deadline,
    ));

    // Outage 1: the postmaster SIGKILLed, restarted 10 s later.
    let (_, _, job) = api.get(0, &format!("/v1/jobs/{followed}")).await;
    assert_eq!(
        job["state"], "running",
        "the followed sweep must outlast the moment of the kill"
    );
    server.kill();
    let restarter = Arc::clone(&server);
    let outage = tokio::task::spawn_blocking(move || {
        std::thread::sleep(OUTAGE);
        restarter.restart().expect("the killed server restarts");
    });
    let killed = api
        .probe_outage(&mut next, &earlier_job, &mut acknowledged, outage)
        .await;
    api.wait_ready(deadline).await;
    while next < BEFORE_FAST_RESTART {
        acknowledged.push((api.submit(next, deadline).await, next));
        next += 1;
    }

    // Outage 2: a fast shutdown (open transactions are rolled back, connections cut), and
    // the server started again at once, as `pg_ctl restart -m fast` does. The pool reconnects
    // within a request's wait, so 503s are possible but not required here.
    let restarter = Arc::clone(&server);
    let outage = tokio::task::spawn_blocking(move || {
        restarter.shut_down_fast();
        restarter.restart().expect("the stopped server restarts");
    });
    let fast = api
        .probe_outage(&mut next, &earlier_job, &mut acknowledged, outage)
        .await;
    api.wait_ready(deadline).await;
    while next < SWEEPS {
        acknowledged.push((api.submit(next, deadline).await, next));
        next += 1;
    }

    assert!(
        killed.submissions_503 > 0 && killed.reads_503 > 0 && killed.not_ready > 0,
        "no 503 while the server was down (submissions {}, reads {}, /readyz {})",
        killed.submissions_503,
        killed.reads_503,
        killed.not_ready
    );

    let (events, opened) = follower.await.expect("the follower");
    assert_eq!(
        events.last().map(|(n, s)| (n.as_str(), s.as_str())),
        Some(("state", "succeeded")),
        "the followed job's events end with its success: {events:?}"
    );
    let mut ids: BTreeSet<String> = acknowledged.iter().map(|(id, _)| id.clone()).collect();
    assert_eq!(ids.len(), acknowledged.len(), "two keys named one job");
    ids.insert(followed.clone());
    nodes::wait_all_succeeded(&db, ids.len(), deadline).await;
    let jobs: BTreeSet<String> = db
        .rows("SELECT id FROM jobs".into())
        .await
        .iter()
        .map(|r| text(r, 0).to_string())
        .collect();
    assert_eq!(jobs, ids, "one job per acknowledged key, and no other");
    check_ran_once(&db, &ids).await;
    for (id, n) in &acknowledged {
        let (status, _, sweep) = api.get(n % 2, &format!("/v1/sweeps/{id}")).await;
        assert_eq!(status, 200, "GET /v1/sweeps/{id}: {sweep}");
        let speeds: Vec<f64> = sweep["points"]
            .as_array()
            .expect("points")
            .iter()
            .map(|p| p["speed_rpm"].as_f64().expect("speed_rpm"))
            .collect();
        assert_eq!(
            speeds,
            vec![4000.0 + 5.0 * *n as f64],
            "{id}: its whole curve"
        );
    }
    processes.assert_all_running();
    processes.stop_all(deadline).await;
    eprintln!(
        "pg_outage: {} sweeps; 503s during the kill: {} submissions, {} reads, {} /readyz; \
         during the fast restart: {}, {}, {}; the followed stream opened {} times, {} events; {:.1} s",
        acknowledged.len(),
        killed.submissions_503,
        killed.reads_503,
        killed.not_ready,
        fast.submissions_503,
        fast.reads_503,
        fast.not_ready,
        opened,
        events.len(),
        started.elapsed().as_secs_f64()
    );
}
