//! The design of a clutch pack and its operating point, in SI units (docs/model.md §0–§8).
//!
//! Field names mirror the user-facing design schema (which uses mm, rpm, °C, L/min); the
//! conversion happens once, outside the engine. `Default` is the reference design of §8.

/// Geometry of the pack (docs/model.md §0, §5.2, §8).
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    pub inner_radius_m: f64,
    pub outer_radius_m: f64,
    /// Number of friction plates N_f; the pack has 2·N_f gaps.
    pub friction_plates: u32,
    /// Mean clearance h₀ of every gap.
    pub clearance_m: f64,
    /// Optional measured clearances, 2·N_f values read plate by plate as (lower, upper).
    pub clearances_m: Option<Vec<f64>>,
    pub plate_thickness_m: f64,
    pub plate_density_kg_m3: f64,
}

impl Default for Geometry {
    fn default() -> Self {
        Self {
            inner_radius_m: 0.070,
            outer_radius_m: 0.100,
            friction_plates: 2,
            clearance_m: 0.2e-3,
            clearances_m: None,
            plate_thickness_m: 2.5e-3,
            plate_density_kg_m3: 7850.0,
        }
    }
}

/// The initial groove profile θ⁰(r) that the offsets φ₁..φ₄ perturb (docs/model.md §2).
#[derive(Debug, Clone, PartialEq)]
pub enum InitialProfile {
    /// θ⁰ ≡ 0.
    Radial,
    /// The log spiral θ⁰(r) = −tan 70°·ln(r/r_g), sampled at the five nodes.
    Spiral70,
    /// A general curve: (r [m], θ [rad]) nodes, r strictly increasing, covering [r_g, r_o].
    Nodes(Vec<(f64, f64)>),
}

/// Groove design variables of the friction plate (docs/model.md §2, paper Eq. 28).
#[derive(Debug, Clone, PartialEq)]
pub struct Grooves {
    /// N_g, number of grooves.
    pub count: u32,
    /// h_g, groove depth.
    pub depth_m: f64,
    /// w_g, groove width measured across the centreline.
    pub width_m: f64,
    /// δ_r = (r_g − r_i)/(r_o − r_i): land ("dam") from r_i to r_g.
    pub dam_ratio: f64,
    pub initial: InitialProfile,
    /// φ₁..φ₄, angular offsets of profile nodes 1..4 from the initial profile.
    pub offsets_rad: [f64; 4],
}

impl Grooves {
    /// The `radial` preset of docs/model.md §2: 18 grooves, 0.5 mm deep, 3 mm wide, no dam.
    pub fn radial() -> Self {
        Self {
            count: 18,
            depth_m: 0.5e-3,
            width_m: 3.0e-3,
            dam_ratio: 0.0,
            initial: InitialProfile::Radial,
            offsets_rad: [0.0; 4],
        }
    }

    /// The `spiral70` preset of docs/model.md §2: as `radial`, on the 70° log spiral.
    pub fn spiral70() -> Self {
        Self {
            initial: InitialProfile::Spiral70,
            ..Self::radial()
        }
    }
}

/// Oil and interface properties at the operating temperature (docs/model.md §1).
#[derive(Debug, Clone, PartialEq)]
pub struct Oil {
    /// Dynamic viscosity μ of the oil.
    pub viscosity_pa_s: f64,
    /// Density ρ of the oil.
    pub density_kg_m3: f64,
    pub air_viscosity_pa_s: f64,
    pub surface_tension_n_m: f64,
    /// Contact angle θ_c of oil on the friction material.
    pub contact_angle_rad: f64,
}

/// Oil temperature of the reference design (docs/model.md §8) [°C]: the one temperature at
/// which [`Oil::default`] evaluates the reference grade.
pub const REFERENCE_OIL_TEMPERATURE_C: f64 = 40.0;
/// Contact angle θ_c of the reference oil on the friction material (docs/model.md §1) [deg],
/// kept in degrees so that the design schema's default reads 30 and not 29.999999999999996.
pub const REFERENCE_CONTACT_ANGLE_DEG: f64 = 30.0;

impl Default for Oil {
    /// The reference ATF of docs/model.md §1 at [`REFERENCE_OIL_TEMPERATURE_C`].
    fn default() -> Self {
        let grade = crate::oil::OilGrade::reference();
        Self {
            viscosity_pa_s: grade.dynamic_viscosity_pa_s(REFERENCE_OIL_TEMPERATURE_C),
            density_kg_m3: grade.density_kg_m3(REFERENCE_OIL_TEMPERATURE_C),
            air_viscosity_pa_s: 1.8e-5,
            surface_tension_n_m: 0.030,
            contact_angle_rad: REFERENCE_CONTACT_ANGLE_DEG.to_radians(),
        }
    }
}

/// Operating point apart from the friction-plate speed (docs/model.md §0).
#[derive(Debug, Clone, PartialEq)]
pub struct Operation {
    /// Q_tot, total supply flow of the pack, split equally between the gaps.
    pub supply_flow_m3_s: f64,
    /// ω₁, speed of the steel plates.
    pub steel_speed_rad_s: f64,
}

impl Default for Operation {
    fn default() -> Self {
        Self {
            supply_flow_m3_s: 1.5e-3 / 60.0,
            steel_speed_rad_s: 0.0,
        }
    }
}

/// Excitation and contact parameters of the plate dynamics (docs/model.md §5.2).
#[derive(Debug, Clone, PartialEq)]
pub struct Dynamics {
    /// ε, inclination of the principal axis of inertia to the shaft (dynamic unbalance).
    pub wobble_rad: f64,
    /// F_a, amplitude of the axial excitation.
    pub axial_force_n: f64,
    /// n_a, order of the axial excitation (multiple of the friction-plate speed).
    pub axial_order: f64,
    /// k_s, contact stiffness.
    pub contact_stiffness_n_m: f64,
    /// c_s, contact damping.
    pub contact_damping_n_s_m: f64,
    /// f, friction coefficient of the rubbing contact.
    pub friction_coefficient: f64,
}

impl Default for Dynamics {
    fn default() -> Self {
        Self {
            wobble_rad: 8e-3,
            axial_force_n: 0.0,
            axial_order: 1.0,
            contact_stiffness_n_m: 5e7,
            contact_damping_n_s_m: 200.0,
            friction_coefficient: 0.12,
        }
    }
}

/// How the collision torque of a point that may rub is computed (docs/model.md §5.3 steps 3–3a).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RubSolver {
    /// The steady-whirl fixed point of step 3a where it applies, the simulation of step 3
    /// everywhere else.
    #[default]
    Auto,
    /// Always the simulation of step 3 (the reference).
    Simulate,
}

/// Which path of docs/model.md §5.3 produced a point's collision torque.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum RubPath {
    /// No contact by step 1 and stable by step 2: T_c = 0, nothing simulated.
    None,
    /// The rotating-frame fixed point of step 3a.
    SteadyWhirl,
    /// The periodic orbit of step 3b, solved by shooting.
    PeriodicOrbit,
    /// The rub-impact simulation of step 3.
    Simulated,
}

impl RubPath {
    /// The name used in the CSV column and the JSON field `rub_solver`.
    pub fn as_str(self) -> &'static str {
        match self {
            RubPath::None => "none",
            RubPath::SteadyWhirl => "steady_whirl",
            RubPath::PeriodicOrbit => "periodic_orbit",
            RubPath::Simulated => "simulated",
        }
    }
}

/// Numerical and calibration options (docs/model.md §3–§6).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelOptions {
    /// c_pump, calibration of the narrow-groove pumping term (§3).
    pub pump_coefficient: f64,
    /// N_r, radial grid nodes (§4).
    pub radial_nodes: usize,
    /// N_θ, circumferential strips (§5.1).
    pub strips: usize,
    /// N_rev, revolutions of the rub-impact simulation (§5.3).
    pub revolutions: u32,
    /// Upper end of the dedicated T_s scan (§6).
    pub low_speed_max_rpm: f64,
    /// Steady-whirl fast path where it applies, or always the simulation (§5.3 step 3a).
    pub rub_solver: RubSolver,
}

impl Default for ModelOptions {
    fn default() -> Self {
        Self {
            pump_coefficient: 0.06,
            radial_nodes: 201,
            strips: 36,
            revolutions: 40,
            low_speed_max_rpm: 2000.0,
            rub_solver: RubSolver::Auto,
        }
    }
}

/// A complete design: everything the engine needs to evaluate a pack at any speed.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    pub geometry: Geometry,
    /// `None` is a smooth (ungrooved) friction plate.
    pub grooves: Option<Grooves>,
    pub oil: Oil,
    pub operation: Operation,
    pub dynamics: Dynamics,
    pub model: ModelOptions,
}

impl Default for Design {
    /// The reference design of docs/model.md §8 (`radial` grooves).
    fn default() -> Self {
        Self {
            geometry: Geometry::default(),
            grooves: Some(Grooves::radial()),
            oil: Oil::default(),
            operation: Operation::default(),
            dynamics: Dynamics::default(),
            model: ModelOptions::default(),
        }
    }
}
