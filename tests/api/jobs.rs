//! Job lifecycle over HTTP: cancellation (queued and running), Idempotency-Key replay and
//! pagination.

use std::collections::HashSet;
use std::time::Duration;

use serde_json::{json, Value};

use crate::backends::FreshDatabase;
use crate::helpers::{small_design, spawn_app_on};

/// A sweep that runs for many seconds: 10 000 speed points at the default resolution.
/// A sweep that runs for minutes: 10 000 speeds, every rubbing one simulated.
fn long_sweep() -> Value {
    json!({"design": {"model": {"rub_solver": "simulate"}},
           "from_rpm": 1.0, "to_rpm": 10000.0, "step_rpm": 1.0})
}

async fn cancelling_a_queued_and_a_running_job(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |c| c.workers = 1).await;
    let running = app.submit_sweep(&long_sweep()).await;
    app.wait_job(&running, Duration::from_secs(30), |v| {
        v["state"] == "running"
    })
    .await;
    // With the only worker busy, the next job stays queued.
    let queued = app
        .submit_sweep(&json!({"design": small_design(), "speeds_rpm": [500.0]}))
        .await;
    let v = app.get_json(&format!("/v1/jobs/{queued}")).await;
    assert_eq!(v["state"], "queued");

    let resp = app
        .client
        .post(app.url(&format!("/v1/jobs/{queued}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 200);
    let v: Value = resp.json().await.unwrap();
    assert_eq!(v["state"], "cancelled");
    assert_eq!(v["attempt"], 0, "a job cancelled in the queue never ran");
    // Cancelling again is harmless.
    let resp = app
        .client
        .post(app.url(&format!("/v1/jobs/{queued}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 200);

    // The running job reports progress, then stops at its next speed point once asked.
    let v = app
        .wait_job(&running, Duration::from_secs(30), |v| {
            v["progress"]["fraction"].as_f64().unwrap_or(0.0) > 0.0
        })
        .await;
    assert!(
        v["progress"]["message"]
            .as_str()
            .unwrap()
            .contains("speed points"),
        "{v}"
    );
    let resp = app
        .client
        .post(app.url(&format!("/v1/jobs/{running}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 202);
    let v: Value = resp.json().await.unwrap();
    assert_eq!(v["cancel_requested"], true);
    let v = app
        .wait_job(&running, Duration::from_secs(20), |v| {
            v["state"] == "cancelled"
        })
        .await;
    assert!(v["progress"]["fraction"].as_f64().unwrap() < 1.0, "{v}");
    assert_eq!(
        app.get(&format!("/v1/sweeps/{running}")).await.status(),
        409
    );

    // A finished job cannot be cancelled; the worker is free for new work.
    let next = app
        .submit_sweep(&json!({"design": small_design(), "speeds_rpm": [700.0]}))
        .await;
    let v = app.wait_terminal(&next).await;
    assert_eq!(v["state"], "succeeded");
    let resp = app
        .client
        .post(app.url(&format!("/v1/jobs/{next}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 409);
    let resp = app
        .client
        .post(app.url("/v1/jobs/no-such-job/cancel"))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 404);
    app.stop().await;
}

async fn idempotency_key_replays_the_same_job(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let body = json!({"design": small_design(), "speeds_rpm": [400.0, 800.0]});
    let post = |key: &'static str, body: Value| {
        let req = app
            .client
            .post(app.url("/v1/sweeps"))
            .header("Idempotency-Key", key)
            .json(&body);
        async move { req.send().await.unwrap() }
    };
    let first = post("ci-run-42", body.clone()).await;
    assert_eq!(first.status(), 202);
    assert!(first.headers().get("idempotent-replayed").is_none());
    let first: Value = first.json().await.unwrap();
    let second = post("ci-run-42", body.clone()).await;
    assert_eq!(second.status(), 202);
    assert_eq!(second.headers()["idempotent-replayed"], "true");
    let second: Value = second.json().await.unwrap();
    assert_eq!(first["id"], second["id"]);

    // The same key with a different request is refused, naming the header.
    let other = post(
        "ci-run-42",
        json!({"preset": "smooth", "speeds_rpm": [400.0]}),
    )
    .await;
    assert_eq!(other.status(), 422);
    let p: Value = other.json().await.unwrap();
    assert_eq!(p["errors"][0]["field"], "Idempotency-Key");

    // Another key makes another job; and only two jobs exist.
    let third: Value = post("ci-run-43", body.clone()).await.json().await.unwrap();
    assert_ne!(third["id"], first["id"]);
    let page = app.get_json("/v1/jobs?limit=100").await;
    assert_eq!(page["items"].as_array().unwrap().len(), 2);

    // Replays after completion still answer with the finished job.
    let id = first["id"].as_str().unwrap();
    app.wait_terminal(id).await;
    let again: Value = post("ci-run-42", body).await.json().await.unwrap();
    assert_eq!(again["id"], id);
    assert_eq!(again["state"], "succeeded");
    app.stop().await;
}

async fn jobs_and_designs_are_paginated_newest_first(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let mut ids = vec![];
    for i in 0..7 {
        ids.push(
            app.submit_sweep(
                &json!({"design": small_design(), "speeds_rpm": [300.0 + 100.0 * i as f64]}),
            )
            .await,
        );
    }
    let mut seen = vec![];
    let mut cursor: Option<String> = None;
    let mut pages = 0;
    loop {
        let path = match &cursor {
            Some(c) => format!("/v1/jobs?kind=sweep&limit=3&cursor={c}"),
            None => "/v1/jobs?kind=sweep&limit=3".to_string(),
        };
        let page = app.get_json(&path).await;
        pages += 1;
        let items = page["items"].as_array().unwrap();
        assert!(items.len() <= 3);
        seen.extend(items.iter().map(|j| j["id"].as_str().unwrap().to_string()));
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_string()),
            None => break,
        }
    }
    assert_eq!(pages, 3);
    let newest_first: Vec<String> = ids.iter().rev().cloned().collect();
    assert_eq!(seen, newest_first);

    // Filters.
    for id in &ids {
        app.wait_terminal(id).await;
    }
    let done = app.get_json("/v1/jobs?state=succeeded&limit=100").await;
    assert_eq!(done["items"].as_array().unwrap().len(), 7);
    let queued = app.get_json("/v1/jobs?state=queued").await;
    assert!(queued["items"].as_array().unwrap().is_empty());
    let other_kind = app.get_json("/v1/jobs?kind=optimization").await;
    assert!(other_kind["items"].as_array().unwrap().is_empty());

    // Designs paginate the same way.
    for i in 0..5 {
        let resp = app
            .post_json(
                "/v1/designs",
                &json!({"name": format!("d{i}"), "design": small_design()}),
            )
            .await;
        assert_eq!(resp.status(), 201);
    }
    let p1 = app.get_json("/v1/designs?limit=2").await;
    let p2 = app
        .get_json(&format!(
            "/v1/designs?limit=2&cursor={}",
            p1["next_cursor"].as_str().unwrap()
        ))
        .await;
    let p3 = app
        .get_json(&format!(
            "/v1/designs?limit=2&cursor={}",
            p2["next_cursor"].as_str().unwrap()
        ))
        .await;
    assert!(p3["next_cursor"].is_null());
    let names: Vec<&str> = [&p1, &p2, &p3]
        .iter()
        .flat_map(|p| {
            p["items"]
                .as_array()
                .unwrap()
                .iter()
                .map(|d| d["name"].as_str().unwrap())
        })
        .collect();
    assert_eq!(names, ["d4", "d3", "d2", "d1", "d0"]);
    let unique: HashSet<&str> = names.iter().copied().collect();
    assert_eq!(unique.len(), 5);
    app.stop().await;
}

crate::on_both_backends!(
    cancelling_a_queued_and_a_running_job,
    idempotency_key_replays_the_same_job,
    jobs_and_designs_are_paginated_newest_first,
);
