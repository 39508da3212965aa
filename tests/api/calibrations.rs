//! Calibrations end to end (issue 15): curves made by the engine at known coefficients with
//! seeded noise, fitted over HTTP; every bad input a 422 naming its field; the artefacts; a
//! design saved with the fitted coefficients and swept; the CLI on the same data.
//!
//! The plates are the coarse test grid of `small_design` (51 radial nodes, 12 strips, 10
//! revolutions) with the radial and the spiral70 grooves: radial grooves do not pump
//! (sin β cos β = 0, docs/model.md §3), so the pump coefficient is identified by the spiral
//! plate, and the wobble by where both plates start to rub (§5.2).

use std::process::Command;

use serde_json::{json, Value};
use wetclutch::report::calibration::FIT_CSV_HEADER;
use wetclutch::schema::{DesignSpec, Preset};
use wetclutch_optim::Rng;

use crate::backends::FreshDatabase;
use crate::helpers::{assert_attachment, follow_events, spawn_app, spawn_app_on, TestApp};

/// The coefficients the synthetic rig really has (engine defaults: 0.06 and 8 mrad).
const TRUE_PUMP: f64 = 0.09;
const TRUE_WOBBLE_MRAD: f64 = 6.0;
/// Relative standard deviation of the synthetic torque noise.
const NOISE: f64 = 0.02;

/// `preset`'s design on the coarse test grid.
fn plate(preset: Preset) -> DesignSpec {
    let mut d = preset.design();
    d.model.radial_nodes = 51;
    d.model.strips = 12;
    d.model.revolutions = 10;
    d
}

/// 15 speeds, 400 to 6000 rpm: below the rupture fold, across it, and into rubbing.
fn speeds() -> Vec<f64> {
    (1..=15).map(|k| 400.0 * f64::from(k)).collect()
}

/// A standard normal deviate by Box–Muller.
fn gaussian(rng: &mut Rng) -> f64 {
    let u1 = 1.0 - rng.next_f64();
    let u2 = rng.next_f64();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The engine's torque of `design` at `speeds`.
fn engine_torques(design: &DesignSpec, speeds: &[f64]) -> Vec<f64> {
    let pack = wetclutch_engine::Pack::new(&design.engine_design().expect("valid")).expect("pack");
    speeds
        .iter()
        .map(|&n| pack.evaluate(n).expect("evaluates").torque_total_nm)
        .collect()
}

/// A measured curve: (speed [rpm], torque [N·m]) pairs.
type Curve = Vec<(f64, f64)>;

/// The rig's measurement of `design`: the engine at the true coefficients, times
/// (1 + NOISE·z).
fn measure(design: &DesignSpec, rng: &mut Rng) -> Curve {
    let mut truth = design.clone();
    truth.model.pump_coefficient = TRUE_PUMP;
    truth.dynamics.wobble_mrad = TRUE_WOBBLE_MRAD;
    let speeds = speeds();
    let torques = engine_torques(&truth, &speeds);
    speeds
        .into_iter()
        .zip(torques)
        .map(|(n, t)| (n, t * (1.0 + NOISE * gaussian(rng))))
        .collect()
}

/// The two measured curves: the radial plate as a JSON list, the spiral plate as CSV.
fn rig_data(seed: u64) -> (Curve, Curve) {
    let mut rng = Rng::new(seed);
    let radial = measure(&plate(Preset::Radial), &mut rng);
    let spiral = measure(&plate(Preset::Spiral70), &mut rng);
    (radial, spiral)
}

fn csv_text(points: &[(f64, f64)]) -> String {
    let mut s = String::from("speed_rpm,torque_nm\n");
    for (n, t) in points {
        s.push_str(&format!("{n},{t}\n"));
    }
    s
}

fn body(radial: &[(f64, f64)], spiral: &[(f64, f64)]) -> Value {
    let list: Vec<Value> = radial
        .iter()
        .map(|(n, t)| json!({"speed_rpm": n, "torque_nm": t}))
        .collect();
    json!({
        "experiments": [
            {"design": plate(Preset::Radial), "measurements": list},
            {"design": plate(Preset::Spiral70), "measurements_csv": csv_text(spiral)},
        ],
        "parameters": {"pump_coefficient": {}, "wobble_mrad": {}},
        "seed": 7,
    })
}

async fn submit(app: &TestApp, body: &Value) -> String {
    let resp = app.post_json("/v1/calibrations", body).await;
    let status = resp.status();
    let text = resp.text().await.unwrap_or_default();
    assert_eq!(status, 202, "POST /v1/calibrations: {text}");
    let v: Value = serde_json::from_str(&text).expect("job json");
    assert_eq!(v["kind"], "calibration");
    v["id"].as_str().expect("id").to_string()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

async fn a_calibration_recovers_the_rigs_coefficients_and_saves_them_as_a_design(
    db: FreshDatabase,
) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let (radial, spiral) = rig_data(11);
    let request = body(&radial, &spiral);

    // Submission: 202, Location, and an idempotent replay.
    let resp = app
        .client
        .post(app.url("/v1/calibrations"))
        .header("idempotency-key", "rig-a-1")
        .json(&request)
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 202);
    let location = resp.headers()["location"].to_str().unwrap().to_string();
    let job: Value = resp.json().await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    assert_eq!(location, format!("/v1/jobs/{id}"));
    let replay = app
        .client
        .post(app.url("/v1/calibrations"))
        .header("idempotency-key", "rig-a-1")
        .json(&request)
        .send()
        .await
        .unwrap();
    assert_eq!(replay.status(), 202);
    assert_eq!(replay.headers()["idempotent-replayed"], "true");
    assert_eq!(replay.json::<Value>().await.unwrap()["id"], id.as_str());

    // The job's event stream ends in success (the stages' progress messages are checked in
    // the executor's unit tests: this job is done before its first heartbeat).
    let events = follow_events(&app, &id).await;
    let (_, last) = events.last().expect("events");
    assert_eq!(last["state"], "succeeded", "{last}");
    assert_eq!(last["progress"]["fraction"], 1.0);
    assert_eq!(last["links"]["result"], format!("/v1/calibrations/{id}"));

    let view = app.get_json(&format!("/v1/calibrations/{id}")).await;
    // Both coefficients within three standard errors of the truth.
    let parameters = view["parameters"].as_array().unwrap();
    let names: Vec<&str> = parameters
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["pump_coefficient", "wobble_mrad"]);
    for (p, truth) in parameters.iter().zip([TRUE_PUMP, TRUE_WOBBLE_MRAD]) {
        let (value, se) = (f(&p["value"]), f(&p["standard_error"]));
        assert!(se > 0.0 && se < 0.2 * truth, "{p}");
        assert!((value - truth).abs() <= 3.0 * se, "{p}: truth {truth}");
        assert_eq!(p["identifiable"], true);
    }
    assert_eq!(
        parameters[0]["start"], 0.06,
        "the design's value is the start"
    );
    assert_eq!(view["warnings"], json!([]), "{}", view["warnings"]);
    assert_eq!(view["convergence"]["converged"], true);
    let c = &view["correlation"];
    assert_eq!(c[0][0], 1.0);
    assert_eq!(c[1][1], 1.0);
    assert_eq!(c[0][1], c[1][0]);
    assert!(f(&c[0][1]).abs() < 1.0);
    assert!(view["engine_evaluations"].as_u64().unwrap() > 0);
    assert_eq!(view["residuals"]["points"], 30);
    assert_eq!(view["residuals"]["degrees_of_freedom"], 28);

    // Per-point residuals: the measurements as sent, the engine at the fitted coefficients.
    let fitted = |preset: Preset| {
        let mut d = plate(preset);
        d.model.pump_coefficient = f(&parameters[0]["value"]);
        d.dynamics.wobble_mrad = f(&parameters[1]["value"]);
        d
    };
    let experiments = view["experiments"].as_array().unwrap();
    assert_eq!(experiments.len(), 2);
    for ((fit, measured), preset) in experiments
        .iter()
        .zip([&radial, &spiral])
        .zip([Preset::Radial, Preset::Spiral70])
    {
        let points = fit["points"].as_array().unwrap();
        assert_eq!(points.len(), measured.len());
        let model = engine_torques(&fitted(preset), &speeds());
        let mut squares = 0.0;
        for ((p, (n, t)), m) in points.iter().zip(measured.iter()).zip(model) {
            assert_eq!(f(&p["speed_rpm"]), *n);
            assert_eq!(f(&p["measured_nm"]), *t);
            assert!((f(&p["model_nm"]) - m).abs() <= 1e-9 * m, "{p} vs {m}");
            assert_eq!(f(&p["residual_nm"]), f(&p["model_nm"]) - t);
            squares += (f(&p["model_nm"]) - t).powi(2);
        }
        let rms = (squares / measured.len() as f64).sqrt();
        assert!((f(&fit["rms_residual_nm"]) - rms).abs() <= 1e-12 * rms);
        // Noise of 2 % on torques of about 1–4 N·m.
        assert!(rms < 0.1, "rms {rms}");
        assert_eq!(fit["curve"].as_array().unwrap().len(), 100);
    }
    assert_eq!(
        view["links"]["fit_csv"],
        format!("/v1/calibrations/{id}/fit.csv")
    );

    // The fit as CSV: the points of the JSON view, then the fitted curve.
    let resp = app.get(&format!("/v1/calibrations/{id}/fit.csv")).await;
    let name = format!("calibration-{id}.csv");
    assert_attachment(&resp, "text/csv; charset=utf-8", &name);
    let csv = resp.text().await.unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(FIT_CSV_HEADER));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2 * (15 + 100));
    let measured_rows: Vec<&Vec<&str>> = rows.iter().filter(|r| r[1] == "measured").collect();
    assert_eq!(measured_rows.len(), 30);
    for (row, p) in measured_rows.iter().zip(
        experiments
            .iter()
            .flat_map(|e| e["points"].as_array().unwrap()),
    ) {
        assert_eq!(row[2].parse::<f64>().unwrap(), f(&p["speed_rpm"]));
        assert_eq!(row[4].parse::<f64>().unwrap(), f(&p["model_nm"]));
        assert_eq!(row[8], p["film"].as_str().unwrap());
    }

    // The fit as SVG: a document with a circle for every measured point.
    let resp = app.get(&format!("/v1/calibrations/{id}/fit.svg")).await;
    assert_eq!(resp.status(), 200);
    assert_eq!(resp.headers()["content-type"], "image/svg+xml");
    let svg = resp.text().await.unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("well-formed SVG");
    let circles = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle"))
        .count();
    assert!(circles >= 30, "{circles} circles");

    // Save the spiral plate with the fitted coefficients, and sweep it by design_id: the sweep
    // gives the calibration's model torques.
    let resp = app
        .post_json(
            &format!("/v1/calibrations/{id}/design"),
            &json!({"experiment": 1, "name": "rig A spiral70, calibrated"}),
        )
        .await;
    assert_eq!(resp.status(), 201);
    let design_location = resp.headers()["location"].to_str().unwrap().to_string();
    let saved: Value = resp.json().await.unwrap();
    assert_eq!(
        design_location,
        format!("/v1/designs/{}", saved["id"].as_str().unwrap())
    );
    assert_eq!(saved["name"], "rig A spiral70, calibrated");
    assert_eq!(
        saved["design"]["model"]["pump_coefficient"],
        parameters[0]["value"]
    );
    assert_eq!(
        saved["design"]["dynamics"]["wobble_mrad"],
        parameters[1]["value"]
    );
    assert_eq!(saved["design"]["grooves"]["profile"]["initial"], "spiral70");
    let spiral_points = experiments[1]["points"].as_array().unwrap();
    let chosen = [0, 7, 14];
    let sweep_speeds: Vec<f64> = chosen
        .iter()
        .map(|&k| f(&spiral_points[k]["speed_rpm"]))
        .collect();
    let sweep_id = app
        .submit_sweep(&json!({"design_id": saved["id"], "speeds_rpm": sweep_speeds}))
        .await;
    let done = app.wait_terminal(&sweep_id).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    let sweep = app.get_json(&format!("/v1/sweeps/{sweep_id}")).await;
    for (point, &k) in sweep["points"].as_array().unwrap().iter().zip(&chosen) {
        let expected = f(&spiral_points[k]["model_nm"]);
        let got = f(&point["torque_total_nm"]);
        assert!(
            (got - expected).abs() <= 1e-9 * expected,
            "{got} vs {expected}"
        );
    }

    // The CLI on the same data and seed gives the same fit, bit for bit.
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: String| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let radial_design = write(
        "radial.json",
        serde_json::to_string(&plate(Preset::Radial)).unwrap(),
    );
    let spiral_design = write(
        "spiral.json",
        serde_json::to_string(&plate(Preset::Spiral70)).unwrap(),
    );
    let radial_csv = write("radial.csv", csv_text(&radial));
    let spiral_csv = write("spiral.csv", csv_text(&spiral));
    let out = wetclutch(&[
        "calibrate",
        "--experiment",
        &format!("{radial_design}:{radial_csv}"),
        "--experiment",
        &format!("{spiral_design}:{spiral_csv}"),
        "--fit",
        "pump_coefficient,wobble_mrad",
        "--seed",
        "7",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cli: Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    for k in 0..2 {
        assert_eq!(cli["parameters"][k]["value"], parameters[k]["value"]);
        assert_eq!(
            cli["parameters"][k]["standard_error"],
            parameters[k]["standard_error"]
        );
    }
    assert_eq!(cli["engine_evaluations"], view["engine_evaluations"]);
    let out = wetclutch(&[
        "calibrate",
        "--experiment",
        &format!("{radial_design}:{radial_csv}"),
        "--experiment",
        &format!("{spiral_design}:{spiral_csv}"),
        "--fit",
        "pump_coefficient,wobble_mrad",
        "--seed",
        "7",
        "--format",
        "csv",
    ]);
    assert!(out.status.success());
    assert_eq!(String::from_utf8(out.stdout).unwrap(), csv);
}

fn wetclutch(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wetclutch"))
        .args(args)
        .env_remove("WETCLUTCH_FORMAT")
        .env_remove("WETCLUTCH_SEED")
        .env("WETCLUTCH_LOG", "warn")
        .output()
        .expect("run wetclutch")
}

#[test]
fn the_cli_names_bad_fields_and_exits_with_2() {
    let dir = tempfile::tempdir().unwrap();
    let design = dir.path().join("d.json");
    std::fs::write(
        &design,
        serde_json::to_string(&plate(Preset::Radial)).unwrap(),
    )
    .unwrap();
    let csv = dir.path().join("m.csv");
    std::fs::write(&csv, "500,3\n1000,-2\n1500,2\n").unwrap();
    let out = wetclutch(&[
        "calibrate",
        "--experiment",
        &format!("{}:{}", design.display(), csv.display()),
        "--fit",
        "pump,wobble_mrad",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("parameters.pump: unknown parameter"),
        "{stderr}"
    );
    assert!(
        stderr.contains("experiments[0].measurements[1].torque_nm"),
        "{stderr}"
    );
}

/// A small valid body: one radial curve of five points, one parameter.
fn valid() -> Value {
    let measurements: Vec<Value> = [500.0, 1000.0, 1500.0, 2000.0, 2500.0]
        .iter()
        .map(|n| json!({"speed_rpm": n, "torque_nm": 2.0}))
        .collect();
    json!({
        "experiments": [{"design": plate(Preset::Radial), "measurements": measurements}],
        "parameters": {"wobble_mrad": {}},
    })
}

/// POSTs `body` (raw JSON text) and returns the 422's fields and messages.
async fn rejected(app: &TestApp, body: &str) -> Vec<(String, String)> {
    let resp = app
        .client
        .post(app.url("/v1/calibrations"))
        .header("content-type", "application/json")
        .body(body.to_string())
        .send()
        .await
        .unwrap();
    let status = resp.status();
    let problem: Value = resp.json().await.unwrap();
    assert_eq!(status, 422, "{body}: {problem}");
    problem["errors"]
        .as_array()
        .unwrap_or_else(|| panic!("{problem}"))
        .iter()
        .map(|e| {
            (
                e["field"].as_str().unwrap().to_string(),
                e["message"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_bad_input_is_a_422_naming_its_field() {
    let app = spawn_app().await;
    let with = |edit: &dyn Fn(&mut Value)| {
        let mut v = valid();
        edit(&mut v);
        v.to_string()
    };
    let point = |k: usize, field: &'static str, value: Value| {
        move |v: &mut Value| v["experiments"][0]["measurements"][k][field] = value.clone()
    };
    let csv = |text: &'static str| {
        move |v: &mut Value| {
            let e = &mut v["experiments"][0];
            e.as_object_mut().unwrap().remove("measurements");
            e["measurements_csv"] = json!(text);
        }
    };
    let cases: Vec<(String, &str, &str)> = vec![
        (
            with(
                &|v| v["parameters"] = json!({"wobble_mrad": {}, "pump_coefficient": {}, "viscosity_factor": {}, "contact_angle_deg": {}, "friction_coefficient": {}}),
            ),
            "experiments",
            "cannot determine 5 parameters",
        ),
        (
            with(&csv("speed_rpm,torque_nm\n500,2\nNaN,2\n1500,2\n")),
            "experiments[0].measurements[1].speed_rpm",
            "positive and finite",
        ),
        (
            with(&point(0, "speed_rpm", json!(-500.0))),
            "experiments[0].measurements[0].speed_rpm",
            "positive and finite",
        ),
        (
            with(&csv("500,2\n1000,2\n1500,nan\n")),
            "experiments[0].measurements[2].torque_nm",
            "non-negative and finite",
        ),
        (
            with(&point(4, "torque_nm", json!(-1.0))),
            "experiments[0].measurements[4].torque_nm",
            "non-negative and finite",
        ),
        (
            with(&point(3, "speed_rpm", json!(1000.0))),
            "experiments[0].measurements[3].speed_rpm",
            "duplicates experiments[0].measurements[1]",
        ),
        (
            with(&|v| v["parameters"] = json!({"pump": {}})),
            "parameters.pump",
            "unknown parameter",
        ),
        (
            valid().to_string().replace(
                r#""parameters":{"wobble_mrad":{}}"#,
                r#""parameters":{"wobble_mrad":{},"wobble_mrad":{"start":5}}"#,
            ),
            "parameters.wobble_mrad",
            "repeats parameters.wobble_mrad",
        ),
        (
            with(&|v| {
                v["parameters"] = json!({"wobble_mrad": {"lower": 10, "upper": 20, "start": 5}})
            }),
            "parameters.wobble_mrad.start",
            "the start 5 is outside the bounds [10, 20]",
        ),
        (
            with(&|v| v["parameters"] = json!({"wobble_mrad": {"lower": 10}})),
            "parameters.wobble_mrad.start",
            "the first experiment's design value 8 is outside",
        ),
        (
            with(&|v| v["experiments"] = json!([])),
            "experiments",
            "at least one measured curve",
        ),
        (
            with(&|v| v["experiments"][0]["design"]["geometry"] = json!({"outer_radius_mm": 60})),
            "experiments[0].design.geometry.outer_radius_mm",
            "",
        ),
        (
            with(&|v| {
                v["experiments"][0]
                    .as_object_mut()
                    .unwrap()
                    .remove("design");
                v["experiments"][0]["design_id"] = json!("no-such-design");
            }),
            "experiments[0].design_id",
            "no stored design",
        ),
        (
            with(&csv("500,2\n1000,two\n")),
            "experiments[0].measurements_csv",
            "line 2: torque_nm `two` is not a number",
        ),
        (
            with(&|v| {
                v["experiments"][0]
                    .as_object_mut()
                    .unwrap()
                    .remove("measurements");
            }),
            "experiments[0].measurements",
            "is required",
        ),
        (
            with(&|v| v["local_starts"] = json!(0)),
            "local_starts",
            "between 1 and 10",
        ),
        (
            with(&|v| v["global_samples"] = json!(1)),
            "global_samples",
            "must be 0 (no global stage) or at least 2",
        ),
        (
            with(&|v| v["global_samples"] = json!(5000)),
            "global_samples",
            "between 0 and 200",
        ),
        (
            with(&|v| v["experiments"][0]["temperature_c"] = json!(60)),
            "experiments[0].temperature_c",
            "unknown field",
        ),
    ];
    for (body, field, words) in &cases {
        let errors = rejected(&app, body).await;
        assert!(
            errors.iter().any(|(f, m)| f == field && m.contains(words)),
            "expected {field} ({words}) in {errors:?} for {body}"
        );
    }
    // A setting is named once, though both the budget and the fitter bound it.
    let errors = rejected(&app, &with(&|v| v["local_starts"] = json!(0))).await;
    assert_eq!(errors.len(), 1, "{errors:?}");
    // Two design bases in one experiment name both, and the body's other mistakes come with
    // them.
    let errors = rejected(
        &app,
        &with(&|v| {
            v["experiments"][0]["design_id"] = json!("no-such-design");
            v["experiments"][0]["preset"] = json!("spiral70");
            v["parameters"] = json!({"wobble": {}});
        }),
    )
    .await;
    let fields: Vec<&str> = errors.iter().map(|(f, _)| f.as_str()).collect();
    assert_eq!(
        fields,
        [
            "experiments[0].design_id",
            "experiments[0].preset",
            "parameters.wobble"
        ]
    );
    // Nothing was queued.
    let jobs = app.get_json("/v1/jobs?kind=calibration").await;
    assert_eq!(jobs["items"], json!([]));
}

async fn results_of_a_missing_or_other_job_are_404_and_a_bad_save_is_422(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let resp = app.get("/v1/calibrations/no-such-job").await;
    assert_eq!(resp.status(), 404);
    let sweep = app
        .submit_sweep(&json!({"design": plate(Preset::Radial), "speeds_rpm": [1000.0]}))
        .await;
    for path in ["", "/fit.csv", "/fit.svg"] {
        let resp = app.get(&format!("/v1/calibrations/{sweep}{path}")).await;
        assert_eq!(resp.status(), 404, "{path}");
    }
    let id = submit(&app, &valid()).await;
    let done = app.wait_terminal(&id).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    let resp = app
        .post_json(
            &format!("/v1/calibrations/{id}/design"),
            &json!({"experiment": 1}),
        )
        .await;
    // An experiment the calibration does not have is not there: 404.
    assert_eq!(resp.status(), 404);
    let problem: Value = resp.json().await.unwrap();
    assert!(
        problem["detail"].as_str().unwrap().contains("experiment 1"),
        "{problem}"
    );
    // The default: the first experiment, named after the calibration.
    let resp = app
        .post_json(&format!("/v1/calibrations/{id}/design"), &json!({}))
        .await;
    assert_eq!(resp.status(), 201);
    let saved: Value = resp.json().await.unwrap();
    assert_eq!(saved["name"], format!("calibration {id} experiment 0"));
    let view = app.get_json(&format!("/v1/calibrations/{id}")).await;
    assert_eq!(
        saved["design"]["dynamics"]["wobble_mrad"],
        view["parameters"][0]["value"]
    );
}

/// Spreadsheets write `;` or tabs (with decimal commas) in many locales: three experiments,
/// one CSV per separator, are read as the same points as the comma CSV would be. Their
/// torques are given in N·mm (1000× the engine's N·m), which no admitted pump coefficient can
/// fit: the calibration warns to check the units instead of reporting a fit that "converged".
async fn csv_separators_are_read_and_torques_in_n_mm_are_warned_about(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let speeds = [500.0, 1000.0, 1500.0];
    let design = plate(Preset::Spiral70);
    let in_n_mm: Vec<(f64, f64)> = speeds
        .iter()
        .zip(engine_torques(&design, &speeds))
        .map(|(&n, t)| (n, 1000.0 * t))
        .collect();
    let written = |separator: &str, decimal: &str| {
        let mut s = format!("speed{separator}torque\n");
        for (n, t) in &in_n_mm {
            s.push_str(&format!(
                "{n}{separator}{}\n",
                t.to_string().replace('.', decimal)
            ));
        }
        s
    };
    let csvs = [written(",", "."), written(";", ","), written("\t", ",")];
    let experiments: Vec<Value> = csvs
        .iter()
        .map(|csv| json!({"design": design, "measurements_csv": csv}))
        .collect();
    let id = submit(
        &app,
        &json!({
            "experiments": experiments,
            "parameters": {"pump_coefficient": {}},
            "global_samples": 0, "local_starts": 1, "max_iterations": 2, "curve_points": 0,
        }),
    )
    .await;
    let job = app.wait_terminal(&id).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let view = app.get_json(&format!("/v1/calibrations/{id}")).await;
    for (k, fit) in view["experiments"].as_array().unwrap().iter().enumerate() {
        let read: Vec<(f64, f64)> = fit["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| (f(&p["speed_rpm"]), f(&p["measured_nm"])))
            .collect();
        assert_eq!(read, in_n_mm, "experiment {k} ({:?})", csvs[k]);
    }
    let warnings = view["warnings"].as_array().unwrap();
    let poor: Vec<&Value> = warnings
        .iter()
        .filter(|w| w["kind"] == "poor_fit")
        .collect();
    assert_eq!(poor.len(), 3, "{warnings:?}");
    for w in poor {
        let message = w["message"].as_str().unwrap();
        assert!(
            message.contains("check the units of the measurements"),
            "{message}"
        );
    }
    app.stop().await;
}

crate::on_both_backends!(
    csv_separators_are_read_and_torques_in_n_mm_are_warned_about,
    a_calibration_recovers_the_rigs_coefficients_and_saves_them_as_a_design,
    results_of_a_missing_or_other_job_are_404_and_a_bad_save_is_422,
);
