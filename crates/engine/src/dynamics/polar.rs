//! Polar tilt coordinates for the implicit period maps of step 3b (docs/model.md §5.3 step 3b).
//!
//! A rim pressed into the steel makes the radial direction of the tilt (the one that closes the
//! gap) about k_s·r_o²/|D| times stiffer than the tangential one, and on a whirl that direction
//! turns with the tilt. In Cartesian tilt coordinates the stiff direction therefore rotates
//! within every step, which a linearly implicit method, linearising at the step's start, cannot
//! follow: its error grows with the stiffness times the square of the turn, and the steps stay
//! as short as an explicit method's (measured at the `radial` fold: 1.7e-5 s). In polar
//! coordinates the contact acts on the tilt magnitude alone, along a fixed direction, so its
//! stiff part is linear with constant coefficients (as in the Newton of step 3a, which uses the
//! same split for the same reason).
//!
//! A state y = (z, u, v, ż, u̇, v̇) (tilt u + iv, in either frame of step 3b) has the polar form
//! p = (z, a, θ, ż, ȧ, θ̇) with u + iv = a·e^{iθ}. From ψ̈ = (ä − aθ̇² + i(aθ̈ + 2ȧθ̇))·e^{iθ}:
//!
//! ```text
//! ä = Re(e^{−iθ}·(ü + i v̈)) + a·θ̇²,     θ̈ = (Im(e^{−iθ}·(ü + i v̈)) − 2ȧθ̇)/a
//! ```
//!
//! and the Jacobian of ṗ follows from the Cartesian one by the chain rule. The polar form is
//! singular at a = 0 (no tilt: the rim direction is undefined there, as for the contact law).

use nalgebra::Matrix6;

use crate::numerics::ode::Linearised;

/// The Cartesian state of the polar state p (module docs).
pub(super) fn cartesian(p: &[f64; 6]) -> [f64; 6] {
    let [z, a, theta, zd, ad, thd] = *p;
    let (s, c) = theta.sin_cos();
    [
        z,
        a * c,
        a * s,
        zd,
        ad * c - a * thd * s,
        ad * s + a * thd * c,
    ]
}

/// The polar state of the Cartesian state y, or `None` at zero tilt.
pub(super) fn polar(y: &[f64; 6]) -> Option<[f64; 6]> {
    let [z, u, v, zd, ud, vd] = *y;
    let a2 = u * u + v * v;
    if !(a2 > 0.0 && a2.is_finite()) {
        return None;
    }
    let a = a2.sqrt();
    Some([
        z,
        a,
        v.atan2(u),
        zd,
        (u * ud + v * vd) / a,
        (u * vd - v * ud) / a2,
    ])
}

/// ∂y/∂p, the derivative of [`cartesian`] at p (`[i][j] = ∂y_i/∂p_j`).
pub(super) fn cartesian_derivative(p: &[f64; 6]) -> [[f64; 6]; 6] {
    let [_, a, theta, _, ad, thd] = *p;
    let (s, c) = theta.sin_cos();
    [
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, c, -a * s, 0.0, 0.0, 0.0],
        [0.0, s, a * c, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
        [0.0, -thd * s, -ad * s - a * thd * c, 0.0, c, -a * s],
        [0.0, thd * c, ad * c - a * thd * s, 0.0, s, a * c],
    ]
}

/// ∂p/∂y at the Cartesian state y: the inverse of [`cartesian_derivative`] at its polar form,
/// or `None` at zero tilt.
pub(super) fn polar_derivative(y: &[f64; 6]) -> Option<[[f64; 6]; 6]> {
    let d = cartesian_derivative(&polar(y)?);
    let inv = Matrix6::from_fn(|i, j| d[i][j]).try_inverse()?;
    Some(std::array::from_fn(|i| {
        std::array::from_fn(|j| inv[(i, j)])
    }))
}

/// ṗ from the Cartesian rate ẏ = f at the polar state p (module docs).
fn rate(p: &[f64; 6], f: &[f64; 6]) -> [f64; 6] {
    let [_, a, theta, zd, ad, thd] = *p;
    let (s, c) = theta.sin_cos();
    let re = c * f[4] + s * f[5];
    let im = c * f[5] - s * f[4];
    [
        zd,
        ad,
        thd,
        f[3],
        re + a * thd * thd,
        (im - 2.0 * ad * thd) / a,
    ]
}

/// The polar right-hand side ṗ(t, p) of the Cartesian right-hand side `rhs`.
pub(super) fn rhs(rhs: impl Fn(f64, &[f64; 6]) -> [f64; 6], t: f64, p: &[f64; 6]) -> [f64; 6] {
    rate(p, &rhs(t, &cartesian(p)))
}

/// [`rhs`] with its derivatives in p and t, from the Cartesian ones of `linearised`.
pub(super) fn linearised(
    linearised: impl Fn(f64, &[f64; 6]) -> Linearised<6>,
    t: f64,
    p: &[f64; 6],
) -> Linearised<6> {
    let lin = linearised(t, &cartesian(p));
    let f = &lin.f;
    let [_, a, theta, _, ad, thd] = *p;
    let (s, c) = theta.sin_cos();
    let dy = cartesian_derivative(p);
    // Rows of ∂f/∂p for the three accelerations of y: J_y[3 + k]·∂y/∂p.
    let acc: [[f64; 6]; 3] = std::array::from_fn(|k| {
        std::array::from_fn(|j| (0..6).map(|m| lin.jacobian[3 + k][m] * dy[m][j]).sum())
    });
    let im = c * f[5] - s * f[4];
    let mut jacobian = [[0.0; 6]; 6];
    for i in 0..3 {
        jacobian[i][3 + i] = 1.0;
    }
    jacobian[3] = acc[0];
    for j in 0..6 {
        jacobian[4][j] = c * acc[1][j] + s * acc[2][j];
        jacobian[5][j] = (c * acc[2][j] - s * acc[1][j]) / a;
    }
    // The explicit dependence of the rotation e^{−iθ} and of the polar terms on p.
    jacobian[4][1] += thd * thd;
    jacobian[4][2] += im;
    jacobian[4][5] += 2.0 * a * thd;
    let re = c * f[4] + s * f[5];
    jacobian[5][1] -= (im - 2.0 * ad * thd) / (a * a);
    jacobian[5][2] -= re / a;
    jacobian[5][4] -= 2.0 * thd / a;
    jacobian[5][5] -= 2.0 * ad / a;
    let ft = &lin.f_t;
    let f_t = [
        0.0,
        0.0,
        0.0,
        ft[3],
        c * ft[4] + s * ft[5],
        (c * ft[5] - s * ft[4]) / a,
    ];
    Linearised {
        f: rate(p, f),
        jacobian,
        f_t,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth nonlinear Cartesian field with a radial stiffness, tilt–z coupling and time
    /// dependence, and its derivatives.
    fn field(t: f64, y: &[f64; 6]) -> Linearised<6> {
        let [z, u, v, zd, ud, vd] = *y;
        let r2 = u * u + v * v;
        let k = 1e4;
        let f = [
            zd,
            ud,
            vd,
            -3.0 * z + u * v + (2.0 * t).sin(),
            -k * r2 * u - 0.5 * ud + 2.0 * vd + z,
            -k * r2 * v - 0.5 * vd - 2.0 * ud + 0.3 * t.cos(),
        ];
        let mut j = [[0.0; 6]; 6];
        for i in 0..3 {
            j[i][3 + i] = 1.0;
        }
        j[3] = [-3.0, v, u, 0.0, 0.0, 0.0];
        j[4] = [
            1.0,
            -k * (r2 + 2.0 * u * u),
            -2.0 * k * u * v,
            0.0,
            -0.5,
            2.0,
        ];
        j[5] = [
            0.0,
            -2.0 * k * u * v,
            -k * (r2 + 2.0 * v * v),
            0.0,
            -2.0,
            -0.5,
        ];
        Linearised {
            f,
            jacobian: j,
            f_t: [0.0, 0.0, 0.0, 2.0 * (2.0 * t).cos(), 0.0, -0.3 * t.sin()],
        }
    }

    #[test]
    fn polar_coordinates_round_trip_and_their_derivatives_are_inverse() {
        let y = [0.1, 0.03, -0.04, 0.2, 0.5, 0.7];
        let p = polar(&y).expect("tilted");
        let back = cartesian(&p);
        for i in 0..6 {
            assert!((back[i] - y[i]).abs() <= 1e-15, "{back:?} vs {y:?}");
        }
        let d = cartesian_derivative(&p);
        let inv = polar_derivative(&y).expect("tilted");
        for (i, row) in d.iter().enumerate() {
            for j in 0..6 {
                let prod: f64 = row.iter().zip(&inv).map(|(a, r)| a * r[j]).sum();
                let want = f64::from(u8::from(i == j));
                assert!((prod - want).abs() <= 1e-12, "({i}, {j}): {prod}");
            }
        }
        assert!(polar(&[0.0; 6]).is_none());
    }

    #[test]
    fn polar_rates_are_the_cartesian_ones_and_the_jacobian_their_derivative() {
        // ṗ mapped back: d/dt cartesian(p) = ∂y/∂p·ṗ must equal f(y).
        let p = [0.1, 0.05, 0.7, 0.2, -0.3, 1.5];
        let t = 0.4;
        let lin = linearised(field, t, &p);
        assert_eq!(lin.f, rhs(|t, y| field(t, y).f, t, &p));
        let d = cartesian_derivative(&p);
        let y = cartesian(&p);
        let f = field(t, &y).f;
        for (i, (row, want)) in d.iter().zip(&f).enumerate() {
            let back: f64 = row.iter().zip(&lin.f).map(|(a, b)| a * b).sum();
            assert!((back - want).abs() <= 1e-12 * (1.0 + want.abs()), "{i}");
        }
        // ∂ṗ/∂p and ∂ṗ/∂t against central differences.
        let g = |t: f64, p: &[f64; 6]| rhs(|t, y| field(t, y).f, t, p);
        for k in 0..6 {
            let e = 1e-6;
            let (mut pp, mut pm) = (p, p);
            pp[k] += e;
            pm[k] -= e;
            let (a, b) = (g(t, &pp), g(t, &pm));
            for i in 0..6 {
                let fd = (a[i] - b[i]) / (2.0 * e);
                assert!(
                    (lin.jacobian[i][k] - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                    "∂ṗ{i}/∂p{k}: {} vs {fd}",
                    lin.jacobian[i][k]
                );
            }
        }
        let e = 1e-6;
        let (a, b) = (g(t + e, &p), g(t - e, &p));
        for i in 0..6 {
            let fd = (a[i] - b[i]) / (2.0 * e);
            assert!(
                (lin.f_t[i] - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                "∂ṗ{i}/∂t"
            );
        }
    }
}
