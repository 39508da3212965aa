//! Per-speed evaluation of a pack and the speed sweep (MODEL.md §5.3 step 4, §6).

/// The result at one speed, for the whole pack (MODEL.md §6). Rupture radius and inlet
/// pressure are those of the lower gap of the first plate at equilibrium; stiffness and damping
/// those of the first plate, both gaps together.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedPoint {
    pub speed_rpm: f64,
    pub torque_total_nm: f64,
    pub torque_viscous_nm: f64,
    pub torque_film_nm: f64,
    pub torque_two_phase_nm: f64,
    pub torque_collision_nm: f64,
    pub torque_collision_peak_nm: f64,
    pub power_loss_w: f64,
    pub rupture_radius_m: f64,
    pub inlet_pressure_pa: f64,
    pub air_fraction_outer: f64,
    pub rim_approach_m: f64,
    pub stability_margin_per_s: f64,
    pub contact: bool,
    pub k_zz_n_m: f64,
    pub c_zz_n_s_m: f64,
    pub k_aa_nm_rad: f64,
    pub c_aa_nm_s_rad: f64,
}

/// Summary of a sweep (MODEL.md §6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepSummary {
    /// T_s, from the dedicated viscous-only scan at the nominal clearances.
    pub peak_low_speed_torque_nm: f64,
    pub peak_low_speed_rpm: f64,
    /// n_c, bisected to 1 rpm; `None` when no sweep speed rubs.
    pub critical_rubbing_rpm: Option<f64>,
    /// T at the highest sweep speed.
    pub torque_at_max_speed_nm: f64,
    /// Arithmetic mean of P over the sweep points.
    pub mean_power_loss_w: f64,
    /// ψ of the groove design (1 for a smooth plate).
    pub contact_area_coefficient: f64,
}

/// A speed sweep: points in ascending speed order plus the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    pub points: Vec<SpeedPoint>,
    pub summary: SweepSummary,
}

/// Progress reporting and cooperative cancellation for long sweeps. Called from worker
/// threads, hence `Sync`.
pub trait SweepObserver: Sync {
    /// One more speed point is done (`done` of `total`, in completion order).
    fn point_done(&self, _done: usize, _total: usize) {}
    /// Polled between speed points; returning true stops the sweep with `SweepError::Cancelled`.
    fn cancelled(&self) -> bool {
        false
    }
}

/// An observer that reports nothing and never cancels.
impl SweepObserver for () {}

use crate::design::Design;
use crate::error::SweepError;

/// Evaluates the pack at one friction-plate speed (MODEL.md §5.3, §6).
pub fn evaluate_speed(design: &Design, speed_rpm: f64) -> Result<SpeedPoint, SweepError> {
    let _ = (design, speed_rpm);
    todo!("engine in progress")
}

/// Sweeps the given speeds (any order; the result is sorted ascending) in parallel on the
/// current rayon pool. The result is bit-identical whatever the number of threads.
pub fn sweep(
    design: &Design,
    speeds_rpm: &[f64],
    observer: &dyn SweepObserver,
) -> Result<Sweep, SweepError> {
    let _ = (design, speeds_rpm, observer);
    todo!("engine in progress")
}
