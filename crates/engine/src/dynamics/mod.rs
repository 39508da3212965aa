//! Plate equations of motion, linear steady response, stability and rub-impact
//! (docs/model.md §5.2–§5.3 steps 1–3).
//!
//! Generalised coordinates q = (z, α, β) of one friction plate; surface displacement
//! w = z + α·r·sinθ − β·r·cosθ. The fluid enters only through the linearised stiffness K and
//! damping C (3×3, both gaps together) at the static equilibrium z_eq.
//!
//! [`plate_response`] is the per-speed evaluation of docs/model.md §5.3 steps 1–3:
//!
//! 1. linear steady response to the unbalance couple and the axial force
//!    ([`PlateDynamicsResult::rim_approach_m`]);
//! 2. eigenvalues of the first-order system
//!    ([`PlateDynamicsResult::stability_margin_per_s`]);
//! 3. when step 1 predicts contact or step 2 instability, a nonlinear rub-impact simulation
//!    with the linear fluid forces and the contact law of paper Eqs 18–19, from which the
//!    collision torque T_c (paper Eq. 21) is averaged over the last half.
//!
//! Choices where docs/model.md is silent (documented at the item that implements them):
//!
//! - A forcing whose amplitude is exactly 0, or whose frequency is 0 (sin 0·t ≡ 0), is skipped.
//! - A singular (or numerically non-finite) linear system in step 1 means an unbounded
//!   resonance: Z_lin = +∞, which counts as contact, and that forcing contributes nothing to the
//!   start state of the simulation.
//! - K = 0 exactly (no film stiffness at all: the limit the tests construct; an aerated gap
//!   keeps its tilt terms K_αβ, so a sweep rarely meets it): the three zero eigenvalues are
//!   taken exactly and only
//!   −M⁻¹(C + G) goes through the eigenvalue solver, so that the defective double zero
//!   cannot be split into ±√ε·|λ| by rounding. Eigenvalues come from the small balanced
//!   Hessenberg–QR solver of [`crate::numerics::eigen`].
//! - Contact is never stepped over: besides the docs/model.md cap of a tenth of the contact period
//!   while in contact, a step that starts out of contact is capped to half the time the rim
//!   needs to close the remaining gap at its current approach rate δ̇ (never below the contact
//!   cap), so steps shrink geometrically as the plate closes in.
//! - The simulation stops after 5 million step attempts, on a non-finite state or on step-size
//!   underflow; the statistics then cover the part of the last half that was integrated (or,
//!   when the run stopped before the last half, all that was integrated).
//! - N_rev = 0 simulates nothing: T_c (mean and peak) and the contact flag are those of the
//!   start state.
//! - ω₂ = 0 has no revolution period; the "revolution" is then one contact period
//!   2π√(m/k_s) (one second when k_s ≤ 0).
//! - Invalid input (non-finite numbers, m ≤ 0, I_d ≤ 0, r_o ≤ 0, h₀ ≤ 0) returns NaN numbers
//!   and false flags instead of panicking; the sweep validates designs before calling.
//!
//! Cost: in persistent contact the step is at most a tenth of the contact period (≈ 5e-5 s for
//! m = 0.314 kg, k_s = 5e7 N/m) and in practice about half that, because the velocity
//! tolerance ω₂·rtol·h₀ is tight for the fast contact modes; 40 revolutions at 350 rad/s take
//! ≈ 30 000 steps. The rim contact is a cone in (α, β): when the plate rests in contact with
//! its tilt decaying to zero (no unbalance), the moment direction flips through zero tilt, the
//! tilt chatters about 0 at the tolerance level and the step count grows by an order of
//! magnitude (the 5-million-attempt guard bounds it).

//! Module map: [`linear`] (steps 1–2), [`rub`] (step 3, the simulation), [`free_flight`]
//! (step 3's contact-free start in closed form), [`whirl`] (step 3a, the steady-whirl fast
//! path), [`orbit`] (step 3b, periodic orbits).

mod contact_gradient;
mod free_flight;
mod linear;
mod orbit;
mod polar;
mod rub;
mod whirl;

use nalgebra::Matrix3;

use crate::design::{Dynamics, RubPath, RubSolver};
use free_flight::{free_flight, FreeFlight};
use linear::{linear_response, stability};
use orbit::periodic_orbit;
use rub::simulate;
use whirl::steady_whirl;

/// Instability threshold relative to the largest eigenvalue modulus (docs/model.md §5.3 step 2).
const UNSTABLE_REL: f64 = 1e-9;

/// How much of a point's collision torque the caller needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Detail {
    /// T_c (mean and peak) and the contact flag.
    Full,
    /// The contact flag only (the band search of §5.3 step 4): a simulation ends at its first
    /// contact in the last half, and T_c is then not meaningful.
    ContactOnly,
    /// Everything short of the simulation (the band search's first pass): a point that needs
    /// step 3 comes back with `rub_path` [`RubPath::Simulated`], NaN torques and no meaningful
    /// contact flag.
    NoSimulation,
}

/// The per-speed plate dynamics of docs/model.md §5.3 steps 1–3b for one friction plate: with
/// [`RubSolver::Auto`] a point that may rub takes the steady whirl of step 3a where it applies
/// and is stable, else the periodic orbit of step 3b where one is found and stable (not for
/// [`Detail::NoSimulation`]), and the simulation of step 3 otherwise; [`RubSolver::Simulate`]
/// always simulates.
///
/// Never panics, allocates nothing per integration step, and is deterministic (no threads, no
/// randomness): the same input gives a bit-identical result.
pub fn plate_response(input: &PlateDynamicsInput) -> PlateDynamicsResult {
    plate_response_with(input, Detail::Full)
}

/// [`plate_response`] computing only what `detail` asks for; with [`Detail::ContactOnly`] the
/// torques of a simulated point are those of the part simulated until the flag was known.
pub fn plate_response_with(input: &PlateDynamicsInput, detail: Detail) -> PlateDynamicsResult {
    if !input_is_valid(input) {
        return PlateDynamicsResult {
            rim_approach_m: f64::NAN,
            stability_margin_per_s: f64::NAN,
            unstable: false,
            contact: false,
            collision_torque_mean_nm: f64::NAN,
            collision_torque_peak_nm: f64::NAN,
            rub_path: RubPath::None,
        };
    }
    let linear = linear_response(input);
    let (stability_margin_per_s, unstable) = stability(input);
    let z_eq = input.equilibrium_z_m;
    let z_lin = linear.rim_approach_m;
    // docs/model.md §5.3 step 1: no contact iff z_eq + Z_lin < h_u0 and −z_eq + Z_lin < h_l0
    // (false for Z_lin = +∞).
    let no_contact =
        z_eq + z_lin < input.upper_clearance_m && -z_eq + z_lin < input.lower_clearance_m;
    let mut result = PlateDynamicsResult {
        rim_approach_m: z_lin,
        stability_margin_per_s,
        unstable,
        contact: false,
        collision_torque_mean_nm: 0.0,
        collision_torque_peak_nm: 0.0,
        rub_path: RubPath::None,
    };
    if no_contact && !unstable {
        // docs/model.md §5.3 step 3: nothing to simulate.
        return result;
    }
    // The contact-free start's decision, once made (below).
    let mut free = None;
    if input.rub_solver == RubSolver::Auto {
        if let Some(whirl) = steady_whirl(input, &linear) {
            let torque = whirl.collision_torque_nm(input);
            result.contact = whirl.contact();
            result.collision_torque_mean_nm = torque;
            result.collision_torque_peak_nm = torque;
            result.rub_path = RubPath::SteadyWhirl;
            return result;
        }
        // The contact-free start (docs/model.md §5.3 step 3): an unstable point whose motion
        // provably stays clear of the steel plates, or first touches in the last half, has
        // step 3's answer (a contact-only probe's flag) without integrating. Before step 3b
        // only where step 3b could accept nothing else: the motion stays clear over all that
        // step 3b looks at, from an equilibrium clear of the steel (off contact the equations
        // are linear and unstable, so no orbit of them is stable), or it touches and step 3b
        // would look for a limit cycle, which always touches. A limit cycle's start runs are
        // shot only once they have touched, so a motion clear through step 3's run (which
        // covers them) leaves step 3b nothing either.
        free = (unstable && detail != Detail::NoSimulation)
            .then(|| free_flight(input, &linear, orbit::HORIZON_REVOLUTIONS));
        match (free, detail) {
            (Some(FreeFlight::Untouched), _) if no_contact => return untouched(result),
            (Some(FreeFlight::UntouchedInRun), _)
                if no_contact && orbit::accepts_nothing_while_clear(input) =>
            {
                return untouched(result)
            }
            (Some(FreeFlight::TouchesInLastHalf), Detail::ContactOnly)
                if orbit::is_autonomous(input) =>
            {
                return touches(result)
            }
            _ => {}
        }
        // Step 3b wherever step 3 would run: an accepted orbit is step 3's answer, flag
        // included, at a fraction of a contact-only simulation's cost (docs/model.md §5.3 step
        // 4); the band search's first pass shoots nothing, as it simulates nothing.
        let orbit = (detail != Detail::NoSimulation)
            .then(|| periodic_orbit(input, &linear).ok())
            .flatten();
        if let Some(orbit) = orbit {
            result.contact = orbit.contact;
            result.collision_torque_mean_nm = orbit.torque_mean_nm;
            result.collision_torque_peak_nm = orbit.torque_peak_nm;
            result.rub_path = RubPath::PeriodicOrbit;
            return result;
        }
    }
    // After step 3b: the contact-free start wherever it decided step 3's answer.
    match (free, detail) {
        (Some(FreeFlight::Untouched | FreeFlight::UntouchedInRun), _) => return untouched(result),
        (Some(FreeFlight::TouchesInLastHalf), Detail::ContactOnly) => return touches(result),
        _ => {}
    }
    result.rub_path = RubPath::Simulated;
    if detail == Detail::NoSimulation {
        result.collision_torque_mean_nm = f64::NAN;
        result.collision_torque_peak_nm = f64::NAN;
        return result;
    }
    let sim = simulate(input, &linear, detail);
    result.contact = sim.contact();
    result.collision_torque_mean_nm = sim.torque_mean();
    result.collision_torque_peak_nm = sim.torque_peak();
    result
}

/// Step 3's answer for a motion that never touches (the contact-free start): T_c = 0, no
/// contact, as the simulation reports it.
fn untouched(mut result: PlateDynamicsResult) -> PlateDynamicsResult {
    result.rub_path = RubPath::Simulated;
    result
}

/// A contact-only probe's flag for a motion that first touches in step 3's last half (the
/// contact-free start); its torques are those of the motion until then, which never touched.
fn touches(mut result: PlateDynamicsResult) -> PlateDynamicsResult {
    result.contact = true;
    result.rub_path = RubPath::Simulated;
    result
}

/// Finite numbers everywhere and positive m, I_d, r_o, h₀ (see module docs).
fn input_is_valid(p: &PlateDynamicsInput) -> bool {
    let scalars = [
        p.mass_kg,
        p.diametral_inertia_kg_m2,
        p.polar_inertia_kg_m2,
        p.plate_speed_rad_s,
        p.equilibrium_z_m,
        p.upper_clearance_m,
        p.lower_clearance_m,
        p.clearance_scale_m,
        p.outer_radius_m,
        p.dynamics.wobble_rad,
        p.dynamics.axial_force_n,
        p.dynamics.axial_order,
        p.dynamics.contact_stiffness_n_m,
        p.dynamics.contact_damping_n_s_m,
        p.dynamics.friction_coefficient,
    ];
    scalars.iter().all(|x| x.is_finite())
        && p.stiffness.iter().all(|x| x.is_finite())
        && p.damping.iter().all(|x| x.is_finite())
        && p.mass_kg > 0.0
        && p.diametral_inertia_kg_m2 > 0.0
        && p.outer_radius_m > 0.0
        && p.clearance_scale_m > 0.0
}

/// Gyroscopic matrix `G = I_p·ω₂·[[0,0,0],[0,0,1],[0,−1,0]]` (docs/model.md §5.2).
fn gyroscopic(p: &PlateDynamicsInput) -> Matrix3<f64> {
    let g = p.polar_inertia_kg_m2 * p.plate_speed_rad_s;
    Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, g, 0.0, -g, 0.0)
}

/// Mass matrix diagonal `M = diag(m, I_d, I_d)` (docs/model.md §5.2).
fn mass_diagonal(p: &PlateDynamicsInput) -> [f64; 3] {
    [
        p.mass_kg,
        p.diametral_inertia_kg_m2,
        p.diametral_inertia_kg_m2,
    ]
}

/// Unbalance couple amplitude `M_C = (I_p − I_d)·ω₂²·ε` (docs/model.md §5.2, paper Eq. 20).
fn unbalance_couple(p: &PlateDynamicsInput) -> f64 {
    (p.polar_inertia_kg_m2 - p.diametral_inertia_kg_m2)
        * p.plate_speed_rad_s.powi(2)
        * p.dynamics.wobble_rad
}

/// Frequency `n_a·ω₂` of the axial excitation (docs/model.md §5.2).
fn axial_frequency(p: &PlateDynamicsInput) -> f64 {
    p.dynamics.axial_order * p.plate_speed_rad_s
}

/// Everything the plate dynamics of one friction plate needs at one speed (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct PlateDynamicsInput {
    /// Plate mass m (§5.2).
    pub mass_kg: f64,
    /// Diametral moment of inertia I_d (§5.2).
    pub diametral_inertia_kg_m2: f64,
    /// Polar moment of inertia I_p (§5.2).
    pub polar_inertia_kg_m2: f64,
    /// ω₂, friction-plate speed.
    pub plate_speed_rad_s: f64,
    /// Fluid stiffness K_ij = −∂F_i/∂q_j at equilibrium (units N/m, N/rad, N·m/m, N·m/rad).
    pub stiffness: Matrix3<f64>,
    /// Fluid damping C_ij = −∂F_i/∂q̇_j at equilibrium.
    pub damping: Matrix3<f64>,
    /// Static equilibrium axial displacement z_eq (tilts are zero at equilibrium).
    pub equilibrium_z_m: f64,
    /// Nominal upper clearance h_u0.
    pub upper_clearance_m: f64,
    /// Nominal lower clearance h_l0.
    pub lower_clearance_m: f64,
    /// h₀, the clearance scale for tolerances and the start kick (§0).
    pub clearance_scale_m: f64,
    pub outer_radius_m: f64,
    /// Unbalance ε, axial excitation F_a and n_a, contact k_s and c_s, friction f (§5.2).
    pub dynamics: Dynamics,
    /// N_rev, revolutions to simulate when a simulation is needed.
    pub revolutions: u32,
    /// Steady-whirl fast path where it applies, or always the simulation (§5.3 step 3a).
    pub rub_solver: RubSolver,
}

/// Response of one plate at one speed (docs/model.md §5.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateDynamicsResult {
    /// Z_lin, linear rim approach summed over the forcings.
    pub rim_approach_m: f64,
    /// λ_max = max Re λ of the 6×6 first-order system.
    pub stability_margin_per_s: f64,
    /// True when λ_max > 1e-9·max|λ|.
    pub unstable: bool,
    /// True when a contact force acted in the last half of the simulation, or the steady
    /// whirl presses on a steel plate.
    pub contact: bool,
    /// Time-mean of T_c over the last half (0 when nothing was simulated).
    pub collision_torque_mean_nm: f64,
    /// Peak of T_c over the last half.
    pub collision_torque_peak_nm: f64,
    /// Which path produced T_c: none needed, the steady whirl, or the simulation.
    pub rub_path: RubPath,
}

#[cfg(test)]
pub(crate) mod test_support {
    use super::*;
    use nalgebra::Vector3;
    use std::f64::consts::PI;

    /// The reference plate of docs/model.md §5.2/§8 (r_i 70 mm, r_o 100 mm, 2.5 mm steel) at
    /// 400 rad/s with a moderate film: m ≈ 0.314 kg.
    pub(crate) fn plate() -> PlateDynamicsInput {
        let (r_i, r_o, t_p, rho) = (0.070, 0.100, 2.5e-3, 7850.0);
        let m = rho * PI * (r_o * r_o - r_i * r_i) * t_p;
        let i_p = m * (r_o * r_o + r_i * r_i) / 2.0;
        let i_d = i_p / 2.0 + m * t_p * t_p / 12.0;
        PlateDynamicsInput {
            mass_kg: m,
            diametral_inertia_kg_m2: i_d,
            polar_inertia_kg_m2: i_p,
            plate_speed_rad_s: 400.0,
            stiffness: Matrix3::from_diagonal(&Vector3::new(2e5, 50.0, 50.0)),
            damping: Matrix3::from_diagonal(&Vector3::new(50.0, 0.05, 0.05)),
            equilibrium_z_m: 0.0,
            upper_clearance_m: 0.2e-3,
            lower_clearance_m: 0.2e-3,
            clearance_scale_m: 0.2e-3,
            outer_radius_m: r_o,
            dynamics: Dynamics::default(),
            revolutions: 40,
            // The tests of the simulation test the reference path itself.
            rub_solver: RubSolver::Simulate,
        }
    }

    /// [`plate`] a metre from either steel plate, slightly off centre and under both forcings
    /// (the unbalance and a 20 N axial force of order 3): its motion never touches, so step 3's
    /// equations stay linear and their solutions are closed forms.
    pub(crate) fn far_from_the_steel() -> PlateDynamicsInput {
        let mut p = plate();
        p.upper_clearance_m = 1.0;
        p.lower_clearance_m = 1.0;
        p.equilibrium_z_m = 1e-5;
        p.dynamics.axial_force_n = 20.0;
        p.dynamics.axial_order = 3.0;
        p
    }

    /// Seeded random groove designs within the optimiser's default bounds (count 12–36, depth
    /// 0.2–0.8 mm, width 1.5–4 mm, dam 0–0.5, offsets ±45°; docs/model.md §7), on the radial
    /// profile, and every unstable speed of theirs on a 50 rpm grid to 3000 rpm.
    pub(crate) fn unstable_plates() -> Vec<(String, PlateDynamicsInput)> {
        let mut state = 7_u64;
        let mut uniform = |lo: f64, hi: f64| {
            // SplitMix64 (Steele, Lea & Flood 2014).
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            lo + (hi - lo) * (((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64)
        };
        let mut out = Vec::new();
        let mut designs = 0;
        while designs < 40 {
            let d = crate::Design {
                grooves: Some(crate::design::Grooves {
                    count: uniform(12.0, 36.0).round() as u32,
                    depth_m: uniform(0.2e-3, 0.8e-3),
                    width_m: uniform(1.5e-3, 4e-3),
                    dam_ratio: uniform(0.0, 0.5),
                    initial: crate::design::InitialProfile::Radial,
                    offsets_rad: [(); 4].map(|_| uniform(-45.0, 45.0).to_radians()),
                }),
                ..crate::Design::default()
            };
            let Ok(pack) = crate::Pack::new(&d) else {
                continue;
            };
            designs += 1;
            for k in 1..=60 {
                let rpm = 50.0 * f64::from(k);
                let mut p = pack.first_plate_input(rpm);
                p.rub_solver = RubSolver::Simulate;
                if linear::stability(&p).1 {
                    out.push((format!("design {designs} at {rpm} rpm"), p));
                }
            }
        }
        out
    }

    pub(crate) fn diag(a: f64, b: f64, c: f64) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::new(a, b, c))
    }
}
