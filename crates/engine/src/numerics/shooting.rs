//! Periodic solutions of ordinary differential equations by single shooting: Newton's method on
//! the period map with its Jacobian, the monodromy matrix, from the map's own derivatives
//! (docs/model.md §5.3 step 3b).
//!
//! References: Seydel, *Practical Bifurcation and Stability Analysis*, 3rd ed., §7.3 (shooting
//! for periodic orbits, phase condition by a Poincaré section, Floquet multipliers as the
//! eigenvalues of the monodromy matrix); Bock, "Numerical treatment of inverse problems in
//! chemical reaction kinetics" (1981) for internal numerical differentiation: the derivatives
//! are those of the integration on the step sequence of the nominal trajectory, so that they
//! belong to one smooth discrete map and not to two different adaptive step sequences.
//!
//! Unknowns are the start state x₀ and, for an autonomous system, the period T. The residual
//! is `(x(T; x₀) − x₀)/s` in the caller's state scale s. An autonomous orbit can be shifted
//! along itself, so one coordinate k of x₀ is held fixed (the Poincaré section x_k = x₀,k through
//! the start) and its place among the unknowns is taken by T. The monodromy matrix
//! Φ = ∂x(T)/∂x₀ and ∂x(T)/∂(ln T) are the exact derivatives of the map on the frozen step
//! sequence ([`PeriodMap::monodromy`], in one pass with the variational equations of the
//! discrete map). A Newton step that does not reduce the residual is halved. The Jacobian is
//! reused while it reduces the residual tenfold per step (chord Newton: a Jacobian costs a few
//! integrations, a step one); the Floquet multipliers come from a Jacobian computed within 1e-3
//! (scaled) of the solution, or computed there anew.

use nalgebra::{Complex, DMatrix, DVector};

use crate::numerics::eigen::real_eigenvalues;

/// A period map: the flow of an ODE over one period from a start state.
pub trait PeriodMap<const N: usize> {
    /// Integrates adaptively from `x0` over `period`: the end state and the times of the
    /// accepted steps as fractions of the period (increasing, the last one 1), or `None` when
    /// the integration fails.
    fn flow(&self, x0: &[f64; N], period: f64) -> Option<([f64; N], Vec<f64>)>;

    /// Integrates from `x0` with one fixed step to each `fractions[i]·period`: the end state, or
    /// `None` when the integration fails.
    fn replay(&self, x0: &[f64; N], period: f64, fractions: &[f64]) -> Option<[f64; N]>;

    /// [`Self::replay`] with its derivatives: the end state, ∂x(T)/∂x₀ (`[i][j] = ∂x_i/∂x₀_j`)
    /// and ∂x(T)/∂(ln T) at fixed fractions, or `None` when the integration fails.
    #[allow(clippy::type_complexity)]
    fn monodromy(
        &self,
        x0: &[f64; N],
        period: f64,
        fractions: &[f64],
    ) -> Option<([f64; N], [[f64; N]; N], [f64; N])>;
}

/// Settings of [`shoot`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShootingOptions<const N: usize> {
    /// Scale of each state component; residuals and difference steps are measured in x/scale.
    pub scale: [f64; N],
    /// Converged when the Euclidean norm of the scaled residual is at or below this.
    pub tolerance: f64,
    /// Newton iterations before giving up.
    pub max_iterations: usize,
    /// `Some(k)`: autonomous, T unknown, x₀,k held fixed (the phase condition); `None`: the
    /// period is known.
    pub section: Option<usize>,
    /// Give up at once when the start's scaled residual exceeds this (a start that far from an
    /// orbit costs many Jacobians); `f64::INFINITY` always tries.
    pub max_start_residual: f64,
}

/// A periodic solution and its monodromy matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicSolution<const N: usize> {
    /// x₀, a point of the orbit.
    pub start: [f64; N],
    /// T, the period.
    pub period: f64,
    /// Scaled residual |x(T; x₀) − x₀| of the period map the iteration converged on.
    pub residual: f64,
    /// Floquet multipliers: the eigenvalues of Φ(T).
    pub multipliers: [Complex<f64>; N],
    /// The step times (fractions of T) of the period map the iteration converged on.
    pub fractions: Vec<f64>,
    /// Newton iterations taken.
    pub iterations: usize,
}

impl<const N: usize> PeriodicSolution<N> {
    /// Stable: every Floquet multiplier has |μ| < 1 − `margin`, except, when `autonomous`, the
    /// trivial multiplier 1 of the direction along the orbit (the one closest to 1).
    pub fn is_stable(&self, autonomous: bool, margin: f64) -> bool {
        let trivial = autonomous.then(|| {
            (0..N)
                .min_by(|&a, &b| {
                    let da = (self.multipliers[a] - 1.0).norm();
                    let db = (self.multipliers[b] - 1.0).norm();
                    da.total_cmp(&db)
                })
                .unwrap_or(0)
        });
        self.multipliers
            .iter()
            .enumerate()
            .all(|(i, m)| Some(i) == trivial || m.norm() < 1.0 - margin)
    }
}

/// Why [`shoot`] found no periodic solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShootingFailure {
    /// An integration of the period map failed.
    Integration,
    /// The Newton matrix is singular or the step not finite.
    Singular,
    /// The residual did not reach the tolerance.
    NotConverged,
    /// The start is farther from an orbit than [`ShootingOptions::max_start_residual`].
    FarStart,
    /// The eigenvalues of the monodromy matrix did not converge.
    Multipliers,
}

/// Largest Newton step (scaled norm) after which the step sequence is adapted anew; below it
/// the iteration stays on one discrete period map and converges on it to rounding. It lies
/// well above the difference between two adaptive step sequences of one trajectory (of the
/// order of the integration tolerance), which would otherwise be fed back as residual.
const REFRESH_STEP: f64 = 1e-2;
/// Largest scaled distance (state and relative period) between the iterate where the
/// Jacobian was computed and the solution for its multipliers to be reported; farther away
/// the monodromy matrix is computed again at the solution.
const MULTIPLIER_DISTANCE: f64 = 1e-3;
/// A Jacobian is reused for the next Newton step while a step reduces the residual at least by
/// this factor.
const CHORD_CONTRACTION: f64 = 0.1;
/// Halvings of a Newton step that does not reduce the residual.
const MAX_HALVINGS: usize = 3;

/// The monodromy matrix Φ and ∂x(T)/∂(ln T) (scaled), and the iterate (x, T) they belong to.
#[derive(Debug, Clone, Copy)]
struct Jacobian<const N: usize> {
    phi: [[f64; N]; N],
    d_period: [f64; N],
    at_x: [f64; N],
    at_period: f64,
}

/// Newton's method for x(T; x₀) = x₀ from (`x0`, `period`) (module docs).
pub fn shoot<const N: usize, M: PeriodMap<N>>(
    map: &M,
    x0: [f64; N],
    period: f64,
    opts: &ShootingOptions<N>,
) -> Result<PeriodicSolution<N>, ShootingFailure> {
    let scaled_residual = |x: &[f64; N], end: &[f64; N]| -> [f64; N] {
        std::array::from_fn(|i| (end[i] - x[i]) / opts.scale[i])
    };
    let norm = |r: &[f64; N]| r.iter().map(|v| v * v).sum::<f64>().sqrt();
    let (mut x, mut period) = (x0, period);
    let (end, mut fractions) = map.flow(&x, period).ok_or(ShootingFailure::Integration)?;
    let mut r = scaled_residual(&x, &end);
    let mut size = norm(&r);
    if size.is_nan() || size > opts.max_start_residual {
        return Err(ShootingFailure::FarStart);
    }
    // The Jacobian in use and the iterate (x, T) it was computed at.
    let mut monodromy: Option<Jacobian<N>> = None;
    let mut iterations = 0;
    while size > opts.tolerance {
        if iterations == opts.max_iterations {
            return Err(ShootingFailure::NotConverged);
        }
        iterations += 1;
        let Jacobian {
            phi,
            d_period,
            at_x,
            at_period,
        } = match monodromy {
            Some(j) => j,
            None => {
                let (phi, d_period) = jacobian(map, &x, period, &fractions, opts)?;
                Jacobian {
                    phi,
                    d_period,
                    at_x: x,
                    at_period: period,
                }
            }
        };
        monodromy = Some(Jacobian {
            phi,
            d_period,
            at_x,
            at_period,
        });
        // Newton matrix: Φ − I, with the section's column replaced by ∂x(T)/∂(ln T).
        let a = DMatrix::from_fn(N, N, |i, j| {
            if Some(j) == opts.section {
                d_period[i]
            } else {
                phi[i][j] - f64::from(u8::from(i == j))
            }
        });
        let step = a
            .lu()
            .solve(&DVector::from_iterator(N, r.iter().map(|v| -v)))
            .filter(|s| s.iter().all(|v| v.is_finite()))
            .ok_or(ShootingFailure::Singular)?;
        let mut t = 1.0;
        let mut accepted = None;
        for _ in 0..=MAX_HALVINGS {
            let (trial_x, trial_period) = apply(&x, period, &step, t, opts);
            if trial_period > 0.0 {
                if let Some(end) = map.replay(&trial_x, trial_period, &fractions) {
                    let rt = scaled_residual(&trial_x, &end);
                    if norm(&rt) < size {
                        accepted = Some((trial_x, trial_period, rt));
                        break;
                    }
                }
            }
            t *= 0.5;
        }
        let Some((new_x, new_period, new_r)) = accepted else {
            if at_x == x && at_period == period {
                return Err(ShootingFailure::NotConverged);
            }
            // A reused Jacobian found no descent: compute it here and try again.
            monodromy = None;
            continue;
        };
        (x, period, r) = (new_x, new_period, new_r);
        if t * step.norm() > REFRESH_STEP {
            let (end, f) = map.flow(&x, period).ok_or(ShootingFailure::Integration)?;
            fractions = f;
            r = scaled_residual(&x, &end);
        }
        let new_size = norm(&r);
        // The Jacobian is kept while it contracts the residual well (chord Newton) and
        // recomputed at the new iterate otherwise.
        if new_size > CHORD_CONTRACTION * size {
            monodromy = None;
        }
        size = new_size;
    }
    // The multipliers come from a Jacobian computed close to the solution.
    let phi = match monodromy {
        Some(j) if distance(&j.at_x, j.at_period, &x, period, opts) <= MULTIPLIER_DISTANCE => j.phi,
        _ => jacobian(map, &x, period, &fractions, opts)?.0,
    };
    let multipliers = real_eigenvalues(phi).ok_or(ShootingFailure::Multipliers)?;
    Ok(PeriodicSolution {
        start: x,
        period,
        residual: size,
        multipliers,
        fractions,
        iterations,
    })
}

/// Scaled distance between (a, T_a) and (b, T_b): the state in the scale, the period relative.
fn distance<const N: usize>(
    a: &[f64; N],
    period_a: f64,
    b: &[f64; N],
    period_b: f64,
    opts: &ShootingOptions<N>,
) -> f64 {
    let state = (0..N)
        .map(|i| ((a[i] - b[i]) / opts.scale[i]).powi(2))
        .sum::<f64>();
    let time = if opts.section.is_some() {
        (period_a / period_b - 1.0).powi(2)
    } else {
        0.0
    };
    (state + time).sqrt()
}

/// x + t·step in scaled units; the section's entry of the step is the relative change of T.
fn apply<const N: usize>(
    x: &[f64; N],
    period: f64,
    step: &DVector<f64>,
    t: f64,
    opts: &ShootingOptions<N>,
) -> ([f64; N], f64) {
    let mut out = *x;
    let mut new_period = period;
    for i in 0..N {
        if Some(i) == opts.section {
            new_period = period * (1.0 + t * step[i]);
        } else {
            out[i] += t * step[i] * opts.scale[i];
        }
    }
    (out, new_period)
}

/// The monodromy matrix Φ in scaled coordinates (Φ_ij = ∂(x_i(T)/s_i)/∂(x₀,j/s_j)) and
/// ∂(x(T)/s)/∂(ln T), from the derivatives of the map on the frozen step sequence.
#[allow(clippy::type_complexity)]
fn jacobian<const N: usize, M: PeriodMap<N>>(
    map: &M,
    x: &[f64; N],
    period: f64,
    fractions: &[f64],
    opts: &ShootingOptions<N>,
) -> Result<([[f64; N]; N], [f64; N]), ShootingFailure> {
    let (_, phi, d_ln_t) = map
        .monodromy(x, period, fractions)
        .ok_or(ShootingFailure::Integration)?;
    let scale = &opts.scale;
    let phi = std::array::from_fn(|i| std::array::from_fn(|j| phi[i][j] * scale[j] / scale[i]));
    let d_period = if opts.section.is_some() {
        std::array::from_fn(|i| d_ln_t[i] / scale[i])
    } else {
        [0.0; N]
    };
    Ok((phi, d_period))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::ode::{
        dopri5, dopri5_replay, dopri5_replay_tangent, Dopri5Options, Linearised,
    };

    /// ∂f/∂y and ∂f/∂t of a planar ODE.
    type PlanarJacobian = ([[f64; 2]; 2], [f64; 2]);

    /// A planar ODE given by its right-hand side and their derivatives, integrated with DOPRI5.
    struct Planar<F: Fn(f64, &[f64; 2]) -> [f64; 2], J: Fn(f64, &[f64; 2]) -> PlanarJacobian> {
        rhs: F,
        jac: J,
        rtol: f64,
    }

    impl<F, J> PeriodMap<2> for Planar<F, J>
    where
        F: Fn(f64, &[f64; 2]) -> [f64; 2],
        J: Fn(f64, &[f64; 2]) -> PlanarJacobian,
    {
        fn flow(&self, x0: &[f64; 2], period: f64) -> Option<([f64; 2], Vec<f64>)> {
            let opts = Dopri5Options::new(self.rtol, [self.rtol; 2]);
            let mut fractions = Vec::new();
            let r = dopri5(
                &self.rhs,
                0.0,
                *x0,
                period,
                &opts,
                |_, _| f64::INFINITY,
                |t, _| fractions.push(t / period),
            );
            (r.t == period).then_some((r.y, fractions))
        }

        fn replay(&self, x0: &[f64; 2], period: f64, fractions: &[f64]) -> Option<[f64; 2]> {
            dopri5_replay(&self.rhs, 0.0, *x0, fractions.iter().map(|f| f * period))
        }

        fn monodromy(
            &self,
            x0: &[f64; 2],
            period: f64,
            fractions: &[f64],
        ) -> Option<([f64; 2], [[f64; 2]; 2], [f64; 2])> {
            let lin = |t: f64, y: &[f64; 2]| {
                let (jacobian, f_t) = (self.jac)(t, y);
                Linearised {
                    f: (self.rhs)(t, y),
                    jacobian,
                    f_t,
                }
            };
            dopri5_replay_tangent(lin, 0.0, *x0, fractions.iter().map(|f| f * period))
        }
    }

    #[test]
    fn forced_linear_oscillator_matches_its_steady_amplitude() {
        // ẍ + 2ζωẋ + ω²x = cos Ωt: x = Re(e^{iΩt}/(ω² − Ω² + 2iζωΩ)), one multiplier pair
        // e^{(−ζω ± iω_d)T} of modulus e^{−ζωT}.
        let (w, zeta, big) = (3.0, 0.1, 2.0);
        let sys = Planar {
            rhs: move |t: f64, y: &[f64; 2]| {
                [y[1], (big * t).cos() - 2.0 * zeta * w * y[1] - w * w * y[0]]
            },
            jac: move |t: f64, _: &[f64; 2]| {
                (
                    [[0.0, 1.0], [-w * w, -2.0 * zeta * w]],
                    [0.0, -big * (big * t).sin()],
                )
            },
            rtol: 1e-11,
        };
        let period = std::f64::consts::TAU / big;
        let opts = ShootingOptions {
            scale: [1.0, 1.0],
            tolerance: 1e-10,
            max_iterations: 10,
            section: None,
            max_start_residual: f64::INFINITY,
        };
        let sol = shoot(&sys, [0.0, 0.0], period, &opts).expect("converges");
        let amp = Complex::new(1.0, 0.0) / Complex::new(w * w - big * big, 2.0 * zeta * w * big);
        assert!((sol.start[0] - amp.re).abs() <= 1e-9, "{sol:?}");
        assert!((sol.start[1] + big * amp.im).abs() <= 1e-9, "{sol:?}");
        let decay = (-zeta * w * period).exp();
        for m in sol.multipliers {
            assert!((m.norm() - decay).abs() <= 1e-6, "{m} vs {decay}");
        }
        assert!(sol.is_stable(false, 1e-6));
    }

    #[test]
    fn van_der_pol_limit_cycle_has_its_period_and_a_trivial_multiplier() {
        // ẍ − μ(1 − x²)ẋ + x = 0 with μ = 1: period 6.6632868593 (Strogatz, Table 7.5.1 /
        // Andersen & Geer 1982), one multiplier 1 and one inside the unit circle.
        let mu = 1.0;
        let sys = Planar {
            rhs: move |_: f64, y: &[f64; 2]| [y[1], mu * (1.0 - y[0] * y[0]) * y[1] - y[0]],
            jac: move |_: f64, y: &[f64; 2]| {
                (
                    [
                        [0.0, 1.0],
                        [-2.0 * mu * y[0] * y[1] - 1.0, mu * (1.0 - y[0] * y[0])],
                    ],
                    [0.0, 0.0],
                )
            },
            rtol: 1e-11,
        };
        let opts = ShootingOptions {
            scale: [1.0, 1.0],
            tolerance: 1e-10,
            max_iterations: 20,
            section: Some(1),
            max_start_residual: f64::INFINITY,
        };
        // Start near the cycle (x = 2, ẋ = 0 is close to its maximum of x).
        let sol = shoot(&sys, [2.0, 0.0], 6.5, &opts).expect("converges");
        assert!(
            (sol.period - 6.663_286_859_3).abs() <= 1e-7,
            "{}",
            sol.period
        );
        assert_eq!(sol.start[1], 0.0, "the section coordinate is held");
        let mut moduli: Vec<f64> = sol.multipliers.iter().map(|m| m.norm()).collect();
        moduli.sort_by(f64::total_cmp);
        assert!((moduli[1] - 1.0).abs() <= 1e-5, "{moduli:?}");
        assert!(moduli[0] < 0.1, "{moduli:?}");
        assert!(sol.is_stable(true, 1e-6));
        assert!(!sol.is_stable(false, 1e-6));
    }
}
