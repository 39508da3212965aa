//! Steps 1–2 of docs/model.md §5.3: the linear steady response to the synchronous forcings and the
//! stability of the linearised plate.

use nalgebra::{Complex, Matrix3, Vector3};

use super::{
    axial_frequency, gyroscopic, mass_diagonal, unbalance_couple, PlateDynamicsInput, UNSTABLE_REL,
};
use crate::numerics::eigen::real_eigenvalues;

/// One harmonic forcing and its steady complex amplitude, q = Re(X·e^{iΩt}).
#[derive(Debug, Clone, Copy)]
pub(super) struct Harmonic {
    pub(super) omega: f64,
    pub(super) x: Vector3<Complex<f64>>,
}

/// Step 1 of docs/model.md §5.3: Z_lin and the steady harmonics (None: skipped or singular).
#[derive(Debug, Clone, Copy)]
pub(super) struct LinearResponse {
    pub(super) rim_approach_m: f64,
    pub(super) harmonics: [Option<Harmonic>; 2],
}

/// Solves `(K − Ω²M + iΩ(C+G))·X = F̂` (docs/model.md §5.3 step 1) by LU with partial pivoting;
/// `None` when the matrix is singular or the solution is not finite.
fn harmonic_amplitude(
    p: &PlateDynamicsInput,
    omega: f64,
    f_hat: Vector3<Complex<f64>>,
) -> Option<Vector3<Complex<f64>>> {
    let m = mass_diagonal(p);
    let cg = p.damping + gyroscopic(p);
    let a = Matrix3::from_fn(|i, j| {
        let mass = if i == j { m[i] } else { 0.0 };
        Complex::new(
            p.stiffness[(i, j)] - omega * omega * mass,
            omega * cg[(i, j)],
        )
    });
    let x = a.lu().solve(&f_hat)?;
    x.iter()
        .all(|c| c.re.is_finite() && c.im.is_finite())
        .then_some(x)
}

/// Semi-major axis of the ellipse traced by (Re X_α e^{iΩt}, Re X_β e^{iΩt}) (docs/model.md §5.3
/// step 1). The point is A·(cos Ωt, sin Ωt) with A = [[Re X_α, −Im X_α], [Re X_β, −Im X_β]];
/// the semi-major axis is A's largest singular value,
/// σ_max² = (S + √(S² − 4·det²))/2 with S = ‖A‖²_F.
pub(super) fn tilt_semi_major_axis(x_alpha: Complex<f64>, x_beta: Complex<f64>) -> f64 {
    let (a11, a12, a21, a22) = (x_alpha.re, -x_alpha.im, x_beta.re, -x_beta.im);
    let s = a11 * a11 + a12 * a12 + a21 * a21 + a22 * a22;
    let det = a11 * a22 - a12 * a21;
    let disc = (s * s - 4.0 * det * det).max(0.0);
    (0.5 * (s + disc.sqrt())).sqrt()
}

/// Step 1 of docs/model.md §5.3: the rotating couple at Ω = ω₂ with F̂ = (0, M_C, −i·M_C) and the
/// axial force at Ω = n_a·ω₂ with F̂ = (−i·F_a, 0, 0); rim approach per forcing
/// `|X_z| + r_o·a`, summed into Z_lin. Skipped forcings add nothing; a singular one makes
/// Z_lin = +∞ (module docs).
pub(super) fn linear_response(p: &PlateDynamicsInput) -> LinearResponse {
    let zero = Complex::new(0.0, 0.0);
    let m_c = unbalance_couple(p);
    let omega_a = axial_frequency(p);
    let forcings = [
        (
            m_c != 0.0,
            p.plate_speed_rad_s,
            Vector3::new(zero, Complex::new(m_c, 0.0), Complex::new(0.0, -m_c)),
        ),
        (
            p.dynamics.axial_force_n != 0.0 && omega_a != 0.0,
            omega_a,
            Vector3::new(Complex::new(0.0, -p.dynamics.axial_force_n), zero, zero),
        ),
    ];
    let mut out = LinearResponse {
        rim_approach_m: 0.0,
        harmonics: [None, None],
    };
    for (slot, (active, omega, f_hat)) in out.harmonics.iter_mut().zip(forcings) {
        if !active {
            continue;
        }
        match harmonic_amplitude(p, omega, f_hat) {
            Some(x) => {
                out.rim_approach_m +=
                    x[0].norm() + p.outer_radius_m * tilt_semi_major_axis(x[1], x[2]);
                *slot = Some(Harmonic { omega, x });
            }
            None => out.rim_approach_m = f64::INFINITY,
        }
    }
    out
}

/// The first-order matrix `[[0, I], [−M⁻¹K, −M⁻¹D]]` of `M q̈ + D q̇ + K q = f(t)` with the
/// diagonal mass `m`, K and D given entry by entry (docs/model.md §5.3 step 2; step 3a's
/// Jacobian at the fixed point has the same form).
pub(super) fn first_order(
    m: [f64; 3],
    k: impl Fn(usize, usize) -> f64,
    d: impl Fn(usize, usize) -> f64,
) -> [[f64; 6]; 6] {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| match (i < 3, j < 3) {
            (true, true) => 0.0,
            (true, false) => f64::from(u8::from(j - 3 == i)),
            (false, true) => -k(i - 3, j) / m[i - 3],
            (false, false) => -d(i - 3, j - 3) / m[i - 3],
        })
    })
}

/// The plate's first-order matrix `A = [[0, I], [−M⁻¹K, −M⁻¹(C+G)]]` (docs/model.md §5.3 step
/// 2): step 2's eigenvalues and the contact-free motion e^{At} of step 3's start.
pub(super) fn plate_first_order(p: &PlateDynamicsInput) -> [[f64; 6]; 6] {
    let cg = p.damping + gyroscopic(p);
    first_order(
        mass_diagonal(p),
        |i, j| p.stiffness[(i, j)],
        |i, j| cg[(i, j)],
    )
}

/// Eigenvalues of the 6×6 first-order matrix `[[0, I], [−M⁻¹K, −M⁻¹(C+G)]]`
/// (docs/model.md §5.3 step 2); `None` if the QR iteration does not converge.
///
/// K = 0 exactly: λ = 0 (three times, exactly) and the eigenvalues of −M⁻¹(C+G); otherwise
/// the full 6×6 matrix. Both go through [`real_eigenvalues`] (balancing, Hessenberg reduction,
/// Francis double-shift QR). nalgebra's Schur decomposition is not used: on the undamped
/// gyroscopic matrix (purely imaginary spectrum) it fails to converge, and its
/// `complex_eigenvalues` then loops forever.
pub(super) fn eigenvalues(p: &PlateDynamicsInput) -> Option<[Complex<f64>; 6]> {
    let mut out = [Complex::new(0.0, 0.0); 6];
    if p.stiffness.iter().all(|&k| k == 0.0) {
        let m = mass_diagonal(p);
        let cg = p.damping + gyroscopic(p);
        let a: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| -cg[(i, j)] / m[i]));
        out[..3].copy_from_slice(&real_eigenvalues(a)?);
        return Some(out);
    }
    out.copy_from_slice(&real_eigenvalues(plate_first_order(p))?);
    Some(out)
}

/// Step 2 of docs/model.md §5.3: `λ_max = max Re λ`, unstable iff `λ_max > 1e-9·max|λ|` (a zero
/// eigenvalue is marginal and stable). A non-converged QR iteration (not observed with
/// finite input) gives λ_max = NaN and counts as unstable, so that the simulation decides.
pub(super) fn stability(p: &PlateDynamicsInput) -> (f64, bool) {
    match eigenvalues(p) {
        Some(ev) => {
            let lambda_max = ev.iter().map(|e| e.re).fold(f64::NEG_INFINITY, f64::max);
            let modulus = ev.iter().map(|e| e.norm()).fold(0.0, f64::max);
            (lambda_max, lambda_max > UNSTABLE_REL * modulus)
        }
        None => (f64::NAN, true),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::test_support::{diag, plate};
    use std::f64::consts::TAU;

    fn contains(ev: &[Complex<f64>; 6], want: Complex<f64>, rel: f64) -> bool {
        ev.iter()
            .any(|e| (e - want).norm() <= rel * want.norm().max(1.0))
    }

    #[test]
    fn single_dof_axial_eigenvalues_match_closed_form() {
        let mut p = plate();
        let m = p.mass_kg;
        // Underdamped and overdamped axial modes; the tilt block is decoupled from z.
        for (k, c) in [(2e5, 50.0), (1e4, 400.0)] {
            p.stiffness = diag(k, 50.0, 50.0);
            p.damping = diag(c, 0.05, 0.05);
            let ev = eigenvalues(&p).expect("QR converges on a 6×6 with finite entries");
            let disc = Complex::new(c * c - 4.0 * m * k, 0.0).sqrt();
            for sign in [1.0, -1.0] {
                let want = (Complex::new(-c, 0.0) + sign * disc) / (2.0 * m);
                assert!(contains(&ev, want, 1e-8), "{want} not in {ev:?}");
            }
        }
    }

    #[test]
    fn single_dof_axial_linear_amplitude_matches_closed_form() {
        let mut p = plate();
        p.dynamics.wobble_rad = 0.0;
        p.dynamics.axial_force_n = 10.0;
        p.dynamics.axial_order = 2.0;
        let (m, k, c) = (p.mass_kg, p.stiffness[(0, 0)], p.damping[(0, 0)]);
        let w = 2.0 * p.plate_speed_rad_s;
        let lin = linear_response(&p);
        let expected = 10.0 / Complex::new(k - m * w * w, c * w).norm();
        assert!((lin.rim_approach_m - expected).abs() <= 1e-12 * expected);
        let h = lin.harmonics[1].expect("axial forcing is active");
        assert_eq!(h.omega, w);
        // X_z = −i·F_a / (k − mΩ² + icΩ), no tilt.
        let xz = Complex::new(0.0, -10.0) / Complex::new(k - m * w * w, c * w);
        assert!((h.x[0] - xz).norm() <= 1e-12 * xz.norm());
        assert_eq!(h.x[1].norm() + h.x[2].norm(), 0.0);
        assert!(lin.harmonics[0].is_none(), "zero unbalance is skipped");
    }

    #[test]
    fn unbalance_whirl_matches_closed_form() {
        // Isotropic tilt: forward circular whirl X_β = −i·X_α with
        // X_α = M_C / (k + (I_p − I_d)·ω² + iωc), so Z_lin = r_o·|X_α|.
        let mut p = plate();
        let (k, c) = (300.0, 0.2);
        p.stiffness = diag(2e5, k, k);
        p.damping = diag(50.0, c, c);
        let w = p.plate_speed_rad_s;
        let m_c =
            (p.polar_inertia_kg_m2 - p.diametral_inertia_kg_m2) * w * w * p.dynamics.wobble_rad;
        let xa = Complex::new(m_c, 0.0)
            / Complex::new(
                k + (p.polar_inertia_kg_m2 - p.diametral_inertia_kg_m2) * w * w,
                w * c,
            );
        let lin = linear_response(&p);
        let h = lin.harmonics[0].expect("unbalance forcing is active");
        assert!((h.x[1] - xa).norm() <= 1e-12 * xa.norm());
        assert!((h.x[2] - Complex::new(0.0, -1.0) * xa).norm() <= 1e-12 * xa.norm());
        assert!(h.x[0].norm() <= 1e-15);
        let want = p.outer_radius_m * xa.norm();
        assert!((lin.rim_approach_m - want).abs() <= 1e-12 * want);
        // Fully aerated (K = C = 0): the forced tilt is exactly ε (docs/model.md §5.2).
        p.stiffness = Matrix3::zeros();
        p.damping = Matrix3::zeros();
        let lin = linear_response(&p);
        let want = p.outer_radius_m * p.dynamics.wobble_rad;
        assert!((lin.rim_approach_m - want).abs() <= 1e-12 * want);
    }

    #[test]
    fn semi_major_axis_matches_sampled_ellipse() {
        // Independent check: maximise |(Re X_α e^{iφ}, Re X_β e^{iφ})| over a fine φ grid.
        let cases = [
            (Complex::new(3.0, 0.0), Complex::new(0.0, -2.0)),
            (Complex::new(1.0, 2.0), Complex::new(-0.5, 0.7)),
            (Complex::new(1.0, 1.0), Complex::new(2.0, 2.0)),
            (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0)),
        ];
        for (xa, xb) in cases {
            let mut best: f64 = 0.0;
            for n in 0..200_000 {
                let e = Complex::from_polar(1.0, TAU * n as f64 / 200_000.0);
                best = best.max((xa * e).re.hypot((xb * e).re));
            }
            let a = tilt_semi_major_axis(xa, xb);
            assert!((a - best).abs() <= 1e-9 * best.max(1.0), "{a} vs {best}");
        }
    }

    #[test]
    fn gyroscopic_tilt_stability() {
        let mut p = plate();
        let k = 500.0;
        // No damping: purely imaginary spectrum, marginal, counts as stable.
        p.stiffness = diag(2e5, k, k);
        p.damping = Matrix3::zeros();
        let (lambda_max, unstable) = stability(&p);
        assert!(!unstable, "λ_max = {lambda_max}");
        // Closed form of the whirl frequencies: I_d s² ∓ i·I_p·ω·s + k = 0 → s = i·ν with
        // ν = (±I_p ω ± √(I_p²ω² + 4 I_d k)) / (2 I_d).
        let (i_d, i_p, w) = (
            p.diametral_inertia_kg_m2,
            p.polar_inertia_kg_m2,
            p.plate_speed_rad_s,
        );
        let ev = eigenvalues(&p).expect("QR converges");
        let root = (i_p * i_p * w * w + 4.0 * i_d * k).sqrt();
        for nu in [
            (i_p * w + root) / (2.0 * i_d),
            (i_p * w - root) / (2.0 * i_d),
        ] {
            assert!(
                contains(&ev, Complex::new(0.0, nu), 1e-8),
                "iν = {nu}i not in {ev:?}"
            );
        }
        // Positive damping everywhere: asymptotically stable.
        p.damping = diag(50.0, 0.05, 0.05);
        let (lambda_max, unstable) = stability(&p);
        assert!(!unstable && lambda_max < 0.0, "λ_max = {lambda_max}");
        // Negative axial stiffness: unstable with λ_max = (−c + √(c² + 4m|k|))/(2m).
        let (m, c) = (p.mass_kg, 50.0);
        p.stiffness = diag(-2e5, k, k);
        let (lambda_max, unstable) = stability(&p);
        let want = (-c + (c * c + 4.0 * m * 2e5).sqrt()) / (2.0 * m);
        assert!(unstable);
        assert!(
            (lambda_max - want).abs() <= 1e-8 * want,
            "{lambda_max} vs {want}"
        );
        // Negative tilt stiffness with damping: gyroscopic stabilisation is destroyed by
        // damping (Kelvin–Tait–Chetaev), so the tilt is unstable.
        p.stiffness = diag(2e5, -k, -k);
        assert!(stability(&p).1);
        // No film stiffness at all (K = 0 exactly): the zero eigenvalue is marginal, stable.
        p.stiffness = Matrix3::zeros();
        let (lambda_max, unstable) = stability(&p);
        assert!(!unstable && lambda_max == 0.0, "λ_max = {lambda_max}");
        p.damping = Matrix3::zeros();
        let (lambda_max, unstable) = stability(&p);
        assert!(!unstable && lambda_max == 0.0, "λ_max = {lambda_max}");
    }
}
