//! Backups (issue 25), with real processes of the built binary.
//!
//! SQLite: `wetclutch backup` copies the database of a running `serve` while it takes and runs
//! sweeps. The copy passes `PRAGMA integrity_check` (asked here on a connection of the test's
//! own), a second backup onto it is refused, and a server started on the copy serves every job
//! acknowledged before the backup began: those finished at the time with the same results,
//! those still queued or running after they run again (their leases expire), with the same
//! results as the live server gave.
//!
//! PostgreSQL: a database dumped with `pg_dump --format=custom` while a server uses it and
//! restored with `pg_restore` into a new database serves every stored sweep and design as the
//! original did. Without PostgreSQL server binaries that test prints `SKIPPED` and passes;
//! under `CI=true` it fails instead.

mod nodes;

use std::process::Command;
use std::time::{Duration, Instant};

use nodes::{free_ports, wait_healthy, Processes};
use serde_json::{json, Value};
use sqlx::{ConnectOptions, Row};

const BUDGET: Duration = Duration::from_secs(180);
/// Sweeps acknowledged before the backup starts, and submitted while it runs.
const BEFORE: usize = 40;
const DURING: usize = 10;

/// A sweep of tens of milliseconds (the coarse grid, the simulation at every point), so that
/// some are queued or running when the backup is taken.
fn sweep_body(n: usize) -> Value {
    json!({
        "design": {"model": {"radial_nodes": 51, "strips": 12, "revolutions": 40, "rub_solver": "simulate"}},
        "speeds_rpm": [4000.0 + 5.0 * n as f64, 4500.0],
    })
}

fn serve_args(database: &str, port: u16) -> Vec<String> {
    let listen = format!("127.0.0.1:{port}");
    [
        "serve",
        "--listen",
        &listen,
        "--database",
        database,
        "--workers",
        "2",
        "--lease-s",
        "2",
        "--retry-backoff-s",
        "0",
        "--shutdown-grace-s",
        "1",
    ]
    .map(String::from)
    .to_vec()
}

struct Client {
    http: reqwest::Client,
    base: String,
}

impl Client {
    async fn submit(&self, n: usize) -> String {
        let r = self
            .http
            .post(format!("{}/v1/sweeps", self.base))
            .header("Idempotency-Key", format!("backup-{n}"))
            .json(&sweep_body(n))
            .send()
            .await
            .expect("POST /v1/sweeps");
        assert_eq!(r.status(), 202, "sweep {n}");
        let job: Value = r.json().await.expect("job");
        job["id"].as_str().expect("id").to_string()
    }

    async fn get(&self, path: &str) -> (u16, Value) {
        let r = self
            .http
            .get(format!("{}{path}", self.base))
            .send()
            .await
            .unwrap_or_else(|e| panic!("GET {path}: {e}"));
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }

    /// The job's state, waiting until it has finished.
    async fn finished_state(&self, id: &str, deadline: Instant) -> String {
        loop {
            let (status, job) = self.get(&format!("/v1/jobs/{id}")).await;
            assert_eq!(status, 200, "GET /v1/jobs/{id}: {job}");
            let state = job["state"].as_str().expect("state").to_string();
            if !matches!(state.as_str(), "queued" | "running") {
                return state;
            }
            assert!(Instant::now() < deadline, "{id} never finished: {job}");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// The finished sweep `id`: its points and summary.
    async fn sweep(&self, id: &str, deadline: Instant) -> Value {
        let state = self.finished_state(id, deadline).await;
        assert_eq!(state, "succeeded", "{id}");
        let (status, sweep) = self.get(&format!("/v1/sweeps/{id}")).await;
        assert_eq!(status, 200, "GET /v1/sweeps/{id}: {sweep}");
        json!({"points": sweep["points"], "summary": sweep["summary"]})
    }
}

fn client(port: u16) -> Client {
    Client {
        http: reqwest::Client::builder()
            .timeout(Duration::from_secs(20))
            .build()
            .expect("client"),
        base: format!("http://127.0.0.1:{port}"),
    }
}

/// `wetclutch backup --database <url> --to <path>`: its exit code, stdout and stderr.
fn backup(url: &str, to: &std::path::Path) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_wetclutch"))
        .args(["backup", "--database", url, "--to"])
        .arg(to)
        .env_remove("WETCLUTCH_DATABASE")
        .output()
        .expect("run wetclutch backup");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `PRAGMA integrity_check` and the job count of the SQLite file at `path`, read on a
/// connection of the test's own.
async fn inspect(path: &std::path::Path) -> (String, i64) {
    let mut conn = sqlx::sqlite::SqliteConnectOptions::new()
        .filename(path)
        .read_only(true)
        .connect()
        .await
        .expect("open the backup");
    let integrity: String = sqlx::query("PRAGMA integrity_check")
        .fetch_one(&mut conn)
        .await
        .expect("integrity_check")
        .get(0);
    let jobs: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs")
        .fetch_one(&mut conn)
        .await
        .expect("count");
    (integrity, jobs)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_backup_taken_under_load_restores_every_acknowledged_job() {
    let deadline = Instant::now() + BUDGET;
    let dir = tempfile::tempdir().expect("tempdir");
    let live_url = format!("sqlite://{}", dir.path().join("live.db").display());
    let copy = dir.path().join("copy.db");
    let ports = free_ports(2);
    let mut processes = Processes::new();
    processes.start("live", &serve_args(&live_url, ports[0]), "warn");
    let live = client(ports[0]);
    wait_healthy(&live.http, &live.base, "live", &mut processes, deadline).await;

    let mut before = vec![];
    for n in 0..BEFORE {
        before.push(live.submit(n).await);
    }
    // The backup while the workers run those and more sweeps arrive.
    let to = copy.clone();
    let url = live_url.clone();
    let backup_run = tokio::task::spawn_blocking(move || backup(&url, &to));
    let mut during = vec![];
    for n in BEFORE..BEFORE + DURING {
        during.push(live.submit(n).await);
    }
    let (code, stdout, stderr) = backup_run.await.expect("backup task");
    assert_eq!(code, 0, "wetclutch backup: {stderr}");
    let summary: Value = serde_json::from_str(&stdout).expect("the summary is JSON");
    assert_eq!(summary["integrity"], "ok", "{summary}");
    let (integrity, jobs) = inspect(&copy).await;
    assert_eq!(integrity, "ok");
    assert_eq!(summary["jobs"], jobs, "{summary}");
    assert!(
        jobs as usize >= BEFORE,
        "the backup holds {jobs} jobs, fewer than the {BEFORE} acknowledged before it"
    );

    // A backup never overwrites a file, and a database that does not exist is no source.
    let (code, _, stderr) = backup(&live_url, &copy);
    assert_eq!(code, 2, "a second backup onto {}: {stderr}", copy.display());
    assert!(stderr.contains("exists already"), "{stderr}");
    let missing = format!("sqlite://{}", dir.path().join("missing.db").display());
    let (code, _, stderr) = backup(&missing, &dir.path().join("other.db"));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("no database at"), "{stderr}");
    let (code, _, stderr) = backup("postgres://u@127.0.0.1/db", &dir.path().join("pg.db"));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("pg_dump"), "{stderr}");

    // What the live server gave, then the restored server on the copy.
    let mut expected = vec![];
    for id in &before {
        expected.push(live.sweep(id, deadline).await);
    }
    processes.stop_all(deadline).await;
    let copy_url = format!("sqlite://{}", copy.display());
    processes.start("restored", &serve_args(&copy_url, ports[1]), "warn");
    let restored = client(ports[1]);
    wait_healthy(
        &restored.http,
        &restored.base,
        "restored",
        &mut processes,
        deadline,
    )
    .await;
    for (id, want) in before.iter().zip(&expected) {
        let got = restored.sweep(id, deadline).await;
        assert_eq!(&got, want, "{id}: the restored result");
    }
    // A sweep submitted during the backup is in the copy or not, never half there.
    for id in &during {
        let (status, job) = restored.get(&format!("/v1/jobs/{id}")).await;
        match status {
            200 => {
                restored.sweep(id, deadline).await;
            }
            404 => {}
            other => panic!("GET /v1/jobs/{id} on the restored server: {other} {job}"),
        }
    }
    processes.stop_all(deadline).await;
}

/// `pg_dump`/`pg_restore` of the PostgreSQL installation whose server pgtest runs: beside its
/// `postgres`, following a link (a `PATH` directory may link only the server binaries).
fn pg_tool(name: &str) -> std::path::PathBuf {
    let postgres = wetclutch_pgtest::binaries::find()
        .expect("the server binaries (the test got a server)")
        .join("postgres");
    let real = std::fs::canonicalize(&postgres).unwrap_or(postgres);
    real.with_file_name(name)
}

fn run(command: &mut Command) {
    let out = command
        .output()
        .unwrap_or_else(|e| panic!("{command:?}: {e}"));
    assert!(
        out.status.success(),
        "{command:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_postgres_dump_restores_into_a_server_that_serves_every_stored_result() {
    let Some(server) = wetclutch_pgtest::shared_or_skip("backup (PostgreSQL)") else {
        return;
    };
    let deadline = Instant::now() + BUDGET;
    let original = server.create_database().expect("a database");
    let ports = free_ports(2);
    let mut processes = Processes::new();
    processes.start("original", &serve_args(&original.url, ports[0]), "warn");
    let live = client(ports[0]);
    wait_healthy(&live.http, &live.base, "original", &mut processes, deadline).await;

    let mut ids = vec![];
    for n in 0..8 {
        ids.push(live.submit(n).await);
    }
    let design = json!({"name": "dumped", "design": {"model": {"pump_coefficient": 0.0907}}});
    let r = live
        .http
        .post(format!("{}/v1/designs", live.base))
        .json(&design)
        .send()
        .await
        .expect("POST /v1/designs");
    assert_eq!(r.status(), 201, "save a design");
    let saved: Value = r.json().await.expect("design");
    let design_id = saved["id"].as_str().expect("id").to_string();
    let mut expected = vec![];
    for id in &ids {
        expected.push(live.sweep(id, deadline).await);
    }
    let (_, expected_design) = live.get(&format!("/v1/designs/{design_id}")).await;

    let dump = tempfile::tempdir().expect("tempdir");
    let file = dump.path().join("wetclutch.dump");
    run(Command::new(pg_tool("pg_dump"))
        .args(["--format=custom", "--file"])
        .arg(&file)
        .arg(&original.url));
    processes.stop_all(deadline).await;
    let restored_db = server.create_database().expect("a database");
    run(Command::new(pg_tool("pg_restore"))
        .args([
            "--no-owner",
            "--exit-on-error",
            "--dbname",
            &restored_db.url,
        ])
        .arg(&file));

    processes.start("restored", &serve_args(&restored_db.url, ports[1]), "warn");
    let restored = client(ports[1]);
    wait_healthy(
        &restored.http,
        &restored.base,
        "restored",
        &mut processes,
        deadline,
    )
    .await;
    for (id, want) in ids.iter().zip(&expected) {
        assert_eq!(&restored.sweep(id, deadline).await, want, "{id}");
    }
    let (status, got_design) = restored.get(&format!("/v1/designs/{design_id}")).await;
    assert_eq!(status, 200);
    assert_eq!(got_design, expected_design);
    processes.stop_all(deadline).await;
}
