//! A pack: a validated design with its speed-independent parts, and its evaluation at one speed
//! (docs/model.md §5.1–§5.3, §6).

use super::probes::SignatureBuilder;
use super::validate::validate;
use super::SpeedPoint;
use crate::bands::Probe;
use crate::design::{Design, RubPath};
use crate::dynamics::{plate_response_with, Detail, PlateDynamicsInput};
use crate::error::{DesignError, SweepError};
use crate::film::{
    Clearance, FilmConditions, FilmScratch, FilmSolution, FilmSolver, GapNodes, RadialGrid,
};
use crate::fluid::{strip_angles, PlateFluid};
use crate::groove::GrooveShape;
use crate::rpm_to_rad_s;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Step of the dedicated T_s scan (docs/model.md §6).
pub(super) const PEAK_SCAN_STEP_RPM: f64 = 10.0;

/// One distinct friction plate of the pack: its nominal gaps and how many plates share them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PlateGaps {
    pub(super) lower_m: f64,
    pub(super) upper_m: f64,
    pub(super) count: u32,
}

/// A validated design, ready to be evaluated at any speed.
#[derive(Debug, Clone)]
pub struct Pack {
    pub(super) design: Design,
    pub(super) grid: RadialGrid,
    pub(super) angles: Vec<(f64, f64)>,
    pub(super) plates: Vec<PlateGaps>,
    /// h₀: the mean clearance, the scale of steps and tolerances (§0).
    pub(super) clearance_scale_m: f64,
    pub(super) mass_kg: f64,
    polar_inertia_kg_m2: f64,
    diametral_inertia_kg_m2: f64,
    pub(super) contact_area_coefficient: f64,
}

/// Everything computed for one distinct plate at one speed.
pub(super) struct PlateAtSpeed {
    pub(super) lower: FilmSolution,
    pub(super) upper: FilmSolution,
    pub(super) response: crate::dynamics::PlateDynamicsResult,
    pub(super) k_zz: f64,
    pub(super) c_zz: f64,
    pub(super) k_aa: f64,
    pub(super) c_aa: f64,
}

impl Pack {
    /// Validates the design (formula-breaking inputs only, docs/model.md §2) and precomputes the
    /// speed-independent parts.
    pub fn new(design: &Design) -> Result<Self, DesignError> {
        validate(design)?;
        let g = &design.geometry;
        let (r_i, r_o) = (g.inner_radius_m, g.outer_radius_m);
        let groove = design
            .grooves
            .as_ref()
            .map(|gr| GrooveShape::new(gr, r_i, r_o))
            .transpose()?;
        let contact_area_coefficient = groove
            .as_ref()
            .map_or(1.0, GrooveShape::contact_area_coefficient);
        let grid = RadialGrid::new(r_i, r_o, design.model.radial_nodes, groove);
        let (plates, clearance_scale_m) = distinct_plates(design);
        // §5.2: m = ρ_p π (r_o² − r_i²) t_p, I_p = m (r_o² + r_i²)/2, I_d = I_p/2 + m t_p²/12.
        let t = g.plate_thickness_m;
        let mass_kg = g.plate_density_kg_m3 * PI * (r_o * r_o - r_i * r_i) * t;
        let polar = mass_kg * (r_o * r_o + r_i * r_i) / 2.0;
        Ok(Self {
            design: design.clone(),
            grid,
            angles: strip_angles(design.model.strips),
            plates,
            clearance_scale_m,
            mass_kg,
            polar_inertia_kg_m2: polar,
            diametral_inertia_kg_m2: polar / 2.0 + mass_kg * t * t / 12.0,
            contact_area_coefficient,
        })
    }

    pub fn design(&self) -> &Design {
        &self.design
    }

    /// ψ of the friction plate (1 for a smooth plate).
    pub fn contact_area_coefficient(&self) -> f64 {
        self.contact_area_coefficient
    }

    /// The groove of the friction plate, if any.
    pub fn groove(&self) -> Option<&GrooveShape> {
        self.grid.groove()
    }

    /// Film conditions of every gap at friction-plate speed `rpm` (§0, §1, §3).
    pub(super) fn conditions(&self, rpm: f64) -> FilmConditions {
        let d = &self.design;
        FilmConditions {
            viscosity_pa_s: d.oil.viscosity_pa_s,
            density_kg_m3: d.oil.density_kg_m3,
            air_viscosity_pa_s: d.oil.air_viscosity_pa_s,
            meniscus_coefficient_n_m: 2.0
                * d.oil.surface_tension_n_m
                * d.oil.contact_angle_rad.cos(),
            steel_speed_rad_s: d.operation.steel_speed_rad_s,
            plate_speed_rad_s: rpm_to_rad_s(rpm),
            flow_m3_s: d.operation.supply_flow_m3_s / (2.0 * f64::from(d.geometry.friction_plates)),
            pump_coefficient: d.model.pump_coefficient,
        }
    }

    /// Viscous torque N_f·(T_v,u + T_v,l) of the pack at the nominal clearances (§6), the
    /// quantity whose peak is T_s.
    pub fn viscous_torque_nominal(&self, rpm: f64) -> f64 {
        let gaps = self.nominal_gaps();
        self.viscous_torque_of_gaps(rpm, &gaps, &mut FilmScratch::for_grid(&self.grid))
    }

    /// Every distinct plate's count and its (lower, upper) gaps at the nominal clearances, as
    /// speed-independent node properties ([`FilmSolver::gap_nodes`]; the upper gap `None`
    /// where it equals the lower).
    fn nominal_gaps(&self) -> Vec<(u32, GapNodes, Option<GapNodes>)> {
        // The node properties depend on the oil and the clearance, not on the speed.
        let solver = FilmSolver {
            grid: &self.grid,
            conditions: self.conditions(0.0),
        };
        self.plates
            .iter()
            .map(|p| {
                let lower = solver.gap_nodes(Clearance::uniform(p.lower_m));
                let upper = (p.upper_m != p.lower_m)
                    .then(|| solver.gap_nodes(Clearance::uniform(p.upper_m)));
                (p.count, lower, upper)
            })
            .collect()
    }

    /// [`Self::viscous_torque_nominal`] of the gaps of [`Self::nominal_gaps`], in the buffers
    /// of `scratch`. The torque needs no dynamic pressure, so the solves leave out the squeeze
    /// problem (M2), and the nodes' speed-independent properties are computed once for all the
    /// speeds of [`Self::peak_low_speed`]: the same torques bit for bit (§5.1, §6), at a
    /// fraction of the cost.
    fn viscous_torque_of_gaps(
        &self,
        rpm: f64,
        gaps: &[(u32, GapNodes, Option<GapNodes>)],
        scratch: &mut FilmScratch,
    ) -> f64 {
        let solver = FilmSolver {
            grid: &self.grid,
            conditions: self.conditions(rpm),
        };
        gaps.iter()
            .map(|(count, lower, upper)| {
                let lower = solver.solve_static_gap(lower, scratch).torque_nm();
                let upper = match upper {
                    Some(upper) => solver.solve_static_gap(upper, scratch).torque_nm(),
                    None => lower,
                };
                f64::from(*count) * (lower + upper)
            })
            .sum()
    }

    /// T_s and its speed: the peak of [`Self::viscous_torque_nominal`] on a 10 rpm grid from
    /// 10 rpm to `low_speed_max_rpm` (§6), independent of any sweep grid. Ties keep the lowest
    /// speed.
    pub fn peak_low_speed(&self) -> (f64, f64) {
        let n = (self.design.model.low_speed_max_rpm / PEAK_SCAN_STEP_RPM)
            .floor()
            .max(1.0) as usize;
        let gaps = self.nominal_gaps();
        let torques: Vec<(f64, f64)> = (1..=n)
            .into_par_iter()
            .map_init(
                || FilmScratch::for_grid(&self.grid),
                |scratch, k| {
                    let rpm = k as f64 * PEAK_SCAN_STEP_RPM;
                    (self.viscous_torque_of_gaps(rpm, &gaps, scratch), rpm)
                },
            )
            .collect();
        torques
            .into_iter()
            .fold((f64::NEG_INFINITY, 0.0), |best, t| {
                if t.0 > best.0 {
                    t
                } else {
                    best
                }
            })
    }

    /// One distinct plate at one speed: equilibrium, K and C, films, dynamics (§5.1–5.3).
    pub(super) fn plate_at(
        &self,
        plate: &PlateGaps,
        conditions: FilmConditions,
        detail: Detail,
    ) -> PlateAtSpeed {
        let (input, lower, upper) = self.plate_state(plate, conditions);
        let (k, c) = (&input.stiffness, &input.damping);
        PlateAtSpeed {
            lower,
            upper,
            response: plate_response_with(&input, detail),
            k_zz: k[(0, 0)],
            c_zz: c[(0, 0)],
            k_aa: k[(1, 1)],
            c_aa: c[(1, 1)],
        }
    }

    /// The equilibrium films of one plate and the input of its dynamics (§5.1–5.2).
    fn plate_state(
        &self,
        plate: &PlateGaps,
        conditions: FilmConditions,
    ) -> (PlateDynamicsInput, FilmSolution, FilmSolution) {
        let d = &self.design;
        let solver = FilmSolver {
            grid: &self.grid,
            conditions,
        };
        let mut fluid = PlateFluid::new(solver, plate.lower_m, plate.upper_m, &self.angles);
        let h0 = self.clearance_scale_m;
        let r_o = d.geometry.outer_radius_m;
        let z_eq = fluid.equilibrium_z(h0);
        let (k, c) = fluid.stiffness_damping(z_eq);
        let (lower_gap, upper_gap) = fluid.axisymmetric_gaps(z_eq);
        let lower = fluid.film(lower_gap);
        let upper = fluid.film(upper_gap);
        let input = PlateDynamicsInput {
            mass_kg: self.mass_kg,
            diametral_inertia_kg_m2: self.diametral_inertia_kg_m2,
            polar_inertia_kg_m2: self.polar_inertia_kg_m2,
            plate_speed_rad_s: conditions.plate_speed_rad_s,
            stiffness: k,
            damping: c,
            equilibrium_z_m: z_eq,
            upper_clearance_m: plate.upper_m,
            lower_clearance_m: plate.lower_m,
            clearance_scale_m: h0,
            outer_radius_m: r_o,
            dynamics: d.dynamics.clone(),
            revolutions: d.model.revolutions,
            rub_solver: d.model.rub_solver,
        };
        (input, lower, upper)
    }

    /// The dynamics input of the first plate at `rpm`, for the tests of the dynamics on real
    /// films.
    #[cfg(test)]
    pub(crate) fn first_plate_input(&self, rpm: f64) -> PlateDynamicsInput {
        self.plate_state(&self.plates[0], self.conditions(rpm)).0
    }

    /// The pack at one friction-plate speed (docs/model.md §5.3, §6). Torques are for the whole
    /// pack; r_e and p_in for the lower gap of the first plate; K and C for the first plate.
    /// With unequal plates the collision-torque peak is the sum of the plates' peaks (an upper
    /// bound: their peaks need not coincide in time), and the rim approach and stability
    /// margin are the worst plate's.
    pub fn evaluate(&self, rpm: f64) -> Result<SpeedPoint, SweepError> {
        self.evaluate_probe(rpm).map(|(point, _)| point)
    }

    /// [`Self::evaluate`] as a probe of the band search (docs/model.md §5.3 step 4).
    pub(super) fn evaluate_probe(&self, rpm: f64) -> Result<(SpeedPoint, Probe), SweepError> {
        if !(rpm.is_finite() && rpm > 0.0) {
            return Err(DesignError::new("speed_rpm", "must be a positive finite speed").into());
        }
        let conditions = self.conditions(rpm);
        let per_plate: Vec<PlateAtSpeed> = self
            .plates
            .iter()
            .map(|p| self.plate_at(p, conditions, Detail::Full))
            .collect();
        let first = &per_plate[0];
        let mut point = SpeedPoint {
            speed_rpm: rpm,
            torque_total_nm: 0.0,
            torque_viscous_nm: 0.0,
            torque_film_nm: 0.0,
            torque_two_phase_nm: 0.0,
            torque_collision_nm: 0.0,
            torque_collision_peak_nm: 0.0,
            power_loss_w: 0.0,
            rupture_radius_m: first.lower.rupture_radius_m,
            inlet_pressure_pa: first.lower.inlet_pressure_pa,
            air_fraction_outer: first.lower.air_fraction_outer,
            rim_approach_m: f64::NEG_INFINITY,
            stability_margin_per_s: f64::NEG_INFINITY,
            contact: false,
            k_zz_n_m: first.k_zz,
            c_zz_n_s_m: first.c_zz,
            k_aa_nm_rad: first.k_aa,
            c_aa_nm_s_rad: first.c_aa,
            rub_solver: RubPath::None,
        };
        let mut signature = SignatureBuilder::new(per_plate.len());
        for (plate, at) in self.plates.iter().zip(&per_plate) {
            let n = f64::from(plate.count);
            point.torque_film_nm += n * (at.lower.torque_film_nm + at.upper.torque_film_nm);
            point.torque_two_phase_nm +=
                n * (at.lower.torque_two_phase_nm + at.upper.torque_two_phase_nm);
            point.torque_collision_nm += n * at.response.collision_torque_mean_nm;
            point.torque_collision_peak_nm += n * at.response.collision_torque_peak_nm;
            point.rim_approach_m = point.rim_approach_m.max(at.response.rim_approach_m);
            point.stability_margin_per_s = point
                .stability_margin_per_s
                .max(at.response.stability_margin_per_s);
            point.contact |= at.response.contact;
            point.rub_solver = point.rub_solver.max(at.response.rub_path);
            signature.add(at);
        }
        // §6: T = Σ_plates [T_v,upper + T_v,lower + T_c], P = T·|Δω|.
        point.torque_viscous_nm = point.torque_film_nm + point.torque_two_phase_nm;
        point.torque_total_nm = point.torque_viscous_nm + point.torque_collision_nm;
        point.power_loss_w = point.torque_total_nm * conditions.slip_rad_s();
        check_finite(&point)?;
        let mut probe = Probe::new(rpm, signature.finish());
        probe.contact = Some(point.contact);
        Ok((point, probe))
    }
}

fn check_finite(p: &SpeedPoint) -> Result<(), SweepError> {
    let fields = [
        ("torque", p.torque_total_nm),
        ("collision torque peak", p.torque_collision_peak_nm),
        ("rupture radius", p.rupture_radius_m),
        ("inlet pressure", p.inlet_pressure_pa),
        ("air fraction", p.air_fraction_outer),
        ("rim approach", p.rim_approach_m),
        ("stability margin", p.stability_margin_per_s),
        ("stiffness", p.k_zz_n_m + p.k_aa_nm_rad),
        ("damping", p.c_zz_n_s_m + p.c_aa_nm_s_rad),
    ];
    match fields.iter().find(|(_, v)| !v.is_finite()) {
        Some((quantity, _)) => Err(SweepError::NonFinite {
            quantity,
            speed_rpm: p.speed_rpm,
        }),
        None => Ok(()),
    }
}

/// The distinct plates of the pack and h₀ (the mean clearance when a list is given, §0).
fn distinct_plates(design: &Design) -> (Vec<PlateGaps>, f64) {
    let g = &design.geometry;
    match &g.clearances_m {
        None => (
            vec![PlateGaps {
                lower_m: g.clearance_m,
                upper_m: g.clearance_m,
                count: g.friction_plates,
            }],
            g.clearance_m,
        ),
        Some(list) => {
            let mean = list.iter().sum::<f64>() / list.len() as f64;
            let mut plates: Vec<PlateGaps> = Vec::new();
            // Plate k has h_l0 = h[2k], h_u0 = h[2k+1] (§6); first-seen order is kept so that
            // plate 0 of the pack is plates[0].
            for pair in list.chunks_exact(2) {
                match plates
                    .iter_mut()
                    .find(|p| p.lower_m == pair[0] && p.upper_m == pair[1])
                {
                    Some(p) => p.count += 1,
                    None => plates.push(PlateGaps {
                        lower_m: pair[0],
                        upper_m: pair[1],
                        count: 1,
                    }),
                }
            }
            (plates, mean)
        }
    }
}
