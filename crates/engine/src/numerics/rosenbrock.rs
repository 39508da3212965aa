//! Adaptive linearly implicit Runge–Kutta (Rosenbrock) integrator with an embedded error
//! estimate, for the period maps of docs/model.md §5.3 step 3b.
//!
//! A Rosenbrock method solves, per step, only linear systems with the matrix
//! `G = I/(h·γ) − J`, `J = ∂f/∂y(t_n, y_n)` (one LU decomposition per step), and is L-stable:
//! a stiff mode that a smooth solution does not excite is damped whatever the step, so the step
//! is set by the accuracy of the smooth solution, not by the fastest eigenvalue. That is what an
//! orbit pressed into the steel needs (docs/model.md §5.3 step 3b: its contact and squeeze
//! modes, not the orbit, limited Dormand–Prince's steps).
//!
//! Formulation (Hairer & Wanner, *Solving Ordinary Differential Equations II*, §IV.7, eq. (7.25),
//! the form of their code `rodas.f` and of KPP's Rosenbrock integrators):
//!
//! ```text
//! G·K_i = f(t_n + α_i h, y_n + Σ_{j<i} a_ij K_j) + Σ_{j<i} (c_ij/h)·K_j + h·γ_i·∂f/∂t(t_n, y_n)
//! y_{n+1} = y_n + Σ m_i K_i,        error estimate  Σ e_i K_i
//! ```
//!
//! The method is RODAS3 (Sandu, Verwer, Blom, Spee, Carmichael & Potra, "Benchmarking stiff ODE
//! solvers for atmospheric chemistry problems II: Rosenbrock solvers", *Atmospheric Environment*
//! 31 (1997) 3459–3472, Table 3; the coefficients as published there and in KPP's `Rodas3`):
//! four stages, three evaluations of f, order 3, stiffly accurate (y_{n+1} is the last stage's
//! state), hence L-stable, with an embedded method of order 2: the fewest evaluations per step
//! among the L-stable third-order methods of that paper, at the tolerance of step 3 (10⁻⁶), where
//! a higher order gains little (the `radial` fold cycle takes 48 steps per period map).
//!
//! Error control as in [`super::ode`]: `err = sqrt((1/N)·Σ (e_i/sc_i)²)`,
//! `sc_i = atol_i + rtol·max(|y_i(t)|, |y_i(t+h)|)`, accepted when err ≤ 1; the next step
//! `h·clamp(0.9·err^(−1/3), 0.2, 6)` (the exponent is one over the embedded order plus one), with
//! no growth right after a rejection.
//!
//! [`rosenbrock_replay`] repeats the steps of an accepted sequence without error control, and
//! [`rosenbrock_replay_tangent`] gives the exact derivatives of that discrete map (module docs
//! there), so that Newton's method on a period map sees one smooth map and its own Jacobian.

use super::ode::{Dopri5Report, Dopri5Status, Linearised, StepControl};

/// Number of stages of the method.
const S: usize = 4;

/// The RODAS3 tableau in the form of the module docs (Sandu et al. 1997, Table 3).
mod tableau {
    use super::S;
    /// γ, the diagonal of the implicit part.
    pub const GAMMA: f64 = 0.5;
    /// a_ij, strictly lower triangular.
    pub const A: [[f64; S]; S] = [
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0],
        [2.0, 0.0, 0.0, 0.0],
        [2.0, 0.0, 1.0, 0.0],
    ];
    /// c_ij, strictly lower triangular.
    pub const C: [[f64; S]; S] = [
        [0.0, 0.0, 0.0, 0.0],
        [4.0, 0.0, 0.0, 0.0],
        [1.0, -1.0, 0.0, 0.0],
        [1.0, -1.0, -8.0 / 3.0, 0.0],
    ];
    /// α_i = Σ_j a_ij, the stage times.
    pub const ALPHA: [f64; S] = [0.0, 0.0, 1.0, 1.0];
    /// γ_i = Σ_j γ_ij, the weights of ∂f/∂t.
    pub const GAMMA_I: [f64; S] = [0.5, 1.5, 0.0, 0.0];
    /// m_i, the solution weights.
    pub const M: [f64; S] = [2.0, 0.0, 1.0, 1.0];
    /// e_i, the error weights (solution minus the embedded order-2 solution).
    pub const E: [f64; S] = [0.0, 0.0, 0.0, 1.0];
    /// Stages whose f is that of the stage before (same time and state: a_i = a_{i−1}).
    pub const REUSES_F: [bool; S] = [false, true, false, false];
    /// Evaluations of f per step beyond the one at its start.
    pub const NEW_F: usize = 2;
    /// Order of the error estimate: the embedded order plus one.
    pub const ERROR_ORDER: f64 = 3.0;
}

/// Tolerances and controller constants of [`rosenbrock`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RosenbrockOptions<const N: usize> {
    /// Relative tolerance (all components).
    pub rtol: f64,
    /// Absolute tolerance per component.
    pub atol: [f64; N],
    /// First trial step; `None` starts from 1e-3 of the interval (capped).
    pub initial_step: Option<f64>,
    /// Budget of step attempts (accepted + rejected).
    pub max_attempts: usize,
}

impl<const N: usize> RosenbrockOptions<N> {
    /// The given tolerances and a budget of one million attempts.
    pub fn new(rtol: f64, atol: [f64; N]) -> Self {
        Self {
            rtol,
            atol,
            initial_step: None,
            max_attempts: 1_000_000,
        }
    }
}

/// Safety factor, smallest and largest step change of the controller (KPP's Rosenbrock
/// defaults: 0.9, 0.2, 6).
const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 6.0;

/// An LU decomposition with partial pivoting of a small dense matrix, in place.
#[derive(Debug, Clone, Copy)]
struct Lu<const N: usize> {
    lu: [[f64; N]; N],
    pivot: [usize; N],
}

impl<const N: usize> Lu<N> {
    /// Decomposes `a`, or `None` when a pivot is zero or not finite.
    fn new(mut a: [[f64; N]; N]) -> Option<Self> {
        let mut pivot = [0; N];
        for k in 0..N {
            let p = (k..N)
                .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
                .unwrap_or(k);
            pivot[k] = p;
            a.swap(k, p);
            let d = a[k][k];
            if d == 0.0 || !d.is_finite() {
                return None;
            }
            let (top, bottom) = a.split_at_mut(k + 1);
            let pivot_row = &top[k];
            for row in bottom {
                let l = row[k] / d;
                row[k] = l;
                for (x, p) in row[k + 1..].iter_mut().zip(&pivot_row[k + 1..]) {
                    *x -= l * p;
                }
            }
        }
        Some(Self { lu: a, pivot })
    }

    /// Solves `a·x = b`.
    fn solve(&self, mut b: [f64; N]) -> [f64; N] {
        // The row swaps of the decomposition moved whole rows (L's columns too): apply them
        // all first, then substitute.
        for k in 0..N {
            b.swap(k, self.pivot[k]);
        }
        for k in 0..N {
            for i in k + 1..N {
                b[i] -= self.lu[i][k] * b[k];
            }
        }
        for k in (0..N).rev() {
            let upper: f64 = self.lu[k][k + 1..]
                .iter()
                .zip(&b[k + 1..])
                .map(|(u, x)| u * x)
                .sum();
            b[k] = (b[k] - upper) / self.lu[k][k];
        }
        b
    }
}

fn all_finite<const N: usize>(v: &[f64; N]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn mat_vec<const N: usize>(a: &[[f64; N]; N], x: &[f64; N]) -> [f64; N] {
    std::array::from_fn(|i| a[i].iter().zip(x).map(|(a, x)| a * x).sum())
}

/// `G = I/(h·γ) − J` decomposed.
fn iteration_matrix<const N: usize>(jacobian: &[[f64; N]; N], h: f64) -> Option<Lu<N>> {
    let d = 1.0 / (h * tableau::GAMMA);
    Lu::new(std::array::from_fn(|i| {
        std::array::from_fn(|j| f64::from(u8::from(i == j)) * d - jacobian[i][j])
    }))
}

/// One step of size h from (t, y) with `at` = f, ∂f/∂y and ∂f/∂t at (t, y): the stage
/// increments K_i, or `None` when G is singular or a stage not finite.
fn stages<const N: usize, F>(
    rhs: &mut F,
    at: &Linearised<N>,
    t: f64,
    y: &[f64; N],
    h: f64,
) -> Option<[[f64; N]; S]>
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
{
    use tableau::*;
    let lu = iteration_matrix(&at.jacobian, h)?;
    let mut k = [[0.0; N]; S];
    let mut f = at.f;
    for i in 0..S {
        if i > 0 && !REUSES_F[i] {
            f = rhs(t + ALPHA[i] * h, &stage_state(y, &A[i], &k));
        }
        let mut b = f;
        for (n, v) in b.iter_mut().enumerate() {
            let mut acc = h * GAMMA_I[i] * at.f_t[n];
            for j in 0..i {
                acc += C[i][j] / h * k[j][n];
            }
            *v += acc;
        }
        k[i] = lu.solve(b);
        if !all_finite(&k[i]) {
            return None;
        }
    }
    Some(k)
}

/// `y + Σ_j a_j K_j`.
fn stage_state<const N: usize>(y: &[f64; N], a: &[f64; S], k: &[[f64; N]; S]) -> [f64; N] {
    let mut out = *y;
    for (j, kj) in k.iter().enumerate() {
        if a[j] != 0.0 {
            for (o, v) in out.iter_mut().zip(kj) {
                *o += a[j] * v;
            }
        }
    }
    out
}

/// Integrates y′ = f(t, y) from (t0, y0) to t_end with the adaptive Rosenbrock method of the
/// module docs. `rhs` is f; `linearised` is f with ∂f/∂y and ∂f/∂t, evaluated once per step
/// attempt at its start. `max_step` and `observer` as in [`super::ode::dopri5`]. Never panics: a
/// singular iteration matrix shrinks the step, a non-finite state, budget exhaustion or step
/// underflow stop the run ([`Dopri5Status`]); `evaluations` counts evaluations of f, those of
/// `linearised` included.
// The arguments of `dopri5` and the Jacobian: grouping them would only rename them.
#[allow(clippy::too_many_arguments)]
pub fn rosenbrock<const N: usize, F, L, H, O>(
    mut rhs: F,
    mut linearised: L,
    t0: f64,
    y0: [f64; N],
    t_end: f64,
    opts: &RosenbrockOptions<N>,
    mut max_step: H,
    mut observer: O,
) -> Dopri5Report<N>
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
    L: FnMut(f64, &[f64; N]) -> Linearised<N>,
    H: FnMut(f64, &[f64; N]) -> f64,
    O: FnMut(f64, &[f64; N]),
{
    let mut report = Dopri5Report::at_start(t0, y0);
    if t_end.is_nan() || t0.is_nan() || t_end <= t0 {
        return report;
    }
    let (mut t, mut y) = (t0, y0);
    let span = t_end - t0;
    let control = StepControl {
        t_end,
        span,
        max_attempts: opts.max_attempts,
    };
    let mut h = opts.initial_step.unwrap_or(1e-3 * span);
    let mut last_rejected = false;
    let mut attempts = 0usize;
    let mut at = linearised(t, &y);
    report.evaluations += 1;
    loop {
        if t >= t_end {
            break;
        }
        if !all_finite(&y) || !all_finite(&at.f) {
            report.status = Dopri5Status::NonFinite;
            break;
        }
        let Some(last) = control.next(&mut report, &mut h, t, max_step(t, &y), attempts) else {
            break;
        };
        attempts += 1;
        let Some(k) = stages(&mut rhs, &at, t, &y, h) else {
            h *= FAC_MIN;
            last_rejected = true;
            report.rejected_steps += 1;
            continue;
        };
        report.evaluations += tableau::NEW_F;
        let y_new = stage_state(&y, &tableau::M, &k);
        let err_vec = stage_state(&[0.0; N], &tableau::E, &k);
        let mut sum = 0.0;
        for i in 0..N {
            let sc = opts.atol[i] + opts.rtol * y[i].abs().max(y_new[i].abs());
            sum += (err_vec[i] / sc).powi(2);
        }
        let err = (sum / N as f64).sqrt();
        let fac = if err.is_finite() {
            (SAFETY * err.max(1e-300).powf(-1.0 / tableau::ERROR_ORDER)).clamp(FAC_MIN, FAC_MAX)
        } else {
            FAC_MIN
        };
        if err.is_finite() && err <= 1.0 && all_finite(&y_new) {
            t = if last { t_end } else { t + h };
            y = y_new;
            report.accepted_steps += 1;
            h *= if last_rejected { fac.min(1.0) } else { fac };
            last_rejected = false;
            observer(t, &y);
            if t < t_end {
                at = linearised(t, &y);
                report.evaluations += 1;
            }
        } else {
            h *= fac.min(1.0);
            last_rejected = true;
            report.rejected_steps += 1;
        }
    }
    report.t = t;
    report.y = y;
    report.next_step = h;
    report
}

/// Integrates from (t0, y0) through the times `t0 < t_1 < … < t_n` with one Rosenbrock step
/// each (no error control) and returns y(t_n), or `None` when a step fails. The same steps
/// from the same start give the adaptive run's accepted states to rounding (a step is
/// re-derived as t_{k+1} − t_k).
pub fn rosenbrock_replay<const N: usize, F, L>(
    mut rhs: F,
    mut linearised: L,
    t0: f64,
    y0: [f64; N],
    times: impl IntoIterator<Item = f64>,
) -> Option<[f64; N]>
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
    L: FnMut(f64, &[f64; N]) -> Linearised<N>,
{
    let (mut t, mut y) = (t0, y0);
    for t_next in times {
        let at = linearised(t, &y);
        let k = stages(&mut rhs, &at, t, &y, t_next - t)?;
        y = stage_state(&y, &tableau::M, &k);
        if !all_finite(&y) {
            return None;
        }
        t = t_next;
    }
    Some(y)
}

/// Perturbation of the central differences of ∂f/∂y and ∂f/∂t along a tangent direction, in
/// units of the error-control scale sc_i = atol_i + rtol·|y_i| (and of 1e-5 of the step for
/// time): large enough against rounding, small enough for a truncation error far below the
/// tolerance.
const SECOND_ORDER_STEP: f64 = 100.0;

/// [`rosenbrock_replay`] with the derivatives of its end state: with `times` given as
/// `t_k = t0 + φ_k·T`, returns y(t_n), ∂y(t_n)/∂y0 (`[i][j] = ∂y_i/∂y0_j`) and ∂y(t_n)/∂(ln T) at
/// fixed fractions φ_k, or `None` when a step fails.
///
/// These are the derivatives of the discrete map, not an approximation of the flow's: each
/// stage `G·K_i = f(t + α_i h, Y_i) + Σ c_ij K_j/h + h γ_i f_t` is differentiated alongside,
///
/// ```text
/// G·dK_i = (dh/(h²γ) + dJ)·K_i + J(Y_i)·dY_i + f_t(Y_i)·(dt + α_i dh)
///          + Σ (c_ij/h)·dK_j − Σ (c_ij dh/h²)·K_j + γ_i (dh·f_t + h·df_t)
/// ```
///
/// with dY_i = dy + Σ a_ij dK_j, dt = t − t0 and dh = h in the ln T direction and 0 in those of y0.
/// dJ and df_t, the changes of ∂f/∂y and ∂f/∂t at the step's start along (dy, dt), are the only
/// second derivatives of f the map has; they come from central differences of `linearised` (a step
/// of 100 error-control scales, or 1e-3 of the step in time), so the result is the map's derivative
/// to the accuracy of those differences (≈ 1e-8 relative on a smooth f). `linearised` must be
/// differentiable where it is evaluated (a contact law on the side of its kink that it evaluates).
#[allow(clippy::type_complexity)]
pub fn rosenbrock_replay_tangent<const N: usize, L>(
    mut linearised: L,
    t0: f64,
    y0: [f64; N],
    times: impl IntoIterator<Item = f64>,
    opts: &RosenbrockOptions<N>,
) -> Option<([f64; N], [[f64; N]; N], [f64; N])>
where
    L: FnMut(f64, &[f64; N]) -> Linearised<N>,
{
    use tableau::*;
    let (mut t, mut y) = (t0, y0);
    // Tangent columns: the N start directions, then ln T; d[j][i] = ∂y_i/∂p_j.
    let mut d: Vec<[f64; N]> = (0..=N)
        .map(|j| std::array::from_fn(|i| f64::from(u8::from(i == j))))
        .collect();
    for t_next in times {
        let h = t_next - t;
        let at = linearised(t, &y);
        let lu = iteration_matrix(&at.jacobian, h)?;
        // The nominal stages, exactly as `stages` computes them, with f's derivatives there.
        let mut k = [[0.0; N]; S];
        let mut lin: Vec<Linearised<N>> = Vec::with_capacity(S);
        for i in 0..S {
            let li = if i == 0 {
                at
            } else if REUSES_F[i] {
                lin[i - 1]
            } else {
                linearised(t + ALPHA[i] * h, &stage_state(&y, &A[i], &k))
            };
            let mut b = li.f;
            for (n, v) in b.iter_mut().enumerate() {
                let mut acc = h * GAMMA_I[i] * at.f_t[n];
                for j in 0..i {
                    acc += C[i][j] / h * k[j][n];
                }
                *v += acc;
            }
            k[i] = lu.solve(b);
            lin.push(li);
        }
        let scale: [f64; N] = std::array::from_fn(|i| opts.atol[i] + opts.rtol * y[i].abs());
        for (j, dj) in d.iter_mut().enumerate() {
            let (dt, dh) = if j == N { (t - t0, h) } else { (0.0, 0.0) };
            // dJ and df_t by a central difference along (dy, dt).
            let size = dj
                .iter()
                .zip(&scale)
                .map(|(v, s)| v.abs() / s)
                .fold(dt.abs() / (1e-5 * h), f64::max);
            let (d_jac, d_ft) = if size > 0.0 && size.is_finite() {
                let eps = SECOND_ORDER_STEP / size;
                let shifted =
                    |sign: f64| -> [f64; N] { std::array::from_fn(|i| y[i] + sign * eps * dj[i]) };
                let plus = linearised(t + eps * dt, &shifted(1.0));
                let minus = linearised(t - eps * dt, &shifted(-1.0));
                let d_jac: [[f64; N]; N] = std::array::from_fn(|a| {
                    std::array::from_fn(|b| {
                        (plus.jacobian[a][b] - minus.jacobian[a][b]) / (2.0 * eps)
                    })
                });
                let d_ft: [f64; N] =
                    std::array::from_fn(|a| (plus.f_t[a] - minus.f_t[a]) / (2.0 * eps));
                (d_jac, d_ft)
            } else {
                ([[0.0; N]; N], [0.0; N])
            };
            let mut dk = [[0.0; N]; S];
            for i in 0..S {
                let dy_stage = stage_state(dj, &A[i], &dk);
                let jy = mat_vec(&lin[i].jacobian, &dy_stage);
                let jk = mat_vec(&d_jac, &k[i]);
                let mut b = [0.0; N];
                for (n, v) in b.iter_mut().enumerate() {
                    let mut acc = dh / (h * h * GAMMA) * k[i][n]
                        + jk[n]
                        + jy[n]
                        + lin[i].f_t[n] * (dt + ALPHA[i] * dh)
                        + GAMMA_I[i] * (dh * at.f_t[n] + h * d_ft[n]);
                    for m in 0..i {
                        acc += C[i][m] / h * dk[m][n] - C[i][m] * dh / (h * h) * k[m][n];
                    }
                    *v = acc;
                }
                dk[i] = lu.solve(b);
            }
            *dj = stage_state(dj, &M, &dk);
        }
        y = stage_state(&y, &M, &k);
        if !all_finite(&y) || !d.iter().all(all_finite) {
            return None;
        }
        t = t_next;
    }
    let phi = std::array::from_fn(|i| std::array::from_fn(|j| d[j][i]));
    Some((y, phi, d[N]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Prothero–Robinson: y′ = λ(y − g(t)) + g′(t), g = sin, y(0) = g(0); the solution is g.
    fn prothero_robinson(lambda: f64) -> impl Fn(f64, &[f64; 1]) -> Linearised<1> {
        move |t, y| Linearised {
            f: [lambda * (y[0] - t.sin()) + t.cos()],
            jacobian: [[lambda]],
            f_t: [-lambda * t.cos() - t.sin()],
        }
    }

    /// Error at t = 1 with n equal steps.
    fn fixed_step_error(lambda: f64, n: usize) -> f64 {
        let lin = prothero_robinson(lambda);
        let times = (1..=n).map(|k| k as f64 / n as f64);
        let y = rosenbrock_replay(|t, y| lin(t, y).f, &lin, 0.0, [0.0], times).expect("finite");
        (y[0] - 1f64.sin()).abs()
    }

    #[test]
    fn prothero_robinson_converges_with_order_three_and_its_stiff_error_vanishes() {
        // Non-stiff (λ = −1): the observed order log2(e(h)/e(h/2)) on halving steps from
        // h = 1/10 to 1/80 is the method's 3.
        let errors: Vec<f64> = [10, 20, 40, 80]
            .iter()
            .map(|&n| fixed_step_error(-1.0, n))
            .collect();
        for w in errors.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!((2.8..=3.3).contains(&order), "order {order} ({errors:?})");
        }
        // Stiff (|hλ| ≥ 1e4): a stiffly accurate L-stable method has R(∞) = 0, so the global
        // error is its local error, whose leading term for this problem is C·h²/(hλ) = C·h/λ
        // (stage order 1; Hairer & Wanner II, §IV.15): it vanishes in the stiff limit. Check
        // that e·|λ|/h is one constant over h and over λ = −1e6, −1e8 (within 10 %).
        let mut scaled = Vec::new();
        for lambda in [-1e6, -1e8] {
            for n in [10, 20, 40, 80] {
                let h = 1.0 / n as f64;
                scaled.push(fixed_step_error(lambda, n) * lambda.abs() / h);
            }
        }
        let (lo, hi) = scaled.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
        assert!(hi <= 1.1 * lo && lo > 0.0, "e·|λ|/h: {scaled:?}");
    }

    #[test]
    fn one_very_stiff_step_damps_to_zero() {
        // L-stability: the stability function R(z) → 0 as z → −∞. y′ = λy with hλ = −1e8.
        let lambda = -1e8;
        let lin = |_: f64, y: &[f64; 1]| Linearised {
            f: [lambda * y[0]],
            jacobian: [[lambda]],
            f_t: [0.0],
        };
        let y = rosenbrock_replay(|t, y| lin(t, y).f, lin, 0.0, [1.0], [1.0]).expect("finite");
        assert!(y[0].abs() <= 1e-7, "R(−1e8) = {}", y[0]);
        // A mildly stiff step (hλ = −10) damps too.
        let y = rosenbrock_replay(|t, y| lin(t, y).f, lin, 0.0, [1.0], [1e-7]).expect("finite");
        assert!(y[0].abs() < 0.5, "R(−10) = {}", y[0]);
    }

    #[test]
    fn adaptive_run_meets_the_tolerance_on_a_stiff_problem_in_few_steps() {
        // Prothero–Robinson with λ = −1e6 over [0, 10]: an explicit method would need
        // |hλ| ≲ 3, i.e. ~3e6 steps; the L-stable method follows sin t at the tolerance.
        let lin = prothero_robinson(-1e6);
        let rtol = 1e-6;
        let opts = RosenbrockOptions::new(rtol, [rtol]);
        let mut worst: f64 = 0.0;
        let r = rosenbrock(
            |t, y| lin(t, y).f,
            &lin,
            0.0,
            [0.0],
            10.0,
            &opts,
            |_, _| f64::INFINITY,
            |t, y| worst = worst.max((y[0] - t.sin()).abs()),
        );
        assert_eq!(r.status, Dopri5Status::Completed);
        assert_eq!(r.t, 10.0);
        assert!(worst <= 100.0 * rtol, "worst error {worst}");
        assert!(r.accepted_steps < 2000, "{} steps", r.accepted_steps);
    }

    #[test]
    fn adaptive_run_matches_a_harmonic_oscillator_and_its_replay() {
        let w = 7.0;
        let lin = move |_: f64, y: &[f64; 2]| Linearised {
            f: [y[1], -w * w * y[0]],
            jacobian: [[0.0, 1.0], [-w * w, 0.0]],
            f_t: [0.0, 0.0],
        };
        let rtol = 1e-8;
        let opts = RosenbrockOptions::new(rtol, [1e-10, 1e-10 * w]);
        let mut times = Vec::new();
        let r = rosenbrock(
            |t, y| lin(t, y).f,
            lin,
            0.0,
            [1.0, 0.0],
            3.0,
            &opts,
            |_, _| f64::INFINITY,
            |t, _| times.push(t),
        );
        assert_eq!(r.status, Dopri5Status::Completed);
        // ≈ 3 periods: allow 1000·rtol of the amplitude for the accumulated phase error.
        assert!((r.y[0] - 21f64.cos()).abs() <= 1e3 * rtol, "{:?}", r.y);
        let y = rosenbrock_replay(|t, y| lin(t, y).f, lin, 0.0, [1.0, 0.0], times).expect("finite");
        // The same steps (re-derived as differences of the times, to rounding).
        for i in 0..2 {
            assert!((y[i] - r.y[i]).abs() <= 1e-12 * w, "{y:?} vs {:?}", r.y);
        }
    }

    #[test]
    fn tangent_replay_matches_difference_quotients_of_the_replay() {
        // Forced Duffing oscillator x″ + 0.2x′ + x + x³ = 0.8·cos(1.3t): nonlinear (so the
        // second-derivative terms matter) and time-dependent (so ∂f/∂t and the ln T direction
        // are exercised). Reference: central differences of the replay itself.
        let lin = |t: f64, y: &[f64; 2]| Linearised {
            f: [
                y[1],
                0.8 * (1.3 * t).cos() - 0.2 * y[1] - y[0] - y[0].powi(3),
            ],
            jacobian: [[0.0, 1.0], [-1.0 - 3.0 * y[0] * y[0], -0.2]],
            f_t: [0.0, -0.8 * 1.3 * (1.3 * t).sin()],
        };
        let f = |t: f64, y: &[f64; 2]| lin(t, y).f;
        let (t0, period) = (0.4, 5.0);
        let opts = RosenbrockOptions::new(1e-6, [1e-8; 2]);
        let mut fractions = Vec::new();
        let y0 = [1.1, -0.3];
        rosenbrock(
            f,
            lin,
            t0,
            y0,
            t0 + period,
            &opts,
            |_, _| f64::INFINITY,
            |t, _| fractions.push((t - t0) / period),
        );
        assert!(fractions.len() > 20);
        let times = |p: f64| fractions.iter().map(move |q| t0 + q * p);
        let (end, phi, d_ln_t) =
            rosenbrock_replay_tangent(lin, t0, y0, times(period), &opts).expect("finite");
        let plain = rosenbrock_replay(f, lin, t0, y0, times(period)).expect("finite");
        assert_eq!(end, plain, "the same discrete map");
        let eps = 1e-5;
        let mut worst: f64 = 0.0;
        for j in 0..3 {
            let run = |s: f64| {
                if j < 2 {
                    let mut y = y0;
                    y[j] += s * eps;
                    rosenbrock_replay(f, lin, t0, y, times(period))
                } else {
                    rosenbrock_replay(f, lin, t0, y0, times(period * (1.0 + s * eps)))
                }
                .expect("finite")
            };
            let (a, b) = (run(1.0), run(-1.0));
            for i in 0..2 {
                let fd = (a[i] - b[i]) / (2.0 * eps);
                let exact = if j < 2 { phi[i][j] } else { d_ln_t[i] };
                worst = worst.max((exact - fd).abs() / (1.0 + fd.abs()));
            }
        }
        // Central differences with step 1e-5 are accurate to ≈ 1e-9 here.
        assert!(worst <= 1e-7, "worst relative difference {worst:e}");
    }

    #[test]
    fn lu_solves_a_pivoting_system() {
        let a = [[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, -1.0]];
        let lu = Lu::new(a).expect("regular");
        let x = lu.solve([5.0, 3.0, 2.0]);
        let back = mat_vec(&a, &x);
        for (b, want) in back.iter().zip([5.0, 3.0, 2.0]) {
            assert!((b - want).abs() <= 1e-14, "{x:?}");
        }
        assert!(Lu::new([[1.0, 2.0], [2.0, 4.0]]).is_none());
    }
}
