//! Bad requests: each is answered 400 or 422 with an RFC 9457 problem naming the field, and the
//! server stays healthy.

use serde_json::{json, Value};

use crate::helpers::{small_design, spawn_app};

struct Case {
    name: &'static str,
    path: &'static str,
    body: String,
    content_type: &'static str,
    status: u16,
    field: &'static str,
}

fn sweep(name: &'static str, body: Value, status: u16, field: &'static str) -> Case {
    Case {
        name,
        path: "/v1/sweeps",
        body: body.to_string(),
        content_type: "application/json",
        status,
        field,
    }
}

fn design(name: &'static str, design: Value, field: &'static str) -> Case {
    sweep(
        name,
        json!({"design": design, "speeds_rpm": [500.0]}),
        422,
        field,
    )
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "not json",
            path: "/v1/sweeps",
            body: "{not json".into(),
            content_type: "application/json",
            status: 400,
            field: "",
        },
        Case {
            name: "trailing data",
            path: "/v1/sweeps",
            body: "{} {}".into(),
            content_type: "application/json",
            status: 400,
            field: "body",
        },
        Case {
            name: "NaN literal",
            path: "/v1/sweeps",
            body: r#"{"from_rpm": NaN}"#.into(),
            content_type: "application/json",
            status: 400,
            field: "",
        },
        Case {
            name: "number out of range (infinite)",
            path: "/v1/sweeps",
            body: r#"{"to_rpm": 1e999}"#.into(),
            content_type: "application/json",
            status: 400,
            field: "",
        },
        Case {
            name: "wrong content type",
            path: "/v1/sweeps",
            body: "{}".into(),
            content_type: "text/plain",
            status: 415,
            field: "",
        },
        sweep(
            "unknown top-level field",
            json!({"desing": {}}),
            422,
            "desing",
        ),
        sweep(
            "unknown nested field",
            json!({"design": {"geometry": {"radius_mm": 1}}}),
            422,
            "design.geometry.radius_mm",
        ),
        sweep(
            "wrong type",
            json!({"design": {"geometry": {"inner_radius_mm": "seventy"}}}),
            422,
            "design.geometry.inner_radius_mm",
        ),
        sweep(
            "negative count",
            json!({"design": {"grooves": {"count": -3}}}),
            422,
            "design.grooves.count",
        ),
        sweep(
            "fractional plates",
            json!({"design": {"geometry": {"friction_plates": 1.5}}}),
            422,
            "design.geometry.friction_plates",
        ),
        sweep(
            "unknown preset",
            json!({"preset": "helical"}),
            422,
            "preset",
        ),
        sweep(
            "bad profile name",
            json!({"design": {"grooves": {"profile": {"initial": "zigzag"}}}}),
            422,
            "design.grooves.profile.initial",
        ),
        sweep(
            "three offsets",
            json!({"design": {"grooves": {"profile": {"offsets_deg": [1, 2, 3]}}}}),
            422,
            "design.grooves.profile.offsets_deg",
        ),
        design(
            "inner ≥ outer radius",
            json!({"geometry": {"inner_radius_mm": 100, "outer_radius_mm": 90}}),
            "design.geometry.outer_radius_mm",
        ),
        design(
            "zero clearance",
            json!({"geometry": {"clearance_mm": 0}}),
            "design.geometry.clearance_mm",
        ),
        design(
            "negative clearance",
            json!({"geometry": {"clearance_mm": -0.1}}),
            "design.geometry.clearance_mm",
        ),
        design(
            "clearance list length",
            json!({"geometry": {"friction_plates": 2, "clearances_mm": [0.2, 0.2, 0.2]}}),
            "design.geometry.clearances_mm",
        ),
        design(
            "clearance list entry",
            json!({"geometry": {"clearances_mm": [0.2, 0.2, -1, 0.2]}}),
            "design.geometry.clearances_mm[2]",
        ),
        design(
            "too many plates",
            json!({"geometry": {"friction_plates": 21}}),
            "design.geometry.friction_plates",
        ),
        design(
            "no plates",
            json!({"geometry": {"friction_plates": 0}}),
            "design.geometry.friction_plates",
        ),
        design(
            "too few radial nodes",
            json!({"model": {"radial_nodes": 2}}),
            "design.model.radial_nodes",
        ),
        design(
            "too many radial nodes",
            json!({"model": {"radial_nodes": 5000}}),
            "design.model.radial_nodes",
        ),
        design(
            "too few strips",
            json!({"model": {"strips": 3}}),
            "design.model.strips",
        ),
        design(
            "zero revolutions",
            json!({"model": {"revolutions": 0}}),
            "design.model.revolutions",
        ),
        design(
            "unknown rub solver",
            json!({"model": {"rub_solver": "fast"}}),
            "design.model.rub_solver",
        ),
        design(
            "too many grooves",
            json!({"grooves": {"count": 201}}),
            "design.grooves.count",
        ),
        design(
            "zero groove depth",
            json!({"grooves": {"depth_mm": 0}}),
            "design.grooves.depth_mm",
        ),
        design(
            "grooves wider than the circumference",
            json!({"grooves": {"count": 100, "width_mm": 5}}),
            "design.grooves.width_mm",
        ),
        design(
            "dam ratio 1",
            json!({"grooves": {"dam_ratio": 1.0}}),
            "design.grooves.dam_ratio",
        ),
        design(
            "profile not covering the band",
            json!({"grooves": {"profile": {"initial": [[70, 0], [80, 3]]}}}),
            "design.grooves.profile.initial",
        ),
        design(
            "profile radii decreasing",
            json!({"grooves": {"profile": {"initial": [[70, 0], [60, 3], [100, 5]]}}}),
            "design.grooves.profile.initial[1][0]",
        ),
        design(
            "nu100 above nu40",
            json!({"oil": {"nu40_mm2_s": 7, "nu100_mm2_s": 35}}),
            "design.oil.nu100_mm2_s",
        ),
        design(
            "negative viscosity",
            json!({"oil": {"viscosity_pa_s": -0.01}}),
            "design.oil.viscosity_pa_s",
        ),
        design(
            "contact angle > 180",
            json!({"oil": {"contact_angle_deg": 200}}),
            "design.oil.contact_angle_deg",
        ),
        design(
            "zero supply flow",
            json!({"operation": {"supply_flow_l_min": 0}}),
            "design.operation.supply_flow_l_min",
        ),
        design(
            "negative contact stiffness",
            json!({"dynamics": {"contact_stiffness_n_m": -5}}),
            "design.dynamics.contact_stiffness_n_m",
        ),
        sweep(
            "reversed range",
            json!({"from_rpm": 3000, "to_rpm": 1000, "step_rpm": 100}),
            422,
            "to_rpm",
        ),
        sweep(
            "zero step",
            json!({"from_rpm": 100, "to_rpm": 1000, "step_rpm": 0}),
            422,
            "step_rpm",
        ),
        sweep("negative step", json!({"step_rpm": -100}), 422, "step_rpm"),
        sweep(
            "too many points",
            json!({"from_rpm": 1, "to_rpm": 20001, "step_rpm": 1}),
            422,
            "step_rpm",
        ),
        sweep("zero start speed", json!({"from_rpm": 0}), 422, "from_rpm"),
        sweep(
            "speed above 100 000 rpm",
            json!({"to_rpm": 200000}),
            422,
            "to_rpm",
        ),
        sweep(
            "empty speed list",
            json!({"speeds_rpm": []}),
            422,
            "speeds_rpm",
        ),
        sweep(
            "negative listed speed",
            json!({"speeds_rpm": [100, -5]}),
            422,
            "speeds_rpm[1]",
        ),
        sweep(
            "duplicate listed speed",
            json!({"speeds_rpm": [100, 200, 100]}),
            422,
            "speeds_rpm[2]",
        ),
        sweep(
            "list and range together",
            json!({"speeds_rpm": [100], "from_rpm": 100}),
            422,
            "from_rpm",
        ),
        sweep(
            "two design bases",
            json!({"preset": "smooth", "design_id": "d1"}),
            422,
            "design_id",
        ),
        sweep(
            "unknown design id",
            json!({"design_id": "nope"}),
            422,
            "design_id",
        ),
        Case {
            name: "evaluate: zero speed",
            path: "/v1/evaluate",
            body: json!({"speed_rpm": 0}).to_string(),
            content_type: "application/json",
            status: 422,
            field: "speed_rpm",
        },
        Case {
            name: "evaluate: missing speed",
            path: "/v1/evaluate",
            body: json!({"design": {}}).to_string(),
            content_type: "application/json",
            status: 422,
            field: "speed_rpm",
        },
        Case {
            name: "designs: bad design",
            path: "/v1/designs",
            body: json!({"design": {"geometry": {"clearance_mm": 0}}}).to_string(),
            content_type: "application/json",
            status: 422,
            field: "design.geometry.clearance_mm",
        },
        Case {
            name: "designs: unknown field",
            path: "/v1/designs",
            body: json!({"nmae": "x"}).to_string(),
            content_type: "application/json",
            status: 422,
            field: "nmae",
        },
    ]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_requests_get_problem_documents_naming_the_field() {
    let app = spawn_app().await;
    let cases = cases();
    assert!(cases.len() >= 30);
    let mut failures = vec![];
    for c in &cases {
        let resp = app
            .client
            .post(app.url(c.path))
            .header("content-type", c.content_type)
            .body(c.body.clone())
            .send()
            .await
            .unwrap();
        let status = resp.status().as_u16();
        let ct = resp
            .headers()
            .get("content-type")
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_string();
        let problem: Value = resp.json().await.unwrap_or(Value::Null);
        let fields: Vec<&str> = problem["errors"].as_array().map_or(vec![], |e| {
            e.iter().filter_map(|x| x["field"].as_str()).collect()
        });
        let ok = status == c.status
            && ct == "application/problem+json"
            && problem["status"] == c.status
            && problem["type"].is_string()
            && problem["title"].is_string()
            && (c.field.is_empty() || fields.contains(&c.field));
        if !ok {
            failures.push(format!("{}: got {status} {ct} {problem}", c.name));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases wrong:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );

    // Oversized body: 413 problem, decided from Content-Length before any of it is read. The
    // request says `Expect: 100-continue` and then waits: a server that answered while the
    // client was still writing would reset the connection and race the answer.
    let (head, body) = oversized_sweep_answer(&app.base).await;
    assert!(head.starts_with("HTTP/1.1 413"), "{head}");
    assert!(
        head.to_ascii_lowercase()
            .contains("content-type: application/problem+json"),
        "{head}"
    );
    let problem: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(problem["status"], 413, "{problem}");

    // Bad query parameters and unknown routes are problems too.
    for (path, status, field) in [
        ("/v1/jobs?limit=0", 422, "limit"),
        ("/v1/jobs?limit=abc", 422, "limit"),
        ("/v1/jobs?state=sleeping", 422, "state"),
        ("/v1/jobs?cursor=-4", 422, "cursor"),
        ("/v1/designs?limit=1000", 422, "limit"),
    ] {
        let resp = app.get(path).await;
        assert_eq!(resp.status(), status, "{path}");
        let p: Value = resp.json().await.unwrap();
        assert_eq!(p["errors"][0]["field"], field, "{path}: {p}");
    }
    let resp = app.get("/v2/nothing").await;
    assert_eq!(resp.status(), 404);
    assert_eq!(resp.headers()["content-type"], "application/problem+json");
    let resp = app.client.delete(app.url("/v1/jobs")).send().await.unwrap();
    assert_eq!(resp.status(), 405);
    assert_eq!(resp.headers()["content-type"], "application/problem+json");

    // Still healthy, and still working.
    assert_eq!(app.get("/healthz").await.status(), 200);
    assert_eq!(app.get("/readyz").await.status(), 200);
    let id = app
        .submit_sweep(&json!({"design": small_design(), "speeds_rpm": [900.0]}))
        .await;
    assert_eq!(app.wait_terminal(&id).await["state"], "succeeded");
    app.stop().await;
}

/// Sends the headers of a 1.2 MB sweep submission with `Expect: 100-continue` over a raw
/// connection and returns the answer's head and body (the body is never sent).
async fn oversized_sweep_answer(base: &str) -> (String, String) {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let addr = base.trim_start_matches("http://");
    let mut stream = tokio::net::TcpStream::connect(addr).await.unwrap();
    let request = format!(
        "POST /v1/sweeps HTTP/1.1\r\nhost: {addr}\r\ncontent-type: application/json\r\n\
         content-length: 1200000\r\nexpect: 100-continue\r\nconnection: close\r\n\r\n"
    );
    stream.write_all(request.as_bytes()).await.unwrap();
    let mut answer = Vec::new();
    tokio::time::timeout(
        std::time::Duration::from_secs(10),
        stream.read_to_end(&mut answer),
    )
    .await
    .expect("the server answers an oversized body without waiting for it")
    .unwrap();
    let answer = String::from_utf8(answer).unwrap();
    let (head, body) = answer.split_once("\r\n\r\n").unwrap_or((&answer, ""));
    (head.to_string(), body.to_string())
}

/// The message of the API's error on `field` for a sweep of `design` (issue 22: the mistakes a
/// careless user makes get their unit and, where the value is 1000× off, the likely unit).
async fn design_messages(app: &crate::helpers::TestApp, design: Value) -> Vec<(String, String)> {
    let resp = app
        .post_json(
            "/v1/sweeps",
            &json!({"design": design, "speeds_rpm": [500.0]}),
        )
        .await;
    assert_eq!(resp.status(), 422);
    let problem: Value = resp.json().await.unwrap();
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

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn design_mistakes_name_their_units_and_the_likely_unit() {
    let app = spawn_app().await;
    let pairs = |v: &[(&str, &str)]| -> Vec<(String, String)> {
        v.iter()
            .map(|(f, m)| (f.to_string(), m.to_string()))
            .collect()
    };
    // A clearance in µm.
    assert_eq!(
        design_messages(&app, json!({"geometry": {"clearance_mm": 200}})).await,
        pairs(&[(
            "design.geometry.clearance_mm",
            "must be at most 10 mm; did you mean 0.2 mm (200 µm)?"
        )])
    );
    // Radii in metres: the radii are blamed, not the grooves' width.
    assert_eq!(
        design_messages(
            &app,
            json!({"geometry": {"inner_radius_mm": 0.07, "outer_radius_mm": 0.1}})
        )
        .await,
        pairs(&[
            (
                "design.geometry.inner_radius_mm",
                "must be at least 1 mm; did you mean 70 mm (0.07 m)?"
            ),
            (
                "design.geometry.outer_radius_mm",
                "must be at least 1 mm; did you mean 100 mm (0.1 m)?"
            ),
        ])
    );
    // An integer's range is the validator's, not the integer type's.
    assert_eq!(
        design_messages(&app, json!({"grooves": {"count": 1.5}})).await,
        pairs(&[(
            "design.grooves.count",
            "must be an integer from 1 to 200, not 1.5"
        )])
    );
    assert_eq!(
        design_messages(&app, json!({"grooves": {"count": 0}})).await,
        pairs(&[("design.grooves.count", "must be between 1 and 200")])
    );
    // Other units, named.
    assert_eq!(
        design_messages(&app, json!({"oil": {"temperature_c": 900}})).await,
        pairs(&[("design.oil.temperature_c", "must be at most 400 °C")])
    );
    app.stop().await;
}

/// The engine's verdict on a stored design (POST /v1/designs): spiral grooves (`spiral70`,
/// whose local angle β stays within 69.4°…70.4°, docs/model.md §2) whose straight width fits
/// the circumference but whose fraction γ = N_g·w_g/(2π·r·cos β) reaches 1 are refused naming
/// the width, with a γ whose cos β lies in that range at the radius the message names; a
/// design whose plate rubs at once (the steel turning at a high speed, a starved gap) is
/// stored, since only the pack's own checks, not an evaluation, judge a design.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_engine_judges_a_stored_design_by_its_pack_alone() {
    let app = spawn_app().await;
    let (count, width_mm) = (60_u32, 3.0);
    let resp = app
        .post_json(
            "/v1/designs",
            &json!({
                "preset": "spiral70",
                "design": {"grooves": {"count": count, "width_mm": width_mm}}
            }),
        )
        .await;
    assert_eq!(resp.status(), 422);
    let problem: Value = resp.json().await.unwrap();
    let error = &problem["errors"][0];
    assert_eq!(error["field"], "design.grooves.width_mm", "{problem}");
    let message = error["message"].as_str().unwrap();
    let number_after = |key: &str| -> f64 {
        let rest = &message[message.find(key).unwrap_or_else(|| panic!("{message}")) + key.len()..];
        let end = rest
            .find(|c: char| c != '.' && !c.is_ascii_digit())
            .unwrap();
        rest[..end].parse().unwrap()
    };
    let (gamma, r_mm) = (number_after("γ = "), number_after("at r = "));
    let cos_beta = f64::from(count) * width_mm / (2.0 * std::f64::consts::PI * r_mm * gamma);
    let (low, high) = (70.4_f64.to_radians().cos(), 69.4_f64.to_radians().cos());
    // γ is printed to 3 decimals: cos β to about 1e-3 of itself.
    let slack = 1e-3;
    assert!(
        gamma >= 1.0 && (low - slack..=high + slack).contains(&cos_beta),
        "{message}: cos β = {cos_beta}"
    );

    let rubbing = json!({"design": {
        "operation": {"steel_speed_rpm": 99999.0, "supply_flow_l_min": 1e-6}
    }});
    let resp = app.post_json("/v1/designs", &rubbing).await;
    assert_eq!(resp.status(), 201, "{}", resp.text().await.unwrap());
    app.stop().await;
}
