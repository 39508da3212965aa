//! The squeeze-and-wedge Reynolds equation (M2) of docs/model.md §5.1:
//!
//! ```text
//! (1/r)·d/dr( r·k_r·dp_d/dr ) = s(r),     p_d(r_i) = p_d(r_o) = 0,
//! ```
//!
//! with s(r) = ∂h/∂t + ω_m·∂h/∂θ. For a strip of a rigid plate s is affine in r, s = c₀ + c₁·r,
//! so p_d = c₀·P₁ + c₁·P_r with the two unit solutions (s ≡ 1 and s ≡ r). Only the integrals of
//! the unit solutions that forces and moments need are kept.

/// ∫P·r dr and ∫P·r² dr of the unit solutions P₁ (s ≡ 1) and P_r (s ≡ r) over [r_i, r_o].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SqueezeIntegrals {
    pub uniform_force: f64,
    pub uniform_moment: f64,
    pub linear_force: f64,
    pub linear_moment: f64,
}

impl SqueezeIntegrals {
    /// ∫p_d·r dr and ∫p_d·r² dr for the source s = c₀ + c₁·r.
    pub fn combine(&self, c0: f64, c1: f64) -> (f64, f64) {
        (
            c0 * self.uniform_force + c1 * self.linear_force,
            c0 * self.uniform_moment + c1 * self.linear_moment,
        )
    }
}

/// Reusable buffers of the tridiagonal solve (allocated once per sweep worker).
#[derive(Debug, Default, Clone)]
pub struct SqueezeScratch {
    face: Vec<f64>,
    diag: Vec<f64>,
    rhs_uniform: Vec<f64>,
    rhs_linear: Vec<f64>,
}

impl SqueezeScratch {
    /// Buffers for a grid of `nodes` radial nodes, allocated once.
    pub fn for_nodes(nodes: usize) -> Self {
        Self {
            face: Vec::with_capacity(nodes),
            diag: Vec::with_capacity(nodes),
            rhs_uniform: Vec::with_capacity(nodes),
            rhs_linear: Vec::with_capacity(nodes),
        }
    }
}

/// Solves (M2) for both unit sources on the uniform grid `r` with nodal conductances `k_r`
/// (local viscosity already applied), by the conservative three-point scheme of §5.1: the face
/// coefficient r·k_r is the arithmetic mean of its two nodes. Thomas algorithm.
pub fn unit_solutions(r: &[f64], k_r: &[f64], scratch: &mut SqueezeScratch) -> SqueezeIntegrals {
    let n = r.len();
    debug_assert!(n >= 3 && k_r.len() == n);
    let dr = r[1] - r[0];
    let SqueezeScratch {
        face,
        diag,
        rhs_uniform,
        rhs_linear,
    } = scratch;
    face.clear();
    face.extend((0..n - 1).map(|j| 0.5 * (r[j] * k_r[j] + r[j + 1] * k_r[j + 1])));
    let m = n - 2; // interior unknowns p_1..p_{n−2}
    diag.clear();
    rhs_uniform.clear();
    rhs_linear.clear();
    for i in 0..m {
        let j = i + 1;
        diag.push(-(face[j - 1] + face[j]));
        rhs_uniform.push(r[j] * dr * dr);
        rhs_linear.push(r[j] * r[j] * dr * dr);
    }
    // Forward sweep: sub-diagonal of row i is face[i] (coupling p_{j−1}), super is face[i+1];
    // `diag` ends up holding the reciprocals of the eliminated pivots.
    diag[0] = 1.0 / diag[0];
    for i in 1..m {
        let factor = face[i] * diag[i - 1];
        diag[i] = 1.0 / (diag[i] - factor * face[i]);
        rhs_uniform[i] -= factor * rhs_uniform[i - 1];
        rhs_linear[i] -= factor * rhs_linear[i - 1];
    }
    rhs_uniform[m - 1] *= diag[m - 1];
    rhs_linear[m - 1] *= diag[m - 1];
    for i in (0..m - 1).rev() {
        rhs_uniform[i] = (rhs_uniform[i] - face[i + 1] * rhs_uniform[i + 1]) * diag[i];
        rhs_linear[i] = (rhs_linear[i] - face[i + 1] * rhs_linear[i + 1]) * diag[i];
    }
    // Trapezoid integrals; the boundary values are zero, so only interior nodes contribute.
    let mut out = SqueezeIntegrals::default();
    for i in 0..m {
        let rj = r[i + 1];
        out.uniform_force += rhs_uniform[i] * rj;
        out.uniform_moment += rhs_uniform[i] * rj * rj;
        out.linear_force += rhs_linear[i] * rj;
        out.linear_moment += rhs_linear[i] * rj * rj;
    }
    out.uniform_force *= dr;
    out.uniform_moment *= dr;
    out.linear_force *= dr;
    out.linear_moment *= dr;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> Vec<f64> {
        (0..n)
            .map(|j| 0.07 + 0.03 * j as f64 / (n - 1) as f64)
            .collect()
    }

    #[test]
    fn uniform_source_matches_the_annulus_closed_form() {
        // Constant k: (1/r)(r p')' = 1/k ⇒ p = r²/(4k) + A ln r + B with p(a) = p(b) = 0.
        let (a, b, k) = (0.07f64, 0.1f64, 2.3e-10);
        let exact = |r: f64| {
            let big_a = -(b * b - a * a) / (4.0 * k * (b / a).ln());
            let big_b = -a * a / (4.0 * k) - big_a * a.ln();
            r * r / (4.0 * k) + big_a * r.ln() + big_b
        };
        let fine = 20_000;
        let mut reference = 0.0;
        for j in 0..fine {
            let r = a + (b - a) * (j as f64 + 0.5) / fine as f64;
            reference += exact(r) * r * (b - a) / fine as f64;
        }
        let r = grid(201);
        let ks = vec![k; r.len()];
        let out = unit_solutions(&r, &ks, &mut SqueezeScratch::default());
        assert!(
            (out.uniform_force / reference - 1.0).abs() < 1e-4,
            "{} {}",
            out.uniform_force,
            reference
        );
    }

    #[test]
    fn linear_source_is_second_order_accurate() {
        let k: Vec<f64> = grid(401).iter().map(|r| 1e-10 * (1.0 + 10.0 * r)).collect();
        let fine = unit_solutions(&grid(401), &k, &mut SqueezeScratch::default());
        let kc: Vec<f64> = grid(201).iter().map(|r| 1e-10 * (1.0 + 10.0 * r)).collect();
        let coarse = unit_solutions(&grid(201), &kc, &mut SqueezeScratch::default());
        assert!((coarse.linear_moment / fine.linear_moment - 1.0).abs() < 1e-4);
        // A closing gap (negative source) gives positive pressure and a positive force.
        assert!(fine.uniform_force < 0.0 && fine.linear_force < 0.0);
    }
}
