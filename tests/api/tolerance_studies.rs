//! Tolerance studies end to end (issue 23, docs/model.md §10): every input at zero width gives
//! the nominal sweep bit for bit; the Couette regime's mean torque against its closed form;
//! `P_contact(n)` as a share of samples; determinism; the samples table and the charts; every
//! bad input a 422 naming its field. Each body runs on SQLite and PostgreSQL.

use serde_json::{json, Value};

use crate::backends::FreshDatabase;
use crate::helpers::{assert_attachment, small_design, spawn_app_on, TestApp};

const METRICS: [&str; 6] = [
    "peak_low_speed_torque_nm",
    "peak_low_speed_rpm",
    "torque_at_max_speed_nm",
    "mean_power_loss_w",
    "critical_rubbing_rpm",
    "sustained_rubbing_rpm",
];

/// Submits a study and waits for it to succeed; returns its id.
async fn run_study(app: &TestApp, body: &Value) -> String {
    let resp = app.post_json("/v1/tolerance-studies", body).await;
    let status = resp.status();
    let text = resp.text().await.unwrap();
    assert_eq!(status, 202, "{text}");
    let job: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(job["kind"], "tolerance_study");
    let id = job["id"].as_str().unwrap().to_string();
    let done = app.wait_terminal(&id).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    assert_eq!(done["progress"]["fraction"], 1.0, "{done}");
    assert_eq!(
        done["links"]["result"],
        format!("/v1/tolerance-studies/{id}")
    );
    id
}

/// The samples table as rows of cells, after checking its header.
async fn samples_table(app: &TestApp, id: &str, columns: &[&str]) -> Vec<Vec<String>> {
    let resp = app
        .get(&format!("/v1/tolerance-studies/{id}/samples.csv"))
        .await;
    let name = format!("tolerance-study-{id}.csv");
    assert_attachment(&resp, "text/csv; charset=utf-8", &name);
    let text = resp.text().await.unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut expected = vec!["sample"];
    expected.extend(columns);
    expected.extend(METRICS);
    assert_eq!(header, expected);
    lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

/// A nominal value as the samples table writes it: shortest round-trip text, empty for null.
fn cell_of(v: &Value) -> String {
    match v.as_f64() {
        Some(x) => format!("{x}"),
        None => String::new(),
    }
}

async fn zero_width_inputs_give_the_nominal_sweep_bit_for_bit(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    // Every input, each distribution kind, at zero width around the design's own value (the
    // clearances per gap; the common mode in the second study, as the two go separately).
    let mut design = small_design();
    design["geometry"] = json!({"clearances_mm": [0.19, 0.2, 0.21, 0.2]});
    let inputs = json!({
        "geometry.clearances_mm": {"distribution": "normal", "sd": 0.0},
        "dynamics.wobble_mrad": {"distribution": "uniform", "low": 8.0, "high": 8.0},
        "operation.supply_flow_l_min": {"distribution": "triangular", "low": 1.5, "mode": 1.5, "high": 1.5},
        "oil.temperature_c": {"distribution": "lognormal", "sigma_log": 0.0},
        "model.pump_coefficient": {"distribution": "normal", "mean": 0.06, "sd": 0.0},
        "oil.contact_angle_deg": {"distribution": "uniform", "low": 30.0, "high": 30.0},
        "dynamics.friction_coefficient": {"distribution": "lognormal", "median": 0.12, "sigma_log": 0.0},
        "oil.surface_tension_n_m": {"distribution": "normal", "sd": 0.0},
    });
    let body = json!({
        "design": design, "from_rpm": 1000.0, "to_rpm": 5000.0, "step_rpm": 1000.0,
        "inputs": inputs, "samples": 16,
    });
    let id = run_study(&app, &body).await;
    let study = app.get_json(&format!("/v1/tolerance-studies/{id}")).await;
    assert_eq!(study["samples"], 16);
    assert_eq!(study["sweeps"], 17);
    let nominal = &study["nominal"];
    let points = nominal["points"].as_array().unwrap();
    assert_eq!(points.len(), 5);
    // Every sample's metrics are the nominal sweep's, to the last bit (the CSV writes the
    // shortest text that reads back as the same f64).
    let columns: Vec<String> = (0..4)
        .map(|k| format!("geometry.clearances_mm[{k}]"))
        .chain(
            [
                "dynamics.wobble_mrad",
                "operation.supply_flow_l_min",
                "oil.temperature_c",
                "model.pump_coefficient",
                "oil.contact_angle_deg",
                "dynamics.friction_coefficient",
                "oil.surface_tension_n_m",
            ]
            .map(String::from),
        )
        .collect();
    let column_refs: Vec<&str> = columns.iter().map(String::as_str).collect();
    let rows = samples_table(&app, &id, &column_refs).await;
    assert_eq!(rows.len(), 16);
    let expected_inputs = [
        "0.19", "0.2", "0.21", "0.2", "8", "1.5", "40", "0.06", "30", "0.12", "0.03",
    ];
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[0], i.to_string());
        assert_eq!(&row[1..12], expected_inputs.as_slice(), "sample {i}");
        for (k, m) in METRICS.iter().enumerate() {
            assert_eq!(
                row[12 + k],
                cell_of(&nominal["summary"][m]),
                "sample {i} {m}"
            );
        }
    }
    // Every quantile and band equals the nominal value exactly.
    for m in METRICS {
        let s = &study["statistics"][m];
        let v = &nominal["summary"][m];
        for q in ["min", "max", "p05", "p25", "p50", "p75", "p95", "mean"] {
            assert_eq!(&s[q], v, "{m}.{q}: {s}");
        }
        if v.is_f64() {
            assert_eq!(s["sd"], 0.0, "{m}");
        }
    }
    let bands = study["bands"].as_array().unwrap();
    assert_eq!(bands.len(), 5);
    for (b, p) in bands.iter().zip(points) {
        assert_eq!(b["speed_rpm"], p["speed_rpm"]);
        for col in [
            "torque_total_nm",
            "torque_viscous_nm",
            "torque_collision_nm",
        ] {
            for q in ["mean", "p05", "p25", "p50", "p75", "p95"] {
                assert_eq!(b[col][q], p[col], "{col}.{q} at {}", p["speed_rpm"]);
            }
        }
        assert_eq!(b["contact_probability"].as_f64(), p["contact"].as_f64());
    }

    // The common-mode clearance at zero width on the reference clearances, likewise.
    let body = json!({
        "design": small_design(), "speeds_rpm": [500.0, 3000.0, 4500.0],
        "inputs": {"geometry.clearance_mm": {"distribution": "uniform", "low": 0.2, "high": 0.2}},
        "samples": 8, "method": "random",
    });
    let id = run_study(&app, &body).await;
    let study = app.get_json(&format!("/v1/tolerance-studies/{id}")).await;
    let rows = samples_table(&app, &id, &["geometry.clearance_mm"]).await;
    assert_eq!(rows.len(), 8);
    for row in &rows {
        assert_eq!(row[1], "0.2");
        for (k, m) in METRICS.iter().enumerate() {
            assert_eq!(row[2 + k], cell_of(&study["nominal"]["summary"][m]), "{m}");
        }
    }
}

/// The smooth plate's total torque at 100 rpm over clearances a and b, straight from the engine.
fn smooth_torque(clearance_mm: f64) -> f64 {
    let mut spec = wetclutch::schema::Preset::Smooth.design();
    spec.geometry.clearance_mm = clearance_mm;
    spec.model.radial_nodes = 51;
    spec.model.strips = 12;
    let design = spec.to_engine().unwrap();
    let sweep = wetclutch_engine::sweep(&design, &[100.0], &()).unwrap();
    let p = &sweep.points[0];
    assert_eq!(p.torque_collision_nm, 0.0);
    p.torque_total_nm
}

async fn the_couette_regimes_mean_torque_is_the_closed_forms(db: FreshDatabase) {
    let (a, b, h0) = (0.15_f64, 0.25_f64, 0.2_f64);
    // The model first: at 100 rpm the smooth pack is in full film, T = πμω(r_o⁴ − r_i⁴)/(2h)
    // per gap (docs/model.md §4), so T·h is the same at every clearance of [a, b].
    let (ta, t0, tb) = (smooth_torque(a), smooth_torque(h0), smooth_torque(b));
    for (t, h) in [(ta, a), (tb, b)] {
        let ratio = t * h / (t0 * h0);
        assert!(
            (ratio - 1.0).abs() < 1e-9,
            "T·h at {h} mm is {ratio} × T·h at h0"
        );
    }
    // E[T] = T(h0)·h0·E[1/h], E[1/h] = ln(b/a)/(b − a) for h uniform on [a, b].
    let expected = t0 * h0 * (b / a).ln() / (b - a);

    let app = spawn_app_on(&db.url, |_| {}).await;
    let body = json!({
        "preset": "smooth",
        "design": {"model": {"radial_nodes": 51, "strips": 12}},
        "speeds_rpm": [100.0],
        "inputs": {"geometry.clearance_mm": {"distribution": "uniform", "low": a, "high": b}},
        "samples": 64,
    });
    let id = run_study(&app, &body).await;
    let study = app.get_json(&format!("/v1/tolerance-studies/{id}")).await;
    let band = &study["bands"][0]["torque_total_nm"];
    let mean = band["mean"].as_f64().unwrap();
    assert!(
        ((mean - expected) / expected).abs() < 0.005,
        "mean {mean} N·m, closed form {expected} N·m"
    );
    assert_eq!(
        study["nominal"]["points"][0]["torque_total_nm"].as_f64(),
        Some(t0)
    );
    // The statistics of the metric of this one speed: T at the top speed.
    let s = &study["statistics"]["torque_at_max_speed_nm"];
    assert_eq!(s["mean"].as_f64(), Some(mean));
    let (low, high) = (
        s["mean_ci"]["low"].as_f64().unwrap(),
        s["mean_ci"]["high"].as_f64().unwrap(),
    );
    assert!(
        low <= expected && expected <= high,
        "{expected} outside [{low}, {high}]"
    );
    // The torque is monotone in h, so its extremes are those of the clearances drawn.
    let (min, max) = (s["min"].as_f64().unwrap(), s["max"].as_f64().unwrap());
    assert!(
        tb <= min && max <= ta,
        "[{min}, {max}] outside [T(b), T(a)] = [{tb}, {ta}]"
    );
    assert_eq!(
        study["statistics"]["sustained_rubbing_rpm"]["no_rubbing_probability"],
        1.0
    );
}

async fn contact_probability_is_a_share_and_the_artefacts_are_served(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let body = json!({
        "design": small_design(), "from_rpm": 2000.0, "to_rpm": 5000.0, "step_rpm": 500.0,
        "inputs": {
            "dynamics.wobble_mrad": {"distribution": "uniform", "low": 4.0, "high": 12.0},
            "oil.temperature_c": {"distribution": "normal", "sd": 5.0},
        },
        "samples": 8, "seed": 7, "sensitivity": true,
    });
    let id = run_study(&app, &body).await;
    let study = app.get_json(&format!("/v1/tolerance-studies/{id}")).await;
    // 8 samples · (2 factors + 2) rows + the nominal sweep.
    assert_eq!(study["sweeps"], 33);
    assert_eq!(study["samples"], 8);
    for b in study["bands"].as_array().unwrap() {
        let p = b["contact_probability"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&p), "{p}");
        let k = p * 8.0;
        assert_eq!(k, k.round(), "{p} is not a share of 8 samples");
    }
    let rows = samples_table(&app, &id, &["dynamics.wobble_mrad", "oil.temperature_c"]).await;
    assert_eq!(rows.len(), 8);
    for row in &rows {
        let wobble: f64 = row[1].parse().unwrap();
        assert!((4.0..=12.0).contains(&wobble), "{wobble}");
    }
    // The rubbing speeds' share of samples that never rub, beside their statistics.
    for m in ["critical_rubbing_rpm", "sustained_rubbing_rpm"] {
        // The metrics follow `sample` and the two input columns.
        let column = 3 + METRICS.iter().position(|x| *x == m).unwrap();
        let never = rows.iter().filter(|r| r[column].is_empty()).count();
        let p = study["statistics"][m]["no_rubbing_probability"]
            .as_f64()
            .unwrap();
        assert_eq!(p, never as f64 / 8.0, "{m}");
    }
    // Sensitivity of every metric for each input, indices with their intervals.
    for m in METRICS {
        for input in ["dynamics.wobble_mrad", "oil.temperature_c"] {
            let s = &study["sensitivity"][m][input];
            assert!(
                s.get("first_order").is_some() && s.get("total_ci").is_some(),
                "{m} {input}: {s}"
            );
        }
    }
    for chart in [
        "fan.svg",
        "contact.svg",
        "tornado.svg",
        "tornado.svg?metric=sustained_rubbing_rpm",
    ] {
        let resp = app
            .get(&format!("/v1/tolerance-studies/{id}/{chart}"))
            .await;
        assert_eq!(resp.status(), 200, "{chart}");
        assert_eq!(resp.headers()["content-type"], "image/svg+xml");
        let svg = resp.text().await.unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("{chart}: {e}"));
        assert_eq!(doc.root_element().tag_name().name(), "svg");
    }
    let resp = app
        .get(&format!(
            "/v1/tolerance-studies/{id}/tornado.svg?metric=torque"
        ))
        .await;
    assert_eq!(resp.status(), 422);
    let problem: Value = resp.json().await.unwrap();
    assert_eq!(problem["errors"][0]["field"], "metric");

    // Without sensitivity there is no tornado: a 409 that says why.
    let mut plain = body.clone();
    plain["sensitivity"] = json!(false);
    let plain_id = run_study(&app, &plain).await;
    let resp = app
        .get(&format!("/v1/tolerance-studies/{plain_id}/tornado.svg"))
        .await;
    assert_eq!(resp.status(), 409);
    let problem: Value = resp.json().await.unwrap();
    assert!(
        problem["detail"].as_str().unwrap().contains("sensitivity"),
        "{problem}"
    );
    let plain_study = app
        .get_json(&format!("/v1/tolerance-studies/{plain_id}"))
        .await;
    assert!(plain_study["sensitivity"].is_null());
    assert!(plain_study["links"].get("tornado_svg").is_none());
    // The plain study's samples are the sensitivity study's A rows: the same statistics.
    assert_eq!(plain_study["statistics"], study["statistics"]);
    assert_eq!(plain_study["bands"], study["bands"]);

    // Not a study: 404; a sweep's id is not a study's either.
    let resp = app.get("/v1/tolerance-studies/nope").await;
    assert_eq!(resp.status(), 404);
}

async fn identical_submissions_give_identical_results(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let body = json!({
        "design": small_design(), "speeds_rpm": [800.0, 2400.0, 4000.0],
        "inputs": {
            "geometry.clearances_mm": {"distribution": "triangular", "low": 0.18, "mode": 0.2, "high": 0.22},
            "model.pump_coefficient": {"distribution": "lognormal", "sigma_log": 0.2},
        },
        "samples": 16,
    });
    let first = run_study(&app, &body).await;
    let second = run_study(&app, &body).await;
    let mut a = app
        .get_json(&format!("/v1/tolerance-studies/{first}"))
        .await;
    let mut b = app
        .get_json(&format!("/v1/tolerance-studies/{second}"))
        .await;
    for v in [&mut a, &mut b] {
        let o = v.as_object_mut().unwrap();
        o.remove("id");
        o.remove("links");
    }
    assert_eq!(a, b);
    let csv = |id: String| {
        let app = &app;
        async move {
            app.get(&format!("/v1/tolerance-studies/{id}/samples.csv"))
                .await
                .text()
                .await
                .unwrap()
        }
    };
    assert_eq!(csv(first).await, csv(second).await);
    // Four gaps drawn each on its own, and the pump coefficient.
    assert_eq!(a["columns"].as_array().unwrap().len(), 5);
}

/// POSTs `body` and returns the 422's fields.
async fn rejected(app: &TestApp, body: &Value) -> Vec<(String, String)> {
    let resp = app.post_json("/v1/tolerance-studies", body).await;
    let status = resp.status();
    let problem: Value = resp.json().await.unwrap();
    assert_eq!(status, 422, "{body}: {problem}");
    assert_eq!(problem["status"], 422);
    problem["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            (
                e["field"].as_str().unwrap().to_string(),
                e["message"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

async fn every_bad_input_is_a_422_naming_its_field(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let temperature = json!({"distribution": "normal", "mean": 40.0, "sd": 2.0});
    let with = |inputs: Value, extra: Value| {
        let mut body = json!({"inputs": inputs});
        for (k, v) in extra.as_object().unwrap() {
            body[k] = v.clone();
        }
        body
    };
    let cases: Vec<(Value, &str, &str)> = vec![
        (
            with(json!({"oil.colour": temperature}), json!({})),
            "inputs.oil.colour",
            "unknown input",
        ),
        (json!({}), "inputs", "at least one"),
        (with(json!({}), json!({})), "inputs", "at least one"),
        (
            with(
                json!({"oil.temperature_c": {"distribution": "normal", "sd": -1.0}}),
                json!({}),
            ),
            "inputs.oil.temperature_c.sd",
            "",
        ),
        (
            with(
                json!({"oil.temperature_c": {"distribution": "uniform", "low": 45.0, "high": 35.0}}),
                json!({}),
            ),
            "inputs.oil.temperature_c.high",
            "",
        ),
        (
            with(
                json!({"oil.temperature_c": {"distribution": "triangular", "low": 30.0, "mode": 50.0, "high": 45.0}}),
                json!({}),
            ),
            "inputs.oil.temperature_c.mode",
            "",
        ),
        (
            with(
                json!({"dynamics.wobble_mrad": {"distribution": "lognormal", "median": -2.0, "sigma_log": 0.1}}),
                json!({}),
            ),
            "inputs.dynamics.wobble_mrad.median",
            "",
        ),
        // Support outside the valid range: a uniform below 0 mrad, a triangular above 180°.
        (
            with(
                json!({"dynamics.wobble_mrad": {"distribution": "uniform", "low": -1.0, "high": 5.0}}),
                json!({}),
            ),
            "inputs.dynamics.wobble_mrad.low",
            "valid range",
        ),
        (
            with(
                json!({"oil.contact_angle_deg": {"distribution": "triangular", "low": 170.0, "mode": 175.0, "high": 190.0}}),
                json!({}),
            ),
            "inputs.oil.contact_angle_deg.high",
            "valid range",
        ),
        // A lognormal's (truncated) tail past the 10 mm clearance limit.
        (
            with(
                json!({"geometry.clearance_mm": {"distribution": "lognormal", "median": 5.0, "sigma_log": 1.0}}),
                json!({}),
            ),
            "inputs.geometry.clearance_mm.median",
            "valid range",
        ),
        // A normal's mean outside the range (its tails are truncated to it instead).
        (
            with(
                json!({"oil.temperature_c": {"distribution": "normal", "mean": 500.0, "sd": 2.0}}),
                json!({}),
            ),
            "inputs.oil.temperature_c.mean",
            "valid range",
        ),
        // Per-gap uniform shifted to each gap's nominal: gap 0 at 0.05 mm goes below zero.
        (
            with(
                json!({"geometry.clearances_mm": {"distribution": "uniform", "low": 0.05, "high": 0.35}}),
                json!({"design": {"geometry": {"clearances_mm": [0.05, 0.2, 0.2, 0.35]}}}),
            ),
            "inputs.geometry.clearances_mm.low",
            "gap 0",
        ),
        (
            with(
                json!({
                    "geometry.clearance_mm": {"distribution": "uniform", "low": 0.18, "high": 0.22},
                    "geometry.clearances_mm": {"distribution": "normal", "sd": 0.01},
                }),
                json!({}),
            ),
            "inputs.geometry.clearances_mm",
            "not both",
        ),
        (
            with(
                json!({"oil.temperature_c": temperature}),
                json!({"samples": 100}),
            ),
            "samples",
            "power of two",
        ),
        (
            with(
                json!({"oil.temperature_c": temperature}),
                json!({"samples": 8192}),
            ),
            "samples",
            "at most 4096",
        ),
        (
            with(
                json!({"oil.temperature_c": temperature}),
                json!({"samples": 8192, "method": "random"}),
            ),
            "samples",
            "at most 4096",
        ),
        // The budget: 4096 samples × 3 factors... with sensitivity: 4096·4 + 1 sweeps × 60 speeds.
        (
            with(
                json!({"oil.temperature_c": temperature, "dynamics.wobble_mrad": {"distribution": "normal", "sd": 1.0}}),
                json!({"samples": 4096, "sensitivity": true}),
            ),
            "samples",
            "speed points",
        ),
        (
            with(
                json!({"oil.temperature_c": {"distribution": "normal", "mean": 40.0, "sd": 2.0, "median": 3.0}}),
                json!({}),
            ),
            "inputs.oil.temperature_c.median",
            "unknown field",
        ),
        (
            with(
                json!({"oil.temperature_c": {"distribution": "gamma", "k": 2.0}}),
                json!({}),
            ),
            "inputs.oil.temperature_c.distribution",
            "must be one of",
        ),
        (
            with(
                json!({"oil.temperature_c": temperature}),
                json!({"method": "latin"}),
            ),
            "method",
            "",
        ),
    ];
    for (body, field, words) in &cases {
        let errors = rejected(&app, body).await;
        assert!(
            errors.iter().any(|(f, m)| f == field && m.contains(words)),
            "expected {field} ({words}) in {errors:?} for {body}"
        );
    }
    // A random sample of any size is fine; so is a non-power of two... with `random` only.
    let ok = with(
        json!({"oil.temperature_c": temperature}),
        json!({"samples": 100, "method": "random", "speeds_rpm": [500.0]}),
    );
    let resp = app.post_json("/v1/tolerance-studies", &ok).await;
    assert_eq!(resp.status(), 202);
    // The design's and the study's errors come together.
    let both = with(
        json!({"oil.colour": temperature}),
        json!({"design": {"geometry": {"clearance_mm": -1.0}}, "samples": 3}),
    );
    let fields: Vec<String> = rejected(&app, &both)
        .await
        .into_iter()
        .map(|(f, _)| f)
        .collect();
    assert!(
        fields.contains(&"design.geometry.clearance_mm".to_string()),
        "{fields:?}"
    );
    assert!(fields.contains(&"samples".to_string()), "{fields:?}");
}

crate::on_both_backends!(
    zero_width_inputs_give_the_nominal_sweep_bit_for_bit,
    the_couette_regimes_mean_torque_is_the_closed_forms,
    contact_probability_is_a_share_and_the_artefacts_are_served,
    identical_submissions_give_identical_results,
    every_bad_input_is_a_422_naming_its_field,
);
