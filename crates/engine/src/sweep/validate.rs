//! The engine's own guard on a design (docs/model.md §2).

use super::pack::PEAK_SCAN_STEP_RPM;
use crate::design::Design;
use crate::error::DesignError;
use std::f64::consts::PI;

/// Rejects what breaks the formulas (docs/model.md §2): the service validates user ranges earlier;
/// this is the engine's own guard, so that no input can make it panic.
pub(super) fn validate(d: &Design) -> Result<(), DesignError> {
    let g = &d.geometry;
    let positive = |v: f64, field: &str| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(DesignError::new(field, "must be a positive finite number"))
        }
    };
    positive(g.inner_radius_m, "geometry.inner_radius_mm")?;
    positive(g.outer_radius_m, "geometry.outer_radius_mm")?;
    if g.inner_radius_m >= g.outer_radius_m {
        return Err(DesignError::new(
            "geometry.outer_radius_mm",
            "must be greater than inner_radius_mm",
        ));
    }
    if g.friction_plates == 0 {
        return Err(DesignError::new(
            "geometry.friction_plates",
            "must be at least 1",
        ));
    }
    positive(g.clearance_m, "geometry.clearance_mm")?;
    if let Some(list) = &g.clearances_m {
        if list.len() != 2 * g.friction_plates as usize {
            return Err(DesignError::new(
                "geometry.clearances_mm",
                format!(
                    "needs 2·friction_plates = {} values, got {}",
                    2 * g.friction_plates,
                    list.len()
                ),
            ));
        }
        if list.iter().any(|h| !(h.is_finite() && *h > 0.0)) {
            return Err(DesignError::new(
                "geometry.clearances_mm",
                "every clearance must be positive and finite",
            ));
        }
    }
    positive(g.plate_thickness_m, "geometry.plate_thickness_mm")?;
    positive(g.plate_density_kg_m3, "geometry.plate_density_kg_m3")?;
    let o = &d.oil;
    positive(o.viscosity_pa_s, "oil.viscosity_pa_s")?;
    positive(o.density_kg_m3, "oil.density_kg_m3")?;
    positive(o.air_viscosity_pa_s, "oil.air_viscosity_pa_s")?;
    if !(o.surface_tension_n_m.is_finite() && o.surface_tension_n_m >= 0.0) {
        return Err(DesignError::new(
            "oil.surface_tension_n_m",
            "must be a non-negative finite number",
        ));
    }
    if !(o.contact_angle_rad.is_finite() && (0.0..=PI).contains(&o.contact_angle_rad)) {
        return Err(DesignError::new(
            "oil.contact_angle_deg",
            "must be between 0 and 180",
        ));
    }
    positive(d.operation.supply_flow_m3_s, "operation.supply_flow_l_min")?;
    if !d.operation.steel_speed_rad_s.is_finite() {
        return Err(DesignError::new(
            "operation.steel_speed_rpm",
            "must be finite",
        ));
    }
    let dy = &d.dynamics;
    let non_negative = |v: f64, field: &str| {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(DesignError::new(
                field,
                "must be a non-negative finite number",
            ))
        }
    };
    non_negative(dy.wobble_rad, "dynamics.wobble_mrad")?;
    non_negative(dy.axial_force_n, "dynamics.axial_force_n")?;
    positive(dy.axial_order, "dynamics.axial_order")?;
    positive(dy.contact_stiffness_n_m, "dynamics.contact_stiffness_n_m")?;
    non_negative(dy.contact_damping_n_s_m, "dynamics.contact_damping_n_s_m")?;
    non_negative(dy.friction_coefficient, "dynamics.friction_coefficient")?;
    let m = &d.model;
    if !m.pump_coefficient.is_finite() {
        return Err(DesignError::new("model.pump_coefficient", "must be finite"));
    }
    if m.radial_nodes < 3 {
        return Err(DesignError::new(
            "model.radial_nodes",
            "needs at least 3 nodes",
        ));
    }
    if m.strips < 4 {
        return Err(DesignError::new("model.strips", "needs at least 4 strips"));
    }
    if m.revolutions == 0 {
        return Err(DesignError::new("model.revolutions", "must be at least 1"));
    }
    if !(m.low_speed_max_rpm.is_finite() && m.low_speed_max_rpm >= PEAK_SCAN_STEP_RPM) {
        return Err(DesignError::new(
            "model.low_speed_max_rpm",
            "must be at least 10 rpm",
        ));
    }
    Ok(())
}
