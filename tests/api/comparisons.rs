//! `POST /v1/comparisons` (issue 22): stored sweeps aligned on their common speeds, with their
//! stored summaries and % differences against the first; the CSV and the JSON say the same;
//! an unknown id is a 404 naming it, a bad list a 422 naming the field.

use serde_json::{json, Value};

use crate::backends::FreshDatabase;
use crate::helpers::{assert_attachment, small_design, spawn_app_on, TestApp};

/// Runs a sweep of `body` to success; returns its id.
async fn sweep(app: &TestApp, body: Value) -> String {
    let id = app.submit_sweep(&body).await;
    let job = app.wait_terminal(&id).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    id
}

async fn compare(app: &TestApp, ids: &[&str], accept: &str) -> reqwest::Response {
    app.client
        .post(app.url("/v1/comparisons"))
        .header("accept", accept)
        .json(&json!({ "sweeps": ids }))
        .send()
        .await
        .expect("POST /v1/comparisons")
}

/// The problem of a refused comparison, after checking its status.
async fn refused(app: &TestApp, ids: &[&str], status: u16) -> Value {
    let resp = compare(app, ids, "application/json").await;
    assert_eq!(resp.status(), status, "{ids:?}");
    assert_eq!(resp.headers()["content-type"], "application/problem+json");
    resp.json().await.unwrap()
}

fn field_errors(problem: &Value) -> Vec<(String, String)> {
    problem["errors"]
        .as_array()
        .map(|errors| {
            errors
                .iter()
                .map(|e| {
                    (
                        e["field"].as_str().unwrap().to_string(),
                        e["message"].as_str().unwrap().to_string(),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

async fn sweeps_compare_on_their_common_speeds(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let radial = sweep(
        &app,
        json!({"preset": "radial", "design": small_design(), "speeds_rpm": [300.0, 600.0, 900.0, 1200.0]}),
    )
    .await;
    let spiral = sweep(
        &app,
        json!({"preset": "spiral70", "design": small_design(), "from_rpm": 600, "to_rpm": 1500, "step_rpm": 300}),
    )
    .await;

    let resp = compare(&app, &[&radial, &spiral], "application/json").await;
    assert_eq!(resp.status(), 200);
    let comparison: Value = resp.json().await.unwrap();
    let common = [600.0, 900.0, 1200.0];
    assert_eq!(comparison["speeds_rpm"], json!(common));

    // Each entry is its stored sweep: the summary as stored, the stored points at the common
    // speeds.
    let entries = comparison["sweeps"].as_array().unwrap();
    assert_eq!(entries.len(), 2);
    for (entry, id) in entries.iter().zip([&radial, &spiral]) {
        let stored = app.get_json(&format!("/v1/sweeps/{id}")).await;
        assert_eq!(entry["id"], id.as_str());
        assert_eq!(entry["preset"], stored["preset"]);
        assert_eq!(entry["summary"], stored["summary"]);
        let at_common: Vec<&Value> = stored["points"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| common.contains(&p["speed_rpm"].as_f64().unwrap()))
            .collect();
        assert_eq!(entry["points"], json!(at_common), "{id}");
    }

    // % differences against the first, recomputed here from the stored values.
    let torques = |k: usize| -> Vec<f64> {
        entries[k]["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["torque_total_nm"].as_f64().unwrap())
            .collect()
    };
    let expected: Vec<Option<f64>> = torques(0)
        .iter()
        .zip(torques(1))
        .map(|(t0, t1)| Some(100.0 * (t1 - t0) / t0))
        .collect();
    assert_eq!(expected.len(), common.len());
    let differences = |k: usize| -> Vec<Option<f64>> {
        entries[k]["difference_pct"]["torque_total"]
            .as_array()
            .unwrap()
            .iter()
            .map(Value::as_f64)
            .collect()
    };
    assert_eq!(differences(1), expected);
    assert_eq!(differences(0), vec![Some(0.0); common.len()]);
    let summary = |k: usize, key: &str| entries[k]["summary"][key].as_f64().unwrap();
    let peak = 100.0
        * (summary(1, "peak_low_speed_torque_nm") - summary(0, "peak_low_speed_torque_nm"))
        / summary(0, "peak_low_speed_torque_nm");
    assert_eq!(
        entries[1]["difference_pct"]["peak_low_speed_torque"].as_f64(),
        Some(peak)
    );

    // The CSV says exactly what the JSON says, row by row.
    let resp = compare(&app, &[&radial, &spiral], "text/csv").await;
    assert_attachment(&resp, "text/csv; charset=utf-8", "comparison.csv");
    let csv = resp.text().await.unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(wetclutch::report::comparison::COMPARISON_CSV_HEADER)
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2 * common.len());
    for row in &rows {
        let k: usize = row[0].parse().unwrap();
        let i = common
            .iter()
            .position(|&n| n == row[2].parse::<f64>().unwrap())
            .unwrap();
        let (entry, point) = (&entries[k], &entries[k]["points"][i]);
        assert_eq!(row[1], entry["id"].as_str().unwrap());
        for (cell, key) in row[3..7].iter().zip([
            "torque_total_nm",
            "torque_viscous_nm",
            "torque_collision_nm",
            "power_loss_w",
        ]) {
            assert_eq!(
                cell.parse::<f64>().unwrap(),
                point[key].as_f64().unwrap(),
                "{key}"
            );
        }
        assert_eq!(row[7], point["contact"].to_string());
        assert_eq!(
            row[8].parse::<f64>().ok(),
            entry["difference_pct"]["torque_total"][i].as_f64()
        );
    }

    let resp = compare(&app, &[&radial, &spiral], "image/svg+xml").await;
    assert_eq!(resp.status(), 200);
    assert_eq!(resp.headers()["content-type"], "image/svg+xml");
    assert!(resp.text().await.unwrap().starts_with("<svg"));

    // An id that does not exist: 404 naming it and its place.
    let unknown = "00000000-0000-0000-0000-000000000000";
    let problem = refused(&app, &[&radial, unknown], 404).await;
    let detail = problem["detail"].as_str().unwrap();
    assert!(
        detail.contains(unknown) && detail.contains("sweeps[1]"),
        "{detail}"
    );

    // Bad counts, a repeated id, sweeps without a shared speed: 422 naming the field.
    for ids in [vec![radial.as_str()], vec![radial.as_str(); 9]] {
        let problem = refused(&app, &ids, 422).await;
        assert_eq!(
            field_errors(&problem),
            [(
                "sweeps".to_string(),
                format!("must list 2 to 8 sweep ids, got {}", ids.len())
            )]
        );
    }
    let problem = refused(&app, &[&radial, &spiral, &radial], 422).await;
    assert_eq!(field_errors(&problem)[0].0, "sweeps[2]");
    let apart = sweep(
        &app,
        json!({"design": small_design(), "speeds_rpm": [5000.0]}),
    )
    .await;
    let problem = refused(&app, &[&radial, &apart], 422).await;
    assert_eq!(field_errors(&problem)[0].0, "sweeps");

    // A sweep that has not succeeded: 422 naming its place and its state. This one would take
    // minutes (the rub-impact simulation at 1500 rubbing speeds); it is cancelled at once.
    let rubbing: Vec<f64> = (0..1500).map(|k| 4000.0 + f64::from(k)).collect();
    let long = app
        .submit_sweep(&json!({
            "design": {"model": {"rub_solver": "simulate", "revolutions": 200}},
            "speeds_rpm": rubbing,
        }))
        .await;
    let resp = app
        .client
        .post(app.url(&format!("/v1/jobs/{long}/cancel")))
        .send()
        .await
        .unwrap();
    assert!(resp.status().is_success());
    let job = app.wait_terminal(&long).await;
    assert_eq!(job["state"], "cancelled", "{job}");
    let problem = refused(&app, &[&radial, &long], 422).await;
    let errors = field_errors(&problem);
    assert_eq!(errors[0].0, "sweeps[1]");
    assert!(errors[0].1.contains("is cancelled"), "{}", errors[0].1);
    app.stop().await;
}

crate::on_both_backends!(sweeps_compare_on_their_common_speeds,);
