//! Named tokens with scopes (issue 25): each scope against each class of route, tokens kept
//! only as hashes, a malformed tokens file stopping the server, `wetclutch token new`, the
//! per-token queue quota and `submitted_by` in views and filters.

use std::process::Command;

use reqwest::{Method, StatusCode};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use wetclutch::server::ServeConfig;

use crate::backends::FreshDatabase;
use crate::helpers::{small_design, spawn_app_on, spawn_app_with, TestApp};

/// The raw tokens of the tests' file, by name.
pub const READER: &str = "reader-token-0123456789";
pub const ALICE: &str = "alice-token-0123456789";
pub const BOB: &str = "bob-token-0123456789";
pub const ROOT: &str = "root-token-0123456789";
/// The unnamed `--api-token`.
pub const PLAIN: &str = "plain-token-0123456789";

/// SHA-256 as lower-case hex, computed here with the `sha2` crate directly.
pub fn sha256_hex(token: &str) -> String {
    Sha256::digest(token.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// A tokens file of `reader` (read), `alice` (submit), `bob` (read,submit) and `root` (admin),
/// written in `dir`.
pub fn tokens_file(dir: &tempfile::TempDir) -> std::path::PathBuf {
    let text = format!(
        "# name  scopes  sha256\n\
         reader read {}\n\
         alice  submit {}   # a pipeline that only submits\n\
         \n\
         bob    read,submit {}\n\
         root   admin {}\n",
        sha256_hex(READER),
        sha256_hex(ALICE),
        sha256_hex(BOB),
        sha256_hex(ROOT),
    );
    let path = dir.path().join("tokens");
    std::fs::write(&path, text).expect("write the tokens file");
    path
}

/// Tokens from [`tokens_file`] and [`PLAIN`], no workers (jobs stay queued).
pub fn with_tokens(dir: &tempfile::TempDir) -> impl FnOnce(&mut ServeConfig) {
    let file = tokens_file(dir);
    move |c: &mut ServeConfig| {
        c.api_tokens_file = Some(file);
        c.api_tokens = vec![PLAIN.into()];
        c.workers = 0;
    }
}

pub async fn send(
    app: &TestApp,
    method: Method,
    path: &str,
    token: Option<&str>,
    body: Option<&Value>,
) -> reqwest::Response {
    let mut req = app.client.request(method, app.url(path));
    if let Some(t) = token {
        req = req.bearer_auth(t);
    }
    if let Some(b) = body {
        req = req.json(b);
    }
    req.send().await.expect("request")
}

fn sweep_body() -> Value {
    json!({"design": small_design(), "speeds_rpm": [500.0]})
}

/// Queues a sweep with `token`; its job id.
pub async fn submit_as(app: &TestApp, token: &str) -> String {
    let resp = send(
        app,
        Method::POST,
        "/v1/sweeps",
        Some(token),
        Some(&sweep_body()),
    )
    .await;
    assert_eq!(
        resp.status(),
        202,
        "{}",
        resp.text().await.unwrap_or_default()
    );
    let v: Value = resp.json().await.expect("job");
    v["id"].as_str().expect("id").to_string()
}

/// Stores a design with `token`; its id.
pub async fn design_as(app: &TestApp, token: &str) -> String {
    let body = json!({"name": "d", "design": small_design()});
    let resp = send(app, Method::POST, "/v1/designs", Some(token), Some(&body)).await;
    assert_eq!(
        resp.status(),
        201,
        "{}",
        resp.text().await.unwrap_or_default()
    );
    let v: Value = resp.json().await.expect("design");
    v["id"].as_str().expect("id").to_string()
}

/// A route class of the table, performed by `token`, with what it needs made by others first.
#[derive(Debug, Clone, Copy)]
enum Class {
    Get,
    SubmitJob,
    CreateDesign,
    CancelOwn,
    CancelOthers,
    DeleteOwn,
    DeleteOthers,
}

/// The status `class` gets with `token`.
async fn perform(app: &TestApp, class: Class, token: Option<&str>, own: &str) -> (u16, String) {
    let other = if own == BOB { ALICE } else { BOB };
    let path = match class {
        Class::Get => "/v1/jobs".to_string(),
        Class::SubmitJob => "/v1/sweeps".to_string(),
        Class::CreateDesign => "/v1/designs".to_string(),
        Class::CancelOwn => format!("/v1/jobs/{}/cancel", submit_as(app, own).await),
        Class::CancelOthers => format!("/v1/jobs/{}/cancel", submit_as(app, other).await),
        Class::DeleteOwn => format!("/v1/designs/{}", design_as(app, own).await),
        Class::DeleteOthers => format!("/v1/designs/{}", design_as(app, other).await),
    };
    let (method, body) = match class {
        Class::Get => (Method::GET, None),
        Class::SubmitJob => (Method::POST, Some(sweep_body())),
        Class::CreateDesign => (Method::POST, Some(json!({"design": small_design()}))),
        Class::CancelOwn | Class::CancelOthers => (Method::POST, None),
        Class::DeleteOwn | Class::DeleteOthers => (Method::DELETE, None),
    };
    let resp = send(app, method, &path, token, body.as_ref()).await;
    let status = resp.status().as_u16();
    (status, resp.text().await.unwrap_or_default())
}

async fn each_scope_against_each_route_class(db: FreshDatabase) {
    let dir = tempfile::tempdir().unwrap();
    let app = spawn_app_on(&db.url, with_tokens(&dir)).await;
    use Class::*;
    let bob_hash = sha256_hex(BOB);
    // (token, whose jobs and designs count as its own, class, status). A token that cannot
    // submit has its "own" things made by a token of the same name: none, so it uses bob's,
    // and the refusal comes from the scope before any ownership is looked at.
    let table: Vec<(Option<&str>, &str, Class, u16)> = vec![
        (Some(READER), BOB, Get, 200),
        (Some(READER), BOB, SubmitJob, 403),
        (Some(READER), BOB, CreateDesign, 403),
        (Some(READER), BOB, CancelOwn, 403),
        (Some(READER), BOB, DeleteOwn, 403),
        (Some(ALICE), ALICE, Get, 403),
        (Some(ALICE), ALICE, SubmitJob, 202),
        (Some(ALICE), ALICE, CreateDesign, 201),
        (Some(ALICE), ALICE, CancelOwn, 200),
        (Some(ALICE), ALICE, CancelOthers, 403),
        (Some(ALICE), ALICE, DeleteOwn, 204),
        (Some(ALICE), ALICE, DeleteOthers, 403),
        (Some(BOB), BOB, Get, 200),
        (Some(BOB), BOB, SubmitJob, 202),
        (Some(BOB), BOB, CancelOwn, 200),
        (Some(BOB), BOB, CancelOthers, 403),
        (Some(BOB), BOB, DeleteOwn, 204),
        (Some(BOB), BOB, DeleteOthers, 403),
        (Some(ROOT), ROOT, Get, 200),
        (Some(ROOT), ROOT, SubmitJob, 202),
        (Some(ROOT), ROOT, CreateDesign, 201),
        (Some(ROOT), ROOT, CancelOthers, 200),
        (Some(ROOT), ROOT, DeleteOthers, 204),
        (Some(PLAIN), PLAIN, Get, 200),
        (Some(PLAIN), PLAIN, SubmitJob, 202),
        (Some(PLAIN), PLAIN, CancelOthers, 200),
        (Some(PLAIN), PLAIN, DeleteOthers, 204),
        (None, BOB, Get, 401),
        (None, BOB, SubmitJob, 401),
        (None, BOB, CancelOthers, 401),
        (None, BOB, DeleteOthers, 401),
        (Some("not-a-token"), BOB, Get, 401),
        (Some(&bob_hash), BOB, Get, 401),
    ];
    let mut wrong = vec![];
    for (token, own, class, expected) in &table {
        let (status, body) = perform(&app, *class, *token, own).await;
        if status != *expected {
            wrong.push(format!(
                "{token:?} {class:?}: {status}, not {expected}: {body}"
            ));
            continue;
        }
        if status == 403 {
            let problem: Value = serde_json::from_str(&body).expect("problem json");
            assert_eq!(problem["status"], 403);
            assert_eq!(problem["type"], "urn:wetclutch:problem:forbidden");
            let detail = problem["detail"].as_str().unwrap_or_default();
            let names = match class {
                Get => detail.contains("lacks the `read` scope"),
                SubmitJob | CreateDesign => detail.contains("lacks the `submit` scope"),
                _ if *token == Some(READER) => detail.contains("lacks the `submit` scope"),
                _ => detail.contains("submitted by the token `") && detail.contains("`admin`"),
            };
            assert!(names, "{token:?} {class:?}: {detail}");
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_file_holds_only_hashes_and_the_raw_token_authenticates() {
    let dir = tempfile::tempdir().unwrap();
    let file = tokens_file(&dir);
    let text = std::fs::read_to_string(&file).unwrap();
    for raw in [READER, ALICE, BOB, ROOT] {
        assert!(!text.contains(raw), "the file must not hold {raw}");
    }
    let app = spawn_app_with(with_tokens(&dir)).await;
    let ok = send(&app, Method::GET, "/v1/designs", Some(READER), None).await;
    assert_eq!(ok.status(), 200);
    for wrong in [
        sha256_hex(READER),
        sha256_hex(READER).to_uppercase(),
        format!("{READER}x"),
    ] {
        let resp = send(&app, Method::GET, "/v1/designs", Some(&wrong), None).await;
        assert_eq!(resp.status(), 401, "{wrong}");
    }
    app.stop().await;
}

fn wetclutch(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wetclutch"))
        .args(args)
        .env_remove("WETCLUTCH_API_TOKENS")
        .env_remove("WETCLUTCH_API_TOKENS_FILE")
        .env_remove("WETCLUTCH_DATABASE")
        .output()
        .expect("run wetclutch")
}

#[test]
fn a_malformed_tokens_file_stops_the_server_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let good = format!("ci read {}", sha256_hex("t"));
    for (text, line, why) in [
        (
            format!("# ok\n{good}\nbad read,submit\n"),
            3,
            "expected 3 fields",
        ),
        (
            format!("{good}\nx read,delete {}\n", sha256_hex("u")),
            2,
            "unknown scope",
        ),
        (format!("\n\nci read {}\n", "the-raw-token"), 3, "SHA-256"),
    ] {
        let file = dir.path().join("tokens");
        std::fs::write(&file, &text).unwrap();
        let db = dir.path().join("never.db");
        let out = wetclutch(&[
            "serve",
            "--listen",
            "127.0.0.1:0",
            "--workers",
            "0",
            "--database",
            &format!("sqlite://{}", db.display()),
            "--api-tokens-file",
            &file.display().to_string(),
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{text}: {stderr}");
        assert!(
            stderr.contains(&format!("line {line}: ")),
            "{text}: {stderr}"
        );
        assert!(stderr.contains(why), "{text}: {stderr}");
        assert!(
            !db.exists(),
            "the server stopped before opening its database"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn token_new_prints_a_token_and_a_line_that_works_in_a_file() {
    let out = wetclutch(&["token", "new", "ci", "--scopes", "read,submit"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 2, "{stdout}");
    let token = lines[0];
    assert_eq!(token.len(), 64);
    assert!(token.bytes().all(|b| b.is_ascii_hexdigit()));
    let fields: Vec<&str> = lines[1].split_whitespace().collect();
    assert_eq!(fields, ["ci", "read,submit", sha256_hex(token).as_str()]);
    let again = wetclutch(&["token", "new", "ci", "--scopes", "read,submit"]);
    assert_ne!(
        String::from_utf8(again.stdout).unwrap().lines().next(),
        Some(token)
    );

    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("tokens");
    std::fs::write(&file, format!("{}\n", lines[1])).unwrap();
    let app = spawn_app_with(|c| {
        c.api_tokens_file = Some(file);
        c.workers = 0;
    })
    .await;
    let read = send(&app, Method::GET, "/v1/jobs", Some(token), None).await;
    assert_eq!(read.status(), 200);
    let job = submit_as(&app, token).await;
    let v = app_get(&app, &format!("/v1/jobs/{job}"), token).await;
    assert_eq!(v["submitted_by"], "ci");
    app.stop().await;

    for (args, named) in [
        (["token", "new", "ci", "--scopes", "read,write"], "--scopes"),
        (["token", "new", "c i", "--scopes", "read"], "NAME"),
    ] {
        let out = wetclutch(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(named), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty(), "no token printed for {args:?}");
    }
}

async fn app_get(app: &TestApp, path: &str, token: &str) -> Value {
    let resp = send(app, Method::GET, path, Some(token), None).await;
    assert_eq!(resp.status(), StatusCode::OK, "GET {path}");
    resp.json().await.expect("json")
}

async fn one_token_at_its_quota_is_refused_while_another_submits(db: FreshDatabase) {
    let dir = tempfile::tempdir().unwrap();
    let configure = with_tokens(&dir);
    let app = spawn_app_on(&db.url, |c| {
        configure(c);
        c.max_queued = 100;
        c.max_queued_per_token = Some(2);
    })
    .await;
    let first = submit_as(&app, BOB).await;
    submit_as(&app, BOB).await;
    let refused = send(
        &app,
        Method::POST,
        "/v1/sweeps",
        Some(BOB),
        Some(&sweep_body()),
    )
    .await;
    assert_eq!(refused.status(), 429);
    assert_eq!(refused.headers()["retry-after"], "5");
    let problem: Value = refused.json().await.unwrap();
    let detail = problem["detail"].as_str().unwrap();
    assert!(
        detail.contains("`bob`") && detail.contains("--max-queued-per-token"),
        "{detail}"
    );
    // The others still submit, the unnamed admin token included (it meets the global bound only).
    submit_as(&app, ALICE).await;
    submit_as(&app, ALICE).await;
    for _ in 0..3 {
        submit_as(&app, PLAIN).await;
    }
    // A job leaving the queue frees bob's share.
    let cancel = send(
        &app,
        Method::POST,
        &format!("/v1/jobs/{first}/cancel"),
        Some(BOB),
        None,
    )
    .await;
    assert_eq!(cancel.status(), 200);
    submit_as(&app, BOB).await;
    app.stop().await;
}

async fn jobs_and_designs_record_their_submitter_and_listings_filter_by_it(db: FreshDatabase) {
    let dir = tempfile::tempdir().unwrap();
    let app = spawn_app_on(&db.url, with_tokens(&dir)).await;
    let alices = [submit_as(&app, ALICE).await, submit_as(&app, ALICE).await];
    let bobs = submit_as(&app, BOB).await;
    let unnamed = submit_as(&app, PLAIN).await;
    let alice_design = design_as(&app, ALICE).await;
    let plain_design = design_as(&app, PLAIN).await;

    for (job, by) in [
        (&alices[0], json!("alice")),
        (&bobs, json!("bob")),
        (&unnamed, Value::Null),
    ] {
        let v = app_get(&app, &format!("/v1/jobs/{job}"), ROOT).await;
        assert_eq!(v["submitted_by"], by, "{job}");
    }
    let d = app_get(&app, &format!("/v1/designs/{alice_design}"), ROOT).await;
    assert_eq!(d["submitted_by"], "alice");
    let d = app_get(&app, &format!("/v1/designs/{plain_design}"), ROOT).await;
    assert_eq!(d["submitted_by"], Value::Null);

    let ids = |page: &Value| -> Vec<String> {
        page["items"]
            .as_array()
            .unwrap()
            .iter()
            .map(|j| j["id"].as_str().unwrap().to_string())
            .collect()
    };
    let page = app_get(&app, "/v1/jobs?submitted_by=alice", BOB).await;
    assert_eq!(
        ids(&page),
        [alices[1].clone(), alices[0].clone()],
        "newest first"
    );
    let page = app_get(
        &app,
        "/v1/jobs?submitted_by=bob&state=queued&kind=sweep",
        BOB,
    )
    .await;
    assert_eq!(ids(&page), [bobs.as_str()]);
    let page = app_get(&app, "/v1/jobs?submitted_by=nobody", BOB).await;
    assert!(ids(&page).is_empty());
    let page = app_get(&app, "/v1/jobs?submitted_by=alice&limit=1", BOB).await;
    assert_eq!(ids(&page), [alices[1].clone()]);
    let next = page["next_cursor"].as_str().unwrap();
    let page = app_get(
        &app,
        &format!("/v1/jobs?submitted_by=alice&limit=1&cursor={next}"),
        BOB,
    )
    .await;
    assert_eq!(ids(&page), [alices[0].clone()]);
    assert_eq!(page["next_cursor"], Value::Null);
    let page = app_get(&app, "/v1/jobs", BOB).await;
    assert_eq!(ids(&page).len(), 4);
    let page = app_get(&app, "/v1/designs?submitted_by=alice", BOB).await;
    assert_eq!(ids(&page), [alice_design.as_str()]);

    // A filter that can name no token is an error naming the field, with the others' errors.
    let resp = send(
        &app,
        Method::GET,
        "/v1/jobs?submitted_by=a/b&limit=0",
        Some(BOB),
        None,
    )
    .await;
    assert_eq!(resp.status(), 422);
    let problem: Value = resp.json().await.unwrap();
    let fields: Vec<&str> = problem["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["field"].as_str().unwrap())
        .collect();
    assert_eq!(fields, ["submitted_by", "limit"]);
    let resp = send(
        &app,
        Method::GET,
        "/v1/designs?submitted_by=",
        Some(BOB),
        None,
    )
    .await;
    assert_eq!(resp.status(), 422);

    // An idempotency key is one submitter's: another token reusing it is refused.
    let keyed = |token: &'static str| {
        app.client
            .post(app.url("/v1/sweeps"))
            .bearer_auth(token)
            .header("Idempotency-Key", "nightly-1")
            .json(&sweep_body())
            .send()
    };
    assert_eq!(keyed(BOB).await.unwrap().status(), 202);
    let replay = keyed(BOB).await.unwrap();
    assert_eq!(replay.status(), 202);
    assert_eq!(replay.headers()["idempotent-replayed"], "true");
    assert_eq!(keyed(ALICE).await.unwrap().status(), 422);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_tokens_submitted_by_is_null() {
    let app = crate::helpers::spawn_app_with(|c| c.workers = 0).await;
    let job = app.submit_sweep(&sweep_body()).await;
    let v = app.get_json(&format!("/v1/jobs/{job}")).await;
    assert_eq!(v["submitted_by"], Value::Null);
    assert!(v.as_object().unwrap().contains_key("submitted_by"));
    app.stop().await;
}

crate::on_both_backends!(
    each_scope_against_each_route_class,
    one_token_at_its_quota_is_refused_while_another_submits,
    jobs_and_designs_record_their_submitter_and_listings_filter_by_it,
);

#[test]
fn the_document_names_each_operations_scope() {
    let doc: Value = serde_json::to_value(wetclutch::api::openapi()).expect("doc json");
    let mut checked = 0;
    for (path, item) in doc["paths"].as_object().expect("paths") {
        if !path.starts_with("/v1/") {
            continue;
        }
        for (method, op) in item.as_object().expect("item") {
            let scope = if method == "get" { "read" } else { "submit" };
            assert_eq!(
                op["security"],
                json!([{"bearer": [scope]}]),
                "{method} {path}"
            );
            let forbidden = op["responses"]["403"]["description"]
                .as_str()
                .unwrap_or_default();
            assert!(
                forbidden.contains(&format!("`{scope}` scope")),
                "{method} {path}"
            );
            let described = op["description"].as_str().unwrap_or_default();
            assert!(
                described.contains(&format!("`{scope}` scope")),
                "{method} {path}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 30, "{checked} operations");
    let owned = &doc["paths"]["/v1/jobs/{id}"]["delete"]["responses"]["403"]["description"];
    assert!(
        owned.as_str().unwrap().contains("another token submitted"),
        "{owned}"
    );
}
