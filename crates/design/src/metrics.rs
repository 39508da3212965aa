//! Everything reported for one groove design (MODEL.md §7 "Objectives"): T_s, T_high, and for
//! reporting n_c and the mean power loss from a sweep on a 100 rpm grid up to max_rpm, plus ψ
//! and the constraint values.

use serde::{Deserialize, Serialize};
use wetclutch_engine::groove::{GrooveLimits, GrooveShape};
use wetclutch_engine::{speed_grid, Design, Pack, SweepError};

/// Step of the reporting sweep that gives n_c and the mean power loss (MODEL.md §7).
pub const REPORT_GRID_STEP_RPM: f64 = 100.0;

/// Speeds at which the objectives are taken.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectiveSettings {
    /// T_s is the viscous peak on 10…low_speed_max_rpm (MODEL.md §6); default 2000.
    pub low_speed_max_rpm: f64,
    /// T_high = T(max_rpm); default 5000.
    pub max_rpm: f64,
}

impl Default for ObjectiveSettings {
    fn default() -> Self {
        Self {
            low_speed_max_rpm: 2000.0,
            max_rpm: 5000.0,
        }
    }
}

/// One constraint of MODEL.md §2 with its value, limit and violation (0 = met).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Constraint {
    pub name: String,
    pub value: f64,
    pub limit: f64,
    pub violation: f64,
}

/// The true-model figures of one design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignMetrics {
    pub peak_low_speed_torque_nm: f64,
    pub peak_low_speed_rpm: f64,
    /// Total torque at max_rpm.
    pub torque_high_nm: f64,
    /// From the 100 rpm reporting sweep; `None` if it never rubs up to max_rpm.
    pub critical_rubbing_rpm: Option<f64>,
    pub mean_power_loss_w: f64,
    pub contact_area_coefficient: f64,
    pub constraints: Vec<Constraint>,
    pub feasible: bool,
}

/// The constraint values of a design's grooves (a smooth plate has ψ = 1 and no groove).
pub fn constraints(design: &Design, limits: &GrooveLimits) -> Vec<Constraint> {
    let Some(g) = &design.grooves else {
        return Vec::new();
    };
    let geometry = &design.geometry;
    match GrooveShape::geometry_only(g, geometry.inner_radius_m, geometry.outer_radius_m) {
        Ok(shape) => shape
            .constraints(limits)
            .into_iter()
            .map(|c| Constraint {
                name: c.name.to_string(),
                value: c.value,
                limit: c.limit,
                violation: c.violation,
            })
            .collect(),
        Err(e) => vec![Constraint {
            name: format!("valid_geometry ({e})"),
            value: 1.0,
            limit: 0.0,
            violation: 1.0,
        }],
    }
}

/// T_s and T_high of a pack (the two objectives of MODEL.md §7).
pub fn objectives(
    pack: &Pack,
    settings: &ObjectiveSettings,
) -> Result<(f64, f64, f64), SweepError> {
    let (peak, peak_rpm) = pack.peak_low_speed();
    let high = pack.evaluate(settings.max_rpm)?.torque_total_nm;
    Ok((peak, peak_rpm, high))
}

/// All reported figures of `design` (which already carries `low_speed_max_rpm` in its model
/// options): objectives, the 100 rpm reporting sweep up to max_rpm, ψ and constraints.
pub fn evaluate_metrics(
    design: &Design,
    settings: &ObjectiveSettings,
    limits: &GrooveLimits,
) -> Result<DesignMetrics, SweepError> {
    let pack = Pack::new(design)?;
    let grid = speed_grid(REPORT_GRID_STEP_RPM, settings.max_rpm, REPORT_GRID_STEP_RPM);
    let sweep = pack.sweep(&grid, &())?;
    // T_high is the total torque at max_rpm alone; reuse the sweep's point when the grid
    // contains that speed exactly (the evaluation is deterministic, so it is the same number).
    let torque_high_nm = match sweep
        .points
        .iter()
        .find(|p| p.speed_rpm == settings.max_rpm)
    {
        Some(p) => p.torque_total_nm,
        None => pack.evaluate(settings.max_rpm)?.torque_total_nm,
    };
    let constraints = constraints(design, limits);
    let feasible = constraints.iter().all(|c| c.violation == 0.0);
    Ok(DesignMetrics {
        peak_low_speed_torque_nm: sweep.summary.peak_low_speed_torque_nm,
        peak_low_speed_rpm: sweep.summary.peak_low_speed_rpm,
        torque_high_nm,
        critical_rubbing_rpm: sweep.summary.critical_rubbing_rpm,
        mean_power_loss_w: sweep.summary.mean_power_loss_w,
        contact_area_coefficient: pack.contact_area_coefficient(),
        constraints,
        feasible,
    })
}
