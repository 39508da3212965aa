//! Durability: queue 20 sweeps, SIGKILL the server while jobs run, restart it on the same
//! database. Every job finishes exactly once and no result row is duplicated.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use sqlx::Row;

/// The real binary as a child process.
struct Server {
    child: Child,
    base: String,
}

fn start_server(db_url: &str) -> Server {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wetclutch"))
        .args(["serve", "--listen", "127.0.0.1:0", "--database", db_url])
        .env("WETCLUTCH_WORKERS", "2")
        .env("WETCLUTCH_LEASE_S", "2")
        .env("WETCLUTCH_LOG", "info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn wetclutch serve");
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(rest) = line.split("listening addr=").nth(1) {
                let _ = tx.send(rest.split_whitespace().next().unwrap_or("").to_string());
            }
        }
    });
    let addr = rx
        .recv_timeout(Duration::from_secs(30))
        .expect("server announced its address");
    Server {
        child,
        base: format!("http://{addr}"),
    }
}

async fn jobs_by_state(client: &reqwest::Client, base: &str) -> Vec<Value> {
    let page: Value = client
        .get(format!("{base}/v1/jobs?limit=100"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    page["items"].as_array().unwrap().clone()
}

fn count(jobs: &[Value], state: &str) -> usize {
    jobs.iter().filter(|j| j["state"] == state).count()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigkill_during_jobs_loses_nothing_and_duplicates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let db_url = format!("sqlite://{}", dir.path().join("durable.db").display());
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(30))
        .build()
        .unwrap();

    let mut server = start_server(&db_url);
    let mut ids = vec![];
    for i in 0..20 {
        // The default design (60 points), each a little different.
        let body = json!({"design": {"operation": {"supply_flow_l_min": 1.4 + 0.01 * i as f64}}});
        let resp = client
            .post(format!("{}/v1/sweeps", server.base))
            .json(&body)
            .send()
            .await
            .unwrap();
        assert_eq!(resp.status(), 202);
        let v: Value = resp.json().await.unwrap();
        ids.push(v["id"].as_str().unwrap().to_string());
    }
    // Kill once some jobs are done and others are running.
    let start = Instant::now();
    loop {
        let jobs = jobs_by_state(&client, &server.base).await;
        if count(&jobs, "succeeded") >= 2 && count(&jobs, "running") >= 1 {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no progress before the kill"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    server.child.kill().unwrap(); // SIGKILL
    server.child.wait().unwrap();

    // Restart on the same database; the reaper requeues the killed attempts.
    let mut server = start_server(&db_url);
    let start = Instant::now();
    let jobs = loop {
        let jobs = jobs_by_state(&client, &server.base).await;
        if jobs.len() == 20
            && jobs
                .iter()
                .all(|j| j["state"] == "succeeded" || j["state"] == "failed")
        {
            break jobs;
        }
        assert!(
            start.elapsed() < Duration::from_secs(180),
            "jobs did not finish after the restart"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    assert_eq!(count(&jobs, "succeeded"), 20, "{jobs:?}");
    let retried: Vec<&Value> = jobs
        .iter()
        .filter(|j| j["attempt"].as_i64().unwrap() > 1)
        .collect();
    assert!(
        !retried.is_empty(),
        "the jobs running at the kill were retried"
    );

    // A retried job's curve is the engine's.
    let retried_id = retried[0]["id"].as_str().unwrap();
    let sweep: Value = client
        .get(format!("{}/v1/sweeps/{retried_id}", server.base))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(sweep["points"].as_array().unwrap().len(), 60);

    // Straight from the database: one result and 60 distinct points per job, exactly one
    // succeeded attempt per job.
    let store = wetclutch::store::Store::open(&db_url, 1).await.unwrap();
    let pool = &crate::helpers::raw_db(&db_url).await;
    let rows = sqlx::query(
        "SELECT job_id, COUNT(*) AS n, COUNT(DISTINCT idx) AS d FROM sweep_points GROUP BY job_id",
    )
    .fetch_all(pool)
    .await
    .unwrap();
    assert_eq!(rows.len(), 20);
    for r in &rows {
        assert_eq!(r.get::<i64, _>("n"), 60);
        assert_eq!(r.get::<i64, _>("d"), 60);
    }
    let results: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM sweep_results")
        .fetch_one(pool)
        .await
        .unwrap();
    assert_eq!(results, 20);
    for id in &ids {
        let wins: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM job_attempts WHERE job_id = ? AND outcome = 'succeeded'",
        )
        .bind(id)
        .fetch_one(pool)
        .await
        .unwrap();
        assert_eq!(wins, 1, "job {id} succeeded {wins} times");
    }
    let expired: i64 =
        sqlx::query_scalar("SELECT COUNT(*) FROM job_attempts WHERE outcome = 'expired'")
            .fetch_one(pool)
            .await
            .unwrap();
    assert!(expired >= 1, "the killed attempts are recorded as expired");
    store.close().await;
    server.child.kill().unwrap();
    server.child.wait().unwrap();
}
