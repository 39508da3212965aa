//! Step 3a of docs/model.md §5.3: the steady synchronous whirl, the fast path of the collision
//! torque.
//!
//! When the only forcing is the rotating unbalance couple (F_a = 0) and K and C are isotropic
//! in tilt and uncoupled from z, the equations of step 3 are autonomous in the frame that turns
//! with the plate. With the complex tilt φ = α + iβ = ψ·e^{iω₂t}, ψ = u + iv, and
//! K_αα = K_ββ = k, K_αβ = −K_βα = κ, C_αα = C_ββ = c, C_αβ = −C_βα = χ, the tilt rows of K and
//! C act as (Kq)_α + i(Kq)_β = (k − iκ)φ and (Cq̇)_α + i(Cq̇)_β = (c − iχ)φ̇, the gyroscopic
//! terms as −i·I_p·ω₂·φ̇ and the couple as M_C·e^{iω₂t} (docs/model.md §5.2). In the turning frame:
//!
//! ```text
//! m z̈ + C_zz ż + K_zz (z − z_eq) = F_c,l − F_c,u
//! I_d ψ̈ + B ψ̇ + D ψ = M_C − r_o (F_c,u + F_c,l) ψ/|ψ|
//! B = c + i((2I_d − I_p)ω₂ − χ),   D = (I_p − I_d)ω₂² + k + ω₂χ + i(ω₂c − κ)
//! ```
//!
//! The rim approaches δ_u = z + r_o|ψ| − h_u0, δ_l = −z + r_o|ψ| − h_l0 and their rates
//! ±ż + r_o(ψ·ψ̇)/|ψ| involve only turning-frame quantities (|φ| = |ψ|), so the contact law of
//! §5.2 is autonomous too. The periodic motion that step 3's simulation settles into is a fixed
//! point (z*, ψ*) with zero velocities: δ̇ = 0 and F_c = k_s·max(0, δ).
//!
//! The fixed point is found by Newton from the linear response of step 1 (ψ₀ = X_α, z₀ = z_eq)
//! with the one-sided derivative of the piecewise-linear contact law; a step is accepted only
//! when it reduces the scaled residual (backtracking by halving), which damps the steps that
//! change which sides touch. It is then tested by the eigenvalues of the 6×6 Jacobian of the
//! turning-frame first-order system, with k_s and c_s on the sides in contact. Everything that
//! does not pass — axial forcing, anisotropy, no unbalance (ψ* = 0, where the rim direction is
//! undefined), Newton not converging, a fixed point that is unstable or marginal — returns
//! `None`, and the caller runs the simulation of step 3 unchanged.

use nalgebra::{Complex, Matrix3};

use super::contact_gradient::Rim;
use super::linear::{first_order, LinearResponse};
use super::{axial_frequency, unbalance_couple, PlateDynamicsInput, UNSTABLE_REL};
use crate::numerics::eigen::real_eigenvalues;
use crate::numerics::ode::Linearised;

/// Isotropy tolerance of step 3a, relative to the largest entry of K or of C.
const ISOTROPY_REL: f64 = 1e-9;
/// Newton iterations before the fixed point is given up.
const MAX_NEWTON: usize = 60;
/// Halvings of one Newton step before the fixed point is given up.
const MAX_HALVINGS: usize = 40;
/// Converged when the scaled residual (module docs of [`TurningFrame::scaled_norm`]) is below
/// this; Newton goes on while it still reduces the residual, so the answer is polished to
/// rounding level.
const RESIDUAL_TOL: f64 = 1e-10;
/// Tilt magnitude below which the rim direction ψ/|ψ| is undefined.
const TILT_EPS: f64 = 1e-12;

/// The steady whirl of one plate: the fixed point and its contact forces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct SteadyWhirl {
    /// z* of the fixed point.
    pub(super) axial_m: f64,
    /// ψ* = u* + iv*, the tilt in the turning frame.
    pub(super) tilt: Complex<f64>,
    /// F_c,u = k_s·max(0, δ_u) at the fixed point.
    pub(super) upper_force_n: f64,
    /// F_c,l = k_s·max(0, δ_l) at the fixed point.
    pub(super) lower_force_n: f64,
}

impl SteadyWhirl {
    /// Contact = (F_c,u + F_c,l > 0) (docs/model.md §5.3 step 3a).
    pub(super) fn contact(&self) -> bool {
        self.upper_force_n + self.lower_force_n > 0.0
    }

    /// `T_c = f·(F_c,u + F_c,l)·r_o` (paper Eq. 21), constant along the whirl: mean = peak.
    pub(super) fn collision_torque_nm(&self, p: &PlateDynamicsInput) -> f64 {
        p.dynamics.friction_coefficient
            * (self.upper_force_n + self.lower_force_n)
            * p.outer_radius_m
    }
}

/// Step 3a: the stable steady whirl, or `None` when step 3's simulation must decide.
pub(super) fn steady_whirl(p: &PlateDynamicsInput, linear: &LinearResponse) -> Option<SteadyWhirl> {
    let frame = TurningFrame::new(p)?;
    let start = linear.harmonics[0]?.x[1];
    let fixed = frame.fixed_point([p.equilibrium_z_m, start.re, start.im])?;
    frame
        .is_stable(frame.cartesian(fixed))
        .then(|| frame.whirl(fixed))
}

/// Which sides of the plate touch their steel plate (δ > 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Sides {
    upper: bool,
    lower: bool,
}

impl Sides {
    fn upper(self) -> f64 {
        f64::from(u8::from(self.upper))
    }

    fn lower(self) -> f64 {
        f64::from(u8::from(self.lower))
    }
}

/// The autonomous turning-frame equations of one plate (module docs).
#[derive(Debug, Clone, Copy)]
pub(super) struct TurningFrame {
    mass_kg: f64,
    diametral_inertia_kg_m2: f64,
    k_zz: f64,
    c_zz: f64,
    z_eq: f64,
    /// B, the velocity coefficient of the tilt equation.
    b: Complex<f64>,
    /// D, the position coefficient of the tilt equation.
    d: Complex<f64>,
    /// M_C, the unbalance couple (real: fixed in the turning frame).
    m_c: f64,
    /// F_a and n_a·ω₂ of the axial excitation F_a·sin(n_a·ω₂·t) (docs/model.md §5.2), which
    /// acts on z alone and so is unchanged by the turn of the frame.
    f_a: f64,
    omega_a: f64,
    r_o: f64,
    h_upper: f64,
    h_lower: f64,
    k_s: f64,
    c_s: f64,
    /// Scale of the axial residual: max(|K_zz|, k_s)·h₀.
    force_scale_n: f64,
}

/// Equal direct tilt terms, opposite cross terms and no z–tilt coupling, each to 1e-9 of the
/// matrix's largest entry (docs/model.md §5.3 step 3a).
fn is_isotropic(m: &Matrix3<f64>) -> bool {
    let tol = ISOTROPY_REL * m.amax();
    [
        m[(1, 1)] - m[(2, 2)],
        m[(1, 2)] + m[(2, 1)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 0)],
        m[(2, 0)],
    ]
    .iter()
    .all(|e| e.abs() <= tol)
}

impl TurningFrame {
    /// The turning-frame model, or `None` when step 3a does not apply: axial forcing, no
    /// unbalance, or anisotropic K or C.
    fn new(p: &PlateDynamicsInput) -> Option<Self> {
        if p.dynamics.axial_force_n != 0.0 || unbalance_couple(p) == 0.0 {
            return None;
        }
        Self::isotropic(p)
    }

    /// The turning-frame equations of any isotropic plate (with its axial forcing, which is
    /// periodic in this frame too: the periodic orbits of step 3b), or `None` for anisotropic K
    /// or C.
    pub(super) fn isotropic(p: &PlateDynamicsInput) -> Option<Self> {
        if !is_isotropic(&p.stiffness) || !is_isotropic(&p.damping) {
            return None;
        }
        let m_c = unbalance_couple(p);
        let (k, c) = (&p.stiffness, &p.damping);
        let w = p.plate_speed_rad_s;
        let (i_p, i_d) = (p.polar_inertia_kg_m2, p.diametral_inertia_kg_m2);
        // Isotropic parts (the anisotropic rest is below 1e-9 of the largest entry).
        let k_direct = 0.5 * (k[(1, 1)] + k[(2, 2)]);
        let k_cross = 0.5 * (k[(1, 2)] - k[(2, 1)]);
        let c_direct = 0.5 * (c[(1, 1)] + c[(2, 2)]);
        let c_cross = 0.5 * (c[(1, 2)] - c[(2, 1)]);
        let k_s = p.dynamics.contact_stiffness_n_m;
        Some(Self {
            mass_kg: p.mass_kg,
            diametral_inertia_kg_m2: i_d,
            k_zz: k[(0, 0)],
            c_zz: c[(0, 0)],
            z_eq: p.equilibrium_z_m,
            b: Complex::new(c_direct, (2.0 * i_d - i_p) * w - c_cross),
            d: Complex::new(
                (i_p - i_d) * w * w + k_direct + w * c_cross,
                w * c_direct - k_cross,
            ),
            m_c,
            f_a: p.dynamics.axial_force_n,
            omega_a: axial_frequency(p),
            r_o: p.outer_radius_m,
            h_upper: p.upper_clearance_m,
            h_lower: p.lower_clearance_m,
            k_s,
            c_s: p.dynamics.contact_damping_n_s_m,
            force_scale_n: p.stiffness[(0, 0)].abs().max(k_s) * p.clearance_scale_m,
        })
    }

    /// Rim approaches (δ_u, δ_l) at (z, |ψ|) (docs/model.md §5.2).
    fn approaches(&self, z: f64, tilt: f64) -> (f64, f64) {
        let rim = self.r_o * tilt;
        (z + rim - self.h_upper, -z + rim - self.h_lower)
    }

    /// Residual of the fixed-point equations at x = (z, u, v):
    /// R_z = K_zz(z − z_eq) + F_c,u − F_c,l and R_ψ = Dψ + r_o(F_c,u + F_c,l)ψ/|ψ| − M_C, with
    /// F_c = k_s·max(0, δ); `None` where |ψ| is too small for the rim direction.
    fn residual(&self, x: [f64; 3]) -> Option<([f64; 3], Sides)> {
        let psi = Complex::new(x[1], x[2]);
        let tilt = psi.norm();
        if tilt < TILT_EPS {
            return None;
        }
        let (du, dl) = self.approaches(x[0], tilt);
        let sides = Sides {
            upper: du > 0.0,
            lower: dl > 0.0,
        };
        let (fu, fl) = (self.k_s * du.max(0.0), self.k_s * dl.max(0.0));
        let r_psi = self.d * psi + psi * (self.r_o * (fu + fl) / tilt) - self.m_c;
        Some((
            [self.k_zz * (x[0] - self.z_eq) + fu - fl, r_psi.re, r_psi.im],
            sides,
        ))
    }

    /// Size of a residual: the axial part over max(|K_zz|, k_s)·h₀, the tilt part over M_C.
    fn scaled_norm(&self, r: &[f64; 3]) -> f64 {
        let z = r[0] / self.force_scale_n;
        let psi = r[1].hypot(r[2]) / self.m_c.abs();
        z.hypot(psi)
    }

    /// 2×2 real matrix of multiplication by the complex number `a`.
    fn complex_block(a: Complex<f64>) -> [[f64; 2]; 2] {
        [[a.re, -a.im], [a.im, a.re]]
    }

    /// Derivatives of the generalised restoring forces at a state with zero turning-frame
    /// velocities, with the contact law linearised on `sides` (its one-sided derivative):
    /// (∂f/∂q, ∂f/∂q̇) for f = (K_zz(z − z_eq) + C_zz ż + F_c,u − F_c,l,
    /// Dψ + Bψ̇ + r_o(F_c,u + F_c,l)n − M_C), n = ψ/|ψ|, q = (z, u, v). With
    /// ∂δ_{u,l}/∂z = ±1, ∂δ/∂ψ = r_o·nᵀ, ∂δ̇_{u,l}/∂ż = ±1, ∂δ̇/∂ψ̇ = r_o·nᵀ and ∂n/∂ψ =
    /// (I − nnᵀ)/|ψ|.
    fn jacobians(&self, x: [f64; 3], sides: Sides) -> ([[f64; 3]; 3], [[f64; 3]; 3]) {
        let psi = Complex::new(x[1], x[2]);
        let tilt = psi.norm();
        let n = [x[1] / tilt, x[2] / tilt];
        let (du, dl) = self.approaches(x[0], tilt);
        let total = self.k_s * (sides.upper() * du + sides.lower() * dl);
        let (sum, diff) = (sides.upper() + sides.lower(), sides.upper() - sides.lower());
        let d = Self::complex_block(self.d);
        let b = Self::complex_block(self.b);
        let mut jq = [[0.0; 3]; 3];
        let mut jv = [[0.0; 3]; 3];
        jq[0][0] = self.k_zz + self.k_s * sum;
        jv[0][0] = self.c_zz + self.c_s * sum;
        for i in 0..2 {
            jq[0][1 + i] = self.k_s * self.r_o * diff * n[i];
            jv[0][1 + i] = self.c_s * self.r_o * diff * n[i];
            jq[1 + i][0] = self.r_o * n[i] * self.k_s * diff;
            jv[1 + i][0] = self.r_o * n[i] * self.c_s * diff;
            for j in 0..2 {
                let nn = n[i] * n[j];
                let eye = f64::from(u8::from(i == j));
                jq[1 + i][1 + j] = d[i][j]
                    + self.k_s * self.r_o * self.r_o * sum * nn
                    + self.r_o * total * (eye - nn) / tilt;
                jv[1 + i][1 + j] = b[i][j] + self.c_s * self.r_o * self.r_o * sum * nn;
            }
        }
        (jq, jv)
    }

    /// Mean nominal clearance h̄ = (h_u0 + h_l0)/2, the origin of the rim coordinate w.
    fn mean_clearance(&self) -> f64 {
        0.5 * (self.h_upper + self.h_lower)
    }

    /// Rim approaches from the rim coordinate w = r_o·|ψ| − h̄:
    /// δ_u = z + w − (h_u0 − h̄), δ_l = −z + w − (h_l0 − h̄). Written in w rather than |ψ|, the
    /// penetration of a lightly touching rim (nanometres against a clearance of 0.2 mm at low
    /// speed) is not the difference of two nearly equal numbers.
    fn rim_approaches(&self, z: f64, w: f64) -> (f64, f64) {
        let h = self.mean_clearance();
        (z + w - (self.h_upper - h), -z + w - (self.h_lower - h))
    }

    /// Residual of the fixed-point equations in polar form, ψ = a·e^{iθ} with
    /// a = (h̄ + w)/r_o, at p = (z, w, θ): R_z = K_zz(z − z_eq) + F_c,u − F_c,l and
    /// G = Da + r_o(F_c,u + F_c,l) − M_C·e^{−iθ} (that is R_ψ·e^{−iθ}, of the same size);
    /// `None` for a ≤ 1e-12 rad.
    fn polar_residual(&self, p: [f64; 3]) -> Option<([f64; 3], Sides)> {
        let [z, w, theta] = p;
        let a = (self.mean_clearance() + w) / self.r_o;
        if a.is_nan() || a <= TILT_EPS {
            return None;
        }
        let (du, dl) = self.rim_approaches(z, w);
        let sides = Sides {
            upper: du > 0.0,
            lower: dl > 0.0,
        };
        let (fu, fl) = (self.k_s * du.max(0.0), self.k_s * dl.max(0.0));
        let g = self.d * a + self.r_o * (fu + fl) - Complex::from_polar(self.m_c, -theta);
        Some(([self.k_zz * (z - self.z_eq) + fu - fl, g.re, g.im], sides))
    }

    /// ∂(R_z, Re G, Im G)/∂(z, w, θ) with the one-sided derivative of the contact law on
    /// `sides`: ∂G/∂w = D/r_o + k_s·r_o·(σ_u + σ_l), ∂G/∂z = k_s·r_o·(σ_u − σ_l),
    /// ∂G/∂θ = i·M_C·e^{−iθ}, ∂R_z/∂z = K_zz + k_s(σ_u + σ_l), ∂R_z/∂w = k_s(σ_u − σ_l).
    fn polar_jacobian(&self, p: [f64; 3], sides: Sides) -> [[f64; 3]; 3] {
        let theta = p[2];
        let (sum, diff) = (sides.upper() + sides.lower(), sides.upper() - sides.lower());
        let dg_dw = self.d / self.r_o + self.k_s * self.r_o * sum;
        let dg_dz = self.k_s * self.r_o * diff;
        let dg_dtheta = Complex::<f64>::i() * Complex::from_polar(self.m_c, -theta);
        [
            [self.k_zz + self.k_s * sum, self.k_s * diff, 0.0],
            [dg_dz, dg_dw.re, dg_dtheta.re],
            [0.0, dg_dw.im, dg_dtheta.im],
        ]
    }

    /// Newton from the turning-frame state `start` = (z, u, v) (module docs), in the polar
    /// coordinates p = (z, w, θ) of [`Self::polar_residual`]: the rim contact makes the radial
    /// direction |ψ| about k_s·r_o²/|D| times stiffer than the tangential one, so a Cartesian
    /// step that turns the whirl also pushes the rim deep into the steel plate; in (w, θ) the
    /// two are separate. Returns the converged p, or `None`.
    fn fixed_point(&self, start: [f64; 3]) -> Option<[f64; 3]> {
        let a0 = start[1].hypot(start[2]);
        let mut x = [
            start[0],
            self.r_o * a0 - self.mean_clearance(),
            start[2].atan2(start[1]),
        ];
        let (mut r, mut sides) = self.polar_residual(x)?;
        let mut norm = self.scaled_norm(&r);
        for _ in 0..MAX_NEWTON {
            if norm == 0.0 {
                break;
            }
            let jac = self.polar_jacobian(x, sides);
            let Some(step) = solve3(jac, [-r[0], -r[1], -r[2]]) else {
                break;
            };
            let mut t = 1.0;
            let mut improved = None;
            for _ in 0..MAX_HALVINGS {
                let trial = [x[0] + t * step[0], x[1] + t * step[1], x[2] + t * step[2]];
                if let Some((rt, st)) = self.polar_residual(trial) {
                    let nt = self.scaled_norm(&rt);
                    if nt < (1.0 - 1e-4 * t) * norm {
                        improved = Some((trial, rt, st, nt));
                        break;
                    }
                }
                t *= 0.5;
            }
            // No step reduces the residual: converged to rounding, or stuck.
            let Some((xt, rt, st, nt)) = improved else {
                break;
            };
            (x, r, sides, norm) = (xt, rt, st, nt);
        }
        (norm <= RESIDUAL_TOL).then_some(x)
    }

    /// The turning-frame state (z, u, v) of the polar point p = (z, w, θ).
    fn cartesian(&self, p: [f64; 3]) -> [f64; 3] {
        let a = (self.mean_clearance() + p[1]) / self.r_o;
        [p[0], a * p[2].cos(), a * p[2].sin()]
    }

    /// Eigenvalues of the turning-frame first-order system `[[0, I], [−M⁻¹·∂f/∂q, −M⁻¹·∂f/∂q̇]]`
    /// at `x`, with the contact law linearised on the sides in contact there.
    fn eigenvalues(&self, x: [f64; 3]) -> Option<[Complex<f64>; 6]> {
        let (_, sides) = self.residual(x)?;
        let (jq, jv) = self.jacobians(x, sides);
        let mass = [
            self.mass_kg,
            self.diametral_inertia_kg_m2,
            self.diametral_inertia_kg_m2,
        ];
        real_eigenvalues(first_order(mass, |i, j| jq[i][j], |i, j| jv[i][j]))
    }

    /// Asymptotically stable: every eigenvalue has `Re λ < −1e-9·max|λ|` (docs/model.md §5.3
    /// step 3a); a failed eigenvalue solve counts as not stable.
    fn is_stable(&self, x: [f64; 3]) -> bool {
        self.eigenvalues(x).is_some_and(|ev| {
            let modulus = ev.iter().map(|e| e.norm()).fold(0.0, f64::max);
            ev.iter().all(|e| e.re < -UNSTABLE_REL * modulus)
        })
    }

    /// The whirl at the polar fixed point p = (z, w, θ), its forces from the rim coordinate.
    fn whirl(&self, p: [f64; 3]) -> SteadyWhirl {
        let x = self.cartesian(p);
        let (du, dl) = self.rim_approaches(p[0], p[1]);
        SteadyWhirl {
            axial_m: x[0],
            tilt: Complex::new(x[1], x[2]),
            upper_force_n: self.k_s * du.max(0.0),
            lower_force_n: self.k_s * dl.max(0.0),
        }
    }

    /// Contact forces (F_c,u, F_c,l) at the turning-frame state y = (z, u, v, ż, u̇, v̇): the law
    /// `F_c = max(0, k_s·δ + c_s·δ̇)` where δ > 0 of docs/model.md §5.2, with
    /// δ̇_{u,l} = ±ż + r_o·(ψ·ψ̇)/|ψ| (|φ| = |ψ|, so the rim rate is the stationary one); below a
    /// tilt of 1e-12 rad the rim term of the rate is 0.
    pub(super) fn contact_forces(&self, y: &[f64; 6]) -> (f64, f64) {
        self.contact_forces_at(y, tilt_of(y))
    }

    /// [`Self::contact_forces`] with the tilt |ψ| of y already computed.
    fn contact_forces_at(&self, y: &[f64; 6], tilt: f64) -> (f64, f64) {
        let (du, dl) = self.approaches(y[0], tilt);
        let rim_rate = if tilt >= TILT_EPS {
            self.r_o * (y[1] * y[4] + y[2] * y[5]) / tilt
        } else {
            0.0
        };
        let law = |delta: f64, rate: f64| {
            if delta > 0.0 {
                (self.k_s * delta + self.c_s * rate).max(0.0)
            } else {
                0.0
            }
        };
        (law(du, y[3] + rim_rate), law(dl, -y[3] + rim_rate))
    }

    /// The full nonlinear turning-frame right-hand side ẏ(t, y), y = (z, u, v, ż, u̇, v̇) (module
    /// docs), with the contact law of §5.2 including its damping and the axial excitation
    /// F_a·sin(n_a·ω₂·t); below a tilt of 1e-12 rad the contact has no moment.
    pub(super) fn rhs(&self, t: f64, y: &[f64; 6]) -> [f64; 6] {
        let psi = Complex::new(y[1], y[2]);
        let psi_dot = Complex::new(y[4], y[5]);
        let tilt = tilt_of(y);
        let (fu, fl) = self.contact_forces_at(y, tilt);
        let axial = if self.f_a != 0.0 {
            self.f_a * (self.omega_a * t).sin()
        } else {
            0.0
        };
        let z_acc =
            (axial + fl - fu - self.c_zz * y[3] - self.k_zz * (y[0] - self.z_eq)) / self.mass_kg;
        let moment = if tilt >= TILT_EPS {
            psi * (self.r_o * (fu + fl) / tilt)
        } else {
            Complex::new(0.0, 0.0)
        };
        let psi_acc =
            (self.m_c - self.b * psi_dot - self.d * psi - moment) / self.diametral_inertia_kg_m2;
        [y[3], y[4], y[5], z_acc, psi_acc.re, psi_acc.im]
    }

    /// [`Self::rhs`] with its derivatives in y and t (docs/model.md §5.3 step 3b: the
    /// variational equations of the period map): the contact law's by [`Rim::gradient`], the
    /// linear terms' from their coefficients, and ∂/∂t of the axial excitation.
    pub(super) fn linearised(&self, t: f64, y: &[f64; 6]) -> Linearised<6> {
        let rim = Rim {
            r_o: self.r_o,
            h_upper: self.h_upper,
            h_lower: self.h_lower,
            k_s: self.k_s,
            c_s: self.c_s,
        };
        let g = rim.gradient(y);
        let mut jacobian = [[0.0; 6]; 6];
        for i in 0..3 {
            jacobian[i][3 + i] = 1.0;
        }
        jacobian[3] = g.axial.map(|v| v / self.mass_kg);
        jacobian[4] = g.moment[0].map(|v| -v / self.diametral_inertia_kg_m2);
        jacobian[5] = g.moment[1].map(|v| -v / self.diametral_inertia_kg_m2);
        jacobian[3][0] -= self.k_zz / self.mass_kg;
        jacobian[3][3] -= self.c_zz / self.mass_kg;
        // −(Dψ + Bψ̇) with ψ = u + iv: Re = −(D_r u − D_i v) − (B_r u̇ − B_i v̇),
        // Im = −(D_r v + D_i u) − (B_r v̇ + B_i u̇).
        let (d, b, inertia) = (self.d, self.b, self.diametral_inertia_kg_m2);
        for (k, re, im) in [
            (1, -d.re, -d.im),
            (2, d.im, -d.re),
            (4, -b.re, -b.im),
            (5, b.im, -b.re),
        ] {
            jacobian[4][k] += re / inertia;
            jacobian[5][k] += im / inertia;
        }
        let mut f_t = [0.0; 6];
        if self.f_a != 0.0 {
            f_t[3] = self.f_a * self.omega_a * (self.omega_a * t).cos() / self.mass_kg;
        }
        Linearised {
            f: self.rhs(t, y),
            jacobian,
            f_t,
        }
    }

    /// Step cap at y, as in step 3 (docs/model.md §5.3 step 3): `in_contact` while a rim
    /// touches, otherwise half the time to close the nearer gap at the current approach
    /// rate, but not less than `floor` (step 3: both a tenth of the contact period).
    pub(super) fn max_step(&self, y: &[f64; 6], in_contact: f64, floor: f64) -> f64 {
        let tilt = tilt_of(y);
        let (du, dl) = self.approaches(y[0], tilt);
        if du > 0.0 || dl > 0.0 {
            return in_contact;
        }
        let rim_rate = if tilt >= TILT_EPS {
            self.r_o * (y[1] * y[4] + y[2] * y[5]) / tilt
        } else {
            0.0
        };
        let mut h = f64::INFINITY;
        for (delta, rate) in [(du, y[3] + rim_rate), (dl, -y[3] + rim_rate)] {
            if rate > 0.0 {
                h = h.min(-0.5 * delta / rate);
            }
        }
        h.max(floor)
    }
}

/// The tilt |ψ| = √(u² + v²) of a turning-frame state, by the plain formula as in the stationary
/// frame of step 3 (not `hypot`, whose overflow guard made it a fifth of the time of the period
/// maps; the tilt is of order h₀/r_o, far from overflow and underflow).
fn tilt_of(y: &[f64; 6]) -> f64 {
    (y[1] * y[1] + y[2] * y[2]).sqrt()
}

/// Solves the 3×3 system `a·x = b` by Gaussian elimination with partial pivoting; `None` when
/// it is singular.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let m = Matrix3::from_fn(|i, j| a[i][j]);
    let x = m.lu().solve(&nalgebra::Vector3::from(b))?;
    x.iter().all(|v| v.is_finite()).then(|| [x[0], x[1], x[2]])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{RubPath, RubSolver};
    use crate::dynamics::linear::linear_response;
    use crate::dynamics::rub::stationary_rhs;
    use crate::dynamics::test_support::{diag, plate};

    /// A reference plate at `omega` with isotropic K and C (tilt: direct and cross terms).
    fn isotropic_plate(omega: f64) -> PlateDynamicsInput {
        let mut p = plate();
        p.plate_speed_rad_s = omega;
        p.stiffness = Matrix3::new(2e5, 0.0, 0.0, 0.0, 40.0, 25.0, 0.0, -25.0, 40.0);
        p.damping = Matrix3::new(60.0, 0.0, 0.0, 0.0, 0.3, 0.02, 0.0, -0.02, 0.3);
        p
    }

    /// Deterministic pseudo-random numbers in [−1, 1) (SplitMix64), for sampled states.
    fn samples(seed: u64, n: usize) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = s;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                z ^= z >> 31;
                (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            })
            .collect()
    }

    #[test]
    fn turning_frame_equations_are_the_stationary_ones_seen_from_the_plate() {
        // φ = ψ·e^{iωt}: φ̇ = (ψ̇ + iωψ)e^{iωt}, φ̈ = (ψ̈ + 2iωψ̇ − ω²ψ)e^{iωt}. The stationary
        // right-hand side of step 3 (rub.rs), mapped into the turning frame, must equal the
        // turning-frame one at every state, in contact or not.
        let p = isotropic_plate(430.0);
        let frame = TurningFrame::new(&p).expect("isotropic, unbalanced, no axial force");
        let (h, r_o, w) = (p.upper_clearance_m, p.outer_radius_m, p.plate_speed_rad_s);
        let x = samples(7, 7 * 40);
        for s in x.chunks_exact(7) {
            let y = [
                0.5 * h * s[0],
                2.0 * h / r_o * s[1],
                2.0 * h / r_o * s[2],
                0.02 * s[3],
                5.0 * s[4],
                5.0 * s[5],
            ];
            let t = 0.01 * (s[6] + 1.0);
            let e = Complex::from_polar(1.0, w * t);
            let psi = Complex::new(y[1], y[2]);
            let psi_dot = Complex::new(y[4], y[5]);
            let phi = psi * e;
            let phi_dot = (psi_dot + Complex::i() * w * psi) * e;
            let ys = [y[0], phi.re, phi.im, y[3], phi_dot.re, phi_dot.im];
            let fs = stationary_rhs(&p, t, &ys);
            let phi_acc = Complex::new(fs[4], fs[5]);
            let psi_acc: Complex<f64> =
                phi_acc * e.conj() - 2.0 * Complex::i() * w * psi_dot + w * w * psi;
            let fr = frame.rhs(0.0, &y);
            let scale_z = fs[3].abs().max(1.0);
            let scale_t = phi_acc.norm().max(1.0);
            assert!(
                (fr[3] - fs[3]).abs() <= 1e-9 * scale_z,
                "z̈: {} vs {}",
                fr[3],
                fs[3]
            );
            assert!(
                (Complex::new(fr[4], fr[5]) - psi_acc).norm() <= 1e-9 * scale_t,
                "ψ̈: {:?} vs {psi_acc}",
                &fr[4..]
            );
        }
    }

    #[test]
    fn jacobians_are_the_derivatives_of_the_turning_frame_equations() {
        // At rest in the turning frame, away from δ = 0, −M⁻¹·(∂f/∂q, ∂f/∂q̇) must be the
        // central differences of the turning-frame right-hand side.
        let p = isotropic_plate(520.0);
        let frame = TurningFrame::new(&p).expect("applies");
        let (h, r_o) = (p.upper_clearance_m, p.outer_radius_m);
        let mass = [
            p.mass_kg,
            p.diametral_inertia_kg_m2,
            p.diametral_inertia_kg_m2,
        ];
        for q in [
            [0.0, 1.2 * h / r_o, -0.7 * h / r_o],
            [0.1 * h, 0.9 * h / r_o, 0.6 * h / r_o],
            [-0.05 * h, -0.3 * h / r_o, 1.1 * h / r_o],
        ] {
            let (_, sides) = frame.residual(q).expect("tilted");
            let (jq, jv) = frame.jacobians(q, sides);
            let y0 = [q[0], q[1], q[2], 0.0, 0.0, 0.0];
            let steps = [1e-9 * h, 1e-9 * h / r_o, 1e-9 * h / r_o, 1e-7, 1e-6, 1e-6];
            for (j, step) in steps.iter().enumerate() {
                let (mut yp, mut ym) = (y0, y0);
                yp[j] += step;
                ym[j] -= step;
                let (fp, fm) = (frame.rhs(0.0, &yp), frame.rhs(0.0, &ym));
                for i in 0..3 {
                    let fd = (fp[3 + i] - fm[3 + i]) / (2.0 * step);
                    let analytic = if j < 3 { -jq[i][j] } else { -jv[i][j - 3] } / mass[i];
                    let scale = (0..3)
                        .map(|k| (jq[i][k] / mass[i]).abs().max((jv[i][k] / mass[i]).abs()))
                        .fold(0.0, f64::max);
                    assert!(
                        (fd - analytic).abs() <= 1e-5 * scale,
                        "q = {q:?}: ∂ẏ[{}]/∂y[{j}] = {fd} vs {analytic} (scale {scale})",
                        3 + i
                    );
                }
            }
        }
    }

    /// The aerated-gap case of the issue: K = 0, C = c·(tilt identity) and nothing else,
    /// equal clearances h, ε·r_o > h.
    fn aerated_plate(rpm: f64, c: f64) -> PlateDynamicsInput {
        let mut p = plate();
        p.plate_speed_rad_s = crate::rpm_to_rad_s(rpm);
        p.stiffness = Matrix3::zeros();
        p.damping = diag(0.0, c, c);
        p.rub_solver = RubSolver::Auto;
        p
    }

    /// T_c of the closed form: in the turning frame z* = z_eq = 0 and the tilt amplitude a
    /// solves √((A·a + F_c·r_o)² + (ω₂·c·a)²) = M_C with A = (I_p − I_d)ω₂², M_C = A·ε and
    /// F_c = F_c,u + F_c,l = 2k_s(r_o·a − h). Solved here by bisection on the rim penetration
    /// s = r_o·a − h ∈ [0, ε·r_o − h], where the left side rises from below M_C to above it
    /// (in s, F_c = 2k_s·s carries no cancellation).
    fn closed_form_torque(p: &PlateDynamicsInput, c: f64) -> f64 {
        let w = p.plate_speed_rad_s;
        let a_coef = (p.polar_inertia_kg_m2 - p.diametral_inertia_kg_m2) * w * w;
        let m_c = a_coef * p.dynamics.wobble_rad;
        let (r_o, h, k_s) = (
            p.outer_radius_m,
            p.upper_clearance_m,
            p.dynamics.contact_stiffness_n_m,
        );
        let force = |s: f64| 2.0 * k_s * s;
        let lhs = |s: f64| {
            let a = (h + s) / r_o;
            (a_coef * a + force(s) * r_o).hypot(w * c * a)
        };
        let (mut lo, mut hi) = (0.0, p.dynamics.wobble_rad * r_o - h);
        assert!(
            lhs(lo) < m_c && lhs(hi) > m_c,
            "the bracket must hold the root"
        );
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid == lo || mid == hi {
                break;
            }
            if lhs(mid) < m_c {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        p.dynamics.friction_coefficient * force(0.5 * (lo + hi)) * r_o
    }

    #[test]
    fn aerated_whirl_matches_its_closed_form_and_takes_the_fast_path() {
        for rpm in [100.0, 3000.0, 6000.0] {
            let p = aerated_plate(rpm, 0.04);
            assert!(p.dynamics.wobble_rad * p.outer_radius_m > p.upper_clearance_m);
            let r = crate::dynamics::plate_response(&p);
            assert_eq!(r.rub_path, RubPath::SteadyWhirl, "{rpm} rpm");
            assert!(r.contact);
            let want = closed_form_torque(&p, 0.04);
            assert!(
                (r.collision_torque_mean_nm - want).abs() <= 1e-9 * want,
                "{rpm} rpm: T_c {} vs {want}",
                r.collision_torque_mean_nm
            );
            assert_eq!(r.collision_torque_peak_nm, r.collision_torque_mean_nm);
            // The fixed point sits at z* = z_eq with both rims pressed equally.
            let frame = TurningFrame::new(&p).expect("applies");
            let start = linear_response(&p).harmonics[0].expect("forced").x[1];
            let fixed = frame
                .fixed_point([0.0, start.re, start.im])
                .expect("converges");
            assert!(
                fixed[0].abs() <= 1e-12 * p.upper_clearance_m,
                "z* = {}",
                fixed[0]
            );
            // Strongly stable: every mode decays at 10 s⁻¹ or faster.
            let ev = frame
                .eigenvalues(frame.cartesian(fixed))
                .expect("QR converges");
            assert!(ev.iter().all(|e| e.re <= -10.0), "{rpm} rpm: {ev:?}");
        }
    }

    #[test]
    fn undamped_whirl_phase_is_marginal_and_falls_back_to_the_simulation() {
        // c = 0: nothing damps the phase of the whirl (Re λ ≈ 0), so the fixed point is not
        // asymptotically stable and step 3 decides.
        for rpm in [100.0, 3000.0, 6000.0] {
            let p = aerated_plate(rpm, 0.0);
            let frame = TurningFrame::new(&p).expect("applies");
            let start = linear_response(&p).harmonics[0].expect("forced").x[1];
            let fixed = frame
                .fixed_point([0.0, start.re, start.im])
                .expect("the fixed point exists");
            let ev = frame
                .eigenvalues(frame.cartesian(fixed))
                .expect("QR converges");
            let modulus = ev.iter().map(|e| e.norm()).fold(0.0, f64::max);
            let slowest = ev.iter().map(|e| e.re).fold(f64::NEG_INFINITY, f64::max);
            assert!(slowest.abs() <= 1e-9 * modulus, "{rpm} rpm: {ev:?}");
            assert!(!frame.is_stable(frame.cartesian(fixed)), "{rpm} rpm");
            let mut quick = p.clone();
            quick.revolutions = 4;
            assert_eq!(
                crate::dynamics::plate_response(&quick).rub_path,
                RubPath::Simulated
            );
        }
    }

    #[test]
    fn axial_forcing_and_anisotropy_leave_the_steady_whirl() {
        // Step 3a does not apply; with `auto` step 3b (a forced periodic orbit) or the
        // simulation of step 3 decides, never the steady whirl.
        let mut forced = isotropic_plate(450.0);
        forced.rub_solver = RubSolver::Auto;
        forced.revolutions = 4;
        let r = crate::dynamics::plate_response(&forced);
        assert_eq!(
            r.rub_path,
            RubPath::SteadyWhirl,
            "the isotropic case is fast"
        );
        forced.dynamics.axial_force_n = 1.0;
        assert!(TurningFrame::new(&forced).is_none());
        assert!(TurningFrame::isotropic(&forced).is_some());
        assert_ne!(
            crate::dynamics::plate_response(&forced).rub_path,
            RubPath::SteadyWhirl
        );
        for (i, j) in [(1, 1), (1, 2), (0, 1), (2, 0)] {
            let mut aniso = isotropic_plate(450.0);
            aniso.rub_solver = RubSolver::Auto;
            aniso.revolutions = 4;
            aniso.stiffness[(i, j)] += 1e-6 * aniso.stiffness.amax();
            assert!(TurningFrame::new(&aniso).is_none(), "K[{i}][{j}]");
            assert!(TurningFrame::isotropic(&aniso).is_none(), "K[{i}][{j}]");
            assert_ne!(
                crate::dynamics::plate_response(&aniso).rub_path,
                RubPath::SteadyWhirl
            );
            let mut aniso = isotropic_plate(450.0);
            aniso.damping[(i, j)] += 1e-6 * aniso.damping.amax();
            assert!(TurningFrame::new(&aniso).is_none(), "C[{i}][{j}]");
        }
        // Rounding-level asymmetry (1e-12 of the largest entry) is isotropic to 1e-9.
        let mut rounded = isotropic_plate(450.0);
        rounded.stiffness[(1, 1)] *= 1.0 + 1e-12;
        assert!(TurningFrame::new(&rounded).is_some());
    }

    #[test]
    fn simulate_always_simulates() {
        let mut p = aerated_plate(3000.0, 0.04);
        p.rub_solver = RubSolver::Simulate;
        p.revolutions = 4;
        assert_eq!(
            crate::dynamics::plate_response(&p).rub_path,
            RubPath::Simulated
        );
    }
}
