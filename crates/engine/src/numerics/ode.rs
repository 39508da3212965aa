//! Adaptive explicit Runge–Kutta integrator: Dormand–Prince 5(4) (docs/model.md §5.3 step 3).
//!
//! The classical DOPRI5 pair (Dormand & Prince 1980) with the error control and step-size
//! controller of Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*, §II.4
//! and their code `dopri5.f`:
//!
//! - the solution advances with the 5th-order weights (local extrapolation) and the error
//!   estimate is the difference to the embedded 4th-order solution;
//! - error norm `err = sqrt( (1/N)·Σ (e_i / sc_i)² )` with
//!   `sc_i = atol_i + rtol·max(|y_i(t)|, |y_i(t+h)|)`; a step is accepted when `err ≤ 1`;
//! - new step `h_new = h / fac`, `fac = clamp(err^(0.2 − 0.75β) / err_old^β / safety,
//!   1/fac_max, 1/fac_min)` (Lund's PI stabilisation with β = 0.04 as in `dopri5.f`; β = 0 gives
//!   the plain I-controller `h·safety·err^(−1/5)`), safety 0.9, growth factor limited to
//!   [fac_min, fac_max] = [0.2, 10]; no growth directly after a rejected step;
//! - first-same-as-last: the 7th stage of an accepted step is the 1st stage of the next one, so an
//!   accepted step costs six evaluations of the right-hand side;
//! - initial step from Hairer's `hinit` heuristic unless the caller gives one.
//!
//! The state is a fixed-size array `[f64; N]`: nothing is allocated per step. The caller supplies
//! a maximum step as a function of the current accepted state (evaluated before every step
//! attempt) and an observer that sees every accepted step; dense output is not provided.
//! Integration runs forward only (`t_end ≥ t0`).

use std::ops::ControlFlow;

/// Tolerances and controller constants of [`dopri5`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dopri5Options<const N: usize> {
    /// Relative tolerance rtol (scalar, all components).
    pub rtol: f64,
    /// Absolute tolerance atol_i per component.
    pub atol: [f64; N],
    /// First trial step; `None` uses Hairer's `hinit` estimate (two extra evaluations).
    pub initial_step: Option<f64>,
    /// Budget of step attempts (accepted + rejected); the run stops with
    /// [`Dopri5Status::StepBudgetExhausted`] when it is used up.
    pub max_attempts: usize,
    /// Safety factor of the controller (Hairer: 0.9).
    pub safety: f64,
    /// Smallest factor by which one step may shrink the next (Hairer: 0.2).
    pub fac_min: f64,
    /// Largest factor by which one step may grow the next (Hairer: 10).
    pub fac_max: f64,
    /// Lund's PI stabilisation exponent β (Hairer's `dopri5.f`: 0.04).
    pub beta: f64,
}

impl<const N: usize> Dopri5Options<N> {
    /// Hairer's defaults with the given tolerances and a budget of one million attempts.
    pub fn new(rtol: f64, atol: [f64; N]) -> Self {
        Self {
            rtol,
            atol,
            initial_step: None,
            max_attempts: 1_000_000,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 10.0,
            beta: 0.04,
        }
    }
}

/// Why [`dopri5`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dopri5Status {
    /// Reached `t_end`.
    Completed,
    /// The attempt budget `max_attempts` was used up before `t_end`.
    StepBudgetExhausted,
    /// The step fell below the resolution of `t` (≈ 1e-14·|t|): the problem is too stiff or
    /// singular for the tolerance.
    StepSizeUnderflow,
    /// The right-hand side at the current state, or the step size, is not finite.
    NonFinite,
    /// The observer asked to stop (see [`dopri5_until`]).
    Stopped,
}

/// Outcome of [`dopri5`]: the last accepted state and some statistics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dopri5Report<const N: usize> {
    pub status: Dopri5Status,
    /// Time of the last accepted state (`t_end` when completed).
    pub t: f64,
    /// Last accepted state.
    pub y: [f64; N],
    pub accepted_steps: usize,
    pub rejected_steps: usize,
    /// Number of right-hand-side evaluations.
    pub evaluations: usize,
    /// The step the controller proposes next (useful as `initial_step` of a continuation).
    pub next_step: f64,
}

impl<const N: usize> Dopri5Report<N> {
    /// The report of a run that has not taken a step yet: completed, at (t0, y0).
    pub(super) fn at_start(t0: f64, y0: [f64; N]) -> Self {
        Self {
            status: Dopri5Status::Completed,
            t: t0,
            y: y0,
            accepted_steps: 0,
            rejected_steps: 0,
            evaluations: 0,
            next_step: 0.0,
        }
    }
}

/// Dormand–Prince 5(4) tableau (Hairer–Nørsett–Wanner I, Table II.5.2).
mod tableau {
    pub const C2: f64 = 1.0 / 5.0;
    pub const C3: f64 = 3.0 / 10.0;
    pub const C4: f64 = 4.0 / 5.0;
    pub const C5: f64 = 8.0 / 9.0;
    pub const A21: f64 = 1.0 / 5.0;
    pub const A31: f64 = 3.0 / 40.0;
    pub const A32: f64 = 9.0 / 40.0;
    pub const A41: f64 = 44.0 / 45.0;
    pub const A42: f64 = -56.0 / 15.0;
    pub const A43: f64 = 32.0 / 9.0;
    pub const A51: f64 = 19372.0 / 6561.0;
    pub const A52: f64 = -25360.0 / 2187.0;
    pub const A53: f64 = 64448.0 / 6561.0;
    pub const A54: f64 = -212.0 / 729.0;
    pub const A61: f64 = 9017.0 / 3168.0;
    pub const A62: f64 = -355.0 / 33.0;
    pub const A63: f64 = 46732.0 / 5247.0;
    pub const A64: f64 = 49.0 / 176.0;
    pub const A65: f64 = -5103.0 / 18656.0;
    /// 5th-order weights (also row 7 of A: first same as last).
    pub const B1: f64 = 35.0 / 384.0;
    pub const B3: f64 = 500.0 / 1113.0;
    pub const B4: f64 = 125.0 / 192.0;
    pub const B5: f64 = -2187.0 / 6784.0;
    pub const B6: f64 = 11.0 / 84.0;
    /// Error weights b₅ − b̂₄.
    pub const E1: f64 = 71.0 / 57600.0;
    pub const E3: f64 = -71.0 / 16695.0;
    pub const E4: f64 = 71.0 / 1920.0;
    pub const E5: f64 = -17253.0 / 339200.0;
    pub const E6: f64 = 22.0 / 525.0;
    pub const E7: f64 = -1.0 / 40.0;
}

/// `y + h·Σ a_j k_j` over the S previous stages.
#[inline(always)]
fn stage<const N: usize, const S: usize>(
    y: &[f64; N],
    h: f64,
    a: [f64; S],
    k: [&[f64; N]; S],
) -> [f64; N] {
    let mut out = *y;
    for (i, o) in out.iter_mut().enumerate() {
        let mut s = 0.0;
        for j in 0..S {
            s += a[j] * k[j][i];
        }
        *o += h * s;
    }
    out
}

fn all_finite<const N: usize>(v: &[f64; N]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Hairer's `hinit`: a first step from the size of y, y′ and an estimate of y″ (order 5).
fn initial_step<const N: usize, F>(
    rhs: &mut F,
    t0: f64,
    y0: &[f64; N],
    f0: &[f64; N],
    opts: &Dopri5Options<N>,
    h_max: f64,
    evaluations: &mut usize,
) -> f64
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
{
    let mut dnf = 0.0;
    let mut dny = 0.0;
    for i in 0..N {
        let sk = opts.atol[i] + opts.rtol * y0[i].abs();
        dnf += (f0[i] / sk).powi(2);
        dny += (y0[i] / sk).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        0.01 * (dny / dnf).sqrt()
    };
    h = h.min(h_max);
    let mut y1 = *y0;
    for i in 0..N {
        y1[i] += h * f0[i];
    }
    let f1 = rhs(t0 + h, &y1);
    *evaluations += 1;
    let mut der2 = 0.0;
    for i in 0..N {
        let sk = opts.atol[i] + opts.rtol * y0[i].abs();
        der2 += ((f1[i] - f0[i]) / sk).powi(2);
    }
    let der2 = der2.sqrt() / h;
    let der12 = der2.max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(0.2)
    };
    let h = (100.0 * h).min(h1).min(h_max);
    if h.is_finite() && h > 0.0 {
        h
    } else {
        // Only reached with NaN tolerances or states; the main loop then stops as NonFinite.
        f64::NAN
    }
}

/// Integrates y′ = rhs(t, y) from (t0, y0) to t_end with adaptive Dormand–Prince 5(4).
///
/// - `max_step(t, y)` is evaluated at the current accepted state before every attempt and caps
///   that step (return `f64::INFINITY` for no cap). It lets the caller resolve events it knows
///   about, such as the contact of docs/model.md §5.3.
/// - `observer(t, y)` is called after every accepted step with the new state (not for the
///   initial state, which the caller already knows). Time-weighted means over steps can be
///   accumulated there.
///
/// Never panics; a non-finite right-hand side, step budget exhaustion or step underflow stop
/// the run and are reported in [`Dopri5Report::status`] together with the last accepted state.
pub fn dopri5<const N: usize, F, H, O>(
    rhs: F,
    t0: f64,
    y0: [f64; N],
    t_end: f64,
    opts: &Dopri5Options<N>,
    max_step: H,
    mut observer: O,
) -> Dopri5Report<N>
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
    H: FnMut(f64, &[f64; N]) -> f64,
    O: FnMut(f64, &[f64; N]),
{
    dopri5_until(rhs, t0, y0, t_end, opts, max_step, |t, y| {
        observer(t, y);
        ControlFlow::Continue(())
    })
}

/// [`dopri5`] with an observer that may end the run after any accepted step by returning
/// `ControlFlow::Break(())` (status [`Dopri5Status::Stopped`]): for callers that only need to
/// know whether something happens, and can tell as soon as it does. The steps taken until then
/// are exactly those of [`dopri5`].
pub fn dopri5_until<const N: usize, F, H, O>(
    mut rhs: F,
    t0: f64,
    y0: [f64; N],
    t_end: f64,
    opts: &Dopri5Options<N>,
    mut max_step: H,
    mut observer: O,
) -> Dopri5Report<N>
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
    H: FnMut(f64, &[f64; N]) -> f64,
    O: FnMut(f64, &[f64; N]) -> ControlFlow<()>,
{
    use tableau::*;
    let mut report = Dopri5Report::at_start(t0, y0);
    if t_end.is_nan() || t0.is_nan() || t_end <= t0 {
        return report;
    }
    let mut t = t0;
    let mut y = y0;
    let mut k1 = rhs(t, &y);
    report.evaluations += 1;
    if !all_finite(&y) || !all_finite(&k1) {
        report.status = Dopri5Status::NonFinite;
        return report;
    }
    let span = t_end - t0;
    let control = StepControl {
        t_end,
        span,
        max_attempts: opts.max_attempts,
    };
    let mut h = match opts.initial_step {
        Some(h0) => h0,
        None => {
            let cap = max_step(t, &y).min(span);
            initial_step(&mut rhs, t, &y, &k1, opts, cap, &mut report.evaluations)
        }
    };
    // Lund stabilisation memory err_old^β (Hairer: facold = 1e-4 initially).
    let mut err_old_pow = 1e-4_f64.powf(opts.beta);
    let mut last_rejected = false;
    let expo = 0.2 - 0.75 * opts.beta;
    let mut attempts = 0usize;
    loop {
        if t >= t_end {
            report.status = Dopri5Status::Completed;
            break;
        }
        let Some(last) = control.next(&mut report, &mut h, t, max_step(t, &y), attempts) else {
            break;
        };
        attempts += 1;
        let y2 = stage(&y, h, [A21], [&k1]);
        let k2 = rhs(t + C2 * h, &y2);
        let y3 = stage(&y, h, [A31, A32], [&k1, &k2]);
        let k3 = rhs(t + C3 * h, &y3);
        let y4 = stage(&y, h, [A41, A42, A43], [&k1, &k2, &k3]);
        let k4 = rhs(t + C4 * h, &y4);
        let y5 = stage(&y, h, [A51, A52, A53, A54], [&k1, &k2, &k3, &k4]);
        let k5 = rhs(t + C5 * h, &y5);
        let y6 = stage(&y, h, [A61, A62, A63, A64, A65], [&k1, &k2, &k3, &k4, &k5]);
        let t_new = if last { t_end } else { t + h };
        let k6 = rhs(t_new, &y6);
        let mut y_new = y;
        for i in 0..N {
            y_new[i] += h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i]);
        }
        let k7 = rhs(t_new, &y_new);
        report.evaluations += 6;
        let mut sum = 0.0;
        for i in 0..N {
            let e =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let sc = opts.atol[i] + opts.rtol * y[i].abs().max(y_new[i].abs());
            sum += (e / sc).powi(2);
        }
        let err = (sum / N as f64).sqrt();
        if err.is_finite() && err <= 1.0 && all_finite(&k7) {
            // Accepted (Hairer dopri5.f: fac = fac11/facold^β, clamped, h_new = h/fac).
            // err^expo and err^β from one logarithm (err clamped away from 0 first).
            let ln_err = err.max(1e-300).ln();
            let fac11 = (expo * ln_err).exp();
            let fac =
                (fac11 / err_old_pow / opts.safety).clamp(1.0 / opts.fac_max, 1.0 / opts.fac_min);
            let mut h_new = h / fac;
            if last_rejected {
                h_new = h_new.min(h);
            }
            err_old_pow = (opts.beta * ln_err.max(1e-4_f64.ln())).exp();
            last_rejected = false;
            t = t_new;
            y = y_new;
            k1 = k7;
            report.accepted_steps += 1;
            h = h_new;
            if observer(t, &y).is_break() {
                report.status = Dopri5Status::Stopped;
                break;
            }
        } else {
            // Rejected: shrink by err^(−1/5)·safety, at most by fac_min; a NaN error shrinks
            // by fac_min.
            let shrink = if err.is_finite() {
                (err.powf(expo) / opts.safety).min(1.0 / opts.fac_min)
            } else {
                1.0 / opts.fac_min
            };
            h /= shrink;
            last_rejected = true;
            report.rejected_steps += 1;
        }
    }
    report.t = t;
    report.y = y;
    report.next_step = h;
    report
}

/// One Dormand–Prince 5(4) step of size h from (t, y) with the 5th-order weights, without
/// error control: the building block of [`dopri5_replay`].
fn fixed_step<const N: usize, F>(rhs: &mut F, t: f64, y: &[f64; N], h: f64) -> [f64; N]
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
{
    use tableau::*;
    let k1 = rhs(t, y);
    let k2 = rhs(t + C2 * h, &stage(y, h, [A21], [&k1]));
    let k3 = rhs(t + C3 * h, &stage(y, h, [A31, A32], [&k1, &k2]));
    let k4 = rhs(t + C4 * h, &stage(y, h, [A41, A42, A43], [&k1, &k2, &k3]));
    let k5 = rhs(
        t + C5 * h,
        &stage(y, h, [A51, A52, A53, A54], [&k1, &k2, &k3, &k4]),
    );
    let k6 = rhs(
        t + h,
        &stage(y, h, [A61, A62, A63, A64, A65], [&k1, &k2, &k3, &k4, &k5]),
    );
    stage(y, h, [B1, B3, B4, B5, B6], [&k1, &k3, &k4, &k5, &k6])
}

/// Integrates y′ = rhs(t, y) from (t0, y0) through the given times `t0 < t_1 < … < t_n` with
/// one fixed Dormand–Prince 5th-order step each (no error control), and returns y(t_n), or
/// `None` when a state is not finite.
///
/// Replaying the accepted steps of an adaptive [`dopri5`] run from nearby starts gives a map
/// y0 ↦ y(t_n) that is a smooth function of y0 (the step sequence no longer changes with it),
/// which is what finite differences of a period map need (internal numerical
/// differentiation, Bock 1981). The same steps from the same start give the adaptive run's
/// accepted states to rounding (a step is re-derived as t_{k+1} − t_k).
pub fn dopri5_replay<const N: usize, F>(
    mut rhs: F,
    t0: f64,
    y0: [f64; N],
    times: impl IntoIterator<Item = f64>,
) -> Option<[f64; N]>
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
{
    let (mut t, mut y) = (t0, y0);
    for t_next in times {
        y = fixed_step(&mut rhs, t, &y, t_next - t);
        if !all_finite(&y) {
            return None;
        }
        t = t_next;
    }
    Some(y)
}

/// The right-hand side f(t, y) with its Jacobian ∂f/∂y (`jacobian[i][j] = ∂f_i/∂y_j`) and its
/// time derivative ∂f/∂t, as [`dopri5_replay_tangent`] needs them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linearised<const N: usize> {
    pub f: [f64; N],
    pub jacobian: [[f64; N]; N],
    pub f_t: [f64; N],
}

/// [`dopri5_replay`] with the derivatives of its end state: with `times` given as
/// `t_k = t0 + φ_k·T`, returns y(t_n), ∂y(t_n)/∂y0 (`[i][j] = ∂y_i/∂y0_j`) and ∂y(t_n)/∂(ln T)
/// at fixed fractions φ_k, or `None` when a state or derivative is not finite.
///
/// These are the exact derivatives of the discrete map that [`dopri5_replay`] computes, not an
/// approximation of the flow's: each stage `Y_i = y + h·Σ a_ij k_j`, `k_i = f(t + c_i h, Y_i)`
/// is differentiated alongside (`dk_i = ∂f/∂y·dY_i + ∂f/∂t·(dt + c_i dh)`, with dt = t − t0 and
/// dh = h for the ln T direction, 0 for the start directions), the forward-mode form of the
/// internal numerical differentiation of Bock (1981): the limit of its difference quotients,
/// in one pass instead of N + 1 replays. `rhs` must be differentiable where it is evaluated
/// (a contact law is differentiated on the side of its kink that it evaluates).
#[allow(clippy::type_complexity)]
pub fn dopri5_replay_tangent<const N: usize, F>(
    mut rhs: F,
    t0: f64,
    y0: [f64; N],
    times: impl IntoIterator<Item = f64>,
) -> Option<([f64; N], [[f64; N]; N], [f64; N])>
where
    F: FnMut(f64, &[f64; N]) -> Linearised<N>,
{
    use tableau::*;
    const C: [f64; 6] = [0.0, C2, C3, C4, C5, 1.0];
    const A: [[f64; 5]; 6] = [
        [0.0; 5],
        [A21, 0.0, 0.0, 0.0, 0.0],
        [A31, A32, 0.0, 0.0, 0.0],
        [A41, A42, A43, 0.0, 0.0],
        [A51, A52, A53, A54, 0.0],
        [A61, A62, A63, A64, A65],
    ];
    const B: [f64; 6] = [B1, 0.0, B3, B4, B5, B6];
    let (mut t, mut y) = (t0, y0);
    // Tangent columns: the N start directions, then ln T; column-major, d[j][i] = ∂y_i/∂p_j.
    let mut d: Vec<[f64; N]> = (0..=N)
        .map(|j| std::array::from_fn(|i| f64::from(u8::from(i == j))))
        .collect();
    let mut k = [[0.0; N]; 6];
    let mut dk: Vec<[[f64; N]; 6]> = vec![[[0.0; N]; 6]; N + 1];
    for t_next in times {
        let h = t_next - t;
        for s in 0..6 {
            let mut ys = y;
            for (i, v) in ys.iter_mut().enumerate() {
                let mut acc = 0.0;
                for r in 0..s {
                    acc += A[s][r] * k[r][i];
                }
                *v += h * acc;
            }
            let lin = rhs(t + C[s] * h, &ys);
            k[s] = lin.f;
            for (j, (dj, dkj)) in d.iter().zip(dk.iter_mut()).enumerate() {
                // (dt, dh) of this direction: 0 for a start component, (t − t0, h) for ln T.
                let (dt, dh) = if j == N { (t - t0, h) } else { (0.0, 0.0) };
                let mut dys = *dj;
                for (i, v) in dys.iter_mut().enumerate() {
                    let mut acc = 0.0;
                    let mut acc_d = 0.0;
                    for r in 0..s {
                        acc += A[s][r] * k[r][i];
                        acc_d += A[s][r] * dkj[r][i];
                    }
                    *v += dh * acc + h * acc_d;
                }
                let dts = dt + C[s] * dh;
                for (out, (row, f_t)) in dkj[s].iter_mut().zip(lin.jacobian.iter().zip(&lin.f_t)) {
                    let mut acc = f_t * dts;
                    for (jac, dy) in row.iter().zip(&dys) {
                        acc += jac * dy;
                    }
                    *out = acc;
                }
            }
        }
        for (i, v) in y.iter_mut().enumerate() {
            let mut acc = 0.0;
            for s in 0..6 {
                acc += B[s] * k[s][i];
            }
            *v += h * acc;
        }
        for (j, (dj, dkj)) in d.iter_mut().zip(&dk).enumerate() {
            let dh = if j == N { h } else { 0.0 };
            for (i, v) in dj.iter_mut().enumerate() {
                let mut acc = 0.0;
                let mut acc_d = 0.0;
                for s in 0..6 {
                    acc += B[s] * k[s][i];
                    acc_d += B[s] * dkj[s][i];
                }
                *v += dh * acc + h * acc_d;
            }
        }
        if !all_finite(&y) || !d.iter().all(all_finite) {
            return None;
        }
        t = t_next;
    }
    let phi = std::array::from_fn(|i| std::array::from_fn(|j| d[j][i]));
    Some((y, phi, d[N]))
}

/// What ends an adaptive run, fixed for the run, and the size of each next step. Shared by
/// Dormand–Prince and [`super::rosenbrock`], so that both controllers end a run for the same
/// reasons.
pub(super) struct StepControl {
    pub t_end: f64,
    /// The whole interval, t_end − t0.
    pub span: f64,
    pub max_attempts: usize,
}

impl StepControl {
    /// The next step from `t`, written into `h` (the proposed step on entry): at most `cap`,
    /// landing exactly on `t_end` and avoiding a sliver of a last step; `Some(true)` if it is
    /// the last. `None`, with the reason in `report.status`, where the run ends instead: the
    /// step budget spent, a step that is not a positive number, or one below rounding of `t`.
    pub(super) fn next<const N: usize>(
        &self,
        report: &mut Dopri5Report<N>,
        h: &mut f64,
        t: f64,
        cap: f64,
        attempts: usize,
    ) -> Option<bool> {
        let stop = |report: &mut Dopri5Report<N>, status| {
            report.status = status;
            None
        };
        if attempts >= self.max_attempts {
            return stop(report, Dopri5Status::StepBudgetExhausted);
        }
        *h = h.min(cap);
        if !(h.is_finite() && *h > 0.0) {
            return stop(report, Dopri5Status::NonFinite);
        }
        let remaining = self.t_end - t;
        let last = *h >= remaining || (1.01 * *h >= remaining && remaining <= cap);
        if last {
            *h = remaining;
        }
        if *h <= 1e-14 * t.abs().max(self.span) {
            return stop(report, Dopri5Status::StepSizeUnderflow);
        }
        Some(last)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_cap(_: f64, _: &[f64; 2]) -> f64 {
        f64::INFINITY
    }

    #[test]
    fn exponential_decay_matches_closed_form() {
        let rtol = 1e-8;
        let opts = Dopri5Options::new(rtol, [1e-12]);
        let lambda = -3.0;
        let r = dopri5(
            |_, y: &[f64; 1]| [lambda * y[0]],
            0.0,
            [2.0],
            4.0,
            &opts,
            |_, _| f64::INFINITY,
            |_, _| {},
        );
        assert_eq!(r.status, Dopri5Status::Completed);
        assert_eq!(r.t, 4.0);
        let exact = 2.0 * (lambda * 4.0_f64).exp();
        // Global error of a tolerance-proportional method: a small multiple of rtol·|y| plus
        // atol per step; 100× covers the accumulation over the accepted steps.
        let tol = 100.0 * (rtol * exact + 1e-12);
        assert!((r.y[0] - exact).abs() < tol, "{} vs {exact}", r.y[0]);
        assert_eq!(r.evaluations, 2 + 6 * (r.accepted_steps + r.rejected_steps));
    }

    #[test]
    fn harmonic_oscillator_matches_closed_form_and_conserves_energy() {
        let w = 7.0;
        let rtol = 1e-9;
        let opts = Dopri5Options::new(rtol, [1e-12, 1e-12 * w]);
        let t_end = 10.0;
        let mut worst: f64 = 0.0;
        let r = dopri5(
            |_, y: &[f64; 2]| [y[1], -w * w * y[0]],
            0.0,
            [1.0, 0.0],
            t_end,
            &opts,
            no_cap,
            |t, y| {
                let dx = y[0] - (w * t).cos();
                let dv = y[1] + w * (w * t).sin();
                worst = worst.max(dx.abs()).max((dv / w).abs());
            },
        );
        assert_eq!(r.status, Dopri5Status::Completed);
        // ≈ 11 periods; the phase error grows linearly: allow 1000·rtol of the amplitude.
        assert!(worst < 1000.0 * rtol, "worst error {worst}");
        assert!((r.y[0] - (w * t_end).cos()).abs() < 1000.0 * rtol);
    }

    #[test]
    fn max_step_limit_is_honoured_and_observer_sees_every_step() {
        use std::cell::Cell;
        let opts = Dopri5Options::new(1e-6, [1e-9, 1e-9]);
        let cap_used = Cell::new(f64::INFINITY);
        let mut last_t = 0.0;
        let mut observed = 0usize;
        // Step cap depends on the state: 1e-3 while y₀ > 0, 5e-3 otherwise.
        let r = dopri5(
            |_, y: &[f64; 2]| [y[1], -y[0]],
            0.0,
            [1.0, 0.0],
            6.0,
            &opts,
            |_, y| {
                let cap = if y[0] > 0.0 { 1e-3 } else { 5e-3 };
                cap_used.set(cap);
                cap
            },
            |t, _| {
                let h: f64 = t - last_t;
                assert!(
                    h <= cap_used.get() * (1.0 + 1e-12),
                    "step {h} > cap {}",
                    cap_used.get()
                );
                last_t = t;
                observed += 1;
            },
        );
        assert_eq!(r.status, Dopri5Status::Completed);
        assert_eq!(observed, r.accepted_steps);
        // y₀ = cos t > 0 on [0, π/2) ∪ (3π/2, 6]: ≈ 3.1 time units at 1e-3, ≈ 2.9 at 5e-3.
        assert!(r.accepted_steps > 3000, "{} steps", r.accepted_steps);
    }

    #[test]
    fn strict_cap_bounds_every_step() {
        let opts = Dopri5Options::new(1e-3, [1e-6]);
        let mut prev = 0.0;
        let r = dopri5(
            |_, y: &[f64; 1]| [-y[0]],
            0.0,
            [1.0],
            1.0,
            &opts,
            |_, _| 0.01,
            |t, _| {
                assert!(t - prev <= 0.01 * (1.0 + 1e-12));
                prev = t;
            },
        );
        assert_eq!(r.status, Dopri5Status::Completed);
        assert!(r.accepted_steps >= 100);
    }

    #[test]
    fn non_finite_and_budget_stop_cleanly() {
        let opts = Dopri5Options::new(1e-6, [1e-9]);
        let r = dopri5(
            |_, _: &[f64; 1]| [f64::NAN],
            0.0,
            [1.0],
            1.0,
            &opts,
            |_, _| 1.0,
            |_, _| {},
        );
        assert_eq!(r.status, Dopri5Status::NonFinite);
        assert_eq!(r.t, 0.0);
        let mut tight = opts;
        tight.max_attempts = 10;
        let r = dopri5(
            |_, y: &[f64; 1]| [-y[0]],
            0.0,
            [1.0],
            1.0,
            &tight,
            |_, _| 1e-3,
            |_, _| {},
        );
        assert_eq!(r.status, Dopri5Status::StepBudgetExhausted);
        assert_eq!(r.accepted_steps + r.rejected_steps, 10);
        // Blow-up in finite time: y' = y² from 1 reaches ∞ at t = 1.
        let r = dopri5(
            |_, y: &[f64; 1]| [y[0] * y[0]],
            0.0,
            [1.0],
            2.0,
            &opts,
            |_, _| 1.0,
            |_, _| {},
        );
        assert_ne!(r.status, Dopri5Status::Completed);
        // The numerical solution may lag the true blow-up slightly past t = 1.
        assert!(r.t < 1.001 && r.y[0].is_finite(), "{r:?}");
    }

    #[test]
    fn replay_of_accepted_steps_reproduces_the_adaptive_run() {
        let w = 5.0;
        let opts = Dopri5Options::new(1e-8, [1e-10, 1e-10 * w]);
        let rhs = |_: f64, y: &[f64; 2]| [y[1], -w * w * y[0]];
        let mut times = Vec::new();
        let r = dopri5(rhs, 0.5, [1.0, 0.0], 3.0, &opts, no_cap, |t, _| {
            times.push(t)
        });
        let y = dopri5_replay(rhs, 0.5, [1.0, 0.0], times.iter().copied()).expect("finite");
        // Same steps, same arithmetic: the accepted end state to rounding.
        for i in 0..2 {
            assert!((y[i] - r.y[i]).abs() <= 1e-13 * w, "{y:?} vs {:?}", r.y);
        }
        // Linear problem: the replayed map is linear in y0 (to rounding).
        let a = dopri5_replay(rhs, 0.5, [2.0, -1.0], times.iter().copied()).expect("finite");
        let b = dopri5_replay(rhs, 0.5, [0.0, -1.0], times.iter().copied()).expect("finite");
        for i in 0..2 {
            assert!((a[i] - b[i] - 2.0 * y[i]).abs() <= 1e-12 * w);
        }
    }

    #[test]
    fn tangent_replay_matches_difference_quotients_of_the_replay() {
        // Forced Duffing oscillator x″ + 0.2x′ + x + x³ = 0.8·cos(1.3t): nonlinear and
        // time-dependent, so every term of the tangent (∂f/∂y, ∂f/∂t, the ln T direction) is
        // exercised. Reference: central differences of dopri5_replay itself.
        let f = |t: f64, y: &[f64; 2]| {
            [
                y[1],
                0.8 * (1.3 * t).cos() - 0.2 * y[1] - y[0] - y[0].powi(3),
            ]
        };
        let lin = |t: f64, y: &[f64; 2]| Linearised {
            f: f(t, y),
            jacobian: [[0.0, 1.0], [-1.0 - 3.0 * y[0] * y[0], -0.2]],
            f_t: [0.0, -0.8 * 1.3 * (1.3 * t).sin()],
        };
        let (t0, period) = (0.4, 5.0);
        let opts = Dopri5Options::new(1e-8, [1e-10; 2]);
        let mut fractions = Vec::new();
        dopri5(f, t0, [1.1, -0.3], t0 + period, &opts, no_cap, |t, _| {
            fractions.push((t - t0) / period)
        });
        let times = |p: f64| fractions.iter().map(move |q| t0 + q * p);
        let y0 = [1.1, -0.3];
        let (end, phi, d_ln_t) = dopri5_replay_tangent(lin, t0, y0, times(period)).expect("finite");
        let plain = dopri5_replay(f, t0, y0, times(period)).expect("finite");
        assert_eq!(end, plain, "the same discrete map");
        let eps = 1e-6;
        for j in 0..2 {
            let (mut yp, mut ym) = (y0, y0);
            yp[j] += eps;
            ym[j] -= eps;
            let a = dopri5_replay(f, t0, yp, times(period)).expect("finite");
            let b = dopri5_replay(f, t0, ym, times(period)).expect("finite");
            for i in 0..2 {
                let fd = (a[i] - b[i]) / (2.0 * eps);
                assert!(
                    (phi[i][j] - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                    "Φ[{i}][{j}] = {} vs {fd}",
                    phi[i][j]
                );
            }
        }
        let a = dopri5_replay(f, t0, y0, times(period * (1.0 + eps))).expect("finite");
        let b = dopri5_replay(f, t0, y0, times(period * (1.0 - eps))).expect("finite");
        for i in 0..2 {
            let fd = (a[i] - b[i]) / (2.0 * eps);
            assert!(
                (d_ln_t[i] - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                "∂/∂lnT[{i}] = {} vs {fd}",
                d_ln_t[i]
            );
        }
    }
}
