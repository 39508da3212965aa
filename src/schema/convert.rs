//! The one conversion from user units to the engine's SI design (docs/model.md: "converted once at
//! the boundary").

use wetclutch_engine::oil::OilGrade;
use wetclutch_engine::{
    rad_s_to_rpm, rpm_to_rad_s, Design, Dynamics, Geometry, Grooves, InitialProfile, ModelOptions,
    Oil, Operation, Pack, RubSolver, REFERENCE_CONTACT_ANGLE_DEG, REFERENCE_OIL_TEMPERATURE_C,
};

use super::{
    DesignSpec, DynamicsSpec, FieldError, GeometrySpec, GroovesSpec, InitialProfileSpec, ModelSpec,
    OilSpec, OperationSpec, ProfileSpec, RubSolverSpec,
};

/// The engine's verdict on a converted design: only an explicit `DesignError` (the formulas
/// are undefined for it, e.g. γ ≥ 1 along a curved groove) rejects it, named in request terms.
/// Every such error comes from setting up the pack (its checks and its grooves), before any
/// speed is evaluated, so the verdict evaluates none: it costs microseconds whatever the
/// design's speeds and dynamics (an evaluation, even at 10 rpm, could run a rub simulation of
/// seconds). Anything an evaluation finds is left for the job to report, with its speed.
pub fn engine_verdict(design: &Design) -> Result<(), FieldError> {
    Pack::new(design)
        .map(|_| ())
        .map_err(|e| e.prefixed("design"))
}

const MM: f64 = 1e-3;
/// 1 L/min in m³/s.
const L_MIN: f64 = 1e-3 / 60.0;
/// 1 mrad in rad.
const MRAD: f64 = 1e-3;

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
                wobble_rad: d.wobble_mrad * MRAD,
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

/// The way back, SI to user units: the schema's defaults are the engine's own reference design
/// (docs/model.md §8) read through these, so the reference is written once, in the library.
/// Each divides by the unit [`DesignSpec::to_engine`] multiplies by, so the reference design
/// converts back to the engine's values exactly (tested below); angles, whose way back is not
/// exact, come from the engine's reference in degrees.
impl GeometrySpec {
    pub(super) fn from_engine(g: &Geometry) -> Self {
        Self {
            inner_radius_mm: g.inner_radius_m / MM,
            outer_radius_mm: g.outer_radius_m / MM,
            friction_plates: g.friction_plates,
            clearance_mm: g.clearance_m / MM,
            clearances_mm: g
                .clearances_m
                .as_ref()
                .map(|v| v.iter().map(|h| h / MM).collect()),
            plate_thickness_mm: g.plate_thickness_m / MM,
            plate_density_kg_m3: g.plate_density_kg_m3,
        }
    }
}

impl GroovesSpec {
    pub(super) fn from_engine(g: &Grooves) -> Self {
        Self {
            count: g.count,
            depth_mm: g.depth_m / MM,
            width_mm: g.width_m / MM,
            dam_ratio: g.dam_ratio,
            profile: ProfileSpec {
                initial: match &g.initial {
                    InitialProfile::Radial => InitialProfileSpec::Radial,
                    InitialProfile::Spiral70 => InitialProfileSpec::Spiral70,
                    InitialProfile::Nodes(nodes) => InitialProfileSpec::Nodes(
                        nodes
                            .iter()
                            .map(|&(r, th)| [r / MM, th.to_degrees()])
                            .collect(),
                    ),
                },
                offsets_deg: g.offsets_rad.map(f64::to_degrees),
            },
        }
    }
}

impl OilSpec {
    /// The engine's reference oil: its grade at [`REFERENCE_OIL_TEMPERATURE_C`], with the
    /// interface properties of [`Oil::default`]. μ and ρ are left to the grade, which is how
    /// the engine derives them too.
    pub(super) fn from_engine_reference() -> Self {
        let grade = OilGrade::reference();
        let oil = Oil::default();
        Self {
            temperature_c: REFERENCE_OIL_TEMPERATURE_C,
            nu40_mm2_s: grade.nu40_mm2_s,
            nu100_mm2_s: grade.nu100_mm2_s,
            density15_kg_m3: grade.density15_kg_m3,
            viscosity_pa_s: None,
            density_kg_m3: None,
            surface_tension_n_m: oil.surface_tension_n_m,
            // Not `oil.contact_angle_rad.to_degrees()`: 30° → rad → ° is 29.999999999999996.
            contact_angle_deg: REFERENCE_CONTACT_ANGLE_DEG,
            air_viscosity_pa_s: oil.air_viscosity_pa_s,
        }
    }
}

impl OperationSpec {
    pub(super) fn from_engine(o: &Operation) -> Self {
        Self {
            supply_flow_l_min: o.supply_flow_m3_s / L_MIN,
            steel_speed_rpm: rad_s_to_rpm(o.steel_speed_rad_s),
        }
    }
}

impl DynamicsSpec {
    pub(super) fn from_engine(d: &Dynamics) -> Self {
        Self {
            wobble_mrad: d.wobble_rad / MRAD,
            axial_force_n: d.axial_force_n,
            axial_order: d.axial_order,
            contact_stiffness_n_m: d.contact_stiffness_n_m,
            contact_damping_n_s_m: d.contact_damping_n_s_m,
            friction_coefficient: d.friction_coefficient,
        }
    }
}

impl ModelSpec {
    pub(super) fn from_engine(m: &ModelOptions) -> Self {
        Self {
            pump_coefficient: m.pump_coefficient,
            // The engine's defaults are small counts; the schema's ranges bound them far below
            // u32::MAX, which a test of the defaults would catch first.
            radial_nodes: m.radial_nodes as u32,
            strips: m.strips as u32,
            revolutions: m.revolutions,
            low_speed_max_rpm: m.low_speed_max_rpm,
            rub_solver: m.rub_solver.into(),
        }
    }
}

impl From<RubSolver> for RubSolverSpec {
    fn from(s: RubSolver) -> Self {
        match s {
            RubSolver::Auto => RubSolverSpec::Auto,
            RubSolver::Simulate => RubSolverSpec::Simulate,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::Preset;

    /// The schema's defaults are read from the engine, and the one conversion takes them back
    /// to the engine's reference design exactly: every field bit for bit, the viscosity to the
    /// last bits (the engine evaluates μ = ν·ρ in one function, the schema in two steps).
    #[test]
    fn reference_spec_converts_to_the_engine_reference_design() {
        let mut ours = DesignSpec::default().to_engine().unwrap();
        let engine = Design::default();
        let (mu, mu_ref) = (ours.oil.viscosity_pa_s, engine.oil.viscosity_pa_s);
        assert!(
            (mu - mu_ref).abs() <= 4.0 * f64::EPSILON * mu_ref,
            "{mu} vs {mu_ref}"
        );
        ours.oil.viscosity_pa_s = mu_ref;
        assert_eq!(ours, engine);
    }

    /// The defaults as docs/model.md §8 prints them, in user units: the way back from SI does
    /// not leave a trailing 0.000…01 in the OpenAPI document's defaults.
    #[test]
    fn reference_spec_reads_as_docs_model_section_8() {
        let d = DesignSpec::default();
        let g = &d.geometry;
        assert_eq!(
            (
                g.inner_radius_mm,
                g.outer_radius_mm,
                g.clearance_mm,
                g.plate_thickness_mm
            ),
            (70.0, 100.0, 0.2, 2.5)
        );
        let gr = d.grooves.as_ref().unwrap();
        assert_eq!((gr.count, gr.depth_mm, gr.width_mm), (18, 0.5, 3.0));
        assert_eq!((d.oil.temperature_c, d.oil.contact_angle_deg), (40.0, 30.0));
        assert_eq!(d.operation.supply_flow_l_min, 1.5);
        assert_eq!(d.dynamics.wobble_mrad, 8.0);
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
