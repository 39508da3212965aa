//! The committed OpenAPI document equals the one generated from the code. Regenerate with
//! `UPDATE_OPENAPI=1 cargo test --test api openapi`.

use crate::helpers::spawn_app;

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
async fn served_document_is_the_generated_one() {
    let app = spawn_app().await;
    let resp = app.get("/openapi.json").await;
    assert_eq!(resp.status(), 200);
    assert_eq!(resp.text().await.unwrap(), wetclutch::api::openapi_json());
    app.stop().await;
}
