//! Every closed set in a response is an `enum` in the document (issue 22, build item 3), so that
//! generated clients get a type with the values and not a bare string. The expected values are
//! written here from the model (docs/model.md §4, §7) and the issue, not read back from the
//! document or the code; each property is reached from its route's 200 answer, as a client
//! reads it, through `$ref`, `allOf`, `oneOf` and `anyOf`.

use std::collections::BTreeSet;

use serde_json::Value;

use crate::helpers::spawn_app;

const STAGES: &[&str] = &["structure", "profile", "joint"];
const FILMS: &[&str] = &["full", "ruptured", "aerated"];
const WARNINGS: &[&str] = &[
    "not_identifiable",
    "strongly_correlated",
    "at_bound",
    "not_converged",
    "poor_fit",
];
const PARAMETERS: &[&str] = &[
    "pump_coefficient",
    "wobble_mrad",
    "friction_coefficient",
    "contact_angle_deg",
    "viscosity_factor",
];

const OPTIMIZATION: &str = "/v1/optimizations/{id}";
const SAMPLES: &str = "/v1/optimizations/{id}/samples";
const SENSITIVITY: &str = "/v1/optimizations/{id}/sensitivity";
const PARETO: &str = "/v1/optimizations/{id}/pareto";
const HISTORY: &str = "/v1/optimizations/{id}/history";
const CALIBRATION: &str = "/v1/calibrations/{id}";

/// (route of a GET, path of the property in its 200 JSON answer (`[]` for an array's items),
/// the values it may take).
const CLOSED_SETS: &[(&str, &str, &[&str])] = &[
    (OPTIMIZATION, "strategy", &["sequential", "joint"]),
    (OPTIMIZATION, "mode", &["surrogate", "direct"]),
    (OPTIMIZATION, "stages[].name", STAGES),
    (
        OPTIMIZATION,
        "stages[].surrogate[].role",
        &["objective", "constraint"],
    ),
    (OPTIMIZATION, "knee.stage", STAGES),
    (OPTIMIZATION, "hint.stage", STAGES),
    (SAMPLES, "stages[].stage", STAGES),
    (SENSITIVITY, "stages[].stage", STAGES),
    (PARETO, "stages[].stage", STAGES),
    (HISTORY, "stages[].stage", STAGES),
    (CALIBRATION, "experiments[].points[].film", FILMS),
    (CALIBRATION, "experiments[].curve[].film", FILMS),
    (CALIBRATION, "warnings[].kind", WARNINGS),
    (CALIBRATION, "warnings[].parameters[]", PARAMETERS),
    (CALIBRATION, "parameters[].name", PARAMETERS),
    // One schema for both answers: `ok` from /healthz, `ready` from /readyz.
    ("/healthz", "status", &["ok", "ready"]),
    ("/readyz", "status", &["ok", "ready"]),
];

/// The schema a `#/components/schemas/…` reference names.
fn resolve<'a>(doc: &'a Value, reference: &str) -> &'a Value {
    let pointer = reference
        .strip_prefix('#')
        .unwrap_or_else(|| panic!("{reference} is not local"));
    doc.pointer(pointer)
        .unwrap_or_else(|| panic!("{reference} names nothing"))
}

/// The schemas a value of `schema` is checked against: itself and, recursively, what its
/// `$ref`, `allOf`, `oneOf` and `anyOf` name; the `null` branch of a nullable one left out.
fn alternatives<'a>(doc: &'a Value, schema: &'a Value) -> Vec<&'a Value> {
    let mut out = vec![schema];
    if let Some(reference) = schema["$ref"].as_str() {
        out.extend(alternatives(doc, resolve(doc, reference)));
    }
    for key in ["allOf", "oneOf", "anyOf"] {
        for member in schema[key].as_array().into_iter().flatten() {
            out.extend(alternatives(doc, member));
        }
    }
    out.retain(|s| s["type"] != "null");
    out
}

/// The schema of one step into `schema`: a property by name, or `[]`, an array's items.
fn step<'a>(doc: &'a Value, schema: &'a Value, segment: &str) -> &'a Value {
    let found: Vec<&Value> = alternatives(doc, schema)
        .into_iter()
        .filter_map(|s| match segment {
            "[]" => s.get("items"),
            name => s.get("properties").and_then(|p| p.get(name)),
        })
        .collect();
    assert_eq!(found.len(), 1, "`{segment}` found {} times", found.len());
    found[0]
}

fn segments(path: &str) -> Vec<&str> {
    path.split('.')
        .flat_map(|part| match part.strip_suffix("[]") {
            Some(name) => vec![name, "[]"],
            None => vec![part],
        })
        .collect()
}

/// The values a schema admits, when they are a closed set of strings; `Err` names what is open.
fn closed_set(doc: &Value, schema: &Value) -> Result<BTreeSet<String>, String> {
    let mut values = BTreeSet::new();
    let mut enumerated = false;
    for s in alternatives(doc, schema) {
        if let Some(list) = s["enum"].as_array() {
            enumerated = true;
            values.extend(list.iter().filter_map(Value::as_str).map(str::to_string));
        } else {
            let is_string = s["type"] == "string"
                || s["type"]
                    .as_array()
                    .is_some_and(|t| t.iter().any(|t| t == "string"));
            if is_string {
                return Err(format!("an open string: {s}"));
            }
        }
    }
    if enumerated {
        Ok(values)
    } else {
        Err(format!("no enum: {schema}"))
    }
}

fn answer_schema<'a>(doc: &'a Value, route: &str) -> &'a Value {
    let answer = &doc["paths"][route]["get"]["responses"]["200"];
    let answer = match answer["$ref"].as_str() {
        Some(reference) => resolve(doc, reference),
        None => answer,
    };
    answer
        .pointer("/content/application~1json/schema")
        .unwrap_or_else(|| panic!("GET {route} has no JSON answer"))
}

fn expected(values: &[&str]) -> BTreeSet<String> {
    values.iter().map(|v| v.to_string()).collect()
}

#[test]
fn every_closed_set_in_a_response_is_an_enum_of_its_values() {
    let doc = wetclutch::api::openapi();
    let mut wrong = Vec::new();
    for (route, path, values) in CLOSED_SETS {
        let mut schema = answer_schema(&doc, route);
        for segment in segments(path) {
            schema = step(&doc, schema, segment);
        }
        match closed_set(&doc, schema) {
            Ok(found) if found == expected(values) => {}
            Ok(found) => wrong.push(format!("GET {route} {path}: {found:?}, not {values:?}")),
            Err(why) => wrong.push(format!("GET {route} {path}: {why}")),
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// The walk itself: an open string, a nullable enum and an enum behind a `$ref` in `allOf`.
#[test]
fn the_walk_tells_an_enum_from_an_open_string() {
    let doc = serde_json::json!({
        "components": {"schemas": {
            "Kind": {"type": "string", "enum": ["a", "b"]},
            "Base": {"type": "object", "properties": {"kind": {"$ref": "#/components/schemas/Kind"}}},
            "View": {"allOf": [{"$ref": "#/components/schemas/Base"}, {"type": "object", "properties": {
                "free": {"type": "string"},
                "maybe": {"oneOf": [{"type": "null"}, {"$ref": "#/components/schemas/Kind"}]},
                "either": {"anyOf": [{"$ref": "#/components/schemas/Kind"}, {"type": "string"}]},
                "list": {"type": "array", "items": {"type": "string", "enum": ["x"]}}
            }}]}
        }}
    });
    let view = &doc["components"]["schemas"]["View"];
    let at = |path: &str| {
        let mut schema = view;
        for segment in segments(path) {
            schema = step(&doc, schema, segment);
        }
        closed_set(&doc, schema)
    };
    assert_eq!(at("kind"), Ok(expected(&["a", "b"])));
    assert_eq!(at("maybe"), Ok(expected(&["a", "b"])));
    assert_eq!(at("list[]"), Ok(expected(&["x"])));
    assert!(at("free").is_err());
    assert!(at("either").is_err());
}

/// The served words are the documented ones.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn health_and_readiness_answer_their_documented_status() {
    let app = spawn_app().await;
    assert_eq!(
        app.get_json("/healthz").await,
        serde_json::json!({"status": "ok"})
    );
    assert_eq!(
        app.get_json("/readyz").await,
        serde_json::json!({"status": "ready"})
    );
    app.stop().await;
}
