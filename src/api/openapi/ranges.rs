//! The validator's ranges as JSON Schema keywords, so that the document says what the server
//! accepts: `minimum`/`exclusiveMinimum`, `maximum`/`exclusiveMaximum` and array sizes of every
//! field the validator (`crate::schema::validate`) bounds. The tests below hold each entry to
//! the validator itself: a value on the bound's accepted side passes, one just across it is
//! rejected naming the field.

use serde_json::{json, Value};

use crate::schema::optimization::{MAX_GENERATIONS, MAX_ISLANDS, MAX_POPULATION, MAX_SAMPLES};
use crate::schema::speeds::MAX_SPEED_POINTS;
use crate::schema::validate::limits::{
    FRICTION_PLATES, MAX_CLEARANCE_MM, MAX_DAM_RATIO, MAX_PROFILE_NODES, MAX_RADIUS_MM,
    MAX_SPEED_RPM, MIN_RADIUS_MM, MIN_SUPPLY_FLOW_L_MIN, POSITIVE_FLOOR,
};

/// One end of a range: included (`At`) or excluded (`Above`/`Below`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Low {
    At(f64),
    Above(f64),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum High {
    At(f64),
    Below(f64),
}

/// The range of one property of a component schema (`items`: of each item of an array).
#[derive(Debug, Clone, Copy)]
pub(super) struct Range {
    pub schema: &'static str,
    pub property: &'static str,
    pub items: bool,
    pub low: Low,
    pub high: High,
}

const fn range(schema: &'static str, property: &'static str, low: Low, high: High) -> Range {
    Range {
        schema,
        property,
        items: false,
        low,
        high,
    }
}

const fn items(schema: &'static str, property: &'static str, low: Low, high: High) -> Range {
    Range {
        schema,
        property,
        items: true,
        low,
        high,
    }
}

use High::{At as Max, Below};
use Low::{Above, At as Min};

/// Every numeric range of the request schemas.
pub(super) const RANGES: &[Range] = &[
    range(
        "GeometrySpec",
        "inner_radius_mm",
        Min(MIN_RADIUS_MM),
        Max(MAX_RADIUS_MM),
    ),
    range(
        "GeometrySpec",
        "outer_radius_mm",
        Min(MIN_RADIUS_MM),
        Max(MAX_RADIUS_MM),
    ),
    range(
        "GeometrySpec",
        "clearance_mm",
        Min(POSITIVE_FLOOR),
        Max(MAX_CLEARANCE_MM),
    ),
    items(
        "GeometrySpec",
        "clearances_mm",
        Min(POSITIVE_FLOOR),
        Max(MAX_CLEARANCE_MM),
    ),
    range(
        "GeometrySpec",
        "plate_thickness_mm",
        Min(POSITIVE_FLOOR),
        Max(1000.0),
    ),
    range(
        "GeometrySpec",
        "plate_density_kg_m3",
        Min(POSITIVE_FLOOR),
        Max(50_000.0),
    ),
    range("GroovesSpec", "depth_mm", Min(POSITIVE_FLOOR), Max(100.0)),
    range("GroovesSpec", "width_mm", Min(POSITIVE_FLOOR), Max(1000.0)),
    range("GroovesSpec", "dam_ratio", Min(0.0), Max(MAX_DAM_RATIO)),
    items("ProfileSpec", "offsets_deg", Min(-180.0), Max(180.0)),
    range("OilSpec", "temperature_c", Min(-60.0), Max(400.0)),
    range("OilSpec", "nu40_mm2_s", Above(0.3), Max(1e6)),
    range("OilSpec", "nu100_mm2_s", Above(0.3), Max(1e6)),
    range(
        "OilSpec",
        "density15_kg_m3",
        Min(POSITIVE_FLOOR),
        Max(5000.0),
    ),
    range("OilSpec", "viscosity_pa_s", Min(POSITIVE_FLOOR), Max(1e3)),
    range("OilSpec", "density_kg_m3", Min(POSITIVE_FLOOR), Max(5000.0)),
    range("OilSpec", "surface_tension_n_m", Min(0.0), Max(10.0)),
    range("OilSpec", "contact_angle_deg", Min(0.0), Max(180.0)),
    range(
        "OilSpec",
        "air_viscosity_pa_s",
        Min(POSITIVE_FLOOR),
        Max(1.0),
    ),
    range(
        "OperationSpec",
        "supply_flow_l_min",
        Min(MIN_SUPPLY_FLOW_L_MIN),
        Max(1e4),
    ),
    range(
        "OperationSpec",
        "steel_speed_rpm",
        Min(-MAX_SPEED_RPM),
        Max(MAX_SPEED_RPM),
    ),
    range("DynamicsSpec", "wobble_mrad", Min(0.0), Max(1000.0)),
    range("DynamicsSpec", "axial_force_n", Min(0.0), Max(1e7)),
    range(
        "DynamicsSpec",
        "axial_order",
        Min(POSITIVE_FLOOR),
        Max(100.0),
    ),
    range(
        "DynamicsSpec",
        "contact_stiffness_n_m",
        Min(POSITIVE_FLOOR),
        Max(1e13),
    ),
    range("DynamicsSpec", "contact_damping_n_s_m", Min(0.0), Max(1e10)),
    range("DynamicsSpec", "friction_coefficient", Min(0.0), Max(10.0)),
    range("ModelSpec", "pump_coefficient", Min(0.0), Max(100.0)),
    range(
        "ModelSpec",
        "low_speed_max_rpm",
        Min(10.0),
        Max(MAX_SPEED_RPM),
    ),
    range(
        "EvaluateRequest",
        "speed_rpm",
        Min(POSITIVE_FLOOR),
        Max(MAX_SPEED_RPM),
    ),
    range(
        "SweepRequest",
        "from_rpm",
        Min(POSITIVE_FLOOR),
        Max(MAX_SPEED_RPM),
    ),
    range(
        "SweepRequest",
        "to_rpm",
        Min(POSITIVE_FLOOR),
        Max(MAX_SPEED_RPM),
    ),
    range(
        "SweepRequest",
        "step_rpm",
        Min(POSITIVE_FLOOR),
        Max(MAX_SPEED_RPM),
    ),
    items(
        "SweepRequest",
        "speeds_rpm",
        Min(POSITIVE_FLOOR),
        Max(MAX_SPEED_RPM),
    ),
    range("ConstraintsSpec", "contact_area_min", Min(0.0), Max(1.0)),
    range("ConstraintsSpec", "contact_area_max", Min(0.0), Max(1.0)),
    range(
        "ConstraintsSpec",
        "groove_fraction_max",
        Min(POSITIVE_FLOOR),
        Max(1.0),
    ),
    range(
        "ConstraintsSpec",
        "groove_angle_max_deg",
        Min(POSITIVE_FLOOR),
        Below(90.0),
    ),
    range(
        "ObjectivesSpec",
        "low_speed_max_rpm",
        Min(10.0),
        Max(20_000.0),
    ),
    range("ObjectivesSpec", "max_rpm", Min(100.0), Max(20_000.0)),
    range("IslandsSpec", "islands", Min(1.0), Max(MAX_ISLANDS as f64)),
    range(
        "IslandsSpec",
        "migration_interval",
        Min(1.0),
        Max(u32::MAX as f64),
    ),
    range("IslandsSpec", "migration_rate", Min(0.0), Max(1.0)),
    range(
        "OptimizationRequestBody",
        "samples",
        Min(10.0),
        Max(MAX_SAMPLES as f64),
    ),
    range(
        "OptimizationRequestBody",
        "population",
        Min(4.0),
        Max(MAX_POPULATION as f64),
    ),
    range(
        "OptimizationRequestBody",
        "generations",
        Min(1.0),
        Max(MAX_GENERATIONS as f64),
    ),
];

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
    ("ObjectivesSpec", "names", 2, 3, true),
    ("BoundsSpec", "groove_count", 2, 2, false),
    ("BoundsSpec", "groove_depth_mm", 2, 2, false),
    ("BoundsSpec", "groove_width_mm", 2, 2, false),
    ("BoundsSpec", "dam_ratio", 2, 2, false),
    ("BoundsSpec", "offset_deg", 2, 2, false),
];

/// The general-curve branch of the initial profile: at most this many nodes.
pub(super) const PROFILE_NODES: usize = MAX_PROFILE_NODES;

/// Writes the ranges and sizes into the component schemas. An entry naming a property the
/// document lacks is a programming error, caught by the tests.
pub(super) fn apply(doc: &mut Value) {
    for r in RANGES {
        let Some(target) = property(doc, r.schema, r.property) else {
            continue;
        };
        let target = if r.items {
            &mut target["items"]
        } else {
            target
        };
        let Some(obj) = target.as_object_mut() else {
            continue;
        };
        for key in ["minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"] {
            obj.remove(key);
        }
        match r.low {
            Low::At(v) => obj.insert("minimum".into(), number(v)),
            Low::Above(v) => obj.insert("exclusiveMinimum".into(), number(v)),
        };
        match r.high {
            High::At(v) => obj.insert("maximum".into(), number(v)),
            High::Below(v) => obj.insert("exclusiveMaximum".into(), number(v)),
        };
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

/// An integer-valued bound as an integer (`maximum: 20`), any other as a number.
fn number(v: f64) -> Value {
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
            branch["maxItems"] = json!(PROFILE_NODES);
            // A node is [r_mm, theta_deg]: a positive radius and an angle, as the validator
            // checks them.
            branch["items"]["prefixItems"] = json!([
                {"type": "number", "minimum": POSITIVE_FLOOR, "maximum": MAX_RADIUS_MM},
                {"type": "number", "minimum": -36_000.0, "maximum": 36_000.0},
            ]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::{DesignSpec, OptimizationRequestBody, SpeedSpec};

    /// The JSON path in a design of a design component's property.
    fn design_path(schema: &str, property: &str) -> Option<String> {
        let section = match schema {
            "GeometrySpec" => "geometry",
            "GroovesSpec" => "grooves",
            "ProfileSpec" => "grooves.profile",
            "OilSpec" => "oil",
            "OperationSpec" => "operation",
            "DynamicsSpec" => "dynamics",
            "ModelSpec" => "model",
            _ => return None,
        };
        Some(format!("{section}.{property}"))
    }

    /// The errors of the reference design with `path` set to `value` (every item, for an
    /// array of four offsets or a list of clearances).
    fn design_errors(path: &str, value: f64, items: bool) -> Vec<String> {
        let mut design = serde_json::to_value(DesignSpec::default()).unwrap();
        let pointer = format!("/{}", path.replace('.', "/"));
        // Four items: the offsets, or the clearances of the reference design's 2 × 2 gaps.
        let v = if items {
            json!(vec![value; 4])
        } else {
            json!(value)
        };
        match design.pointer_mut(&pointer) {
            Some(slot) => *slot = v,
            None => {
                let (parent, name) = pointer.rsplit_once('/').unwrap();
                design.pointer_mut(parent).unwrap()[name] = v;
            }
        }
        let design: DesignSpec = serde_json::from_value(design).unwrap();
        match design.validate() {
            Ok(()) => vec![],
            Err(errors) => errors.into_iter().map(|e| e.field).collect(),
        }
    }

    /// A value just across `bound` on the rejected side, and the bound or a value just inside.
    fn probes(low: Low, high: High) -> [(f64, bool); 4] {
        let step = |v: f64| (v.abs() * 1e-9).max(1e-9);
        let (low_in, low_out) = match low {
            Low::At(v) => (v, v - step(v)),
            Low::Above(v) => (v + step(v), v),
        };
        let (high_in, high_out) = match high {
            High::At(v) => (v, v + step(v)),
            High::Below(v) => (v - step(v), v),
        };
        [
            (low_in, true),
            (low_out, false),
            (high_in, true),
            (high_out, false),
        ]
    }

    #[test]
    fn the_design_ranges_are_the_validators() {
        let mut checked = 0;
        for r in RANGES {
            let Some(path) = design_path(r.schema, r.property) else {
                continue;
            };
            for (value, accepted) in probes(r.low, r.high) {
                let errors = design_errors(&path, value, r.items);
                // Cross-field rules may reject a value the range allows (nu100 < nu40, the
                // oil grade at the temperature, the groove fitting): only the field itself
                // being named or not is compared, and only for values the range decides.
                let named = errors.iter().any(|f| f.starts_with(&path));
                if accepted {
                    assert!(
                        !named || cross_field(&path),
                        "{path} = {value} is in the range but rejected: {errors:?}"
                    );
                } else {
                    assert!(
                        named,
                        "{path} = {value} is out of range but accepted: {errors:?}"
                    );
                }
                checked += 1;
            }
        }
        assert!(checked >= 4 * 25, "{checked}");
    }

    /// Fields whose in-range extremes break a rule between fields of the reference design.
    fn cross_field(path: &str) -> bool {
        matches!(
            path,
            "oil.nu100_mm2_s"
                | "oil.nu40_mm2_s"
                | "geometry.inner_radius_mm"
                | "geometry.outer_radius_mm"
                | "grooves.width_mm"
                | "geometry.clearances_mm"
        )
    }

    #[test]
    fn the_speed_ranges_are_the_validators() {
        for name in ["from_rpm", "to_rpm", "step_rpm"] {
            let r = RANGES
                .iter()
                .find(|r| r.schema == "SweepRequest" && r.property == name)
                .unwrap();
            for (value, accepted) in probes(r.low, r.high) {
                let field = |n: &str| (n == name).then_some(value);
                // The other two at values that make any probe a valid one-point range.
                let (from, to, step) = match name {
                    "from_rpm" => (field("from_rpm"), Some(MAX_SPEED_RPM), Some(MAX_SPEED_RPM)),
                    "to_rpm" => (
                        Some(value.clamp(1e-9, 1.0)),
                        field("to_rpm"),
                        Some(MAX_SPEED_RPM),
                    ),
                    _ => (Some(1.0), Some(1.0), field("step_rpm")),
                };
                let result = SpeedSpec::from_parts(from, to, step, None);
                let named = result
                    .as_ref()
                    .err()
                    .is_some_and(|e| e.iter().any(|f| f.field == name));
                assert_eq!(!named, accepted, "{name} = {value}: {result:?}");
            }
        }
    }

    #[test]
    fn the_optimisation_ranges_are_the_validators() {
        for r in RANGES {
            let prefix = match r.schema {
                "ConstraintsSpec" => "constraints",
                "ObjectivesSpec" => "objectives",
                "IslandsSpec" => "islands",
                "OptimizationRequestBody" => "",
                _ => continue,
            };
            for (value, accepted) in probes(r.low, r.high) {
                let integer = matches!(
                    r.property,
                    "islands" | "migration_interval" | "samples" | "population" | "generations"
                );
                if integer && value.fract() != 0.0 {
                    continue;
                }
                let v = if integer {
                    json!(value as u64)
                } else {
                    json!(value)
                };
                let body = if prefix.is_empty() {
                    json!({ r.property: v, "population": if r.property == "population" { v.clone() } else { json!(10) }, "generations": if r.property == "generations" { v.clone() } else { json!(10) } })
                } else {
                    json!({ prefix: { r.property: v } })
                };
                let Ok(body) = serde_json::from_value::<OptimizationRequestBody>(body) else {
                    assert!(
                        !accepted,
                        "{}.{} = {value} does not parse",
                        prefix, r.property
                    );
                    continue;
                };
                let field = if prefix.is_empty() {
                    r.property.to_string()
                } else {
                    format!("{prefix}.{}", r.property)
                };
                let named = body.settings().validate().iter().any(|e| e.field == field);
                let cross = matches!(r.property, "contact_area_min" | "contact_area_max");
                assert!(
                    named != accepted || (cross && named),
                    "{field} = {value}: accepted {accepted}, named {named}"
                );
            }
        }
    }

    #[test]
    fn every_entry_names_a_property_of_the_document() {
        let mut doc = super::super::raw_document();
        for r in RANGES {
            assert!(
                property(&mut doc, r.schema, r.property).is_some(),
                "{}.{}",
                r.schema,
                r.property
            );
        }
        for (schema, name, ..) in SIZES {
            assert!(
                property(&mut doc, schema, name).is_some(),
                "{schema}.{name}"
            );
        }
    }
}
