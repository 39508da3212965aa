//! The committed OpenAPI document equals the one generated from the code. Regenerate with
//! `UPDATE_OPENAPI=1 cargo test --test api openapi`.

use wetclutch::api::{openapi_json_for, Access};

use crate::helpers::{spawn_app, spawn_app_with};

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi/openapi.json");

#[test]
fn committed_openapi_document_is_up_to_date() {
    let generated = wetclutch::api::openapi_json();
    if std::env::var_os("UPDATE_OPENAPI").is_some() {
        std::fs::create_dir_all(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi")).unwrap();
        std::fs::write(PATH, &generated).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(PATH).unwrap_or_default();
    assert!(
        committed == generated,
        "openapi/openapi.json is stale; regenerate it with UPDATE_OPENAPI=1 cargo test --test api openapi"
    );
    let doc: serde_json::Value = serde_json::from_str(&generated).unwrap();
    assert!(doc["openapi"].as_str().unwrap().starts_with("3.1"));
    for path in [
        "/v1/sweeps",
        "/v1/jobs/{id}",
        "/v1/jobs/{id}/events",
        "/v1/sweeps/{id}/curve.csv",
        "/v1/designs",
        "/v1/evaluate",
    ] {
        assert!(doc["paths"].get(path).is_some(), "{path} missing");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_without_tokens_serves_the_open_document() {
    let app = spawn_app().await;
    let resp = app.get("/openapi.json").await;
    assert_eq!(resp.status(), 200);
    let served = resp.text().await.unwrap();
    assert_eq!(served, openapi_json_for(Access::Open));
    let doc: serde_json::Value = serde_json::from_str(&served).unwrap();
    assert!(doc["components"].get("securitySchemes").is_none());
    for (path, item) in doc["paths"].as_object().unwrap() {
        for (method, op) in item.as_object().unwrap() {
            assert!(op.get("security").is_none(), "{method} {path}");
            assert!(op["responses"].get("401").is_none(), "{method} {path}");
        }
    }
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_with_tokens_serves_the_committed_document() {
    let app = spawn_app_with(|c| c.api_tokens = vec!["a-token".into()]).await;
    let resp = app.get("/openapi.json").await;
    assert_eq!(resp.status(), 200);
    assert_eq!(resp.text().await.unwrap(), wetclutch::api::openapi_json());
    app.stop().await;
}
