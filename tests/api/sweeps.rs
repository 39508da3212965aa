//! Sweeps end to end: submit, follow events, fetch JSON, CSV and SVG; the CSV equals what the
//! engine computes for the same design.

use serde_json::{json, Value};
use wetclutch::report::{csv::to_csv, SweepReport, CSV_HEADER};

use crate::backends::FreshDatabase;
use crate::helpers::{assert_attachment, follow_events, small_design, spawn_app_on};

async fn sweep_runs_to_completion_and_its_csv_matches_the_engine(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let design = small_design();
    let body = json!({"design": design, "from_rpm": 500.0, "to_rpm": 4000.0, "step_rpm": 500.0});
    let resp = app.post_json("/v1/sweeps", &body).await;
    assert_eq!(resp.status(), 202);
    let location = resp.headers()["location"].to_str().unwrap().to_string();
    let job: Value = resp.json().await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    assert_eq!(location, format!("/v1/jobs/{id}"));
    assert_eq!(job["kind"], "sweep");

    let events = follow_events(&app, &id).await;
    let (last_name, last) = events.last().expect("at least one event");
    assert_eq!(last_name, "state");
    assert_eq!(last["state"], "succeeded", "{last}");
    assert_eq!(last["progress"]["fraction"], 1.0);
    assert_eq!(events[0].1["id"], id.as_str());

    let job = app.get_json(&format!("/v1/jobs/{id}")).await;
    assert_eq!(job["state"], "succeeded");
    assert_eq!(job["attempt"], 1);
    assert!(job["finished_at"].is_string());
    assert_eq!(job["links"]["csv"], format!("/v1/sweeps/{id}/curve.csv"));

    // JSON results: the same field names as the CSV, and the summary.
    let sweep = app.get_json(&format!("/v1/sweeps/{id}")).await;
    let points = sweep["points"].as_array().unwrap();
    assert_eq!(points.len(), 8);
    let keys: Vec<&str> = points[0]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    let mut csv_cols: Vec<&str> = CSV_HEADER.split(',').collect();
    let mut keys_sorted = keys.clone();
    keys_sorted.sort_unstable();
    csv_cols.sort_unstable();
    assert_eq!(keys_sorted, csv_cols);
    for k in [
        "peak_low_speed_torque_nm",
        "peak_low_speed_rpm",
        "critical_rubbing_rpm",
        "torque_at_max_speed_nm",
        "mean_power_loss_w",
        "contact_area_coefficient",
    ] {
        assert!(sweep["summary"].get(k).is_some(), "summary.{k} missing");
    }
    assert_eq!(sweep["design"]["model"]["radial_nodes"], 51);
    assert_eq!(
        sweep["design"]["geometry"]["inner_radius_mm"], 70.0,
        "defaults are filled in"
    );

    // CSV: byte-equal to the engine's sweep of the same design through the same writer.
    let resp = app.get(&format!("/v1/sweeps/{id}/curve.csv")).await;
    assert_attachment(&resp, "text/csv; charset=utf-8", &format!("sweep-{id}.csv"));
    let csv = resp.text().await.unwrap();
    assert_eq!(csv.lines().next(), Some(CSV_HEADER));
    let spec = wetclutch::schema::parse_design_json(&design.to_string()).unwrap();
    let engine_design = spec.to_engine().unwrap();
    let speeds: Vec<f64> = (1..=8).map(|i| 500.0 * i as f64).collect();
    let expected = wetclutch_engine::sweep(&engine_design, &speeds, &()).unwrap();
    let expected_report = SweepReport::from(&expected);
    assert_eq!(csv, to_csv(&expected_report.points));
    // And the JSON summary is the engine's.
    let summary: wetclutch::report::SummaryRecord =
        serde_json::from_value(sweep["summary"].clone()).unwrap();
    assert_eq!(summary, expected_report.summary);

    // SVG plot.
    let resp = app.get(&format!("/v1/sweeps/{id}/curve.svg")).await;
    assert_eq!(resp.status(), 200);
    assert_eq!(resp.headers()["content-type"], "image/svg+xml");
    let svg = resp.text().await.unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("</svg>"));
    app.stop().await;
}

async fn presets_stored_designs_explicit_speeds_and_evaluate(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let presets = app.get_json("/v1/presets").await;
    let names: Vec<&str> = presets
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["smooth", "radial", "spiral70"]);
    let smooth = app.get_json("/v1/presets/smooth").await;
    assert!(smooth["design"]["grooves"].is_null());
    let spiral = app.get_json("/v1/presets/spiral70").await;
    assert_eq!(
        spiral["design"]["grooves"]["profile"]["initial"],
        "spiral70"
    );
    assert_eq!(spiral["design"]["oil"]["nu40_mm2_s"], 35.0);
    assert_eq!(app.get("/v1/presets/helical").await.status(), 404);

    // Store a design, fetch it, sweep it by id with an explicit speed list.
    let resp = app.post_json("/v1/designs", &json!({"name": "coarse smooth", "design": {"grooves": null, "model": {"radial_nodes": 51, "strips": 12, "revolutions": 10}}})).await;
    assert_eq!(resp.status(), 201);
    let location = resp.headers()["location"].to_str().unwrap().to_string();
    let stored: Value = resp.json().await.unwrap();
    let design_id = stored["id"].as_str().unwrap().to_string();
    assert_eq!(location, format!("/v1/designs/{design_id}"));
    let fetched = app.get_json(&location).await;
    assert_eq!(fetched["design"], stored["design"]);
    assert_eq!(fetched["name"], "coarse smooth");

    let id = app
        .submit_sweep(&json!({"design_id": design_id, "speeds_rpm": [1200.0, 300.0, 600.0]}))
        .await;
    let job = app.wait_terminal(&id).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["design_id"], design_id.as_str());
    let sweep = app.get_json(&format!("/v1/sweeps/{id}")).await;
    let speeds: Vec<f64> = sweep["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["speed_rpm"].as_f64().unwrap())
        .collect();
    assert_eq!(
        speeds,
        [300.0, 600.0, 1200.0],
        "points come back in ascending speed"
    );
    assert_eq!(
        sweep["summary"]["contact_area_coefficient"], 1.0,
        "a smooth plate has ψ = 1"
    );

    // One point, synchronously: equal to the engine's evaluate_speed.
    let resp = app
        .post_json(
            "/v1/evaluate",
            &json!({"design": small_design(), "speed_rpm": 800.0}),
        )
        .await;
    assert_eq!(resp.status(), 200);
    let v: Value = resp.json().await.unwrap();
    let point: wetclutch::report::PointRecord = serde_json::from_value(v["point"].clone()).unwrap();
    let d = wetclutch::schema::parse_design_json(&small_design().to_string())
        .unwrap()
        .to_engine()
        .unwrap();
    let expected = wetclutch_engine::evaluate_speed(&d, 800.0).unwrap();
    assert_eq!(point, wetclutch::report::PointRecord::from(&expected));

    // Results of a sweep that has not succeeded are a 409, of an unknown one a 404.
    let unknown = "00000000-0000-0000-0000-000000000000";
    assert_eq!(
        app.get(&format!("/v1/sweeps/{unknown}")).await.status(),
        404
    );
    assert_eq!(
        app.get(&format!("/v1/sweeps/{unknown}/curve.csv"))
            .await
            .status(),
        404
    );
    assert_eq!(app.get(&format!("/v1/jobs/{unknown}")).await.status(), 404);
    assert_eq!(app.get("/healthz").await.status(), 200);
    assert_eq!(app.get("/readyz").await.status(), 200);
    let docs = app.get("/docs").await;
    assert_eq!(docs.status(), 200);
    assert!(docs.text().await.unwrap().contains("swagger-ui"));
    app.stop().await;
}

crate::on_both_backends!(
    sweep_runs_to_completion_and_its_csv_matches_the_engine,
    presets_stored_designs_explicit_speeds_and_evaluate,
);
