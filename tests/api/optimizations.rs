//! Optimisation jobs over HTTP: a small run end to end with every artefact route checked for
//! consistency, saving a front design and sweeping it, 404/409, a table of bad requests
//! (budget limits included), cancellation of a running optimisation, and `wetclutch optimize`.

use std::process::Command;
use std::time::Duration;

use serde_json::{json, Value};
use wetclutch::report::pareto::pareto_csv_header;
use wetclutch_groove::DEFAULT_OBJECTIVES;

use crate::backends::FreshDatabase;
use crate::helpers::{assert_attachment, spawn_app, spawn_app_on, TestApp};

/// A coarse model so that a small optimisation runs in seconds in the dev profile.
fn coarse_design() -> Value {
    json!({"model": {"radial_nodes": 61, "strips": 12, "revolutions": 12}})
}

const GENERATIONS: u64 = 12;

fn small_optimisation() -> Value {
    json!({
        "design": coarse_design(),
        "strategy": "sequential",
        "mode": "surrogate",
        "samples": 40,
        "population": 16,
        "generations": GENERATIONS,
        "seed": 7
    })
}

async fn submit(app: &TestApp, body: &Value, key: Option<&str>) -> reqwest::Response {
    let mut req = app.client.post(app.url("/v1/optimizations")).json(body);
    if let Some(k) = key {
        req = req.header("Idempotency-Key", k);
    }
    req.send().await.expect("POST /v1/optimizations")
}

/// Submits `body`, which must be queued (202), and returns the job's id.
async fn queued(app: &TestApp, body: &Value) -> String {
    let resp = submit(app, body, None).await;
    assert_eq!(resp.status(), 202, "{body}");
    resp.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string()
}

async fn get_text(app: &TestApp, path: &str, content_type: &str) -> String {
    let resp = app.get(path).await;
    assert_eq!(resp.status(), 200, "GET {path}");
    let ct = resp
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    assert!(ct.starts_with(content_type), "GET {path}: {ct}");
    resp.text().await.expect("body")
}

async fn problem(resp: reqwest::Response, status: u16) -> Value {
    assert_eq!(resp.status(), status);
    let ct = resp
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    assert!(ct.starts_with("application/problem+json"), "{ct}");
    resp.json().await.expect("problem json")
}

/// Every leaf of `sent` is in `served` at the same path with the same value.
fn assert_leaves_equal(sent: &Value, served: &Value, path: &str) {
    match sent {
        Value::Object(fields) => {
            for (key, value) in fields {
                assert_leaves_equal(value, &served[key], &format!("{path}.{key}"));
            }
        }
        leaf => assert_eq!(leaf, served, "{path}"),
    }
}

/// The SVG is well-formed XML with an `svg` root.
fn assert_svg(text: &str) {
    let doc = roxmltree::Document::parse(text).expect("SVG parses as XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
}

/// A CSV cell as a number (`None` for an empty cell; `inf` parses as infinity).
fn num(cell: &str) -> Option<f64> {
    (!cell.is_empty()).then(|| cell.parse().expect("number"))
}

/// A JSON number, `None` for null.
fn jnum(v: &Value) -> Option<f64> {
    v.as_f64()
}

async fn a_small_optimisation_completes_and_every_artefact_agrees(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let body = small_optimisation();
    let resp = submit(&app, &body, Some("opt-e2e")).await;
    assert_eq!(resp.status(), 202);
    let location = resp.headers()["location"].to_str().unwrap().to_string();
    let job: Value = resp.json().await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    assert_eq!(location, format!("/v1/jobs/{id}"));
    assert_eq!(job["kind"], "optimization");

    // Before it has succeeded: 409 naming the state.
    let p = problem(app.get(&format!("/v1/optimizations/{id}")).await, 409).await;
    let detail = p["detail"].as_str().unwrap();
    assert!(
        detail.contains("queued") || detail.contains("running"),
        "{detail}"
    );

    let done = app
        .wait_job(&id, Duration::from_secs(240), crate::helpers::is_terminal)
        .await;
    assert_eq!(done["state"], "succeeded", "{done}");
    assert_eq!(done["progress"]["fraction"], 1.0);
    assert_eq!(done["links"]["result"], format!("/v1/optimizations/{id}"));

    // The same key and body replay the job.
    let again = submit(&app, &body, Some("opt-e2e")).await;
    assert_eq!(again.status(), 202);
    assert_eq!(again.headers()["idempotent-replayed"], "true");
    assert_eq!(again.json::<Value>().await.unwrap()["id"], id.as_str());

    // Summary.
    let s = app.get_json(&format!("/v1/optimizations/{id}")).await;
    assert_eq!(s["state"], "succeeded");
    assert_eq!(s["strategy"], "sequential");
    assert_eq!(s["mode"], "surrogate");
    assert_eq!(s["seed"], 7);
    let stages = s["stages"].as_array().unwrap();
    assert_eq!(stages.len(), 2);
    assert_eq!(stages[0]["name"], "structure");
    assert_eq!(stages[1]["name"], "profile");
    // It serves back the request it ran: the settings as sent, the others filled in, and the
    // base design complete with the sent fields laid over the reference design.
    let ran = &s["request"];
    for key in [
        "strategy",
        "mode",
        "samples",
        "population",
        "generations",
        "seed",
    ] {
        assert_eq!(ran["settings"][key], body[key], "settings.{key}");
    }
    assert!(ran["settings"]["islands"]["islands"].is_u64(), "{ran}");
    assert!(ran["settings"]["bounds"].is_object(), "{ran}");
    assert_leaves_equal(&body["design"], &ran["design"], "design");
    for section in ["geometry", "oil", "operation", "dynamics", "model"] {
        assert!(
            ran["design"][section].is_object(),
            "design.{section}: {ran}"
        );
    }
    // The default rubbing limit is the base design's own sustained rubbing speed.
    assert_eq!(s["rubbing_limits"]["sustained_source"], "base_design");
    assert_eq!(
        s["rubbing_limits"]["sustained_rubbing_min_rpm"],
        s["base"]["sustained_rubbing_rpm"]
    );
    assert!(s["rubbing_limits"]["critical_rubbing_min_rpm"].is_null());
    assert_eq!(
        s["objectives"],
        json!(["peak_low_speed_torque", "torque_high"])
    );
    // A stage's served front may be empty when no verified candidate meets the rubbing limit
    // (its answer is then the least-violating one); the final stage's answer here is feasible.
    assert!(stages[1]["front_size"].as_u64().unwrap() >= 1);
    for st in stages {
        assert_eq!(st["samples"], 40);
        assert_eq!(st["verification"]["on_front"], st["front_size"]);
        assert_eq!(st["knee_index"].is_null(), st["front_size"] == 0);
        // One surrogate per objective, one for the constrained sustained rubbing speed and one
        // for the transient-contact guard's width.
        let fits = st["surrogate"].as_array().unwrap();
        assert_eq!(fits.len(), 4);
        assert_eq!(fits[2]["output"], "sustained_rubbing_rpm");
        assert_eq!(fits[3]["output"], "transient_contact_width_log1p");
        assert_eq!(fits[2]["role"], "constraint");
        assert_eq!(fits[3]["role"], "constraint");
        for f in fits {
            assert!(f["cv_r2"].as_f64().unwrap().is_finite());
            assert!(f["cv_rmse"].as_f64().unwrap() >= 0.0);
        }
    }
    let knee = &s["knee"];
    assert_eq!(knee["stage"], "profile");
    assert!(knee["metrics"]["feasible"].as_bool().unwrap());
    let knee_index = knee["index"].as_u64().unwrap() as usize;
    assert!(knee_index < stages[1]["front_size"].as_u64().unwrap() as usize);
    assert!(s["true_evaluations"].as_u64().unwrap() >= 80);
    assert_eq!(
        s["links"]["save_knee"],
        format!("/v1/optimizations/{id}/pareto/{knee_index}/design")
    );

    // Pareto JSON: the knee of the summary is in the final front.
    let pareto = app
        .get_json(&format!("/v1/optimizations/{id}/pareto"))
        .await;
    let pstages = pareto["stages"].as_array().unwrap();
    assert_eq!(pstages.len(), 2);
    let final_front = pstages[1]["pareto"].as_array().unwrap();
    assert_eq!(final_front.len() as u64, stages[1]["front_size"]);
    assert_eq!(pstages[1]["knee"], knee_index as u64);
    let knee_entry = &final_front[knee_index];
    let names = wetclutch_groove::VARIABLE_NAMES;
    // One shape for the variables everywhere: an object keyed by name, an integer count.
    assert_eq!(knee_entry["variables"], knee["variables"]);
    assert!(knee["variables"]["groove_count"].is_u64(), "{knee}");
    assert_eq!(
        knee_entry["metrics"]["peak_low_speed_torque_nm"],
        knee["metrics"]["peak_low_speed_torque_nm"]
    );
    // Every verified design of every stage carries the whole design it stands for: the base
    // design as the run served it back, with the variables' groove (count, mm, ratio, degrees)
    // and the objectives' low-speed scan.
    for st in pstages {
        let verified = st["pareto"].as_array().unwrap().iter();
        for d in verified.chain(st["rejected"].as_array().unwrap()) {
            let (v, design) = (&d["variables"], &d["design"]);
            let g = &design["grooves"];
            assert_eq!(g["count"], v["groove_count"], "{d}");
            assert_eq!(g["depth_mm"], v["groove_depth_mm"], "{d}");
            assert_eq!(g["width_mm"], v["groove_width_mm"], "{d}");
            assert_eq!(g["dam_ratio"], v["dam_ratio"], "{d}");
            let offsets: Vec<&Value> = (1..=4).map(|k| &v[format!("offset{k}_deg")]).collect();
            assert_eq!(g["profile"]["offsets_deg"], json!(offsets), "{d}");
            assert_eq!(
                g["profile"]["initial"], ran["design"]["grooves"]["profile"]["initial"],
                "{d}"
            );
            for section in ["geometry", "oil", "operation", "dynamics"] {
                assert_eq!(design[section], ran["design"][section], "{section}: {d}");
            }
            assert_eq!(
                design["model"]["low_speed_max_rpm"],
                ran["settings"]["objectives"]["low_speed_max_rpm"]
            );
        }
    }

    // Pareto CSV agrees with the JSON row by row.
    let resp = app.get(&format!("/v1/optimizations/{id}/pareto.csv")).await;
    let name = format!("pareto-{id}.csv");
    assert_attachment(&resp, "text/csv; charset=utf-8", &name);
    let csv = resp.text().await.unwrap();
    let mut lines = csv.lines();
    let header = pareto_csv_header(&DEFAULT_OBJECTIVES);
    assert_eq!(lines.next(), Some(header.as_str()));
    let cols: Vec<&str> = header.split(',').collect();
    let col = |name: &str| cols.iter().position(|c| *c == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // Per stage: the served front, then the other verified candidates.
    let json_rows: Vec<(&str, usize, &Value)> = pstages
        .iter()
        .flat_map(|st| {
            let name = st["stage"].as_str().unwrap();
            let listed = |key: &str| st[key].as_array().unwrap().iter().enumerate();
            listed("pareto")
                .chain(listed("rejected"))
                .map(move |(i, p)| (name, i, p))
        })
        .collect();
    assert_eq!(rows.len(), json_rows.len());
    for (row, (stage, i, p)) in rows.iter().zip(&json_rows) {
        assert_eq!(row.len(), cols.len());
        assert_eq!(row[0], *stage);
        assert_eq!(row[1], i.to_string());
        let status = p["rejected"].as_str().unwrap_or("front");
        assert_eq!(row[2], status);
        assert_eq!(p["variables"].as_object().unwrap().len(), 8);
        for (k, name) in names.iter().enumerate() {
            assert_eq!(
                num(row[3 + k]),
                jnum(&p["variables"][name]),
                "{stage} {i} {name}"
            );
        }
        assert!(p["variables"]["groove_count"].is_u64(), "{p}");
        let m = &p["metrics"];
        // Constraints are named by the request field of their limit, in its unit: the
        // groove angle in degrees, as the CSV's groove_angle_deg and the default 80° limit.
        let angle = m["constraints"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == "groove_angle_max_deg")
            .expect("the groove angle constraint");
        assert_eq!(num(row[col("groove_angle_deg")]), jnum(&angle["value"]));
        assert!(
            (angle["limit"].as_f64().unwrap() - 80.0).abs() < 1e-9,
            "{angle}"
        );
        assert_eq!(
            num(row[col("peak_low_speed_torque_nm")]),
            jnum(&m["peak_low_speed_torque_nm"])
        );
        assert_eq!(num(row[col("torque_high_nm")]), jnum(&m["torque_high_nm"]));
        assert_eq!(
            num(row[col("surrogate_peak_low_speed_torque_nm")]),
            jnum(&p["surrogate_objectives"][0])
        );
        assert_eq!(
            num(row[col("relative_error_torque_high")]),
            jnum(&p["relative_error"][1])
        );
        // The served front has its reporting sweep; the other candidates do not.
        assert_eq!(
            row[col("reporting_sweep")],
            if status == "front" { "1" } else { "0" }
        );
        assert_eq!(m["sweep"].is_null(), status != "front");
        assert_eq!(
            num(row[col("critical_rubbing_rpm")]),
            jnum(&m["sweep"]["critical_rubbing_rpm"])
        );
        assert_eq!(
            num(row[col("sustained_rubbing_rpm")]),
            jnum(&m["sustained_rubbing_rpm"])
        );
        assert_eq!(
            num(row[col("mean_power_loss_w")]),
            jnum(&m["sweep"]["mean_power_loss_w"])
        );
        assert_eq!(row[col("rank")], p["rank"].to_string());
        // An infinite crowding distance is null in JSON and `inf` in CSV.
        match jnum(&p["crowding"]) {
            Some(c) => {
                assert!(c < 1e14, "a finite stand-in for infinity leaked: {c}");
                assert_eq!(num(row[col("crowding")]), Some(c));
            }
            None => assert_eq!(row[col("crowding")], "inf"),
        }
        if status == "front" {
            assert_eq!(row[col("feasible")], "1");
            assert_eq!(num(row[col("constraint_violation")]), Some(0.0));
        }
        if status == "infeasible" {
            assert_eq!(row[col("feasible")], "0");
            assert!(num(row[col("constraint_violation")]).unwrap() > 0.0);
        }
    }

    // The search's first front has its two ends, infinitely crowded, among the verified
    // candidates of every stage, unless the search found nothing feasible on the surrogates:
    // its least-violating rank then has no crowding (0). Samples verified beside it have 0.
    for st in pstages {
        let searched: Vec<&Value> = ["pareto", "rejected"]
            .iter()
            .flat_map(|key| st[key].as_array().unwrap())
            .filter(|p| p["origin"] == "search")
            .collect();
        let ends = searched.iter().filter(|p| p["crowding"].is_null()).count();
        let all_uncrowded = searched.iter().all(|p| p["crowding"] == 0.0);
        assert!(
            ends >= 1 || all_uncrowded,
            "no end of the front in stage {}: {searched:?}",
            st["stage"]
        );
        for p in ["pareto", "rejected"]
            .iter()
            .flat_map(|key| st[key].as_array().unwrap())
            .filter(|p| p["origin"] == "sample")
        {
            assert_eq!(
                (p["rank"].as_u64(), p["crowding"].as_f64()),
                (Some(0), Some(0.0))
            );
        }
    }
    assert!(s["constraints"]
        .as_array()
        .unwrap()
        .contains(&json!("groove_angle_max_deg")));

    // Samples, sensitivity, history.
    let samples = app
        .get_json(&format!("/v1/optimizations/{id}/samples"))
        .await;
    for st in samples["stages"].as_array().unwrap() {
        assert_eq!(st["samples"].as_array().unwrap().len(), 40);
        for sample in st["samples"].as_array().unwrap() {
            assert!(sample["variables"]["groove_count"].is_u64(), "{sample}");
        }
        assert!(st["screened_out"].as_u64().is_some());
    }
    let sens = app
        .get_json(&format!("/v1/optimizations/{id}/sensitivity"))
        .await;
    for st in sens["stages"].as_array().unwrap() {
        let src = st["sensitivity"]["src"].as_array().unwrap();
        assert_eq!(src.len(), 4, "one row per objective and constrained figure");
        assert_eq!(
            src[0].as_array().unwrap().len(),
            4,
            "one per stage variable"
        );
        assert_eq!(st["sensitivity"]["spearman"].as_array().unwrap().len(), 4);
    }
    let history = app
        .get_json(&format!("/v1/optimizations/{id}/history"))
        .await;
    for st in history["stages"].as_array().unwrap() {
        let h = st["history"].as_array().unwrap();
        assert!(
            !h.is_empty() && h.len() as u64 <= GENERATIONS,
            "{}",
            h.len()
        );
        for g in h {
            assert!(g["feasible"].as_u64().unwrap() <= 16);
            assert!(g["hypervolume"].as_f64().unwrap() >= 0.0);
        }
    }

    // Comparison: optimum, the base as given, radial, spiral70 first; the optimum is the knee.
    let cmp = app
        .get_json(&format!("/v1/optimizations/{id}/comparison"))
        .await;
    let entries = cmp["comparison"].as_array().unwrap();
    let labels: Vec<&str> = entries
        .iter()
        .map(|e| e["label"].as_str().unwrap())
        .collect();
    assert_eq!(&labels[..4], ["optimum", "base", "radial", "spiral70"]);
    assert!(labels[4..].iter().all(|l| l.starts_with("random-")));
    // The outcome follows from the front designs' dominance of the base design.
    let pareto = app
        .get_json(&format!("/v1/optimizations/{id}/pareto"))
        .await;
    let last = pareto["stages"].as_array().unwrap().last().unwrap();
    let dominating = last["pareto"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["dominates_base"].as_bool().expect("a boolean"))
        .count();
    let expected = if dominating > 0 {
        "improved"
    } else {
        "base_is_best"
    };
    assert_eq!(s["outcome"], expected, "{dominating} dominate the base");
    assert_eq!(
        s["base_candidate"]["seeded"], true,
        "{}",
        s["base_candidate"]
    );
    assert!(s["hint"].is_null());
    assert_eq!(entries[0]["variables"], knee_entry["variables"]);
    assert_eq!(
        entries[0]["optimum_change_pct"]["peak_low_speed_torque"],
        0.0
    );
    for e in entries {
        assert!(!e["curve"].as_array().unwrap().is_empty());
    }
    assert_eq!(s["comparison"].as_array().unwrap().len(), entries.len());

    // SVGs.
    for path in ["pareto.svg", "comparison.svg"] {
        let svg = get_text(
            &app,
            &format!("/v1/optimizations/{id}/{path}"),
            "image/svg+xml",
        )
        .await;
        assert_svg(&svg);
    }
    let svg = get_text(
        &app,
        &format!("/v1/optimizations/{id}/pareto.svg"),
        "image/svg+xml",
    )
    .await;
    for label in ["radial", "spiral70", "knee"] {
        assert!(svg.contains(label), "pareto.svg lacks {label}");
    }

    // Save the knee as a design and sweep it: its T_s is the stored one.
    let resp = app
        .client
        .post(app.url(&format!(
            "/v1/optimizations/{id}/pareto/{knee_index}/design"
        )))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 201);
    let loc = resp.headers()["location"].to_str().unwrap().to_string();
    let design: Value = resp.json().await.unwrap();
    let design_id = design["id"].as_str().unwrap();
    assert_eq!(loc, format!("/v1/designs/{design_id}"));
    // The stored design is the one `/pareto` serves for the knee, field for field.
    assert_eq!(design["design"], knee_entry["design"]);
    let grooves = &design["design"]["grooves"];
    assert_eq!(grooves["count"], knee["variables"]["groove_count"]);
    assert_eq!(grooves["depth_mm"], knee["variables"]["groove_depth_mm"]);
    assert_eq!(
        grooves["profile"]["offsets_deg"][3],
        knee["variables"]["offset4_deg"]
    );
    // Saving the same front design again answers with the design stored the first time.
    let designs_before = app.get_json("/v1/designs?limit=100").await["items"]
        .as_array()
        .unwrap()
        .len();
    let again = app
        .client
        .post(app.url(&format!(
            "/v1/optimizations/{id}/pareto/{knee_index}/design"
        )))
        .send()
        .await
        .unwrap();
    assert_eq!(again.status(), 200);
    assert_eq!(again.headers()["location"].to_str().unwrap(), loc);
    let again: Value = again.json().await.unwrap();
    assert_eq!(again["id"], design["id"]);
    let designs_after = app.get_json("/v1/designs?limit=100").await["items"]
        .as_array()
        .unwrap()
        .len();
    assert_eq!(designs_after, designs_before);
    let sweep = app
        .submit_sweep(&json!({"design_id": design_id, "speeds_rpm": [500.0, 1000.0]}))
        .await;
    let v = app.wait_terminal(&sweep).await;
    assert_eq!(v["state"], "succeeded", "{v}");
    let swept = app.get_json(&format!("/v1/sweeps/{sweep}")).await;
    let t_s = swept["summary"]["peak_low_speed_torque_nm"]
        .as_f64()
        .unwrap();
    let stored = knee["metrics"]["peak_low_speed_torque_nm"]
        .as_f64()
        .unwrap();
    assert!(
        (t_s - stored).abs() <= 1e-9 * stored.abs(),
        "swept T_s {t_s} vs stored {stored}"
    );

    // 404s: k out of range, not a number, unknown ids, a sweep's id.
    for k in ["999", "-1", "knee"] {
        let resp = app
            .client
            .post(app.url(&format!("/v1/optimizations/{id}/pareto/{k}/design")))
            .send()
            .await
            .unwrap();
        problem(resp, 404).await;
    }
    for path in [
        "/v1/optimizations/no-such-id".to_string(),
        "/v1/optimizations/no-such-id/pareto.csv".to_string(),
        format!("/v1/optimizations/{sweep}"),
    ] {
        problem(app.get(&path).await, 404).await;
    }
    app.stop().await;
}

struct Bad {
    name: &'static str,
    body: Value,
    status: u16,
    field: &'static str,
}

fn bad(name: &'static str, body: Value, field: &'static str) -> Bad {
    Bad {
        name,
        body,
        status: 422,
        field,
    }
}

/// The budget the document states as data (`x-budget`, which the workbench's budget line
/// reads) is the one the validator applies: at it a request is queued, one generation over it
/// is refused naming the field.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_documented_budget_is_the_one_applied() {
    let app = spawn_app().await;
    let doc = app.get_json("/openapi.json").await;
    let budget = &doc["components"]["schemas"]["OptimizationRequestBody"]["x-budget"];
    for (mode, population, field) in [
        ("surrogate", 500, "generations"),
        ("direct", 100, "population"),
    ] {
        let limit = budget[mode]
            .as_u64()
            .unwrap_or_else(|| panic!("x-budget.{mode}: {budget}"));
        let generations = limit / population;
        assert_eq!(
            generations * population,
            limit,
            "{mode}: a budget {population} divides"
        );
        let over = json!({"mode": mode, "population": population, "generations": generations + 1});
        let p = problem(submit(&app, &over, None).await, 422).await;
        let named = p["errors"]
            .as_array()
            .is_some_and(|e| e.iter().any(|e| e["field"] == field));
        assert!(named, "{mode}: {field} not named in {p}");
        let at = json!({"mode": mode, "population": population, "generations": generations});
        let resp = submit(&app, &at, None).await;
        assert_eq!(resp.status(), 202, "{mode} at its budget");
        let id = resp.json::<Value>().await.unwrap()["id"]
            .as_str()
            .unwrap()
            .to_string();
        let cancel = app
            .client
            .post(app.url(&format!("/v1/jobs/{id}/cancel")))
            .send()
            .await
            .unwrap();
        assert!(cancel.status().is_success(), "{}", cancel.status());
        let job = app.wait_terminal(&id).await;
        assert_eq!(job["state"], "cancelled", "{job}");
    }
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_optimisation_requests_name_the_field() {
    let app = spawn_app().await;
    let cases = vec![
        bad("unknown field", json!({"sample": 40}), "sample"),
        bad("zero samples", json!({"samples": 0}), "samples"),
        bad("too few samples", json!({"samples": 5}), "samples"),
        bad("too many samples", json!({"samples": 5000}), "samples"),
        bad(
            "negative population",
            json!({"population": -1}),
            "population",
        ),
        bad(
            "population over the limit",
            json!({"population": 501}),
            "population",
        ),
        bad("zero generations", json!({"generations": 0}), "generations"),
        bad(
            "generations over the limit",
            json!({"generations": 1001}),
            "generations",
        ),
        bad(
            "surrogate budget",
            json!({"population": 500, "generations": 500}),
            "generations",
        ),
        bad(
            "direct budget",
            json!({"mode": "direct", "population": 100, "generations": 300}),
            "population",
        ),
        bad("unknown strategy", json!({"strategy": "both"}), "strategy"),
        bad(
            "a statistic without tolerances",
            json!({"objectives": {"statistics": {"torque_high": "p95"}}}),
            "objectives.statistics.torque_high",
        ),
        bad(
            "a statistic of an objective the run has not",
            json!({"tolerances": {"oil.temperature_c": {"distribution": "normal", "sd": 2}},
                   "objectives": {"statistics": {"mean_power_loss": "mean"}}}),
            "objectives.statistics.mean_power_loss",
        ),
        bad(
            "a chance constraint without tolerances",
            json!({"constraints": {"rubbing_probability_max": 0.1}}),
            "constraints.rubbing_probability_max",
        ),
        bad(
            "a probability of one",
            json!({"tolerances": {"oil.temperature_c": {"distribution": "normal", "sd": 2}},
                   "constraints": {"rubbing_probability_max": 1.0}}),
            "constraints.rubbing_probability_max",
        ),
        bad(
            "a probability of zero",
            json!({"tolerances": {"oil.temperature_c": {"distribution": "normal", "sd": 2}},
                   "constraints": {"rubbing_probability_max": 0}}),
            "constraints.rubbing_probability_max",
        ),
        bad(
            "tolerance samples that are no power of two",
            json!({"tolerances": {"oil.temperature_c": {"distribution": "normal", "sd": 2}},
                   "tolerances_samples": 24}),
            "tolerances_samples",
        ),
        bad(
            "too many tolerance samples",
            json!({"tolerances": {"oil.temperature_c": {"distribution": "normal", "sd": 2}},
                   "tolerances_samples": 512}),
            "tolerances_samples",
        ),
        bad(
            "tolerance samples without tolerances",
            json!({"tolerances_samples": 32}),
            "tolerances_samples",
        ),
        bad(
            "a robust budget over the limit",
            json!({"tolerances": {"oil.temperature_c": {"distribution": "normal", "sd": 2}},
                   "tolerances_samples": 256, "samples": 1000}),
            "tolerances_samples",
        ),
        bad(
            "an unknown tolerance input",
            json!({"tolerances": {"oil.colour": {"distribution": "normal", "sd": 2}}}),
            "tolerances.oil.colour",
        ),
        bad(
            "a tolerance outside its input's range",
            json!({"tolerances": {"oil.temperature_c": {"distribution": "uniform", "low": -500, "high": 40}}}),
            "tolerances.oil.temperature_c.low",
        ),
        bad("unknown mode", json!({"mode": "fast"}), "mode"),
        bad("seed of the wrong type", json!({"seed": "one"}), "seed"),
        bad(
            "reversed bounds",
            json!({"bounds": {"groove_depth_mm": [0.8, 0.2]}}),
            "bounds.groove_depth_mm",
        ),
        bad(
            "negative dam ratio",
            json!({"bounds": {"dam_ratio": [-0.5, 0.5]}}),
            "bounds.dam_ratio",
        ),
        bad(
            "unknown bound",
            json!({"bounds": {"offsets_deg": [0, 1]}}),
            "bounds.offsets_deg",
        ),
        bad(
            "contact area above one",
            json!({"constraints": {"contact_area_min": 1.5}}),
            "constraints.contact_area_min",
        ),
        bad(
            "zero groove angle",
            json!({"constraints": {"groove_angle_max_deg": 0}}),
            "constraints.groove_angle_max_deg",
        ),
        bad(
            "zero max speed",
            json!({"objectives": {"max_rpm": 0}}),
            "objectives.max_rpm",
        ),
        bad(
            "negative low-speed limit",
            json!({"objectives": {"low_speed_max_rpm": -5}}),
            "objectives.low_speed_max_rpm",
        ),
        bad(
            "one objective",
            json!({"objectives": {"names": ["torque_high"]}}),
            "objectives.names",
        ),
        bad(
            "four objectives",
            json!({"objectives": {"names": ["peak_low_speed_torque", "torque_high", "mean_power_loss", "critical_rubbing_speed"]}}),
            "objectives.names",
        ),
        bad(
            "an objective twice",
            json!({"objectives": {"names": ["torque_high", "torque_high"]}}),
            "objectives.names",
        ),
        bad(
            "unknown objective",
            json!({"objectives": {"names": ["torque_high", "noise"]}}),
            "objectives.names[1]",
        ),
        bad(
            "sustained limit above max_rpm",
            json!({"constraints": {"sustained_rubbing_min_rpm": 6000}}),
            "constraints.sustained_rubbing_min_rpm",
        ),
        bad(
            "first-contact limit above max_rpm",
            json!({"objectives": {"max_rpm": 3000}, "constraints": {"critical_rubbing_min_rpm": 3500}}),
            "constraints.critical_rubbing_min_rpm",
        ),
        bad(
            "negative sustained limit",
            json!({"constraints": {"sustained_rubbing_min_rpm": -10}}),
            "constraints.sustained_rubbing_min_rpm",
        ),
        bad(
            "sustained limit an unknown word",
            json!({"constraints": {"sustained_rubbing_min_rpm": "radial"}}),
            "constraints.sustained_rubbing_min_rpm",
        ),
        bad(
            "negative transient-contact guard",
            json!({"constraints": {"transient_contact_max_rpm": -1}}),
            "constraints.transient_contact_max_rpm",
        ),
        bad(
            "transient-contact guard an unknown word",
            json!({"constraints": {"transient_contact_max_rpm": "radial"}}),
            "constraints.transient_contact_max_rpm",
        ),
        bad(
            "samples in direct mode",
            json!({"mode": "direct", "samples": 40}),
            "samples",
        ),
        bad(
            "zero islands",
            json!({"islands": {"islands": 0}}),
            "islands.islands",
        ),
        bad(
            "migration rate above one",
            json!({"islands": {"migration_rate": 2.0}}),
            "islands.migration_rate",
        ),
        bad(
            "non-physical base design",
            json!({"design": {"geometry": {"clearance_mm": -0.2}}}),
            "design.geometry.clearance_mm",
        ),
        bad(
            "grid budget of each evaluation",
            json!({"design": {"model": {"radial_nodes": 4001, "strips": 720}}}),
            "design.model",
        ),
        bad(
            "unknown design id",
            json!({"design_id": "nope"}),
            "design_id",
        ),
        bad(
            "stored design and preset",
            json!({"design_id": "x", "preset": "radial"}),
            "design_id",
        ),
        Bad {
            name: "infinite bound",
            body: Value::Null,
            status: 400,
            field: "",
        },
    ];
    assert!(cases.len() >= 8);
    for c in &cases {
        let resp = if c.status == 400 {
            app.client
                .post(app.url("/v1/optimizations"))
                .header("content-type", "application/json")
                .body(r#"{"bounds": {"groove_width_mm": [1.5, 1e999]}}"#)
                .send()
                .await
                .unwrap()
        } else {
            submit(&app, &c.body, None).await
        };
        assert_eq!(resp.status(), c.status, "{}", c.name);
        let p: Value = resp.json().await.unwrap();
        if !c.field.is_empty() {
            let fields: Vec<&str> = p["errors"]
                .as_array()
                .unwrap_or_else(|| panic!("{}: no errors list in {p}", c.name))
                .iter()
                .map(|e| e["field"].as_str().unwrap())
                .collect();
            assert!(
                fields.contains(&c.field),
                "{}: expected {} in {fields:?} ({p})",
                c.name,
                c.field
            );
        }
    }
    // Budget errors name the limit.
    let p: Value = submit(
        &app,
        &json!({"mode": "direct", "population": 100, "generations": 300}),
        None,
    )
    .await
    .json()
    .await
    .unwrap();
    assert!(
        p["errors"][0]["message"]
            .as_str()
            .unwrap()
            .contains("20000"),
        "{p}"
    );
    assert_eq!(app.get("/healthz").await.status(), 200);
    let jobs = app.get_json("/v1/jobs?kind=optimization").await;
    assert!(
        jobs["items"].as_array().unwrap().is_empty(),
        "nothing was queued"
    );
    app.stop().await;
}

/// A direct run whose every design is rejected by the model fails the job with what to
/// change, not with the engine's complaint about one design: 35–36 grooves 3.9–4.0 mm wide
/// with offsets of up to ±45° overlap for almost every profile (γ ≥ 1; docs/model.md §7 stage
/// 1), and a population of 4 for one generation finds none that fits. The base is the smooth
/// plate, which is not a point of the search space (a grooved base's own variables would be a
/// valid first member), and direct mode has no samples to fall back on.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_without_a_valid_design_fails_saying_what_to_change() {
    let app = spawn_app().await;
    let body = json!({
        "preset": "smooth",
        "design": {"model": {"radial_nodes": 61, "strips": 12, "revolutions": 12}},
        "mode": "direct", "strategy": "joint",
        "population": 4, "generations": 1, "seed": 1,
        "bounds": {"groove_count": [35, 36], "groove_width_mm": [3.9, 4.0]},
    });
    let resp = submit(&app, &body, None).await;
    assert_eq!(resp.status(), 202);
    let job: Value = resp.json().await.unwrap();
    let id = job["id"].as_str().unwrap().to_string();
    let job = app.wait_terminal(&id).await;
    assert_eq!(job["state"], "failed", "{job}");
    let message = job["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("rejects every design the joint stage verified")
            && message.contains("more samples"),
        "{message}"
    );
    problem(app.get(&format!("/v1/optimizations/{id}")).await, 409).await;
    app.stop().await;
}

async fn a_running_optimisation_can_be_cancelled(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    // The default resolution and budget: minutes of work.
    let id = queued(&app, &json!({"preset": "radial", "seed": 3})).await;
    let v = app
        .wait_job(&id, Duration::from_secs(60), |v| {
            v["state"] == "running" && v["progress"]["fraction"].as_f64().unwrap_or(0.0) > 0.0
        })
        .await;
    let message = v["progress"]["message"].as_str().unwrap();
    assert!(message.contains("structure"), "{message}");
    // The progress as data: the stage the message names and, once the stage counts something,
    // its step of how many.
    let v = app
        .wait_job(&id, Duration::from_secs(60), |v| {
            v["progress"]["step"].is_u64() || v["state"] != "running"
        })
        .await;
    let p = &v["progress"];
    assert_eq!(p["stage"], "structure", "{p}");
    // Designs on the true model, evaluation parts where the app fans its batches out, or the
    // surrogate's NSGA-II generations: with a fast engine the first batch may be done before
    // the first poll that sees a step.
    assert!(
        ["design", "part", "generation"].contains(&p["unit"].as_str().unwrap_or("")),
        "{p}"
    );
    let (step, of) = (p["step"].as_u64().unwrap(), p["of"].as_u64().unwrap());
    assert!(1 <= step && step <= of, "{p}");
    let message = p["message"].as_str().unwrap();
    assert!(message.contains(&format!("{step} of {of}")), "{message}");
    let resp = app
        .client
        .post(app.url(&format!("/v1/jobs/{id}/cancel")))
        .send()
        .await
        .unwrap();
    assert_eq!(
        resp.status(),
        202,
        "cancellation of a running job is requested"
    );
    let v = app
        .wait_job(&id, Duration::from_secs(60), crate::helpers::is_terminal)
        .await;
    assert_eq!(v["state"], "cancelled", "{v}");
    let p = problem(app.get(&format!("/v1/optimizations/{id}")).await, 409).await;
    assert!(p["detail"].as_str().unwrap().contains("cancelled"));
    app.stop().await;
}

fn wetclutch(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wetclutch"))
        .args(args)
        .env("WETCLUTCH_LOG", "warn")
        .env_remove("WETCLUTCH_FORMAT")
        .env_remove("WETCLUTCH_PRESET")
        .env_remove("WETCLUTCH_DESIGN")
        .output()
        .expect("run wetclutch")
}

#[test]
fn cli_optimize_prints_the_result_with_a_knee() {
    let dir = tempfile::tempdir().unwrap();
    let design = dir.path().join("coarse.json");
    std::fs::write(&design, coarse_design().to_string()).unwrap();
    let design = design.display().to_string();
    let tiny = [
        "optimize",
        "--design",
        &design,
        "--strategy",
        "joint",
        "--samples",
        "30",
        "--population",
        "12",
        "--generations",
        "5",
        "--seed",
        "1",
    ];
    let out = wetclutch(&[&tiny[..], &["--format", "json"]].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    assert_eq!(r["strategy"], "joint");
    assert_eq!(r["seed"], 1);
    assert!(r["knee"]["metrics"]["feasible"].as_bool().unwrap());
    assert_eq!(r["comparison"][0]["label"], "optimum");
    assert!(r["true_evaluations"].as_u64().unwrap() >= 30);

    let out = wetclutch(&[&tiny[..], &["--format", "csv"]].concat());
    assert!(out.status.success());
    let csv = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        csv.lines().next(),
        Some(pareto_csv_header(&DEFAULT_OBJECTIVES).as_str())
    );
    let verified = r["stages"][0]["pareto"].as_array().unwrap().len()
        + r["stages"][0]["rejected"].as_array().unwrap().len();
    assert_eq!(csv.lines().count(), 1 + verified, "same seed, same front");
}

#[test]
fn cli_optimize_rejects_invalid_values_naming_the_flag() {
    let out = wetclutch(&["optimize", "--preset", "radial", "--samples", "5"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--samples"), "{err}");
    assert!(out.stdout.is_empty());
    let out = wetclutch(&[
        "optimize",
        "--mode",
        "direct",
        "--population",
        "200",
        "--generations",
        "200",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--population") && err.contains("20000"),
        "{err}"
    );
    for (args, flag) in [
        (&["--objectives", "torque_high"][..], "--objectives"),
        (&["--objectives", "torque_high,noise"][..], "--objectives"),
        (
            &["--sustained-rubbing-min-rpm", "9000"][..],
            "--sustained-rubbing-min-rpm",
        ),
        (
            &["--critical-rubbing-min-rpm=-3"][..],
            "--critical-rubbing-min-rpm",
        ),
        (
            &["--sustained-rubbing-min-rpm", "soon"][..],
            "--sustained-rubbing-min-rpm",
        ),
    ] {
        let out = wetclutch(&[&["optimize", "--preset", "radial"][..], args].concat());
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag), "{args:?}: {err}");
    }
}

async fn a_direct_optimisation_has_no_samples_and_no_surrogate_columns(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let body = json!({
        "design": coarse_design(),
        "strategy": "joint",
        "mode": "direct",
        "population": 8,
        "generations": 3,
        "seed": 2
    });
    let id = queued(&app, &body).await;
    let done = app
        .wait_job(&id, Duration::from_secs(240), crate::helpers::is_terminal)
        .await;
    assert_eq!(done["state"], "succeeded", "{done}");
    let s = app.get_json(&format!("/v1/optimizations/{id}")).await;
    assert_eq!(s["mode"], "direct");
    assert_eq!(s["stages"][0]["name"], "joint");
    assert_eq!(s["stages"][0]["samples"], 0);
    assert!(s["stages"][0]["surrogate"].as_array().unwrap().is_empty());
    assert!(s["knee"]["surrogate_objectives"].is_null());
    let sens = app
        .get_json(&format!("/v1/optimizations/{id}/sensitivity"))
        .await;
    assert!(sens["stages"][0]["sensitivity"].is_null());
    let csv = get_text(
        &app,
        &format!("/v1/optimizations/{id}/pareto.csv"),
        "text/csv",
    )
    .await;
    let header = pareto_csv_header(&DEFAULT_OBJECTIVES);
    let cols: Vec<&str> = header.split(',').collect();
    let surrogate = cols
        .iter()
        .position(|c| *c == "surrogate_peak_low_speed_torque_nm")
        .unwrap();
    let t_s = cols
        .iter()
        .position(|c| *c == "peak_low_speed_torque_nm")
        .unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(
        rows.len() as u64,
        s["stages"][0]["verification"]["candidates"]
            .as_u64()
            .unwrap()
    );
    for row in rows {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells[0], "joint");
        assert!(
            cells[surrogate..surrogate + 4].iter().all(|c| c.is_empty()),
            "{row}"
        );
        if cells[2] != "invalid" {
            assert!(num(cells[t_s]).unwrap() > 0.0, "T_s");
        }
    }
    app.stop().await;
}

crate::on_both_backends!(
    a_small_optimisation_completes_and_every_artefact_agrees,
    a_running_optimisation_can_be_cancelled,
    a_direct_optimisation_has_no_samples_and_no_surrogate_columns,
);

/// A tiny own-design run whose constraints no groove can meet: ψ ≥ 0.99, where the least groove
/// area in the default bounds (12 grooves × 1.5 mm over at least half the radial span) leaves
/// ψ ≤ 1 − 2.7e-4 m² / 1.602e-2 m² = 0.983 on the reference annulus. The run succeeds and says
/// so: outcome `no_feasible_design`, no knee and no optimum, the least-violating design as a
/// hint, and saving a front design is a 409 naming the empty front.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_without_a_feasible_design_says_so_and_offers_no_optimum() {
    let app = spawn_app().await;
    let body = json!({
        "design": {
            "model": {"radial_nodes": 61, "strips": 12, "revolutions": 12},
            "geometry": {"clearance_mm": 0.11}
        },
        "constraints": {"contact_area_min": 0.99, "contact_area_max": 1.0},
        "samples": 12, "population": 8, "generations": 3, "seed": 4,
    });
    let id = queued(&app, &body).await;
    let job = app
        .wait_job(&id, Duration::from_secs(600), crate::helpers::is_terminal)
        .await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let s = app.get_json(&format!("/v1/optimizations/{id}")).await;
    assert_eq!(s["outcome"], "no_feasible_design", "{s}");
    assert!(s["knee"].is_null());
    assert!(s["links"]["save_knee"].is_null());
    let violated: Vec<&str> = s["hint"]["violated"]
        .as_array()
        .expect("a hint with its violated constraints")
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(violated.contains(&"contact_area_min"), "{violated:?}");
    let labels: Vec<String> = s["comparison"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["label"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(&labels[..3], ["base", "radial", "spiral70"]);
    assert!(!labels.iter().any(|l| l == "optimum"));
    assert!(s["comparison"][0]["change_peak_low_speed_torque_pct"].is_null());
    let cmp = app
        .get_json(&format!("/v1/optimizations/{id}/comparison"))
        .await;
    assert!(cmp["comparison"][0]["optimum_change_pct"].is_null());
    let resp = app
        .client
        .post(app.url(&format!("/v1/optimizations/{id}/pareto/0/design")))
        .send()
        .await
        .unwrap();
    let p = problem(resp, 409).await;
    let detail = p["detail"].as_str().unwrap();
    assert!(
        detail.contains("front of stage profile") && detail.contains("empty"),
        "{detail}"
    );
    // The charts still render, saying there is no feasible design.
    let svg = get_text(
        &app,
        &format!("/v1/optimizations/{id}/pareto.svg"),
        "image/svg+xml",
    )
    .await;
    assert_svg(&svg);
    assert!(svg.contains("no feasible design"));
    app.stop().await;
}
