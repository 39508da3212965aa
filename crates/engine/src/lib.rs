//! The wet-clutch drag-torque engine: the wide-speed model of `docs/model.md` §1–6.
//!
//! Pure, synchronous and deterministic: plain structs in, plain structs out, SI units
//! everywhere (m, s, kg, Pa, N, N·m, rad). No I/O, no async. The service and the CLI convert
//! user units (mm, rpm, °C, L/min) once at their boundary.
//!
//! Module map (one physical concern each):
//! - [`oil`]: viscosity and density of the oil (§1).
//! - [`spline`]: natural cubic spline through the groove profile nodes (§2).
//! - [`groove`]: groove centreline, local angle β, groove fraction γ, contact area ψ (§2).
//! - [`film`]: narrow-groove averaged gap flow, rupture radius and viscous torque (§3–4).
//! - [`squeeze`]: the squeeze-and-wedge Reynolds equation (M2) (§5.1).
//! - [`fluid`]: strip-wise fluid forces, stiffness and damping of a plate (§5.1).
//! - [`numerics`]: eigenvalues, Dormand–Prince 5(4), Brent (general numerics, no physics).
//! - [`dynamics`]: plate equations of motion, linear response, stability, rub-impact (§5.2–5.3).
//! - [`sweep`]: per-speed evaluation of a pack and the speed sweep (§5.3, §6).
//! - [`bands`]: contact bands and the rubbing speeds, independent of the sweep grid (§5.3 step 4).

pub mod bands;
pub mod design;
pub mod dynamics;
pub mod error;
pub mod film;
pub mod fluid;
pub mod groove;
pub mod numerics;
pub mod oil;
pub mod spline;
pub mod squeeze;
pub mod sweep;

/// The version of the model contract (MODEL.md, docs/model.md) this engine implements; results
/// that leave the service (an FMU's provenance) carry it.
pub const MODEL_VERSION: u32 = 4;

pub use bands::{transient_width, ContactBand};
pub use design::{
    Design, Dynamics, Geometry, Grooves, InitialProfile, ModelOptions, Oil, Operation, RubPath,
    RubSolver, REFERENCE_CONTACT_ANGLE_DEG, REFERENCE_OIL_TEMPERATURE_C,
};
pub use error::{DesignError, SweepError};
pub use sweep::{
    evaluate_speed, speed_grid, sweep, Pack, RubPathCounts, SpeedPoint, Sweep, SweepObserver,
    SweepSummary, TransientWidth,
};

/// Converts revolutions per minute to rad/s.
pub fn rpm_to_rad_s(rpm: f64) -> f64 {
    rpm * std::f64::consts::TAU / 60.0
}

/// Converts rad/s to revolutions per minute.
pub fn rad_s_to_rpm(omega: f64) -> f64 {
    omega * 60.0 / std::f64::consts::TAU
}
