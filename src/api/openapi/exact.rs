//! What makes the generated document say exactly what the server does, applied to its JSON:
//! utoipa states neither the validator's ranges nor a few shapes the handlers really have, and
//! says some things that are not so.
//!
//! - no `default` beside a `$ref` (utoipa copies a container's `#[serde(default)]` there, and
//!   generators then drop the referenced schema);
//! - the validator's ranges and array sizes ([`super::ranges`]);
//! - the tolerance inputs' keys and distributions ([`super::tolerances`]);
//! - `format: date-time` on every timestamp (`…_at`, RFC 3339 UTC);
//! - the header and query formats the handlers check (`Idempotency-Key`, `cursor`);
//! - the rules between fields, in the descriptions ([`super::rules`] states as keywords those
//!   JSON Schema can express);
//! - Link objects with `operationId` (utoipa 5 writes `operation_id`);
//! - request schemas without defaults ([`super::requests`]), last, so that the request copies
//!   carry everything above.

use serde_json::{json, Map, Value};

use super::{ranges, requests, rules, tolerances};
use crate::schema::map::{map_budget_rule, MAX_MAP_GRID_POINTS};
use crate::schema::optimization::{budget_rule, MAX_DIRECT_BUDGET, MAX_SURROGATE_BUDGET};
use crate::schema::tolerance_study::MAX_STUDY_SPEED_POINTS;

pub(super) fn make_exact(doc: &mut Value) {
    walk(doc, &mut strip_default_beside_ref);
    walk(doc, &mut rename_link_operation_id);
    ranges::apply(doc);
    tolerances::apply(doc);
    timestamps(doc);
    parameter_formats(doc);
    whole_u64_seed(doc);
    cross_field_rules(doc);
    rules::state_rules(doc);
    requests::strip_request_defaults(doc);
}

/// Calls `f` on every object of the document, depth first.
fn walk(v: &mut Value, f: &mut impl FnMut(&mut Map<String, Value>)) {
    match v {
        Value::Object(map) => {
            f(map);
            for child in map.values_mut() {
                walk(child, f);
            }
        }
        Value::Array(items) => {
            for child in items {
                walk(child, f);
            }
        }
        _ => {}
    }
}

fn strip_default_beside_ref(map: &mut Map<String, Value>) {
    let refers = map.contains_key("$ref")
        || ["oneOf", "anyOf", "allOf"].iter().any(|k| {
            map.get(*k)
                .and_then(Value::as_array)
                .is_some_and(|items| items.iter().any(|i| i.get("$ref").is_some()))
        });
    if refers {
        map.remove("default");
    }
}

fn rename_link_operation_id(map: &mut Map<String, Value>) {
    let Some(links) = map.get_mut("links").and_then(Value::as_object_mut) else {
        return;
    };
    for link in links.values_mut().filter_map(Value::as_object_mut) {
        if let Some(id) = link.remove("operation_id") {
            link.insert("operationId".into(), id);
        }
    }
}

/// Every property named `…_at` of type string is an RFC 3339 timestamp.
fn timestamps(doc: &mut Value) {
    let Some(schemas) = doc
        .pointer_mut("/components/schemas")
        .and_then(Value::as_object_mut)
    else {
        return;
    };
    for schema in schemas.values_mut() {
        let Some(props) = schema.get_mut("properties").and_then(Value::as_object_mut) else {
            continue;
        };
        for (name, prop) in props.iter_mut() {
            let is_string = match &prop["type"] {
                Value::String(t) => t == "string",
                Value::Array(ts) => ts.iter().any(|t| t == "string"),
                _ => false,
            };
            if name.ends_with("_at") && is_string {
                prop["format"] = json!("date-time");
            }
        }
    }
}

/// `Idempotency-Key`: 1 to 255 visible ASCII characters (`submit::idempotency_key`); `cursor`:
/// a `next_cursor` this API returned, a positive integer, or empty for the first page
/// (`page_params`).
fn parameter_formats(doc: &mut Value) {
    let Some(paths) = doc.get_mut("paths").and_then(Value::as_object_mut) else {
        return;
    };
    for item in paths.values_mut() {
        let Some(item) = item.as_object_mut() else {
            continue;
        };
        for op in item.values_mut() {
            let Some(params) = op.get_mut("parameters").and_then(Value::as_array_mut) else {
                continue;
            };
            for p in params {
                let schema = match (p["name"].as_str(), p["in"].as_str()) {
                    (Some("Idempotency-Key"), Some("header")) => {
                        json!({"type": "string", "pattern": "^[!-~]{1,255}$"})
                    }
                    (Some("cursor"), Some("query")) => {
                        json!({"type": "string", "pattern": "^([1-9][0-9]{0,17})?$"})
                    }
                    _ => continue,
                };
                p["schema"] = schema;
            }
        }
    }
}

/// `seed` is any u64; utoipa documents it as int64, whose maximum is 2⁶³ − 1.
fn whole_u64_seed(doc: &mut Value) {
    if let Some(seed) = ranges::property(doc, "OptimizationRequestBody", "seed") {
        seed["minimum"] = json!(0);
        seed["maximum"] = json!(u64::MAX);
        if let Some(obj) = seed.as_object_mut() {
            obj.remove("format");
        }
    }
}

/// The rules that relate fields, which a schema-valid request can still break (answered 422
/// naming the field).
const RULES: &[(&str, &str)] = &[
    (
        "DesignSpec",
        "Rules between fields (422 naming the field): geometry.outer_radius_mm > geometry.inner_radius_mm; \
         geometry.clearances_mm, when given, has 2 × geometry.friction_plates values; \
         grooves.count × grooves.width_mm < 2π·r_g, the circumference at the groove root \
         r_g = r_i + grooves.dam_ratio·(r_o − r_i); the groove covers a fraction γ < 1 of the circumference \
         everywhere along its centreline (docs/model.md §2); a general initial profile has radii strictly \
         increasing and covers [r_g, r_o]; oil.nu100_mm2_s < oil.nu40_mm2_s, and the oil grade gives a finite \
         positive viscosity and density at oil.temperature_c.",
    ),
    (
        "SweepRequest",
        "Rules between fields (422 naming the field): `design_id` and `preset` exclude each other \
         (`design` is laid over either); `speeds_rpm` excludes from_rpm/to_rpm/step_rpm; \
         to_rpm ≥ from_rpm; at most 10 000 speed points; design.model.radial_nodes × strips × speed points ≤ 10⁸.",
    ),
    (
        "EvaluateRequest",
        "Rules between fields (422 naming the field): `design_id` and `preset` exclude each other \
         (`design` is laid over either); a `design_id` must name a stored design.",
    ),
];

/// The rules of an optimisation request, its budget from the limits.
fn optimization_rule() -> String {
    format!(
        "Rules between fields (422 naming the field): `design_id` and `preset` exclude each other \
         (`design` is laid over either); {}; constraints.contact_area_min < contact_area_max; the rubbing limits are at most \
         objectives.max_rpm; every bound has lower < upper (groove_count: an integer between them); \
         design.model.radial_nodes × strips × (objectives.max_rpm / 100) ≤ 10⁸.",
        budget_rule()
    )
}

/// The rules of a map request, its budget from the limit.
fn map_rule() -> String {
    format!(
        "Rules between fields (422 naming the field): `design_id` and `preset` exclude each other \
         (`design` is laid over either); `speeds_rpm` excludes from_rpm/to_rpm/step_rpm; speeds_rpm, \
         oil_temperatures_c and supply_flows_l_min strictly increasing; oil_temperatures_c at least one; {}; \
         design.model.radial_nodes × strips × speed points ≤ 10⁸.",
        map_budget_rule()
    )
}

/// The rules of a tolerance study, its budget from the limit.
fn tolerance_study_rule() -> String {
    format!(
        "Rules between fields (422 naming the field): `design_id` and `preset` exclude each other \
         (`design` is laid over either); `speeds_rpm` excludes from_rpm/to_rpm/step_rpm; to_rpm ≥ from_rpm; \
         at most 10 000 speed points; `samples` a power of two with method `sobol` (the default); \
         the inputs' distributions as `ToleranceInputs` says; (samples, or samples × (factors + 2) with \
         sensitivity, a factor per input and per gap of geometry.clearances_mm, + 1) × speed points \
         ≤ {MAX_STUDY_SPEED_POINTS} (named `samples`); design.model.radial_nodes × strips × speed points ≤ 10⁸."
    )
}

fn cross_field_rules(doc: &mut Value) {
    let optimization = optimization_rule();
    let map = map_rule();
    let study = tolerance_study_rule();
    let rules = RULES.iter().copied().chain([
        ("OptimizationRequestBody", optimization.as_str()),
        ("MapRequestBody", map.as_str()),
        ("ToleranceStudyRequestBody", study.as_str()),
    ]);
    for (schema, rule) in rules {
        let Some(s) = doc.pointer_mut(&format!("/components/schemas/{schema}")) else {
            continue;
        };
        let text = match s["description"].as_str() {
            Some(d) => format!("{d}\n\n{rule}"),
            None => rule.to_string(),
        };
        s["description"] = json!(text);
    }
    // The budget as data too, so that a client (the workbench's budget line) checks a
    // request against the limits the validator applies instead of a copy of them.
    if let Some(s) = doc.pointer_mut("/components/schemas/OptimizationRequestBody") {
        s["x-budget"] = json!({
            "description": "population × generations at most, per mode",
            "surrogate": MAX_SURROGATE_BUDGET,
            "direct": MAX_DIRECT_BUDGET,
        });
    }
    if let Some(s) = doc.pointer_mut("/components/schemas/MapRequestBody") {
        s["x-budget"] = json!({
            "description": "speeds × oil temperatures × supply flows (1 without a flow axis) at most",
            "grid_points": MAX_MAP_GRID_POINTS,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_default_beside_a_ref_is_dropped_and_others_kept() {
        let mut doc = json!({
            "a": {"oneOf": [{"$ref": "#/x"}], "default": {"k": 1}},
            "b": {"$ref": "#/y", "default": 2},
            "c": {"type": "number", "default": 3}
        });
        walk(&mut doc, &mut strip_default_beside_ref);
        assert_eq!(doc["a"].get("default"), None);
        assert_eq!(doc["b"].get("default"), None);
        assert_eq!(doc["c"]["default"], 3);
    }
}
