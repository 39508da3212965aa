//! Load and kill: 8 concurrent clients submit 300 small sweeps with Idempotency-Keys to the
//! real binary while it is SIGKILLed twice and restarted on the same database; the clients
//! retry on connection errors. At the end every acknowledged job succeeded exactly once, every
//! curve is complete, and no two jobs share a key. Loopback only, bounded in time.

use std::collections::HashMap;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

const CLIENTS: usize = 8;
const SWEEPS: usize = 300;
const SPEEDS: [f64; 3] = [300.0, 1500.0, 4000.0];
/// The whole test, restarts included, must finish within this.
const BUDGET: Duration = Duration::from_secs(300);

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("free port")
}

fn start(db: &str, port: u16, log: &Path) -> Child {
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(log)
        .expect("log file");
    Command::new(env!("CARGO_BIN_EXE_wetclutch"))
        .args(["serve", "--listen", &format!("127.0.0.1:{port}")])
        .args(["--database", db, "--workers", "2", "--lease-s", "2"])
        .args(["--shutdown-grace-s", "2", "--max-queued", "1000"])
        .env_remove("WETCLUTCH_API_TOKENS")
        .env("WETCLUTCH_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .expect("start wetclutch")
}

async fn wait_healthy(client: &reqwest::Client, base: &str) {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        if let Ok(r) = client.get(format!("{base}/healthz")).send().await {
            if r.status().is_success() {
                return;
            }
        }
        assert!(Instant::now() < deadline, "server did not come up");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// Submits one sweep until it is acknowledged (202), retrying on connection errors, 429 and
/// 503 with the same key. Returns the job id.
async fn submit(client: &reqwest::Client, base: &str, key: &str, n: usize) -> String {
    let body = json!({
        "design": {"model": {"radial_nodes": 51, "strips": 12, "revolutions": 10}},
        // A distinct first speed per sweep, so no two requests are equal.
        "speeds_rpm": [SPEEDS[0] + n as f64, SPEEDS[1], SPEEDS[2]],
    });
    let deadline = Instant::now() + BUDGET;
    loop {
        assert!(Instant::now() < deadline, "{key} never acknowledged");
        let sent = client
            .post(format!("{base}/v1/sweeps"))
            .header("Idempotency-Key", key)
            .json(&body)
            .send()
            .await;
        match sent {
            Ok(r) if r.status() == 202 => {
                // A connection cut after the head still counts as not acknowledged.
                if let Ok(v) = r.json::<Value>().await {
                    return v["id"].as_str().expect("id").to_string();
                }
            }
            Ok(r) if matches!(r.status().as_u16(), 429 | 503) => {}
            Ok(r) => panic!("{key}: unexpected {}", r.status()),
            Err(_) => {}
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn acknowledged_sweeps_survive_two_sigkills_exactly_once() {
    let started = Instant::now();
    let dir = tempfile::tempdir().expect("tempdir");
    let db = format!("sqlite://{}", dir.path().join("lk.db").display());
    let log = dir.path().join("server.log");
    let port = free_port();
    let base = format!("http://127.0.0.1:{port}");
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(20))
        .build()
        .expect("client");
    let child = Arc::new(Mutex::new(start(&db, port, &log)));
    wait_healthy(&client, &base).await;

    let acked = Arc::new(AtomicUsize::new(0));
    let ids: Arc<Mutex<HashMap<String, String>>> = Arc::default();
    let mut clients = vec![];
    for c in 0..CLIENTS {
        let (client, base, acked, ids) = (client.clone(), base.clone(), acked.clone(), ids.clone());
        clients.push(tokio::spawn(async move {
            for n in (c..SWEEPS).step_by(CLIENTS) {
                let key = format!("load-kill-{n}");
                let id = submit(&client, &base, &key, n).await;
                // A replay of the same key must name the same job.
                if n % 10 == 0 {
                    assert_eq!(submit(&client, &base, &key, n).await, id, "{key} replay");
                }
                let prev = ids.lock().expect("ids").insert(key.clone(), id.clone());
                assert!(prev.is_none_or(|p| p == id), "{key} changed job");
                acked.fetch_add(1, Ordering::SeqCst);
            }
        }));
    }

    // Two SIGKILLs, at a third and two thirds of the acknowledgements, each while jobs run.
    for threshold in [SWEEPS / 3, 2 * SWEEPS / 3] {
        while acked.load(Ordering::SeqCst) < threshold {
            assert!(
                started.elapsed() < BUDGET,
                "stalled before kill at {threshold}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        {
            let mut ch = child.lock().expect("child");
            ch.kill().expect("SIGKILL"); // std's kill() is SIGKILL on Unix.
            let _ = ch.wait();
            *ch = start(&db, port, &log);
        }
        wait_healthy(&client, &base).await;
    }
    for c in clients {
        c.await.expect("client task");
    }
    let ids = ids.lock().expect("ids").clone();
    assert_eq!(ids.len(), SWEEPS);

    // Every acknowledged job reaches success.
    for (key, id) in &ids {
        loop {
            let v: Value = client
                .get(format!("{base}/v1/jobs/{id}"))
                .send()
                .await
                .expect("GET job")
                .json()
                .await
                .expect("job json");
            match v["state"].as_str() {
                Some("succeeded") => break,
                Some("queued" | "running") => {}
                _ => panic!("{key} ({id}) ended as {v}"),
            }
            assert!(started.elapsed() < BUDGET, "{key} not done in time: {v}");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
    {
        let mut ch = child.lock().expect("child");
        let _ = Command::new("kill")
            .args(["-TERM", &ch.id().to_string()])
            .status();
        let _ = ch.wait();
    }

    let store = wetclutch::store::Store::open(&db, 1).await.expect("open");
    let pool = &sqlx::sqlite::SqlitePoolOptions::new()
        .max_connections(1)
        .connect(&db)
        .await
        .expect("open the database file directly");
    let jobs: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs")
        .fetch_one(pool)
        .await
        .expect("count");
    assert_eq!(jobs, SWEEPS as i64, "one job per key, no more");
    let shared: i64 = sqlx::query_scalar(
        "SELECT COUNT(*) FROM (SELECT idempotency_key FROM jobs GROUP BY idempotency_key HAVING COUNT(*) > 1)",
    )
    .fetch_one(pool)
    .await
    .expect("keys");
    assert_eq!(shared, 0, "two jobs share a key");
    for (key, id) in &ids {
        let stored_key: Option<String> =
            sqlx::query_scalar("SELECT idempotency_key FROM jobs WHERE id = ?")
                .bind(id)
                .fetch_one(pool)
                .await
                .expect("job");
        assert_eq!(stored_key.as_deref(), Some(key.as_str()));
        let successes: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM job_attempts WHERE job_id = ? AND outcome = 'succeeded'",
        )
        .bind(id)
        .fetch_one(pool)
        .await
        .expect("attempts");
        assert_eq!(successes, 1, "{key} succeeded {successes} times");
        let (count, points): (i64, i64) = sqlx::query_as(
            "SELECT r.point_count, (SELECT COUNT(*) FROM sweep_points p WHERE p.job_id = r.job_id) \
             FROM sweep_results r WHERE r.job_id = ?",
        )
        .bind(id)
        .fetch_one(pool)
        .await
        .expect("results");
        assert_eq!((count, points), (3, 3), "{key}: incomplete curve");
    }
    let killed_attempts: i64 = sqlx::query_scalar(
        "SELECT COUNT(*) FROM job_attempts WHERE outcome IS NULL OR outcome IN ('expired', 'released')",
    )
    .fetch_one(pool)
    .await
    .expect("attempts");
    store.close().await;
    eprintln!(
        "load-kill: {SWEEPS} sweeps, 2 SIGKILLs, {killed_attempts} interrupted attempts, {:.1} s",
        started.elapsed().as_secs_f64()
    );
}
