//! Narrow-groove averaged gap flow, rupture radius and viscous torque of one gap
//! (docs/model.md §3–§4, paper §2.1).
//!
//! A gap is an axisymmetric averaged film on a uniform radial grid. The clearance may vary
//! linearly with radius (a tilted plate seen by one circumferential strip, §5.1):
//! h(r) = offset + slope·r.

use crate::groove::{GrooveLocal, GrooveShape};
use crate::numerics::roots::brent;
use crate::squeeze::{self, SqueezeIntegrals, SqueezeScratch};
use std::f64::consts::TAU;

/// Everything about the oil and the speeds that a film solve needs (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilmConditions {
    pub viscosity_pa_s: f64,
    pub density_kg_m3: f64,
    pub air_viscosity_pa_s: f64,
    /// 2σ·cos θ_c, so that the meniscus pressure is p_σ = −this / h (§4, paper Eq. 8).
    pub meniscus_coefficient_n_m: f64,
    /// ω₁, steel plates.
    pub steel_speed_rad_s: f64,
    /// ω₂, friction plate.
    pub plate_speed_rad_s: f64,
    /// Q, supply flow of this gap per 2π of circumference (§0).
    pub flow_m3_s: f64,
    /// c_pump (§3).
    pub pump_coefficient: f64,
}

impl FilmConditions {
    /// A = 3ω₁² + 4ω₁ω₂ + 3ω₂², the centrifugal inertia of the Couette profile (§3).
    fn inertia(&self) -> f64 {
        let (w1, w2) = (self.steel_speed_rad_s, self.plate_speed_rad_s);
        3.0 * w1 * w1 + 4.0 * w1 * w2 + 3.0 * w2 * w2
    }

    /// |Δω| = |ω₂ − ω₁|.
    pub fn slip_rad_s(&self) -> f64 {
        (self.plate_speed_rad_s - self.steel_speed_rad_s).abs()
    }
}

/// A clearance that varies linearly with radius: h(r) = offset + slope·r.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    pub offset_m: f64,
    pub slope: f64,
}

impl Clearance {
    pub fn uniform(h: f64) -> Self {
        Self {
            offset_m: h,
            slope: 0.0,
        }
    }

    pub fn at(&self, r: f64) -> f64 {
        self.offset_m + self.slope * r
    }
}

/// The radial grid of a design with the groove fields at its nodes, computed once per design
/// (they do not depend on the clearance or the speed).
#[derive(Debug, Clone)]
pub struct RadialGrid {
    r: Vec<f64>,
    dr: f64,
    nodes: Vec<GrooveLocal>,
    groove: Option<GrooveShape>,
}

impl RadialGrid {
    /// `n ≥ 3` uniform nodes on [r_i, r_o].
    pub fn new(r_i: f64, r_o: f64, n: usize, groove: Option<GrooveShape>) -> Self {
        let dr = (r_o - r_i) / (n - 1) as f64;
        let r: Vec<f64> = (0..n)
            .map(|j| if j == n - 1 { r_o } else { r_i + j as f64 * dr })
            .collect();
        let nodes = r
            .iter()
            .map(|&x| local_groove(groove.as_ref(), x))
            .collect();
        Self {
            r,
            dr,
            nodes,
            groove,
        }
    }

    pub fn radii(&self) -> &[f64] {
        &self.r
    }

    pub fn groove(&self) -> Option<&GrooveShape> {
        self.groove.as_ref()
    }

    fn depth(&self) -> f64 {
        self.groove.as_ref().map_or(0.0, |g| g.depth_m)
    }
}

fn local_groove(groove: Option<&GrooveShape>, r: f64) -> GrooveLocal {
    groove.map_or(GrooveLocal::LAND, |g| g.local(r))
}

/// Which part of §4 applies to the gap.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilmRegime {
    /// Q ≥ Q_r(r_o): the film is full up to the outer rim.
    Full,
    /// The film ruptures at r_i < r_e < r_o.
    Ruptured,
    /// No root of Q_r = Q: the whole gap is two-phase (r_e = r_i).
    Aerated,
}

/// The solved film of one gap (docs/model.md §4), with the pressure integrals that §5.1 needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilmSolution {
    pub regime: FilmRegime,
    pub rupture_radius_m: f64,
    pub inlet_pressure_pa: f64,
    /// φ_air at r_o (0 in full film).
    pub air_fraction_outer: f64,
    /// ∫[r_i, r_e] 2πμ|Δω| r³⟨1/h⟩ dr.
    pub torque_film_nm: f64,
    /// ∫[r_e, r_o] 2πμ_mix|Δω| r³⟨1/h⟩ dr.
    pub torque_two_phase_nm: f64,
    /// ∫ p_s·r dr over [r_i, r_e] (the static pressure, zero gauge beyond r_e).
    pub pressure_force: f64,
    /// ∫ p_s·r² dr over [r_i, r_e].
    pub pressure_moment: f64,
    /// Unit solutions of (M2) with the local viscosity of this film.
    pub squeeze: SqueezeIntegrals,
}

impl FilmSolution {
    pub fn torque_nm(&self) -> f64 {
        self.torque_film_nm + self.torque_two_phase_nm
    }
}

/// Averaged film properties at one radius (§3).
#[derive(Debug, Clone, Copy)]
struct Local {
    /// k_r = a∥cos²β + a⊥sin²β with the oil viscosity.
    conductance: f64,
    /// dP₀/dr = ρAr/10 + c_pump·U·sinβ·cosβ·ΔH/(2k_r).
    source: f64,
    /// dR/dr = 1/(2πr·k_r).
    resistance: f64,
    /// ⟨1/h⟩ = (1−γ)/h₁ + γ/h₂.
    shear: f64,
}

/// The part of a node's averaged properties that does not depend on the speeds (§3).
#[derive(Debug, Clone, Copy)]
struct NodeGeometry {
    conductance: f64,
    /// 1/k_r.
    inv_conductance: f64,
    resistance: f64,
    shear: f64,
    /// h̄ − ⟨1/h²⟩/⟨1/h³⟩, the film factor of the pumping term.
    pumping_film: f64,
    sin_b: f64,
    cos_b: f64,
}

/// A gap's speed-independent node properties ([`FilmSolver::gap_nodes`]).
#[derive(Debug, Clone)]
pub struct GapNodes {
    clearance: Clearance,
    viscosity_pa_s: f64,
    nodes: Vec<NodeGeometry>,
}

/// Reusable buffers for film solves: one per worker thread, never per radial node.
#[derive(Debug, Default, Clone)]
pub struct FilmScratch {
    source: Vec<f64>,
    resistance: Vec<f64>,
    p0: Vec<f64>,
    big_r: Vec<f64>,
    shear: Vec<f64>,
    conductance: Vec<f64>,
    squeeze: SqueezeScratch,
    d_source: Vec<f64>,
    d_resistance: Vec<f64>,
    d_p0: Vec<f64>,
    d_big_r: Vec<f64>,
}

impl FilmScratch {
    /// Buffers for solves on `grid`, allocated once: a fresh default scratch grows every buffer
    /// node by node in its first solve, which was about 5 % of a direct optimisation (a plate's
    /// K and C solve in a scratch of their own at every speed).
    pub fn for_grid(grid: &RadialGrid) -> Self {
        let n = grid.r.len();
        let buffer = || Vec::with_capacity(n);
        Self {
            source: buffer(),
            resistance: buffer(),
            p0: buffer(),
            big_r: buffer(),
            shear: buffer(),
            conductance: buffer(),
            squeeze: SqueezeScratch::for_nodes(n),
            d_source: buffer(),
            d_resistance: buffer(),
            d_p0: buffer(),
            d_big_r: buffer(),
        }
    }
}

/// Derivatives of a film's static pressure integrals ∫p_s·r dr and ∫p_s·r² dr with respect to
/// the offset and the slope of its clearance h(r) = offset + slope·r (docs/model.md §5.1).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PressureDerivatives {
    pub force_offset: f64,
    pub force_slope: f64,
    pub moment_offset: f64,
    pub moment_slope: f64,
}

/// Solves one gap (docs/model.md §3–§4) and the unit squeeze problems (§5.1) for it.
pub struct FilmSolver<'a> {
    pub grid: &'a RadialGrid,
    pub conditions: FilmConditions,
}

impl FilmSolver<'_> {
    /// Local averaged properties at radius r with land clearance h (docs/model.md §3).
    fn local(&self, r: f64, h: f64, g: GrooveLocal) -> Local {
        self.local_at_speed(r, &self.geometry(r, h, g))
    }

    /// The part of [`Self::local`] that does not depend on the speeds (docs/model.md §3). Written
    /// with the reciprocals 1/h₁, 1/h₂ and 1/k_r, so that a node costs four divisions.
    fn geometry(&self, r: f64, h: f64, g: GrooveLocal) -> NodeGeometry {
        let mu = self.conditions.viscosity_pa_s;
        let gamma = g.fraction;
        let land = 1.0 - gamma;
        let h1 = h;
        let h2 = h + self.grid.depth();
        let (inv1, inv2) = (1.0 / h1, 1.0 / h2);
        let (inv1_sq, inv2_sq) = (inv1 * inv1, inv2 * inv2);
        let (inv1_cu, inv2_cu) = (inv1_sq * inv1, inv2_sq * inv2);
        // a = h³/(12μ): a∥ = (1−γ)a₁ + γa₂, a⊥ = 1/((1−γ)/a₁ + γ/a₂).
        let parallel = (land * h1 * h1 * h1 + gamma * h2 * h2 * h2) / (12.0 * mu);
        let inv3 = land * inv1_cu + gamma * inv2_cu;
        let series = 1.0 / (12.0 * mu * inv3);
        let (sin_b, cos_b) = (g.sin_beta, g.cos_beta);
        let conductance = parallel * cos_b * cos_b + series * sin_b * sin_b;
        let inv_conductance = 1.0 / conductance;
        let mean_h = land * h1 + gamma * h2;
        let inv2_mean = land * inv1_sq + gamma * inv2_sq;
        NodeGeometry {
            conductance,
            inv_conductance,
            resistance: inv_conductance / (TAU * r),
            shear: land * inv1 + gamma * inv2,
            pumping_film: mean_h - inv2_mean / inv3,
            sin_b,
            cos_b,
        }
    }

    /// [`Self::local`] from its speed-independent part: the source dP₀/dr at this solver's
    /// speeds (docs/model.md §3).
    fn local_at_speed(&self, r: f64, geometry: &NodeGeometry) -> Local {
        let c = &self.conditions;
        let NodeGeometry {
            conductance,
            inv_conductance,
            resistance,
            shear,
            pumping_film,
            sin_b,
            cos_b,
        } = *geometry;
        let u = (c.steel_speed_rad_s - c.plate_speed_rad_s) * r;
        let source = c.density_kg_m3 * c.inertia() * r / 10.0
            + 0.5 * c.pump_coefficient * u * sin_b * cos_b * pumping_film * inv_conductance;
        Local {
            conductance,
            source,
            resistance,
            shear,
        }
    }

    /// The speed-independent node properties of the gap with clearance `h`, for solving it at
    /// many speeds with [`Self::solve_static_gap`] (the T_s scan of docs/model.md §6).
    pub fn gap_nodes(&self, h: Clearance) -> GapNodes {
        GapNodes {
            clearance: h,
            viscosity_pa_s: self.conditions.viscosity_pa_s,
            nodes: self
                .grid
                .r
                .iter()
                .zip(&self.grid.nodes)
                .map(|(&r, &g)| self.geometry(r, h.at(r), g))
                .collect(),
        }
    }

    /// [`Self::solve_static`] of the gap of `gap` (made by [`Self::gap_nodes`] on the same grid
    /// and oil, at any speeds): the same solution bit for bit, without recomputing the nodes'
    /// speed-independent properties, most of a static solve.
    pub fn solve_static_gap(&self, gap: &GapNodes, scratch: &mut FilmScratch) -> FilmSolution {
        debug_assert_eq!(gap.nodes.len(), self.grid.r.len());
        debug_assert_eq!(gap.viscosity_pa_s, self.conditions.viscosity_pa_s);
        self.solve_inner(gap.clearance, scratch, false, Some(&gap.nodes))
            .0
    }

    /// Meniscus pressure p_σ = −2σcos θ_c / h at the interface (§4, paper Eq. 8).
    fn meniscus_pressure(&self, h: f64) -> f64 {
        -self.conditions.meniscus_coefficient_n_m / h
    }

    /// Solves the gap with clearance `h` (docs/model.md §4), with the unit squeeze solutions of
    /// (M2) (§5.1).
    pub fn solve(&self, h: Clearance, scratch: &mut FilmScratch) -> FilmSolution {
        self.solve_with(h, scratch, true)
    }

    /// [`Self::solve`] without the squeeze problem (M2): everything but
    /// [`FilmSolution::squeeze`] (left zero) is the same, bit for bit. For the solves whose
    /// dynamic pressure is never used (the static pressure differences of K and the equilibrium
    /// Newton, §5.1), where (M2) is about 40 % of a solve.
    pub fn solve_static(&self, h: Clearance, scratch: &mut FilmScratch) -> FilmSolution {
        self.solve_with(h, scratch, false)
    }

    fn solve_with(
        &self,
        h: Clearance,
        scratch: &mut FilmScratch,
        with_squeeze: bool,
    ) -> FilmSolution {
        self.solve_inner(h, scratch, with_squeeze, None).0
    }

    /// The solve, and the node below r_e (the cell that r_e splits); with `nodes` the nodes'
    /// speed-independent properties are taken from there ([`Self::gap_nodes`] of `h`).
    fn solve_inner(
        &self,
        h: Clearance,
        scratch: &mut FilmScratch,
        with_squeeze: bool,
        nodes: Option<&[NodeGeometry]>,
    ) -> (FilmSolution, usize) {
        let r = &self.grid.r;
        let n = r.len();
        let dr = self.grid.dr;
        let c = self.conditions;
        let q = c.flow_m3_s;
        let mu = c.viscosity_pa_s;
        let slip = c.slip_rad_s();

        let FilmScratch {
            source,
            resistance,
            p0,
            big_r,
            shear,
            conductance,
            squeeze,
            ..
        } = scratch;
        for buf in [
            &mut *source,
            &mut *resistance,
            &mut *p0,
            &mut *big_r,
            &mut *shear,
            &mut *conductance,
        ] {
            buf.clear();
        }
        for (j, (&rj, &groove)) in r.iter().zip(&self.grid.nodes).enumerate() {
            let local = match nodes {
                Some(nodes) => self.local_at_speed(rj, &nodes[j]),
                None => self.local(rj, h.at(rj), groove),
            };
            source.push(local.source);
            resistance.push(local.resistance);
            shear.push(local.shear);
            conductance.push(local.conductance);
        }
        // Cumulative trapezoid sums P₀(r_j), R(r_j) from r_i (§3).
        p0.push(0.0);
        big_r.push(0.0);
        for j in 1..n {
            p0.push(p0[j - 1] + 0.5 * (source[j - 1] + source[j]) * dr);
            big_r.push(big_r[j - 1] + 0.5 * (resistance[j - 1] + resistance[j]) * dr);
        }
        // Q_r(r) = (P₀(r) − p_σ)/R(r) (§4, paper Eq. 14); +∞ at r_i.
        let required = |j: usize| -> f64 {
            if j == 0 {
                f64::INFINITY
            } else {
                (p0[j] - self.meniscus_pressure(h.at(r[j]))) / big_r[j]
            }
        };
        // P₀, R and the local properties between nodes: the cumulative sum to node j plus
        // one trapezoid from r_j to x with the integrand evaluated at x itself (§4).
        let between = |j: usize, x: f64| -> (f64, f64, Local) {
            let g = local_groove(self.grid.groove.as_ref(), x);
            let local = self.local(x, h.at(x), g);
            let w = x - r[j];
            (
                p0[j] + 0.5 * (source[j] + local.source) * w,
                big_r[j] + 0.5 * (resistance[j] + local.resistance) * w,
                local,
            )
        };

        let outer_required = required(n - 1);
        // (regime, node below r_e, r_e, inlet pressure)
        let (regime, cell, r_e, p_in) = if q >= outer_required {
            let p_in = q * big_r[n - 1] - p0[n - 1] + self.meniscus_pressure(h.at(r[n - 1]));
            (FilmRegime::Full, n - 2, r[n - 1], p_in)
        } else {
            // The stable root: the largest r < r_o where Q_r rises through Q. Scan down from
            // the rim for the first node with Q_r ≤ Q, then Brent inside that cell.
            match (1..n - 1).rev().find(|&j| required(j) - q <= 0.0) {
                Some(j) => {
                    let f = |x: f64| {
                        let (p, big, _) = between(j, x);
                        (p - self.meniscus_pressure(h.at(x))) / big - q
                    };
                    let root = brent(f, r[j], r[j + 1], 1e-9 * r[j + 1]);
                    (FilmRegime::Ruptured, j, root, 0.0)
                }
                None => (FilmRegime::Aerated, 0, r[0], 0.0),
            }
        };

        // Air fraction φ_air = 1 − Q/Q_r, clipped to [0, 1] (§4, paper Eq. 15), and the
        // mixed viscosity μ_mix = φ·μ_air + (1−φ)·μ (paper Eq. 13).
        let air = |required: f64| (1.0 - q / required).clamp(0.0, 1.0);
        let mixed = |phi: f64| phi * c.air_viscosity_pa_s + (1.0 - phi) * mu;
        let air_fraction_outer = if regime == FilmRegime::Full {
            0.0
        } else {
            air(outer_required)
        };

        // Viscous torque (paper Eqs. 12, 16), trapezoid with the cell containing r_e split.
        let torque_density =
            |x: f64, viscosity: f64, shear: f64| TAU * viscosity * slip * x * x * x * shear;
        let (_, _, at_e) = between(cell, r_e);
        // At r_e the film is just full (φ = 0) except when fully aerated, where Q_r(r_i) = ∞.
        let mu_at_e = if regime == FilmRegime::Aerated {
            mixed(1.0)
        } else {
            mu
        };
        let film_e = torque_density(r_e, mu, at_e.shear);
        let mixed_e = torque_density(r_e, mu_at_e, at_e.shear);
        let static_pressure = |j: usize| p_in + p0[j] - q * big_r[j];
        // Nodes inside the full film carry μ; beyond r_e they carry μ_mix (and so does the
        // conductance that (M2) uses, §5.1). At r_i itself Q_r = ∞, so φ_air = 1 there.
        let in_film = |j: usize| match regime {
            FilmRegime::Full => true,
            FilmRegime::Ruptured => j <= cell,
            FilmRegime::Aerated => false,
        };
        let mut torque_film = 0.0;
        let mut torque_two_phase = 0.0;
        let mut pressure_force = 0.0;
        let mut pressure_moment = 0.0;
        for j in 0..n {
            let local_mu = if in_film(j) {
                mu
            } else {
                mixed(air(required(j)))
            };
            conductance[j] *= mu / local_mu;
            // Reuse `shear` to hold the torque density of node j with its local viscosity.
            shear[j] = torque_density(r[j], local_mu, shear[j]);
        }
        // Whole cells below the split cell are full film; whole cells above are two-phase.
        for j in 0..cell {
            if regime == FilmRegime::Aerated {
                break;
            }
            torque_film += 0.5 * (shear[j] + shear[j + 1]) * dr;
            let (pa, pb) = (static_pressure(j), static_pressure(j + 1));
            pressure_force += 0.5 * (pa * r[j] + pb * r[j + 1]) * dr;
            pressure_moment += 0.5 * (pa * r[j] * r[j] + pb * r[j + 1] * r[j + 1]) * dr;
        }
        if regime != FilmRegime::Full {
            for j in cell + 1..n - 1 {
                torque_two_phase += 0.5 * (shear[j] + shear[j + 1]) * dr;
            }
        }
        // The split cell [r_cell, r_e] ∪ [r_e, r_cell+1].
        if regime != FilmRegime::Aerated {
            let w = r_e - r[cell];
            torque_film += 0.5 * (shear[cell] + film_e) * w;
            let pa = static_pressure(cell);
            let pe = if regime == FilmRegime::Full {
                static_pressure(n - 1)
            } else {
                self.meniscus_pressure(h.at(r_e))
            };
            pressure_force += 0.5 * (pa * r[cell] + pe * r_e) * w;
            pressure_moment += 0.5 * (pa * r[cell] * r[cell] + pe * r_e * r_e) * w;
        }
        if regime != FilmRegime::Full {
            let next = cell + 1;
            torque_two_phase += 0.5 * (mixed_e + shear[next]) * (r[next] - r_e);
        }
        let squeeze = if with_squeeze {
            squeeze::unit_solutions(r, conductance, squeeze)
        } else {
            SqueezeIntegrals::default()
        };
        let solution = FilmSolution {
            regime,
            rupture_radius_m: r_e,
            inlet_pressure_pa: p_in,
            air_fraction_outer,
            torque_film_nm: torque_film,
            torque_two_phase_nm: torque_two_phase,
            pressure_force,
            pressure_moment,
            squeeze,
        };
        (solution, cell)
    }

    /// ∂(dP₀/dr)/∂h and ∂(dR/dr)/∂h at radius r with land clearance h: the derivatives of
    /// [`Self::local`]'s source and resistance with respect to the clearance (both h₁ = h and
    /// h₂ = h + depth move with it), term by term (docs/model.md §3).
    fn local_clearance_derivative(&self, r: f64, h: f64, g: GrooveLocal) -> (f64, f64) {
        let c = &self.conditions;
        let mu = c.viscosity_pa_s;
        let gamma = g.fraction;
        let land = 1.0 - gamma;
        let h1 = h;
        let h2 = h + self.grid.depth();
        let (inv1, inv2) = (1.0 / h1, 1.0 / h2);
        let (inv1_sq, inv2_sq) = (inv1 * inv1, inv2 * inv2);
        let (inv1_cu, inv2_cu) = (inv1_sq * inv1, inv2_sq * inv2);
        let parallel = (land * h1 * h1 * h1 + gamma * h2 * h2 * h2) / (12.0 * mu);
        let d_parallel = 3.0 * (land * h1 * h1 + gamma * h2 * h2) / (12.0 * mu);
        let inv3 = land * inv1_cu + gamma * inv2_cu;
        let d_inv3 = -3.0 * (land * inv1_cu * inv1 + gamma * inv2_cu * inv2);
        let series = 1.0 / (12.0 * mu * inv3);
        let d_series = -series * d_inv3 / inv3;
        let (sin_b, cos_b) = (g.sin_beta, g.cos_beta);
        let conductance = parallel * cos_b * cos_b + series * sin_b * sin_b;
        let d_conductance = d_parallel * cos_b * cos_b + d_series * sin_b * sin_b;
        let inv_conductance = 1.0 / conductance;
        let d_inv_conductance = -d_conductance * inv_conductance * inv_conductance;
        let mean_h = land * h1 + gamma * h2;
        let d_mean_h = land + gamma;
        let inv2_mean = land * inv1_sq + gamma * inv2_sq;
        let d_inv2_mean = -2.0 * (land * inv1_cu + gamma * inv2_cu);
        let pumping_film = mean_h - inv2_mean / inv3;
        let d_pumping_film = d_mean_h - (d_inv2_mean * inv3 - inv2_mean * d_inv3) / (inv3 * inv3);
        let u = (c.steel_speed_rad_s - c.plate_speed_rad_s) * r;
        let d_source = 0.5
            * c.pump_coefficient
            * u
            * sin_b
            * cos_b
            * (d_pumping_film * inv_conductance + pumping_film * d_inv_conductance);
        (d_source, d_inv_conductance / (TAU * r))
    }

    /// [`Self::solve`] and the exact derivatives of its static pressure integrals
    /// [`FilmSolution::pressure_force`] and [`FilmSolution::pressure_moment`] with respect to the
    /// clearance's offset and slope (docs/model.md §5.1, stiffness), by forward differentiation
    /// of the discrete solve: the cumulative sums P₀ and R node by node, the inlet pressure of a
    /// full film, and in a ruptured film the rupture radius by the implicit function theorem on
    /// its balance Q_r(r_e) = Q (dr_e = −∂_θf/∂_xf, with ∂_xf a central difference inside the
    /// cell, where f is smooth). The film state and the cell of r_e are held: this is the
    /// derivative of the state the film is in (an aerated film's static pressure is zero, and so
    /// are its derivatives).
    pub fn solve_with_derivatives(
        &self,
        h: Clearance,
        scratch: &mut FilmScratch,
    ) -> (FilmSolution, PressureDerivatives) {
        let (solution, cell) = self.solve_inner(h, scratch, true, None);
        let mut out = PressureDerivatives::default();
        if solution.regime == FilmRegime::Aerated {
            return (solution, out);
        }
        let r = &self.grid.r;
        let n = r.len();
        let dr = self.grid.dr;
        let q = self.conditions.flow_m3_s;
        let sigma = self.conditions.meniscus_coefficient_n_m;
        // ∂p_σ/∂h = 2σcos θ_c / h².
        let d_meniscus = |x: f64| sigma / (h.at(x) * h.at(x));
        let FilmScratch {
            source,
            resistance,
            p0,
            big_r,
            d_source,
            d_resistance,
            d_p0,
            d_big_r,
            ..
        } = scratch;
        d_source.clear();
        d_resistance.clear();
        for (&rj, &groove) in r.iter().zip(&self.grid.nodes) {
            let (ds, dres) = self.local_clearance_derivative(rj, h.at(rj), groove);
            d_source.push(ds);
            d_resistance.push(dres);
        }
        // ∂h(r)/∂offset = 1, ∂h(r)/∂slope = r.
        let lever = |param: usize, x: f64| if param == 0 { 1.0 } else { x };
        let r_e = solution.rupture_radius_m;
        for param in 0..2 {
            d_p0.clear();
            d_big_r.clear();
            d_p0.push(0.0);
            d_big_r.push(0.0);
            for j in 1..n {
                let (ea, eb) = (lever(param, r[j - 1]), lever(param, r[j]));
                d_p0.push(d_p0[j - 1] + 0.5 * (d_source[j - 1] * ea + d_source[j] * eb) * dr);
                d_big_r.push(
                    d_big_r[j - 1] + 0.5 * (d_resistance[j - 1] * ea + d_resistance[j] * eb) * dr,
                );
            }
            let (d_p_in, d_r_e, d_pe) = if solution.regime == FilmRegime::Full {
                // p_in = Q·R(r_o) − P₀(r_o) + p_σ(h(r_o)).
                let d_p_in = q * d_big_r[n - 1] - d_p0[n - 1]
                    + d_meniscus(r[n - 1]) * lever(param, r[n - 1]);
                (d_p_in, 0.0, d_p_in + d_p0[n - 1] - q * d_big_r[n - 1])
            } else {
                // f(x) = (P(x) − p_σ(h(x)))/R(x) − Q with P, R one trapezoid beyond node j.
                let j = cell;
                let g = local_groove(self.grid.groove.as_ref(), r_e);
                let between = |x: f64| {
                    let local = self.local(x, h.at(x), local_groove(self.grid.groove.as_ref(), x));
                    let w = x - r[j];
                    (
                        p0[j] + 0.5 * (source[j] + local.source) * w,
                        big_r[j] + 0.5 * (resistance[j] + local.resistance) * w,
                    )
                };
                let f = |x: f64| {
                    let (p, big) = between(x);
                    (p + sigma / h.at(x)) / big
                };
                let w = r_e - r[j];
                let (p, big) = between(r_e);
                let (ds_e, dres_e) = self.local_clearance_derivative(r_e, h.at(r_e), g);
                let e_e = lever(param, r_e);
                let d_p = d_p0[j] + 0.5 * (d_source[j] * lever(param, r[j]) + ds_e * e_e) * w;
                let d_big =
                    d_big_r[j] + 0.5 * (d_resistance[j] * lever(param, r[j]) + dres_e * e_e) * w;
                // p_σ = −2σcos θ_c/h, so P − p_σ = P + 2σcos θ_c/h.
                let num = p + sigma / h.at(r_e);
                let d_num = d_p - d_meniscus(r_e) * e_e;
                let f_theta = d_num / big - num * d_big / (big * big);
                let eps = 1e-4 * (r[j + 1] - r[j]);
                let (xa, xb) = ((r_e - eps).max(r[j]), (r_e + eps).min(r[j + 1]));
                let f_x = (f(xb) - f(xa)) / (xb - xa);
                let d_r_e = -f_theta / f_x;
                // p_e = p_σ(h(r_e)): through h and through r_e.
                let d_pe = d_meniscus(r_e) * (e_e + h.slope * d_r_e);
                (0.0, d_r_e, d_pe)
            };
            let d_static = |j: usize| d_p_in + d_p0[j] - q * d_big_r[j];
            let static_pressure = |j: usize| solution.inlet_pressure_pa + p0[j] - q * big_r[j];
            let (mut d_force, mut d_moment) = (0.0, 0.0);
            for j in 0..cell {
                let (da, db) = (d_static(j), d_static(j + 1));
                d_force += 0.5 * (da * r[j] + db * r[j + 1]) * dr;
                d_moment += 0.5 * (da * r[j] * r[j] + db * r[j + 1] * r[j + 1]) * dr;
            }
            // The split cell [r_cell, r_e]: 0.5·(p_a·r_c + p_e·r_e)·w and its r² twin.
            let rc = r[cell];
            let w = r_e - rc;
            let pa = static_pressure(cell);
            let da = d_static(cell);
            let pe = if solution.regime == FilmRegime::Full {
                static_pressure(n - 1)
            } else {
                -sigma / h.at(r_e)
            };
            d_force +=
                0.5 * (da * rc + d_pe * r_e + pe * d_r_e) * w + 0.5 * (pa * rc + pe * r_e) * d_r_e;
            d_moment += 0.5 * (da * rc * rc + d_pe * r_e * r_e + pe * 2.0 * r_e * d_r_e) * w
                + 0.5 * (pa * rc * rc + pe * r_e * r_e) * d_r_e;
            if param == 0 {
                out.force_offset = d_force;
                out.moment_offset = d_moment;
            } else {
                out.force_slope = d_force;
                out.moment_slope = d_moment;
            }
        }
        (solution, out)
    }
}

/// Film conditions of one gap of the reference design (docs/model.md §8: reference oil at 40 °C,
/// 1.5 L/min over 4 gaps, steel at rest) at `rpm`, for this crate's tests.
#[cfg(test)]
pub(crate) fn reference_conditions(rpm: f64) -> FilmConditions {
    let oil = crate::oil::OilGrade::reference();
    FilmConditions {
        viscosity_pa_s: oil.dynamic_viscosity_pa_s(40.0),
        density_kg_m3: oil.density_kg_m3(40.0),
        air_viscosity_pa_s: 1.8e-5,
        meniscus_coefficient_n_m: 2.0 * 0.030 * 30f64.to_radians().cos(),
        steel_speed_rad_s: 0.0,
        plate_speed_rad_s: crate::rpm_to_rad_s(rpm),
        flow_m3_s: 1.5e-3 / 60.0 / 4.0,
        pump_coefficient: 0.06,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{Grooves, InitialProfile};
    use std::f64::consts::PI;

    const R_I: f64 = 0.070;
    const R_O: f64 = 0.100;
    const H: f64 = 0.2e-3;

    use super::reference_conditions as conditions;

    fn smooth(n: usize) -> RadialGrid {
        RadialGrid::new(R_I, R_O, n, None)
    }

    fn solve(grid: &RadialGrid, c: FilmConditions) -> FilmSolution {
        FilmSolver {
            grid,
            conditions: c,
        }
        .solve(Clearance::uniform(H), &mut FilmScratch::default())
    }

    /// Smooth-gap closed forms of §3: P₀(r) = ρA(r² − r_i²)/20, R(r) = 6μ ln(r/r_i)/(πh³).
    fn closed_p0(c: &FilmConditions, r: f64) -> f64 {
        c.density_kg_m3 * c.inertia() * (r * r - R_I * R_I) / 20.0
    }
    fn closed_r(c: &FilmConditions, r: f64) -> f64 {
        6.0 * c.viscosity_pa_s * (r / R_I).ln() / (PI * H * H * H)
    }
    fn meniscus(c: &FilmConditions) -> f64 {
        -c.meniscus_coefficient_n_m / H
    }

    #[test]
    fn smooth_full_film_torque_matches_closed_form() {
        let c = conditions(300.0);
        let s = solve(&smooth(201), c);
        assert_eq!(s.regime, FilmRegime::Full);
        let exact =
            PI * c.viscosity_pa_s * c.slip_rad_s() * (R_O.powi(4) - R_I.powi(4)) / (2.0 * H);
        assert!(
            (s.torque_nm() / exact - 1.0).abs() < 1e-3,
            "{} vs {}",
            s.torque_nm(),
            exact
        );
        assert_eq!(s.torque_two_phase_nm, 0.0);
        assert_eq!(s.rupture_radius_m, R_O);
    }

    #[test]
    fn averaged_flow_reduces_to_the_classical_smooth_formula() {
        // Q = −πr h³/(6μ)·dp/dr + πρr²h³A/(60μ) ⇔ k_r = h³/(12μ) and dP₀/dr = ρAr/10.
        let c = conditions(900.0);
        let grid = smooth(11);
        let solver = FilmSolver {
            grid: &grid,
            conditions: c,
        };
        for &r in grid.radii() {
            let l = solver.local(r, H, GrooveLocal::LAND);
            let dpdr = 1234.5; // any pressure gradient
            let q_m1 = TAU * r * (-l.conductance * (dpdr - l.source));
            let mu = c.viscosity_pa_s;
            let q_classical = -PI * r * H.powi(3) / (6.0 * mu) * dpdr
                + PI * c.density_kg_m3 * r * r * H.powi(3) * c.inertia() / (60.0 * mu);
            assert!((q_m1 / q_classical - 1.0).abs() < 1e-12);
        }
        // And the full-film inlet pressure integrates it: p_in = Q·R(r_o) − P₀(r_o) + p_σ.
        let s = solve(&smooth(401), c);
        let expected = c.flow_m3_s * closed_r(&c, R_O) - closed_p0(&c, R_O) + meniscus(&c);
        assert_eq!(s.regime, FilmRegime::Full);
        assert!((s.inlet_pressure_pa / expected - 1.0).abs() < 1e-4);
    }

    #[test]
    fn smooth_rupture_radius_solves_the_closed_form_balance() {
        // Independent root of (P₀(r) − p_σ)/R(r) = Q by bisection on the closed forms.
        for rpm in [1700.0, 2500.0, 4000.0] {
            let c = conditions(rpm);
            let f = |r: f64| (closed_p0(&c, r) - meniscus(&c)) / closed_r(&c, r) - c.flow_m3_s;
            assert!(f(R_O) > 0.0);
            // The largest root: scan down from the rim for a sign change, then bisect.
            let mut x = R_O;
            while f(x) > 0.0 && x > R_I + 1e-4 {
                x -= 1e-4;
            }
            let (mut lo, mut hi) = (x, x + 1e-4);
            if f(x) <= 0.0 {
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    if f(mid) > 0.0 {
                        hi = mid
                    } else {
                        lo = mid
                    }
                }
            }
            let s = solve(&smooth(401), c);
            if s.regime == FilmRegime::Ruptured {
                assert!(
                    (s.rupture_radius_m - hi).abs() < 2e-6,
                    "{rpm}: {} vs {}",
                    s.rupture_radius_m,
                    hi
                );
                assert_eq!(s.inlet_pressure_pa, 0.0);
            } else {
                assert_eq!(s.regime, FilmRegime::Aerated);
                assert!(
                    f(x) > 0.0,
                    "closed form has a root but solver found none at {rpm}"
                );
            }
        }
    }

    #[test]
    fn rupture_onset_speed_matches_closed_form() {
        // Full film ends where ρ·3ω²(r_o² − r_i²)/20 − p_σ = Q·R(r_o).
        let c0 = conditions(0.0);
        let lhs = c0.flow_m3_s * closed_r(&c0, R_O) + meniscus(&c0);
        let omega = (lhs * 20.0 / (3.0 * c0.density_kg_m3 * (R_O * R_O - R_I * R_I))).sqrt();
        let rpm = crate::rad_s_to_rpm(omega);
        assert_eq!(
            solve(&smooth(401), conditions(rpm * 0.995)).regime,
            FilmRegime::Full
        );
        let above = solve(&smooth(401), conditions(rpm * 1.005));
        assert_eq!(above.regime, FilmRegime::Ruptured);
        assert!(above.rupture_radius_m < R_O && above.rupture_radius_m > 0.095);
    }

    #[test]
    fn invariants_hold_over_speed_and_smooth_rupture_recedes() {
        let grids = [
            smooth(201),
            RadialGrid::new(
                R_I,
                R_O,
                201,
                Some(GrooveShape::new(&Grooves::radial(), R_I, R_O).unwrap()),
            ),
            RadialGrid::new(
                R_I,
                R_O,
                201,
                Some(GrooveShape::new(&Grooves::spiral70(), R_I, R_O).unwrap()),
            ),
        ];
        for (g, grid) in grids.iter().enumerate() {
            let mut last_re = R_O;
            for k in 1..=120 {
                let s = solve(grid, conditions(50.0 * k as f64));
                assert!((R_I..=R_O).contains(&s.rupture_radius_m));
                assert!((0.0..=1.0).contains(&s.air_fraction_outer));
                assert!(s.torque_film_nm >= 0.0 && s.torque_two_phase_nm >= 0.0);
                assert!(s.inlet_pressure_pa >= 0.0);
                if g == 0 {
                    assert!(
                        s.rupture_radius_m <= last_re + 1e-12,
                        "r_e grew at {} rpm",
                        50 * k
                    );
                    last_re = s.rupture_radius_m;
                }
            }
        }
    }

    #[test]
    fn mirroring_the_groove_reverses_the_pumping() {
        // θ → −θ flips β and so sinβ·cosβ; k_r is unchanged. In full film the inlet pressure
        // is Q·R − P₀ + p_σ with P₀ = centrifugal + pumping, so the pumping parts cancel.
        let spiral = Grooves {
            offsets_rad: [0.05, 0.1, 0.12, 0.2],
            ..Grooves::spiral70()
        };
        let nodes: Vec<(f64, f64)> = (0..=20)
            .map(|k| {
                let r = R_I + (R_O - R_I) * k as f64 / 20.0;
                (r, -(70f64.to_radians().tan()) * (r / R_I).ln())
            })
            .collect();
        let mirrored_nodes: Vec<(f64, f64)> = nodes.iter().map(|&(r, t)| (r, -t)).collect();
        let general = Grooves {
            initial: InitialProfile::Nodes(nodes),
            offsets_rad: spiral.offsets_rad,
            ..spiral.clone()
        };
        let mirrored = Grooves {
            initial: InitialProfile::Nodes(mirrored_nodes),
            offsets_rad: spiral.offsets_rad.map(|o| -o),
            ..spiral.clone()
        };
        let grid = |g: &Grooves| {
            RadialGrid::new(R_I, R_O, 201, Some(GrooveShape::new(g, R_I, R_O).unwrap()))
        };
        let (a, b) = (grid(&general), grid(&mirrored));
        let c = conditions(400.0);
        let no_pump = FilmConditions {
            pump_coefficient: 0.0,
            ..c
        };
        let pa = solve(&a, c).inlet_pressure_pa;
        let pb = solve(&b, c).inlet_pressure_pa;
        let p0 = solve(&a, no_pump).inlet_pressure_pa;
        assert!((pa - p0).abs() > 1.0, "pumping should matter: {pa} vs {p0}");
        assert!(
            ((pa - p0) + (pb - p0)).abs() < 1e-9 * p0.abs(),
            "{pa} {pb} {p0}"
        );
        // Trailing spirals (β < 0) pump outward: they need more flow and rupture earlier.
        assert!(pa < p0);
    }

    /// The forward-differentiated pressure integrals (§5.1, stiffness) against central
    /// differences of the solve itself, in all three film states, on a smooth and a grooved
    /// plate, at zero and non-zero slope (a tilted strip).
    #[test]
    fn pressure_derivatives_equal_central_differences() {
        let groove = GrooveShape::new(&Grooves::radial(), R_I, R_O).unwrap();
        let grooved = RadialGrid::new(R_I, R_O, 201, Some(groove));
        let smooth = RadialGrid::new(R_I, R_O, 201, None);
        let mut seen = Vec::new();
        let mut scratch = FilmScratch::default();
        for (grid, rpm) in [
            (&smooth, 300.0),
            (&smooth, 1550.0),
            (&smooth, 3000.0),
            (&grooved, 400.0),
            (&grooved, 622.0),
            (&grooved, 2000.0),
        ] {
            let solver = FilmSolver {
                grid,
                conditions: reference_conditions(rpm),
            };
            for slope in [0.0, 2e-4] {
                let h = Clearance {
                    offset_m: H - slope * R_O,
                    slope,
                };
                let (base, d) = solver.solve_with_derivatives(h, &mut scratch);
                seen.push(base.regime);
                let (eo, es) = (1e-5 * H, 1e-5 * H / R_O);
                let at = |offset: f64, sl: f64| {
                    solver.solve_static(
                        Clearance {
                            offset_m: h.offset_m + offset,
                            slope: h.slope + sl,
                        },
                        &mut FilmScratch::default(),
                    )
                };
                let (op, om, sp, sm) = (at(eo, 0.0), at(-eo, 0.0), at(0.0, es), at(0.0, -es));
                let fd = [
                    (op.pressure_force - om.pressure_force) / (2.0 * eo),
                    (sp.pressure_force - sm.pressure_force) / (2.0 * es),
                    (op.pressure_moment - om.pressure_moment) / (2.0 * eo),
                    (sp.pressure_moment - sm.pressure_moment) / (2.0 * es),
                ];
                let exact = [
                    d.force_offset,
                    d.force_slope,
                    d.moment_offset,
                    d.moment_slope,
                ];
                // Central differences at a relative step of 10⁻⁵: truncation (step²/6)·|f‴/f′|
                // ~ 10⁻¹⁰ × O(10) for a pressure like h⁻³ (more where r_e moves fast), and the
                // rupture root's tolerance 10⁻⁹·r divided by the step; measured ≤ 4·10⁻⁸.
                let scale = fd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (a, b) in exact.iter().zip(&fd) {
                    assert!(
                        (a - b).abs() <= 1e-6 * b.abs() || (a - b).abs() <= 1e-12 * scale,
                        "{rpm} rpm, slope {slope}, {:?}: {exact:?} vs {fd:?}",
                        base.regime
                    );
                }
            }
        }
        for regime in [FilmRegime::Full, FilmRegime::Ruptured, FilmRegime::Aerated] {
            assert!(seen.contains(&regime), "no {regime:?} in {seen:?}");
        }
    }

    #[test]
    fn radial_grid_converges() {
        let groove = || Some(GrooveShape::new(&Grooves::radial(), R_I, R_O).unwrap());
        for rpm in [300.0, 700.0, 1500.0, 3000.0] {
            let coarse =
                solve(&RadialGrid::new(R_I, R_O, 201, groove()), conditions(rpm)).torque_nm();
            let fine =
                solve(&RadialGrid::new(R_I, R_O, 401, groove()), conditions(rpm)).torque_nm();
            assert!(
                (coarse / fine - 1.0).abs() < 5e-3,
                "{rpm}: {coarse} vs {fine}"
            );
        }
    }

    /// `solve_static` is `solve` without the squeeze problem, bit for bit, in all three film
    /// states and with buffers left over from another gap (the T_s scan reuses them, §6); so is
    /// `solve_static_gap` with the nodes of `gap_nodes` made at another speed, for uniform and
    /// tilted gaps.
    #[test]
    fn static_solve_equals_the_full_solve_bit_for_bit() {
        let groove = GrooveShape::new(&Grooves::radial(), R_I, R_O).unwrap();
        let grid = RadialGrid::new(R_I, R_O, 201, Some(groove));
        let mut reused = FilmScratch::default();
        let mut regimes = Vec::new();
        let clearances: Vec<Clearance> = [0.5 * H, H, 2.0 * H]
            .into_iter()
            .map(Clearance::uniform)
            .chain([Clearance {
                offset_m: H - 2e-4 * R_O,
                slope: 2e-4,
            }])
            .collect();
        let elsewhere = FilmSolver {
            grid: &grid,
            conditions: reference_conditions(1000.0),
        };
        let gaps: Vec<GapNodes> = clearances.iter().map(|&h| elsewhere.gap_nodes(h)).collect();
        for rpm in [100.0, 400.0, 622.0, 2000.0, 5000.0] {
            for (&h, gap) in clearances.iter().zip(&gaps) {
                let solver = FilmSolver {
                    grid: &grid,
                    conditions: reference_conditions(rpm),
                };
                let full = solver.solve(h, &mut FilmScratch::default());
                let fast = solver.solve_static(h, &mut reused);
                assert_eq!(
                    solver.solve_static_gap(gap, &mut reused),
                    fast,
                    "{rpm} rpm, {h:?}"
                );
                regimes.push(full.regime);
                assert_eq!(fast.squeeze, SqueezeIntegrals::default());
                assert_eq!(
                    FilmSolution {
                        squeeze: SqueezeIntegrals::default(),
                        ..full
                    },
                    fast,
                    "{rpm} rpm, {h:?}"
                );
            }
        }
        for regime in [FilmRegime::Full, FilmRegime::Ruptured, FilmRegime::Aerated] {
            assert!(regimes.contains(&regime), "{regime:?} not covered");
        }
    }
}
