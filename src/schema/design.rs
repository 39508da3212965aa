//! The user-facing design schema: the JSON object that both `wetclutch sweep --design FILE` and
//! the API's `design` field accept.
//!
//! Every field carries its unit in its name (mm, rpm, °C, L/min, …) and every field is optional:
//! a missing field takes the value of the reference design of docs/model.md §8. Unknown fields are
//! rejected. [`DesignSpec::validate`] names every offending field; [`DesignSpec::to_engine`]
//! converts once to the engine's SI [`wetclutch_engine::Design`].

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::{FieldError, InitialProfileSpec};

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
    #[schema(default = 70.0)]
    pub inner_radius_mm: f64,
    /// Outer radius r_o of the friction surface [mm].
    #[schema(default = 100.0)]
    pub outer_radius_mm: f64,
    /// Number of friction plates N_f (1..=20); the pack has 2·N_f gaps.
    #[schema(default = 2)]
    pub friction_plates: u32,
    /// Mean clearance h₀ of every gap [mm].
    #[schema(default = 0.2)]
    pub clearance_mm: f64,
    /// Optional measured clearances [mm], 2·N_f values read plate by plate as (lower, upper).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clearances_mm: Option<Vec<f64>>,
    /// Friction plate thickness t_p [mm].
    #[schema(default = 2.5)]
    pub plate_thickness_mm: f64,
    /// Friction plate density ρ_p [kg/m³].
    #[schema(default = 7850.0)]
    pub plate_density_kg_m3: f64,
}

impl Default for GeometrySpec {
    fn default() -> Self {
        Self {
            inner_radius_mm: 70.0,
            outer_radius_mm: 100.0,
            friction_plates: 2,
            clearance_mm: 0.2,
            clearances_mm: None,
            plate_thickness_mm: 2.5,
            plate_density_kg_m3: 7850.0,
        }
    }
}

/// Groove design variables (docs/model.md §2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct GroovesSpec {
    /// Number of grooves N_g (1..=200).
    #[schema(default = 18)]
    pub count: u32,
    /// Groove depth h_g [mm].
    #[schema(default = 0.5)]
    pub depth_mm: f64,
    /// Groove width w_g across the centreline [mm].
    #[schema(default = 3.0)]
    pub width_mm: f64,
    /// Radial dam ratio δ_r = (r_g − r_i)/(r_o − r_i), in [0, 1).
    #[schema(default = 0.0)]
    pub dam_ratio: f64,
    pub profile: ProfileSpec,
}

impl Default for GroovesSpec {
    fn default() -> Self {
        Self {
            count: 18,
            depth_mm: 0.5,
            width_mm: 3.0,
            dam_ratio: 0.0,
            profile: ProfileSpec::default(),
        }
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
    #[schema(default = 40.0)]
    pub temperature_c: f64,
    /// Kinematic viscosity of the grade at 40 °C [mm²/s].
    #[schema(default = 35.0)]
    pub nu40_mm2_s: f64,
    /// Kinematic viscosity of the grade at 100 °C [mm²/s].
    #[schema(default = 7.5)]
    pub nu100_mm2_s: f64,
    /// Density of the grade at 15 °C [kg/m³].
    #[schema(default = 850.0)]
    pub density15_kg_m3: f64,
    /// Dynamic viscosity [Pa·s]; overrides the grade when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub viscosity_pa_s: Option<f64>,
    /// Density [kg/m³]; overrides the grade when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density_kg_m3: Option<f64>,
    /// Surface tension σ of the oil [N/m].
    #[schema(default = 0.030)]
    pub surface_tension_n_m: f64,
    /// Contact angle θ_c of oil on the friction material [deg].
    #[schema(default = 30.0)]
    pub contact_angle_deg: f64,
    /// Viscosity of air μ_air [Pa·s].
    #[schema(default = 1.8e-5)]
    pub air_viscosity_pa_s: f64,
}

impl Default for OilSpec {
    fn default() -> Self {
        let grade = wetclutch_engine::oil::OilGrade::reference();
        Self {
            temperature_c: 40.0,
            nu40_mm2_s: grade.nu40_mm2_s,
            nu100_mm2_s: grade.nu100_mm2_s,
            density15_kg_m3: grade.density15_kg_m3,
            viscosity_pa_s: None,
            density_kg_m3: None,
            surface_tension_n_m: 0.030,
            contact_angle_deg: 30.0,
            air_viscosity_pa_s: 1.8e-5,
        }
    }
}

/// Operating point apart from the friction-plate speed (docs/model.md §0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct OperationSpec {
    /// Total supply flow Q_tot of the pack [L/min], split equally between the gaps.
    #[schema(default = 1.5)]
    pub supply_flow_l_min: f64,
    /// Speed ω₁ of the steel plates [rpm].
    #[schema(default = 0.0)]
    pub steel_speed_rpm: f64,
}

impl Default for OperationSpec {
    fn default() -> Self {
        Self {
            supply_flow_l_min: 1.5,
            steel_speed_rpm: 0.0,
        }
    }
}

/// Excitation and contact parameters of the plate dynamics (docs/model.md §5.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DynamicsSpec {
    /// Inclination ε of the principal axis of inertia to the shaft [mrad].
    #[schema(default = 8.0)]
    pub wobble_mrad: f64,
    /// Amplitude F_a of the axial excitation [N].
    #[schema(default = 0.0)]
    pub axial_force_n: f64,
    /// Order n_a of the axial excitation (multiple of the friction-plate speed).
    #[schema(default = 1.0)]
    pub axial_order: f64,
    /// Contact stiffness k_s [N/m].
    #[schema(default = 5e7)]
    pub contact_stiffness_n_m: f64,
    /// Contact damping c_s [N·s/m].
    #[schema(default = 200.0)]
    pub contact_damping_n_s_m: f64,
    /// Friction coefficient f of the rubbing contact.
    #[schema(default = 0.12)]
    pub friction_coefficient: f64,
}

impl Default for DynamicsSpec {
    fn default() -> Self {
        Self {
            wobble_mrad: 8.0,
            axial_force_n: 0.0,
            axial_order: 1.0,
            contact_stiffness_n_m: 5e7,
            contact_damping_n_s_m: 200.0,
            friction_coefficient: 0.12,
        }
    }
}

/// Numerical and calibration options (docs/model.md §3–§6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ModelSpec {
    /// Calibration c_pump of the narrow-groove pumping term.
    #[schema(default = 0.06)]
    pub pump_coefficient: f64,
    /// Radial grid nodes N_r (3..=4001).
    #[schema(default = 201)]
    pub radial_nodes: u32,
    /// Circumferential strips N_θ (4..=720).
    #[schema(default = 36)]
    pub strips: u32,
    /// Revolutions N_rev of the rub-impact simulation (1..=1000).
    #[schema(default = 40)]
    pub revolutions: u32,
    /// Upper end of the dedicated low-speed peak scan T_s [rpm].
    #[schema(default = 2000.0)]
    pub low_speed_max_rpm: f64,
    /// How the collision torque of a point that may rub is computed (docs/model.md §5.3 steps
    /// 3–3a): `auto` solves the steady synchronous whirl directly where it applies and is
    /// stable, and simulates everywhere else; `simulate` always runs the rub-impact simulation.
    #[schema(default = "auto")]
    pub rub_solver: RubSolverSpec,
}

impl Default for ModelSpec {
    fn default() -> Self {
        Self {
            pump_coefficient: 0.06,
            radial_nodes: 201,
            strips: 36,
            revolutions: 40,
            low_speed_max_rpm: 2000.0,
            rub_solver: RubSolverSpec::Auto,
        }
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
    serde_path_to_error::deserialize(de).map_err(|e| FieldError::from_serde_path("", &e))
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
