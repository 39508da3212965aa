//! One optimisation on many machines, as real processes of the built binary on a throwaway
//! PostgreSQL: an API-only node and three `wetclutch worker` nodes fan a direct optimisation's
//! batches out as evaluation parts; one worker is SIGKILLed while it evaluates a part (its
//! lease expires and the part runs again elsewhere). Every artefact of the run is
//! byte-identical to the same request run by one process on SQLite, evaluating in process.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

/// The whole test must finish within this.
const BUDGET: Duration = Duration::from_secs(300);

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("free port")
}

/// The node processes, killed when the test ends, however it ends.
#[derive(Default)]
struct Nodes(Vec<Child>);

impl Nodes {
    fn start(&mut self, args: &[&str], log: &Path) -> u32 {
        let child = Command::new(env!("CARGO_BIN_EXE_wetclutch"))
            .args(args)
            .env_remove("WETCLUTCH_API_TOKENS")
            .env("WETCLUTCH_LOG", "info")
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(log).expect("log file"))
            .spawn()
            .expect("start a node");
        let pid = child.id();
        self.0.push(child);
        pid
    }

    fn kill(&mut self, pid: u32) {
        let child = self
            .0
            .iter_mut()
            .find(|c| c.id() == pid)
            .unwrap_or_else(|| panic!("no node with pid {pid}"));
        child.kill().expect("SIGKILL");
        child.wait().expect("reap");
    }
}

impl Drop for Nodes {
    fn drop(&mut self) {
        for child in &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

struct Api {
    client: reqwest::Client,
    base: String,
}

impl Api {
    async fn up(port: u16, started: Instant) -> Api {
        let api = Api {
            client: reqwest::Client::builder()
                .timeout(Duration::from_secs(30))
                .build()
                .expect("client"),
            base: format!("http://127.0.0.1:{port}"),
        };
        while !api
            .client
            .get(format!("{}/readyz", api.base))
            .send()
            .await
            .is_ok_and(|r| r.status().is_success())
        {
            assert!(started.elapsed() < BUDGET, "{} did not come up", api.base);
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        api
    }

    async fn get(&self, path: &str) -> String {
        let r = self
            .client
            .get(format!("{}{path}", self.base))
            .send()
            .await
            .expect("GET");
        assert_eq!(r.status(), 200, "GET {path}");
        r.text().await.expect("body")
    }

    async fn job(&self, id: &str) -> Value {
        serde_json::from_str(&self.get(&format!("/v1/jobs/{id}")).await).expect("job json")
    }

    async fn submit(&self, body: &Value) -> String {
        let r = self
            .client
            .post(format!("{}/v1/optimizations", self.base))
            .json(body)
            .send()
            .await
            .expect("POST /v1/optimizations");
        assert_eq!(r.status(), 202);
        r.json::<Value>().await.expect("job")["id"]
            .as_str()
            .expect("id")
            .to_string()
    }

    async fn wait_succeeded(&self, id: &str, started: Instant) {
        loop {
            let v = self.job(id).await;
            match v["state"].as_str() {
                Some("succeeded") => return,
                Some("failed" | "cancelled") => panic!("{id}: {v}"),
                _ => {}
            }
            assert!(started.elapsed() < BUDGET, "{id} did not finish: {v}");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// Every served artefact of an optimisation, its id replaced so two runs compare.
    async fn artefacts(&self, id: &str) -> Vec<(&'static str, String)> {
        let mut out = vec![];
        for what in [
            "",
            "/samples",
            "/sensitivity",
            "/pareto",
            "/history",
            "/comparison",
            "/pareto.csv",
            "/pareto.svg",
            "/comparison.svg",
        ] {
            let text = self.get(&format!("/v1/optimizations/{id}{what}")).await;
            out.push((what, text.replace(id, "ID")));
        }
        out
    }
}

/// Sends `sig` (`-STOP`, `-CONT`) to process `pid`.
fn signal(pid: u32, sig: &str) {
    let status = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .expect("kill");
    assert!(status.success(), "kill {sig} {pid}");
}

/// Column `i` of a row from the test server's simple query, as text.
fn col(row: &wetclutch_pgtest::Row, i: usize) -> &str {
    row.get(i).and_then(|v| v.as_deref()).unwrap_or("")
}

/// The process id in a worker's owner name (`<pid>:<process>:<index>`).
fn pid_of(worker: &str) -> u32 {
    worker
        .split(':')
        .next()
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("owner {worker:?} does not start with a pid"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_fanned_out_optimisation_survives_a_killed_worker_byte_identical_to_one_process() {
    let Some(server) = wetclutch_pgtest::shared_or_skip("fan_out_nodes") else {
        return;
    };
    let started = Instant::now();
    let pg = server.create_database().expect("database");
    let dir = tempfile::tempdir().expect("tempdir");
    let sqlite = format!("sqlite://{}", dir.path().join("one.db").display());
    let mut nodes = Nodes::default();
    let (one_port, api_port) = (free_port(), free_port());
    let listen = |port: u16| format!("127.0.0.1:{port}");
    nodes.start(
        &[
            "serve",
            "--listen",
            &listen(one_port),
            "--database",
            &sqlite,
            "--workers",
            "1",
        ],
        &dir.path().join("one.log"),
    );
    nodes.start(
        &[
            "serve",
            "--listen",
            &listen(api_port),
            "--database",
            &pg.url,
            "--workers",
            "0",
        ],
        &dir.path().join("api.log"),
    );
    let one = Api::up(one_port, started).await;
    let api = Api::up(api_port, started).await;
    let worker_args = [
        "worker",
        "--database",
        &pg.url,
        "--workers",
        "1",
        "--lease-s",
        "2",
        "--retry-backoff-s",
        "0",
        "--evaluation-part-size",
        "4",
    ];
    let workers: Vec<u32> = (0..3)
        .map(|k| nodes.start(&worker_args, &dir.path().join(format!("worker-{k}.log"))))
        .collect();

    let body = json!({
        "design": {"model": {"radial_nodes": 61, "strips": 12, "revolutions": 12}},
        "strategy": "joint",
        "mode": "direct",
        "population": 12,
        "generations": 10,
        "seed": 5
    });
    let reference = one.submit(&body).await;
    let fanned = api.submit(&body).await;

    // Kill a worker while it evaluates a part, once the run is under way: freeze the worker
    // seen running a part, check that its attempt is still open, and only then kill it (a
    // part can finish between the query and the signal).
    let running_part = "SELECT a.worker, a.job_id, a.attempt FROM job_attempts a JOIN jobs j ON j.id = a.job_id \
                        WHERE j.kind = 'evaluation' AND j.state = 'running' AND a.finished_at IS NULL \
                        AND a.attempt = j.attempt LIMIT 1";
    let (victim, part) = loop {
        assert!(started.elapsed() < BUDGET, "no part was seen running");
        let progress = api.job(&fanned).await["progress"]["fraction"]
            .as_f64()
            .unwrap_or(0.0);
        let rows = if progress > 0.2 {
            server.query(&pg.name, running_part).expect("query")
        } else {
            vec![]
        };
        let Some(row) = rows.first() else {
            tokio::time::sleep(Duration::from_millis(20)).await;
            continue;
        };
        let (pid, part, attempt) = (
            pid_of(col(row, 0)),
            col(row, 1).to_string(),
            col(row, 2).to_string(),
        );
        signal(pid, "-STOP");
        let still_open = server
            .query(
                &pg.name,
                &format!(
                    "SELECT 1 FROM job_attempts WHERE job_id = '{part}' AND attempt = {attempt} \
                     AND finished_at IS NULL"
                ),
            )
            .expect("query");
        if still_open.is_empty() {
            signal(pid, "-CONT");
            continue;
        }
        break (pid, part);
    };
    assert!(
        workers.contains(&victim),
        "part {part} ran on {victim}, not a worker node"
    );
    nodes.kill(victim);

    one.wait_succeeded(&reference, started).await;
    api.wait_succeeded(&fanned, started).await;
    // The killed worker's part ran again on another worker after its lease expired.
    let attempts = server
        .query(
            &pg.name,
            &format!(
                "SELECT worker, outcome FROM job_attempts WHERE job_id = '{part}' ORDER BY attempt"
            ),
        )
        .expect("attempts");
    let outcomes: Vec<(String, String)> = attempts
        .iter()
        .map(|r| (col(r, 0).to_string(), col(r, 1).to_string()))
        .collect();
    assert_eq!(outcomes.len(), 2, "{outcomes:?}");
    assert_eq!(pid_of(&outcomes[0].0), victim, "{outcomes:?}");
    assert_eq!(outcomes[0].1, "expired", "{outcomes:?}");
    assert_ne!(pid_of(&outcomes[1].0), victim, "{outcomes:?}");
    assert_eq!(outcomes[1].1, "succeeded", "{outcomes:?}");
    // Every worker node took parts.
    let ran = server
        .query(
            &pg.name,
            "SELECT DISTINCT a.worker FROM job_attempts a JOIN jobs j ON j.id = a.job_id \
             WHERE j.kind = 'evaluation'",
        )
        .expect("workers");
    let pids: std::collections::BTreeSet<u32> = ran.iter().map(|r| pid_of(col(r, 0))).collect();
    assert_eq!(pids.len(), 3, "{pids:?}");

    let (want, got) = tokio::join!(one.artefacts(&reference), api.artefacts(&fanned));
    for ((what, w), (_, g)) in want.iter().zip(&got) {
        assert_eq!(g, w, "artefact {what:?} differs from the one-process run");
    }
}
