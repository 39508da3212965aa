//! What browsers and generated clients rely on beyond the schemas: an EventSource that stops
//! after the final state, CORS for the documented headers, closed sets that refuse unknown
//! words, a preset with a partial design laid over it, and validation problems readable on
//! their own.

use serde_json::{json, Value};

use crate::backends::FreshDatabase;
use crate::helpers::{small_design, spawn_app, spawn_app_on, spawn_app_with};

/// Reads one event stream to its end and returns the `id:` of its last event.
async fn last_event_id(app: &crate::helpers::TestApp, id: &str) -> String {
    let text = app
        .get(&format!("/v1/jobs/{id}/events"))
        .await
        .text()
        .await
        .expect("stream");
    text.lines()
        .filter_map(|l| l.strip_prefix("id:"))
        .map(|v| v.trim().to_string())
        .next_back()
        .expect("an event with an id")
}

async fn a_reconnect_after_the_final_event_is_answered_204(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let id = app
        .submit_sweep(&json!({"design": small_design(), "speeds_rpm": [400.0]}))
        .await;
    let job = app.wait_terminal(&id).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let final_id = last_event_id(&app, &id).await;
    // The final event's id is the job's last update.
    assert_eq!(final_id, job["updated_at"].as_str().unwrap());
    let url = app.url(&format!("/v1/jobs/{id}/events"));
    let again = app
        .client
        .get(&url)
        .header("Last-Event-ID", &final_id)
        .send()
        .await
        .unwrap();
    assert_eq!(again.status(), 204);
    assert!(again.bytes().await.unwrap().is_empty());
    // Any other Last-Event-ID (an earlier event) still gets the final state once.
    let earlier = app
        .client
        .get(&url)
        .header("Last-Event-ID", "2000-01-01T00:00:00Z")
        .send()
        .await
        .unwrap();
    assert_eq!(earlier.status(), 200);
    let text = earlier.text().await.unwrap();
    assert_eq!(text.matches("event: state").count(), 1, "{text}");
    app.stop().await;
}

const ORIGIN: &str = "http://127.0.0.1:5173";

/// The comma-separated values of a response header, lower-cased.
fn header_list(resp: &reqwest::Response, name: &str) -> Vec<String> {
    resp.headers()
        .get_all(name)
        .iter()
        .flat_map(|v| v.to_str().unwrap().split(','))
        .map(|s| s.trim().to_ascii_lowercase())
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cors_admits_the_documented_headers_and_exposes_the_answers() {
    let app = spawn_app_with(|c| c.cors_origins = vec![ORIGIN.into()]).await;
    let preflight = app
        .client
        .request(reqwest::Method::OPTIONS, app.url("/v1/sweeps"))
        .header("Origin", ORIGIN)
        .header("Access-Control-Request-Method", "POST")
        .header(
            "Access-Control-Request-Headers",
            "content-type,idempotency-key,x-request-id,last-event-id,authorization",
        )
        .send()
        .await
        .unwrap();
    assert!(preflight.status().is_success(), "{}", preflight.status());
    let allowed = header_list(&preflight, "access-control-allow-headers");
    for h in [
        "content-type",
        "authorization",
        "idempotency-key",
        "x-request-id",
        "last-event-id",
    ] {
        assert!(allowed.contains(&h.to_string()), "{h} not in {allowed:?}");
    }
    assert_eq!(
        header_list(&preflight, "access-control-max-age"),
        ["3600"],
        "max-age"
    );
    let resp = app
        .client
        .post(app.url("/v1/sweeps"))
        .header("Origin", ORIGIN)
        .header("x-request-id", "cors-1")
        .json(&json!({"design": small_design(), "speeds_rpm": [300.0]}))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 202);
    assert_eq!(
        header_list(&resp, "access-control-allow-origin"),
        [ORIGIN.to_string()]
    );
    let exposed = header_list(&resp, "access-control-expose-headers");
    for h in [
        "location",
        "retry-after",
        "content-disposition",
        "idempotent-replayed",
        "x-request-id",
    ] {
        assert!(exposed.contains(&h.to_string()), "{h} not in {exposed:?}");
    }
    app.stop().await;
}

/// The problem of a 422, checked for its shape: `detail` is the first error and a count.
async fn problem_of(resp: reqwest::Response) -> Value {
    assert_eq!(resp.status(), 422);
    let p: Value = resp.json().await.unwrap();
    let errors = p["errors"].as_array().expect("errors").clone();
    let first = format!(
        "{}: {}",
        errors[0]["field"].as_str().unwrap(),
        errors[0]["message"].as_str().unwrap()
    );
    let expected = match errors.len() {
        1 => first,
        n => format!("{first} (and {} more)", n - 1),
    };
    assert_eq!(p["detail"], expected);
    p
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unknown_kind_is_a_422_naming_kind() {
    let app = spawn_app().await;
    let p = problem_of(app.get("/v1/jobs?kind=sweeps").await).await;
    assert_eq!(p["errors"][0]["field"], "kind");
    // The message lists the document's kinds, in its order.
    let doc = wetclutch::api::openapi();
    let kinds = doc["components"]["schemas"]["JobKind"]["enum"]
        .as_array()
        .unwrap();
    let names: Vec<&str> = kinds.iter().map(|k| k.as_str().unwrap()).collect();
    assert!(
        names.contains(&"calibration") && names.len() >= 5,
        "{names:?}"
    );
    assert_eq!(
        p["errors"][0]["message"],
        format!("must be one of {}", names.join(", "))
    );
    // Every kind of the document is accepted.
    for kind in kinds {
        let resp = app
            .get(&format!("/v1/jobs?kind={}", kind.as_str().unwrap()))
            .await;
        assert_eq!(resp.status(), 200, "{kind}");
    }
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn validation_details_are_readable_and_in_the_apis_words() {
    let app = spawn_app().await;
    // One error: the detail is that error.
    let p = problem_of(
        app.post_json(
            "/v1/evaluate",
            &json!({"design": {"geometry": {"clearance_mm": "0.2"}}, "speed_rpm": 1000}),
        )
        .await,
    )
    .await;
    assert_eq!(p["errors"][0]["field"], "design.geometry.clearance_mm");
    assert_eq!(
        p["errors"][0]["message"],
        r#"must be a number, not a string ("0.2")"#
    );
    // Three errors: the first, and two more.
    let p = problem_of(
        app.post_json(
            "/v1/sweeps",
            &json!({"design": {"geometry": {"clearance_mm": -1, "plate_thickness_mm": 0}}, "speeds_rpm": [-5]}),
        )
        .await,
    )
    .await;
    assert_eq!(p["errors"].as_array().unwrap().len(), 3, "{p}");
    assert!(
        p["detail"].as_str().unwrap().ends_with("(and 2 more)"),
        "{p}"
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_preset_with_a_partial_design_is_the_preset_with_those_fields() {
    let app = spawn_app().await;
    let stored = app
        .post_json(
            "/v1/designs",
            &json!({"preset": "spiral70", "design": {"model": {"strips": 12}, "oil": {"temperature_c": 60}}}),
        )
        .await;
    assert_eq!(stored.status(), 201);
    let stored: Value = stored.json().await.unwrap();
    // The expectation: the preset as the server lists it, with the two fields changed here.
    let mut expected = app.get_json("/v1/presets/spiral70").await["design"].clone();
    expected["model"]["strips"] = json!(12);
    expected["oil"]["temperature_c"] = json!(60.0);
    assert_eq!(stored["design"], expected);
    // A sweep of a preset with a coarser model runs that preset's grooves on that model.
    let overlay = app
        .post_json(
            "/v1/evaluate",
            &json!({"preset": "smooth", "design": small_design(), "speed_rpm": 1500}),
        )
        .await;
    assert_eq!(overlay.status(), 200);
    let mut full = app.get_json("/v1/presets/smooth").await["design"].clone();
    for (k, v) in small_design()["model"].as_object().unwrap() {
        full["model"][k] = v.clone();
    }
    let reference = app
        .post_json("/v1/evaluate", &json!({"design": full, "speed_rpm": 1500}))
        .await;
    assert_eq!(reference.status(), 200);
    let (a, b): (Value, Value) = (
        overlay.json().await.unwrap(),
        reference.json().await.unwrap(),
    );
    assert_eq!(a["point"], b["point"]);
    // design_id and preset still exclude each other, naming both.
    let p = problem_of(
        app.post_json(
            "/v1/evaluate",
            &json!({"preset": "smooth", "design_id": stored["id"], "speed_rpm": 1500}),
        )
        .await,
    )
    .await;
    let fields: Vec<&str> = p["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["field"].as_str().unwrap())
        .collect();
    assert_eq!(fields, ["design_id", "preset"]);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_docs_page_is_served_whole_by_the_binary() {
    let app = spawn_app().await;
    let page = app.get("/docs/").await;
    assert_eq!(page.status(), 200);
    let html = page.text().await.unwrap();
    assert!(html.contains("swagger-ui"), "{html}");
    // Every script and stylesheet the page names is on this server, and is served.
    let mut assets = 0;
    for attr in ["src=\"", "href=\""] {
        for part in html.split(attr).skip(1) {
            let url = &part[..part.find('"').unwrap()];
            assert!(!url.contains("//"), "{url} is not on this server");
            let resp = app
                .get(&format!("/docs/{}", url.trim_start_matches("./")))
                .await;
            assert_eq!(resp.status(), 200, "{url}");
            assets += 1;
        }
    }
    assert!(assets >= 2, "{assets} assets");
    let init = app
        .get("/docs/swagger-initializer.js")
        .await
        .text()
        .await
        .unwrap();
    assert!(init.contains("/openapi.json"), "{init}");
    assert!(!init.contains("https://"), "{init}");
    app.stop().await;
}

crate::on_both_backends!(a_reconnect_after_the_final_event_is_answered_204,);
