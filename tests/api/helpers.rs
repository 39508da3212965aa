//! `spawn_app()` (as in zero-to-production): the real application on 127.0.0.1:0 with its own
//! temporary SQLite database, talked to over HTTP with reqwest.

use std::time::{Duration, Instant};

use serde_json::{json, Value};
use tempfile::TempDir;
use wetclutch::server::{Application, ServeConfig};

/// A small, fast design for service tests (coarse grids, short rub simulations).
pub fn small_design() -> Value {
    json!({"model": {"radial_nodes": 51, "strips": 12, "revolutions": 10}})
}

pub struct TestApp {
    pub base: String,
    pub client: reqwest::Client,
    /// The app's database (it lives as long as the TestApp).
    pub db_url: String,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    handle: Option<tokio::task::JoinHandle<anyhow::Result<()>>>,
    _dir: TempDir,
}

pub async fn spawn_app() -> TestApp {
    spawn_app_with(|_| {}).await
}

pub async fn spawn_app_with(configure: impl FnOnce(&mut ServeConfig)) -> TestApp {
    let dir = tempfile::tempdir().expect("tempdir");
    let db_url = format!("sqlite://{}", dir.path().join("test.db").display());
    spawn_app_in(dir, db_url, configure).await
}

/// The application on the database at `db_url` (for instance on a filesystem the test
/// mounted); `dir` lives as long as the app.
pub async fn spawn_app_on(db_url: &str, configure: impl FnOnce(&mut ServeConfig)) -> TestApp {
    let dir = tempfile::tempdir().expect("tempdir");
    spawn_app_in(dir, db_url.to_string(), configure).await
}

async fn spawn_app_in(
    dir: TempDir,
    db_url: String,
    configure: impl FnOnce(&mut ServeConfig),
) -> TestApp {
    // `TEST_LOG=info cargo test --test api name` shows the server's logs of a failing test.
    wetclutch::telemetry::init_test_logs();
    let mut cfg = ServeConfig::new(db_url.clone(), "127.0.0.1:0");
    cfg.workers = 2;
    cfg.jobs.lease_s = 5;
    cfg.jobs.shutdown_grace_s = 5;
    configure(&mut cfg);
    let app = Application::build(&cfg).await.expect("build app");
    let base = format!("http://{}", app.local_addr());
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let handle = tokio::spawn(app.run_until(async move {
        let _ = rx.await;
    }));
    TestApp {
        base,
        db_url,
        client: reqwest::Client::builder()
            .timeout(Duration::from_secs(60))
            .build()
            .expect("client"),
        stop: Some(tx),
        handle: Some(handle),
        _dir: dir,
    }
}

impl TestApp {
    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client.get(self.url(path)).send().await.expect("GET")
    }

    pub async fn get_json(&self, path: &str) -> Value {
        let resp = self.get(path).await;
        assert!(resp.status().is_success(), "GET {path}: {}", resp.status());
        resp.json().await.expect("json")
    }

    pub async fn post_json(&self, path: &str, body: &Value) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .expect("POST")
    }

    /// Queues a sweep and returns its job id.
    pub async fn submit_sweep(&self, body: &Value) -> String {
        let resp = self.post_json("/v1/sweeps", body).await;
        let status = resp.status();
        let text = resp.text().await.unwrap_or_default();
        assert_eq!(status, 202, "POST /v1/sweeps: {text}");
        let v: Value = serde_json::from_str(&text).expect("job json");
        v["id"].as_str().expect("id").to_string()
    }

    /// Polls the job until `pred` holds or the timeout passes; returns the last view.
    pub async fn wait_job(
        &self,
        id: &str,
        timeout: Duration,
        pred: impl Fn(&Value) -> bool,
    ) -> Value {
        let start = Instant::now();
        loop {
            let v = self.get_json(&format!("/v1/jobs/{id}")).await;
            if pred(&v) {
                return v;
            }
            assert!(
                start.elapsed() < timeout,
                "job {id} did not reach the expected state in {timeout:?}: {v}"
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    pub async fn wait_terminal(&self, id: &str) -> Value {
        self.wait_job(id, Duration::from_secs(120), is_terminal)
            .await
    }

    /// Stops the server gracefully; returns its directory, so the database outlives it.
    pub async fn stop(mut self) -> TempDir {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        if let Some(h) = self.handle.take() {
            let _ = tokio::time::timeout(Duration::from_secs(30), h).await;
        }
        self._dir
    }
}

/// Asserts that `resp` is a download as every artefact route answers it: 200, exactly
/// `content_type`, and `Content-Disposition: attachment; filename="{filename}"`, byte for byte
/// (browsers and `curl -OJ` save under that name).
pub fn assert_attachment(resp: &reqwest::Response, content_type: &str, filename: &str) {
    assert_eq!(resp.status(), 200, "{}", resp.url());
    let header = |name: &str| resp.headers().get(name).map(|v| v.as_bytes().to_vec());
    assert_eq!(
        header("content-type"),
        Some(content_type.as_bytes().to_vec()),
        "{}",
        resp.url()
    );
    let disposition = format!("attachment; filename=\"{filename}\"");
    assert_eq!(
        header("content-disposition"),
        Some(disposition.into_bytes()),
        "{}",
        resp.url()
    );
}

pub fn is_terminal(v: &Value) -> bool {
    matches!(
        v["state"].as_str(),
        Some("succeeded" | "failed" | "cancelled")
    )
}

/// Follows `GET /v1/jobs/{id}/events` until the stream ends; returns (event name, data) pairs.
pub async fn follow_events(app: &TestApp, id: &str) -> Vec<(String, Value)> {
    use futures::StreamExt;
    let resp = app.get(&format!("/v1/jobs/{id}/events")).await;
    assert_eq!(resp.status(), 200);
    let ct = resp
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    assert!(ct.starts_with("text/event-stream"), "{ct}");
    let mut stream = resp.bytes_stream();
    let mut buf = String::new();
    let mut events = vec![];
    let deadline = Instant::now() + Duration::from_secs(120);
    while let Ok(Some(chunk)) = tokio::time::timeout_at(deadline.into(), stream.next()).await {
        buf.push_str(&String::from_utf8_lossy(&chunk.expect("chunk")));
        while let Some(end) = buf.find("\n\n") {
            let block: String = buf.drain(..end + 2).collect();
            let mut name = String::from("message");
            let mut data = String::new();
            for line in block.lines() {
                if let Some(v) = line.strip_prefix("event:") {
                    name = v.trim().to_string();
                } else if let Some(v) = line.strip_prefix("data:") {
                    data.push_str(v.trim_start());
                }
            }
            if !data.is_empty() {
                events.push((name, serde_json::from_str(&data).expect("event data json")));
            }
        }
    }
    events
}

/// A plain pool on a test's database file, beside the service's own store (which keeps its
/// connections private): for reading rows directly and for injecting faults (deleted rows, a
/// migration from the future).
pub async fn raw_db(url: &str) -> sqlx::SqlitePool {
    sqlx::sqlite::SqlitePoolOptions::new()
        .max_connections(1)
        .connect(url)
        .await
        .expect("open the database file directly")
}
