//! Plate equations of motion, linear steady response, stability and rub-impact
//! (MODEL.md §5.2–§5.3 steps 1–3).
//!
//! Generalised coordinates q = (z, α, β) of one friction plate; surface displacement
//! w = z + α·r·sinθ − β·r·cosθ. The fluid enters only through the linearised stiffness K and
//! damping C (3×3, both gaps together) at the static equilibrium z_eq.
//!
//! [`plate_response`] is the per-speed evaluation of MODEL.md §5.3 steps 1–3:
//!
//! 1. linear steady response to the unbalance couple and the axial force
//!    ([`PlateDynamicsResult::rim_approach_m`]);
//! 2. eigenvalues of the first-order system
//!    ([`PlateDynamicsResult::stability_margin_per_s`]);
//! 3. when step 1 predicts contact or step 2 instability, a nonlinear rub-impact simulation
//!    with the linear fluid forces and the contact law of paper Eqs 18–19, from which the
//!    collision torque T_c (paper Eq. 21) is averaged over the last half.
//!
//! Choices where MODEL.md is silent (documented at the item that implements them):
//!
//! - A forcing whose amplitude is exactly 0, or whose frequency is 0 (sin 0·t ≡ 0), is skipped.
//! - A singular (or numerically non-finite) linear system in step 1 means an unbounded
//!   resonance: Z_lin = +∞, which counts as contact, and that forcing contributes nothing to the
//!   start state of the simulation.
//! - K = 0 exactly (fully aerated gap): the three zero eigenvalues are taken exactly and only
//!   −M⁻¹(C + G) goes through the eigenvalue solver, so that the defective double zero
//!   cannot be split into ±√ε·|λ| by rounding. Eigenvalues come from a small balanced
//!   Hessenberg–QR solver in this file (nalgebra's Schur does not converge on the undamped
//!   gyroscopic matrix).
//! - Contact is never stepped over: besides the MODEL.md cap of a tenth of the contact period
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

use std::cell::Cell;

use nalgebra::{Complex, Matrix3, Vector3};

use crate::design::Dynamics;
use crate::ode::{dopri5, Dopri5Options, Dopri5Report};

/// Relative tolerance of the rub-impact simulation (MODEL.md §5.3 step 3).
const RTOL: f64 = 1e-6;
/// Size of the start tilt kick in units of h₀/r_o (MODEL.md §5.3 step 3).
const KICK: f64 = 0.01;
/// Budget of integrator step attempts per simulation (runaway guard, see module docs).
const MAX_ATTEMPTS: usize = 5_000_000;
/// Tilt magnitude below which a contact force has no moment (MODEL.md §5.2).
const TILT_EPS: f64 = 1e-12;
/// Instability threshold relative to the largest eigenvalue modulus (MODEL.md §5.3 step 2).
const UNSTABLE_REL: f64 = 1e-9;

/// The per-speed plate dynamics of MODEL.md §5.3 steps 1–3 for one friction plate.
///
/// Never panics, allocates nothing per integration step, and is deterministic (no threads, no
/// randomness): the same input gives a bit-identical result.
pub fn plate_response(input: &PlateDynamicsInput) -> PlateDynamicsResult {
    if !input_is_valid(input) {
        return PlateDynamicsResult {
            rim_approach_m: f64::NAN,
            stability_margin_per_s: f64::NAN,
            unstable: false,
            contact: false,
            collision_torque_mean_nm: f64::NAN,
            collision_torque_peak_nm: f64::NAN,
        };
    }
    let linear = linear_response(input);
    let (stability_margin_per_s, unstable) = stability(input);
    let z_eq = input.equilibrium_z_m;
    let z_lin = linear.rim_approach_m;
    // MODEL.md §5.3 step 1: no contact iff z_eq + Z_lin < h_u0 and −z_eq + Z_lin < h_l0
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
    };
    if no_contact && !unstable {
        // MODEL.md §5.3 step 3: nothing to simulate.
        return result;
    }
    let sim = simulate(input, &linear);
    result.contact = sim.stats.contact;
    result.collision_torque_mean_nm = sim.stats.torque_mean();
    result.collision_torque_peak_nm = sim.stats.torque_peak;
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

/// Gyroscopic matrix `G = I_p·ω₂·[[0,0,0],[0,0,1],[0,−1,0]]` (MODEL.md §5.2).
fn gyroscopic(p: &PlateDynamicsInput) -> Matrix3<f64> {
    let g = p.polar_inertia_kg_m2 * p.plate_speed_rad_s;
    Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, g, 0.0, -g, 0.0)
}

/// Mass matrix diagonal `M = diag(m, I_d, I_d)` (MODEL.md §5.2).
fn mass_diagonal(p: &PlateDynamicsInput) -> [f64; 3] {
    [
        p.mass_kg,
        p.diametral_inertia_kg_m2,
        p.diametral_inertia_kg_m2,
    ]
}

/// Unbalance couple amplitude `M_C = (I_p − I_d)·ω₂²·ε` (MODEL.md §5.2, paper Eq. 20).
fn unbalance_couple(p: &PlateDynamicsInput) -> f64 {
    (p.polar_inertia_kg_m2 - p.diametral_inertia_kg_m2)
        * p.plate_speed_rad_s.powi(2)
        * p.dynamics.wobble_rad
}

/// Frequency `n_a·ω₂` of the axial excitation (MODEL.md §5.2).
fn axial_frequency(p: &PlateDynamicsInput) -> f64 {
    p.dynamics.axial_order * p.plate_speed_rad_s
}

/// One harmonic forcing and its steady complex amplitude, q = Re(X·e^{iΩt}).
#[derive(Debug, Clone, Copy)]
struct Harmonic {
    omega: f64,
    x: Vector3<Complex<f64>>,
}

/// Step 1 of MODEL.md §5.3: Z_lin and the steady harmonics (None: skipped or singular).
#[derive(Debug, Clone, Copy)]
struct LinearResponse {
    rim_approach_m: f64,
    harmonics: [Option<Harmonic>; 2],
}

/// Solves `(K − Ω²M + iΩ(C+G))·X = F̂` (MODEL.md §5.3 step 1) by LU with partial pivoting;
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

/// Semi-major axis of the ellipse traced by (Re X_α e^{iΩt}, Re X_β e^{iΩt}) (MODEL.md §5.3
/// step 1). The point is A·(cos Ωt, sin Ωt) with A = [[Re X_α, −Im X_α], [Re X_β, −Im X_β]];
/// the semi-major axis is A's largest singular value,
/// σ_max² = (S + √(S² − 4·det²))/2 with S = ‖A‖²_F.
fn tilt_semi_major_axis(x_alpha: Complex<f64>, x_beta: Complex<f64>) -> f64 {
    let (a11, a12, a21, a22) = (x_alpha.re, -x_alpha.im, x_beta.re, -x_beta.im);
    let s = a11 * a11 + a12 * a12 + a21 * a21 + a22 * a22;
    let det = a11 * a22 - a12 * a21;
    let disc = (s * s - 4.0 * det * det).max(0.0);
    (0.5 * (s + disc.sqrt())).sqrt()
}

/// Step 1 of MODEL.md §5.3: the rotating couple at Ω = ω₂ with F̂ = (0, M_C, −i·M_C) and the
/// axial force at Ω = n_a·ω₂ with F̂ = (−i·F_a, 0, 0); rim approach per forcing
/// `|X_z| + r_o·a`, summed into Z_lin. Skipped forcings add nothing; a singular one makes
/// Z_lin = +∞ (module docs).
fn linear_response(p: &PlateDynamicsInput) -> LinearResponse {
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

/// Eigenvalues of the 6×6 first-order matrix `[[0, I], [−M⁻¹K, −M⁻¹(C+G)]]`
/// (MODEL.md §5.3 step 2); `None` if the QR iteration does not converge.
///
/// K = 0 exactly: λ = 0 (three times, exactly) and the eigenvalues of −M⁻¹(C+G); otherwise
/// the full 6×6 matrix. Both go through [`real_eigenvalues`] (balancing, Hessenberg reduction,
/// Francis double-shift QR). nalgebra's Schur decomposition is not used: on the undamped
/// gyroscopic matrix (purely imaginary spectrum) it fails to converge, and its
/// `complex_eigenvalues` then loops forever.
fn eigenvalues(p: &PlateDynamicsInput) -> Option<[Complex<f64>; 6]> {
    let m = mass_diagonal(p);
    let cg = p.damping + gyroscopic(p);
    let mut out = [Complex::new(0.0, 0.0); 6];
    if p.stiffness.iter().all(|&k| k == 0.0) {
        let a: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| -cg[(i, j)] / m[i]));
        out[..3].copy_from_slice(&real_eigenvalues(a)?);
        return Some(out);
    }
    let a: [[f64; 6]; 6] = std::array::from_fn(|i| {
        std::array::from_fn(|j| match (i < 3, j < 3) {
            (true, true) => 0.0,
            (true, false) => f64::from(u8::from(j - 3 == i)),
            (false, true) => -p.stiffness[(i - 3, j)] / m[i - 3],
            (false, false) => -cg[(i - 3, j - 3)] / m[i - 3],
        })
    });
    out.copy_from_slice(&real_eigenvalues(a)?);
    Some(out)
}

/// Eigenvalues of a small dense real matrix (no allocation): balancing by powers of 2
/// (Parlett–Reinsch), reduction to upper Hessenberg form by stabilised elementary similarity
/// transforms, and the Francis implicit double-shift QR iteration with exceptional shifts after
/// 10 and 20 iterations (EISPACK `balanc`/`elmhes`/`hqr`, as in Numerical Recipes §11.5–11.6).
/// `None` when an eigenvalue needs more than 30 iterations or the input is not finite.
fn real_eigenvalues<const N: usize>(mut a: [[f64; N]; N]) -> Option<[Complex<f64>; N]> {
    if N == 0 || a.iter().flatten().any(|x| !x.is_finite()) {
        return None;
    }
    balance(&mut a);
    hessenberg(&mut a);
    hessenberg_qr(a)
}

/// Parlett–Reinsch balancing by exact powers of 2 (a similarity: eigenvalues unchanged).
fn balance<const N: usize>(a: &mut [[f64; N]; N]) {
    const RADIX: f64 = 2.0;
    // Balancing converges in a few sweeps; the cap only guards against non-termination.
    for _ in 0..100 {
        let mut done = true;
        for i in 0..N {
            let (mut c, mut r) = (0.0, 0.0);
            for j in (0..N).filter(|&j| j != i) {
                c += a[j][i].abs();
                r += a[i][j].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                for v in a[i].iter_mut() {
                    *v /= f;
                }
                for row in a.iter_mut() {
                    row[i] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

/// Reduction to upper Hessenberg form by Gaussian elimination with pivoting (EISPACK
/// `elmhes`); entries below the subdiagonal are set to zero.
fn hessenberg<const N: usize>(a: &mut [[f64; N]; N]) {
    for m in 1..N.saturating_sub(1) {
        let mut x: f64 = 0.0;
        let mut piv = m;
        for (j, row) in a.iter().enumerate().skip(m) {
            if row[m - 1].abs() > x.abs() {
                x = row[m - 1];
                piv = j;
            }
        }
        if piv != m {
            a.swap(piv, m);
            for row in a.iter_mut() {
                row.swap(piv, m);
            }
        }
        if x != 0.0 {
            for i in m + 1..N {
                let y = a[i][m - 1] / x;
                if y != 0.0 {
                    a[i][m - 1] = 0.0;
                    let pivot = a[m];
                    for (v, pv) in a[i].iter_mut().zip(pivot).skip(m) {
                        *v -= y * pv;
                    }
                    for row in a.iter_mut() {
                        row[m] += y * row[i];
                    }
                }
            }
        }
    }
}

/// Francis double-shift QR on an upper Hessenberg matrix (EISPACK `hqr`), eigenvalues only.
// Index arithmetic over several rows at once, kept as in the published algorithm.
#[allow(clippy::many_single_char_names, clippy::needless_range_loop)]
fn hessenberg_qr<const N: usize>(mut a: [[f64; N]; N]) -> Option<[Complex<f64>; N]> {
    let mut wr = [0.0; N];
    let mut wi = [0.0; N];
    let mut anorm = 0.0;
    for (i, row) in a.iter().enumerate() {
        for v in &row[i.saturating_sub(1)..] {
            anorm += v.abs();
        }
    }
    let sign = |a: f64, b: f64| if b >= 0.0 { a.abs() } else { -a.abs() };
    let mut nn = N as isize - 1;
    let mut t = 0.0;
    while nn >= 0 {
        let mut its = 0;
        loop {
            let nu = nn as usize;
            // Look for a single small subdiagonal element.
            let mut l = nu;
            while l >= 1 {
                let mut s = a[l - 1][l - 1].abs() + a[l][l].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if a[l][l - 1].abs() + s == s {
                    a[l][l - 1] = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = a[nu][nu];
            if l == nu {
                // One root found.
                wr[nu] = x + t;
                wi[nu] = 0.0;
                nn -= 1;
            } else {
                let mut y = a[nu - 1][nu - 1];
                let mut w = a[nu][nu - 1] * a[nu - 1][nu];
                if l == nu - 1 {
                    // Two roots found.
                    let p = 0.5 * (y - x);
                    let q = p * p + w;
                    let z = q.abs().sqrt();
                    x += t;
                    if q >= 0.0 {
                        let z = p + sign(z, p);
                        wr[nu - 1] = x + z;
                        wr[nu] = if z != 0.0 { x - w / z } else { x + z };
                        wi[nu - 1] = 0.0;
                        wi[nu] = 0.0;
                    } else {
                        wr[nu - 1] = x + p;
                        wr[nu] = x + p;
                        wi[nu - 1] = -z;
                        wi[nu] = z;
                    }
                    nn -= 2;
                } else {
                    if its == 30 {
                        return None;
                    }
                    if its == 10 || its == 20 {
                        // Exceptional shift.
                        t += x;
                        for (i, row) in a.iter_mut().enumerate().take(nu + 1) {
                            row[i] -= x;
                        }
                        let s = a[nu][nu - 1].abs() + a[nu - 1][nu - 2].abs();
                        x = 0.75 * s;
                        y = x;
                        w = -0.4375 * s * s;
                    }
                    its += 1;
                    // Form the shift and look for two consecutive small subdiagonal elements.
                    let mut m = nu - 2;
                    let (mut p, mut q, mut r);
                    loop {
                        let z = a[m][m];
                        let rr = x - z;
                        let ss = y - z;
                        p = (rr * ss - w) / a[m + 1][m] + a[m][m + 1];
                        q = a[m + 1][m + 1] - z - rr - ss;
                        r = a[m + 2][m + 1];
                        let s = p.abs() + q.abs() + r.abs();
                        p /= s;
                        q /= s;
                        r /= s;
                        if m == l {
                            break;
                        }
                        let u = a[m][m - 1].abs() * (q.abs() + r.abs());
                        let v = p.abs() * (a[m - 1][m - 1].abs() + z.abs() + a[m + 1][m + 1].abs());
                        if u + v == v {
                            break;
                        }
                        m -= 1;
                    }
                    for i in m + 2..=nu {
                        a[i][i - 2] = 0.0;
                        if i != m + 2 {
                            a[i][i - 3] = 0.0;
                        }
                    }
                    // Double QR step on rows l..nn and columns m..nn.
                    for k in m..nu {
                        if k != m {
                            p = a[k][k - 1];
                            q = a[k + 1][k - 1];
                            r = if k != nu - 1 { a[k + 2][k - 1] } else { 0.0 };
                            x = p.abs() + q.abs() + r.abs();
                            if x != 0.0 {
                                p /= x;
                                q /= x;
                                r /= x;
                            }
                        }
                        let s = sign((p * p + q * q + r * r).sqrt(), p);
                        if s != 0.0 {
                            if k == m {
                                if l != m {
                                    a[k][k - 1] = -a[k][k - 1];
                                }
                            } else {
                                a[k][k - 1] = -s * x;
                            }
                            p += s;
                            x = p / s;
                            y = q / s;
                            let z = r / s;
                            q /= p;
                            r /= p;
                            for j in k..=nu {
                                let mut pp = a[k][j] + q * a[k + 1][j];
                                if k != nu - 1 {
                                    pp += r * a[k + 2][j];
                                    a[k + 2][j] -= pp * z;
                                }
                                a[k + 1][j] -= pp * y;
                                a[k][j] -= pp * x;
                            }
                            let mmin = nu.min(k + 3);
                            for row in a.iter_mut().take(mmin + 1).skip(l) {
                                let mut pp = x * row[k] + y * row[k + 1];
                                if k != nu - 1 {
                                    pp += z * row[k + 2];
                                    row[k + 2] -= pp * r;
                                }
                                row[k + 1] -= pp * q;
                                row[k] -= pp;
                            }
                        }
                    }
                }
            }
            if nn < 0 || l as isize >= nn - 1 {
                break;
            }
        }
    }
    Some(std::array::from_fn(|i| Complex::new(wr[i], wi[i])))
}

/// Step 2 of MODEL.md §5.3: `λ_max = max Re λ`, unstable iff `λ_max > 1e-9·max|λ|` (a zero
/// eigenvalue is marginal and stable). A non-converged QR iteration (not observed with
/// finite input) gives λ_max = NaN and counts as unstable, so that the simulation decides.
fn stability(p: &PlateDynamicsInput) -> (f64, bool) {
    match eigenvalues(p) {
        Some(ev) => {
            let lambda_max = ev.iter().map(|e| e.re).fold(f64::NEG_INFINITY, f64::max);
            let modulus = ev.iter().map(|e| e.norm()).fold(0.0, f64::max);
            (lambda_max, lambda_max > UNSTABLE_REL * modulus)
        }
        None => (f64::NAN, true),
    }
}

/// Contact forces at one state (MODEL.md §5.2, paper Eqs 18–19).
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
struct Plate {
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
    fn new(p: &PlateDynamicsInput, contact_step: f64) -> Self {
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

    /// Rim approaches and their rates (MODEL.md §5.2, paper Eqs 18–19):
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

    /// Contact law of MODEL.md §5.2: where δ > 0, `F_c = max(0, k_s·δ + c_s·δ̇)`, pushing the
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

    /// Collision drag torque `T_c = f·(F_c,u + F_c,l)·r_o` (MODEL.md §5.2, paper Eq. 21).
    fn torque(&self, c: &ContactForce) -> f64 {
        self.friction * (c.upper + c.lower) * self.r_o
    }

    /// Excitation `F_exc(t) = (F_a·sin(n_a ω₂ t), M_C·cos ω₂t, M_C·sin ω₂t)` (MODEL.md §5.2).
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
    /// (MODEL.md §5.2, §5.3 step 3), y = (z, α, β, ż, α̇, β̇).
    fn rhs(&self, t: f64, y: &[f64; 6]) -> [f64; 6] {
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

    /// Step cap at the current state (module docs): a tenth of the contact period while in
    /// contact; out of contact half the time to close the gap at the current approach rate,
    /// but not less than the contact cap.
    fn max_step(&self, y: &[f64; 6]) -> f64 {
        let (du, dl, du_dot, dl_dot, _) = self.approach(y);
        if du > 0.0 || dl > 0.0 {
            return self.contact_step;
        }
        let mut h = f64::INFINITY;
        for (delta, rate) in [(du, du_dot), (dl, dl_dot)] {
            if rate > 0.0 {
                h = h.min(-0.5 * delta / rate);
            }
        }
        h.max(self.contact_step)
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

/// Result of a rub-impact simulation (MODEL.md §5.3 step 3).
#[derive(Debug, Clone, Copy)]
struct Simulation {
    /// Integrals, peak and contact flag over the recorded interval (the last half).
    stats: Stats,
    /// State at the start of the recorded interval (read by the balance tests).
    #[cfg_attr(not(test), allow(dead_code))]
    y_start: [f64; 6],
    /// Final report of the integrator (read by the balance tests).
    #[cfg_attr(not(test), allow(dead_code))]
    end: Dopri5Report<6>,
}

/// Step 3 of MODEL.md §5.3: integrates the nonlinear equations for N_rev revolutions from the
/// linear steady state at t = 0 plus the tilt kick δα = 0.01·h₀/r_o, and averages T_c over the
/// last half (module docs for the runaway guard and ω₂ = 0).
fn simulate(p: &PlateDynamicsInput, linear: &LinearResponse) -> Simulation {
    let h0 = p.clearance_scale_m;
    let r_o = p.outer_radius_m;
    let omega = p.plate_speed_rad_s.abs();
    let contact_period = if p.dynamics.contact_stiffness_n_m > 0.0 {
        std::f64::consts::TAU * (p.mass_kg / p.dynamics.contact_stiffness_n_m).sqrt()
    } else {
        1.0
    };
    let period = if omega > 0.0 {
        std::f64::consts::TAU / omega
    } else {
        contact_period
    };
    let omega_ref = std::f64::consts::TAU / period;
    let plate = Plate::new(p, 0.1 * contact_period);

    // Start state: q = q_eq + Σ Re X, q̇ = Σ Re(iΩX) = −Σ Ω·Im X, plus the kick.
    let mut y0 = [p.equilibrium_z_m, 0.0, 0.0, 0.0, 0.0, 0.0];
    for h in linear.harmonics.iter().flatten() {
        for i in 0..3 {
            y0[i] += h.x[i].re;
            y0[3 + i] -= h.omega * h.x[i].im;
        }
    }
    y0[1] += KICK * h0 / r_o;

    // atol = rtol·(h₀, h₀/r_o, h₀/r_o) for positions, ω₂ times those for velocities.
    let pos = [h0, h0 / r_o, h0 / r_o];
    let atol = std::array::from_fn(|i| RTOL * pos[i % 3] * if i < 3 { 1.0 } else { omega_ref });
    let mut opts = Dopri5Options::new(RTOL, atol);
    opts.max_attempts = MAX_ATTEMPTS;

    let t_end = f64::from(p.revolutions) * period;
    let t_half = 0.5 * t_end;
    let rhs = |t: f64, y: &[f64; 6]| plate.rhs(t, y);
    let cap = |_: f64, y: &[f64; 6]| plate.max_step(y);

    let mut first = Stats::new(&plate, 0.0, &y0);
    let r1 = dopri5(rhs, 0.0, y0, t_half, &opts, cap, |t, y| {
        first.add(&plate, t, y)
    });
    let attempts = r1.accepted_steps + r1.rejected_steps;
    let (stats, y_start, end) = if r1.t >= t_half && attempts < MAX_ATTEMPTS {
        let mut second = Stats::new(&plate, r1.t, &r1.y);
        let mut opts2 = opts;
        opts2.max_attempts = MAX_ATTEMPTS - attempts;
        opts2.initial_step =
            (r1.next_step.is_finite() && r1.next_step > 0.0).then_some(r1.next_step);
        let r2 = dopri5(rhs, r1.t, r1.y, t_end, &opts2, cap, |t, y| {
            second.add(&plate, t, y)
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
}

/// Response of one plate at one speed (MODEL.md §5.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateDynamicsResult {
    /// Z_lin, linear rim approach summed over the forcings.
    pub rim_approach_m: f64,
    /// λ_max = max Re λ of the 6×6 first-order system.
    pub stability_margin_per_s: f64,
    /// True when λ_max > 1e-9·max|λ|.
    pub unstable: bool,
    /// True when a contact force acted in the last half of the simulation.
    pub contact: bool,
    /// Time-mean of T_c over the last half (0 when nothing was simulated).
    pub collision_torque_mean_nm: f64,
    /// Peak of T_c over the last half.
    pub collision_torque_peak_nm: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    /// The reference plate of MODEL.md §5.2/§8 (r_i 70 mm, r_o 100 mm, 2.5 mm steel) at
    /// 400 rad/s with a moderate film: m ≈ 0.314 kg.
    fn plate() -> PlateDynamicsInput {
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
        }
    }

    fn diag(a: f64, b: f64, c: f64) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::new(a, b, c))
    }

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
        // Fully aerated (K = C = 0): the forced tilt is exactly ε (MODEL.md §5.2).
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
    fn eigenvalue_solver_matches_known_spectra() {
        // Companion matrix of (x − 1)(x + 2)(x − 0.5)(x² + 4)(x² + 2x + 5): roots
        // 1, −2, 0.5, ±2i, −1 ± 2i; the coefficients come from multiplying the factors out below.
        let factors: [&[f64]; 5] = [
            &[-1.0, 1.0],
            &[2.0, 1.0],
            &[-0.5, 1.0],
            &[4.0, 0.0, 1.0],
            &[5.0, 2.0, 1.0],
        ];
        let mut poly = vec![1.0];
        for f in factors {
            let mut next = vec![0.0; poly.len() + f.len() - 1];
            for (i, a) in poly.iter().enumerate() {
                for (j, b) in f.iter().enumerate() {
                    next[i + j] += a * b;
                }
            }
            poly = next;
        }
        // poly[k] is the coefficient of x^k, monic of degree 7.
        let mut a = [[0.0; 7]; 7];
        for (j, c) in poly.iter().take(7).enumerate() {
            a[0][6 - j] = -c;
        }
        for i in 1..7 {
            a[i][i - 1] = 1.0;
        }
        let ev = real_eigenvalues(a).expect("converges");
        let want = [
            Complex::new(1.0, 0.0),
            Complex::new(-2.0, 0.0),
            Complex::new(0.5, 0.0),
            Complex::new(0.0, 2.0),
            Complex::new(0.0, -2.0),
            Complex::new(-1.0, 2.0),
            Complex::new(-1.0, -2.0),
        ];
        for w in want {
            assert!(
                ev.iter().any(|e| (e - w).norm() < 1e-9),
                "{w} not in {ev:?}"
            );
        }
        // A rotation generator (purely imaginary pair) and a defective-free triangular case.
        let ev = real_eigenvalues([[0.0, -3.0], [3.0, 0.0]]).expect("converges");
        assert!(ev
            .iter()
            .all(|e| e.re.abs() < 1e-15 && (e.im.abs() - 3.0).abs() < 1e-14));
        let ev = real_eigenvalues([[2.0, 1.0, 4.0], [0.0, -1.0, 7.0], [0.0, 0.0, 5.0]])
            .expect("converges");
        for w in [2.0, -1.0, 5.0] {
            assert!(ev.iter().any(|e| (e - Complex::new(w, 0.0)).norm() < 1e-14));
        }
        assert!(real_eigenvalues([[f64::NAN]]).is_none());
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
        // Fully aerated: K = 0 exactly; the zero eigenvalue is marginal, stable.
        p.stiffness = Matrix3::zeros();
        let (lambda_max, unstable) = stability(&p);
        assert!(!unstable && lambda_max == 0.0, "λ_max = {lambda_max}");
        p.damping = Matrix3::zeros();
        let (lambda_max, unstable) = stability(&p);
        assert!(!unstable && lambda_max == 0.0, "λ_max = {lambda_max}");
    }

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
        let mut p = plate();
        p.upper_clearance_m = 1.0;
        p.lower_clearance_m = 1.0;
        p.equilibrium_z_m = 1e-5;
        p.dynamics.axial_force_n = 20.0;
        p.dynamics.axial_order = 3.0;
        p.plate_speed_rad_s = 451.0;
        p.stiffness = Matrix3::new(2e5, 30.0, -20.0, 5.0, 300.0, 80.0, -3.0, -80.0, 300.0);
        p.damping = diag(80.0, 0.5, 0.5);
        let lin = linear_response(&p);
        let sim = simulate(&p, &lin);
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
        let sim = simulate(&p, &lin);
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

    /// Time of one typical rubbing evaluation: `cargo test --release -p wetclutch-engine
    /// dynamics::tests::timing -- --ignored --nocapture`.
    #[test]
    #[ignore = "timing report, run in release"]
    fn timing_of_a_rubbing_evaluation() {
        for w in [350.0, 450.0, 630.0] {
            let mut p = plate();
            p.plate_speed_rad_s = w;
            let n = 20;
            let start = std::time::Instant::now();
            let mut r = plate_response(&p);
            for _ in 1..n {
                r = plate_response(std::hint::black_box(&p));
            }
            let dt = start.elapsed().as_secs_f64() / n as f64;
            let lin = linear_response(&p);
            let sim = simulate(&p, &lin);
            println!(
                "ω₂ = {w} rad/s: {:.3} ms per evaluation, T_c mean {:.4} N·m, peak {:.4}, steps {}+{} (second half)",
                dt * 1e3,
                r.collision_torque_mean_nm,
                r.collision_torque_peak_nm,
                sim.end.accepted_steps,
                sim.end.rejected_steps
            );
        }
    }
}
