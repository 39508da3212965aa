//! The one conversion from user units to the engine's SI design (docs/model.md: "converted once at
//! the boundary").

use wetclutch_engine::oil::OilGrade;
use wetclutch_engine::{
    rpm_to_rad_s, Design, Dynamics, Geometry, Grooves, InitialProfile, ModelOptions, Oil,
    Operation, SweepError,
};

use super::{DesignSpec, FieldError, InitialProfileSpec};

/// Speed at which the engine is asked to judge a design: low enough that nothing rubs and the
/// evaluation is cheap. Validity of a design does not depend on speed.
const VERDICT_RPM: f64 = 10.0;

/// The engine's verdict on a converted design: only an explicit `DesignError` (the formulas
/// are undefined for it, e.g. γ ≥ 1 along a curved groove) rejects it, named in request terms.
/// Any other outcome is left for the job to report, with its speed.
pub fn engine_verdict(design: &Design) -> Result<(), FieldError> {
    match wetclutch_engine::evaluate_speed(design, VERDICT_RPM) {
        Err(SweepError::Invalid(e)) => Err(FieldError::from(&e)),
        _ => Ok(()),
    }
}

const MM: f64 = 1e-3;
/// 1 L/min in m³/s.
const L_MIN: f64 = 1e-3 / 60.0;

impl DesignSpec {
    /// Validates and converts, with errors named as in a request (`design.…`).
    pub fn engine_design(&self) -> Result<Design, Vec<FieldError>> {
        self.to_engine()
            .map_err(|errs| errs.into_iter().map(|e| e.prefixed("design")).collect())
    }

    /// [`Self::engine_design`], then the engine's verdict ([`engine_verdict`]). CPU work of
    /// milliseconds.
    pub fn checked_engine_design(&self) -> Result<Design, Vec<FieldError>> {
        let design = self.engine_design()?;
        engine_verdict(&design).map_err(|e| vec![e])?;
        Ok(design)
    }

    /// The oil at the design's temperature (docs/model.md §1): μ and ρ from the grade unless given.
    pub fn engine_oil(&self) -> Oil {
        let o = &self.oil;
        let grade = OilGrade {
            nu40_mm2_s: o.nu40_mm2_s,
            nu100_mm2_s: o.nu100_mm2_s,
            density15_kg_m3: o.density15_kg_m3,
        };
        let density = o
            .density_kg_m3
            .unwrap_or_else(|| grade.density_kg_m3(o.temperature_c));
        let viscosity = o.viscosity_pa_s.unwrap_or_else(|| {
            // μ = ν·ρ with the grade's ν and the density actually used.
            grade.kinematic_viscosity_mm2_s(o.temperature_c) * 1e-6 * density
        });
        Oil {
            viscosity_pa_s: viscosity,
            density_kg_m3: density,
            air_viscosity_pa_s: o.air_viscosity_pa_s,
            surface_tension_n_m: o.surface_tension_n_m,
            contact_angle_rad: o.contact_angle_deg.to_radians(),
        }
    }

    /// Validates and converts to the engine's SI design.
    pub fn to_engine(&self) -> Result<Design, Vec<FieldError>> {
        self.validate()?;
        let g = &self.geometry;
        let geometry = Geometry {
            inner_radius_m: g.inner_radius_mm * MM,
            outer_radius_m: g.outer_radius_mm * MM,
            friction_plates: g.friction_plates,
            clearance_m: g.clearance_mm * MM,
            clearances_m: g
                .clearances_mm
                .as_ref()
                .map(|v| v.iter().map(|h| h * MM).collect()),
            plate_thickness_m: g.plate_thickness_mm * MM,
            plate_density_kg_m3: g.plate_density_kg_m3,
        };
        let grooves = self.grooves.as_ref().map(|gr| Grooves {
            count: gr.count,
            depth_m: gr.depth_mm * MM,
            width_m: gr.width_mm * MM,
            dam_ratio: gr.dam_ratio,
            initial: match &gr.profile.initial {
                InitialProfileSpec::Radial => InitialProfile::Radial,
                InitialProfileSpec::Spiral70 => InitialProfile::Spiral70,
                InitialProfileSpec::Nodes(nodes) => InitialProfile::Nodes(
                    nodes
                        .iter()
                        .map(|[r, th]| (r * MM, th.to_radians()))
                        .collect(),
                ),
            },
            offsets_rad: gr.profile.offsets_deg.map(f64::to_radians),
        });
        let d = &self.dynamics;
        let m = &self.model;
        Ok(Design {
            geometry,
            grooves,
            oil: self.engine_oil(),
            operation: Operation {
                supply_flow_m3_s: self.operation.supply_flow_l_min * L_MIN,
                steel_speed_rad_s: rpm_to_rad_s(self.operation.steel_speed_rpm),
            },
            dynamics: Dynamics {
                wobble_rad: d.wobble_mrad * 1e-3,
                axial_force_n: d.axial_force_n,
                axial_order: d.axial_order,
                contact_stiffness_n_m: d.contact_stiffness_n_m,
                contact_damping_n_s_m: d.contact_damping_n_s_m,
                friction_coefficient: d.friction_coefficient,
            },
            model: ModelOptions {
                pump_coefficient: m.pump_coefficient,
                radial_nodes: m.radial_nodes as usize,
                strips: m.strips as usize,
                revolutions: m.revolutions,
                low_speed_max_rpm: m.low_speed_max_rpm,
                rub_solver: m.rub_solver.into(),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::Preset;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
    }

    #[test]
    fn reference_spec_converts_to_the_engine_reference_design() {
        let ours = DesignSpec::default().to_engine().unwrap();
        let engine = Design::default();
        assert_eq!(
            ours.geometry.friction_plates,
            engine.geometry.friction_plates
        );
        assert!(close(
            ours.geometry.inner_radius_m,
            engine.geometry.inner_radius_m
        ));
        assert!(close(
            ours.geometry.outer_radius_m,
            engine.geometry.outer_radius_m
        ));
        assert!(close(
            ours.geometry.clearance_m,
            engine.geometry.clearance_m
        ));
        assert!(close(ours.oil.viscosity_pa_s, engine.oil.viscosity_pa_s));
        assert!(close(ours.oil.density_kg_m3, engine.oil.density_kg_m3));
        assert!(close(
            ours.operation.supply_flow_m3_s,
            engine.operation.supply_flow_m3_s
        ));
        assert!(close(ours.dynamics.wobble_rad, engine.dynamics.wobble_rad));
        assert_eq!(ours.model, engine.model);
        assert_eq!(ours.grooves, engine.grooves);
    }

    #[test]
    fn presets_map_to_engine_presets() {
        assert_eq!(Preset::Smooth.design().to_engine().unwrap().grooves, None);
        assert_eq!(
            Preset::Spiral70.design().to_engine().unwrap().grooves,
            Some(Grooves::spiral70())
        );
    }

    #[test]
    fn given_viscosity_overrides_the_grade() {
        let mut d = DesignSpec::default();
        d.oil.viscosity_pa_s = Some(0.05);
        d.oil.density_kg_m3 = Some(900.0);
        let oil = d.to_engine().unwrap().oil;
        assert_eq!(oil.viscosity_pa_s, 0.05);
        assert_eq!(oil.density_kg_m3, 900.0);
    }
}
