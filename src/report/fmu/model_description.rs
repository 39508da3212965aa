//! modelDescription.xml of the drag FMU (FMI 2.0 §2.2), written from the table's axes and the
//! variables `wetclutch_fmu::variables` declares (MODEL.md §11): SI units with the map's units
//! as display units, co-simulation only, outputs depending on both inputs.

use std::fmt::Write;

use wetclutch_fmu::variables::{
    start_values, variables, Type, OIL_TEMPERATURE, SPEED, SUPPLY_FLOW,
};
use wetclutch_fmu::DragTable;

/// A display unit: name, factor and offset, with `display = factor · value + offset` (FMI 2.0
/// §2.2.2).
type DisplayUnit = (&'static str, f64, f64);

/// Each unit: name, base-unit exponents, and its display unit.
const UNITS: [(&str, &str, Option<DisplayUnit>); 5] = [
    (
        "rad/s",
        r#"rad="1" s="-1""#,
        Some(("rpm", 30.0 / std::f64::consts::PI, 0.0)),
    ),
    ("K", r#"K="1""#, Some(("degC", 1.0, -273.15))),
    ("m3/s", r#"m="3" s="-1""#, Some(("l/min", 60_000.0, 0.0))),
    ("N.m", r#"kg="1" m="2" s="-2""#, None),
    ("W", r#"kg="1" m="2" s="-3""#, None),
];

/// `&`, `<`, `>` and `"` escaped for an attribute value.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn axis(values: &[f64], unit: &str) -> String {
    match values {
        [] => String::new(),
        [only] => format!("1 value {only} {unit}"),
        [first, .., last] => format!("{} values {first}–{last} {unit}", values.len()),
    }
}

/// The document for `table`, whose resource has the fingerprint `guid`.
pub fn model_description(table: &DragTable, guid: &str, generation_tool: &str) -> String {
    let mut grid = format!(
        "{} × {}",
        axis(&table.speeds_rpm, "rpm"),
        axis(&table.temperatures_c, "°C")
    );
    if !table.flows_l_min.is_empty() {
        grid.push_str(&format!(" × {}", axis(&table.flows_l_min, "L/min")));
    }
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="wetclutch_drag" guid="{}" description="{}" generationTool="{}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        escape(guid),
        escape(&format!(
            "Wet-clutch drag torque and power loss interpolated in a map of {grid}; clamped outside it"
        )),
        escape(generation_tool)
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="wetclutch_drag" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>"#
    );
    let _ = writeln!(x, "  <UnitDefinitions>");
    for (name, base, display) in UNITS {
        let _ = writeln!(x, r#"    <Unit name="{name}">"#);
        let _ = writeln!(x, r#"      <BaseUnit {base}/>"#);
        if let Some((d, factor, offset)) = display {
            let _ = writeln!(
                x,
                r#"      <DisplayUnit name="{d}" factor="{factor}" offset="{offset}"/>"#
            );
        }
        let _ = writeln!(x, "    </Unit>");
    }
    let _ = writeln!(x, "  </UnitDefinitions>");
    let _ = writeln!(x, "  <ModelVariables>");
    let starts = start_values(table);
    let vars = variables(table);
    for v in &vars {
        let initial = match v.causality {
            "output" => r#" initial="calculated""#,
            "parameter" => r#" initial="exact""#,
            _ => "",
        };
        let _ = writeln!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{}" causality="{}" variability="{}"{initial} description="{}">"#,
            v.name,
            v.value_reference,
            v.causality,
            v.variability,
            escape(v.description)
        );
        let start = match v.value_reference {
            SPEED => format!(r#" start="{}""#, starts[0]),
            OIL_TEMPERATURE => format!(r#" start="{}""#, starts[1]),
            SUPPLY_FLOW => format!(r#" start="{}""#, starts[2]),
            _ => String::new(),
        };
        let unit = v.unit.map_or(String::new(), |u| format!(r#" unit="{u}""#));
        let display = v
            .display_unit
            .map_or(String::new(), |d| format!(r#" displayUnit="{d}""#));
        let element = match v.ty {
            Type::Real => "Real",
            Type::Boolean => "Boolean",
        };
        let _ = writeln!(x, r#"      <{element}{unit}{display}{start}/>"#);
        let _ = writeln!(x, "    </ScalarVariable>");
    }
    let _ = writeln!(x, "  </ModelVariables>");
    // 1-based indices into ModelVariables: at communication points every output depends on both
    // inputs; at initialization on the supply flow as well, when there is one.
    let index = |vr: u32| {
        vars.iter()
            .position(|v| v.value_reference == vr)
            .map(|i| i + 1)
    };
    let inputs: Vec<usize> = [SPEED, OIL_TEMPERATURE]
        .into_iter()
        .filter_map(index)
        .collect();
    let knowns = |with_parameter: bool| {
        let mut k = inputs.clone();
        k.extend(index(SUPPLY_FLOW).filter(|_| with_parameter));
        let list = k.iter().map(usize::to_string).collect::<Vec<_>>().join(" ");
        let kinds = vec!["dependent"; k.len()].join(" ");
        format!(r#"dependencies="{list}" dependenciesKind="{kinds}""#)
    };
    let outputs: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == "output")
        .map(|(i, _)| i + 1)
        .collect();
    let _ = writeln!(x, "  <ModelStructure>");
    for (list, with_parameter) in [("Outputs", false), ("InitialUnknowns", true)] {
        let _ = writeln!(x, "    <{list}>");
        let deps = knowns(with_parameter);
        for i in &outputs {
            let _ = writeln!(x, r#"      <Unknown index="{i}" {deps}/>"#);
        }
        let _ = writeln!(x, "    </{list}>");
    }
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}
