//! Hardening (issue 5): access control over every route of the OpenAPI document, the bounded
//! queue (429 and recovery), metrics, the refusal of unsafe starts, and succeeded jobs whose
//! results went missing.

use std::time::Duration;

use serde_json::{json, Value};
use wetclutch::server::{Application, ServeConfig};

use crate::helpers::{small_design, spawn_app_with};

const TOKEN: &str = "correct-horse-battery-staple";

/// Every (method, concrete path) of the generated document, path parameters filled with
/// values of the right shape that name nothing.
fn all_operations() -> Vec<(String, String)> {
    let doc: Value = serde_json::to_value(wetclutch::api::openapi()).expect("doc json");
    let mut ops = vec![];
    for (template, item) in doc["paths"].as_object().expect("paths") {
        let path = template
            .replace("{id}", "0190a1b2-c3d4-7e5f-8a9b-0c1d2e3f4a5b")
            .replace("{name}", "radial")
            .replace("{k}", "0");
        assert!(!path.contains('{'), "unsubstituted parameter in {template}");
        for method in ["get", "post", "put", "delete", "patch"] {
            if item.get(method).is_some() {
                ops.push((method.to_uppercase(), path.clone()));
            }
        }
    }
    assert!(ops.len() >= 15, "only {} operations", ops.len());
    ops
}

async fn send(
    client: &reqwest::Client,
    base: &str,
    method: &str,
    path: &str,
    token: Option<&str>,
) -> reqwest::Response {
    let url = format!("{base}{path}");
    let mut req = match method {
        "POST" => client.post(&url).json(&json!({})),
        "GET" => client.get(&url),
        other => client.request(other.parse().expect("method"), &url),
    };
    if let Some(t) = token {
        req = req.bearer_auth(t);
    }
    req.send().await.expect("request")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_tokens_no_v1_route_answers_without_the_right_one() {
    // No workers: the right token must not start the defaults' heavy jobs.
    let app = spawn_app_with(|c| {
        c.api_tokens = vec![TOKEN.into(), "second-token".into()];
        c.workers = 0;
    })
    .await;
    let ops = all_operations();
    let mut protected = 0;
    for (method, path) in &ops {
        let is_v1 = path.starts_with("/v1/");
        for token in [None, Some("wrong-token"), Some("")] {
            let resp = send(&app.client, &app.base, method, path, token).await;
            let status = resp.status().as_u16();
            if is_v1 {
                assert_eq!(status, 401, "{method} {path} with {token:?}");
                let challenge = resp
                    .headers()
                    .get("www-authenticate")
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or_default()
                    .to_string();
                assert_eq!(challenge, r#"Bearer realm="wetclutch""#, "{method} {path}");
                let ct = resp
                    .headers()
                    .get("content-type")
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or_default()
                    .to_string();
                assert!(ct.starts_with("application/problem+json"), "{ct}");
                let body: Value = resp.json().await.expect("problem");
                assert_eq!(body["status"], 401);
            } else {
                assert_ne!(status, 401, "{method} {path} must stay open");
            }
        }
        for token in [TOKEN, "second-token"] {
            let resp = send(&app.client, &app.base, method, path, Some(token)).await;
            assert_ne!(
                resp.status(),
                401,
                "{method} {path} refused the right token"
            );
        }
        protected += usize::from(is_v1);
    }
    assert!(protected >= 12, "{protected} /v1 operations");
    // The right token does real work, and open routes stay open.
    for path in ["/healthz", "/readyz", "/metrics", "/openapi.json", "/docs"] {
        let resp = app.client.get(app.url(path)).send().await.expect("GET");
        assert_eq!(resp.status(), 200, "{path}");
    }
    let resp = app
        .client
        .post(app.url("/v1/sweeps"))
        .bearer_auth(TOKEN)
        .json(&json!({"design": small_design(), "speeds_rpm": [500.0]}))
        .send()
        .await
        .expect("POST");
    assert_eq!(resp.status(), 202);
    // Unknown /v1 paths reveal nothing either.
    let resp = app.get("/v1/no-such-thing").await;
    assert_eq!(resp.status(), 401);
    app.stop().await;
}

#[test]
fn the_document_declares_the_bearer_scheme_on_v1_only() {
    let doc: Value = serde_json::to_value(wetclutch::api::openapi()).expect("doc json");
    assert_eq!(
        doc["components"]["securitySchemes"]["bearer"]["scheme"],
        "bearer"
    );
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for (_, op) in item.as_object().expect("item") {
            let secured = op.get("security").is_some();
            assert_eq!(secured, path.starts_with("/v1/"), "{path}");
            assert_eq!(op["responses"].get("401").is_some(), secured, "{path}");
        }
    }
    assert!(doc["paths"]["/v1/sweeps"]["post"]["responses"]
        .get("429")
        .is_some());
}

async fn post_sweep(app: &crate::helpers::TestApp, rpm: f64) -> reqwest::Response {
    app.post_json(
        "/v1/sweeps",
        &json!({"design": small_design(), "speeds_rpm": [rpm]}),
    )
    .await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_queue_answers_429_and_recovers_when_jobs_leave_it() {
    let app = spawn_app_with(|c| {
        c.workers = 0;
        c.max_queued = 3;
    })
    .await;
    let mut ids = vec![];
    for i in 0..3 {
        let resp = post_sweep(&app, 500.0 + f64::from(i)).await;
        assert_eq!(resp.status(), 202);
        let v: Value = resp.json().await.expect("job");
        ids.push(v["id"].as_str().expect("id").to_string());
    }
    for _ in 0..2 {
        let resp = post_sweep(&app, 900.0).await;
        assert_eq!(resp.status(), 429);
        assert_eq!(
            resp.headers()
                .get("retry-after")
                .and_then(|v| v.to_str().ok()),
            Some("5")
        );
        let body: Value = resp.json().await.expect("problem");
        assert_eq!(body["status"], 429);
        assert!(
            body["detail"].as_str().unwrap_or("").contains("3 jobs"),
            "{body}"
        );
    }
    // Other routes are unaffected.
    assert_eq!(app.get("/v1/jobs").await.status(), 200);
    let metrics = app.get("/metrics").await.text().await.expect("metrics");
    assert!(metrics.contains("wetclutch_queue_depth 3"), "{metrics}");
    // One job leaves the queue: exactly one more fits.
    let resp = app
        .client
        .post(app.url(&format!("/v1/jobs/{}/cancel", ids[0])))
        .send()
        .await
        .expect("cancel");
    assert!(resp.status().is_success());
    assert_eq!(post_sweep(&app, 950.0).await.status(), 202);
    assert_eq!(post_sweep(&app, 960.0).await.status(), 429);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_queue_drains_after_a_burst_is_refused() {
    let app = spawn_app_with(|c| {
        c.workers = 1;
        c.max_queued = 2;
    })
    .await;
    let mut accepted = vec![];
    let mut refused = 0;
    // Each job sweeps 40 speeds, so the one worker is still busy with the first when the
    // burst's third arrives, however loaded the machine.
    for i in 0..8 {
        let resp = app
            .post_json(
                "/v1/sweeps",
                &json!({"design": small_design(), "from_rpm": 300.0 + f64::from(i), "to_rpm": 4200.0, "step_rpm": 100.0}),
            )
            .await;
        match resp.status().as_u16() {
            202 => {
                let v: Value = resp.json().await.expect("job");
                accepted.push(v["id"].as_str().expect("id").to_string());
            }
            429 => refused += 1,
            s => panic!("unexpected {s}"),
        }
    }
    assert!(
        refused > 0,
        "a burst of 8 into a queue of 2 must be refused in part"
    );
    for id in &accepted {
        let v = app.wait_terminal(id).await;
        assert_eq!(v["state"], "succeeded", "{v}");
    }
    assert_eq!(post_sweep(&app, 777.0).await.status(), 202);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_count_requests_by_route_template_and_jobs_by_state() {
    let app = spawn_app_with(|_| {}).await;
    let id = app
        .submit_sweep(&json!({"design": small_design(), "speeds_rpm": [400.0, 800.0]}))
        .await;
    let done = app.wait_terminal(&id).await;
    assert_eq!(done["state"], "succeeded");
    let resp = app.get("/metrics").await;
    assert_eq!(resp.status(), 200);
    let ct = resp
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_string();
    assert!(ct.starts_with("text/plain; version=0.0.4"), "{ct}");
    let text = resp.text().await.expect("text");
    for needle in [
        "wetclutch_http_requests_total{method=\"GET\",route=\"/v1/jobs/{id}\",status=\"200\"}",
        "wetclutch_http_request_duration_seconds_bucket{route=\"/v1/jobs/{id}\",le=\"+Inf\"}",
        "wetclutch_jobs{state=\"succeeded\"} 1",
        "wetclutch_queue_depth 0",
        "wetclutch_job_duration_seconds_count{kind=\"sweep\",outcome=\"succeeded\"}",
        "wetclutch_engine_evaluations_total",
    ] {
        assert!(text.contains(needle), "missing {needle}:\n{text}");
    }
    assert!(!text.contains(&id), "raw paths must not become labels");
    app.stop().await;
}

/// Runs `sql`, with the job `id` as its one parameter, on the database file directly: the
/// hand edits and losses these tests inflict on stored jobs.
async fn for_job(store: &sqlx::SqlitePool, sql: &str, id: &str) {
    sqlx::query(sql).bind(id).execute(store).await.expect(sql);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_succeeded_sweep_without_its_rows_is_reported_failed() {
    let app = spawn_app_with(|_| {}).await;
    let id = app
        .submit_sweep(&json!({"design": small_design(), "speeds_rpm": [400.0, 800.0]}))
        .await;
    assert_eq!(app.wait_terminal(&id).await["state"], "succeeded");
    let store = crate::helpers::raw_db(&app.db_url).await;
    for_job(
        &store,
        "DELETE FROM sweep_points WHERE job_id = ? AND idx = 1",
        &id,
    )
    .await;
    let v = app.get_json(&format!("/v1/jobs/{id}")).await;
    assert_eq!(v["state"], "failed", "{v}");
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap_or("")
            .contains("1 of its 2"),
        "{v}"
    );
    assert_eq!(app.get(&format!("/v1/sweeps/{id}")).await.status(), 409);
    for_job(&store, "DELETE FROM sweep_results WHERE job_id = ?", &id).await;
    let v = app.get_json(&format!("/v1/jobs/{id}")).await;
    assert_eq!(v["state"], "failed", "{v}");
    assert!(v["links"]["csv"].is_null(), "{v}");
    store.close().await;
    app.stop().await;
}

/// A stored request this version cannot read (a hand edit, or a version whose request shape
/// differs) is the server's fault for views that need it: a 500 problem, never a guess.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_succeeded_sweep_whose_request_cannot_be_read_is_a_500() {
    let app = spawn_app_with(|_| {}).await;
    let id = app
        .submit_sweep(&json!({"design": small_design(), "speeds_rpm": [400.0]}))
        .await;
    assert_eq!(app.wait_terminal(&id).await["state"], "succeeded");
    assert_eq!(app.get(&format!("/v1/sweeps/{id}")).await.status(), 200);
    let store = crate::helpers::raw_db(&app.db_url).await;
    let unreadable = "UPDATE jobs SET request = '{\"speeds_rpm\": \"fast\"}' WHERE id = ?";
    for_job(&store, unreadable, &id).await;
    let resp = app.get(&format!("/v1/sweeps/{id}")).await;
    assert_eq!(resp.status(), 500);
    let problem: Value = resp.json().await.expect("problem json");
    assert_eq!(problem["status"], 500, "{problem}");
    assert_eq!(
        app.get(&format!("/v1/sweeps/{id}/curve.csv"))
            .await
            .status(),
        500
    );
    store.close().await;
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_database_from_a_newer_binary_is_refused() {
    let app = spawn_app_with(|_| {}).await;
    let url = app.db_url.clone();
    let dir = app.stop().await;
    let store = wetclutch::store::Store::open(&url, 1).await.expect("open");
    store.close().await;
    let store = crate::helpers::raw_db(&url).await;
    sqlx::query(
        "INSERT INTO _sqlx_migrations (version, description, installed_on, success, checksum, execution_time) \
         VALUES (99991231000000, 'from the future', CURRENT_TIMESTAMP, 1, x'00', 0)",
    )
    .execute(&store)
    .await
    .expect("insert");
    store.close().await;
    let cfg = ServeConfig::new(url, "127.0.0.1:0");
    let err = Application::build(&cfg)
        .await
        .err()
        .expect("a newer database must be refused");
    let msg = format!("{err:#}");
    assert!(
        msg.contains("newer wetclutch") && msg.contains("99991231000000"),
        "{msg}"
    );
    drop(dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_public_address_without_tokens_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let url = format!("sqlite://{}", dir.path().join("t.db").display());
    let cfg = ServeConfig::new(url, "0.0.0.0:0");
    let err = Application::build(&cfg).await.err().expect("refused");
    assert!(format!("{err:#}").contains("--insecure-public"), "{err:#}");
    // The binary exits non-zero with the reason on stderr, before opening or binding anything.
    let out = tokio::process::Command::new(env!("CARGO_BIN_EXE_wetclutch"))
        .args(["serve", "--listen", "0.0.0.0:0", "--database"])
        .arg(format!("sqlite://{}", dir.path().join("cli.db").display()))
        .env_remove("WETCLUTCH_API_TOKENS")
        .env_remove("WETCLUTCH_INSECURE_PUBLIC")
        .output();
    let out = tokio::time::timeout(Duration::from_secs(30), out)
        .await
        .expect("exits")
        .expect("run");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("refusing to listen on 0.0.0.0:0"),
        "{stderr}"
    );
    assert!(!dir.path().join("cli.db").exists());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_stores_the_request_id_of_its_submission() {
    let app = spawn_app_with(|c| c.workers = 0).await;
    let resp = app
        .client
        .post(app.url("/v1/sweeps"))
        .header("x-request-id", "req-hardening-42")
        .json(&json!({"design": small_design(), "speeds_rpm": [500.0]}))
        .send()
        .await
        .expect("POST");
    assert_eq!(resp.status(), 202);
    let v: Value = resp.json().await.expect("job");
    let store = crate::helpers::raw_db(&app.db_url).await;
    let rid: Option<String> = sqlx::query_scalar("SELECT request_id FROM jobs WHERE id = ?")
        .bind(v["id"].as_str().expect("id"))
        .fetch_one(&store)
        .await
        .expect("row");
    assert_eq!(rid.as_deref(), Some("req-hardening-42"));
    store.close().await;
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sweep_over_the_grid_budget_is_refused_naming_the_limit() {
    let app = spawn_app_with(|c| c.workers = 0).await;
    let resp = app
        .post_json(
            "/v1/sweeps",
            &json!({"design": {"model": {"radial_nodes": 4001, "strips": 720}},
                    "from_rpm": 100, "to_rpm": 5000, "step_rpm": 100}),
        )
        .await;
    assert_eq!(resp.status(), 422);
    let body: Value = resp.json().await.expect("problem");
    assert_eq!(body["errors"][0]["field"], "design.model", "{body}");
    assert!(
        body["errors"][0]["message"]
            .as_str()
            .unwrap_or("")
            .contains("limit is 100000000"),
        "{body}"
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_locked_database_answers_503_not_500() {
    use sqlx::Connection;
    let app = spawn_app_with(|c| c.workers = 0).await;
    let path = app.db_url.trim_start_matches("sqlite://").to_string();
    let mut other = sqlx::SqliteConnection::connect(&format!("sqlite://{path}"))
        .await
        .expect("second connection");
    // Another process holds the write lock for longer than the service's busy timeout (5 s).
    sqlx::query("BEGIN EXCLUSIVE")
        .execute(&mut other)
        .await
        .expect("lock");
    let resp = app.post_json("/v1/designs", &json!({"design": {}})).await;
    assert_eq!(resp.status(), 503);
    assert!(resp.headers().get("retry-after").is_some());
    let body: Value = resp.json().await.expect("problem");
    assert_eq!(body["status"], 503);
    assert!(
        !body.to_string().contains("database is locked"),
        "no internals in the answer: {body}"
    );
    sqlx::query("ROLLBACK")
        .execute(&mut other)
        .await
        .expect("unlock");
    other.close().await.expect("close");
    assert_eq!(
        app.post_json("/v1/designs", &json!({"design": {}}))
            .await
            .status(),
        201
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn retention_prunes_old_finished_jobs_but_keeps_saved_fronts_and_live_jobs() {
    use wetclutch::jobs::maintenance::cleaner::{self, CleanerConfig};
    use wetclutch::store::designs::FrontDesignSource;
    use wetclutch::store::jobs::{Enqueued, NewJob};
    let dir = tempfile::tempdir().expect("tempdir");
    let url = format!("sqlite://{}", dir.path().join("r.db").display());
    let store = wetclutch::store::Store::open(&url, 1).await.expect("open");
    let db = crate::helpers::raw_db(&url).await;
    let mut ids = vec![];
    use wetclutch::schema::JobKind;
    for (i, kind) in [
        JobKind::Sweep,
        JobKind::Optimization,
        JobKind::Sweep,
        JobKind::Sweep,
    ]
    .into_iter()
    .enumerate()
    {
        let request = format!("{{\"n\":{i}}}");
        let job = NewJob {
            kind,
            request: &request,
            design_id: None,
            priority: 0,
            max_attempts: 3,
            idempotency_key: None,
            request_id: None,
            submitted_by: None,
        };
        match store.enqueue(&job).await.expect("enqueue") {
            Enqueued::Created(row) => ids.push(row.id),
            other => panic!("{other:?}"),
        }
    }
    // 0: finished long ago; 1: finished long ago but a front design was saved from it;
    // 2: finished recently; 3: still queued.
    for (id, finished) in [
        (&ids[0], "2000-01-01T00:00:00.000Z"),
        (&ids[1], "2000-01-01T00:00:00.000Z"),
    ] {
        sqlx::query("UPDATE jobs SET state = 'succeeded', finished_at = ? WHERE id = ?")
            .bind(finished)
            .bind(id)
            .execute(&db)
            .await
            .expect("age");
    }
    let recent = "UPDATE jobs SET state = 'failed', finished_at = strftime('%Y-%m-%dT%H:%M:%fZ','now') WHERE id = ?";
    for_job(&db, recent, &ids[2]).await;
    store
        .save_front_design(
            "a saved front design",
            &wetclutch::schema::DesignSpec::default(),
            FrontDesignSource {
                job_id: &ids[1],
                index: 0,
            },
            None,
        )
        .await
        .expect("design");
    let cleaner = CleanerConfig {
        batch: 1,
        ..CleanerConfig::retaining(30)
    };
    let deleted = cleaner::run_once(&store, &cleaner).await.expect("clean");
    assert_eq!(deleted, 1);
    assert!(store.get_job(&ids[0]).await.expect("get").is_none());
    for id in &ids[1..] {
        assert!(
            store.get_job(id).await.expect("get").is_some(),
            "{id} pruned"
        );
    }
    store.close().await;
}
