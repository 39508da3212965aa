//! Plate equations of motion, linear steady response, stability and rub-impact
//! (MODEL.md §5.2–§5.3 steps 1–3).
//!
//! Generalised coordinates q = (z, α, β) of one friction plate; surface displacement
//! w = z + α·r·sinθ − β·r·cosθ. The fluid enters only through the linearised stiffness K and
//! damping C (3×3, both gaps together) at the static equilibrium z_eq.

use nalgebra::Matrix3;

/// Everything the plate dynamics of one friction plate needs at one speed (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct PlateDynamicsInput {
    /// Plate mass m (§5.2).
    pub mass_kg: f64,
    /// Diametral moment of inertia I_d (§5.2).
    pub diametral_inertia_kg_m2: f64,
    /// Polar moment of inertia I_p (§5.2).
    pub polar_inertia_kg_m2: f64,
    /// ω₂, friction-plate speed.
    pub plate_speed_rad_s: f64,
    /// Fluid stiffness K_ij = −∂F_i/∂q_j at equilibrium (units N/m, N/rad, N·m/m, N·m/rad).
    pub stiffness: Matrix3<f64>,
    /// Fluid damping C_ij = −∂F_i/∂q̇_j at equilibrium.
    pub damping: Matrix3<f64>,
    /// Static equilibrium axial displacement z_eq (tilts are zero at equilibrium).
    pub equilibrium_z_m: f64,
    /// Nominal upper clearance h_u0.
    pub upper_clearance_m: f64,
    /// Nominal lower clearance h_l0.
    pub lower_clearance_m: f64,
    /// h₀, the clearance scale for tolerances and the start kick (§0).
    pub clearance_scale_m: f64,
    pub outer_radius_m: f64,
    /// ε, dynamic unbalance inclination.
    pub wobble_rad: f64,
    /// F_a, axial excitation amplitude.
    pub axial_force_n: f64,
    /// n_a, axial excitation order.
    pub axial_order: f64,
    pub contact_stiffness_n_m: f64,
    pub contact_damping_n_s_m: f64,
    pub friction_coefficient: f64,
    /// N_rev, revolutions to simulate when a simulation is needed.
    pub revolutions: u32,
}

/// Response of one plate at one speed (MODEL.md §5.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateDynamicsResult {
    /// Z_lin, linear rim approach summed over the forcings.
    pub rim_approach_m: f64,
    /// λ_max = max Re λ of the 6×6 first-order system.
    pub stability_margin_per_s: f64,
    /// True when λ_max > 1e-9·max|λ|.
    pub unstable: bool,
    /// True when a contact force acted in the last half of the simulation.
    pub contact: bool,
    /// Time-mean of T_c over the last half (0 when nothing was simulated).
    pub collision_torque_mean_nm: f64,
    /// Peak of T_c over the last half.
    pub collision_torque_peak_nm: f64,
}
