//! Drag maps end to end (issue 24, docs/model.md §11): each slice equals, bit for bit, a sweep
//! of the design with the slice's temperature and flow submitted to `POST /v1/sweeps` (points
//! and summary); the Modelica table file read by a parser written here from the format's
//! description (not the service's writer) holds the JSON map's numbers; the long-form CSV's
//! rows are the JSON's points; the same map twice, and on one thread through the CLI, is the
//! same; a map can be cancelled; every bad input is a 422 naming its field; the map is served
//! as an FMU (which tests/fmu/service.sh holds to the map with FMPy). Each body runs on SQLite
//! and PostgreSQL.

use std::collections::BTreeMap;
use std::process::Command;

use serde_json::{json, Value};

use crate::backends::FreshDatabase;
use crate::helpers::{assert_attachment, small_design, spawn_app_on, TestApp};

/// Submits a map and waits for it to succeed; returns its id and its finished job.
async fn run_map(app: &TestApp, body: &Value) -> (String, Value) {
    let resp = app.post_json("/v1/maps", body).await;
    let status = resp.status();
    let text = resp.text().await.unwrap();
    assert_eq!(status, 202, "{text}");
    let job: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(job["kind"], "map");
    let id = job["id"].as_str().unwrap().to_string();
    let done = app.wait_terminal(&id).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    assert_eq!(done["links"]["result"], format!("/v1/maps/{id}"));
    assert_eq!(done["links"]["csv"], format!("/v1/maps/{id}/map.csv"));
    (id, done)
}

/// The body of a map of the small design over 1000…5000 rpm.
fn map_body(temperatures: Value, flows: Option<Value>) -> Value {
    let mut body = json!({
        "design": small_design(),
        "from_rpm": 1000.0, "to_rpm": 5000.0, "step_rpm": 1000.0,
        "oil_temperatures_c": temperatures,
    });
    if let Some(f) = flows {
        body["supply_flows_l_min"] = f;
    }
    body
}

/// The sweep of the small design at `temperature` and `flow` through `POST /v1/sweeps`.
async fn independent_sweep(app: &TestApp, temperature: f64, flow: Option<f64>) -> Value {
    let mut design = small_design();
    design["oil"] = json!({"temperature_c": temperature});
    if let Some(q) = flow {
        design["operation"] = json!({"supply_flow_l_min": q});
    }
    let id = app
        .submit_sweep(&json!({
            "design": design, "from_rpm": 1000.0, "to_rpm": 5000.0, "step_rpm": 1000.0,
        }))
        .await;
    let done = app.wait_terminal(&id).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    app.get_json(&format!("/v1/sweeps/{id}")).await
}

async fn each_slice_is_the_sweep_of_its_inputs_bit_for_bit(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    // Without a flow axis: the design's own flow in every slice.
    let (id, done) = run_map(&app, &map_body(json!([20.0, 40.0, 80.0]), None)).await;
    // Progress in slices is held by jobs::map's unit test (a finished job's detail is cleared).
    assert_eq!(done["progress"]["fraction"], 1.0, "{done}");
    let map = app.get_json(&format!("/v1/maps/{id}")).await;
    assert_eq!(map["map_id"], id.as_str());
    assert_eq!(
        map["speeds_rpm"],
        json!([1000.0, 2000.0, 3000.0, 4000.0, 5000.0])
    );
    assert_eq!(map["oil_temperatures_c"], json!([20.0, 40.0, 80.0]));
    assert_eq!(map["supply_flows_l_min"], Value::Null);
    let slices = map["slices"].as_array().unwrap();
    assert_eq!(slices.len(), 3);
    let sweep = independent_sweep(&app, 40.0, None).await;
    let at_40 = &slices[1];
    assert_eq!(at_40["oil_temperature_c"], 40.0);
    assert_eq!(
        at_40["supply_flow_l_min"], sweep["design"]["operation"]["supply_flow_l_min"],
        "the design's own flow"
    );
    assert_eq!(at_40["points"], sweep["points"]);
    assert_eq!(at_40["summary"], sweep["summary"]);
    // The temperature matters: the slices differ.
    assert_ne!(slices[0]["points"], slices[2]["points"]);

    // With a flow axis: the slice (40 °C, 2.5 L/min) is k = i_t · n_f + i_f = 1 · 2 + 1.
    let (id, _) = run_map(
        &app,
        &map_body(json!([20.0, 40.0]), Some(json!([1.0, 2.5]))),
    )
    .await;
    let map = app.get_json(&format!("/v1/maps/{id}")).await;
    let slice = &map["slices"][3];
    assert_eq!(
        (&slice["oil_temperature_c"], &slice["supply_flow_l_min"]),
        (&json!(40.0), &json!(2.5))
    );
    let sweep = independent_sweep(&app, 40.0, Some(2.5)).await;
    assert_eq!(slice["points"], sweep["points"]);
    assert_eq!(slice["summary"], sweep["summary"]);
    assert_ne!(
        map["slices"][2]["points"], slice["points"],
        "the flow matters"
    );
}

/// A table of the Modelica text format as read here: its name and rows.
type Tables = BTreeMap<String, Vec<Vec<f64>>>;

/// Reads the Modelica table text format as its description gives it (Modelica.Blocks.Tables,
/// "tableOnFile"): the first line is `#1`; a table starts with `double NAME(ROWS, COLUMNS)`
/// and is followed by ROWS × COLUMNS numbers, row by row, separated by blanks, tabs or commas;
/// `#` starts a comment running to the end of its line.
fn parse_modelica(text: &str) -> Tables {
    let mut lines = text.lines();
    assert_eq!(lines.next().map(str::trim), Some("#1"), "first line");
    let mut tables = Tables::new();
    let mut current: Option<(String, usize, usize, Vec<f64>)> = None;
    for line in lines {
        let line = line.split('#').next().unwrap().trim();
        if line.is_empty() {
            continue;
        }
        if let Some(rest) = line.strip_prefix("double ") {
            assert!(current.is_none(), "a table before the last ended: {line}");
            let (name, dims) = rest.split_once('(').expect("NAME(");
            let dims = dims.trim_end_matches(')');
            let (rows, cols) = dims.split_once(',').expect("ROWS,COLUMNS");
            current = Some((
                name.trim().to_string(),
                rows.trim().parse().unwrap(),
                cols.trim().parse().unwrap(),
                Vec::new(),
            ));
        } else {
            let (_, _, _, values) = current.as_mut().expect("numbers inside a table");
            values.extend(
                line.split(|c: char| c.is_whitespace() || c == ',')
                    .filter(|s| !s.is_empty())
                    .map(|s| s.parse::<f64>().unwrap()),
            );
        }
        let full = current
            .as_ref()
            .is_some_and(|(_, r, c, v)| v.len() == r * c);
        if full {
            let (name, _, cols, values) = current.take().unwrap();
            let rows = values.chunks(cols).map(<[f64]>::to_vec).collect();
            assert!(tables.insert(name, rows).is_none(), "a table twice");
        }
    }
    assert!(current.is_none(), "the last table is short");
    tables
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

async fn the_tables_and_the_csv_hold_the_maps_numbers(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    for (temperatures, flows) in [
        (json!([20.0, 40.0, 80.0]), Some(json!([1.0, 2.5]))),
        (json!([30.0]), None),
    ] {
        let (id, _) = run_map(&app, &map_body(temperatures, flows)).await;
        let map = app.get_json(&format!("/v1/maps/{id}")).await;
        let speeds = numbers(&map["speeds_rpm"]);
        let temperatures = numbers(&map["oil_temperatures_c"]);
        let flow_axis = !map["supply_flows_l_min"].is_null();
        let n_f = if flow_axis {
            map["supply_flows_l_min"].as_array().unwrap().len()
        } else {
            1
        };
        let slices = map["slices"].as_array().unwrap();

        let resp = app.get(&format!("/v1/maps/{id}/modelica.txt")).await;
        let name = format!("wetclutch-map-{id}.txt");
        assert_attachment(&resp, "text/plain; charset=utf-8", &name);
        let tables = parse_modelica(&resp.text().await.unwrap());
        assert_eq!(tables.len(), 2 * n_f, "{:?}", tables.keys());
        for i_f in 0..n_f {
            for (quantity, field) in [
                ("drag_torque_nm", "torque_total_nm"),
                ("power_loss_w", "power_loss_w"),
            ] {
                let name = if flow_axis {
                    format!("{quantity}_flow{}", i_f + 1)
                } else {
                    quantity.to_string()
                };
                let table = &tables[&name];
                let value = |i_t: usize, i_s: usize| {
                    slices[i_t * n_f + i_f]["points"][i_s][field]
                        .as_f64()
                        .unwrap()
                };
                if temperatures.len() == 1 {
                    // 1-D: speeds in the first column, the values in the second.
                    assert_eq!(table.len(), speeds.len(), "{name}");
                    for (i_s, row) in table.iter().enumerate() {
                        assert_eq!(row, &vec![speeds[i_s], value(0, i_s)], "{name}");
                    }
                } else {
                    // 2-D: temperatures in the first row after the corner, speeds down the
                    // first column.
                    assert_eq!(table.len(), speeds.len() + 1, "{name}");
                    assert_eq!(&table[0][1..], temperatures.as_slice(), "{name}");
                    for (i_s, row) in table[1..].iter().enumerate() {
                        assert_eq!(row.len(), temperatures.len() + 1, "{name}");
                        assert_eq!(row[0], speeds[i_s], "{name}");
                        for i_t in 0..temperatures.len() {
                            assert_eq!(row[i_t + 1], value(i_t, i_s), "{name} [{i_s}, {i_t}]");
                        }
                    }
                }
            }
        }

        // The long-form CSV: one row per grid point, slice order then speed order, every
        // column the JSON point's field of its name (or the slice's inputs).
        let resp = app.get(&format!("/v1/maps/{id}/map.csv")).await;
        let name = format!("wetclutch-map-{id}.csv");
        assert_attachment(&resp, "text/csv; charset=utf-8", &name);
        let text = resp.text().await.unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(
            &header[..3],
            ["oil_temperature_c", "supply_flow_l_min", "speed_rpm"]
        );
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), slices.len() * speeds.len());
        for (r, line) in rows.iter().enumerate() {
            let slice = &slices[r / speeds.len()];
            let point = &slice["points"][r % speeds.len()];
            for (column, cell) in header.iter().zip(line.split(',')) {
                let expected = match *column {
                    "oil_temperature_c" | "supply_flow_l_min" => &slice[*column],
                    other => &point[other],
                };
                match expected.as_f64() {
                    Some(x) => assert_eq!(cell.parse::<f64>().unwrap(), x, "row {r} {column}"),
                    None => assert_eq!(cell, expected.as_str().unwrap(), "row {r} {column}"),
                }
            }
        }
    }
}

async fn identical_maps_are_identical_on_any_thread_count(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let body = map_body(json!([20.0, 60.0]), Some(json!([1.0, 2.0])));
    let (a, _) = run_map(&app, &body).await;
    let (b, _) = run_map(&app, &body).await;
    let map_a = app.get_json(&format!("/v1/maps/{a}")).await;
    let map_b = app.get_json(&format!("/v1/maps/{b}")).await;
    assert_eq!(map_a["slices"], map_b["slices"]);
    let csv = app
        .get(&format!("/v1/maps/{a}/map.csv"))
        .await
        .text()
        .await
        .unwrap();
    // The CLI on one thread writes the same CSV as the service on its pool.
    let dir = tempfile::tempdir().unwrap();
    let design = dir.path().join("design.json");
    std::fs::write(&design, small_design().to_string()).unwrap();
    let csv_path = dir.path().join("map.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_wetclutch"))
        .env("RAYON_NUM_THREADS", "1")
        .env_remove("WETCLUTCH_PRESET")
        .args(["map", "--design"])
        .arg(&design)
        .args([
            "--from-rpm",
            "1000",
            "--to-rpm",
            "5000",
            "--step-rpm",
            "1000",
            "--temperatures",
            "20,60",
            "--flows",
            "1,2",
            "--csv",
        ])
        .arg(&csv_path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(std::fs::read_to_string(&csv_path).unwrap(), csv);
    // Stdout: a header and one line per slice.
    assert_eq!(String::from_utf8(out.stdout).unwrap().lines().count(), 5);
}

async fn a_long_map_can_be_cancelled(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    // Minutes of rub-impact simulations in every slice; cancelled at once.
    let rubbing: Vec<f64> = (0..400).map(|k| 4000.0 + f64::from(k)).collect();
    let resp = app
        .post_json(
            "/v1/maps",
            &json!({
                "design": {"model": {"rub_solver": "simulate", "revolutions": 200}},
                "speeds_rpm": rubbing,
                "oil_temperatures_c": [20.0, 40.0, 60.0, 80.0],
            }),
        )
        .await;
    assert_eq!(resp.status(), 202);
    let id = resp.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let cancel = app
        .post_json(&format!("/v1/jobs/{id}/cancel"), &json!({}))
        .await;
    assert!(cancel.status().is_success());
    let job = app.wait_terminal(&id).await;
    assert_eq!(job["state"], "cancelled", "{job}");
    assert!(job["links"]["result"].is_null(), "{job}");
    let resp = app.get(&format!("/v1/maps/{id}")).await;
    assert_eq!(resp.status(), 409);
}

/// POSTs `body` and returns the 422's fields and messages.
async fn rejected(app: &TestApp, body: &Value) -> Vec<(String, String)> {
    let resp = app.post_json("/v1/maps", body).await;
    let status = resp.status();
    let problem: Value = resp.json().await.unwrap();
    assert_eq!(status, 422, "{body}: {problem}");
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
    let with = |extra: Value| {
        let mut body = json!({"design": small_design(), "oil_temperatures_c": [20.0, 40.0]});
        for (k, v) in extra.as_object().unwrap() {
            body[k] = v.clone();
        }
        body
    };
    // The design's temperature range, from the document the server serves (the one range
    // table), not restated here.
    let doc = app.get_json("/openapi.json").await;
    let t = &doc["components"]["schemas"]["OilSpec"]["properties"]["temperature_c"];
    let (t_min, t_max) = (
        t["minimum"].as_f64().unwrap(),
        t["maximum"].as_f64().unwrap(),
    );
    let budget = doc["components"]["schemas"]["MapRequestBody"]["x-budget"]["grid_points"]
        .as_u64()
        .unwrap();
    // 10 000 speeds × temperatures just past the budget.
    let over = (budget / 10_000 + 1) as usize;
    let many: Vec<f64> = (0..over).map(|i| 20.0 + i as f64).collect();
    let cases: Vec<(Value, &str, &str)> = vec![
        (json!({"design": small_design()}), "oil_temperatures_c", ""),
        (
            with(json!({"oil_temperatures_c": []})),
            "oil_temperatures_c",
            "at least one",
        ),
        (
            with(json!({"oil_temperatures_c": [40.0, 20.0]})),
            "oil_temperatures_c[1]",
            "strictly increasing",
        ),
        (
            with(json!({"oil_temperatures_c": [20.0, 40.0, 40.0]})),
            "oil_temperatures_c[2]",
            "duplicate",
        ),
        (
            with(json!({"oil_temperatures_c": [20.0, t_max + 1.0]})),
            "oil_temperatures_c[1]",
            "at most",
        ),
        (
            with(json!({"oil_temperatures_c": [t_min - 1.0, 20.0]})),
            "oil_temperatures_c[0]",
            "at least",
        ),
        (
            with(json!({"supply_flows_l_min": [2.0, 1.0]})),
            "supply_flows_l_min[1]",
            "strictly increasing",
        ),
        (
            with(json!({"supply_flows_l_min": [1.0, 1.0]})),
            "supply_flows_l_min[1]",
            "duplicate",
        ),
        (
            with(json!({"supply_flows_l_min": []})),
            "supply_flows_l_min",
            "at least one",
        ),
        (
            with(json!({"supply_flows_l_min": [-1.0]})),
            "supply_flows_l_min[0]",
            "at least",
        ),
        (
            with(json!({"speeds_rpm": [2000.0, 1000.0]})),
            "speeds_rpm[1]",
            "strictly increasing",
        ),
        (
            with(json!({"speeds_rpm": [1000.0], "from_rpm": 500.0})),
            "from_rpm",
            "not both",
        ),
        (
            with(json!({
                "from_rpm": 1.0, "to_rpm": 10_000.0, "step_rpm": 1.0,
                "oil_temperatures_c": many,
            })),
            "oil_temperatures_c",
            "grid points",
        ),
        (
            with(json!({
                "from_rpm": 1.0, "to_rpm": 10_000.0, "step_rpm": 1.0,
                "oil_temperatures_c": [20.0], "supply_flows_l_min": (0..over).map(|i| 1.0 + i as f64).collect::<Vec<_>>(),
            })),
            "supply_flows_l_min",
            "grid points",
        ),
        (
            with(json!({"temperatures": [20.0]})),
            "temperatures",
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
    // The design's and the axes' errors come together.
    let both = with(json!({
        "design": {"geometry": {"clearance_mm": -1.0}},
        "oil_temperatures_c": [40.0, 20.0],
    }));
    let fields: Vec<String> = rejected(&app, &both)
        .await
        .into_iter()
        .map(|(f, _)| f)
        .collect();
    assert!(
        fields.contains(&"design.geometry.clearance_mm".to_string()),
        "{fields:?}"
    );
    assert!(
        fields.contains(&"oil_temperatures_c[1]".to_string()),
        "{fields:?}"
    );
}

/// Whether `needle` occurs in `haystack`.
fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    haystack.windows(needle.len()).any(|w| w == needle)
}

/// The FMU download: a zip (stored, so its members' text is in the bytes) with the FMI model
/// description of `wetclutch_drag`, the Linux binary, and the map's job in its provenance.
/// FMPy validates and simulates it against the map in tests/fmu/service.sh.
async fn the_map_is_served_as_an_fmu(db: FreshDatabase) {
    let app = spawn_app_on(&db.url, |_| {}).await;
    let (id, _) = run_map(&app, &map_body(json!([30.0, 60.0]), None)).await;
    let map = app.get_json(&format!("/v1/maps/{id}")).await;
    assert_eq!(map["links"]["drag_fmu"], format!("/v1/maps/{id}/drag.fmu"));
    let resp = app.get(&format!("/v1/maps/{id}/drag.fmu")).await;
    let name = format!("wetclutch-map-{id}.fmu");
    assert_attachment(&resp, "application/octet-stream", &name);
    let bytes = resp.bytes().await.unwrap();
    assert_eq!(&bytes[..4], b"PK\x03\x04", "a zip's local file header");
    for member in [
        &b"modelDescription.xml"[..],
        b"binaries/linux64/wetclutch_drag.so",
        b"resources/design.json",
        b"resources/provenance.json",
        b"modelIdentifier=\"wetclutch_drag\"",
        id.as_bytes(),
    ] {
        assert!(
            contains(&bytes, member),
            "{} not in the FMU",
            String::from_utf8_lossy(member)
        );
    }
    let again = app.get(&format!("/v1/maps/{id}/drag.fmu")).await;
    assert_eq!(
        again.bytes().await.unwrap(),
        bytes,
        "the same map, the same FMU"
    );
}

crate::on_both_backends!(
    the_map_is_served_as_an_fmu,
    each_slice_is_the_sweep_of_its_inputs_bit_for_bit,
    the_tables_and_the_csv_hold_the_maps_numbers,
    identical_maps_are_identical_on_any_thread_count,
    a_long_map_can_be_cancelled,
    every_bad_input_is_a_422_naming_its_field,
);
