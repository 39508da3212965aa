//! The HTTP layers (request id, CORS, compression) and graceful shutdown.

use std::time::Duration;

use serde_json::json;
use wetclutch::store::jobs::JobState;

use crate::helpers::{spawn_app, spawn_app_with};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn request_ids_cors_and_compression() {
    let app = spawn_app().await;
    // Every response carries a request id; a given one is kept.
    let resp = app.get("/healthz").await;
    assert!(!resp.headers()["x-request-id"].is_empty());
    let resp = app
        .client
        .get(app.url("/healthz"))
        .header("x-request-id", "trace-me-42")
        .send()
        .await
        .unwrap();
    assert_eq!(resp.headers()["x-request-id"], "trace-me-42");
    // No CORS unless configured.
    let resp = app
        .client
        .get(app.url("/v1/presets"))
        .header("origin", "https://evil.example")
        .send()
        .await
        .unwrap();
    assert!(resp.headers().get("access-control-allow-origin").is_none());
    // Compression when asked for.
    let resp = app
        .client
        .get(app.url("/openapi.json"))
        .header("accept-encoding", "gzip")
        .send()
        .await
        .unwrap();
    assert_eq!(resp.headers()["content-encoding"], "gzip");
    app.stop().await;

    let app = spawn_app_with(|c| c.cors_origins = vec!["https://ui.example".into()]).await;
    let resp = app
        .client
        .request(reqwest::Method::OPTIONS, app.url("/v1/sweeps"))
        .header("origin", "https://ui.example")
        .header("access-control-request-method", "POST")
        .header(
            "access-control-request-headers",
            "content-type,idempotency-key",
        )
        .send()
        .await
        .unwrap();
    assert_eq!(
        resp.headers()["access-control-allow-origin"],
        "https://ui.example"
    );
    let resp = app
        .client
        .get(app.url("/v1/presets"))
        .header("origin", "https://other.example")
        .send()
        .await
        .unwrap();
    assert!(resp.headers().get("access-control-allow-origin").is_none());
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_releases_a_job_that_outlives_the_grace_period() {
    let app = spawn_app_with(|c| {
        c.workers = 1;
        c.jobs.shutdown_grace_s = 1;
    })
    .await;
    let id = app
        .submit_sweep(
            // Minutes of work: 10 000 speeds, every rubbing one simulated.
            &json!({"design": {"model": {"rub_solver": "simulate"}},
                    "from_rpm": 1.0, "to_rpm": 10000.0, "step_rpm": 1.0}),
        )
        .await;
    app.wait_job(&id, Duration::from_secs(30), |v| v["state"] == "running")
        .await;
    let db_url = app.db_url.clone();
    let dir = app.stop().await;

    let store = wetclutch::store::Store::open(&db_url, 1).await.unwrap();
    let row = store.get_job(&id).await.unwrap().unwrap();
    assert_eq!(
        row.state,
        JobState::Queued,
        "released, not lost and not failed"
    );
    assert_eq!(row.attempt, 0, "a release does not use up an attempt");
    let outcome: String = sqlx::query_scalar("SELECT outcome FROM job_attempts WHERE job_id = ?")
        .bind(&id)
        .fetch_one(&crate::helpers::raw_db(&db_url).await)
        .await
        .unwrap();
    assert_eq!(outcome, "released");
    store.close().await;

    // The next start on the same database picks it up again.
    let app = spawn_app_with(|c| c.store.database = db_url.clone()).await;
    let v = app
        .wait_job(&id, Duration::from_secs(30), |v| v["state"] == "running")
        .await;
    assert_eq!(v["attempt"], 1);
    let resp = app
        .client
        .post(app.url(&format!("/v1/jobs/{id}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 202);
    app.wait_job(&id, Duration::from_secs(30), |v| v["state"] == "cancelled")
        .await;
    app.stop().await;
    drop(dir);
}
