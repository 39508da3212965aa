//! Fluid forces on one friction plate from its two gaps, and the linearised stiffness and
//! damping at static equilibrium (docs/model.md §5.1).
//!
//! The circumference is cut into N_θ strips centred at θ_j = (j + ½)Δθ; each strip sees a
//! clearance that is linear in r (rigid plate) and is solved as an axisymmetric gap (§3–4) plus
//! the squeeze-and-wedge pressure (M2). Strips with bit-identical clearance profiles give
//! identical solutions, so solves are memoised per plate state: with the exactly symmetric
//! angle table below, the ±tilt, upper/lower and α/β perturbations share most of their solves.

use crate::film::{Clearance, FilmScratch, FilmSolution, FilmSolver, PressureDerivatives};
use nalgebra::Matrix3;
use std::collections::HashMap;
use std::f64::consts::{PI, TAU};

/// Generalised coordinates (z, α, β) or their rates.
pub type Dofs = [f64; 3];

/// sin(m·π/n) computed from the canonical angle in [0, π/2], so that angles related by the
/// symmetries of the circle give bit-identical values (and hence identical strip clearances).
fn sin_pi_fraction(m: i64, n: i64) -> f64 {
    let mut m = m.rem_euclid(2 * n);
    let mut sign = 1.0;
    if m >= n {
        m -= n;
        sign = -1.0;
    }
    if 2 * m > n {
        m = n - m;
    }
    sign * (m as f64 * PI / n as f64).sin()
}

/// (sin θ_j, cos θ_j) for θ_j = (j + ½)·2π/N_θ = (4j + 2)·π/(2N_θ).
pub fn strip_angles(strips: usize) -> Vec<(f64, f64)> {
    let n = 2 * strips as i64;
    (0..strips as i64)
        .map(|j| {
            (
                sin_pi_fraction(4 * j + 2, n),
                sin_pi_fraction(4 * j + 2 + strips as i64, n),
            )
        })
        .collect()
}

/// The two gaps of one plate at one speed, with a memo of strip solves.
pub struct PlateFluid<'a> {
    solver: FilmSolver<'a>,
    lower_clearance_m: f64,
    upper_clearance_m: f64,
    /// ω_m = (ω₁ + ω₂)/2, the wedge speed of (M2).
    mean_speed_rad_s: f64,
    angles: &'a [(f64, f64)],
    scratch: FilmScratch,
    memo: HashMap<(u64, u64), FilmSolution>,
    /// Solves without the squeeze problem (M2) ([`FilmSolver::solve_static`]).
    static_memo: HashMap<(u64, u64), FilmSolution>,
    derivative_memo: HashMap<(u64, u64), (FilmSolution, PressureDerivatives)>,
}

impl<'a> PlateFluid<'a> {
    pub fn new(
        solver: FilmSolver<'a>,
        lower_clearance_m: f64,
        upper_clearance_m: f64,
        angles: &'a [(f64, f64)],
    ) -> Self {
        let c = solver.conditions;
        Self {
            mean_speed_rad_s: 0.5 * (c.steel_speed_rad_s + c.plate_speed_rad_s),
            scratch: FilmScratch::for_grid(solver.grid),
            solver,
            lower_clearance_m,
            upper_clearance_m,
            angles,
            memo: HashMap::new(),
            static_memo: HashMap::new(),
            derivative_memo: HashMap::new(),
        }
    }

    /// The film of a gap with clearance `h`, memoised on its exact bits.
    pub fn film(&mut self, h: Clearance) -> FilmSolution {
        let key = (h.offset_m.to_bits(), h.slope.to_bits());
        if let Some(s) = self.memo.get(&key) {
            return *s;
        }
        let s = self.solver.solve(h, &mut self.scratch);
        self.memo.insert(key, s);
        s
    }

    /// The film of a gap with clearance `h` and the derivatives of its static pressure integrals
    /// ([`FilmSolver::solve_with_derivatives`]); the film joins the memo.
    fn film_with_derivatives(&mut self, h: Clearance) -> (FilmSolution, PressureDerivatives) {
        let key = (h.offset_m.to_bits(), h.slope.to_bits());
        if let Some(&(s, d)) = self.derivative_memo.get(&key) {
            return (s, d);
        }
        let (s, d) = self.solver.solve_with_derivatives(h, &mut self.scratch);
        self.memo.insert(key, s);
        self.derivative_memo.insert(key, (s, d));
        (s, d)
    }

    /// The static film of a gap with clearance `h` (its squeeze integrals are not computed and
    /// must not be used), memoised on its exact bits; a full solve already memoised serves.
    fn static_film(&mut self, h: Clearance) -> FilmSolution {
        let key = (h.offset_m.to_bits(), h.slope.to_bits());
        if let Some(s) = self.memo.get(&key).or_else(|| self.static_memo.get(&key)) {
            return *s;
        }
        let s = self.solver.solve_static(h, &mut self.scratch);
        self.static_memo.insert(key, s);
        s
    }

    /// F_z at the axisymmetric state (z, 0, 0) at rest (§5.1): Σ_j (p_s,l − p_s,u) integrals·Δθ,
    /// summed strip by strip exactly as [`Self::forces`] does (the dynamic pressure vanishes at
    /// rest), so that it is bit-identical to `forces([z, 0, 0], [0; 3])[0]`.
    fn axial_force_at_rest(&mut self, z: f64) -> f64 {
        let (lower, upper) = self.axisymmetric_gaps(z);
        let net = self.static_film(lower).pressure_force - self.static_film(upper).pressure_force;
        let d_theta = TAU / self.angles.len() as f64;
        (0..self.angles.len()).fold(0.0, |sum, _| sum + net * d_theta)
    }

    /// Lower and upper clearances of the axisymmetric state with axial displacement z.
    pub fn axisymmetric_gaps(&self, z: f64) -> (Clearance, Clearance) {
        (
            Clearance::uniform(self.lower_clearance_m + z),
            Clearance::uniform(self.upper_clearance_m - z),
        )
    }

    /// Force and moments (F_z, M_x, M_y) on the plate at state q with rates q̇ (§5.1):
    /// F_z = Σ_j ∫(p_l − p_u) r dr Δθ, M_x = Σ_j ∫(p_l − p_u) r sinθ_j r dr Δθ,
    /// M_y = −Σ_j ∫(p_l − p_u) r cosθ_j r dr Δθ, with p = p_s + p_d.
    pub fn forces(&mut self, q: Dofs, rate: Dofs) -> Dofs {
        let [z, alpha, beta] = q;
        let [z_dot, alpha_dot, beta_dot] = rate;
        let d_theta = TAU / self.angles.len() as f64;
        let mut out = [0.0; 3];
        for idx in 0..self.angles.len() {
            let (s, c) = self.angles[idx];
            // w = z + (α sinθ − β cosθ)·r; h_l = h_l0 + w, h_u = h_u0 − w.
            let tilt = alpha * s - beta * c;
            let lower = self.film(Clearance {
                offset_m: self.lower_clearance_m + z,
                slope: tilt,
            });
            let upper = self.film(Clearance {
                offset_m: self.upper_clearance_m - z,
                slope: -tilt,
            });
            // Source of (M2) for the lower gap: ∂w/∂t + ω_m ∂w/∂θ = c₀ + c₁ r; the upper gap
            // has the opposite source.
            let c0 = z_dot;
            let c1 =
                (alpha_dot * s - beta_dot * c) + self.mean_speed_rad_s * (alpha * c + beta * s);
            let (dyn_l_f, dyn_l_m) = lower.squeeze.combine(c0, c1);
            let (dyn_u_f, dyn_u_m) = upper.squeeze.combine(-c0, -c1);
            let net_force = (lower.pressure_force + dyn_l_f) - (upper.pressure_force + dyn_u_f);
            let net_moment = (lower.pressure_moment + dyn_l_m) - (upper.pressure_moment + dyn_u_m);
            out[0] += net_force * d_theta;
            out[1] += net_moment * s * d_theta;
            out[2] -= net_moment * c * d_theta;
        }
        out
    }

    /// Static equilibrium z_eq with zero tilt (§5.1): 0 for equal clearances, otherwise Newton
    /// on F_z(z) = 0 from z = 0, halving any step that would close a gap.
    pub fn equilibrium_z(&mut self, clearance_scale_m: f64) -> f64 {
        if self.lower_clearance_m == self.upper_clearance_m {
            return 0.0;
        }
        let step = 1e-3 * clearance_scale_m;
        let min_gap = 1e-6 * clearance_scale_m;
        let mut z = 0.0;
        for _ in 0..60 {
            let f = self.axial_force_at_rest(z);
            let k = -(self.axial_force_at_rest(z + step) - self.axial_force_at_rest(z - step))
                / (2.0 * step);
            if f == 0.0 || k == 0.0 || !k.is_finite() {
                break;
            }
            let mut dz = f / k;
            let closes = |z_new: f64| {
                self.lower_clearance_m + z_new <= min_gap
                    || self.upper_clearance_m - z_new <= min_gap
            };
            let mut halvings = 0;
            while closes(z + dz) && halvings < 60 {
                dz *= 0.5;
                halvings += 1;
            }
            z += dz;
            if dz.abs() < 1e-10 * clearance_scale_m {
                break;
            }
        }
        z
    }

    /// K_ij = −∂F_i/∂q_j and C_ij = −∂F_i/∂q̇_j at q_eq = (z_eq, 0, 0) (§5.1), from the two
    /// axisymmetric films alone.
    ///
    /// At zero tilt every strip of a gap has the same clearance, so strip j's forces depend on
    /// the state only through its own offset and its slope t_j = α·sinθ_j − β·cosθ_j (lower gap;
    /// −t_j upper), and the derivatives of its static pressure integrals P_F = ∫p_s·r dr,
    /// P_M = ∫p_s·r² dr with respect to offset and slope are those of one film for all strips.
    /// They come exactly (forward differentiation of the discrete solve,
    /// [`FilmSolver::solve_with_derivatives`]) from the equilibrium films themselves; the
    /// dynamic pressure is linear in the rates and in the wedge term ω_m·(α·cosθ_j + β·sinθ_j),
    /// so its part of K and all of C are exact from the squeeze integrals of the same films.
    /// With (A, B) the sums over both gaps of (∂P_F, ∂P_M) (subscript h offset, s slope) and
    /// (F₀, M₀, F₁, M₁) those of the squeeze integrals (uniform and linear source), strip j
    /// contributes Δθ times
    ///
    /// ```text
    /// ∂net_F/∂(z, α, β) = (A_h, A_s·s + ω_m·F₁·c, −A_s·c + ω_m·F₁·s)
    /// ∂net_M/∂(z, α, β) = (B_h, B_s·s + ω_m·M₁·c, −B_s·c + ω_m·M₁·s)
    /// ∂net_F/∂(ż, α̇, β̇) = (F₀, F₁·s, −F₁·c),   ∂net_M/∂(ż, α̇, β̇) = (M₀, M₁·s, −M₁·c)
    /// ```
    ///
    /// to the F_z row, s times the net moment's to M_x and −c times it to M_y (s, c = sin, cos θ_j).
    /// This is the limit of the strip-by-strip central differences
    /// ([`Self::stiffness_damping_by_differences`], the reference) as their steps go to zero; at
    /// the steps 10⁻³·h₀ and 10⁻³·h₀/r_o those differ from it by their truncation, and by a
    /// spike wherever a difference straddles a change of film state. Two full film solves (one
    /// for equal gaps) and a derivative pass replace about 40 full solves.
    pub fn stiffness_damping(&mut self, z_eq: f64) -> (Matrix3<f64>, Matrix3<f64>) {
        let (lower_gap, upper_gap) = self.axisymmetric_gaps(z_eq);
        let (lower, dl) = self.film_with_derivatives(lower_gap);
        let (upper, du) = self.film_with_derivatives(upper_gap);
        // The upper gap's offset and slope are −z and −t_j, and its pressure pushes down: both
        // signs cancel, so the two gaps add.
        let a_h = dl.force_offset + du.force_offset;
        let b_h = dl.moment_offset + du.moment_offset;
        let a_s = dl.force_slope + du.force_slope;
        let b_s = dl.moment_slope + du.moment_slope;
        let (ls, us) = (lower.squeeze, upper.squeeze);
        let f0 = ls.uniform_force + us.uniform_force;
        let m0 = ls.uniform_moment + us.uniform_moment;
        let f1 = ls.linear_force + us.linear_force;
        let m1 = ls.linear_moment + us.linear_moment;
        let w = self.mean_speed_rad_s;
        let d_theta = TAU / self.angles.len() as f64;
        let mut k = Matrix3::zeros();
        let mut c = Matrix3::zeros();
        for &(s, co) in self.angles {
            let force_q = [a_h, a_s * s + w * f1 * co, -a_s * co + w * f1 * s];
            let moment_q = [b_h, b_s * s + w * m1 * co, -b_s * co + w * m1 * s];
            let force_rate = [f0, f1 * s, -f1 * co];
            let moment_rate = [m0, m1 * s, -m1 * co];
            for j in 0..3 {
                k[(0, j)] -= force_q[j] * d_theta;
                k[(1, j)] -= moment_q[j] * s * d_theta;
                k[(2, j)] += moment_q[j] * co * d_theta;
                c[(0, j)] -= force_rate[j] * d_theta;
                c[(1, j)] -= moment_rate[j] * s * d_theta;
                c[(2, j)] += moment_rate[j] * co * d_theta;
            }
        }
        (k, c)
    }

    /// The reference of [`Self::stiffness_damping`]: K_ij = −∂F_i/∂q_j by central differences
    /// of the strip-wise forces (steps `relative_step`·h₀ in z and `relative_step`·h₀/r_o in
    /// tilt; 10⁻³ is what the engine used before) and C_ij = −∂F_i/∂q̇_j from unit-velocity
    /// squeeze solves, at q_eq = (z_eq, 0, 0) (§5.1).
    #[cfg(test)]
    pub(crate) fn stiffness_damping_by_differences(
        &mut self,
        z_eq: f64,
        clearance_scale_m: f64,
        outer_radius_m: f64,
        relative_step: f64,
    ) -> (Matrix3<f64>, Matrix3<f64>) {
        let steps = [
            relative_step * clearance_scale_m,
            relative_step * clearance_scale_m / outer_radius_m,
            relative_step * clearance_scale_m / outer_radius_m,
        ];
        let q_eq = [z_eq, 0.0, 0.0];
        let base = self.forces(q_eq, [0.0; 3]);
        let mut k = Matrix3::zeros();
        let mut c = Matrix3::zeros();
        for j in 0..3 {
            let (mut plus, mut minus) = (q_eq, q_eq);
            plus[j] += steps[j];
            minus[j] -= steps[j];
            let fp = self.forces(plus, [0.0; 3]);
            let fm = self.forces(minus, [0.0; 3]);
            let mut unit = [0.0; 3];
            unit[j] = 1.0;
            let fv = self.forces(q_eq, unit);
            for i in 0..3 {
                k[(i, j)] = -(fp[i] - fm[i]) / (2.0 * steps[j]);
                c[(i, j)] = -(fv[i] - base[i]);
            }
        }
        (k, c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::{FilmRegime, RadialGrid};

    const R_I: f64 = 0.070;
    const R_O: f64 = 0.100;
    const H: f64 = 0.2e-3;

    use crate::film::reference_conditions as conditions;

    /// The plate of the reference pack on `grid` at `rpm` with the given gaps.
    fn reference_plate<'a>(
        grid: &'a RadialGrid,
        rpm: f64,
        gaps: (f64, f64),
        angles: &'a [(f64, f64)],
    ) -> PlateFluid<'a> {
        PlateFluid::new(
            FilmSolver {
                grid,
                conditions: conditions(rpm),
            },
            gaps.0,
            gaps.1,
            angles,
        )
    }

    #[test]
    fn strip_angles_are_exact_and_symmetric() {
        for n in [4usize, 12, 36, 37] {
            let a = strip_angles(n);
            for (j, &(s, c)) in a.iter().enumerate() {
                let theta = (j as f64 + 0.5) * TAU / n as f64;
                assert!((s - theta.sin()).abs() < 1e-15 && (c - theta.cos()).abs() < 1e-15);
            }
        }
        let a = strip_angles(36);
        assert_eq!(a[0].0, -a[18].0);
        assert_eq!(a[0].0, a[17].0);
        assert_eq!(a[0].1, a[9].0);
    }

    #[test]
    fn smooth_full_film_damping_matches_the_annulus_formula() {
        let grid = RadialGrid::new(R_I, R_O, 201, None);
        let c = conditions(300.0);
        let angles = strip_angles(36);
        let mut plate = reference_plate(&grid, 300.0, (H, H), &angles);
        let (_, damping) = plate.stiffness_damping(0.0);
        let mu = c.viscosity_pa_s;
        let a2 = R_O * R_O - R_I * R_I;
        let per_gap = 3.0 * PI * mu / (2.0 * H.powi(3))
            * (R_O.powi(4) - R_I.powi(4) - a2 * a2 / (R_O / R_I).ln());
        let czz = damping[(0, 0)];
        assert!(
            (czz / (2.0 * per_gap) - 1.0).abs() < 0.01,
            "{czz} vs {}",
            2.0 * per_gap
        );
    }

    #[test]
    fn wedge_gives_cross_coupled_tilt_stiffness() {
        let groove =
            crate::groove::GrooveShape::new(&crate::design::Grooves::radial(), R_I, R_O).unwrap();
        for (grid, rpm) in [
            (RadialGrid::new(R_I, R_O, 201, None), 300.0),
            (RadialGrid::new(R_I, R_O, 201, Some(groove)), 900.0),
        ] {
            let c = conditions(rpm);
            let angles = strip_angles(36);
            let mut plate = reference_plate(&grid, rpm, (H, H), &angles);
            let (k, damping) = plate.stiffness_damping(0.0);
            let omega_m = 0.5 * c.plate_speed_rad_s;
            let expected = omega_m * damping[(1, 1)];
            assert!(
                (k[(1, 2)] / expected - 1.0).abs() < 0.01,
                "K_ab {} vs {}",
                k[(1, 2)],
                expected
            );
            assert!(
                (k[(2, 1)] / -expected - 1.0).abs() < 0.01,
                "K_ba {} vs {}",
                k[(2, 1)],
                -expected
            );
            // Axisymmetry: equal direct tilt terms, no z–tilt coupling.
            let scale = k.abs().max();
            assert!((k[(1, 1)] - k[(2, 2)]).abs() <= 1e-9 * scale, "{k}");
            assert!(
                k[(0, 1)].abs() <= 1e-9 * scale && k[(1, 0)].abs() <= 1e-9 * scale,
                "{k}"
            );
        }
    }

    /// The exact K and C (one film's derivatives, §5.1) against the strip-by-strip central
    /// differences, in every film state and with unequal clearances, away from a change of film
    /// state. C is exact in both (linear in the rates): equal to rounding. K: with steps of
    /// 10⁻⁵ (relative) the differences' truncation is (step²/6)·|f‴/f′| ~ 10⁻¹⁰·20/6 for a
    /// pressure that scales like h⁻³, and their rounding and the rupture root's tolerance
    /// (10⁻⁹·r_o, amplified by 1/step) stay below 10⁻⁷ (what the film-level test of
    /// `pressure_derivatives_equal_central_differences` measures, ≤ 4·10⁻⁸): asserted 10⁻⁶ of
    /// the matrix's largest entry. At the engine's former steps (10⁻³) the truncation is that
    /// of the difference itself: 20/6·10⁻⁶ ≈ 3.3·10⁻⁶ where the film follows h⁻³ (the full and
    /// the aerated films, where the wedge term of the ± films' squeeze integrals errs alike),
    /// more in a ruptured film, whose r_e moves fast with h; reported, bounded by 10⁻³.
    #[test]
    fn exact_stiffness_and_damping_equal_the_strip_differences() {
        let groove =
            crate::groove::GrooveShape::new(&crate::design::Grooves::radial(), R_I, R_O).unwrap();
        let grooved = RadialGrid::new(R_I, R_O, 201, Some(groove));
        let smooth = RadialGrid::new(R_I, R_O, 201, None);
        let angles = strip_angles(36);
        let mut regimes = Vec::new();
        for (grid, rpm, gaps) in [
            (&smooth, 300.0, (H, H)),
            (&smooth, 1400.0, (H, H)),
            (&smooth, 1500.0, (H, H)),
            (&smooth, 1600.0, (H, H)),
            (&smooth, 2500.0, (H, H)),
            (&grooved, 400.0, (H, H)),
            (&grooved, 622.0, (H, H)),
            (&grooved, 900.0, (H, H)),
            (&grooved, 5000.0, (H, H)),
            (&grooved, 900.0, (0.15e-3, 0.25e-3)),
            (&smooth, 500.0, (0.15e-3, 0.25e-3)),
        ] {
            let mut plate = reference_plate(grid, rpm, gaps, &angles);
            let z_eq = plate.equilibrium_z(H);
            let (k, c) = plate.stiffness_damping(z_eq);
            let (lower, upper) = plate.axisymmetric_gaps(z_eq);
            regimes.push((plate.film(lower).regime, plate.film(upper).regime));
            for (relative_step, k_bound) in [(1e-5, 1e-6), (1e-3, 1e-3)] {
                let (k_ref, c_ref) =
                    plate.stiffness_damping_by_differences(z_eq, H, R_O, relative_step);
                let k_rel = (k - k_ref).abs().max() / k_ref.abs().max();
                let c_rel = (c - c_ref).abs().max() / c_ref.abs().max();
                println!(
                    "{rpm} rpm {gaps:?} {:?}, step {relative_step:e}: |ΔK|/max {k_rel:.2e}, \
                     |ΔC|/max {c_rel:.2e}",
                    regimes.last()
                );
                assert!(k_rel <= k_bound, "{rpm} rpm {gaps:?}: K {k} vs {k_ref}");
                assert!(c_rel <= 1e-12, "{rpm} rpm {gaps:?}: C {c} vs {c_ref}");
            }
        }
        for regime in [FilmRegime::Full, FilmRegime::Ruptured, FilmRegime::Aerated] {
            assert!(
                regimes.iter().any(|&(l, u)| l == regime || u == regime),
                "no case in {regime:?}: {regimes:?}"
            );
        }
    }

    #[test]
    fn full_film_axial_stiffness_restores() {
        let grid = RadialGrid::new(R_I, R_O, 201, None);
        let angles = strip_angles(36);
        let mut plate = reference_plate(&grid, 300.0, (H, H), &angles);
        let (k, _) = plate.stiffness_damping(0.0);
        assert!(k[(0, 0)] > 0.0);
    }

    #[test]
    fn unequal_clearances_find_a_force_free_equilibrium() {
        let grid = RadialGrid::new(R_I, R_O, 201, None);
        let angles = strip_angles(12);
        let mut plate = reference_plate(&grid, 500.0, (0.15e-3, 0.25e-3), &angles);
        let z = plate.equilibrium_z(H);
        assert!(z > 0.0 && z < 0.1e-3, "z_eq = {z}");
        let f = plate.forces([z, 0.0, 0.0], [0.0; 3])[0];
        let f0 = plate.forces([0.0, 0.0, 0.0], [0.0; 3])[0];
        assert!(f.abs() < 1e-6 * f0.abs(), "{f} vs {f0}");
    }
}
