//! Step 3's motion before its first contact, in closed form (docs/model.md §5.3 step 3,
//! *implementation choice: the contact-free start*).
//!
//! Until the rim first reaches a steel plate the equations of step 3 are linear,
//! `M q̈ + (C+G) q̇ + K (q − q_eq) = F_exc(t)`, and step 3 starts from step 1's steady response
//! plus the tilt kick. So the motion up to the first contact is exactly
//! `y(t) = y_p(t) + e^{At}·δ`: the periodic steady response of step 1 (its harmonics) plus the
//! free motion of the kick δ under the first-order matrix A of step 2. This module samples that
//! motion over the N_rev revolutions of step 3, on a step fine enough to resolve every
//! oscillation of it, with the one-step propagator e^{Ah} (scaling and squaring of its Taylor
//! series), and reads off the two answers that need no integration:
//!
//! - the rim stays clear of both steel plates for the whole run, by at least a margin of the
//!   larger clearance at every sample: step 3 would integrate a motion that never touches, so
//!   T_c = T_c,peak = 0 and no contact, exactly what the simulation reports (its torque
//!   integral is a sum of zeros);
//! - the rim stays clear by the margin through the first half and beyond, and then, still in
//!   the last half, the closed-form motion overshoots a clearance by the margin: the
//!   simulation's motion equals it until its own first contact, which therefore lies between
//!   the last clear sample and that overshoot, in the last half; so its contact flag is set,
//!   which is all a contact-only probe of the band search asks.
//!
//! *Where it runs* ([`super::plate_response_with`]): at unstable points, after step 3a.
//! Step 3b keeps its answers: an orbit it accepts is the point's answer even where step 3's
//! 40 revolutions would not touch yet (its start runs may look further; with N_rev = 12 it
//! finds fold cycles that the simulation has not reached). So the closed form is taken before
//! step 3b only where step 3b could accept nothing else: the motion stays clear over all of
//! step 3b's start runs and one period map beyond ([`super::orbit::HORIZON_REVOLUTIONS`], at
//! least N_rev) and step 1's equilibrium is clear of the steel — off contact the equations
//! are linear and unstable, so Newton finds no stable orbit there (checked in the tests) — or
//! step 3b would look for a limit cycle, the motion stays clear through step 3's run and that
//! run covers step 3b's start runs (a limit cycle is shot only from a start run that has
//! touched, [`super::orbit::accepts_nothing_while_clear`]), or the motion touches in the last
//! half and step 3b would look for a limit cycle, which always touches (the same flag). Elsewhere it is taken after step 3b has declined, before the
//! simulation.
//!
//! Anything else — a contact in the first half, a sample within the margin of a clearance, a
//! motion too fast to sample within [`MAX_SAMPLES`], a singular forcing — is undecided, and step
//! 3 runs as before. The margin (0.5 % of the clearance, [`COARSE`]) is above both the sampling
//! error (below 0.12 % of the amplitude: 64 samples per period of the fastest oscillation, and
//! growth of at most 0.1 % per sample) and the simulation's own error at rtol 1e-6, so that the
//! simulation meets the same side of the clearance as the closed form (checked against it over
//! seeded designs from the optimiser's bounds in the tests).
//!
//! *Grazing motions.* A motion that comes within that margin in the last half without
//! overshooting it is sampled once more, eight times as finely, with a tenth of the margin
//! ([`FINE`]): the sampling error shrinks with the step, and the simulation's own error is far
//! below either margin (2.5e-6 of the clearance at most, measured at the end of the run of
//! every grazing point of a direct optimisation). Grazing is what the band search's
//! bisection produces at the edge of a band of unstable speeds: there the first contact moves
//! past the end of the run, and in a direct optimisation 209 such probes were decided by the
//! simulation alone (3.7 s of a 13 s run on one thread, 19 ms each).
//!
//! Why: the band search and the transient-contact guard probe every unstable grid speed for its
//! contact flag, and most unstable speeds of a grooved design never touch in 40 revolutions (a
//! slowly growing whirl): their simulations were most of a direct optimisation's time (about
//! 13 ms each, stiff squeeze modes holding Dormand–Prince's steps down), where the closed form
//! costs a fraction of a millisecond.

use nalgebra::Complex;

use super::linear::{eigenvalues, plate_first_order, LinearResponse};
use super::rub::{revolution_period, start_state, steady_start};
use super::PlateDynamicsInput;

/// How finely a pass samples the motion, and the margin its decisions keep (module docs).
#[derive(Debug, Clone, Copy)]
struct Resolution {
    /// Clearance margin of a decision, as a fraction of the larger nominal clearance: above
    /// the sampling error (1 − cos(π/samples_per_period) of the amplitude), the growth between
    /// samples and the simulation's own error.
    margin: f64,
    /// Samples per period of the fastest oscillation of the motion: the maximum of a sampled
    /// sinusoid is within 1 − cos(π/samples_per_period) of its amplitude.
    samples_per_period: f64,
    /// Largest growth of the free motion between two samples (e^{Re λ·h} − 1 at most this).
    max_growth: f64,
}

/// The first pass: a 0.5 % margin over a sampling error below 0.12 % and a growth of 0.1 % per
/// sample. A 2 % margin left twice as many grazing motions to the simulation in the direct run.
const COARSE: Resolution = Resolution {
    margin: 0.005,
    samples_per_period: 64.0,
    max_growth: 0.001,
};

/// The second pass, for a motion that comes within [`COARSE`]'s margin in the last half and
/// never overshoots it: a 0.05 % margin over a sampling error below 0.002 % and a growth of
/// 0.0125 % per sample. The simulation's own error is far below it: at the grazing points of
/// a direct optimisation its rim approach at the end of the run differed from the closed
/// form's by at most 2.5e-6 of the clearance.
const FINE: Resolution = Resolution {
    margin: 0.0005,
    samples_per_period: 512.0,
    max_growth: 1.25e-4,
};

/// Above this many samples the closed form is left to the simulation (module docs).
const MAX_SAMPLES: usize = 200_000;

/// What the contact-free start decides about step 3 (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum FreeFlight {
    /// The motion never comes within the margin of a steel plate over step 3's run nor over the
    /// horizon asked for beyond it: T_c = 0, no contact.
    Untouched,
    /// As [`FreeFlight::Untouched`] over step 3's run, but not over the whole horizon.
    UntouchedInRun,
    /// Clear through the first half, then in contact within the last half: the contact flag.
    TouchesInLastHalf,
    /// Step 3 decides.
    Undecided,
}

/// The contact-free start of step 3 for the plate `p` with step 1's response `linear` (module
/// docs), followed on to `horizon_revolutions` when that is longer than step 3's N_rev.
pub(super) fn free_flight(
    p: &PlateDynamicsInput,
    linear: &LinearResponse,
    horizon_revolutions: f64,
) -> FreeFlight {
    match pass(p, linear, horizon_revolutions, &COARSE) {
        Pass::Decided(decision) => decision,
        Pass::Grazes => match pass(p, linear, horizon_revolutions, &FINE) {
            Pass::Decided(decision) => decision,
            Pass::Grazes => FreeFlight::Undecided,
        },
    }
}

/// The outcome of one sampling pass of [`free_flight`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pass {
    Decided(FreeFlight),
    /// Within the pass's margin of a steel plate in the last half, and never beyond it: a
    /// finer pass may decide.
    Grazes,
}

/// One pass of [`free_flight`] at `resolution` (module docs).
fn pass(
    p: &PlateDynamicsInput,
    linear: &LinearResponse,
    horizon_revolutions: f64,
    resolution: &Resolution,
) -> Pass {
    let undecided = Pass::Decided(FreeFlight::Undecided);
    let Some(mut motion) = Motion::new(p, linear, resolution) else {
        return undecided;
    };
    let (h_u, h_l, r_o) = (p.upper_clearance_m, p.lower_clearance_m, p.outer_radius_m);
    let margin = resolution.margin * h_u.max(h_l);
    let half = motion.half;
    // Samples of step 3's run, and of the horizon (at least the run).
    let run = 2 * half;
    let horizon = (horizon_revolutions * revolution_period(p) / motion.h).ceil();
    if horizon.is_nan() || horizon > MAX_SAMPLES as f64 {
        return undecided;
    }
    let horizon = (horizon as usize).max(run);
    // Whether a sample of the last half has come within the margin.
    let mut near = false;
    for k in 0..=horizon {
        let q = motion.positions();
        let rim = r_o * (q[1] * q[1] + q[2] * q[2]).sqrt();
        let approach = (q[0] + rim - h_u).max(-q[0] + rim - h_l);
        if k > run {
            if approach > -margin {
                return Pass::Decided(FreeFlight::UntouchedInRun);
            }
        } else {
            if approach > -margin && !near {
                // Clear by the margin up to the previous sample: decided only if that was at
                // or after the middle of the run.
                if k <= half {
                    return undecided;
                }
                near = true;
            }
            if near && approach >= margin {
                // The motion equals this linear one until its first contact, so it touched at
                // the latest here, and not before the previous clear sample: in the last half.
                return Pass::Decided(FreeFlight::TouchesInLastHalf);
            }
            if near && k == run {
                return Pass::Grazes;
            }
        }
        motion.advance();
    }
    Pass::Decided(FreeFlight::Untouched)
}

/// The contact-free motion y_p(t) + e^{At}·δ of step 3's start, sampled every `h` seconds.
struct Motion<'a> {
    linear: &'a LinearResponse,
    z_eq: f64,
    /// Samples in half the run (the run has 2·half steps of h).
    half: usize,
    h: f64,
    /// e^{Ah}.
    step: [[f64; 6]; 6],
    /// e^{At}·δ at the current sample.
    free: [f64; 6],
    /// e^{iΩt} of each active harmonic, and its turn e^{iΩh} per sample (rotated, not
    /// re-evaluated: the rounding over 2·10⁵ samples stays near 1e-11 of the amplitude).
    phases: [(Complex<f64>, Complex<f64>); 2],
}

impl<'a> Motion<'a> {
    /// The sampling of the N_rev revolutions of step 3 (module docs), or `None` when there is
    /// none: a singular forcing, no revolutions, an eigenvalue solver that failed, or more than
    /// [`MAX_SAMPLES`] samples.
    fn new(
        p: &PlateDynamicsInput,
        linear: &'a LinearResponse,
        resolution: &Resolution,
    ) -> Option<Self> {
        if !linear.rim_approach_m.is_finite() || p.revolutions == 0 {
            return None;
        }
        let lambda = eigenvalues(p)?;
        let t_end = f64::from(p.revolutions) * revolution_period(p);
        // The fastest oscillation: the free modes and the forcings' frequencies.
        let omega_fast = lambda
            .iter()
            .map(|l| l.im.abs())
            .chain(linear.harmonics.iter().flatten().map(|h| h.omega.abs()))
            .fold(0.0, f64::max);
        let growth = lambda.iter().map(|l| l.re).fold(0.0, f64::max);
        let mut h = t_end;
        if omega_fast > 0.0 {
            h = h.min(std::f64::consts::TAU / (resolution.samples_per_period * omega_fast));
        }
        if growth > 0.0 {
            h = h.min(resolution.max_growth / growth);
        }
        // An even number of samples, so that the middle of the run is one of them.
        let half = (0.5 * t_end / h).ceil();
        if !(half.is_finite() && 2.0 * half <= MAX_SAMPLES as f64) {
            return None;
        }
        let half = half.max(1.0) as usize;
        let h = 0.5 * t_end / half as f64;
        // δ = y(0) − y_p(0): step 3's start less the steady response at t = 0 (the kick).
        let y0 = start_state(p, linear);
        let y_p = steady_start(p, linear);
        let one = Complex::new(1.0, 0.0);
        let turn = |k: usize| {
            linear.harmonics[k].map_or((one, one), |hm| {
                (one, Complex::from_polar(1.0, hm.omega * h))
            })
        };
        Some(Self {
            linear,
            z_eq: p.equilibrium_z_m,
            half,
            h,
            step: propagator(&plate_first_order(p), h),
            free: std::array::from_fn(|i| y0[i] - y_p[i]),
            phases: [turn(0), turn(1)],
        })
    }

    /// q = (z, α, β) at the current sample.
    fn positions(&self) -> [f64; 3] {
        let mut q = [self.z_eq + self.free[0], self.free[1], self.free[2]];
        for (hm, (e, _)) in self.linear.harmonics.iter().zip(&self.phases) {
            if let Some(hm) = hm {
                for (qi, xi) in q.iter_mut().zip(hm.x.iter()) {
                    *qi += (xi * e).re;
                }
            }
        }
        q
    }

    /// On to the next sample.
    fn advance(&mut self) {
        self.free = mat_vec(&self.step, &self.free);
        for (e, turn) in self.phases.iter_mut() {
            *e *= *turn;
        }
    }
}

/// e^{Ah} by scaling and squaring: the Taylor series of e^{Ah/2^s} to degree 18 with
/// ‖Ah/2^s‖_∞ ≤ 1/2 (truncation below 2⁻¹⁹/19! ≈ 1.6e-23 relative), squared s times.
fn propagator(a: &[[f64; 6]; 6], h: f64) -> [[f64; 6]; 6] {
    let norm = a
        .iter()
        .map(|row| row.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
        * h;
    let squarings = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let scale = h / 2f64.powi(squarings);
    let x: [[f64; 6]; 6] = std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] * scale));
    let mut term = identity();
    let mut sum = identity();
    for k in 1..=18 {
        term = mat_mul(&term, &x);
        for row in term.iter_mut() {
            for v in row.iter_mut() {
                *v /= f64::from(k);
            }
        }
        for (s, t) in sum.iter_mut().zip(&term) {
            for (sv, tv) in s.iter_mut().zip(t) {
                *sv += tv;
            }
        }
    }
    for _ in 0..squarings {
        sum = mat_mul(&sum, &sum);
    }
    sum
}

fn identity() -> [[f64; 6]; 6] {
    std::array::from_fn(|i| std::array::from_fn(|j| f64::from(u8::from(i == j))))
}

fn mat_mul(a: &[[f64; 6]; 6], b: &[[f64; 6]; 6]) -> [[f64; 6]; 6] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..6).map(|k| a[i][k] * b[k][j]).sum()))
}

fn mat_vec(a: &[[f64; 6]; 6], x: &[f64; 6]) -> [f64; 6] {
    std::array::from_fn(|i| (0..6).map(|k| a[i][k] * x[k]).sum())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::linear::{linear_response, stability};
    use crate::dynamics::orbit::{
        accepts_nothing_while_clear, periodic_orbit, HORIZON_REVOLUTIONS,
    };
    use crate::dynamics::rub::{integrator_options, simulate, Plate};
    use crate::dynamics::test_support::{diag, far_from_the_steel, unstable_plates};
    use crate::dynamics::Detail;
    use crate::numerics::ode::dopri5;

    #[test]
    fn the_sampled_motion_equals_an_integration_of_the_contact_free_equations() {
        // An unstable tilt (negative damping) under both forcings, far from the steel: the
        // closed form must follow Dormand–Prince at rtol 1e-10 through every sample, at both
        // resolutions.
        let mut p = far_from_the_steel();
        p.damping = diag(50.0, -2e-3, -2e-3);
        p.revolutions = 4;
        assert!(stability(&p).1, "the test plate must be unstable");
        let lin = linear_response(&p);
        for resolution in [COARSE, FINE] {
            follows_the_integration(&p, &lin, &resolution);
        }
    }

    fn follows_the_integration(p: &PlateDynamicsInput, lin: &LinearResponse, res: &Resolution) {
        let mut motion = Motion::new(p, lin, res).expect("sampled");
        let plate_eq = Plate::new(p, f64::INFINITY);
        let opts = integrator_options(p, 1e-10);
        let mut t = 0.0;
        let mut y = start_state(p, lin);
        let (mut worst, mut largest): (f64, f64) = (0.0, 0.0);
        for _ in 0..2 * motion.half {
            motion.advance();
            let r = dopri5(
                |t, y| plate_eq.rhs(t, y),
                t,
                y,
                t + motion.h,
                &opts,
                |_, _| f64::INFINITY,
                |_, _| {},
            );
            (t, y) = (r.t, r.y);
            let q = motion.positions();
            let scale = [1.0, p.outer_radius_m, p.outer_radius_m];
            for i in 0..3 {
                worst = worst.max(((q[i] - y[i]) * scale[i]).abs());
                largest = largest.max((y[i] * scale[i]).abs());
            }
        }
        assert!(
            worst <= 1e-7 * largest,
            "{res:?}: worst {worst:e} of {largest:e}"
        );
        // And it grew: the kick is not what dominates at the end.
        assert!(largest > 10.0 * 0.01 * p.clearance_scale_m);
    }

    #[test]
    fn its_decisions_are_those_of_the_simulation_and_leave_step_3b_nothing() {
        let (mut untouched, mut in_run, mut touches, mut undecided) = (0, 0, 0, 0);
        let mut in_run_before_3b = 0;
        for (what, p) in unstable_plates() {
            let lin = linear_response(&p);
            let decision = free_flight(&p, &lin, HORIZON_REVOLUTIONS);
            match decision {
                FreeFlight::Untouched | FreeFlight::UntouchedInRun => {
                    let sim = simulate(&p, &lin, Detail::Full);
                    assert!(!sim.contact(), "{what}: the simulation touches");
                    assert_eq!((sim.torque_mean(), sim.torque_peak()), (0.0, 0.0), "{what}");
                    if decision == FreeFlight::Untouched {
                        untouched += 1;
                        // Taken before step 3b: step 3b must have nothing to accept there.
                        assert!(periodic_orbit(&p, &lin).is_err(), "{what}: an orbit");
                    } else {
                        in_run += 1;
                        // Taken before step 3b for a limit cycle whose start runs lie within
                        // the run: step 3b must have nothing to accept there either.
                        if accepts_nothing_while_clear(&p) {
                            in_run_before_3b += 1;
                            assert!(periodic_orbit(&p, &lin).is_err(), "{what}: an orbit");
                        }
                    }
                }
                FreeFlight::TouchesInLastHalf => {
                    touches += 1;
                    let sim = simulate(&p, &lin, Detail::ContactOnly);
                    assert!(sim.contact(), "{what}: the simulation does not touch");
                }
                FreeFlight::Undecided => undecided += 1,
            }
        }
        eprintln!(
            "free flight: {untouched} untouched over step 3b's horizon, {in_run} over the run \
             only ({in_run_before_3b} of them taken before step 3b), {touches} touch in the last \
             half, {undecided} undecided"
        );
        assert!(untouched >= 3 && touches >= 1, "{untouched} {touches}");
        assert!(in_run_before_3b >= 3, "{in_run_before_3b}");
    }

    /// The largest rim approach over the first half of step 3's run and over the whole run, on
    /// a sampling 32 times finer than [`COARSE`]'s, or `None` when it would take too many samples.
    fn largest_approach(p: &PlateDynamicsInput, lin: &LinearResponse) -> Option<(f64, f64)> {
        let reference = Resolution {
            margin: 0.0,
            samples_per_period: 32.0 * COARSE.samples_per_period,
            max_growth: COARSE.max_growth / 32.0,
        };
        let mut motion = Motion::new(p, lin, &reference)?;
        let (mut first_half, mut run) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for k in 0..=2 * motion.half {
            let q = motion.positions();
            let rim = p.outer_radius_m * q[1].hypot(q[2]);
            let approach =
                (q[0] + rim - p.upper_clearance_m).max(-q[0] + rim - p.lower_clearance_m);
            if k <= motion.half {
                first_half = first_half.max(approach);
            }
            run = run.max(approach);
            motion.advance();
        }
        Some((first_half, run))
    }

    #[test]
    fn grazing_motions_are_decided_by_the_fine_pass_as_the_simulation_decides_them() {
        // The seeded unstable plates with both steel plates moved by the same distance, so
        // that the largest rim approach of the run is a chosen fraction ε of the clearance,
        // inside the coarse margin but outside the fine one (the motion does not depend on
        // where the steel is: the clearances only place the contacts). The coarse pass must
        // find each grazing, and the fine pass must decide it as the simulation does:
        // clear for ε < 0, touching in the last half for ε > 0.
        let fractions = [-0.004, -0.0015, 0.0015, 0.004];
        let (mut clear, mut touching) = (0, 0);
        for (what, p) in unstable_plates() {
            let lin = linear_response(&p);
            let Some((first_half, run)) = largest_approach(&p, &lin) else {
                continue;
            };
            for epsilon in fractions {
                // Shift s of both clearances: run − s = ε·(max(h_u, h_l) + s).
                let larger = p.upper_clearance_m.max(p.lower_clearance_m);
                let shift = (run - epsilon * larger) / (1.0 + epsilon);
                let mut q = p.clone();
                q.upper_clearance_m += shift;
                q.lower_clearance_m += shift;
                let clearance = larger + shift;
                // Clear of both steel plates at the start and by twice the coarse margin
                // through the first half, so that only the last half can decide.
                if q.upper_clearance_m <= 0.0
                    || q.lower_clearance_m <= 0.0
                    || first_half - shift > -2.0 * COARSE.margin * clearance
                {
                    continue;
                }
                assert_eq!(
                    pass(&q, &lin, HORIZON_REVOLUTIONS, &COARSE),
                    Pass::Grazes,
                    "{what}, ε = {epsilon}"
                );
                let decision = free_flight(&q, &lin, HORIZON_REVOLUTIONS);
                if epsilon < 0.0 {
                    assert!(
                        matches!(decision, FreeFlight::Untouched | FreeFlight::UntouchedInRun),
                        "{what}, ε = {epsilon}: {decision:?}"
                    );
                    let sim = simulate(&q, &lin, Detail::Full);
                    assert!(
                        !sim.contact(),
                        "{what}, ε = {epsilon}: the simulation touches"
                    );
                    assert_eq!((sim.torque_mean(), sim.torque_peak()), (0.0, 0.0));
                    clear += 1;
                } else {
                    assert_eq!(
                        decision,
                        FreeFlight::TouchesInLastHalf,
                        "{what}, ε = {epsilon}"
                    );
                    let sim = simulate(&q, &lin, Detail::ContactOnly);
                    assert!(sim.contact(), "{what}, ε = {epsilon}: no contact");
                    touching += 1;
                }
            }
        }
        eprintln!("grazing motions: {clear} clear, {touching} touching, all decided");
        assert!(clear >= 10 && touching >= 10, "{clear} {touching}");
    }
}
