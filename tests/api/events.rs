//! Event streams share the store's one change feed: 300 streams on three jobs each get their
//! job's state, then its change, and end after the terminal state, or at shutdown.

use std::time::Duration;

use futures::StreamExt;
use serde_json::{json, Value};

use crate::backends::FreshDatabase;
use crate::helpers::{small_design, spawn_app_on};

const STREAMS_PER_JOB: usize = 100;

/// Follows a job's events: sends a signal after the first one, returns (name, state) of all.
async fn follow(
    client: reqwest::Client,
    url: String,
    first: tokio::sync::mpsc::Sender<()>,
) -> Vec<(String, String)> {
    let resp = client.get(url).send().await.expect("GET events");
    assert_eq!(resp.status(), 200);
    let mut body = resp.bytes_stream();
    let mut buf = String::new();
    let mut events = vec![];
    while let Some(chunk) = body.next().await {
        let Ok(chunk) = chunk else { break };
        buf.push_str(&String::from_utf8_lossy(&chunk));
        while let Some(end) = buf.find("\n\n") {
            let block: String = buf.drain(..end + 2).collect();
            let name = block.lines().find_map(|l| l.strip_prefix("event:"));
            let data = block.lines().find_map(|l| l.strip_prefix("data:"));
            if let (Some(name), Some(data)) = (name, data) {
                let job: Value = serde_json::from_str(data.trim()).expect("event json");
                events.push((
                    name.trim().to_string(),
                    job["state"].as_str().unwrap_or("").to_string(),
                ));
                if events.len() == 1 {
                    let _ = first.send(()).await;
                }
            }
        }
    }
    events
}

async fn many_streams_on_few_jobs_all_see_their_jobs_change(db: FreshDatabase) {
    // No workers: the jobs stay queued until the test cancels them.
    let app = spawn_app_on(&db.url, |c| c.workers = 0).await;
    let mut ids = vec![];
    for i in 0..3 {
        let body = json!({"design": small_design(), "speeds_rpm": [1000.0 + i as f64]});
        ids.push(app.submit_sweep(&body).await);
    }
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(60))
        .build()
        .unwrap();
    let (first_tx, mut first_rx) = tokio::sync::mpsc::channel(3 * STREAMS_PER_JOB);
    let mut streams = vec![];
    for id in &ids {
        for _ in 0..STREAMS_PER_JOB {
            streams.push(tokio::spawn(follow(
                client.clone(),
                app.url(&format!("/v1/jobs/{id}/events")),
                first_tx.clone(),
            )));
        }
    }
    for _ in 0..3 * STREAMS_PER_JOB {
        tokio::time::timeout(Duration::from_secs(30), first_rx.recv())
            .await
            .expect("every stream got its first event");
    }
    for id in &ids[..2] {
        let resp = app
            .post_json(&format!("/v1/jobs/{id}/cancel"), &json!({}))
            .await;
        assert_eq!(resp.status(), 200);
    }
    let mut ended = vec![];
    for s in streams.drain(..2 * STREAMS_PER_JOB) {
        ended.push(
            tokio::time::timeout(Duration::from_secs(30), s)
                .await
                .expect("a cancelled job's stream ends")
                .unwrap(),
        );
    }
    let expected = [
        ("state".to_string(), "queued".to_string()),
        ("state".to_string(), "cancelled".to_string()),
    ];
    assert!(ended.iter().all(|e| e == &expected), "{:?}", ended[0]);

    // The third job never changes: its streams end when the server shuts down.
    let stopping = tokio::spawn(async move { app.stop().await });
    for s in streams {
        let events = tokio::time::timeout(Duration::from_secs(30), s)
            .await
            .expect("the stream ends at shutdown")
            .unwrap();
        assert_eq!(events, [("state".to_string(), "queued".to_string())]);
    }
    stopping.await.unwrap();
}

crate::on_both_backends!(many_streams_on_few_jobs_all_see_their_jobs_change,);
