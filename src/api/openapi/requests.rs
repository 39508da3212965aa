//! Request schemas describe what a client may send, and nothing a client would send unasked:
//! no field a request body can carry has a `default`. A generated client (openapi-python-client)
//! fills every field that has a schema `default` and sends it, which silently overwrites the
//! stored design a partial one is laid over (issue 22: a calibrated `pump_coefficient` 0.0907
//! replaced by the documented 0.06). The default stays in the field's description
//! ("Default: 0.06.") and in the response schemas.
//!
//! Every component a request body reaches loses its defaults. One that a response reaches too
//! and that carries defaults (the design and its sections) is copied for the requests under a
//! `…Patch` name (`DesignSpec` → `DesignPatch`, as the service calls a design as sent), so the
//! responses, and the workbench that reads the defaults of `DesignSpec`, keep them.

use std::collections::{BTreeMap, BTreeSet};

use serde_json::{Map, Value};

const SCHEMA_REF: &str = "#/components/schemas/";

/// Splits and strips as the module says. A request component that the document lacks is
/// skipped (the tests hold the document to having them all).
pub(super) fn strip_request_defaults(doc: &mut Value) {
    let requests = request_components(doc);
    let responses = reachable(doc, response_refs(doc));
    let copies: BTreeMap<String, String> = carrying_defaults(doc, &requests)
        .into_iter()
        .filter(|name| responses.contains(name))
        .map(|name| {
            let copy = patch_name(&name);
            (name, copy)
        })
        .collect();
    if let Some(schemas) = doc
        .pointer_mut("/components/schemas")
        .and_then(Value::as_object_mut)
    {
        for name in &requests {
            let Some(mut schema) = schemas.get(name).cloned() else {
                continue;
            };
            retarget(&mut schema, &copies);
            strip_defaults(&mut schema);
            schemas.insert(copies.get(name).unwrap_or(name).clone(), schema);
        }
    }
    for body in request_body_schemas_mut(doc) {
        retarget(body, &copies);
        strip_defaults(body);
    }
}

/// The request copy of the component `name`: `DesignSpec` → `DesignPatch`.
fn patch_name(name: &str) -> String {
    format!("{}Patch", name.strip_suffix("Spec").unwrap_or(name))
}

/// The components that some request body reaches, through any number of references.
pub(super) fn request_components(doc: &Value) -> BTreeSet<String> {
    let mut roots = BTreeSet::new();
    for op in operations(doc) {
        if let Some(body) = op.get("requestBody") {
            refs_in(body, &mut roots);
        }
    }
    reachable(doc, roots)
}

fn response_refs(doc: &Value) -> BTreeSet<String> {
    let mut roots = BTreeSet::new();
    for op in operations(doc) {
        if let Some(responses) = op.get("responses") {
            refs_in(responses, &mut roots);
        }
    }
    roots
}

/// Every operation object of the document.
fn operations(doc: &Value) -> impl Iterator<Item = &Map<String, Value>> {
    doc.get("paths")
        .and_then(Value::as_object)
        .into_iter()
        .flat_map(|paths| paths.values())
        .filter_map(Value::as_object)
        .flat_map(|item| item.values())
        .filter_map(Value::as_object)
}

/// The schema of every request body's media type.
fn request_body_schemas_mut(doc: &mut Value) -> Vec<&mut Value> {
    let Some(paths) = doc.get_mut("paths").and_then(Value::as_object_mut) else {
        return vec![];
    };
    paths
        .values_mut()
        .filter_map(Value::as_object_mut)
        .flat_map(|item| item.values_mut())
        .filter_map(|op| op.pointer_mut("/requestBody/content"))
        .filter_map(Value::as_object_mut)
        .flat_map(|content| content.values_mut())
        .filter_map(|media| media.get_mut("schema"))
        .collect()
}

/// The names of the components `v` refers to directly.
fn refs_in(v: &Value, out: &mut BTreeSet<String>) {
    match v {
        Value::Object(map) => {
            for (key, child) in map {
                match (key.as_str(), child) {
                    ("$ref", Value::String(r)) => {
                        if let Some(name) = r.strip_prefix(SCHEMA_REF) {
                            out.insert(name.to_string());
                        }
                    }
                    _ => refs_in(child, out),
                }
            }
        }
        Value::Array(items) => items.iter().for_each(|i| refs_in(i, out)),
        _ => {}
    }
}

/// `roots` and every component they reach.
fn reachable(doc: &Value, roots: BTreeSet<String>) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut todo: Vec<String> = roots.into_iter().collect();
    while let Some(name) = todo.pop() {
        if !seen.insert(name.clone()) {
            continue;
        }
        if let Some(schema) = component(doc, &name) {
            let mut next = BTreeSet::new();
            refs_in(schema, &mut next);
            todo.extend(next.into_iter().filter(|n| !seen.contains(n)));
        }
    }
    seen
}

fn component<'a>(doc: &'a Value, name: &str) -> Option<&'a Value> {
    doc.pointer(&format!("/components/schemas/{name}"))
}

/// The components of `names` that hold a `default` themselves or refer to one that does.
fn carrying_defaults(doc: &Value, names: &BTreeSet<String>) -> BTreeSet<String> {
    let mut carrying: BTreeSet<String> = names
        .iter()
        .filter(|n| component(doc, n).is_some_and(has_default))
        .cloned()
        .collect();
    loop {
        let more: Vec<String> = names
            .iter()
            .filter(|n| !carrying.contains(*n))
            .filter(|n| {
                let mut refs = BTreeSet::new();
                if let Some(schema) = component(doc, n) {
                    refs_in(schema, &mut refs);
                }
                refs.iter().any(|r| carrying.contains(r))
            })
            .cloned()
            .collect();
        if more.is_empty() {
            return carrying;
        }
        carrying.extend(more);
    }
}

/// Calls `f` on every schema object of `schema` (itself, its properties, items, branches…),
/// never on the map of property names itself, so that a property called `default` is not
/// taken for the keyword.
fn each_schema_mut(schema: &mut Value, f: &mut impl FnMut(&mut Map<String, Value>)) {
    match schema {
        Value::Object(map) => {
            f(map);
            for (key, child) in map.iter_mut() {
                match (key.as_str(), child) {
                    ("properties" | "patternProperties" | "$defs", Value::Object(props)) => {
                        for prop in props.values_mut() {
                            each_schema_mut(prop, f);
                        }
                    }
                    ("default" | "enum" | "const" | "examples" | "example", _) => {}
                    (_, child) => each_schema_mut(child, f),
                }
            }
        }
        Value::Array(items) => items.iter_mut().for_each(|i| each_schema_mut(i, f)),
        _ => {}
    }
}

fn has_default(schema: &Value) -> bool {
    let mut found = false;
    each_schema_mut(&mut schema.clone(), &mut |map| {
        found |= map.contains_key("default");
    });
    found
}

/// Points every reference to a copied component at its copy.
fn retarget(schema: &mut Value, copies: &BTreeMap<String, String>) {
    each_schema_mut(schema, &mut |map| {
        let Some(Value::String(r)) = map.get_mut("$ref") else {
            return;
        };
        if let Some(copy) = r.strip_prefix(SCHEMA_REF).and_then(|n| copies.get(n)) {
            *r = format!("{SCHEMA_REF}{copy}");
        }
    });
}

/// Removes every `default`, saying it in the description unless the description already
/// speaks of the default (or the default is `null`, which is what leaving the field out is).
fn strip_defaults(schema: &mut Value) {
    each_schema_mut(schema, &mut |map| {
        let Some(default) = map.remove("default") else {
            return;
        };
        if default.is_null() {
            return;
        }
        let described = map.get("description").and_then(Value::as_str).unwrap_or("");
        if described.to_lowercase().contains("default") {
            return;
        }
        let sentence = format!("Default: {}.", show(&default));
        let text = match described.trim_end() {
            "" => sentence,
            d if d.ends_with('.') => format!("{d} {sentence}"),
            d => format!("{d}. {sentence}"),
        };
        map.insert("description".into(), Value::String(text));
    });
}

/// A default as a reader writes it: `0.06`, `2000`, `[0, 0, 0, 0]`, `` `auto` ``.
fn show(v: &Value) -> String {
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(x) if x.fract() == 0.0 && x.abs() < 1e15 => format!("{}", x as i64),
            _ => n.to_string(),
        },
        Value::String(s) => format!("`{s}`"),
        Value::Array(items) => {
            let parts: Vec<String> = items.iter().map(show).collect();
            format!("[{}]", parts.join(", "))
        }
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// A request and a response that share `Shared`, which refers to `Leaf`; `Only` is the
    /// request's alone.
    fn toy() -> Value {
        json!({
            "paths": {"/x": {
                "post": {
                    "requestBody": {"content": {"application/json": {"schema": {"$ref": "#/components/schemas/Body"}}}},
                    "responses": {"200": {"content": {"application/json": {"schema": {"$ref": "#/components/schemas/Shared"}}}}}
                },
                "get": {"responses": {"200": {"content": {"application/json": {"schema": {"$ref": "#/components/schemas/Plain"}}}}}}
            }},
            "components": {"schemas": {
                "Body": {"type": "object", "properties": {
                    "shared": {"$ref": "#/components/schemas/SharedSpec"},
                    "only": {"$ref": "#/components/schemas/Only"},
                    "plain": {"$ref": "#/components/schemas/Plain"}
                }},
                "Shared": {"$ref": "#/components/schemas/SharedSpec"},
                "SharedSpec": {"type": "object", "properties": {"leaf": {"$ref": "#/components/schemas/Leaf"}}},
                "Leaf": {"type": "object", "properties": {
                    "k": {"type": "number", "default": 0.06, "description": "A coefficient"},
                    "default": {"type": "string", "description": "A field called default"}
                }},
                "Only": {"type": "object", "properties": {
                    "n": {"type": "integer", "default": 100, "description": "Samples, default 100."},
                    "z": {"type": ["number", "null"], "default": null}
                }},
                "Plain": {"type": "string", "enum": ["a", "b"]}
            }}
        })
    }

    #[test]
    fn a_shared_component_with_defaults_is_copied_for_requests() {
        let mut doc = toy();
        strip_request_defaults(&mut doc);
        let s = &doc["components"]["schemas"];
        // The responses keep the component and its default.
        assert_eq!(s["Leaf"]["properties"]["k"]["default"], 0.06);
        assert_eq!(
            s["SharedSpec"]["properties"]["leaf"]["$ref"],
            "#/components/schemas/Leaf"
        );
        // The request refers to copies without defaults, the default in the description.
        assert_eq!(
            s["Body"]["properties"]["shared"]["$ref"],
            "#/components/schemas/SharedPatch"
        );
        assert_eq!(
            s["SharedPatch"]["properties"]["leaf"]["$ref"],
            "#/components/schemas/LeafPatch"
        );
        let k = &s["LeafPatch"]["properties"]["k"];
        assert_eq!(k.get("default"), None);
        assert_eq!(k["description"], "A coefficient. Default: 0.06.");
        // A property named `default` is a property, not the keyword.
        assert_eq!(
            s["LeafPatch"]["properties"]["default"]["type"],
            json!("string")
        );
        // A request-only component is stripped in place; a described default is not repeated;
        // a component without defaults is shared as it is.
        assert_eq!(
            s["Only"]["properties"]["n"],
            json!({"type": "integer", "description": "Samples, default 100."})
        );
        assert_eq!(s["Only"]["properties"]["z"].get("default"), None);
        assert_eq!(
            s["Body"]["properties"]["plain"]["$ref"],
            "#/components/schemas/Plain"
        );
        assert!(s.get("PlainPatch").is_none() && s.get("OnlyPatch").is_none());
    }

    #[test]
    fn no_schema_a_request_reaches_has_a_default() {
        let doc = super::super::openapi();
        let requests = request_components(&doc);
        assert!(requests.contains("DesignPatch"), "{requests:?}");
        assert!(!requests.contains("DesignSpec"), "{requests:?}");
        for name in &requests {
            assert!(
                !has_default(component(&doc, name).unwrap()),
                "{name} has a default"
            );
        }
        let mut bodies = doc.clone();
        for body in request_body_schemas_mut(&mut bodies) {
            assert!(!has_default(body), "{body}");
        }
        // The responses' design keeps its defaults (the workbench reads them there).
        assert_eq!(
            doc.pointer("/components/schemas/ModelSpec/properties/pump_coefficient/default"),
            Some(&json!(0.06))
        );
        assert_eq!(
            doc.pointer("/components/schemas/ModelPatch/properties/pump_coefficient/description"),
            Some(&json!(
                "Calibration c_pump of the narrow-groove pumping term. Default: 0.06."
            ))
        );
    }

    #[test]
    fn no_copy_takes_the_name_of_a_generated_component() {
        let raw = super::super::raw_document();
        let names = raw["components"]["schemas"].as_object().unwrap();
        for name in names.keys() {
            assert!(
                !names.contains_key(&patch_name(name)),
                "{name}'s copy would replace {}",
                patch_name(name)
            );
        }
    }
}
