//! API and worker nodes on one database, as real processes of the built binary: an API-only
//! `serve --workers 0` takes the submissions, two `wetclutch worker` processes run them. Every
//! job runs once, on a worker node, and both nodes take work; a worker node stopped with
//! SIGTERM while a job runs on it gives the job back after its grace period (without spending
//! one of the job's attempts), and the other node finishes it. Loopback only, bounded in time.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

/// The whole test must finish within this.
const BUDGET: Duration = Duration::from_secs(180);

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("free port")
}

fn log_file(dir: &Path, name: &str) -> std::fs::File {
    std::fs::File::create(dir.join(name)).expect("log file")
}

fn start_api_node(db: &str, port: u16, dir: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_wetclutch"))
        .args(["serve", "--listen", &format!("127.0.0.1:{port}")])
        .args(["--database", db, "--workers", "0", "--lease-s", "2"])
        .env_remove("WETCLUTCH_API_TOKENS")
        .env("WETCLUTCH_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(log_file(dir, "api.log"))
        .spawn()
        .expect("start the API node")
}

fn start_worker_node(db: &str, dir: &Path, name: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_wetclutch"))
        .args([
            "worker",
            "--database",
            db,
            "--workers",
            "1",
            "--lease-s",
            "2",
        ])
        .args(["--shutdown-grace-s", "1", "--retry-backoff-s", "0"])
        .env("WETCLUTCH_LOG", "info")
        .stdout(Stdio::null())
        .stderr(log_file(dir, name))
        .spawn()
        .expect("start a worker node")
}

fn sigterm(child: &Child) {
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
}

/// The process id in a worker's owner name (`<pid>:<process>:<index>`).
fn pid_of(worker: &str) -> u32 {
    worker
        .split(':')
        .next()
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("owner {worker:?} does not start with a pid"))
}

struct Cluster {
    client: reqwest::Client,
    base: String,
    db: sqlx::SqlitePool,
}

impl Cluster {
    async fn submit(&self, body: &Value) -> String {
        let r = self
            .client
            .post(format!("{}/v1/sweeps", self.base))
            .json(body)
            .send()
            .await
            .expect("POST /v1/sweeps");
        assert_eq!(r.status(), 202);
        let v: Value = r.json().await.expect("job");
        v["id"].as_str().expect("id").to_string()
    }

    async fn job(&self, id: &str) -> Value {
        self.client
            .get(format!("{}/v1/jobs/{id}", self.base))
            .send()
            .await
            .expect("GET job")
            .json()
            .await
            .expect("job json")
    }

    async fn wait_state(&self, id: &str, wanted: &str, started: Instant) -> Value {
        loop {
            let v = self.job(id).await;
            if v["state"] == wanted {
                return v;
            }
            assert!(
                !matches!(v["state"].as_str(), Some("failed" | "cancelled")),
                "{id}: {v}"
            );
            assert!(started.elapsed() < BUDGET, "{id} never {wanted}: {v}");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// `(worker, outcome)` of every attempt of a job, in order.
    async fn attempts(&self, id: &str) -> Vec<(String, Option<String>)> {
        sqlx::query_as("SELECT worker, outcome FROM job_attempts WHERE job_id = ? ORDER BY attempt")
            .bind(id)
            .fetch_all(&self.db)
            .await
            .expect("attempts")
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn worker_nodes_share_the_queue_and_hand_back_work_on_sigterm() {
    let started = Instant::now();
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}", dir.path().join("nodes.db").display());
    let port = free_port();
    let mut api = start_api_node(&db, port, dir.path());
    let base = format!("http://127.0.0.1:{port}");
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(20))
        .build()
        .expect("client");
    loop {
        if let Ok(r) = client.get(format!("{base}/healthz")).send().await {
            if r.status().is_success() {
                break;
            }
        }
        assert!(started.elapsed() < BUDGET, "the API node did not come up");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let mut a = start_worker_node(&db, dir.path(), "worker-a.log");
    let mut b = start_worker_node(&db, dir.path(), "worker-b.log");
    let nodes = [a.id(), b.id()];
    let cluster = Cluster {
        client,
        base,
        db: sqlx::sqlite::SqlitePoolOptions::new()
            .max_connections(1)
            .connect(&db)
            .await
            .expect("open the database file directly"),
    };

    // Small sweeps: each runs exactly once, on a worker node, and both nodes take some.
    let mut ids = vec![];
    for n in 0..24 {
        let speeds: Vec<f64> = (0..6)
            .map(|k| 400.0 + 700.0 * k as f64 + n as f64)
            .collect();
        ids.push(
            cluster
                .submit(&json!({"preset": "radial", "speeds_rpm": speeds}))
                .await,
        );
    }
    let mut ran_on = std::collections::BTreeSet::new();
    for id in &ids {
        cluster.wait_state(id, "succeeded", started).await;
        let attempts = cluster.attempts(id).await;
        assert_eq!(attempts.len(), 1, "{id} ran more than once: {attempts:?}");
        assert_eq!(attempts[0].1.as_deref(), Some("succeeded"));
        let pid = pid_of(&attempts[0].0);
        assert!(nodes.contains(&pid), "{id} ran on {pid}, not a worker node");
        ran_on.insert(pid);
    }
    assert_eq!(ran_on.len(), 2, "only one worker node took work");

    // A long sweep (751 simulated rubbing speeds, seconds of work): SIGTERM the node running
    // it. Past its 1 s grace it gives the job back, and the other node runs it to the end.
    let speeds: Vec<f64> = (0..751).map(|k| 3000.0 + 4.0 * k as f64).collect();
    let long = cluster
        .submit(&json!({
            "design": {"model": {"rub_solver": "simulate"}},
            "speeds_rpm": speeds,
        }))
        .await;
    cluster.wait_state(&long, "running", started).await;
    let first = cluster.attempts(&long).await;
    let runner = pid_of(&first[0].0);
    let (stopped, other) = if runner == nodes[0] {
        (&mut a, &mut b)
    } else {
        (&mut b, &mut a)
    };
    let term_at = Instant::now();
    sigterm(stopped);
    let status = stopped.wait().expect("wait for the stopped node");
    assert!(
        status.success(),
        "the node exits cleanly on SIGTERM: {status}"
    );
    assert!(
        term_at.elapsed() < Duration::from_secs(10),
        "the node took {:?} to stop with a 1 s grace",
        term_at.elapsed()
    );
    let done = cluster.wait_state(&long, "succeeded", started).await;
    // A job given back at shutdown does not spend an attempt: its one attempt is the other
    // node's, which ran it to the end.
    let attempts = cluster.attempts(&long).await;
    assert_eq!(attempts.len(), 1, "{attempts:?}");
    assert_eq!(pid_of(&attempts[0].0), other.id(), "{attempts:?}");
    assert_eq!(attempts[0].1.as_deref(), Some("succeeded"));
    assert_eq!(done["attempt"], 1);
    let sweep: Value = cluster
        .client
        .get(format!("{}/v1/sweeps/{long}", cluster.base))
        .send()
        .await
        .expect("GET sweep")
        .json()
        .await
        .expect("sweep json");
    assert_eq!(sweep["points"].as_array().map(Vec::len), Some(751));

    sigterm(other);
    assert!(other.wait().expect("wait").success());
    sigterm(&api);
    assert!(api.wait().expect("wait").success());
}
