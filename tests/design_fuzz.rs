//! Fuzz-style property test of the design validator at the JSON boundary, where the API and
//! the CLI meet user input: 10 000 random and boundary documents built from the schema's own
//! field names (taken from the serialised reference design, so new fields are fuzzed too),
//! with wrong types, unknown keys, limits ±1, huge, tiny and negative numbers. Parsing and
//! validation never panic, and every rejection names a field of the schema.

use proptest::prelude::*;
use serde_json::{json, Map, Value};
use wetclutch::schema::{parse_design_json, DesignSpec};

/// Numbers at and around the validator's limits, plus the extremes of f64.
const BOUNDARIES: [f64; 22] = [
    0.0, -0.0, 1.0, -1.0, 2.0, 3.0, 4.0, 20.0, 21.0, 200.0, 201.0, 720.0, 721.0, 1000.0, 1001.0,
    4001.0, 4002.0, 5000.0, 100_000.0, 1e308, -1e308, 5e-324,
];

/// A value of any JSON type, biased towards numbers near `typical` and the boundaries.
fn value(typical: Value) -> impl Strategy<Value = Value> {
    let t = typical.as_f64().unwrap_or(1.0);
    let leaf = prop_oneof![
        4 => Just(typical),
        4 => (-2.0f64..2.0).prop_map(move |k| json!(t * k)),
        3 => prop::sample::select(BOUNDARIES.to_vec()).prop_map(|b| json!(b)),
        2 => any::<i64>().prop_map(|i| json!(i)),
        2 => any::<f64>().prop_map(|f| serde_json::Number::from_f64(f).map_or(Value::Null, Value::Number)),
        1 => Just(Value::Null),
        1 => any::<bool>().prop_map(Value::Bool),
        1 => prop::sample::select(vec!["", "NaN", "inf", "radial", "1e3", "\u{0}"]).prop_map(|s| json!(s)),
    ];
    leaf.prop_recursive(2, 8, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..5).prop_map(Value::Array),
            prop::collection::vec(("[a-z_]{1,8}", inner), 0..3)
                .prop_map(|kv| Value::Object(kv.into_iter().collect())),
        ]
    })
}

/// Replaces, drops or mistypes some fields of `template` (recursively) and adds unknown ones.
fn mutate(template: Value, depth: u32) -> BoxedStrategy<Value> {
    match template {
        Value::Object(map) if depth < 4 => {
            let fields: Vec<(String, Value)> = map.into_iter().collect();
            let per_field: Vec<BoxedStrategy<Option<(String, Value)>>> = fields
                .into_iter()
                .map(|(k, v)| {
                    let k2 = k.clone();
                    prop_oneof![
                        5 => Just(None),
                        4 => mutate(v.clone(), depth + 1).prop_map(move |v| Some((k.clone(), v))),
                        1 => value(v).prop_map(move |v| Some((k2.clone(), v))),
                    ]
                    .boxed()
                })
                .collect();
            (per_field, prop::option::weighted(0.05, "[a-z_]{1,10}"))
                .prop_map(|(kvs, unknown)| {
                    let mut m: Map<String, Value> = kvs.into_iter().flatten().collect();
                    if let Some(u) = unknown {
                        m.insert(u, json!(1));
                    }
                    Value::Object(m)
                })
                .boxed()
        }
        other => value(other).boxed(),
    }
}

/// Field names the validator may report: every path of the reference design (list indices
/// stripped) plus the roots of the six sections.
fn schema_paths() -> Vec<String> {
    fn walk(prefix: &str, v: &Value, out: &mut Vec<String>) {
        if let Value::Object(m) = v {
            for (k, child) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                out.push(p.clone());
                walk(&p, child, out);
            }
        }
    }
    let mut out = vec![];
    let reference = serde_json::to_value(DesignSpec::default()).expect("reference json");
    walk("", &reference, &mut out);
    out
}

/// `grooves.profile.initial[3][1]` → `grooves.profile.initial`.
fn without_indices(field: &str) -> String {
    field.split('[').next().unwrap_or(field).to_string()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_and_boundary_designs_never_panic_and_rejections_name_a_field(
        doc in mutate(serde_json::to_value(DesignSpec::default()).expect("reference json"), 0),
    ) {
        let paths = schema_paths();
        let text = doc.to_string();
        match parse_design_json(&text) {
            Err(e) => {
                // Type errors and unknown keys: a path into the document, or the document itself.
                prop_assert!(!e.message.is_empty(), "{text}");
                // A schema field, or an unknown key the document really holds.
                let f = without_indices(&e.field);
                let named = paths.contains(&f)
                    || doc.pointer(&format!("/{}", f.replace('.', "/"))).is_some();
                prop_assert!(named, "unnamed field `{}`: {} in {text}", e.field, e.message);
            }
            Ok(spec) => match spec.to_engine() {
                Ok(_) => {}
                Err(errors) => {
                    prop_assert!(!errors.is_empty());
                    for err in errors {
                        let f = without_indices(&err.field);
                        prop_assert!(
                            paths.contains(&f),
                            "rejection names `{}`, not a schema field: {} in {text}", err.field, err.message
                        );
                        prop_assert!(!err.message.is_empty());
                    }
                }
            },
        }
    }
}
