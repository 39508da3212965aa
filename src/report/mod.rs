//! Results in user units, shared by the CLI, the API and the store: one [`PointRecord`] per
//! speed (the columns of the CSV, in its order) and a [`SummaryRecord`] per sweep.

pub mod calibration;
pub mod comparison;
pub mod csv;
pub mod fmu;
pub mod map;
pub mod pareto;
pub mod plots;
pub mod tolerance_study;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_engine::{ContactBand, RubPath, RubPathCounts, SpeedPoint, Sweep, SweepSummary};

/// The result at one speed for the whole pack (docs/model.md §6), in the CSV's units. Rupture radius
/// and inlet pressure are those of the lower gap of the first plate at equilibrium; stiffness and
/// damping those of the first plate, both gaps together.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PointRecord {
    pub speed_rpm: f64,
    pub torque_total_nm: f64,
    pub torque_viscous_nm: f64,
    pub torque_film_nm: f64,
    pub torque_two_phase_nm: f64,
    pub torque_collision_nm: f64,
    pub torque_collision_peak_nm: f64,
    pub power_loss_w: f64,
    pub rupture_radius_mm: f64,
    pub inlet_pressure_pa: f64,
    pub air_fraction_outer: f64,
    pub rim_approach_um: f64,
    pub stability_margin_per_s: f64,
    /// 1 when the plate rubs (contact force in the last half of the simulation), else 0.
    #[schema(minimum = 0, maximum = 1)]
    pub contact: u8,
    pub k_zz_n_m: f64,
    pub c_zz_n_s_m: f64,
    pub k_aa_nm_rad: f64,
    pub c_aa_nm_s_rad: f64,
    /// Which path of docs/model.md §5.3 produced the collision torque.
    pub rub_solver: RubSolverUsed,
}

#[cfg(test)]
impl PointRecord {
    /// A point at `speed_rpm` with every quantity zero, no contact and no rub path: the base of
    /// the unit tests' points, each of which sets what its test reads.
    pub(crate) fn zero_at(speed_rpm: f64) -> Self {
        PointRecord {
            speed_rpm,
            torque_total_nm: 0.0,
            torque_viscous_nm: 0.0,
            torque_film_nm: 0.0,
            torque_two_phase_nm: 0.0,
            torque_collision_nm: 0.0,
            torque_collision_peak_nm: 0.0,
            power_loss_w: 0.0,
            rupture_radius_mm: 0.0,
            inlet_pressure_pa: 0.0,
            air_fraction_outer: 0.0,
            rim_approach_um: 0.0,
            stability_margin_per_s: 0.0,
            contact: 0,
            k_zz_n_m: 0.0,
            c_zz_n_s_m: 0.0,
            k_aa_nm_rad: 0.0,
            c_aa_nm_s_rad: 0.0,
            rub_solver: RubSolverUsed::None,
        }
    }
}

/// Which path of docs/model.md §5.3 produced a point's collision torque: `none` (no contact by the
/// linear response and stable: nothing to compute), `steady_whirl` (the fixed point of step
/// 3a), `periodic_orbit` (the periodic orbit of step 3b, solved by shooting) or `simulated`
/// (the rub-impact simulation of step 3). For a pack of unequal plates, the most expensive of
/// its plates' paths, in that order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RubSolverUsed {
    None,
    SteadyWhirl,
    PeriodicOrbit,
    Simulated,
}

impl RubSolverUsed {
    /// The name in the CSV column and the store.
    pub fn as_str(self) -> &'static str {
        match self {
            RubSolverUsed::None => "none",
            RubSolverUsed::SteadyWhirl => "steady_whirl",
            RubSolverUsed::PeriodicOrbit => "periodic_orbit",
            RubSolverUsed::Simulated => "simulated",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        [
            Self::None,
            Self::SteadyWhirl,
            Self::PeriodicOrbit,
            Self::Simulated,
        ]
        .into_iter()
        .find(|v| v.as_str() == name)
    }
}

impl From<RubPath> for RubSolverUsed {
    fn from(p: RubPath) -> Self {
        match p {
            RubPath::None => RubSolverUsed::None,
            RubPath::SteadyWhirl => RubSolverUsed::SteadyWhirl,
            RubPath::PeriodicOrbit => RubSolverUsed::PeriodicOrbit,
            RubPath::Simulated => RubSolverUsed::Simulated,
        }
    }
}

/// The CSV header: the engine issue's columns, then `rub_solver` (docs/model.md §5.3 step 3a).
pub const CSV_HEADER: &str = "speed_rpm,torque_total_nm,torque_viscous_nm,torque_film_nm,torque_two_phase_nm,torque_collision_nm,torque_collision_peak_nm,power_loss_w,rupture_radius_mm,inlet_pressure_pa,air_fraction_outer,rim_approach_um,stability_margin_per_s,contact,k_zz_n_m,c_zz_n_s_m,k_aa_nm_rad,c_aa_nm_s_rad,rub_solver";

/// −0 becomes +0: the sign of a zero carries no physics, and SQLite does not keep it.
fn nz(x: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x
    }
}

impl From<&SpeedPoint> for PointRecord {
    fn from(p: &SpeedPoint) -> Self {
        let r = Self::from_engine(p);
        let v = r.values().map(nz);
        Self {
            speed_rpm: v[0],
            torque_total_nm: v[1],
            torque_viscous_nm: v[2],
            torque_film_nm: v[3],
            torque_two_phase_nm: v[4],
            torque_collision_nm: v[5],
            torque_collision_peak_nm: v[6],
            power_loss_w: v[7],
            rupture_radius_mm: v[8],
            inlet_pressure_pa: v[9],
            air_fraction_outer: v[10],
            rim_approach_um: v[11],
            stability_margin_per_s: v[12],
            contact: r.contact,
            k_zz_n_m: v[14],
            c_zz_n_s_m: v[15],
            k_aa_nm_rad: v[16],
            c_aa_nm_s_rad: v[17],
            rub_solver: r.rub_solver,
        }
    }
}

impl PointRecord {
    fn from_engine(p: &SpeedPoint) -> Self {
        Self {
            speed_rpm: p.speed_rpm,
            torque_total_nm: p.torque_total_nm,
            torque_viscous_nm: p.torque_viscous_nm,
            torque_film_nm: p.torque_film_nm,
            torque_two_phase_nm: p.torque_two_phase_nm,
            torque_collision_nm: p.torque_collision_nm,
            torque_collision_peak_nm: p.torque_collision_peak_nm,
            power_loss_w: p.power_loss_w,
            rupture_radius_mm: p.rupture_radius_m * 1e3,
            inlet_pressure_pa: p.inlet_pressure_pa,
            air_fraction_outer: p.air_fraction_outer,
            rim_approach_um: p.rim_approach_m * 1e6,
            stability_margin_per_s: p.stability_margin_per_s,
            contact: u8::from(p.contact),
            k_zz_n_m: p.k_zz_n_m,
            c_zz_n_s_m: p.c_zz_n_s_m,
            k_aa_nm_rad: p.k_aa_nm_rad,
            c_aa_nm_s_rad: p.c_aa_nm_s_rad,
            rub_solver: p.rub_solver.into(),
        }
    }

    /// The numeric columns in CSV order (`contact` as 0/1), all but the last (`rub_solver`).
    pub fn values(&self) -> [f64; 18] {
        [
            self.speed_rpm,
            self.torque_total_nm,
            self.torque_viscous_nm,
            self.torque_film_nm,
            self.torque_two_phase_nm,
            self.torque_collision_nm,
            self.torque_collision_peak_nm,
            self.power_loss_w,
            self.rupture_radius_mm,
            self.inlet_pressure_pa,
            self.air_fraction_outer,
            self.rim_approach_um,
            self.stability_margin_per_s,
            f64::from(self.contact),
            self.k_zz_n_m,
            self.c_zz_n_s_m,
            self.k_aa_nm_rad,
            self.c_aa_nm_s_rad,
        ]
    }

    /// The first numeric column whose value is NaN or infinite, if any.
    pub fn non_finite_column(&self) -> Option<&'static str> {
        CSV_HEADER
            .split(',')
            .zip(self.values())
            .find(|(_, v)| !v.is_finite())
            .map(|(n, _)| n)
    }
}

/// A band of speeds in which the plate touches a steel plate, [from, to] (docs/model.md §5.3
/// step 4), found to 1 rpm independently of the sweep's speeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ContactBandRecord {
    /// First speed of the band with contact [rpm].
    pub from_rpm: f64,
    /// Last speed of the band with contact, or the highest sweep speed for a band still open
    /// there [rpm].
    pub to_rpm: f64,
}

impl From<&ContactBand> for ContactBandRecord {
    fn from(b: &ContactBand) -> Self {
        Self {
            from_rpm: b.from_rpm,
            to_rpm: b.to_rpm,
        }
    }
}

/// How many of a sweep's points each path of docs/model.md §5.3 produced ([`RubSolverUsed`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct RubSolverCounts {
    pub none: u32,
    pub steady_whirl: u32,
    pub periodic_orbit: u32,
    pub simulated: u32,
}

impl RubSolverCounts {
    /// The counts of `points`' `rub_solver`.
    pub fn of(points: &[PointRecord]) -> Self {
        let mut counts = Self::default();
        for p in points {
            *match p.rub_solver {
                RubSolverUsed::None => &mut counts.none,
                RubSolverUsed::SteadyWhirl => &mut counts.steady_whirl,
                RubSolverUsed::PeriodicOrbit => &mut counts.periodic_orbit,
                RubSolverUsed::Simulated => &mut counts.simulated,
            } += 1;
        }
        counts
    }
}

impl From<&RubPathCounts> for RubSolverCounts {
    fn from(c: &RubPathCounts) -> Self {
        let n = |v: usize| u32::try_from(v).unwrap_or(u32::MAX);
        Self {
            none: n(c.none),
            steady_whirl: n(c.steady_whirl),
            periodic_orbit: n(c.periodic_orbit),
            simulated: n(c.simulated),
        }
    }
}

/// Per-sweep results (docs/model.md §5.3 step 4, §6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SummaryRecord {
    /// T_s, peak viscous torque of the dedicated low-speed scan [N·m].
    pub peak_low_speed_torque_nm: f64,
    /// Speed of T_s [rpm].
    pub peak_low_speed_rpm: f64,
    /// n_c, the critical rubbing speed: the lowest speed at which the plate touches (the start
    /// of the first contact band) [rpm]; null when nothing touches up to the highest speed.
    pub critical_rubbing_rpm: Option<f64>,
    /// The sustained rubbing speed: the start of the contact band still open at the highest
    /// sweep speed (the paper's rubbing onset) [rpm]; null when the highest speed does not rub.
    pub sustained_rubbing_rpm: Option<f64>,
    /// Every band of contact up to the highest sweep speed, in ascending speed.
    pub contact_bands: Vec<ContactBandRecord>,
    /// T at the highest sweep speed [N·m].
    pub torque_at_max_speed_nm: f64,
    /// Arithmetic mean of the power loss over the sweep points [W].
    pub mean_power_loss_w: f64,
    /// ψ, effective contact area coefficient (1 for a smooth plate).
    pub contact_area_coefficient: f64,
    /// How many of the sweep's points each rubbing path produced (the points' `rub_solver`).
    pub rub_solver_counts: RubSolverCounts,
}

impl From<&SweepSummary> for SummaryRecord {
    fn from(s: &SweepSummary) -> Self {
        Self {
            peak_low_speed_torque_nm: s.peak_low_speed_torque_nm,
            peak_low_speed_rpm: s.peak_low_speed_rpm,
            critical_rubbing_rpm: s.critical_rubbing_rpm,
            sustained_rubbing_rpm: s.sustained_rubbing_rpm,
            contact_bands: s
                .contact_bands
                .iter()
                .map(ContactBandRecord::from)
                .collect(),
            torque_at_max_speed_nm: s.torque_at_max_speed_nm,
            mean_power_loss_w: s.mean_power_loss_w,
            contact_area_coefficient: s.contact_area_coefficient,
            rub_solver_counts: (&s.rub_paths).into(),
        }
    }
}

impl SummaryRecord {
    pub fn non_finite_field(&self) -> Option<&'static str> {
        let fields = [
            ("peak_low_speed_torque_nm", self.peak_low_speed_torque_nm),
            ("peak_low_speed_rpm", self.peak_low_speed_rpm),
            (
                "critical_rubbing_rpm",
                self.critical_rubbing_rpm.unwrap_or(0.0),
            ),
            (
                "sustained_rubbing_rpm",
                self.sustained_rubbing_rpm.unwrap_or(0.0),
            ),
            ("torque_at_max_speed_nm", self.torque_at_max_speed_nm),
            ("mean_power_loss_w", self.mean_power_loss_w),
            ("contact_area_coefficient", self.contact_area_coefficient),
        ];
        fields
            .into_iter()
            .find(|(_, v)| !v.is_finite())
            .map(|(n, _)| n)
    }
}

/// A sweep's results: summary and points in ascending speed order (the CLI's JSON output).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SweepReport {
    pub summary: SummaryRecord,
    pub points: Vec<PointRecord>,
}

impl From<&Sweep> for SweepReport {
    fn from(s: &Sweep) -> Self {
        Self {
            summary: (&s.summary).into(),
            points: s.points.iter().map(PointRecord::from).collect(),
        }
    }
}

impl SweepReport {
    /// Names the first NaN or infinite value, if any: such a sweep is a failure, never a result.
    pub fn non_finite(&self) -> Option<String> {
        if let Some(f) = self.summary.non_finite_field() {
            return Some(format!("summary.{f}"));
        }
        self.points.iter().find_map(|p| {
            p.non_finite_column()
                .map(|c| format!("{c} at {} rpm", p.speed_rpm))
        })
    }
}
