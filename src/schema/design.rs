//! The user-facing design schema: the JSON object that both `wetclutch sweep --design FILE` and
//! the API's `design` field accept.
//!
//! Every field carries its unit in its name (mm, rpm, °C, L/min, …) and every field is optional:
//! a missing field takes the value of the reference design of docs/model.md §8. Unknown fields are
//! rejected. [`DesignSpec::validate`] names every offending field; [`DesignSpec::to_engine`]
//! converts once to the engine's SI [`wetclutch_engine::Design`].

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::{serde_field_error, FieldError, InitialProfileSpec};

/// A complete clutch-pack design in user units. Missing fields default to docs/model.md §8.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DesignSpec {
    pub geometry: GeometrySpec,
    /// Groove design of the friction plates; `null` is a smooth plate. Missing: `radial` grooves.
    #[serde(default = "default_grooves")]
    #[schema(nullable)]
    pub grooves: Option<GroovesSpec>,
    pub oil: OilSpec,
    pub operation: OperationSpec,
    pub dynamics: DynamicsSpec,
    pub model: ModelSpec,
}

fn default_grooves() -> Option<GroovesSpec> {
    Some(GroovesSpec::default())
}

impl Default for DesignSpec {
    fn default() -> Self {
        Self {
            geometry: GeometrySpec::default(),
            grooves: default_grooves(),
            oil: OilSpec::default(),
            operation: OperationSpec::default(),
            dynamics: DynamicsSpec::default(),
            model: ModelSpec::default(),
        }
    }
}

/// Pack geometry (docs/model.md §0, §5.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct GeometrySpec {
    /// Inner radius r_i of the friction surface [mm].
    pub inner_radius_mm: f64,
    /// Outer radius r_o of the friction surface [mm].
    pub outer_radius_mm: f64,
    /// Number of friction plates N_f; the pack has 2·N_f gaps.
    pub friction_plates: u32,
    /// Mean clearance h₀ of every gap [mm].
    pub clearance_mm: f64,
    /// Optional measured clearances [mm], 2·N_f values read plate by plate as (lower, upper).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clearances_mm: Option<Vec<f64>>,
    /// Friction plate thickness t_p [mm].
    pub plate_thickness_mm: f64,
    /// Friction plate density ρ_p [kg/m³].
    pub plate_density_kg_m3: f64,
}

impl Default for GeometrySpec {
    /// The engine's reference geometry (docs/model.md §8), in user units.
    fn default() -> Self {
        Self::from_engine(&wetclutch_engine::Geometry::default())
    }
}

/// Groove design variables (docs/model.md §2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct GroovesSpec {
    /// Number of grooves N_g.
    pub count: u32,
    /// Groove depth h_g [mm].
    pub depth_mm: f64,
    /// Groove width w_g across the centreline [mm].
    pub width_mm: f64,
    /// Radial dam ratio δ_r = (r_g − r_i)/(r_o − r_i), below 1.
    pub dam_ratio: f64,
    pub profile: ProfileSpec,
}

impl Default for GroovesSpec {
    /// The engine's `radial` preset (docs/model.md §2), in user units.
    fn default() -> Self {
        Self::from_engine(&wetclutch_engine::Grooves::radial())
    }
}

/// Groove centreline: an initial profile and the offsets of profile nodes 1..4 (docs/model.md §2).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ProfileSpec {
    pub initial: InitialProfileSpec,
    /// Angular offsets φ₁..φ₄ of profile nodes 1..4 from the initial profile [deg].
    pub offsets_deg: [f64; 4],
}

/// Oil and interface properties (docs/model.md §1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct OilSpec {
    /// Oil temperature [°C].
    pub temperature_c: f64,
    /// Kinematic viscosity of the grade at 40 °C [mm²/s].
    pub nu40_mm2_s: f64,
    /// Kinematic viscosity of the grade at 100 °C [mm²/s].
    pub nu100_mm2_s: f64,
    /// Density of the grade at 15 °C [kg/m³].
    pub density15_kg_m3: f64,
    /// Dynamic viscosity [Pa·s]; overrides the grade when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub viscosity_pa_s: Option<f64>,
    /// Density [kg/m³]; overrides the grade when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density_kg_m3: Option<f64>,
    /// Surface tension σ of the oil [N/m].
    pub surface_tension_n_m: f64,
    /// Contact angle θ_c of oil on the friction material [deg].
    pub contact_angle_deg: f64,
    /// Viscosity of air μ_air [Pa·s].
    pub air_viscosity_pa_s: f64,
}

impl Default for OilSpec {
    /// The engine's reference oil (docs/model.md §1, §8): its grade at its temperature, with
    /// μ and ρ left to the grade.
    fn default() -> Self {
        Self::from_engine_reference()
    }
}

/// Operating point apart from the friction-plate speed (docs/model.md §0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct OperationSpec {
    /// Total supply flow Q_tot of the pack [L/min], split equally between the gaps.
    pub supply_flow_l_min: f64,
    /// Speed ω₁ of the steel plates [rpm].
    pub steel_speed_rpm: f64,
}

impl Default for OperationSpec {
    /// The engine's reference operating point (docs/model.md §8), in user units.
    fn default() -> Self {
        Self::from_engine(&wetclutch_engine::Operation::default())
    }
}

/// Excitation and contact parameters of the plate dynamics (docs/model.md §5.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DynamicsSpec {
    /// Inclination ε of the principal axis of inertia to the shaft [mrad].
    pub wobble_mrad: f64,
    /// Amplitude F_a of the axial excitation [N].
    pub axial_force_n: f64,
    /// Order n_a of the axial excitation (multiple of the friction-plate speed).
    pub axial_order: f64,
    /// Contact stiffness k_s [N/m].
    pub contact_stiffness_n_m: f64,
    /// Contact damping c_s [N·s/m].
    pub contact_damping_n_s_m: f64,
    /// Friction coefficient f of the rubbing contact.
    pub friction_coefficient: f64,
}

impl Default for DynamicsSpec {
    /// The engine's reference dynamics (docs/model.md §8), in user units.
    fn default() -> Self {
        Self::from_engine(&wetclutch_engine::Dynamics::default())
    }
}

/// Numerical and calibration options (docs/model.md §3–§6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ModelSpec {
    /// Calibration c_pump of the narrow-groove pumping term.
    pub pump_coefficient: f64,
    /// Radial grid nodes N_r.
    pub radial_nodes: u32,
    /// Circumferential strips N_θ.
    pub strips: u32,
    /// Revolutions N_rev of the rub-impact simulation.
    pub revolutions: u32,
    /// Upper end of the dedicated low-speed peak scan T_s [rpm].
    pub low_speed_max_rpm: f64,
    /// How the collision torque of a point that may rub is computed (docs/model.md §5.3 steps
    /// 3–3a): `auto` solves the steady synchronous whirl directly where it applies and is
    /// stable, and simulates everywhere else; `simulate` always runs the rub-impact simulation.
    pub rub_solver: RubSolverSpec,
}

impl Default for ModelSpec {
    /// The engine's default options (docs/model.md §3–§6).
    fn default() -> Self {
        Self::from_engine(&wetclutch_engine::ModelOptions::default())
    }
}

/// `model.rub_solver`: the steady-whirl fast path where it applies, or always the simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RubSolverSpec {
    #[default]
    Auto,
    Simulate,
}

impl From<RubSolverSpec> for wetclutch_engine::RubSolver {
    fn from(s: RubSolverSpec) -> Self {
        match s {
            RubSolverSpec::Auto => wetclutch_engine::RubSolver::Auto,
            RubSolverSpec::Simulate => wetclutch_engine::RubSolver::Simulate,
        }
    }
}

/// The named designs the service offers (docs/model.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    Smooth,
    Radial,
    Spiral70,
}

impl Preset {
    pub const ALL: [Preset; 3] = [Preset::Smooth, Preset::Radial, Preset::Spiral70];

    pub fn name(self) -> &'static str {
        match self {
            Preset::Smooth => "smooth",
            Preset::Radial => "radial",
            Preset::Spiral70 => "spiral70",
        }
    }

    pub fn from_name(name: &str) -> Option<Preset> {
        Preset::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The reference design of docs/model.md §8 with this preset's grooves, every field filled in.
    pub fn design(self) -> DesignSpec {
        let grooves = match self {
            Preset::Smooth => None,
            Preset::Radial => Some(GroovesSpec::default()),
            Preset::Spiral70 => Some(GroovesSpec {
                profile: ProfileSpec {
                    initial: InitialProfileSpec::Spiral70,
                    offsets_deg: [0.0; 4],
                },
                ..GroovesSpec::default()
            }),
        };
        DesignSpec {
            grooves,
            ..DesignSpec::default()
        }
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Preset::from_name(s)
            .ok_or_else(|| format!("unknown preset `{s}` (smooth, radial, spiral70)"))
    }
}

/// Parses a design from JSON text, naming the offending field on a type error or unknown field.
pub fn parse_design_json(text: &str) -> Result<DesignSpec, FieldError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| serde_field_error("", &e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_object_is_the_reference_design() {
        let d = parse_design_json("{}").unwrap();
        assert_eq!(d, DesignSpec::default());
        assert_eq!(d, Preset::Radial.design());
    }

    #[test]
    fn null_grooves_is_smooth() {
        let d = parse_design_json(r#"{"grooves": null}"#).unwrap();
        assert_eq!(d, Preset::Smooth.design());
    }

    #[test]
    fn presets_round_trip_through_json() {
        for p in Preset::ALL {
            let text = serde_json::to_string(&p.design()).unwrap();
            assert_eq!(parse_design_json(&text).unwrap(), p.design(), "{p}");
        }
    }

    #[test]
    fn unknown_field_is_named_with_its_path() {
        let e = parse_design_json(r#"{"geometry": {"outer_radius": 1}}"#).unwrap_err();
        assert_eq!(e.field, "geometry.outer_radius");
    }

    #[test]
    fn wrong_type_is_named_with_its_path() {
        let e = parse_design_json(r#"{"model": {"strips": "many"}}"#).unwrap_err();
        assert_eq!(e.field, "model.strips");
    }
}
