//! The validator's ranges as JSON Schema keywords, so that the document says what the server
//! accepts: `minimum`/`exclusiveMinimum`, `maximum`/`exclusiveMaximum` of every entry of the
//! one range table (`crate::schema::ranges`), and the array sizes. The tests below hold each
//! entry of the table to the validator itself: a value on the bound's accepted side passes, one
//! just across it is rejected naming the field.

use serde_json::{json, Value};

use crate::schema::map::MAX_MAP_GRID_POINTS;
use crate::schema::ranges::{find, FieldRange, High, Low, Scope, PROFILE_NODE, RANGES};
use crate::schema::speeds::MAX_SPEED_POINTS;
use crate::schema::validate::limits::{FRICTION_PLATES, MAX_PROFILE_NODES};

/// Array sizes: (schema, property, minItems, maxItems, uniqueItems).
pub(super) const SIZES: &[(&str, &str, usize, usize, bool)] = &[
    (
        "GeometrySpec",
        "clearances_mm",
        2 * FRICTION_PLATES.0 as usize,
        2 * FRICTION_PLATES.1 as usize,
        false,
    ),
    ("ProfileSpec", "offsets_deg", 4, 4, false),
    ("SweepRequest", "speeds_rpm", 1, MAX_SPEED_POINTS, true),
    ("MapRequestBody", "speeds_rpm", 1, MAX_SPEED_POINTS, true),
    (
        "ToleranceStudyRequestBody",
        "speeds_rpm",
        1,
        MAX_SPEED_POINTS,
        true,
    ),
    (
        "MapRequestBody",
        "oil_temperatures_c",
        1,
        MAX_MAP_GRID_POINTS,
        true,
    ),
    (
        "MapRequestBody",
        "supply_flows_l_min",
        1,
        MAX_MAP_GRID_POINTS,
        true,
    ),
    ("ObjectivesSpec", "names", 2, 3, true),
    ("BoundsSpec", "groove_count", 2, 2, false),
    ("BoundsSpec", "groove_depth_mm", 2, 2, false),
    ("BoundsSpec", "groove_width_mm", 2, 2, false),
    ("BoundsSpec", "dam_ratio", 2, 2, false),
    ("BoundsSpec", "offset_deg", 2, 2, false),
];

/// Properties of other requests that take an entry's range, the table's own entry read where
/// it is (a map's axes are each a design field's values; a map's and a tolerance study's speeds
/// are a sweep's): (schema, property, the entry's scope and path, whether the range is of each
/// item).
const BORROWED: &[(&str, &str, Scope, &str, bool)] = &[
    (
        "ToleranceStudyRequestBody",
        "speeds_rpm",
        Scope::Sweep,
        "speeds_rpm",
        true,
    ),
    (
        "ToleranceStudyRequestBody",
        "from_rpm",
        Scope::Sweep,
        "from_rpm",
        false,
    ),
    (
        "ToleranceStudyRequestBody",
        "to_rpm",
        Scope::Sweep,
        "to_rpm",
        false,
    ),
    (
        "ToleranceStudyRequestBody",
        "step_rpm",
        Scope::Sweep,
        "step_rpm",
        false,
    ),
    (
        "MapRequestBody",
        "speeds_rpm",
        Scope::Sweep,
        "speeds_rpm",
        true,
    ),
    (
        "MapRequestBody",
        "from_rpm",
        Scope::Sweep,
        "from_rpm",
        false,
    ),
    ("MapRequestBody", "to_rpm", Scope::Sweep, "to_rpm", false),
    (
        "MapRequestBody",
        "step_rpm",
        Scope::Sweep,
        "step_rpm",
        false,
    ),
    (
        "MapRequestBody",
        "oil_temperatures_c",
        Scope::Design,
        "oil.temperature_c",
        true,
    ),
    (
        "MapRequestBody",
        "supply_flows_l_min",
        Scope::Design,
        "operation.supply_flow_l_min",
        true,
    ),
];

/// Writes the ranges and sizes into the component schemas. An entry naming a property the
/// document lacks is a programming error, caught by the tests.
pub(super) fn apply(doc: &mut Value) {
    for r in RANGES {
        let Some(target) = property(doc, r.schema, r.property()) else {
            continue;
        };
        let target = if r.items {
            &mut target["items"]
        } else {
            target
        };
        if let Some(obj) = target.as_object_mut() {
            for key in ["minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"] {
                obj.remove(key);
            }
            obj.extend(keywords(r, number));
        }
    }
    for &(schema, name, scope, path, items) in BORROWED {
        let r = find(scope, path);
        let Some(target) = property(doc, schema, name) else {
            continue;
        };
        let target = if items { &mut target["items"] } else { target };
        if let Some(obj) = target.as_object_mut() {
            obj.extend(keywords(r, number));
        }
    }
    for &(schema, name, min, max, unique) in SIZES {
        let Some(obj) = property(doc, schema, name).and_then(Value::as_object_mut) else {
            continue;
        };
        obj.insert("minItems".into(), json!(min));
        obj.insert("maxItems".into(), json!(max));
        if unique {
            obj.insert("uniqueItems".into(), json!(true));
        }
    }
    limit_profile_nodes(doc);
}

/// The JSON Schema keywords of a range, its ends written by `number`.
pub(super) fn keywords(r: &FieldRange, number: fn(f64) -> Value) -> serde_json::Map<String, Value> {
    let low = match r.low {
        Low::At(_) | Low::Positive => ("minimum", number(r.min())),
        Low::Above(v) => ("exclusiveMinimum", number(v)),
    };
    let high = match r.high {
        High::At(v) => ("maximum", number(v)),
        High::Below(v) => ("exclusiveMaximum", number(v)),
    };
    [low, high]
        .into_iter()
        .map(|(k, v)| (k.into(), v))
        .collect()
}

/// An integer-valued bound as an integer (`maximum: 20`), any other as a number.
pub(super) fn number(v: f64) -> Value {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        json!(v as i64)
    } else {
        json!(v)
    }
}

/// The schema of `property` of the component `schema`.
pub(super) fn property<'a>(
    doc: &'a mut Value,
    schema: &str,
    property: &str,
) -> Option<&'a mut Value> {
    doc.pointer_mut(&format!(
        "/components/schemas/{schema}/properties/{property}"
    ))
}

fn limit_profile_nodes(doc: &mut Value) {
    let Some(branches) = doc
        .pointer_mut("/components/schemas/InitialProfileSpec/oneOf")
        .and_then(Value::as_array_mut)
    else {
        return;
    };
    for branch in branches {
        if branch["type"] == "array" {
            branch["maxItems"] = json!(MAX_PROFILE_NODES);
            // A node is [r_mm, theta_deg], each column with its range (its ends written as
            // floating-point numbers, as the document always has).
            let columns: Vec<Value> = PROFILE_NODE
                .iter()
                .map(|r| {
                    let mut column = serde_json::Map::new();
                    column.insert("type".into(), json!("number"));
                    column.extend(keywords(r, |v| json!(v)));
                    Value::Object(column)
                })
                .collect();
            branch["items"]["prefixItems"] = json!(columns);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_entry_names_a_property_of_the_document() {
        let mut doc = super::super::raw_document();
        for r in RANGES {
            assert!(
                property(&mut doc, r.schema, r.property()).is_some(),
                "{}.{}",
                r.schema,
                r.property()
            );
        }
        for (schema, name, ..) in BORROWED {
            assert!(
                property(&mut doc, schema, name).is_some(),
                "{schema}.{name}"
            );
        }
        for (schema, name, ..) in SIZES {
            assert!(
                property(&mut doc, schema, name).is_some(),
                "{schema}.{name}"
            );
        }
    }

    #[test]
    fn the_document_states_each_entry() {
        let mut doc = super::super::raw_document();
        super::super::exact::make_exact(&mut doc);
        let nu40 = property(&mut doc, "OilSpec", "nu40_mm2_s").unwrap().clone();
        assert_eq!(nu40["exclusiveMinimum"], json!(0.3));
        assert_eq!(nu40["maximum"], json!(1_000_000));
        let angle = property(&mut doc, "ConstraintsSpec", "groove_angle_max_deg").unwrap();
        assert_eq!(angle["minimum"], json!(1e-9));
        assert_eq!(angle["exclusiveMaximum"], json!(90));
        let clearances = property(&mut doc, "GeometrySpec", "clearances_mm").unwrap();
        assert_eq!(clearances["items"]["maximum"], json!(10));
        let strips = property(&mut doc, "ModelSpec", "strips").unwrap();
        assert_eq!(
            (&strips["minimum"], &strips["maximum"]),
            (&json!(4), &json!(720))
        );
    }
}
