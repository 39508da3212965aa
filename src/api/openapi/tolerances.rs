//! The tolerance inputs as the document states them (docs/model.md §10): utoipa sees a map of
//! strings to distributions, the server accepts exactly the nine design paths of
//! [`Input::ALL`], at least one, not both clearance inputs, each a distribution tagged by
//! `distribution` whose parameters lie in the field's range (the one range table,
//! `crate::schema::ranges`, as [`Input::range`] reads it). One component, `ToleranceInputs`,
//! holds it; a tolerance study's `inputs` and an optimisation's `tolerances` refer to it, and
//! so do the responses that echo them.
//!
//! What JSON Schema can state of a distribution is each parameter's own range: every value the
//! server checks against the field's range (a normal's mean, a uniform's or triangular's ends and
//! mode, a lognormal's median, which must also be positive) is one the stated distribution is
//! centred on or reaches; the spreads are at least 0. For `geometry.clearances_mm` the stated
//! distribution is moved to each gap's nominal, and since the gaps' offsets from h₀ straddle 0,
//! each parameter must still lie in the range itself. The rest (low ≤ mode ≤ high, the shifted
//! or lognormal support inside the range) relates parameters and is in the descriptions and
//! `tests/schemathesis/rules.py`.

use serde_json::{json, Map, Value};

use super::ranges::{keywords, number, property};
use crate::schema::ranges::{find, Scope};
use crate::schema::robust::{MAX_SEARCH_SAMPLES, MAX_STUDY_SAMPLES};
use crate::schema::tolerance_study::MAX_SAMPLES;
use crate::schema::tolerances::{Input, LOGNORMAL_TAIL};

/// The component every `inputs` and `tolerances` refers to.
pub(super) const INPUTS: &str = "ToleranceInputs";

/// The properties that hold tolerance inputs: (schema, property, whether null is allowed).
const HOLDERS: &[(&str, &str, bool)] = &[
    ("ToleranceStudyRequestBody", "inputs", false),
    ("ToleranceStudyView", "inputs", false),
    ("OptimizationRequestBody", "tolerances", true),
    ("TolerancesSettings", "inputs", false),
];

/// The sample counts' ranges (the power of two with Sobol' is a rule between fields, in the
/// descriptions): (schema, property, most).
const SAMPLE_COUNTS: &[(&str, &str, u32)] = &[
    ("ToleranceStudyRequestBody", "samples", MAX_SAMPLES),
    (
        "OptimizationRequestBody",
        "tolerances_samples",
        MAX_SEARCH_SAMPLES,
    ),
    (
        "OptimizationRequestBody",
        "tolerances_study_samples",
        MAX_STUDY_SAMPLES,
    ),
];

/// Writes the `ToleranceInputs` component and points every holder of inputs at it.
pub(super) fn apply(doc: &mut Value) {
    let Some(schemas) = doc
        .pointer_mut("/components/schemas")
        .and_then(Value::as_object_mut)
    else {
        return;
    };
    schemas.insert(INPUTS.into(), inputs_schema());
    // A study without `inputs` is refused (at least one input), though serde defaults the field.
    if let Some(body) = schemas
        .get_mut("ToleranceStudyRequestBody")
        .and_then(Value::as_object_mut)
    {
        body.insert("required".into(), json!(["inputs"]));
    }
    for &(schema, name, nullable) in HOLDERS {
        let Some(target) = property(doc, schema, name) else {
            continue;
        };
        let mut reference = Map::new();
        reference.insert(
            "$ref".into(),
            json!(format!("#/components/schemas/{INPUTS}")),
        );
        if let Some(description) = target.get("description") {
            reference.insert("description".into(), description.clone());
        }
        *target = if nullable {
            json!({"oneOf": [{"type": "null"}, Value::Object(reference)]})
        } else {
            Value::Object(reference)
        };
    }
    for &(schema, name, most) in SAMPLE_COUNTS {
        if let Some(obj) = property(doc, schema, name).and_then(Value::as_object_mut) {
            obj.insert("minimum".into(), json!(2));
            obj.insert("maximum".into(), json!(most));
        }
    }
}

/// The object of inputs: each path a property, nothing else, at least one, not both
/// clearance inputs (`schema::tolerances::plan_inputs` refuses the pair).
fn inputs_schema() -> Value {
    let properties: Map<String, Value> = Input::ALL
        .iter()
        .map(|&i| (i.path().to_string(), distribution_schema(i)))
        .collect();
    json!({
        "type": "object",
        "description": "The inputs that vary (docs/model.md §10), keyed by the design field's path, each a \
            distribution around the design's value: `geometry.clearance_mm` moves every gap by one \
            offset (common mode), `geometry.clearances_mm` draws each gap on its own around its \
            nominal (the distribution as stated for a gap at h₀, the mean clearance, moved by the \
            gap's offset from h₀; a lognormal scaled by its ratio), not both. Rules between fields \
            (422 naming `<field>.<path>.<parameter>`): uniform and triangular low ≤ mode ≤ high \
            (`high`, `mode`); every value a distribution reaches (a lognormal's truncated to its \
            quantiles [1e-6, 1 − 1e-6], each gap's moved) within the field's range (`low`/`high`, \
            a normal's `mean`, a lognormal's `median`); a missing mean or median is the design's value.",
        "properties": properties,
        "additionalProperties": false,
        "minProperties": 1,
        "not": {"required": [Input::CommonClearance.path(), Input::GapClearances.path()]},
    })
}

/// One input's distribution: the four tagged branches, each parameter in the field's range.
fn distribution_schema(input: Input) -> Value {
    let range = find(Scope::Design, input.path());
    let in_range = |ty: Value| {
        let mut s = Map::new();
        s.insert("type".into(), ty);
        s.extend(keywords(range, number));
        s
    };
    let within = || Value::Object(in_range(json!("number")));
    let mean = in_range(json!(["number", "null"]));
    // A lognormal's median is positive whatever the field's range.
    let mut median = in_range(json!(["number", "null"]));
    if range.min() <= 0.0 {
        median.remove("minimum");
        median.insert("exclusiveMinimum".into(), json!(0));
    }
    let spread = || json!({"type": "number", "minimum": 0});
    let branches = [
        branch(
            "normal",
            "Normal, truncated to the field's range; `mean` defaults to the design's value.",
            &[("mean", Value::Object(mean)), ("sd", spread())],
            &["sd"],
        ),
        branch(
            "uniform",
            "Uniform on [low, high], low ≤ high.",
            &[("low", within()), ("high", within())],
            &["low", "high"],
        ),
        branch(
            "triangular",
            "Triangular on [low, high] peaking at mode, low ≤ mode ≤ high.",
            &[("low", within()), ("mode", within()), ("high", within())],
            &["low", "mode", "high"],
        ),
        branch(
            "lognormal",
            &format!(
                "Lognormal median·exp(sigma_log·Z), truncated to its quantiles [{LOGNORMAL_TAIL:e}, 1 − {LOGNORMAL_TAIL:e}]; \
                 `median` defaults to the design's value."
            ),
            &[("median", Value::Object(median)), ("sigma_log", spread())],
            &["sigma_log"],
        ),
    ];
    json!({
        "description": format!("The distribution of `{}` [{}].", input.path(), range.unit.symbol),
        "oneOf": branches,
    })
}

/// A branch of a distribution: its tag, its parameters, nothing else
/// (`DistributionSpec` denies unknown fields).
fn branch(tag: &str, description: &str, params: &[(&str, Value)], required: &[&str]) -> Value {
    let mut properties = Map::new();
    properties.insert(
        "distribution".into(),
        json!({"type": "string", "enum": [tag]}),
    );
    for (name, schema) in params {
        properties.insert((*name).into(), schema.clone());
    }
    let mut required: Vec<&str> = required.to_vec();
    required.push("distribution");
    json!({
        "type": "object",
        "description": description,
        "properties": properties,
        "required": required,
        "additionalProperties": false,
    })
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use crate::schema::tolerances::{plan_inputs, DistributionSpec};
    use crate::schema::DesignSpec;

    fn document() -> Value {
        super::super::openapi()
    }

    /// The fields `plan_inputs` names for one input with `spec` on the reference design.
    fn named(input: Input, spec: DistributionSpec) -> Vec<String> {
        let inputs: BTreeMap<String, DistributionSpec> =
            [(input.path().to_string(), spec)].into_iter().collect();
        match plan_inputs(&inputs, &DesignSpec::default(), "inputs") {
            Ok(_) => Vec::new(),
            Err(errors) => errors.into_iter().map(|e| e.field).collect(),
        }
    }

    /// A branch's parameter schema of `input`, as the document states it.
    fn parameter(doc: &Value, input: Input, tag: &str, name: &str) -> Value {
        let branches = doc["components"]["schemas"][INPUTS]["properties"][input.path()]["oneOf"]
            .as_array()
            .unwrap();
        let branch = branches
            .iter()
            .find(|b| b["properties"]["distribution"]["enum"][0] == tag)
            .unwrap();
        branch["properties"][name].clone()
    }

    fn f(v: &Value) -> f64 {
        v.as_f64().unwrap()
    }

    #[test]
    fn the_inputs_are_the_nine_paths_and_nothing_else() {
        let doc = document();
        let inputs = &doc["components"]["schemas"][INPUTS];
        let mut keys: Vec<&str> = inputs["properties"]
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        let mut paths: Vec<&str> = Input::ALL.iter().map(|i| i.path()).collect();
        keys.sort_unstable();
        paths.sort_unstable();
        assert_eq!(keys, paths);
        assert_eq!(inputs["additionalProperties"], json!(false));
        assert_eq!(inputs["minProperties"], json!(1));
        // Every holder refers to it (the request copies included).
        let reference = json!(format!("#/components/schemas/{INPUTS}"));
        let s = &doc["components"]["schemas"];
        assert_eq!(
            s["ToleranceStudyRequestBody"]["properties"]["inputs"]["$ref"],
            reference
        );
        assert_eq!(
            s["OptimizationRequestBody"]["properties"]["tolerances"]["oneOf"][1]["$ref"],
            reference
        );
        assert_eq!(
            s["ToleranceStudyView"]["properties"]["inputs"]["$ref"],
            reference
        );
        // A study must name its inputs (the server refuses a body without them).
        assert_eq!(
            s["ToleranceStudyRequestBody"]["required"],
            json!(["inputs"])
        );
    }

    #[test]
    fn the_server_refuses_what_the_document_excludes() {
        // Unknown keys, an empty set and both clearance inputs: what the keywords exclude.
        let normal = DistributionSpec::Normal {
            mean: None,
            sd: 0.01,
        };
        let run = |keys: &[&str]| {
            let inputs: BTreeMap<String, DistributionSpec> = keys
                .iter()
                .map(|k| (k.to_string(), normal.clone()))
                .collect();
            plan_inputs(&inputs, &DesignSpec::default(), "inputs")
                .err()
                .map(|e| e.into_iter().map(|e| e.field).collect::<Vec<_>>())
        };
        assert_eq!(run(&[]), Some(vec!["inputs".to_string()]));
        assert_eq!(
            run(&["oil.colour"]),
            Some(vec!["inputs.oil.colour".to_string()])
        );
        assert_eq!(
            run(&["geometry.clearance_mm", "geometry.clearances_mm"]),
            Some(vec!["inputs.geometry.clearances_mm".to_string()])
        );
        assert_eq!(run(&["geometry.clearances_mm"]), None);
    }

    #[test]
    fn each_stated_bound_is_the_servers() {
        let doc = document();
        for input in Input::ALL {
            let path = input.path();
            let field = |p: &str| vec![format!("inputs.{path}.{p}")];
            let low = parameter(&doc, input, "uniform", "low");
            let (min, max) = (f(&low["minimum"]), f(&low["maximum"]));
            assert_eq!((min, max), input.range(), "{path}");
            let below = min - min.abs().max(1e-9) * 1e-6;
            let above = max * (1.0 + 1e-9);
            // A uniform and a triangular at either end of the stated range pass (zero width),
            // one just across it is refused naming the parameter.
            for v in [min, max] {
                let uniform = DistributionSpec::Uniform { low: v, high: v };
                assert_eq!(named(input, uniform), Vec::<String>::new(), "{path} {v}");
            }
            let uniform = DistributionSpec::Uniform {
                low: below,
                high: min,
            };
            assert_eq!(named(input, uniform), field("low"), "{path}");
            let triangular = DistributionSpec::Triangular {
                low: max,
                mode: max,
                high: above,
            };
            assert_eq!(named(input, triangular), field("high"), "{path}");
            // A normal's mean: in the stated range, or named.
            let mean = parameter(&doc, input, "normal", "mean");
            assert_eq!((f(&mean["minimum"]), f(&mean["maximum"])), (min, max));
            for (v, expected) in [(min, vec![]), (max, vec![]), (above, field("mean"))] {
                let normal = DistributionSpec::Normal {
                    mean: Some(v),
                    sd: 0.0,
                };
                assert_eq!(named(input, normal), expected, "{path} {v}");
            }
            // Spreads are at least 0.
            for (tag, name) in [("normal", "sd"), ("lognormal", "sigma_log")] {
                assert_eq!(parameter(&doc, input, tag, name)["minimum"], json!(0));
            }
            let normal = DistributionSpec::Normal {
                mean: None,
                sd: -1e-12,
            };
            assert_eq!(named(input, normal), field("sd"), "{path}");
            // A lognormal's median is positive and in the range.
            let median = parameter(&doc, input, "lognormal", "median");
            let lognormal = |m: f64| DistributionSpec::Lognormal {
                median: Some(m),
                sigma_log: 0.0,
            };
            if min > 0.0 {
                assert_eq!(f(&median["minimum"]), min, "{path}");
                assert_eq!(named(input, lognormal(below)), field("median"), "{path}");
            } else {
                assert_eq!(median["exclusiveMinimum"], json!(0), "{path}");
                assert_eq!(named(input, lognormal(0.0)), field("median"), "{path}");
                assert_eq!(named(input, lognormal(1e-300)), Vec::<String>::new());
            }
            assert_eq!(f(&median["maximum"]), max, "{path}");
            assert_eq!(named(input, lognormal(max)), Vec::<String>::new(), "{path}");
            assert_eq!(named(input, lognormal(above)), field("median"), "{path}");
        }
    }

    #[test]
    fn sample_counts_state_their_limits() {
        let doc = document();
        let s = &doc["components"]["schemas"];
        let samples = &s["ToleranceStudyRequestBody"]["properties"]["samples"];
        assert_eq!(
            (&samples["minimum"], &samples["maximum"]),
            (&json!(2), &json!(4096))
        );
        let search = &s["OptimizationRequestBody"]["properties"]["tolerances_samples"];
        assert_eq!(
            (&search["minimum"], &search["maximum"]),
            (&json!(2), &json!(256))
        );
    }
}
