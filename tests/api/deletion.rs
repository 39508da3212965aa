//! Deleting jobs and designs over HTTP (issue 25): a finished job goes with its results, an
//! unfinished one is 409, a referenced design or a job a design was saved from is 409 naming
//! the reference, another token's is 403 unless the caller is `admin`, an unknown id is 404.

use std::time::Duration;

use reqwest::Method;
use serde_json::{json, Value};
use wetclutch::store::designs::FrontDesignSource;

use crate::backends::FreshDatabase;
use crate::helpers::{small_design, spawn_app_on, TestApp};
use crate::tokens::{design_as, send, tokens_file, ALICE, BOB, ROOT};

/// Rows of `table` for job `id`, read directly from the database.
async fn rows_of(db: &FreshDatabase, table: &str, id: &str) -> i64 {
    use sqlx::Connection;
    let sql = format!("SELECT COUNT(*) FROM {table} WHERE job_id = $1");
    if db.url.starts_with("sqlite") {
        let mut conn = sqlx::SqliteConnection::connect(&db.url).await.unwrap();
        sqlx::query_scalar(&sql)
            .bind(id)
            .fetch_one(&mut conn)
            .await
            .unwrap()
    } else {
        let mut conn = sqlx::PgConnection::connect(&db.url).await.unwrap();
        sqlx::query_scalar(&sql)
            .bind(id)
            .fetch_one(&mut conn)
            .await
            .unwrap()
    }
}

async fn delete(app: &TestApp, path: &str, token: &str) -> (u16, Value) {
    let resp = send(app, Method::DELETE, path, Some(token), None).await;
    let status = resp.status().as_u16();
    let body = if status == 204 {
        assert!(resp.bytes().await.unwrap().is_empty(), "204 has no body");
        Value::Null
    } else {
        resp.json().await.expect("problem json")
    };
    (status, body)
}

async fn submit(app: &TestApp, token: &str, body: &Value) -> String {
    let resp = send(app, Method::POST, "/v1/sweeps", Some(token), Some(body)).await;
    assert_eq!(
        resp.status(),
        202,
        "{}",
        resp.text().await.unwrap_or_default()
    );
    let v: Value = resp.json().await.unwrap();
    v["id"].as_str().unwrap().to_string()
}

async fn state_of(app: &TestApp, id: &str) -> Value {
    let resp = send(
        app,
        Method::GET,
        &format!("/v1/jobs/{id}"),
        Some(ROOT),
        None,
    )
    .await;
    resp.json().await.unwrap()
}

async fn wait_for(app: &TestApp, id: &str, state: &str) {
    let deadline = std::time::Instant::now() + Duration::from_secs(120);
    loop {
        let v = state_of(app, id).await;
        if v["state"] == state {
            return;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "{id} never {state}: {v}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

async fn jobs_and_designs_are_deleted_by_their_owner_or_an_admin(db: FreshDatabase) {
    let dir = tempfile::tempdir().unwrap();
    let file = tokens_file(&dir);
    let app = spawn_app_on(&db.url, |c| {
        c.api_tokens_file = Some(file);
        c.workers = 1;
    })
    .await;

    // A finished sweep goes with its results, by its owner only.
    let done = submit(
        &app,
        ALICE,
        &json!({"design": small_design(), "speeds_rpm": [500.0, 900.0]}),
    )
    .await;
    wait_for(&app, &done, "succeeded").await;
    assert_eq!(rows_of(&db, "sweep_points", &done).await, 2);
    let (status, problem) = delete(&app, &format!("/v1/jobs/{done}"), BOB).await;
    assert_eq!(status, 403, "{problem}");
    // A design saved from the job keeps it: 409 naming the design, until the design goes.
    let saved = db
        .store()
        .await
        .save_front_design(
            "saved from the run",
            &wetclutch::schema::DesignSpec::default(),
            FrontDesignSource {
                job_id: &done,
                index: 0,
            },
            None,
        )
        .await
        .unwrap()
        .row
        .id;
    let (status, problem) = delete(&app, &format!("/v1/jobs/{done}"), ALICE).await;
    assert_eq!(status, 409, "{problem}");
    assert!(
        problem["detail"].as_str().unwrap().contains(&saved),
        "{problem}"
    );
    // The saved design was stored without a named token: only an admin may delete it.
    let (status, _) = delete(&app, &format!("/v1/designs/{saved}"), ALICE).await;
    assert_eq!(status, 403);
    assert_eq!(
        delete(&app, &format!("/v1/designs/{saved}"), ROOT).await.0,
        204
    );
    assert_eq!(
        delete(&app, &format!("/v1/jobs/{done}"), ALICE).await.0,
        204
    );
    let gone = send(
        &app,
        Method::GET,
        &format!("/v1/jobs/{done}"),
        Some(ROOT),
        None,
    )
    .await;
    assert_eq!(gone.status(), 404);
    let gone = send(
        &app,
        Method::GET,
        &format!("/v1/sweeps/{done}"),
        Some(ROOT),
        None,
    )
    .await;
    assert_eq!(gone.status(), 404);
    for table in ["sweep_points", "sweep_results", "job_attempts"] {
        assert_eq!(rows_of(&db, table, &done).await, 0, "{table}");
    }
    assert_eq!(
        delete(&app, &format!("/v1/jobs/{done}"), ALICE).await.0,
        404
    );

    // Running and queued jobs are 409 until they have stopped; a design a job names is 409
    // naming the job.
    let running = submit(
        &app,
        BOB,
        &json!({"design": {"model": {"rub_solver": "simulate"}}, "from_rpm": 1.0, "to_rpm": 10000.0, "step_rpm": 1.0}),
    )
    .await;
    wait_for(&app, &running, "running").await;
    let design = design_as(&app, BOB).await;
    let queued = submit(
        &app,
        BOB,
        &json!({"design_id": design, "speeds_rpm": [500.0]}),
    )
    .await;
    for (job, state) in [(&running, "running"), (&queued, "queued")] {
        let (status, problem) = delete(&app, &format!("/v1/jobs/{job}"), ROOT).await;
        assert_eq!(status, 409, "{problem}");
        assert!(
            problem["detail"]
                .as_str()
                .unwrap()
                .contains(&format!("is {state}")),
            "{problem}"
        );
    }
    let (status, problem) = delete(&app, &format!("/v1/designs/{design}"), BOB).await;
    assert_eq!(status, 409, "{problem}");
    assert!(
        problem["detail"].as_str().unwrap().contains(&queued),
        "{problem}"
    );
    for job in [&queued, &running] {
        let cancel = send(
            &app,
            Method::POST,
            &format!("/v1/jobs/{job}/cancel"),
            Some(BOB),
            None,
        )
        .await;
        assert!(cancel.status().is_success());
        wait_for(&app, job, "cancelled").await;
    }
    // An admin deletes another token's job; the owner its design once no job names it.
    assert_eq!(
        delete(&app, &format!("/v1/jobs/{queued}"), ROOT).await.0,
        204
    );
    assert_eq!(
        delete(&app, &format!("/v1/designs/{design}"), ALICE)
            .await
            .0,
        403
    );
    assert_eq!(
        delete(&app, &format!("/v1/designs/{design}"), BOB).await.0,
        204
    );
    let gone = send(
        &app,
        Method::GET,
        &format!("/v1/designs/{design}"),
        Some(ROOT),
        None,
    )
    .await;
    assert_eq!(gone.status(), 404);
    assert_eq!(
        delete(&app, &format!("/v1/jobs/{running}"), BOB).await.0,
        204
    );

    // Unknown ids, of either kind.
    let unknown = "0190a1b2-c3d4-7e5f-8a9b-0c1d2e3f4a5b";
    for path in [
        format!("/v1/jobs/{unknown}"),
        format!("/v1/designs/{unknown}"),
    ] {
        let (status, problem) = delete(&app, &path, ROOT).await;
        assert_eq!(status, 404, "{path}");
        assert_eq!(problem["type"], "urn:wetclutch:problem:not-found");
    }
    app.stop().await;
}

crate::on_both_backends!(jobs_and_designs_are_deleted_by_their_owner_or_an_admin);
