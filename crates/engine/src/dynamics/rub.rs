//! Step 3 of docs/model.md §5.3: the rub-impact simulation of one plate with the linear fluid forces
//! and the contact law of paper Eqs 18–19 (see the parent module's docs for the choices made).

use std::cell::Cell;
use std::ops::ControlFlow;

use super::contact_gradient::Rim;
use super::linear::LinearResponse;
use super::{
    axial_frequency, gyroscopic, mass_diagonal, unbalance_couple, Detail, PlateDynamicsInput,
};
use crate::numerics::ode::{dopri5, dopri5_until, Dopri5Options, Dopri5Report, Linearised};

/// Relative tolerance of the rub-impact simulation (docs/model.md §5.3 step 3).
const RTOL: f64 = 1e-6;
/// Size of the start tilt kick in units of h₀/r_o (docs/model.md §5.3 step 3).
const KICK: f64 = 0.01;
/// Budget of integrator step attempts per simulation (runaway guard, see module docs).
const MAX_ATTEMPTS: usize = 5_000_000;
/// Tilt magnitude below which a contact force has no moment (docs/model.md §5.2).
const TILT_EPS: f64 = 1e-12;

/// Contact forces at one state (docs/model.md §5.2, paper Eqs 18–19).
#[derive(Debug, Clone, Copy, PartialEq)]
struct ContactForce {
    /// F_c,u ≥ 0, normal force of the upper steel plate.
    upper: f64,
    /// F_c,l ≥ 0, normal force of the lower steel plate.
    lower: f64,
    /// Generalised forces conjugate to (z, α, β).
    generalised: [f64; 3],
}

/// The plate of one simulation, in plain arrays for an allocation-free right-hand side.
#[derive(Debug, Clone)]
pub(super) struct Plate {
    inv_mass: [f64; 3],
    stiffness: [[f64; 3]; 3],
    /// C + G.
    damping_gyro: [[f64; 3]; 3],
    z_eq: f64,
    h_upper: f64,
    h_lower: f64,
    r_o: f64,
    k_s: f64,
    c_s: f64,
    friction: f64,
    omega: f64,
    m_c: f64,
    f_a: f64,
    omega_a: f64,
    /// Step cap in contact: a tenth of the contact period (module docs).
    contact_step: f64,
    /// Last exactly evaluated (t_b, sin ω₂t_b, cos ω₂t_b), see [`Plate::phase`].
    phase: Cell<(f64, f64, f64)>,
}

impl Plate {
    pub(super) fn new(p: &PlateDynamicsInput, contact_step: f64) -> Self {
        let m = mass_diagonal(p);
        let cg = p.damping + gyroscopic(p);
        Self {
            inv_mass: [1.0 / m[0], 1.0 / m[1], 1.0 / m[2]],
            stiffness: std::array::from_fn(|i| std::array::from_fn(|j| p.stiffness[(i, j)])),
            damping_gyro: std::array::from_fn(|i| std::array::from_fn(|j| cg[(i, j)])),
            z_eq: p.equilibrium_z_m,
            h_upper: p.upper_clearance_m,
            h_lower: p.lower_clearance_m,
            r_o: p.outer_radius_m,
            k_s: p.dynamics.contact_stiffness_n_m,
            c_s: p.dynamics.contact_damping_n_s_m,
            friction: p.dynamics.friction_coefficient,
            omega: p.plate_speed_rad_s,
            m_c: unbalance_couple(p),
            f_a: p.dynamics.axial_force_n,
            omega_a: axial_frequency(p),
            contact_step,
            phase: Cell::new((0.0, 0.0, 1.0)),
        }
    }

    /// Rim approaches and their rates (docs/model.md §5.2, paper Eqs 18–19):
    /// `δ_u = z + r_o·√(α²+β²) − h_u0`, `δ_l = −z + r_o·√(α²+β²) − h_l0`,
    /// `δ̇_{u,l} = ±ż + r_o·(αα̇ + ββ̇)/√(α²+β²)`; below a tilt of 1e-12 rad the rim term of the
    /// rate is taken as 0 (its direction is undefined there). Returns (δ_u, δ_l, δ̇_u, δ̇_l, |tilt|).
    fn approach(&self, y: &[f64; 6]) -> (f64, f64, f64, f64, f64) {
        let [z, a, b, zd, ad, bd] = *y;
        let tilt = (a * a + b * b).sqrt();
        let rim = self.r_o * tilt;
        let rim_rate = if tilt >= TILT_EPS {
            self.r_o * (a * ad + b * bd) / tilt
        } else {
            0.0
        };
        (
            z + rim - self.h_upper,
            -z + rim - self.h_lower,
            zd + rim_rate,
            -zd + rim_rate,
            tilt,
        )
    }

    /// Contact law of docs/model.md §5.2: where δ > 0, `F_c = max(0, k_s·δ + c_s·δ̇)`, pushing the
    /// plate away from that steel plate at the rim point of closest approach. A +z force F_n at
    /// (x, y) has generalised forces (F_n, F_n·y, −F_n·x). The upper point (maximum of w) is
    /// r_o(−β, α)/|tilt| with force −F_c,u, the lower point (minimum of w) r_o(β, −α)/|tilt| with
    /// force +F_c,l; both give the tilt moments −F·r_o·(α, β)/|tilt|. Below a tilt of 1e-12 rad
    /// the forces have no moment.
    fn contact(&self, y: &[f64; 6]) -> ContactForce {
        let (du, dl, du_dot, dl_dot, tilt) = self.approach(y);
        let law = |delta: f64, rate: f64| {
            if delta > 0.0 {
                (self.k_s * delta + self.c_s * rate).max(0.0)
            } else {
                0.0
            }
        };
        let upper = law(du, du_dot);
        let lower = law(dl, dl_dot);
        let total = upper + lower;
        let generalised = if tilt >= TILT_EPS {
            let arm = -total * self.r_o / tilt;
            [lower - upper, arm * y[1], arm * y[2]]
        } else {
            [lower - upper, 0.0, 0.0]
        };
        ContactForce {
            upper,
            lower,
            generalised,
        }
    }

    /// Collision drag torque `T_c = f·(F_c,u + F_c,l)·r_o` (docs/model.md §5.2, paper Eq. 21).
    fn torque(&self, c: &ContactForce) -> f64 {
        self.friction * (c.upper + c.lower) * self.r_o
    }

    /// T_c at the state y (docs/model.md §5.2, paper Eq. 21).
    pub(super) fn torque_at(&self, y: &[f64; 6]) -> f64 {
        self.torque(&self.contact(y))
    }

    /// Excitation `F_exc(t) = (F_a·sin(n_a ω₂ t), M_C·cos ω₂t, M_C·sin ω₂t)` (docs/model.md §5.2).
    fn excitation(&self, t: f64) -> [f64; 3] {
        let (s, c) = self.phase(t);
        let axial = if self.f_a != 0.0 {
            self.f_a * (self.omega_a * t).sin()
        } else {
            0.0
        };
        [axial, self.m_c * c, self.m_c * s]
    }

    /// (sin ω₂t, cos ω₂t), computed cheaply: from the last exactly evaluated time t_b by the
    /// angle-addition formula with sin/cos of the small increment x = ω₂(t − t_b) by Taylor
    /// series to x⁹/x¹⁰ (truncation < x¹¹/11! < 3e-19 for |x| ≤ 0.1), otherwise exactly with
    /// `sin_cos` (which then becomes the new t_b). The integrator evaluates five distinct
    /// times per step, all close to the last exact one, so this saves most `sin_cos` calls.
    /// Deterministic: it depends only on the sequence of calls.
    fn phase(&self, t: f64) -> (f64, f64) {
        let (t_b, s_b, c_b) = self.phase.get();
        let x = self.omega * (t - t_b);
        if x == 0.0 {
            return (s_b, c_b);
        }
        if x.abs() <= 0.1 {
            let x2 = x * x;
            let sx =
                x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))));
            let cx = 1.0
                - x2 / 2.0
                    * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0 * (1.0 - x2 / 90.0))));
            return (s_b * cx + c_b * sx, c_b * cx - s_b * sx);
        }
        let (s, c) = (self.omega * t).sin_cos();
        self.phase.set((t, s, c));
        (s, c)
    }

    /// State derivative of `M q̈ + (C+G) q̇ + K (q − q_eq) = F_exc(t) + F_con(q, q̇)`
    /// (docs/model.md §5.2, §5.3 step 3), y = (z, α, β, ż, α̇, β̇).
    pub(super) fn rhs(&self, t: f64, y: &[f64; 6]) -> [f64; 6] {
        let dq = [y[0] - self.z_eq, y[1], y[2]];
        let v = [y[3], y[4], y[5]];
        let exc = self.excitation(t);
        let con = self.contact(y);
        let mut out = [y[3], y[4], y[5], 0.0, 0.0, 0.0];
        for i in 0..3 {
            let k = &self.stiffness[i];
            let c = &self.damping_gyro[i];
            let f = exc[i] + con.generalised[i]
                - (k[0] * dq[0] + k[1] * dq[1] + k[2] * dq[2])
                - (c[0] * v[0] + c[1] * v[1] + c[2] * v[2]);
            out[3 + i] = f * self.inv_mass[i];
        }
        out
    }

    /// [`Self::rhs`] with its derivatives in y and t (docs/model.md §5.3 step 3b: the
    /// variational equations of the period map): the contact law's by [`Rim::gradient`],
    /// −M⁻¹K and −M⁻¹(C+G), and ∂/∂t of the excitation (with exact sin/cos).
    pub(super) fn linearised(&self, t: f64, y: &[f64; 6]) -> Linearised<6> {
        let rim = Rim {
            r_o: self.r_o,
            h_upper: self.h_upper,
            h_lower: self.h_lower,
            k_s: self.k_s,
            c_s: self.c_s,
        };
        let g = rim.gradient(y);
        // Generalised contact forces (F_c,l − F_c,u, −m_α, −m_β).
        let contact = [g.axial, g.moment[0].map(|v| -v), g.moment[1].map(|v| -v)];
        let mut jacobian = [[0.0; 6]; 6];
        for i in 0..3 {
            jacobian[i][3 + i] = 1.0;
            for k in 0..3 {
                jacobian[3 + i][k] = (contact[i][k] - self.stiffness[i][k]) * self.inv_mass[i];
                jacobian[3 + i][3 + k] =
                    (contact[i][3 + k] - self.damping_gyro[i][k]) * self.inv_mass[i];
            }
        }
        let (s, c) = (self.omega * t).sin_cos();
        let axial = if self.f_a != 0.0 {
            self.f_a * self.omega_a * (self.omega_a * t).cos()
        } else {
            0.0
        };
        let f_t = [
            0.0,
            0.0,
            0.0,
            axial * self.inv_mass[0],
            -self.m_c * self.omega * s * self.inv_mass[1],
            self.m_c * self.omega * c * self.inv_mass[2],
        ];
        Linearised {
            f: self.rhs(t, y),
            jacobian,
            f_t,
        }
    }

    /// Step cap at the current state (module docs): a tenth of the contact period while in
    /// contact; out of contact half the time to close the gap at the current approach rate,
    /// but not less than the contact cap.
    pub(super) fn max_step(&self, y: &[f64; 6]) -> f64 {
        self.max_step_with(y, self.contact_step, self.contact_step)
    }

    /// [`Self::max_step`] with the cap `in_contact` while in contact and the cap out of contact
    /// bounded below by `floor` (step 3: both the contact cap; the period maps of step 3b
    /// choose their own).
    pub(super) fn max_step_with(&self, y: &[f64; 6], in_contact: f64, floor: f64) -> f64 {
        let (du, dl, du_dot, dl_dot, _) = self.approach(y);
        if du > 0.0 || dl > 0.0 {
            return in_contact;
        }
        let mut h = f64::INFINITY;
        for (delta, rate) in [(du, du_dot), (dl, dl_dot)] {
            if rate > 0.0 {
                h = h.min(-0.5 * delta / rate);
            }
        }
        h.max(floor)
    }
}

/// Time integrals over the recorded part of a simulation (trapezoid rule on accepted steps).
#[derive(Debug, Clone, Copy)]
struct Stats {
    t_start: f64,
    t_prev: f64,
    torque_prev: f64,
    force_prev: [f64; 3],
    q_prev: [f64; 3],
    torque_integral: f64,
    force_integral: [f64; 3],
    q_integral: [f64; 3],
    torque_peak: f64,
    contact: bool,
}

impl Stats {
    fn new(plate: &Plate, t: f64, y: &[f64; 6]) -> Self {
        let c = plate.contact(y);
        let torque = plate.torque(&c);
        Self {
            t_start: t,
            t_prev: t,
            torque_prev: torque,
            force_prev: c.generalised,
            q_prev: [y[0], y[1], y[2]],
            torque_integral: 0.0,
            force_integral: [0.0; 3],
            q_integral: [0.0; 3],
            torque_peak: torque,
            contact: c.upper + c.lower > 0.0,
        }
    }

    fn add(&mut self, plate: &Plate, t: f64, y: &[f64; 6]) {
        let c = plate.contact(y);
        let torque = plate.torque(&c);
        let half_dt = 0.5 * (t - self.t_prev);
        self.torque_integral += half_dt * (self.torque_prev + torque);
        for (i, (f, q)) in self
            .force_integral
            .iter_mut()
            .zip(&mut self.q_integral)
            .enumerate()
        {
            *f += half_dt * (self.force_prev[i] + c.generalised[i]);
            *q += half_dt * (self.q_prev[i] + y[i]);
        }
        self.torque_peak = self.torque_peak.max(torque);
        self.contact |= c.upper + c.lower > 0.0;
        self.t_prev = t;
        self.torque_prev = torque;
        self.force_prev = c.generalised;
        self.q_prev = [y[0], y[1], y[2]];
    }

    fn duration(&self) -> f64 {
        self.t_prev - self.t_start
    }

    /// Time-mean of T_c (the value at the single point when no time was recorded).
    fn torque_mean(&self) -> f64 {
        let d = self.duration();
        if d > 0.0 {
            self.torque_integral / d
        } else {
            self.torque_prev
        }
    }
}

/// Result of a rub-impact simulation (docs/model.md §5.3 step 3).
#[derive(Debug, Clone, Copy)]
pub(super) struct Simulation {
    /// Integrals, peak and contact flag over the recorded interval (the last half).
    stats: Stats,
    /// State at the start of the recorded interval (read by the balance tests).
    #[cfg_attr(not(test), allow(dead_code))]
    y_start: [f64; 6],
    /// Final report of the integrator (read by the balance tests).
    #[cfg_attr(not(test), allow(dead_code))]
    end: Dopri5Report<6>,
}

impl Simulation {
    /// True when a contact force acted in the recorded interval (docs/model.md §5.3 step 3).
    pub(super) fn contact(&self) -> bool {
        self.stats.contact
    }

    /// Time-mean of T_c over the recorded interval.
    pub(super) fn torque_mean(&self) -> f64 {
        self.stats.torque_mean()
    }

    /// Peak of T_c over the recorded interval.
    pub(super) fn torque_peak(&self) -> f64 {
        self.stats.torque_peak
    }
}

/// The stationary-frame right-hand side of step 3 at (t, y), for the tests of the steady whirl
/// (which check their turning-frame equations against it).
#[cfg(test)]
pub(super) fn stationary_rhs(p: &PlateDynamicsInput, t: f64, y: &[f64; 6]) -> [f64; 6] {
    Plate::new(p, 1.0).rhs(t, y)
}

/// The contact period 2π·√(m/k_s) (one second when k_s ≤ 0), whose tenth caps the step in
/// contact (docs/model.md §5.3 step 3).
pub(super) fn contact_period(p: &PlateDynamicsInput) -> f64 {
    if p.dynamics.contact_stiffness_n_m > 0.0 {
        std::f64::consts::TAU * (p.mass_kg / p.dynamics.contact_stiffness_n_m).sqrt()
    } else {
        1.0
    }
}

/// One revolution 2π/|ω₂|, or the contact period at standstill (module docs).
pub(super) fn revolution_period(p: &PlateDynamicsInput) -> f64 {
    let omega = p.plate_speed_rad_s.abs();
    if omega > 0.0 {
        std::f64::consts::TAU / omega
    } else {
        contact_period(p)
    }
}

/// The start of step 3 at t = 0: step 1's steady response there ([`steady_start`]) plus the
/// tilt kick δα = 0.01·h₀/r_o (docs/model.md §5.3 step 3).
pub(super) fn start_state(p: &PlateDynamicsInput, linear: &LinearResponse) -> [f64; 6] {
    let mut y0 = steady_start(p, linear);
    y0[1] += KICK * p.clearance_scale_m / p.outer_radius_m;
    y0
}

/// Step 1's steady response at t = 0 as a first-order state: q = q_eq + Σ Re X,
/// q̇ = Σ Re(iΩX) = −Σ Ω·Im X (docs/model.md §5.3 steps 1 and 3).
pub(super) fn steady_start(p: &PlateDynamicsInput, linear: &LinearResponse) -> [f64; 6] {
    let mut y = [p.equilibrium_z_m, 0.0, 0.0, 0.0, 0.0, 0.0];
    for h in linear.harmonics.iter().flatten() {
        for i in 0..3 {
            y[i] += h.x[i].re;
            y[3 + i] -= h.omega * h.x[i].im;
        }
    }
    y
}

/// The scale of the state in step 3: (h₀, h₀/r_o, h₀/r_o) for the positions and 2π/period
/// times those for the velocities; atol is rtol times it (docs/model.md §5.3 step 3).
pub(super) fn state_scale(p: &PlateDynamicsInput) -> [f64; 6] {
    let (h0, r_o) = (p.clearance_scale_m, p.outer_radius_m);
    let omega_ref = std::f64::consts::TAU / revolution_period(p);
    let pos = [h0, h0 / r_o, h0 / r_o];
    std::array::from_fn(|i| pos[i % 3] * if i < 3 { 1.0 } else { omega_ref })
}

/// Dormand–Prince options of step 3 at the relative tolerance `rtol`: atol = rtol × the state
/// scale, and the runaway guard's attempt budget.
pub(super) fn integrator_options(p: &PlateDynamicsInput, rtol: f64) -> Dopri5Options<6> {
    let (h0, r_o) = (p.clearance_scale_m, p.outer_radius_m);
    let omega_ref = std::f64::consts::TAU / revolution_period(p);
    let pos = [h0, h0 / r_o, h0 / r_o];
    let atol = std::array::from_fn(|i| rtol * pos[i % 3] * if i < 3 { 1.0 } else { omega_ref });
    let mut opts = Dopri5Options::new(rtol, atol);
    opts.max_attempts = MAX_ATTEMPTS;
    opts
}

/// Step 3 of docs/model.md §5.3: integrates the nonlinear equations for N_rev revolutions from the
/// linear steady state at t = 0 plus the tilt kick δα = 0.01·h₀/r_o, and averages T_c over the
/// last half (module docs for the runaway guard and ω₂ = 0).
///
/// With [`Detail::ContactOnly`] the run ends at the first contact of the last half: the contact
/// flag is then known, and the steps taken until then are those of the full run.
pub(super) fn simulate(
    p: &PlateDynamicsInput,
    linear: &LinearResponse,
    detail: Detail,
) -> Simulation {
    let period = revolution_period(p);
    let plate = Plate::new(p, 0.1 * contact_period(p));
    let y0 = start_state(p, linear);
    let opts = integrator_options(p, RTOL);

    let t_end = f64::from(p.revolutions) * period;
    let t_half = 0.5 * t_end;
    let rhs = |t: f64, y: &[f64; 6]| plate.rhs(t, y);
    let cap = |_: f64, y: &[f64; 6]| plate.max_step(y);

    let mut first = Stats::new(&plate, 0.0, &y0);
    let r1 = dopri5(rhs, 0.0, y0, t_half, &opts, cap, |t, y| {
        first.add(&plate, t, y)
    });
    let attempts = r1.accepted_steps + r1.rejected_steps;
    let stop_at_contact = detail == Detail::ContactOnly;
    let (stats, y_start, end) = if r1.t >= t_half && attempts < MAX_ATTEMPTS {
        let mut second = Stats::new(&plate, r1.t, &r1.y);
        if stop_at_contact && second.contact {
            return Simulation {
                stats: second,
                y_start: r1.y,
                end: r1,
            };
        }
        let mut opts2 = opts;
        opts2.max_attempts = MAX_ATTEMPTS - attempts;
        opts2.initial_step =
            (r1.next_step.is_finite() && r1.next_step > 0.0).then_some(r1.next_step);
        let r2 = dopri5_until(rhs, r1.t, r1.y, t_end, &opts2, cap, |t, y| {
            second.add(&plate, t, y);
            if stop_at_contact && second.contact {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        });
        (second, r1.y, r2)
    } else {
        (first, y0, r1)
    };
    Simulation {
        stats,
        y_start,
        end,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::linear::linear_response;
    use crate::dynamics::plate_response;
    use crate::dynamics::test_support::{diag, far_from_the_steel, plate};
    use nalgebra::{Complex, Matrix3};
    use std::f64::consts::TAU;

    /// Linear steady response at time t: q_eq + Σ Re(X e^{iΩt}).
    fn linear_state(p: &PlateDynamicsInput, lin: &LinearResponse, t: f64) -> [f64; 3] {
        let mut q = [p.equilibrium_z_m, 0.0, 0.0];
        for h in lin.harmonics.iter().flatten() {
            let e = Complex::from_polar(1.0, h.omega * t);
            for (i, qi) in q.iter_mut().enumerate() {
                *qi += (h.x[i] * e).re;
            }
        }
        q
    }

    #[test]
    fn simulation_without_contact_converges_to_linear_response() {
        let mut p = far_from_the_steel();
        p.plate_speed_rad_s = 451.0;
        p.stiffness = Matrix3::new(2e5, 30.0, -20.0, 5.0, 300.0, 80.0, -3.0, -80.0, 300.0);
        p.damping = diag(80.0, 0.5, 0.5);
        let lin = linear_response(&p);
        let sim = simulate(&p, &lin, Detail::Full);
        assert!(!sim.stats.contact);
        assert_eq!(sim.stats.torque_peak, 0.0);
        let t = sim.end.t;
        let want = linear_state(&p, &lin, t);
        let scale = [
            lin.harmonics
                .iter()
                .flatten()
                .map(|h| h.x[0].norm())
                .sum::<f64>(),
            lin.harmonics
                .iter()
                .flatten()
                .map(|h| h.x[1].norm().max(h.x[2].norm()))
                .sum(),
            lin.harmonics
                .iter()
                .flatten()
                .map(|h| h.x[1].norm().max(h.x[2].norm()))
                .sum(),
        ];
        for i in 0..3 {
            let err = (sim.end.y[i] - want[i]).abs();
            assert!(
                err <= 0.01 * scale[i],
                "q[{i}] = {} vs {} (scale {})",
                sim.end.y[i],
                want[i],
                scale[i]
            );
        }
    }

    #[test]
    fn cheap_phase_matches_sin_cos() {
        // Stage-like call sequences: small increments (Taylor path), repeats and large jumps.
        let plate = Plate::new(&plate(), 1e-5);
        let mut t = 0.0;
        for n in 0..20_000 {
            let h = if n % 97 == 0 { 3e-3 } else { 2.4e-5 };
            for c in [0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0] {
                let tc = t + c * h;
                let (s, co) = plate.phase(tc);
                let (s_ref, c_ref) = (plate.omega * tc).sin_cos();
                assert!(
                    (s - s_ref).abs() < 1e-13 && (co - c_ref).abs() < 1e-13,
                    "t = {tc}"
                );
            }
            t += h;
        }
    }

    #[test]
    fn contact_force_vanishes_without_penetration_and_follows_the_law() {
        let p = plate();
        let plate = Plate::new(&p, 1e-5);
        let h = p.upper_clearance_m;
        let mut checked = (0, 0);
        for iz in -4..=4 {
            for ia in -4..=4 {
                for ib in -4..=4 {
                    for iv in [-1.0, 0.0, 1.0] {
                        let y = [
                            iz as f64 * 0.3 * h,
                            ia as f64 * 0.6 * h / p.outer_radius_m,
                            ib as f64 * 0.45 * h / p.outer_radius_m,
                            iv * 0.5,
                            -iv * 30.0,
                            iv * 20.0,
                        ];
                        let (du, dl, du_dot, dl_dot, _) = plate.approach(&y);
                        let c = plate.contact(&y);
                        for (delta, rate, f) in [(du, du_dot, c.upper), (dl, dl_dot, c.lower)] {
                            if delta <= 0.0 {
                                assert_eq!(f, 0.0);
                                checked.0 += 1;
                            } else {
                                let law = (p.dynamics.contact_stiffness_n_m * delta
                                    + p.dynamics.contact_damping_n_s_m * rate)
                                    .max(0.0);
                                assert_eq!(f, law);
                                checked.1 += 1;
                            }
                        }
                        if c.upper + c.lower == 0.0 {
                            assert_eq!(c.generalised, [0.0; 3]);
                        }
                    }
                }
            }
        }
        assert!(checked.0 > 100 && checked.1 > 100, "{checked:?}");
    }

    #[test]
    fn elastic_contact_force_is_the_gradient_of_its_potential() {
        // With c_s = 0 the generalised contact force is −∂V/∂q with V = ½k_s(δ_u₊² + δ_l₊²):
        // an independent check of the application points and the moment arms.
        let mut p = plate();
        p.dynamics.contact_damping_n_s_m = 0.0;
        let plate = Plate::new(&p, 1e-5);
        let potential = |q: [f64; 3]| {
            let (du, dl, _, _, _) = plate.approach(&[q[0], q[1], q[2], 0.0, 0.0, 0.0]);
            0.5 * p.dynamics.contact_stiffness_n_m * (du.max(0.0).powi(2) + dl.max(0.0).powi(2))
        };
        let r = p.outer_radius_m;
        for q in [
            [1e-5, 2.5e-3, -0.8e-3],
            [-3e-5, -1e-3, 2.4e-3],
            [0.0, 2.2e-3, 1e-3],
            [2.1e-4, 1e-4, 0.0],
        ] {
            let c = plate.contact(&[q[0], q[1], q[2], 0.0, 0.0, 0.0]);
            assert!(c.upper + c.lower > 0.0);
            let steps = [1e-9, 1e-9 / r, 1e-9 / r];
            for i in 0..3 {
                let (mut qp, mut qm) = (q, q);
                qp[i] += steps[i];
                qm[i] -= steps[i];
                let grad = (potential(qp) - potential(qm)) / (2.0 * steps[i]);
                let scale = (c.upper + c.lower) * if i == 0 { 1.0 } else { r };
                assert!(
                    (c.generalised[i] + grad).abs() <= 1e-5 * scale,
                    "q = {q:?}, i = {i}: {} vs {}",
                    c.generalised[i],
                    -grad
                );
            }
        }
    }

    #[test]
    fn static_contact_matches_spring_series_closed_form() {
        // Equilibrium pressed 0.1 mm into the upper plate, no excitation: the plate settles where
        // K_zz·(z_eq − z) = k_s·(z − h_u0), so F_c,u = K_zz·k_s·(z_eq − h_u0)/(K_zz + k_s).
        let mut p = plate();
        p.dynamics.wobble_rad = 0.0;
        p.equilibrium_z_m = p.upper_clearance_m + 1e-4;
        p.damping = diag(50.0, 0.5, 0.5);
        let (k, ks) = (p.stiffness[(0, 0)], p.dynamics.contact_stiffness_n_m);
        let force = k * ks * 1e-4 / (k + ks);
        let r = plate_response(&p);
        assert!(r.contact);
        // The rim contact is a cone in (α, β): its moment flips direction through zero tilt,
        // so the tilt chatters about 0 at the level of the integrator's tilt tolerance
        // atol_α = rtol·h₀/r_o. Mean-force tolerance: the rim approach that this noise can
        // add, k_s·r_o·atol_α (0.01 N here, 5e-4 of the force). The peak also sees the
        // contact damping of the chatter velocity: 1e-3 of the force.
        let noise = ks * p.outer_radius_m * RTOL * p.clearance_scale_m / p.outer_radius_m;
        let to_torque = p.dynamics.friction_coefficient * p.outer_radius_m;
        let want = to_torque * force;
        let got = r.collision_torque_mean_nm;
        assert!(
            (got - want).abs() <= to_torque * noise,
            "mean {got} vs {want}"
        );
        let got = r.collision_torque_peak_nm;
        assert!(
            got >= r.collision_torque_mean_nm && got - want <= 1e-3 * want,
            "peak {got} vs {want}"
        );
    }

    #[test]
    fn rubbing_obeys_the_momentum_balance_over_the_last_half() {
        // ∫F_con dt = M·Δq̇ + (C+G)·Δq + K·(∫q dt − q_eq·T) − ∫F_exc dt over [t₁, t₂]
        // (the equations of motion integrated in time; F_exc integrated in closed form).
        let mut p = plate();
        p.dynamics.axial_force_n = 5.0;
        p.dynamics.axial_order = 2.0;
        p.equilibrium_z_m = 2e-5;
        p.stiffness = Matrix3::new(2e5, 10.0, 0.0, 0.0, 50.0, 20.0, 0.0, -20.0, 50.0);
        let lin = linear_response(&p);
        assert!(
            lin.rim_approach_m > p.upper_clearance_m,
            "the case must rub"
        );
        let sim = simulate(&p, &lin, Detail::Full);
        let s = &sim.stats;
        assert!(s.contact && s.torque_peak > 0.0);
        let (t1, t2) = (s.t_start, s.t_prev);
        assert_eq!(t2, TAU * 40.0 / p.plate_speed_rad_s);
        let (w, wa, m_c) = (
            p.plate_speed_rad_s,
            2.0 * p.plate_speed_rad_s,
            unbalance_couple(&p),
        );
        let exc = [
            p.dynamics.axial_force_n * ((wa * t1).cos() - (wa * t2).cos()) / wa,
            m_c * ((w * t2).sin() - (w * t1).sin()) / w,
            m_c * ((w * t1).cos() - (w * t2).cos()) / w,
        ];
        let (y1, y2) = (sim.y_start, sim.end.y);
        let mass = mass_diagonal(&p);
        let cg = p.damping + gyroscopic(&p);
        let q_eq = [p.equilibrium_z_m, 0.0, 0.0];
        let normal_integral =
            s.torque_integral / (p.dynamics.friction_coefficient * p.outer_radius_m);
        for i in 0..3 {
            let mut rhs = mass[i] * (y2[3 + i] - y1[3 + i]) - exc[i];
            for j in 0..3 {
                rhs += cg[(i, j)] * (y2[j] - y1[j])
                    + p.stiffness[(i, j)] * (s.q_integral[j] - q_eq[j] * (t2 - t1));
            }
            let scale = normal_integral * if i == 0 { 1.0 } else { p.outer_radius_m };
            let err = (s.force_integral[i] - rhs).abs();
            assert!(
                err <= 1e-3 * scale,
                "component {i}: {} vs {rhs} (scale {scale})",
                s.force_integral[i]
            );
        }
    }

    #[test]
    fn collision_torque_scales_with_friction_and_is_deterministic() {
        let p = plate();
        let a = plate_response(&p);
        assert!(a.contact && a.collision_torque_mean_nm > 0.0);
        assert_eq!(a, plate_response(&p), "two calls must be bit-identical");
        let mut q = p.clone();
        q.dynamics.friction_coefficient *= 2.0;
        let b = plate_response(&q);
        assert_eq!(b.contact, a.contact);
        assert!(
            (b.collision_torque_mean_nm - 2.0 * a.collision_torque_mean_nm).abs()
                <= 1e-12 * b.collision_torque_mean_nm
        );
        assert!(
            (b.collision_torque_peak_nm - 2.0 * a.collision_torque_peak_nm).abs()
                <= 1e-12 * b.collision_torque_peak_nm
        );
    }

    #[test]
    fn quiet_stable_plate_is_not_simulated() {
        let mut p = plate();
        p.dynamics.wobble_rad = 1e-4;
        let r = plate_response(&p);
        assert!(r.rim_approach_m < p.upper_clearance_m && !r.unstable);
        assert_eq!(
            (
                r.contact,
                r.collision_torque_mean_nm,
                r.collision_torque_peak_nm
            ),
            (false, 0.0, 0.0)
        );
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let mut p = plate();
        p.stiffness = Matrix3::zeros();
        p.damping = Matrix3::zeros();
        p.revolutions = 4;
        // Aerated, undamped, ε·r_o > h: rubs.
        let r = plate_response(&p);
        assert!(r.contact && r.collision_torque_mean_nm.is_finite() && !r.unstable);
        // Nothing forces it: stable, no contact, nothing simulated.
        p.dynamics.wobble_rad = 0.0;
        let r = plate_response(&p);
        assert_eq!(
            (r.rim_approach_m, r.contact, r.collision_torque_mean_nm),
            (0.0, false, 0.0)
        );
        // Standstill.
        p.plate_speed_rad_s = 0.0;
        assert!(!plate_response(&p).contact);
        // Undamped axial resonance K_zz = m·Ω²: singular or near-singular, treated as contact.
        p.plate_speed_rad_s = 400.0;
        p.dynamics.axial_force_n = 1.0;
        p.stiffness = diag(p.mass_kg * 400.0 * 400.0, 0.0, 0.0);
        let r = plate_response(&p);
        assert!(r.rim_approach_m > p.upper_clearance_m && r.collision_torque_mean_nm.is_finite());
        // Zero revolutions and no contact stiffness.
        p.revolutions = 0;
        p.dynamics.contact_stiffness_n_m = 0.0;
        assert!(plate_response(&p).collision_torque_mean_nm.is_finite());
        // Invalid input: NaN numbers, no panic.
        p.mass_kg = f64::NAN;
        let r = plate_response(&p);
        assert!(r.rim_approach_m.is_nan() && !r.contact);
    }
}
