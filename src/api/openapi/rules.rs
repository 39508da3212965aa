//! The rules between request fields that JSON Schema can state, stated as keywords, so that a
//! request the schema admits is one the server does not reject for them (the rules it cannot
//! state stay in the descriptions, `exact::RULES`):
//!
//! - one base for a design: `design_id` and `preset` exclude each other
//!   (`schema::DesignSource::from_fields`);
//! - a sweep's speeds are a list or a range: `speeds_rpm` excludes `from_rpm`, `to_rpm` and
//!   `step_rpm` (`schema::SpeedSpec::from_parts`);
//! - `samples` belongs to surrogate mode: with `mode: "direct"` it is refused
//!   (`OptimizationRequestBody::direct_samples_error`);
//! - a stored design's id is what the store makes (`Uuid::now_v7().to_string()`: lower-case,
//!   hyphenated), so `""` or any other string never names one.
//!
//! The server reads a field given as `null` as left out, so "given" here means "not null".

use serde_json::{json, Map, Value};

use super::requests::request_components;

/// What `uuid::Uuid`'s `Display` writes: 8-4-4-4-12 lower-case hexadecimal digits.
pub(super) const ID_PATTERN: &str =
    "^[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}$";

/// The speed fields of a range, which a list excludes.
const RANGE_FIELDS: [&str; 3] = ["from_rpm", "to_rpm", "step_rpm"];

pub(super) fn state_rules(doc: &mut Value) {
    let requests = request_components(doc);
    let Some(schemas) = doc
        .pointer_mut("/components/schemas")
        .and_then(Value::as_object_mut)
    else {
        return;
    };
    for name in &requests {
        let Some(schema) = schemas.get_mut(name).and_then(Value::as_object_mut) else {
            continue;
        };
        let Some(props) = schema.get("properties").and_then(Value::as_object) else {
            continue;
        };
        let mut broken = Vec::new();
        if props.contains_key("design_id") && props.contains_key("preset") {
            broken.push(all_given(&[("design_id", "string"), ("preset", "string")]));
        }
        if props.contains_key("speeds_rpm") && RANGE_FIELDS.iter().all(|f| props.contains_key(*f)) {
            let mut both = all_given(&[("speeds_rpm", "array")]);
            let any_range: Vec<Value> = RANGE_FIELDS
                .iter()
                .map(|f| Value::Object(all_given(&[(f, "number")])))
                .collect();
            both.insert("anyOf".into(), Value::Array(any_range));
            broken.push(both);
        }
        if props.contains_key("samples") && props.contains_key("mode") {
            let mut direct = all_given(&[("samples", "integer")]);
            direct["required"] = json!(["samples", "mode"]);
            direct["properties"]["mode"] = json!({ "const": "direct" });
            broken.push(direct);
        }
        if let Some(id) = schema
            .get_mut("properties")
            .and_then(|p| p.get_mut("design_id"))
            .and_then(Value::as_object_mut)
        {
            id.insert("pattern".into(), json!(ID_PATTERN));
        }
        match broken.len() {
            0 => {}
            1 => {
                schema.insert("not".into(), Value::Object(broken.remove(0)));
            }
            _ => {
                schema.insert(
                    "not".into(),
                    json!({ "anyOf": broken.into_iter().map(Value::Object).collect::<Vec<_>>() }),
                );
            }
        }
    }
}

/// The schema of an object that gives each of `fields`, not null (a value of its type).
fn all_given(fields: &[(&str, &str)]) -> Map<String, Value> {
    let mut properties = Map::new();
    for (name, ty) in fields {
        properties.insert((*name).into(), json!({ "type": ty }));
    }
    let required: Vec<&str> = fields.iter().map(|(n, _)| *n).collect();
    let mut schema = Map::new();
    schema.insert("required".into(), json!(required));
    schema.insert("properties".into(), Value::Object(properties));
    schema
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The request components whose schema states each rule, as the document has them.
    fn stating(doc: &Value, needle: &str) -> Vec<String> {
        let mut names: Vec<String> = doc["components"]["schemas"]
            .as_object()
            .unwrap()
            .iter()
            .filter(|(_, s)| s.get("not").is_some_and(|n| n.to_string().contains(needle)))
            .map(|(n, _)| n.clone())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn every_request_with_two_bases_or_two_speed_forms_states_the_rule() {
        let doc = super::super::openapi();
        assert_eq!(
            stating(&doc, "\"preset\""),
            [
                "EvaluateRequest",
                "ExperimentBody",
                "MapRequestBody",
                "OptimizationRequestBody",
                "SweepRequest",
                "ToleranceStudyRequestBody"
            ]
        );
        assert_eq!(
            stating(&doc, "\"speeds_rpm\""),
            ["MapRequestBody", "SweepRequest", "ToleranceStudyRequestBody"]
        );
        assert_eq!(stating(&doc, "\"direct\""), ["OptimizationRequestBody"]);
    }
}
