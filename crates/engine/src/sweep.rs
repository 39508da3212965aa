//! Per-speed evaluation of a pack and the speed sweep (docs/model.md §5.3, §6).
//!
//! A [`Pack`] is a validated design with everything that does not depend on speed computed
//! once: the radial grid with its groove fields, the strip angles, the plate inertia and the
//! distinct plates (plates with identical gaps are evaluated once and counted N times).

use crate::bands::{
    contact_bands, rubbing_speeds, transient_width, transient_width_at_least, ContactBand,
    ContactState, Probe, Prober, Signature,
};
use crate::design::{Design, RubPath};
use crate::dynamics::{plate_response_with, Detail, PlateDynamicsInput};
use crate::error::{DesignError, SweepError};
use crate::film::{
    Clearance, FilmConditions, FilmRegime, FilmScratch, FilmSolution, FilmSolver, RadialGrid,
};
use crate::fluid::{strip_angles, PlateFluid};
use crate::groove::GrooveShape;
use crate::rpm_to_rad_s;
use rayon::prelude::*;
use std::f64::consts::PI;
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

/// Step of the dedicated T_s scan (docs/model.md §6).
const PEAK_SCAN_STEP_RPM: f64 = 10.0;

/// One distinct friction plate of the pack: its nominal gaps and how many plates share them.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PlateGaps {
    lower_m: f64,
    upper_m: f64,
    count: u32,
}

/// A validated design, ready to be evaluated at any speed.
#[derive(Debug, Clone)]
pub struct Pack {
    design: Design,
    grid: RadialGrid,
    angles: Vec<(f64, f64)>,
    plates: Vec<PlateGaps>,
    /// h₀: the mean clearance, the scale of steps and tolerances (§0).
    clearance_scale_m: f64,
    mass_kg: f64,
    polar_inertia_kg_m2: f64,
    diametral_inertia_kg_m2: f64,
    contact_area_coefficient: f64,
}

/// Everything computed for one distinct plate at one speed.
struct PlateAtSpeed {
    lower: FilmSolution,
    upper: FilmSolution,
    response: crate::dynamics::PlateDynamicsResult,
    k_zz: f64,
    c_zz: f64,
    k_aa: f64,
    c_aa: f64,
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
    fn conditions(&self, rpm: f64) -> FilmConditions {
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
        let solver = FilmSolver {
            grid: &self.grid,
            conditions: self.conditions(rpm),
        };
        let mut scratch = FilmScratch::default();
        self.plates
            .iter()
            .map(|p| {
                let lower = solver
                    .solve(Clearance::uniform(p.lower_m), &mut scratch)
                    .torque_nm();
                let upper = if p.upper_m == p.lower_m {
                    lower
                } else {
                    solver
                        .solve(Clearance::uniform(p.upper_m), &mut scratch)
                        .torque_nm()
                };
                f64::from(p.count) * (lower + upper)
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
        let torques: Vec<(f64, f64)> = (1..=n)
            .into_par_iter()
            .map(|k| {
                let rpm = k as f64 * PEAK_SCAN_STEP_RPM;
                (self.viscous_torque_nominal(rpm), rpm)
            })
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
    fn plate_at(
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
        let (k, c) = fluid.stiffness_damping(z_eq, h0, r_o);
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
    fn evaluate_probe(&self, rpm: f64) -> Result<(SpeedPoint, Probe), SweepError> {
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

    /// The contact flag alone at `rpm` (docs/model.md §5.3), as the band search computes it: equal
    /// to [`Self::evaluate`]'s, but a simulated plate stops at its first contact of the last
    /// half.
    pub fn touches(&self, rpm: f64) -> Result<bool, SweepError> {
        self.contact_probe(rpm).map(|(touches, _)| touches)
    }

    /// [`Self::touches`] and the number of plates it simulated.
    fn contact_probe(&self, rpm: f64) -> Result<(bool, usize), SweepError> {
        if !(rpm.is_finite() && rpm > 0.0) {
            return Err(DesignError::new("speed_rpm", "must be a positive finite speed").into());
        }
        let conditions = self.conditions(rpm);
        let mut simulated = 0;
        for p in &self.plates {
            let response = self.plate_at(p, conditions, Detail::ContactOnly).response;
            simulated += usize::from(response.rub_path == RubPath::Simulated);
            if response.contact {
                return Ok((true, simulated));
            }
        }
        Ok((false, simulated))
    }

    /// The band search's signature at `rpm` without simulating (docs/model.md §5.3 step 4).
    fn signature(&self, rpm: f64) -> Signature {
        let conditions = self.conditions(rpm);
        let mut signature = SignatureBuilder::new(self.plates.len());
        for plate in &self.plates {
            signature.add(&self.plate_at(plate, conditions, Detail::NoSimulation));
        }
        signature.finish()
    }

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

/// Speeds the guard's scan probes at a time ([`Pack::transient_contact_width`]): enough to keep
/// two cores busy on one design, few enough to stop soon after a wide fold band.
const GUARD_CHUNK: usize = 4;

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

/// W_t as far as a guard needs it ([`Pack::transient_contact_width`]) [rpm].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TransientWidth {
    /// From the refined bands.
    Exact(f64),
    /// A lower bound from the grid alone, above the guard's limit.
    AtLeast(f64),
}

impl TransientWidth {
    /// The width, or its lower bound.
    pub fn rpm(self) -> f64 {
        match self {
            TransientWidth::Exact(w) | TransientWidth::AtLeast(w) => w,
        }
    }
}

impl Pack {
    /// The contact bands of a sweep of `speeds_rpm` (docs/model.md §5.3 step 4) without the
    /// torques: every speed is probed for its film states, stability and contact flag alone (a
    /// simulated plate stops at its first contact of the last half, and no periodic orbit is
    /// solved), then the band search runs as in [`Self::sweep`]. A band's ends come from the
    /// same refinement, so the bands are those of the sweep wherever step 3b and the
    /// contact-only simulation agree on a grid speed's flag (checked over the presets and
    /// random designs in the tests); it costs a fraction of the sweep where the plate rubs over
    /// wide bands, because a touching point is known after its first contact.
    pub fn contact_bands(
        &self,
        speeds_rpm: &[f64],
        observer: &dyn SweepObserver,
    ) -> Result<Vec<ContactBand>, SweepError> {
        let grid = self.contact_only_grid(speeds_rpm, observer)?;
        contact_bands(&grid, &PackProber::new(self, observer))
    }

    /// W_t of a sweep of `speeds_rpm` (docs/model.md §7, the transient-contact guard), computed
    /// no further than a guard of `limit_rpm` needs, given the sweep's sustained rubbing speed
    /// ([`Self::sustained_rubbing_speed`] on the same speeds): the grid is probed contact-only
    /// from the lowest speed up, a few speeds at a time in parallel, and as soon as the probes
    /// so far bound W_t above the limit ([`transient_width_at_least`]) that bound is the answer
    /// ([`TransientWidth::AtLeast`]: the design fails the guard whatever the rest adds);
    /// otherwise the bands of [`Self::contact_bands`] give it exactly. The fold bands lie at low
    /// speed, so a design that fails the guard is known before the grid's costly unstable speeds
    /// above them are simulated, and before any refinement, which is most of a band search's
    /// cost; the guard pays for the whole search only near its limit.
    pub fn transient_contact_width(
        &self,
        speeds_rpm: &[f64],
        limit_rpm: f64,
        sustained_rpm: Option<f64>,
        observer: &dyn SweepObserver,
    ) -> Result<TransientWidth, SweepError> {
        let speeds = sorted_speeds(speeds_rpm)?;
        let mut grid: Vec<Probe> = Vec::with_capacity(speeds.len());
        for chunk in speeds.chunks(GUARD_CHUNK) {
            grid.extend(self.contact_only_probes(chunk, observer)?);
            let bound = transient_width_at_least(&grid, sustained_rpm);
            if bound > limit_rpm {
                return Ok(TransientWidth::AtLeast(bound));
            }
        }
        let top = grid[grid.len() - 1].speed_rpm;
        let bands = contact_bands(&grid, &PackProber::new(self, observer))?;
        Ok(TransientWidth::Exact(transient_width(&bands, top)))
    }

    /// The sorted grid of [`Self::contact_bands`], probed in parallel.
    fn contact_only_grid(
        &self,
        speeds_rpm: &[f64],
        observer: &dyn SweepObserver,
    ) -> Result<Vec<Probe>, SweepError> {
        self.contact_only_probes(&sorted_speeds(speeds_rpm)?, observer)
    }

    /// Contact-only probes of `speeds` (sorted), in parallel, in their order.
    fn contact_only_probes(
        &self,
        speeds: &[f64],
        observer: &dyn SweepObserver,
    ) -> Result<Vec<Probe>, SweepError> {
        speeds
            .par_iter()
            .map(|&rpm| {
                if observer.cancelled() {
                    return Err(SweepError::Cancelled);
                }
                Ok(self.contact_only_probe(rpm))
            })
            .collect()
    }

    /// A grid probe of [`Self::contact_bands`]: the signature and the contact flag from one
    /// contact-only evaluation of every plate.
    fn contact_only_probe(&self, rpm: f64) -> Probe {
        let conditions = self.conditions(rpm);
        let mut signature = SignatureBuilder::new(self.plates.len());
        let mut touches = false;
        for plate in &self.plates {
            let at = self.plate_at(plate, conditions, Detail::ContactOnly);
            touches |= at.response.contact;
            signature.add(&at);
        }
        let mut probe = Probe::new(rpm, signature.finish());
        probe.contact = Some(touches);
        probe
    }
}

/// The band search's view of a pack, polling the sweep's cancellation before every probe and
/// counting the simulations its contact probes run.
struct PackProber<'a> {
    pack: &'a Pack,
    observer: &'a dyn SweepObserver,
    simulations: AtomicUsize,
}

impl<'a> PackProber<'a> {
    fn new(pack: &'a Pack, observer: &'a dyn SweepObserver) -> Self {
        Self {
            pack,
            observer,
            simulations: AtomicUsize::new(0),
        }
    }

    fn check(&self) -> Result<(), SweepError> {
        if self.observer.cancelled() {
            Err(SweepError::Cancelled)
        } else {
            Ok(())
        }
    }
}

impl Prober for PackProber<'_> {
    fn signature(&self, rpm: f64) -> Result<Signature, SweepError> {
        self.check()?;
        Ok(self.pack.signature(rpm))
    }

    fn touches(&self, rpm: f64) -> Result<bool, SweepError> {
        self.check()?;
        let (touches, simulated) = self.pack.contact_probe(rpm)?;
        self.simulations.fetch_add(simulated, Ordering::Relaxed);
        Ok(touches)
    }
}

/// Collects a pack's [`Signature`] plate by plate: every gap's film state, any plate unstable,
/// and contact known without simulating when some plate is known to touch (the pack then
/// touches), or when no plate needed the simulation.
struct SignatureBuilder {
    regimes: Vec<FilmRegime>,
    unstable: bool,
    touches: bool,
    needs_simulation: bool,
}

impl SignatureBuilder {
    fn new(plates: usize) -> Self {
        Self {
            regimes: Vec::with_capacity(2 * plates),
            unstable: false,
            touches: false,
            needs_simulation: false,
        }
    }

    fn add(&mut self, at: &PlateAtSpeed) {
        self.regimes.extend([at.lower.regime, at.upper.regime]);
        self.unstable |= at.response.unstable;
        if at.response.rub_path == RubPath::Simulated {
            self.needs_simulation = true;
        } else {
            self.touches |= at.response.contact;
        }
    }

    fn finish(self) -> Signature {
        Signature {
            regimes: self.regimes,
            unstable: self.unstable,
            contact: if self.touches || !self.needs_simulation {
                ContactState::Known(self.touches)
            } else {
                ContactState::NeedsSimulation
            },
        }
    }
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

/// Rejects what breaks the formulas (docs/model.md §2): the service validates user ranges earlier;
/// this is the engine's own guard, so that no input can make it panic.
fn validate(d: &Design) -> Result<(), DesignError> {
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
