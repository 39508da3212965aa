//! The whole service on a full disk, for real: the database on a 2 MiB tmpfs (the operator's
//! report of issue 10), sweeps submitted until the disk is full while two workers run them.
//!
//! Checked: every submission answered 202 is in the database (and only those); once the disk
//! is full, submissions answer 503 with `Retry-After` and `/readyz` answers 503 naming the full
//! disk; after the filesystem is remounted bigger, `/readyz` turns ready by itself and every
//! acknowledged job ends succeeded, with its curve, exactly once.

use std::time::{Duration, Instant};

use serde_json::{json, Value};

use crate::helpers::spawn_app_on;
use crate::tmpfs::{Tmpfs, MIB};

const SPEEDS: [f64; 3] = [600.0, 1800.0, 3600.0];

fn sweep(i: usize) -> Value {
    json!({
        "design": {
            "model": {"radial_nodes": 41, "strips": 8, "revolutions": 4},
            "operation": {"supply_flow_l_min": 1.0 + 0.001 * i as f64},
        },
        "speeds_rpm": SPEEDS,
    })
}

fn metric(text: &str, series: &str) -> f64 {
    text.lines()
        .find_map(|l| l.strip_prefix(series)?.trim().parse().ok())
        .unwrap_or_else(|| panic!("no series {series} in\n{text}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_disk_loses_no_acknowledged_job_and_recovers_by_itself() {
    let Some(fs) = Tmpfs::mount(2 * MIB, "service on a full disk") else {
        return;
    };
    let db_url = fs.db_url("full.db");
    let app = spawn_app_on(&db_url, |c| {
        c.workers = 2;
        c.jobs.lease_s = 2;
    })
    .await;

    assert_eq!(app.get("/readyz").await.status(), 200);

    // Submit until the disk is full, then a few more.
    let mut accepted = vec![];
    let mut refused = 0;
    let mut i = 0;
    while refused < 5 {
        assert!(i < 5_000, "the 2 MiB filesystem never filled");
        let resp = app.post_json("/v1/sweeps", &sweep(i)).await;
        i += 1;
        let status = resp.status().as_u16();
        let retry_after = resp.headers().get("retry-after").cloned();
        let body: Value = resp.json().await.expect("json");
        match status {
            202 => {
                assert_eq!(
                    refused, 0,
                    "a submission was accepted after the disk filled"
                );
                accepted.push(body["id"].as_str().expect("id").to_string());
            }
            503 => {
                refused += 1;
                assert!(retry_after.is_some(), "503 without Retry-After");
                assert!(
                    body["detail"]
                        .as_str()
                        .unwrap_or("")
                        .contains("disk is full"),
                    "{body}"
                );
            }
            other => panic!("submission {i} answered {other}: {body}"),
        }
    }
    eprintln!(
        "disk full after {} accepted submissions ({} free bytes left)",
        accepted.len(),
        fs.free_bytes()
    );
    assert!(accepted.len() >= 5, "{} accepted", accepted.len());

    let ready = app.get("/readyz").await;
    assert_eq!(ready.status(), 503);
    let problem: Value = ready.json().await.unwrap();
    assert_eq!(
        problem["detail"], "the database cannot take writes: the disk is full",
        "{problem}"
    );
    let metrics = app.get("/metrics").await.text().await.unwrap();
    assert!(metric(&metrics, "wetclutch_db_write_failures_total{kind=\"full\"}") >= 5.0);
    assert_eq!(metric(&metrics, "wetclutch_db_writable"), 0.0);

    // Every acknowledged job is stored, and nothing else is.
    for id in &accepted {
        let resp = app.get(&format!("/v1/jobs/{id}")).await;
        assert_eq!(resp.status(), 200, "acknowledged job {id} is retrievable");
    }
    let db = sqlx::SqlitePool::connect_with(
        std::str::FromStr::from_str(&db_url)
            .map(|o: sqlx::sqlite::SqliteConnectOptions| o.read_only(true))
            .unwrap(),
    )
    .await
    .unwrap();
    let stored: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM jobs")
        .fetch_one(&db)
        .await
        .unwrap();
    assert_eq!(stored as usize, accepted.len(), "only the 202s are stored");
    let unfinished: i64 =
        sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE state <> 'succeeded'")
            .fetch_one(&db)
            .await
            .unwrap();
    eprintln!("{unfinished} acknowledged jobs not yet succeeded when the disk was full");
    assert!(
        unfinished > 0,
        "the workers kept up: nothing is left for the recovery to run"
    );

    // Space comes back: ready again and every job succeeds, with no manual step.
    fs.resize(32 * MIB);
    let freed = Instant::now();
    loop {
        if app.get("/readyz").await.status() == 200 {
            break;
        }
        assert!(
            freed.elapsed() < Duration::from_secs(10),
            "/readyz stayed 503"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let ready_after = freed.elapsed();
    for id in &accepted {
        let job = app.wait_terminal(id).await;
        assert_eq!(job["state"], "succeeded", "{job}");
        assert!(job["attempt"].as_i64().unwrap() <= job["max_attempts"].as_i64().unwrap());
        let curve = app.get_json(&format!("/v1/sweeps/{id}")).await;
        let speeds: Vec<f64> = curve["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["speed_rpm"].as_f64().unwrap())
            .collect();
        assert_eq!(speeds, SPEEDS);
    }
    let all_done = freed.elapsed();
    eprintln!(
        "after the remount: ready in {:.2} s, all {} jobs succeeded in {:.2} s",
        ready_after.as_secs_f64(),
        accepted.len(),
        all_done.as_secs_f64()
    );

    // No duplicate results, one success per job.
    let points: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM sweep_points")
        .fetch_one(&db)
        .await
        .unwrap();
    assert_eq!(points as usize, accepted.len() * SPEEDS.len());
    let wins: Vec<i64> = sqlx::query_scalar(
        "SELECT COUNT(*) FROM jobs j LEFT JOIN job_attempts a \
         ON a.job_id = j.id AND a.outcome = 'succeeded' GROUP BY j.id",
    )
    .fetch_all(&db)
    .await
    .unwrap();
    assert!(wins.iter().all(|n| *n == 1), "{wins:?}");
    db.close().await;

    assert_eq!(
        app.post_json("/v1/sweeps", &sweep(i)).await.status(),
        202,
        "submissions are accepted again"
    );
    app.stop().await;
}
