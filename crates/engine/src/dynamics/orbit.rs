//! Step 3b of docs/model.md §5.3: periodic steady states by shooting, the second fast path of
//! the collision torque.
//!
//! Where the steady whirl of step 3a does not apply or is not stable, the motion that step 3's
//! simulation settles into is usually periodic in a suitable frame, and the orbit is solved
//! for instead of integrated out:
//!
//! - *autonomous*: K and C isotropic (the test of step 3a) and no axial forcing, but no stable
//!   fixed point (the rupture fold): a limit cycle of unknown period T of the turning-frame
//!   equations of [`super::whirl`];
//! - *forced, turning frame*: K and C isotropic with an axial forcing F_a·sin(n_a·ω₂·t), which
//!   acts on z alone and so is the same in the turning frame: period T = 2π/(n_a·ω₂);
//! - *forced, stationary frame*: K or C anisotropic, the stationary-frame equations of step 3
//!   with period T = 2π/ω₂ (n_a an integer; otherwise there is no common period and step 3
//!   decides).
//!
//! The start is a short run from step 3's start state at its tolerances ([`START_REVOLUTIONS`]
//! revolutions, with the integrator of the orbit's period maps, below) in the orbit's frame. For
//! the autonomous case the period is estimated from that run (the first return of the state close
//! to its end, [`estimate_period`]) and the phase is fixed by a Poincaré section through the start
//! on the coordinate that moves fastest there. Newton on the period map
//! ([`crate::numerics::shooting`]) with the monodromy matrix from the variational equations of the
//! discrete period map converges to a scaled residual ≤ 1e-8 (the state scale of step 3: h₀, h₀/r_o
//! and ω₂ times those); the orbit is accepted only if every Floquet multiplier but the trivial one
//! of the autonomous case has |μ| < 1 − 1e-6, and only if the orbit moves at all (an orbit that is
//! a fixed point is step 3a's business: a marginal fixed point is not a stable orbit). Then T_c is
//! the time-mean of f·(F_c,u + F_c,l)·r_o over one period (trapezoid rule over the accepted steps,
//! as step 3), T_c,peak its maximum and contact = any contact on the orbit. Everything else returns
//! an [`OrbitFailure`] and the caller runs step 3 unchanged.
//!
//! *Implementation choice (cost).* Shooting is tried only where the start run has brought the
//! state within 1e-2 (scaled) of its return after one period, and Newton is given 6 iterations:
//! a monodromy matrix costs about three period maps, so an orbit that needs several of them costs
//! more than the 40 revolutions of step 3 (measured at the rupture folds of `spiral70` and `smooth`,
//! where the cycle takes two revolutions and four revolutions of step 3 leave the state 0.5 from
//! it). An autonomous start that is still that far from its return is run on for another
//! [`START_REVOLUTIONS`] and shot again, up to [`START_STAGES`] runs in all: with the implicit
//! integrator a stage costs a fraction of a millisecond, and `smooth` at 1600 rpm needs more
//! than eight revolutions (docs/model.md §5.3 step 3b, cost); a forced start is not run on,
//! where no such gain was measured. So is an autonomous start that shows no return to estimate
//! a period from ([`estimate_period`]): its motion is still growing towards its first contact,
//! or has only just touched. In a direct optimisation 455 contact-only probes went to the
//! simulation that way (8.5 s of a 17 s run on one thread), each a rim that first touched
//! between 3.5 and 6 revolutions and then stayed in contact: run on, step 3b finds their orbits. A limit-cycle start that has not touched is not iterated
//! on ([`newton_budget`]): it lies on the contact-free linear motion, Newton from there was
//! measured never to reach an accepted cycle, and in a direct optimisation such starts were
//! 1 572 of its 1 818 failing shootings, about 2.4 ms of Newton each.
//!
//! *Implementation choice (integration).* A limit cycle — which always touches: without contact
//! the autonomous equations are linear and have no isolated cycle — is integrated (start run,
//! period maps, monodromy matrix and statistics) with the L-stable linearly implicit RODAS3
//! ([`crate::numerics::rosenbrock`]) at step 3's rtol [`RTOL_STEP3`] and atol scale, in the
//! polar tilt coordinates of [`super::polar`] (in Cartesian coordinates the stiff radial
//! direction of a touching rim turns within every step, and the steps stayed at 1.7e-5 s), with
//! no step cap in contact (the method damps the contact and squeeze modes that the cap resolves
//! for an explicit method) and the approach to a contact resolved as below. At the `radial`
//! fold a period map then takes 48 steps instead of about 6 700. The monodromy matrix and
//! ∂x(T)/∂(ln T) are the exact derivatives of that discrete map on the frozen step sequence
//! ([`rosenbrock_replay_tangent`], its second-derivative terms from central differences of the
//! analytic Jacobian), carried to the Cartesian turning frame by the chain rule. Being the
//! discrete map's, its multipliers damp the modes faster than its steps (L-stability): for a
//! limit cycle that is harmless, every non-trivial multiplier is tiny (≈ 1e-19 at the folds).
//! Forced orbits keep Dormand–Prince 5(4) with step 3's caps (a tenth
//! of the contact period in contact, half the time to close the gap outside), at rtol
//! [`RTOL_STEP3`] when the start run touched and [`RTOL_SMOOTH`] otherwise (tight enough that the
//! contact-free forced response agrees with step 1's complex amplitude to 1e-9): a forced
//! orbit's slowest mode is often the lightly damped contact mode (|μ| ≈ 0.012 per period at
//! 4000 rpm with 5 N of axial force), which the implicit map would damp to 0.0017, and its
//! start run with RODAS3 made the orbit ten times slower. Dormand–Prince's monodromy matrix is
//! the exact derivative of its period map on the step sequence of the nominal trajectory, the
//! variational equations of each stage integrated with it in one pass
//! ([`dopri5_replay_tangent`]), with the contact law's Jacobian of
//! [`super::contact_gradient`] (the law is a penalty force, so there is no impact to locate; its
//! kinks are crossed within a step as by the period map itself). Newton adapts the step
//! sequence anew after every step larger than 1e-2 (scaled) and converges on one fixed sequence
//! at the end.

use std::f64::consts::TAU;

use super::linear::LinearResponse;
use super::polar;
use super::rub::{
    contact_period, integrator_options, revolution_period, start_state, state_scale, Plate,
};
use super::whirl::TurningFrame;
use super::{axial_frequency, PlateDynamicsInput};
use crate::numerics::ode::{
    dopri5, dopri5_replay, dopri5_replay_tangent, Dopri5Options, Dopri5Report, Dopri5Status,
    Linearised,
};
use crate::numerics::rosenbrock::{
    rosenbrock, rosenbrock_replay, rosenbrock_replay_tangent, RosenbrockOptions,
};
use crate::numerics::shooting::{
    shoot, PeriodMap, PeriodicSolution, ShootingFailure, ShootingOptions,
};

/// Relative tolerance of the period-map integrations of a contact-free orbit (module docs).
const RTOL_SMOOTH: f64 = 1e-10;
/// Relative tolerance of step 3, of the start run and of the period maps of an orbit that
/// touches (module docs).
const RTOL_STEP3: f64 = 1e-6;
/// Revolutions of step 3 run before shooting.
const START_REVOLUTIONS: f64 = 4.0;
/// Start runs of [`START_REVOLUTIONS`] an autonomous orbit may take before shooting is given
/// up because the start is still too far from its return (module docs): with RODAS3 a stage
/// costs about 0.3 ms, so six are cheap next to the simulation they may save.
const START_STAGES: usize = 6;
/// The step cap out of contact, as a fraction of step 3's contact cap, below which the steps
/// towards a contact do not shrink (step 3: 1). The contact law jumps by c_s·δ̇ where a contact
/// begins; a step across that instant makes the period map jump by an amount that grows with
/// the step, which Newton cannot resolve (module docs).
const APPROACH_FLOOR: f64 = 1e-3;
/// Newton converges when the scaled residual |x(T) − x₀| is at or below this
/// (docs/model.md §5.3 step 3b).
const RESIDUAL_TOL: f64 = 1e-8;
/// Floquet multipliers other than the trivial one must have |μ| < 1 − this.
const FLOQUET_MARGIN: f64 = 1e-6;
/// Newton iterations before the orbit is given up.
const MAX_NEWTON: usize = 6;
/// Shooting is tried only from a start run that ends within this scaled distance of its own
/// return after one period: farther away, Newton needs several monodromy matrices (about three
/// period maps each) and costs more than the simulation it would replace (module docs).
const MAX_START_RESIDUAL: f64 = 1e-2;
/// An orbit must move by at least this much (scaled) over its period to be one.
const MIN_EXCURSION: f64 = 1e-6;

/// Revolutions of the motion from step 3's start that step 3b can look at before it gives up:
/// its start runs and one period map from their end (a period estimate is at most the run's
/// length). A motion that stays clear of the steel over them leaves step 3b nothing to accept
/// (docs/model.md §5.3 step 3, the contact-free start).
pub(super) const HORIZON_REVOLUTIONS: f64 = 2.0 * START_STAGES as f64 * START_REVOLUTIONS;

/// Whether step 3b would look for a limit cycle (not a forced orbit) at `p` (module docs): an
/// accepted limit cycle always touches.
pub(super) fn is_autonomous(p: &PlateDynamicsInput) -> bool {
    OrbitProblem::new(p).is_some_and(|o| o.kind == OrbitKind::Autonomous)
}

/// Whether step 3b can accept nothing at `p` when step 3's motion stays clear of the steel
/// through its N_rev revolutions: a limit cycle is shot only from a start run that has touched
/// ([`newton_budget`]), and all its start runs lie within those revolutions.
pub(super) fn accepts_nothing_while_clear(p: &PlateDynamicsInput) -> bool {
    is_autonomous(p) && f64::from(p.revolutions) >= START_STAGES as f64 * START_REVOLUTIONS
}

/// Which kind of periodic steady state (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum OrbitKind {
    Autonomous,
    ForcedTurning,
    ForcedStationary,
}

/// Why step 3b found no orbit, so that step 3 runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum OrbitFailure {
    /// ω₂ = 0, or an anisotropic plate with a non-integer axial order: no common period.
    NoPeriod,
    /// The start run of step 3 did not complete.
    StartRun,
    /// The start run shows no return that would give the period of a limit cycle.
    NoPeriodEstimate,
    /// Newton on the period map failed.
    Shooting(ShootingFailure),
    /// The orbit has a Floquet multiplier on or outside the unit circle.
    Unstable,
    /// The orbit does not move: a fixed point, not a cycle.
    Degenerate,
    /// A limit cycle's start run has not touched, and a limit cycle always touches
    /// ([`newton_budget`]).
    UntouchedStart,
}

/// A stable periodic steady state and its collision torque.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct PeriodicOrbit {
    pub(super) kind: OrbitKind,
    /// Time-mean of T_c over one period.
    pub(super) torque_mean_nm: f64,
    /// Maximum of T_c over the period.
    pub(super) torque_peak_nm: f64,
    /// Any contact force on the orbit.
    pub(super) contact: bool,
    /// The shooting solution: start state (in the orbit's frame), period, multipliers.
    pub(super) solution: PeriodicSolution<6>,
    /// Time at which the orbit starts (the end of the start run).
    pub(super) start_time_s: f64,
}

/// The equations of motion in the frame of the orbit.
enum Equations {
    Turning(TurningFrame),
    Stationary(Plate),
}

impl Equations {
    fn rhs(&self, t: f64, y: &[f64; 6]) -> [f64; 6] {
        match self {
            Equations::Turning(f) => f.rhs(t, y),
            Equations::Stationary(p) => p.rhs(t, y),
        }
    }

    /// [`Self::rhs`] with its derivatives (the variational equations of step 3b).
    fn linearised(&self, t: f64, y: &[f64; 6]) -> Linearised<6> {
        match self {
            Equations::Turning(f) => f.linearised(t, y),
            Equations::Stationary(p) => p.linearised(t, y),
        }
    }

    /// Step 3's step cap with the cap `in_contact` in contact and the approach to a contact
    /// resolved down to `floor`.
    fn max_step(&self, y: &[f64; 6], in_contact: f64, floor: f64) -> f64 {
        match self {
            Equations::Turning(f) => f.max_step(y, in_contact, floor),
            Equations::Stationary(p) => p.max_step_with(y, in_contact, floor),
        }
    }
}

/// The plate's equations in the frame of its orbit, their period map and its settings.
struct OrbitProblem {
    kind: OrbitKind,
    equations: Equations,
    /// Known period of a forced orbit; `None` when autonomous.
    forced_period: Option<f64>,
    contact_step: f64,
    friction_radius: f64,
    plate: Plate,
    frame: Option<TurningFrame>,
}

/// The integrator of a period map (module docs, integration).
#[derive(Debug, Clone, Copy)]
enum Scheme {
    /// Dormand–Prince 5(4): forced orbits, whose multipliers must resolve the contact mode.
    Explicit(Dopri5Options<6>),
    /// RODAS3 in polar tilt coordinates: limit cycles, whose contact and squeeze modes would
    /// hold an explicit method to steps far below the orbit's own time scale.
    Implicit(RosenbrockOptions<6>),
}

/// The period map from the time `t0` on (the forced equations depend on the phase).
struct OrbitMap<'a> {
    problem: &'a OrbitProblem,
    t0: f64,
    scheme: Scheme,
}

impl OrbitMap<'_> {
    /// Integrates adaptively from (t0, x0) over `period`, calling `observer` at every accepted
    /// step; `None` when the integration does not complete.
    fn integrate(
        &self,
        x0: &[f64; 6],
        period: f64,
        observer: impl FnMut(f64, &[f64; 6]),
    ) -> Option<[f64; 6]> {
        let eq = &self.problem.equations;
        let (in_contact, floor) = self.problem.map_caps();
        let end = self.t0 + period;
        let r = match &self.scheme {
            Scheme::Explicit(opts) => dopri5(
                |t, y| eq.rhs(t, y),
                self.t0,
                *x0,
                end,
                opts,
                |_, y| eq.max_step(y, in_contact, floor),
                observer,
            ),
            Scheme::Implicit(opts) => {
                return implicit_run(eq, self.t0, x0, end, opts, floor, observer)
                    .filter(|r| r.status == Dopri5Status::Completed)
                    .map(|r| polar::cartesian(&r.y));
            }
        };
        (r.status == Dopri5Status::Completed).then_some(r.y)
    }
}

/// RODAS3 in polar tilt coordinates ([`polar`]) from the Cartesian state `x0` at `t0` to
/// `t_end`, with the observer seeing Cartesian states; `None` at zero tilt. In contact there
/// is no step cap: the implicit method damps the contact modes that the cap resolves for the
/// explicit one; the approach to a contact stays resolved down to `floor`.
fn implicit_run(
    eq: &Equations,
    t0: f64,
    x0: &[f64; 6],
    t_end: f64,
    opts: &RosenbrockOptions<6>,
    floor: f64,
    mut observer: impl FnMut(f64, &[f64; 6]),
) -> Option<Dopri5Report<6>> {
    let p0 = polar::polar(x0)?;
    Some(rosenbrock(
        |t, p| polar::rhs(|t, y| eq.rhs(t, y), t, p),
        |t, p| polar::linearised(|t, y| eq.linearised(t, y), t, p),
        t0,
        p0,
        t_end,
        opts,
        |_, p| eq.max_step(&polar::cartesian(p), f64::INFINITY, floor),
        |t, p| observer(t, &polar::cartesian(p)),
    ))
}

impl PeriodMap<6> for OrbitMap<'_> {
    fn flow(&self, x0: &[f64; 6], period: f64) -> Option<([f64; 6], Vec<f64>)> {
        let mut fractions = Vec::new();
        let end = self.integrate(x0, period, |t, _| fractions.push((t - self.t0) / period))?;
        Some((end, fractions))
    }

    fn replay(&self, x0: &[f64; 6], period: f64, fractions: &[f64]) -> Option<[f64; 6]> {
        let eq = &self.problem.equations;
        let times = fractions.iter().map(|f| self.t0 + f * period);
        match &self.scheme {
            Scheme::Explicit(_) => dopri5_replay(|t, y| eq.rhs(t, y), self.t0, *x0, times),
            Scheme::Implicit(_) => rosenbrock_replay(
                |t, p| polar::rhs(|t, y| eq.rhs(t, y), t, p),
                |t, p| polar::linearised(|t, y| eq.linearised(t, y), t, p),
                self.t0,
                polar::polar(x0)?,
                times,
            )
            .map(|p| polar::cartesian(&p)),
        }
    }

    fn monodromy(
        &self,
        x0: &[f64; 6],
        period: f64,
        fractions: &[f64],
    ) -> Option<([f64; 6], [[f64; 6]; 6], [f64; 6])> {
        let eq = &self.problem.equations;
        let times = fractions.iter().map(|f| self.t0 + f * period);
        match &self.scheme {
            Scheme::Explicit(_) => {
                dopri5_replay_tangent(|t, y| eq.linearised(t, y), self.t0, *x0, times)
            }
            Scheme::Implicit(opts) => {
                // Φ = ∂y/∂p(end)·Φ_p·∂p/∂y(start), and likewise ∂x(T)/∂ln T.
                let into = polar::polar_derivative(x0)?;
                let (end, phi_p, d_p) = rosenbrock_replay_tangent(
                    |t, p| polar::linearised(|t, y| eq.linearised(t, y), t, p),
                    self.t0,
                    polar::polar(x0)?,
                    times,
                    opts,
                )?;
                let out = polar::cartesian_derivative(&end);
                let mul = |a: &[[f64; 6]; 6], b: &[[f64; 6]; 6]| -> [[f64; 6]; 6] {
                    std::array::from_fn(|i| {
                        std::array::from_fn(|j| (0..6).map(|k| a[i][k] * b[k][j]).sum())
                    })
                };
                let phi = mul(&mul(&out, &phi_p), &into);
                let d = std::array::from_fn(|i| (0..6).map(|k| out[i][k] * d_p[k]).sum());
                Some((polar::cartesian(&end), phi, d))
            }
        }
    }
}

impl OrbitProblem {
    /// The orbit's frame and kind (module docs), or `None` when there is no period.
    fn new(p: &PlateDynamicsInput) -> Option<Self> {
        let omega = p.plate_speed_rad_s;
        if omega == 0.0 {
            return None;
        }
        let contact_step = 0.1 * contact_period(p);
        let omega_a = axial_frequency(p);
        let forced = p.dynamics.axial_force_n != 0.0 && omega_a != 0.0;
        let plate = Plate::new(p, contact_step);
        let friction_radius = p.dynamics.friction_coefficient * p.outer_radius_m;
        if let Some(frame) = TurningFrame::isotropic(p) {
            let (kind, forced_period) = if forced {
                (OrbitKind::ForcedTurning, Some(TAU / omega_a.abs()))
            } else {
                (OrbitKind::Autonomous, None)
            };
            return Some(Self {
                kind,
                equations: Equations::Turning(frame),
                forced_period,
                contact_step,
                friction_radius,
                plate,
                frame: Some(frame),
            });
        }
        if forced && p.dynamics.axial_order.fract() != 0.0 {
            return None;
        }
        Some(Self {
            kind: OrbitKind::ForcedStationary,
            equations: Equations::Stationary(plate.clone()),
            forced_period: Some(TAU / omega.abs()),
            contact_step,
            friction_radius,
            plate,
            frame: None,
        })
    }

    /// Step caps of the period maps (in contact: step 3's; the floor of the approach: finer
    /// than step 3's), module docs.
    fn map_caps(&self) -> (f64, f64) {
        (self.contact_step, APPROACH_FLOOR * self.contact_step)
    }

    /// T_c at the state y of the orbit's frame (paper Eq. 21).
    fn torque(&self, y: &[f64; 6]) -> f64 {
        match &self.frame {
            Some(f) => {
                let (fu, fl) = f.contact_forces(y);
                self.friction_radius * (fu + fl)
            }
            None => self.plate.torque_at(y),
        }
    }

    /// A stationary state at t = 0 in the orbit's frame: at t = 0 the turning frame coincides
    /// with the stationary one, ψ = φ and ψ̇ = φ̇ − iω₂φ.
    fn to_frame(&self, y: [f64; 6], omega: f64) -> [f64; 6] {
        if self.frame.is_none() {
            return y;
        }
        [
            y[0],
            y[1],
            y[2],
            y[3],
            y[4] + omega * y[2],
            y[5] - omega * y[1],
        ]
    }
}

/// Step 3b: the stable periodic steady state of the plate, or why there is none.
pub(super) fn periodic_orbit(
    p: &PlateDynamicsInput,
    linear: &LinearResponse,
) -> Result<PeriodicOrbit, OrbitFailure> {
    let problem = OrbitProblem::new(p).ok_or(OrbitFailure::NoPeriod)?;
    let scale = state_scale(p);

    // The start: a short run of step 3 in the orbit's frame.
    let autonomous = problem.forced_period.is_none();
    let mut run = StartRun::new(&problem, p, linear);
    let mut stages = 0;
    let (map, solution) = loop {
        run.extend(&problem, p, START_REVOLUTIONS * revolution_period(p))?;
        stages += 1;
        match shoot_from(&problem, p, &run, &scale, newton_budget(&problem, &run)) {
            Err(OrbitFailure::Shooting(ShootingFailure::FarStart))
                if autonomous && stages < START_STAGES => {}
            // No return yet: a motion still growing towards its first contact, or one that has
            // only just touched (module docs, cost).
            Err(OrbitFailure::NoPeriodEstimate) if autonomous && stages < START_STAGES => {}
            // Not even a start within the tolerance: an untouched start is no limit cycle.
            Ok(_) if autonomous && !run.touched => return Err(OrbitFailure::UntouchedStart),
            other => break other?,
        }
    };
    if !solution.is_stable(autonomous, FLOQUET_MARGIN) {
        return Err(OrbitFailure::Unstable);
    }
    let (torque_mean_nm, torque_peak_nm, contact, excursion) =
        orbit_statistics(&problem, &map, &solution, &scale);
    if excursion < MIN_EXCURSION {
        return Err(OrbitFailure::Degenerate);
    }
    Ok(PeriodicOrbit {
        kind: problem.kind,
        torque_mean_nm,
        torque_peak_nm,
        contact,
        solution,
        start_time_s: run.t,
    })
}

/// The start run of step 3b in the orbit's frame, extendable by further revolutions.
struct StartRun {
    t: f64,
    y: [f64; 6],
    /// The integrator's proposed step, to continue the run where it stopped.
    next_step: Option<f64>,
    /// Its accepted states (autonomous orbits only: the period estimate reads them).
    trajectory: Vec<(f64, [f64; 6])>,
    /// Whether any state touched.
    touched: bool,
}

impl StartRun {
    /// A run not yet begun, at step 3's start state in the orbit's frame.
    fn new(problem: &OrbitProblem, p: &PlateDynamicsInput, linear: &LinearResponse) -> Self {
        Self {
            t: 0.0,
            y: problem.to_frame(start_state(p, linear), p.plate_speed_rad_s),
            next_step: None,
            trajectory: Vec::new(),
            touched: false,
        }
    }

    /// Continues the run by `duration` with RODAS3 at step 3's tolerances (module docs,
    /// integration).
    fn extend(
        &mut self,
        problem: &OrbitProblem,
        p: &PlateDynamicsInput,
        duration: f64,
    ) -> Result<(), OrbitFailure> {
        let eq = &problem.equations;
        let autonomous = problem.forced_period.is_none();
        let (trajectory, touched) = (&mut self.trajectory, &mut self.touched);
        let observer = |t: f64, y: &[f64; 6]| {
            *touched = *touched || problem.torque(y) > 0.0;
            if autonomous {
                trajectory.push((t, *y));
            }
        };
        // A limit cycle's start runs as its period maps, with RODAS3; a forced orbit's as step
        // 3 (its period maps are Dormand–Prince's, module docs).
        let r = if autonomous {
            let mut opts = implicit_options(p, &self.y);
            opts.initial_step = self.next_step;
            let (_, floor) = problem.map_caps();
            implicit_run(
                eq,
                self.t,
                &self.y,
                self.t + duration,
                &opts,
                floor,
                observer,
            )
            .map(|mut r| {
                r.y = polar::cartesian(&r.y);
                r
            })
        } else {
            let step = problem.contact_step;
            let mut opts = integrator_options(p, RTOL_STEP3);
            opts.initial_step = self.next_step;
            Some(dopri5(
                |t, y| eq.rhs(t, y),
                self.t,
                self.y,
                self.t + duration,
                &opts,
                |_, y| eq.max_step(y, step, step),
                observer,
            ))
        }
        .filter(|r| r.status == Dopri5Status::Completed)
        .ok_or(OrbitFailure::StartRun)?;
        self.t = r.t;
        self.y = r.y;
        self.next_step = (r.next_step.is_finite() && r.next_step > 0.0).then_some(r.next_step);
        Ok(())
    }
}

/// Newton iterations allowed from the start run `run`: none for a limit cycle whose start has
/// not touched (module docs, cost). Such a start is still on the contact-free motion of the
/// linear equations, whose period map has no fixed point on the section but the equilibrium
/// (and that only where the section passes through it), and an accepted limit cycle always
/// touches; Newton from it was measured never to reach one (docs/model.md §5.3 step 3b, cost).
/// A start far from its return is run on as before; any other untouched start is given up
/// ([`OrbitFailure::UntouchedStart`] when it already returns within the tolerance).
fn newton_budget(problem: &OrbitProblem, run: &StartRun) -> usize {
    if problem.kind == OrbitKind::Autonomous && !run.touched {
        0
    } else {
        MAX_NEWTON
    }
}

/// Newton on the period map from the end of the start run `run` (period estimated from the run
/// when autonomous, with the Poincaré section on the coordinate that moves fastest there).
fn shoot_from<'a>(
    problem: &'a OrbitProblem,
    p: &PlateDynamicsInput,
    run: &StartRun,
    scale: &[f64; 6],
    max_iterations: usize,
) -> Result<(OrbitMap<'a>, PeriodicSolution<6>), OrbitFailure> {
    let eq = &problem.equations;
    let (period, section) = match problem.forced_period {
        Some(t) => (t, None),
        None => {
            let period =
                estimate_period(&run.trajectory, scale).ok_or(OrbitFailure::NoPeriodEstimate)?;
            let f = eq.rhs(run.t, &run.y);
            let section = (0..6)
                .max_by(|&a, &b| {
                    let va = (f[a] / scale[a]).abs();
                    let vb = (f[b] / scale[b]).abs();
                    va.total_cmp(&vb)
                })
                .unwrap_or(0);
            (period, Some(section))
        }
    };
    let map = OrbitMap {
        problem,
        t0: run.t,
        // A limit cycle always touches: without contact the autonomous equations are linear
        // and have no isolated cycle, so its maps are implicit even before the start run has
        // touched (a contact-free Dormand–Prince map at rtol 1e-10 only to find the start far
        // cost `smooth` at 1600 rpm 9 ms).
        scheme: match (problem.kind, run.touched) {
            (OrbitKind::Autonomous, _) => Scheme::Implicit(implicit_options(p, &run.y)),
            (_, false) => Scheme::Explicit(integrator_options(p, RTOL_SMOOTH)),
            (_, true) => Scheme::Explicit(integrator_options(p, RTOL_STEP3)),
        },
    };
    let opts = ShootingOptions {
        scale: *scale,
        tolerance: RESIDUAL_TOL,
        max_iterations,
        section,
        max_start_residual: MAX_START_RESIDUAL,
    };
    let solution = shoot(&map, run.y, period, &opts).map_err(OrbitFailure::Shooting)?;
    Ok((map, solution))
}

/// RODAS3 at step 3's tolerances and attempt budget in the polar coordinates of [`polar`] from
/// the Cartesian state `y` on (module docs, integration): the angle and its rate get the tilt's
/// absolute tolerances over the tilt magnitude (at least h₀/r_o), so that an error of the angle
/// is measured by the displacement of the rim it makes.
fn implicit_options(p: &PlateDynamicsInput, y: &[f64; 6]) -> RosenbrockOptions<6> {
    let dp = integrator_options(p, RTOL_STEP3);
    let tilt = (y[1] * y[1] + y[2] * y[2])
        .sqrt()
        .max(p.clearance_scale_m / p.outer_radius_m);
    let mut atol = dp.atol;
    atol[2] = atol[1] / tilt;
    atol[5] = atol[4] / tilt;
    let mut opts = RosenbrockOptions::new(dp.rtol, atol);
    opts.max_attempts = dp.max_attempts;
    opts
}

/// Mean and peak of T_c over one period (trapezoid rule over the accepted steps of the
/// adaptive period map, as step 3), any contact, and the largest scaled distance from the start.
fn orbit_statistics(
    problem: &OrbitProblem,
    map: &OrbitMap<'_>,
    solution: &PeriodicSolution<6>,
    scale: &[f64; 6],
) -> (f64, f64, bool, f64) {
    let x0 = solution.start;
    let t0 = map.t0;
    let mut prev = (t0, problem.torque(&x0));
    let (mut integral, mut peak, mut contact) = (0.0, prev.1, prev.1 > 0.0);
    let mut excursion: f64 = 0.0;
    map.integrate(&x0, solution.period, |t, y| {
        let torque = problem.torque(y);
        integral += 0.5 * (t - prev.0) * (prev.1 + torque);
        peak = peak.max(torque);
        contact |= torque > 0.0;
        prev = (t, torque);
        let d = (0..6)
            .map(|i| ((y[i] - x0[i]) / scale[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        excursion = excursion.max(d);
    });
    (integral / solution.period, peak, contact, excursion)
}

/// The period of a limit cycle from the recorded states of the start run: going back in time
/// from the last state, the scaled distance to it first rises to a local maximum; beyond it,
/// the lag of its smallest value (the closest return) is the estimate. `None` when that
/// distance is not below half the maximum before it (no oscillation: a decaying or growing
/// motion).
fn estimate_period(trajectory: &[(f64, [f64; 6])], scale: &[f64; 6]) -> Option<f64> {
    let (t_end, y_end) = *trajectory.last()?;
    let distance = |y: &[f64; 6]| {
        (0..6)
            .map(|i| ((y[i] - y_end[i]) / scale[i]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let back: Vec<(f64, f64)> = trajectory
        .iter()
        .rev()
        .map(|(t, y)| (*t, distance(y)))
        .collect();
    let first_peak = back.windows(2).position(|w| w[1].1 < w[0].1)?;
    let peak = back[first_peak].1;
    let (t, d) = back[first_peak..]
        .iter()
        .copied()
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    (d < 0.5 * peak && t < t_end).then_some(t_end - t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{RubPath, RubSolver};
    use crate::dynamics::linear::linear_response;
    use crate::dynamics::test_support::{diag, plate, unstable_plates};
    use nalgebra::{Complex, Matrix3};

    /// The state of step 1's linear steady response at time t in the orbit's frame.
    fn linear_state(
        p: &PlateDynamicsInput,
        lin: &LinearResponse,
        t: f64,
        turning: bool,
    ) -> [f64; 6] {
        let mut y = [p.equilibrium_z_m, 0.0, 0.0, 0.0, 0.0, 0.0];
        for h in lin.harmonics.iter().flatten() {
            let e = Complex::from_polar(1.0, h.omega * t);
            for i in 0..3 {
                y[i] += (h.x[i] * e).re;
                y[3 + i] += (h.x[i] * e * Complex::new(0.0, h.omega)).re;
            }
        }
        if !turning {
            return y;
        }
        // ψ = φ·e^{−iω₂t}, ψ̇ = (φ̇ − iω₂φ)·e^{−iω₂t}.
        let w = p.plate_speed_rad_s;
        let back = Complex::from_polar(1.0, -w * t);
        let phi = Complex::new(y[1], y[2]);
        let phi_dot = Complex::new(y[4], y[5]);
        let psi = phi * back;
        let psi_dot = (phi_dot - Complex::new(0.0, w) * phi) * back;
        [y[0], psi.re, psi.im, y[3], psi_dot.re, psi_dot.im]
    }

    fn contact_free(mut p: PlateDynamicsInput) -> PlateDynamicsInput {
        p.upper_clearance_m = 1.0;
        p.lower_clearance_m = 1.0;
        p.rub_solver = RubSolver::Auto;
        p
    }

    #[test]
    fn contact_free_forced_response_equals_the_complex_amplitude_of_step_1() {
        // Isotropic (turning frame, T = 2π/(n_a·ω₂)) and anisotropic (stationary frame,
        // T = 2π/ω₂): the linear equations' periodic solution is step 1's Re(X·e^{iΩt}).
        let mut iso = contact_free(plate());
        iso.equilibrium_z_m = 1e-5;
        iso.dynamics.axial_force_n = 20.0;
        iso.dynamics.axial_order = 3.0;
        iso.stiffness = Matrix3::new(2e5, 0.0, 0.0, 0.0, 300.0, 80.0, 0.0, -80.0, 300.0);
        iso.damping = Matrix3::new(80.0, 0.0, 0.0, 0.0, 0.5, 0.03, 0.0, -0.03, 0.5);
        let mut aniso = iso.clone();
        aniso.dynamics.axial_order = 2.0;
        aniso.stiffness = Matrix3::new(2e5, 30.0, -20.0, 5.0, 300.0, 80.0, -3.0, -80.0, 260.0);
        aniso.damping = diag(80.0, 0.5, 0.4);
        for (p, kind) in [
            (iso, OrbitKind::ForcedTurning),
            (aniso, OrbitKind::ForcedStationary),
        ] {
            let lin = linear_response(&p);
            let orbit = periodic_orbit(&p, &lin).expect("a stable forced response");
            assert_eq!(orbit.kind, kind);
            assert!(!orbit.contact && orbit.torque_peak_nm == 0.0);
            assert!(orbit.solution.residual <= RESIDUAL_TOL);
            let want = linear_state(
                &p,
                &lin,
                orbit.start_time_s,
                kind == OrbitKind::ForcedTurning,
            );
            let scale = state_scale(&p);
            let amplitude = (0..6)
                .map(|i| (want[i] / scale[i]).abs())
                .fold(0.0, f64::max);
            for i in 0..6 {
                let err = ((orbit.solution.start[i] - want[i]) / scale[i]).abs();
                assert!(
                    err <= 1e-9 * amplitude,
                    "{kind:?}: x0[{i}] = {} vs {} (scaled error {err:e}, amplitude {amplitude})",
                    orbit.solution.start[i],
                    want[i]
                );
            }
        }
    }

    /// The reference `radial` design's plate at 4000 rpm (aerated gap, the unbalance whirl
    /// presses the rim into the steel) with an axial force of 5 N at the plate speed that makes
    /// the contact forces breathe.
    fn forced_rubbing_plate() -> PlateDynamicsInput {
        let mut design = crate::Design::default();
        design.dynamics.axial_force_n = 5.0;
        let pack = crate::Pack::new(&design).expect("valid");
        pack.first_plate_input(4000.0)
    }

    /// Integrates the orbit's equations from (t0, x0) at rtol with step 3's caps and returns the
    /// states at t0 + k·T, k = 1..=n.
    fn return_map(
        p: &PlateDynamicsInput,
        t0: f64,
        x0: [f64; 6],
        period: f64,
        n: usize,
        rtol: f64,
    ) -> Vec<[f64; 6]> {
        let problem = OrbitProblem::new(p).expect("periodic");
        let eq = &problem.equations;
        let opts = integrator_options(p, rtol);
        let mut x = x0;
        (1..=n)
            .map(|k| {
                let (a, b) = (t0 + (k - 1) as f64 * period, t0 + k as f64 * period);
                let r = dopri5(
                    |t, y| eq.rhs(t, y),
                    a,
                    x,
                    b,
                    &opts,
                    |_, y| eq.max_step(y, problem.contact_step, problem.contact_step),
                    |_, _| {},
                );
                assert_eq!(r.status, Dopri5Status::Completed);
                x = r.y;
                x
            })
            .collect()
    }

    fn scaled_distance(p: &PlateDynamicsInput, a: &[f64; 6], b: &[f64; 6]) -> f64 {
        let s = state_scale(p);
        (0..6)
            .map(|i| ((a[i] - b[i]) / s[i]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    #[test]
    fn rubbing_orbit_is_the_return_of_a_long_simulation_and_its_multipliers_its_contraction() {
        let p = forced_rubbing_plate();
        let lin = linear_response(&p);
        let orbit = periodic_orbit(&p, &lin).expect("a stable forced orbit");
        assert_eq!(orbit.kind, OrbitKind::ForcedTurning);
        assert!(orbit.contact && orbit.torque_mean_nm > 0.0);
        assert!(
            orbit.torque_peak_nm > orbit.torque_mean_nm,
            "the forces breathe"
        );
        let sol = &orbit.solution;
        assert!(sol.residual <= RESIDUAL_TOL);
        assert_eq!(sol.period, TAU / p.plate_speed_rad_s);
        // Residual: a long simulation of step 3's equations from step 3's start, sampled once
        // per period from the orbit's start time on, returns to the orbit's start.
        let problem = OrbitProblem::new(&p).expect("periodic");
        let y0 = problem.to_frame(start_state(&p, &lin), p.plate_speed_rad_s);
        let settle = return_map(&p, 0.0, y0, orbit.start_time_s, 1, 1e-10)[0];
        let long = return_map(&p, orbit.start_time_s, settle, sol.period, 60, 1e-10);
        let last = long.last().expect("60 periods");
        let err = scaled_distance(&p, last, &sol.start);
        assert!(
            err <= 1e-6,
            "the simulation ends {err:e} (scaled) from the orbit"
        );
        // Floquet multipliers: a perturbation of the orbit's start shrinks per period by the
        // largest multiplier's modulus once the faster modes have died out.
        let mut moduli: Vec<f64> = sol.multipliers.iter().map(|m| m.norm()).collect();
        moduli.sort_by(|a, b| b.total_cmp(a));
        assert!(
            moduli[0] < 1.0 - FLOQUET_MARGIN && moduli[1] < 0.5 * moduli[0],
            "{moduli:?}"
        );
        let scale = state_scale(&p);
        let kicked: [f64; 6] = std::array::from_fn(|i| sol.start[i] + 1e-3 * scale[i]);
        let returns = return_map(&p, orbit.start_time_s, kicked, sol.period, 2, 1e-10);
        let d: Vec<f64> = returns
            .iter()
            .map(|x| scaled_distance(&p, x, &sol.start))
            .collect();
        // The next multiplier is far smaller, so after one period the kick lies along the
        // slowest mode (and two periods bring it to 1e-8 of the kick, above the integration
        // noise of rtol 1e-10).
        let ratio = d[1] / d[0];
        assert!(
            (ratio / moduli[0] - 1.0).abs() <= 0.05,
            "return-map contraction {ratio} vs |μ₁| = {} ({d:?})",
            moduli[0]
        );
    }

    /// Central differences of the orbit equations' right-hand side in y_k (step relative to the
    /// state scale) and in t.
    fn rhs_differences(
        eq: &Equations,
        scale: &[f64; 6],
        t: f64,
        y: &[f64; 6],
    ) -> ([[f64; 6]; 6], [f64; 6]) {
        let mut jac = [[0.0; 6]; 6];
        for k in 0..6 {
            let h = 1e-7 * scale[k];
            let (mut yp, mut ym) = (*y, *y);
            yp[k] += h;
            ym[k] -= h;
            let (fp, fm) = (eq.rhs(t, &yp), eq.rhs(t, &ym));
            for i in 0..6 {
                jac[i][k] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        let dt = 1e-9;
        let (fp, fm) = (eq.rhs(t + dt, y), eq.rhs(t - dt, y));
        (jac, std::array::from_fn(|i| (fp[i] - fm[i]) / (2.0 * dt)))
    }

    #[test]
    fn variational_equations_are_the_derivatives_of_the_right_hand_sides() {
        // Both frames (isotropic: turning; anisotropic: stationary), with axial forcing, at
        // states off contact, on either steel plate and on both, with tilt: the analytic
        // ∂f/∂y and ∂f/∂t against central differences of f (states away from the law's kinks).
        let iso = forced_rubbing_plate();
        let mut aniso = iso.clone();
        aniso.stiffness[(1, 2)] *= 1.1;
        aniso.damping[(1, 1)] *= 1.3;
        let h = iso.upper_clearance_m;
        let tilt = h / iso.outer_radius_m;
        let states = [
            [0.1 * h, 0.2 * tilt, -0.1 * tilt, 0.01, 0.3, -0.2],
            [0.6 * h, 0.5 * tilt, 0.3 * tilt, 0.02, 0.4, 0.1],
            [-0.7 * h, -0.4 * tilt, 0.35 * tilt, -0.01, -0.2, 0.5],
            [0.05 * h, 0.9 * tilt, 0.6 * tilt, 0.003, 0.3, -0.4],
        ];
        let mut contacts = [0usize; 3];
        for p in [&iso, &aniso] {
            let problem = OrbitProblem::new(p).expect("periodic");
            let scale = state_scale(p);
            for y in &states {
                let t = 0.013;
                let lin = problem.equations.linearised(t, y);
                assert_eq!(lin.f, problem.equations.rhs(t, y));
                let (fu, fl) = match &problem.frame {
                    Some(f) => f.contact_forces(y),
                    None => (problem.plate.torque_at(y), 0.0),
                };
                contacts[usize::from(fu > 0.0) + usize::from(fl > 0.0)] += 1;
                let (jac, f_t) = rhs_differences(&problem.equations, &scale, t, y);
                for i in 3..6 {
                    // Row scale: the largest term of the row in scaled units.
                    let row = (0..6)
                        .map(|k| (jac[i][k] * scale[k]).abs())
                        .fold(0.0, f64::max);
                    for k in 0..6 {
                        let err = (lin.jacobian[i][k] - jac[i][k]).abs() * scale[k];
                        assert!(
                            err <= 1e-6 * row,
                            "{:?} ∂f{i}/∂y{k}: {} vs {}",
                            problem.kind,
                            lin.jacobian[i][k],
                            jac[i][k]
                        );
                    }
                    assert!(
                        (lin.f_t[i] - f_t[i]).abs() <= 1e-5 * f_t[i].abs().max(1e-3 * row),
                        "∂f{i}/∂t: {} vs {}",
                        lin.f_t[i],
                        f_t[i]
                    );
                }
                for i in 0..3 {
                    let want: [f64; 6] = std::array::from_fn(|k| f64::from(u8::from(k == i + 3)));
                    assert_eq!(lin.jacobian[i], want);
                }
            }
        }
        assert!(contacts.iter().all(|&n| n > 0), "{contacts:?}");
    }

    /// The end state of `map`'s period map at `sol` from its monodromy pass and from a plain
    /// replay (one discrete map: they must agree), and the largest difference, in scaled units,
    /// between its exact derivatives (Φ and ∂x(T)/∂ln T) and difference quotients of the
    /// replayed map with a step of 1e-6 of the scaled state: forward, or central if `central`.
    fn derivative_error(
        map: &OrbitMap,
        sol: &PeriodicSolution<6>,
        scale: &[f64; 6],
        central: bool,
    ) -> ([f64; 6], [f64; 6], f64) {
        let (end, phi, d_ln_t) = map
            .monodromy(&sol.start, sol.period, &sol.fractions)
            .expect("finite");
        let base = map
            .replay(&sol.start, sol.period, &sol.fractions)
            .expect("finite");
        let eps = 1e-6;
        let mut worst: f64 = 0.0;
        for j in 0..7 {
            let run = |s: f64| {
                if j < 6 {
                    let mut x = sol.start;
                    x[j] += s * eps * scale[j];
                    map.replay(&x, sol.period, &sol.fractions)
                } else {
                    map.replay(&sol.start, sol.period * (1.0 + s * eps), &sol.fractions)
                }
                .expect("finite")
            };
            let (ahead, behind, width) = if central {
                (run(1.0), run(-1.0), 2.0 * eps)
            } else {
                (run(1.0), base, eps)
            };
            for i in 0..6 {
                let fd = (ahead[i] - behind[i]) / (width * scale[i]);
                let exact = if j < 6 {
                    phi[i][j] * scale[j] / scale[i]
                } else {
                    d_ln_t[i] / scale[i]
                };
                worst = worst.max((exact - fd).abs());
            }
        }
        (end, base, worst)
    }

    #[test]
    fn monodromy_of_the_variational_equations_equals_difference_quotients_of_the_period_map() {
        // The reference of the monodromy before the variational equations: forward
        // differences of the replayed period map (relative step 1e-6 of the scaled state), on a
        // rubbing orbit in each frame.
        let iso = forced_rubbing_plate();
        let mut aniso = iso.clone();
        aniso.stiffness[(1, 2)] *= 1.1;
        for p in [&iso, &aniso] {
            let lin = linear_response(p);
            let orbit = periodic_orbit(p, &lin).expect("a stable forced orbit");
            assert!(orbit.contact);
            let problem = OrbitProblem::new(p).expect("periodic");
            let map = OrbitMap {
                problem: &problem,
                t0: orbit.start_time_s,
                scheme: Scheme::Explicit(integrator_options(p, RTOL_STEP3)),
            };
            let sol = &orbit.solution;
            let (end, base, worst) = derivative_error(&map, sol, &state_scale(p), false);
            assert_eq!(end, base, "the same discrete map");
            // Forward differences are first-order: their error is of the order of the step
            // times the curvature, 1e-6 relative to the entries (of order 1 in scaled units).
            assert!(worst <= 1e-4, "{:?}: {worst:e}", orbit.kind);
        }
    }

    #[test]
    fn implicit_monodromy_of_a_fold_cycle_equals_difference_quotients_of_its_period_map() {
        // The `radial` rupture-fold limit cycle (autonomous, pressed into both steel plates):
        // shot with RODAS3 in polar tilt coordinates. Its Φ and ∂x(T)/∂ln T, mapped back to
        // the Cartesian turning frame, against central differences of the replayed map (relative
        // step 1e-6 of the scaled state).
        let design = crate::Design {
            grooves: Some(crate::Grooves::radial()),
            ..crate::Design::default()
        };
        let p = crate::Pack::new(&design)
            .expect("valid")
            .first_plate_input(620.0);
        let lin = linear_response(&p);
        let orbit = periodic_orbit(&p, &lin).expect("a stable limit cycle");
        assert_eq!(orbit.kind, OrbitKind::Autonomous);
        assert!(orbit.contact);
        let problem = OrbitProblem::new(&p).expect("periodic");
        let sol = &orbit.solution;
        let map = OrbitMap {
            problem: &problem,
            t0: orbit.start_time_s,
            scheme: Scheme::Implicit(implicit_options(&p, &sol.start)),
        };
        let scale = state_scale(&p);
        let (end, base, worst) = derivative_error(&map, sol, &scale, true);
        for i in 0..6 {
            assert!(
                ((end[i] - base[i]) / scale[i]).abs() <= 1e-12,
                "the same map"
            );
        }
        // Entries of order 1 (scaled); central differences are accurate to ≈ 1e-8 here.
        assert!(worst <= 1e-5, "{worst:e}");
    }

    /// The unstable seeded plates that have an orbit problem, each with its first start run
    /// of [`START_REVOLUTIONS`] (those whose run fails are left out).
    fn first_start_runs() -> Vec<(String, PlateDynamicsInput, OrbitProblem, StartRun)> {
        unstable_plates()
            .into_iter()
            .filter_map(|(what, p)| {
                let problem = OrbitProblem::new(&p)?;
                let lin = linear_response(&p);
                let mut run = StartRun::new(&problem, &p, &lin);
                run.extend(&problem, &p, START_REVOLUTIONS * revolution_period(&p))
                    .ok()?;
                Some((what, p, problem, run))
            })
            .collect()
    }

    /// The reference for [`newton_budget`]: from every limit-cycle start that has not touched
    /// and is near enough to be shot, at the unstable speeds of the seeded designs, Newton with
    /// the full budget accepts no orbit either (it fails, or its orbit is unstable or does not
    /// move), so giving it no iterations there changes no answer.
    #[test]
    fn newton_from_an_untouched_limit_cycle_start_accepts_nothing() {
        let (mut untouched, mut touched) = (0, 0);
        for (what, p, problem, run) in first_start_runs() {
            let scale = state_scale(&p);
            if run.touched {
                touched += 1;
                continue;
            }
            assert_eq!(newton_budget(&problem, &run), 0, "{what}");
            let full = shoot_from(&problem, &p, &run, &scale, MAX_NEWTON);
            if matches!(full, Err(OrbitFailure::Shooting(ShootingFailure::FarStart))) {
                continue;
            }
            untouched += 1;
            if let Ok((map, solution)) = full {
                let excursion = orbit_statistics(&problem, &map, &solution, &scale).3;
                assert!(
                    !solution.is_stable(true, FLOQUET_MARGIN) || excursion < MIN_EXCURSION,
                    "{what}: Newton from an untouched start accepts an orbit"
                );
            }
        }
        eprintln!("{untouched} untouched limit-cycle starts shot, {touched} touched");
        assert!(untouched >= 20, "{untouched}");
    }

    /// |a/b − 1|, zero where both are equal (both zero included).
    fn relative(a: f64, b: f64) -> f64 {
        if a == b {
            0.0
        } else {
            (a / b - 1.0).abs()
        }
    }

    #[test]
    fn a_start_without_a_return_is_run_on_and_its_orbit_agrees_with_the_simulation() {
        // Unstable speeds of the seeded designs whose first start run shows no return to
        // estimate a period from (still growing towards the first contact, or only just
        // touched): step 3b runs on, and every orbit it then accepts is step 3's answer wherever
        // step 3's last half has settled (T_c within 0.5 %, its peak within 1 %, equal flags).
        use crate::dynamics::rub::simulate;
        use crate::dynamics::Detail;
        let (mut no_return, mut accepted, mut compared) = (0, 0, 0);
        for (what, p, problem, run) in first_start_runs() {
            if problem.kind != OrbitKind::Autonomous {
                continue;
            }
            let lin = linear_response(&p);
            let scale = state_scale(&p);
            let first = shoot_from(&problem, &p, &run, &scale, newton_budget(&problem, &run));
            if !matches!(first, Err(OrbitFailure::NoPeriodEstimate)) {
                continue;
            }
            no_return += 1;
            let Ok(orbit) = periodic_orbit(&p, &lin) else {
                continue;
            };
            accepted += 1;
            assert!(
                orbit.start_time_s > START_REVOLUTIONS * revolution_period(&p),
                "{what}: accepted from the first start run"
            );
            let sim = simulate(&p, &lin, Detail::Full);
            let mut twice = p.clone();
            twice.revolutions *= 2;
            let long = simulate(&twice, &lin, Detail::Full);
            if relative(sim.torque_mean(), long.torque_mean()) >= 1e-4 {
                continue;
            }
            compared += 1;
            let mean = relative(orbit.torque_mean_nm, sim.torque_mean());
            let peak = relative(orbit.torque_peak_nm, sim.torque_peak());
            assert!(
                mean <= 5e-3 && peak <= 1e-2 && orbit.contact == sim.contact(),
                "{what}: T_c {} vs {}, peak {} vs {}, contact {} vs {}",
                orbit.torque_mean_nm,
                sim.torque_mean(),
                orbit.torque_peak_nm,
                sim.torque_peak(),
                orbit.contact,
                sim.contact()
            );
        }
        eprintln!("{no_return} starts without a return, {accepted} orbits accepted after running on, {compared} compared with a settled simulation");
        assert!(compared >= 5, "{no_return} / {accepted} / {compared}");
    }

    #[test]
    fn orbit_without_a_period_or_stability_falls_back_to_the_simulation() {
        // An anisotropic plate forced at a non-integer order has no common period.
        let mut p = forced_rubbing_plate();
        p.rub_solver = RubSolver::Auto;
        p.stiffness[(1, 2)] *= 1.1;
        p.dynamics.axial_order = 1.5;
        p.revolutions = 4;
        let lin = linear_response(&p);
        assert_eq!(periodic_orbit(&p, &lin), Err(OrbitFailure::NoPeriod));
        let r = crate::dynamics::plate_response(&p);
        assert!(r.contact);
        assert_eq!(r.rub_path, RubPath::Simulated);
        // Undamped tilt of an aerated gap: the whirl's phase is marginal, the motion settles
        // onto no isolated orbit, and the simulation decides.
        let mut q = plate();
        q.rub_solver = RubSolver::Auto;
        q.plate_speed_rad_s = crate::rpm_to_rad_s(3000.0);
        q.stiffness = Matrix3::zeros();
        q.damping = Matrix3::zeros();
        q.revolutions = 4;
        let failure = periodic_orbit(&q, &linear_response(&q)).expect_err("no stable orbit");
        assert_ne!(failure, OrbitFailure::NoPeriod, "the turning frame applies");
        assert_eq!(
            crate::dynamics::plate_response(&q).rub_path,
            RubPath::Simulated
        );
    }
}
