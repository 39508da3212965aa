//! Per-speed evaluation of a pack and the speed sweep (docs/model.md §5.3, §6).
//!
//! A [`Pack`] is a validated design with everything that does not depend on speed computed
//! once: the radial grid with its groove fields, the strip angles, the plate inertia and the
//! distinct plates (plates with identical gaps are evaluated once and counted N times).
//!
//! Module map: this file holds the results (a point, a sweep and its summary), the observer and
//! the sweep itself; [`pack`] the pack and one speed point (§5.1–§5.3, §6); `probes` what the
//! band search asks of a pack (signatures, contact flags, the contact-only searches, §5.3 step
//! 4, §7's guard); `validate` the engine's own guard on a design.

mod pack;
mod probes;
mod validate;

pub use pack::Pack;
pub use probes::TransientWidth;

use crate::bands::{contact_bands, rubbing_speeds, ContactBand, Probe};
use crate::design::{Design, RubPath};
use crate::error::{DesignError, SweepError};
use probes::PackProber;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The result at one speed, for the whole pack (docs/model.md §6). Rupture radius and inlet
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
    /// The path of docs/model.md §5.3 that produced T_c: the most expensive one over the plates
    /// (none < steady whirl < periodic orbit < simulated, the order of [`RubPath`]).
    pub rub_solver: RubPath,
}

/// Summary of a sweep (docs/model.md §5.3 step 4, §6).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSummary {
    /// T_s, from the dedicated viscous-only scan at the nominal clearances.
    pub peak_low_speed_torque_nm: f64,
    pub peak_low_speed_rpm: f64,
    /// n_c, the start of the first contact band (the lowest speed with contact, to 1 rpm);
    /// `None` when nothing touches up to the highest sweep speed.
    pub critical_rubbing_rpm: Option<f64>,
    /// The start of the contact band still open at the highest sweep speed (the paper's
    /// rubbing onset); `None` when the highest speed does not rub.
    pub sustained_rubbing_rpm: Option<f64>,
    /// Every band of contact up to the highest sweep speed, found independently of the grid.
    pub contact_bands: Vec<ContactBand>,
    /// T at the highest sweep speed.
    pub torque_at_max_speed_nm: f64,
    /// Arithmetic mean of P over the sweep points.
    pub mean_power_loss_w: f64,
    /// ψ of the groove design (1 for a smooth plate).
    pub contact_area_coefficient: f64,
    /// How many sweep points report each `rub_solver` path.
    pub rub_paths: RubPathCounts,
    /// Plate simulations of step 3 that the band search (§5.3 step 4) ran for contact flags
    /// no fast path settled (one per simulated plate and probe).
    pub band_search_simulations: usize,
}

/// Number of sweep points per path of docs/model.md §5.3 (their [`SpeedPoint::rub_solver`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RubPathCounts {
    pub none: usize,
    pub steady_whirl: usize,
    pub periodic_orbit: usize,
    pub simulated: usize,
}

impl RubPathCounts {
    /// The counts of `points`.
    pub fn of(points: &[SpeedPoint]) -> Self {
        let mut c = Self::default();
        for p in points {
            match p.rub_solver {
                RubPath::None => c.none += 1,
                RubPath::SteadyWhirl => c.steady_whirl += 1,
                RubPath::PeriodicOrbit => c.periodic_orbit += 1,
                RubPath::Simulated => c.simulated += 1,
            }
        }
        c
    }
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

impl Pack {
    /// Sweeps `speeds_rpm` (sorted ascending in the result) on the current rayon pool, then
    /// computes the summary (§5.3 step 4, §6): T_s from its own scan, and the contact bands
    /// refined between the sweep speeds. Each point is independent and the reduction order is
    /// fixed, so the result is bit-identical whatever the number of threads.
    pub fn sweep(
        &self,
        speeds_rpm: &[f64],
        observer: &dyn SweepObserver,
    ) -> Result<Sweep, SweepError> {
        let speeds = sorted_speeds(speeds_rpm)?;
        let done = AtomicUsize::new(0);
        let total = speeds.len();
        let evaluated = speeds
            .par_iter()
            .map(|&rpm| {
                if observer.cancelled() {
                    return Err(SweepError::Cancelled);
                }
                let point = self.evaluate_probe(rpm)?;
                observer.point_done(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                Ok(point)
            })
            .collect::<Result<Vec<_>, _>>()?;
        if observer.cancelled() {
            return Err(SweepError::Cancelled);
        }
        let (points, grid): (Vec<SpeedPoint>, Vec<Probe>) = evaluated.into_iter().unzip();
        let (peak, peak_rpm) = self.peak_low_speed();
        let prober = PackProber::new(self, observer);
        let bands = contact_bands(&grid, &prober)?;
        let last = points[points.len() - 1];
        let (critical, sustained) = rubbing_speeds(&bands, last.speed_rpm);
        let summary = SweepSummary {
            peak_low_speed_torque_nm: peak,
            peak_low_speed_rpm: peak_rpm,
            critical_rubbing_rpm: critical,
            sustained_rubbing_rpm: sustained,
            contact_bands: bands,
            torque_at_max_speed_nm: last.torque_total_nm,
            mean_power_loss_w: points.iter().map(|p| p.power_loss_w).sum::<f64>()
                / points.len() as f64,
            contact_area_coefficient: self.contact_area_coefficient,
            rub_paths: RubPathCounts::of(&points),
            band_search_simulations: prober.simulations.load(Ordering::Relaxed),
        };
        if !peak.is_finite() {
            return Err(SweepError::NonFinite {
                quantity: "peak low-speed torque",
                speed_rpm: peak_rpm,
            });
        }
        Ok(Sweep { points, summary })
    }

    /// The sustained rubbing speed of a sweep of `speeds_rpm` (docs/model.md §5.3 step 4) without
    /// sweeping all of them: the points are evaluated from the top down to the highest one
    /// without contact, and the band search runs on that stretch only. The refinement of an
    /// interval depends on nothing outside it, so this is exactly the
    /// [`SweepSummary::sustained_rubbing_rpm`] of [`Self::sweep`] on the same speeds.
    pub fn sustained_rubbing_speed(
        &self,
        speeds_rpm: &[f64],
        observer: &dyn SweepObserver,
    ) -> Result<Option<f64>, SweepError> {
        let speeds = sorted_speeds(speeds_rpm)?;
        let top = speeds[speeds.len() - 1];
        let mut stretch: Vec<Probe> = Vec::new();
        for &rpm in speeds.iter().rev() {
            if observer.cancelled() {
                return Err(SweepError::Cancelled);
            }
            let mut probe = Probe::new(rpm, self.signature(rpm));
            if probe.contact.is_none() {
                probe.contact = Some(self.touches(rpm)?);
            }
            let touches = probe.contact == Some(true);
            stretch.push(probe);
            if !touches {
                break;
            }
        }
        stretch.reverse();
        if stretch.last().and_then(|p| p.contact) != Some(true) {
            return Ok(None);
        }
        let bands = contact_bands(&stretch, &PackProber::new(self, observer))?;
        Ok(rubbing_speeds(&bands, top).1)
    }
}

/// `speeds_rpm` checked (positive, finite, at least one) and sorted ascending.
fn sorted_speeds(speeds_rpm: &[f64]) -> Result<Vec<f64>, SweepError> {
    let mut speeds = speeds_rpm.to_vec();
    if let Some(bad) = speeds.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
        return Err(DesignError::new(
            "speeds_rpm",
            format!("{bad} is not a positive finite speed"),
        )
        .into());
    }
    if speeds.is_empty() {
        return Err(DesignError::new("speeds_rpm", "needs at least one speed").into());
    }
    speeds.sort_by(f64::total_cmp);
    Ok(speeds)
}

/// Evaluates the pack at one friction-plate speed (docs/model.md §5.3, §6).
pub fn evaluate_speed(design: &Design, speed_rpm: f64) -> Result<SpeedPoint, SweepError> {
    Pack::new(design)?.evaluate(speed_rpm)
}

/// Sweeps the given speeds (any order; the result is sorted ascending) in parallel on the
/// current rayon pool. The result is bit-identical whatever the number of threads.
pub fn sweep(
    design: &Design,
    speeds_rpm: &[f64],
    observer: &dyn SweepObserver,
) -> Result<Sweep, SweepError> {
    Pack::new(design)?.sweep(speeds_rpm, observer)
}

/// Speeds `from, from + step, …` up to and including `to` (within 1e-9 of a step).
pub fn speed_grid(from_rpm: f64, to_rpm: f64, step_rpm: f64) -> Vec<f64> {
    let n = ((to_rpm - from_rpm) / step_rpm + 1e-9).floor() as usize;
    (0..=n).map(|k| from_rpm + k as f64 * step_rpm).collect()
}
