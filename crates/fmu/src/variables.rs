//! The FMU's variables (MODEL.md §11), declared once: the C interface answers by these value
//! references and the service writes modelDescription.xml from this list.

use crate::table::{celsius_to_k, l_min_to_m3_s, rpm_to_rad_s, DragTable};

/// The FMI 2.0 base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    Real,
    Boolean,
}

/// One scalar variable of modelDescription.xml.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    pub name: &'static str,
    pub value_reference: u32,
    pub ty: Type,
    /// `input`, `parameter` or `output`.
    pub causality: &'static str,
    /// `continuous`, `fixed` or `discrete`.
    pub variability: &'static str,
    /// The SI unit's name in the UnitDefinitions, for Reals.
    pub unit: Option<&'static str>,
    /// The map's unit, offered as a display unit.
    pub display_unit: Option<&'static str>,
    pub description: &'static str,
}

pub const SPEED: u32 = 0;
pub const OIL_TEMPERATURE: u32 = 1;
pub const SUPPLY_FLOW: u32 = 2;
pub const DRAG_TORQUE: u32 = 3;
pub const POWER_LOSS: u32 = 4;
pub const IN_CONTACT: u32 = 5;
pub const OUT_OF_RANGE: u32 = 6;

const ALL: [Variable; 7] = [
    Variable {
        name: "speed",
        value_reference: SPEED,
        ty: Type::Real,
        causality: "input",
        variability: "continuous",
        unit: Some("rad/s"),
        display_unit: Some("rpm"),
        description:
            "Speed of the friction plates relative to the steel plates; the torque is odd in it",
    },
    Variable {
        name: "oil_temperature",
        value_reference: OIL_TEMPERATURE,
        ty: Type::Real,
        causality: "input",
        variability: "continuous",
        unit: Some("K"),
        display_unit: Some("degC"),
        description: "Oil temperature",
    },
    Variable {
        name: "supply_flow",
        value_reference: SUPPLY_FLOW,
        ty: Type::Real,
        causality: "parameter",
        variability: "fixed",
        unit: Some("m3/s"),
        display_unit: Some("l/min"),
        description: "Oil supply flow to the pack",
    },
    Variable {
        name: "drag_torque",
        value_reference: DRAG_TORQUE,
        ty: Type::Real,
        causality: "output",
        variability: "continuous",
        unit: Some("N.m"),
        display_unit: None,
        description: "Drag torque of the pack, interpolated in the map",
    },
    Variable {
        name: "power_loss",
        value_reference: POWER_LOSS,
        ty: Type::Real,
        causality: "output",
        variability: "continuous",
        unit: Some("W"),
        display_unit: None,
        description: "Power loss of the pack, interpolated in the map",
    },
    Variable {
        name: "in_contact",
        value_reference: IN_CONTACT,
        ty: Type::Boolean,
        causality: "output",
        variability: "discrete",
        unit: None,
        display_unit: None,
        description: "The plates rub at the grid point at the interval's lower corner",
    },
    Variable {
        name: "out_of_range",
        value_reference: OUT_OF_RANGE,
        ty: Type::Boolean,
        causality: "output",
        variability: "discrete",
        unit: None,
        display_unit: None,
        description: "An input lies outside the map and was clamped to its edge",
    },
];

/// The variables of a table's FMU in modelDescription.xml order: `supply_flow` only when the
/// map has a flow axis.
pub fn variables(table: &DragTable) -> Vec<Variable> {
    ALL.iter()
        .filter(|v| v.value_reference != SUPPLY_FLOW || !table.flows_l_min.is_empty())
        .copied()
        .collect()
}

/// The start values of the inputs and the parameter [SI]: the grid's first speed, temperature
/// and flow (so that a fresh instance is on the grid); the flow is 0 without a flow axis.
pub fn start_values(table: &DragTable) -> [f64; 3] {
    [
        table.speeds_rpm.first().map_or(0.0, |&s| rpm_to_rad_s(s)),
        table
            .temperatures_c
            .first()
            .map_or(0.0, |&t| celsius_to_k(t)),
        table.flows_l_min.first().map_or(0.0, |&f| l_min_to_m3_s(f)),
    ]
}
