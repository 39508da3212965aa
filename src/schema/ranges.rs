//! The one table of the ranges users meet: every bounded number of a request, with its path,
//! its ends and its unit. The validator ([`super::validate`]) checks each field against its
//! entry and the OpenAPI document (`api::openapi::ranges`) states the same entries as JSON
//! Schema keywords, so a range is written here and nowhere else. Other job kinds read it too: a
//! tolerance study truncates its input distributions to these ranges, so that every sampled
//! design is one the validator accepts.

use super::optimization::{MAX_GENERATIONS, MAX_ISLANDS, MAX_POPULATION, MAX_SAMPLES};
use super::validate::limits::{
    FRICTION_PLATES, GROOVE_COUNT, MAX_CLEARANCE_MM, MAX_DAM_RATIO, MAX_RADIUS_MM, MAX_SPEED_RPM,
    MIN_RADIUS_MM, MIN_SUPPLY_FLOW_L_MIN, POSITIVE_FLOOR, RADIAL_NODES, REVOLUTIONS, STRIPS,
};

/// The lower end of a range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Low {
    /// At least this value.
    At(f64),
    /// Greater than this value.
    Above(f64),
    /// Positive: at least [`POSITIVE_FLOOR`] (a smaller positive value is 0 once converted to
    /// SI, which the engine cannot run).
    Positive,
}

/// The upper end of a range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum High {
    /// At most this value.
    At(f64),
    /// Less than this value.
    Below(f64),
}

/// The request a field belongs to, which says what its path is relative to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// A design field; the path is relative to the design (`geometry.clearance_mm`), which a
    /// request nests under `design`.
    Design,
    /// A field of a sweep request (`from_rpm`).
    Sweep,
    /// A field of an evaluation request (`speed_rpm`).
    Evaluate,
    /// A setting of an optimisation request (`population`, `constraints.contact_area_min`).
    Optimization,
}

/// A field's unit as messages name it, and the units a value 1000× too large or too small was
/// most likely given in (µm or m for a millimetre field).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unit {
    pub symbol: &'static str,
    /// The unit 1000× smaller (a value 1000× too large was probably given in it).
    pub milli: Option<&'static str>,
    /// The unit 1000× larger (a value 1000× too small was probably given in it).
    pub kilo: Option<&'static str>,
}

const fn unit(symbol: &'static str) -> Unit {
    Unit {
        symbol,
        milli: None,
        kilo: None,
    }
}

pub const MM: Unit = Unit {
    symbol: "mm",
    milli: Some("µm"),
    kilo: Some("m"),
};
pub const PA_S: Unit = Unit {
    symbol: "Pa·s",
    milli: Some("mPa·s"),
    kilo: None,
};
pub const KG_M3: Unit = unit("kg/m³");
pub const DEG_C: Unit = unit("°C");
pub const DEG: Unit = unit("°");
pub const MM2_S: Unit = unit("mm²/s");
pub const N_M: Unit = unit("N/m");
pub const L_MIN: Unit = unit("L/min");
pub const RPM: Unit = unit("rpm");
pub const MRAD: Unit = unit("mrad");
pub const NEWTON: Unit = unit("N");
pub const N_S_M: Unit = unit("N·s/m");
/// A pure number (a ratio, an order, a coefficient).
pub const RATIO: Unit = unit("(dimensionless)");
/// A count (grooves, nodes, generations).
pub const COUNT: Unit = unit("(count)");

/// The range of one field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldRange {
    pub scope: Scope,
    /// The field's path as errors name it, relative to the request of `scope`; for a list
    /// (`items`), the list's path (each item is `path[i]`).
    pub path: &'static str,
    /// The OpenAPI component schema whose property the field is.
    pub schema: &'static str,
    /// The range is of each item of a list.
    pub items: bool,
    /// A whole number.
    pub integer: bool,
    pub low: Low,
    pub high: High,
    pub unit: Unit,
}

impl FieldRange {
    /// The property's name in its component schema: the last part of the path.
    pub fn property(&self) -> &'static str {
        self.path.rsplit('.').next().unwrap_or(self.path)
    }

    /// The smallest accepted value, or for [`Low::Above`] the excluded end.
    pub const fn min(&self) -> f64 {
        match self.low {
            Low::At(v) | Low::Above(v) => v,
            Low::Positive => POSITIVE_FLOOR,
        }
    }

    /// The largest accepted value, or for [`High::Below`] the excluded end.
    pub const fn max(&self) -> f64 {
        match self.high {
            High::At(v) | High::Below(v) => v,
        }
    }

    /// Whether `v` is in the range (a NaN is not).
    pub fn contains(&self, v: f64) -> bool {
        let low = match self.low {
            Low::At(m) => v >= m,
            Low::Above(m) => v > m,
            Low::Positive => v >= POSITIVE_FLOOR,
        };
        let high = match self.high {
            High::At(m) => v <= m,
            High::Below(m) => v < m,
        };
        low && high
    }
}

use High::{At as Max, Below};
use Low::{Above, At as Min, Positive};

const fn entry(
    scope: Scope,
    schema: &'static str,
    path: &'static str,
    low: Low,
    high: High,
    unit: Unit,
) -> FieldRange {
    FieldRange {
        scope,
        path,
        schema,
        items: false,
        integer: false,
        low,
        high,
        unit,
    }
}

const fn design(
    schema: &'static str,
    path: &'static str,
    low: Low,
    high: High,
    u: Unit,
) -> FieldRange {
    entry(Scope::Design, schema, path, low, high, u)
}

/// A list each of whose items has the range.
const fn each(r: FieldRange) -> FieldRange {
    FieldRange { items: true, ..r }
}

/// A count from `lo` to `hi`.
const fn count(
    scope: Scope,
    schema: &'static str,
    path: &'static str,
    (lo, hi): (u32, u32),
) -> FieldRange {
    FieldRange {
        integer: true,
        ..entry(scope, schema, path, Min(lo as f64), Max(hi as f64), COUNT)
    }
}

const fn optimization(
    schema: &'static str,
    path: &'static str,
    low: Low,
    high: High,
    u: Unit,
) -> FieldRange {
    entry(Scope::Optimization, schema, path, low, high, u)
}

/// Every range of the requests.
pub const RANGES: &[FieldRange] = &[
    design(
        "GeometrySpec",
        "geometry.inner_radius_mm",
        Min(MIN_RADIUS_MM),
        Max(MAX_RADIUS_MM),
        MM,
    ),
    design(
        "GeometrySpec",
        "geometry.outer_radius_mm",
        Min(MIN_RADIUS_MM),
        Max(MAX_RADIUS_MM),
        MM,
    ),
    count(
        Scope::Design,
        "GeometrySpec",
        "geometry.friction_plates",
        FRICTION_PLATES,
    ),
    design(
        "GeometrySpec",
        "geometry.clearance_mm",
        Positive,
        Max(MAX_CLEARANCE_MM),
        MM,
    ),
    each(design(
        "GeometrySpec",
        "geometry.clearances_mm",
        Positive,
        Max(MAX_CLEARANCE_MM),
        MM,
    )),
    design(
        "GeometrySpec",
        "geometry.plate_thickness_mm",
        Positive,
        Max(1000.0),
        MM,
    ),
    design(
        "GeometrySpec",
        "geometry.plate_density_kg_m3",
        Positive,
        Max(50_000.0),
        KG_M3,
    ),
    count(Scope::Design, "GroovesSpec", "grooves.count", GROOVE_COUNT),
    design("GroovesSpec", "grooves.depth_mm", Positive, Max(100.0), MM),
    design("GroovesSpec", "grooves.width_mm", Positive, Max(1000.0), MM),
    // At most 0.95: the groove's profile nodes must stay apart in r (docs/model.md §2).
    design(
        "GroovesSpec",
        "grooves.dam_ratio",
        Min(0.0),
        Max(MAX_DAM_RATIO),
        RATIO,
    ),
    each(design(
        "ProfileSpec",
        "grooves.profile.offsets_deg",
        Min(-180.0),
        Max(180.0),
        DEG,
    )),
    design(
        "OilSpec",
        "oil.temperature_c",
        Min(-60.0),
        Max(400.0),
        DEG_C,
    ),
    // Walther's log10(log10(ν + 0.7)) needs ν + 0.7 > 1.
    design("OilSpec", "oil.nu40_mm2_s", Above(0.3), Max(1e6), MM2_S),
    design("OilSpec", "oil.nu100_mm2_s", Above(0.3), Max(1e6), MM2_S),
    design(
        "OilSpec",
        "oil.density15_kg_m3",
        Positive,
        Max(5000.0),
        KG_M3,
    ),
    design("OilSpec", "oil.viscosity_pa_s", Positive, Max(1e3), PA_S),
    design("OilSpec", "oil.density_kg_m3", Positive, Max(5000.0), KG_M3),
    design(
        "OilSpec",
        "oil.surface_tension_n_m",
        Min(0.0),
        Max(10.0),
        N_M,
    ),
    design(
        "OilSpec",
        "oil.contact_angle_deg",
        Min(0.0),
        Max(180.0),
        DEG,
    ),
    design(
        "OilSpec",
        "oil.air_viscosity_pa_s",
        Positive,
        Max(1.0),
        PA_S,
    ),
    design(
        "OperationSpec",
        "operation.supply_flow_l_min",
        Min(MIN_SUPPLY_FLOW_L_MIN),
        Max(1e4),
        L_MIN,
    ),
    design(
        "OperationSpec",
        "operation.steel_speed_rpm",
        Min(-MAX_SPEED_RPM),
        Max(MAX_SPEED_RPM),
        RPM,
    ),
    design(
        "DynamicsSpec",
        "dynamics.wobble_mrad",
        Min(0.0),
        Max(1000.0),
        MRAD,
    ),
    design(
        "DynamicsSpec",
        "dynamics.axial_force_n",
        Min(0.0),
        Max(1e7),
        NEWTON,
    ),
    design(
        "DynamicsSpec",
        "dynamics.axial_order",
        Positive,
        Max(100.0),
        RATIO,
    ),
    design(
        "DynamicsSpec",
        "dynamics.contact_stiffness_n_m",
        Positive,
        Max(1e13),
        N_M,
    ),
    design(
        "DynamicsSpec",
        "dynamics.contact_damping_n_s_m",
        Min(0.0),
        Max(1e10),
        N_S_M,
    ),
    design(
        "DynamicsSpec",
        "dynamics.friction_coefficient",
        Min(0.0),
        Max(10.0),
        RATIO,
    ),
    design(
        "ModelSpec",
        "model.pump_coefficient",
        Min(0.0),
        Max(100.0),
        RATIO,
    ),
    count(
        Scope::Design,
        "ModelSpec",
        "model.radial_nodes",
        RADIAL_NODES,
    ),
    count(Scope::Design, "ModelSpec", "model.strips", STRIPS),
    count(Scope::Design, "ModelSpec", "model.revolutions", REVOLUTIONS),
    design(
        "ModelSpec",
        "model.low_speed_max_rpm",
        Min(10.0),
        Max(MAX_SPEED_RPM),
        RPM,
    ),
    entry(
        Scope::Evaluate,
        "EvaluateRequest",
        "speed_rpm",
        Positive,
        Max(MAX_SPEED_RPM),
        RPM,
    ),
    entry(
        Scope::Sweep,
        "SweepRequest",
        "from_rpm",
        Positive,
        Max(MAX_SPEED_RPM),
        RPM,
    ),
    entry(
        Scope::Sweep,
        "SweepRequest",
        "to_rpm",
        Positive,
        Max(MAX_SPEED_RPM),
        RPM,
    ),
    entry(
        Scope::Sweep,
        "SweepRequest",
        "step_rpm",
        Positive,
        Max(MAX_SPEED_RPM),
        RPM,
    ),
    each(entry(
        Scope::Sweep,
        "SweepRequest",
        "speeds_rpm",
        Positive,
        Max(MAX_SPEED_RPM),
        RPM,
    )),
    optimization(
        "ConstraintsSpec",
        "constraints.contact_area_min",
        Min(0.0),
        Max(1.0),
        RATIO,
    ),
    optimization(
        "ConstraintsSpec",
        "constraints.contact_area_max",
        Min(0.0),
        Max(1.0),
        RATIO,
    ),
    optimization(
        "ConstraintsSpec",
        "constraints.groove_fraction_max",
        Positive,
        Max(1.0),
        RATIO,
    ),
    optimization(
        "ConstraintsSpec",
        "constraints.groove_angle_max_deg",
        Positive,
        Below(90.0),
        DEG,
    ),
    optimization(
        "ObjectivesSpec",
        "objectives.low_speed_max_rpm",
        Min(10.0),
        Max(20_000.0),
        RPM,
    ),
    optimization(
        "ObjectivesSpec",
        "objectives.max_rpm",
        Min(100.0),
        Max(20_000.0),
        RPM,
    ),
    count(
        Scope::Optimization,
        "IslandsSpec",
        "islands.islands",
        (1, MAX_ISLANDS),
    ),
    count(
        Scope::Optimization,
        "IslandsSpec",
        "islands.migration_interval",
        (1, u32::MAX),
    ),
    optimization(
        "IslandsSpec",
        "islands.migration_rate",
        Min(0.0),
        Max(1.0),
        RATIO,
    ),
    count(
        Scope::Optimization,
        "OptimizationRequestBody",
        "samples",
        (10, MAX_SAMPLES),
    ),
    count(
        Scope::Optimization,
        "OptimizationRequestBody",
        "population",
        (4, MAX_POPULATION),
    ),
    count(
        Scope::Optimization,
        "OptimizationRequestBody",
        "generations",
        (1, MAX_GENERATIONS),
    ),
];

/// The two columns of a node `[r_mm, theta_deg]` of a general initial profile
/// (`grooves.profile.initial`): a positive radius and an angle of up to 100 turns.
pub const PROFILE_NODE: [FieldRange; 2] = [
    design(
        "InitialProfileSpec",
        "grooves.profile.initial[][0]",
        Positive,
        Max(MAX_RADIUS_MM),
        MM,
    ),
    design(
        "InitialProfileSpec",
        "grooves.profile.initial[][1]",
        Min(-36_000.0),
        Max(36_000.0),
        DEG,
    ),
];

/// The range of the field at `path` in a request of `scope` (paths as [`FieldRange::path`]).
pub fn lookup(scope: Scope, path: &str) -> Option<&'static FieldRange> {
    RANGES.iter().find(|r| r.scope == scope && r.path == path)
}

/// [`lookup`] at compile time, for the validator: a path without an entry does not compile.
pub(crate) const fn find(scope: Scope, path: &str) -> &'static FieldRange {
    let mut i = 0;
    while i < RANGES.len() {
        let r = &RANGES[i];
        if r.scope as u8 == scope as u8 && same(r.path, path) {
            return r;
        }
        i += 1;
    }
    panic!("no range for this path in schema::ranges::RANGES")
}

const fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// The entry of a design field, looked up at compile time.
macro_rules! design_range {
    ($path:literal) => {
        const { $crate::schema::ranges::find($crate::schema::ranges::Scope::Design, $path) }
    };
}

/// The entry of a field of a request of another scope, looked up at compile time.
macro_rules! field_range {
    ($scope:ident, $path:literal) => {
        const { $crate::schema::ranges::find($crate::schema::ranges::Scope::$scope, $path) }
    };
}

pub(crate) use {design_range, field_range};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_path_is_named_once_per_scope() {
        for (i, a) in RANGES.iter().enumerate() {
            for b in &RANGES[i + 1..] {
                assert!(!(a.scope == b.scope && a.path == b.path), "{}", a.path);
            }
        }
    }

    #[test]
    fn lookup_finds_the_entry_and_only_in_its_scope() {
        let r = lookup(Scope::Design, "geometry.clearance_mm").unwrap();
        assert_eq!((r.min(), r.max()), (POSITIVE_FLOOR, MAX_CLEARANCE_MM));
        assert_eq!(r.unit.symbol, "mm");
        assert_eq!(r.property(), "clearance_mm");
        assert!(lookup(Scope::Optimization, "geometry.clearance_mm").is_none());
        assert!(lookup(Scope::Design, "geometry.nothing").is_none());
    }

    #[test]
    fn contains_honours_each_kind_of_end() {
        let angle = lookup(Scope::Optimization, "constraints.groove_angle_max_deg").unwrap();
        assert!(angle.contains(POSITIVE_FLOOR) && !angle.contains(0.0));
        assert!(angle.contains(89.999) && !angle.contains(90.0));
        let nu = lookup(Scope::Design, "oil.nu40_mm2_s").unwrap();
        assert!(!nu.contains(0.3) && nu.contains(0.300_001) && nu.contains(1e6));
        assert!(!nu.contains(f64::NAN));
    }

    use crate::schema::validate::check_evaluation_speed;
    use crate::schema::{DesignSpec, OptimizationRequestBody, SpeedSpec};
    use serde_json::{json, Value};

    /// Values on each side of each end of `r`: the end itself or a value just inside it
    /// (accepted), and one just across it (rejected). A count steps by 1.
    fn probes(r: &FieldRange) -> [(f64, bool); 4] {
        let step = |v: f64| {
            if r.integer {
                1.0
            } else {
                (v.abs() * 1e-9).max(1e-9)
            }
        };
        let (low_in, low_out) = match r.low {
            Low::At(v) => (v, v - step(v)),
            Low::Positive => (POSITIVE_FLOOR, POSITIVE_FLOOR - step(POSITIVE_FLOOR)),
            Low::Above(v) => (v + step(v), v),
        };
        let (high_in, high_out) = match r.high {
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

    /// `v` as the JSON of the field (a count as an integer).
    fn value(r: &FieldRange, v: f64) -> Value {
        if r.integer {
            json!(v as i64)
        } else {
            json!(v)
        }
    }

    /// Sets the field at the dotted `path` of `object`, creating the objects on the way.
    fn set(object: &mut Value, path: &str, v: Value) {
        let mut slot = object;
        for key in path.split('.') {
            if !slot.is_object() {
                *slot = json!({});
            }
            slot = slot
                .as_object_mut()
                .unwrap()
                .entry(key)
                .or_insert(Value::Null);
        }
        *slot = v;
    }

    /// The fields the validator names when the field of `r` is `v` in an otherwise valid
    /// request (a value the request cannot even hold, such as a negative count, names the
    /// field too).
    fn named(r: &FieldRange, v: f64) -> Vec<String> {
        let parse_error = || vec![r.path.to_string()];
        let fields = |errors: Vec<crate::schema::FieldError>| {
            errors.into_iter().map(|e| e.field).collect::<Vec<_>>()
        };
        match r.scope {
            Scope::Design => {
                let mut design = serde_json::to_value(DesignSpec::default()).unwrap();
                // Four items: the offsets, or the clearances of the reference design's 2 × 2 gaps.
                let item = value(r, v);
                set(
                    &mut design,
                    r.path,
                    if r.items { json!(vec![item; 4]) } else { item },
                );
                match serde_json::from_value::<DesignSpec>(design) {
                    Ok(d) => fields(d.validate().err().unwrap_or_default()),
                    Err(_) => parse_error(),
                }
            }
            Scope::Evaluate => fields(check_evaluation_speed(v).err().into_iter().collect()),
            Scope::Sweep => {
                // The other fields at values that make any probe a valid range.
                let result = match r.property() {
                    "from_rpm" => {
                        SpeedSpec::from_parts(Some(v), Some(r.max()), Some(r.max()), None)
                    }
                    "to_rpm" => SpeedSpec::from_parts(
                        Some(v.clamp(POSITIVE_FLOOR, 1.0)),
                        Some(v),
                        Some(r.max()),
                        None,
                    ),
                    "step_rpm" => SpeedSpec::from_parts(Some(1.0), Some(1.0), Some(v), None),
                    _ => SpeedSpec::from_parts(None, None, None, Some(&[v])),
                };
                fields(result.err().unwrap_or_default())
            }
            Scope::Optimization => {
                let mut body = json!({"population": 10, "generations": 10});
                set(&mut body, r.path, value(r, v));
                match serde_json::from_value::<OptimizationRequestBody>(body) {
                    Ok(b) => fields(b.settings().validate()),
                    Err(_) => parse_error(),
                }
            }
        }
    }

    /// Fields whose in-range extremes break a rule between fields of the reference request
    /// (nu100 < nu40, the groove fitting the circumference, contact_area_min < max): such a
    /// value may be rejected, naming the field, though its range allows it.
    fn cross_field(path: &str) -> bool {
        matches!(
            path,
            "oil.nu100_mm2_s"
                | "oil.nu40_mm2_s"
                | "geometry.inner_radius_mm"
                | "geometry.outer_radius_mm"
                | "grooves.width_mm"
                | "constraints.contact_area_min"
                | "constraints.contact_area_max"
        )
    }

    #[test]
    fn every_range_is_the_validators() {
        let mut checked = 0;
        for r in RANGES {
            for (v, accepted) in probes(r) {
                let errors = named(r, v);
                let named = errors.iter().any(|f| f.starts_with(r.path));
                if accepted {
                    assert!(
                        !named || cross_field(r.path),
                        "{} = {v} is in the range but rejected: {errors:?}",
                        r.path
                    );
                } else {
                    assert!(
                        named,
                        "{} = {v} is out of range but accepted: {errors:?}",
                        r.path
                    );
                }
                checked += 1;
            }
        }
        assert_eq!(checked, 4 * RANGES.len());
    }

    #[test]
    fn the_profile_node_ranges_are_the_validators() {
        for (column, r) in PROFILE_NODE.iter().enumerate() {
            for (v, accepted) in probes(r) {
                // The first node of a curve over the reference band [70, 100] mm.
                let mut nodes = vec![[70.0, 0.0], [85.0, 0.0], [100.0, 0.0]];
                nodes[0][column] = v;
                let mut design = DesignSpec::default();
                if let Some(g) = design.grooves.as_mut() {
                    g.profile.initial = crate::schema::InitialProfileSpec::Nodes(nodes);
                }
                let field = format!("grooves.profile.initial[0][{column}]");
                let errors = design.validate().err().unwrap_or_default();
                let named = errors.iter().any(|e| e.field == field);
                assert_eq!(named, !accepted, "{field} = {v}: {errors:?}");
            }
        }
    }
}
