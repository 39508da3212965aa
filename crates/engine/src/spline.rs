//! Natural cubic spline (docs/model.md §2, paper Eqs. 23–26): second derivatives from the
//! tridiagonal three-moment system with zero end moments, solved by the Thomas algorithm.

/// A natural cubic spline y(x) through nodes with strictly increasing x.
#[derive(Debug, Clone, PartialEq)]
pub struct NaturalSpline {
    x: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives M_k at the nodes (M₀ = M_{n−1} = 0).
    moments: Vec<f64>,
}

/// Why a node list cannot carry a spline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SplineError {
    TooFewNodes,
    NotIncreasing,
    NonFinite,
}

impl NaturalSpline {
    /// Builds the spline through `(x_k, y_k)`. Needs at least two nodes, finite values and
    /// strictly increasing x.
    pub fn new(nodes: &[(f64, f64)]) -> Result<Self, SplineError> {
        if nodes.len() < 2 {
            return Err(SplineError::TooFewNodes);
        }
        if nodes.iter().any(|(x, y)| !x.is_finite() || !y.is_finite()) {
            return Err(SplineError::NonFinite);
        }
        if nodes.windows(2).any(|w| w[1].0 <= w[0].0) {
            return Err(SplineError::NotIncreasing);
        }
        let x: Vec<f64> = nodes.iter().map(|n| n.0).collect();
        let y: Vec<f64> = nodes.iter().map(|n| n.1).collect();
        let moments = three_moment_solve(&x, &y);
        Ok(Self { x, y, moments })
    }

    /// Index k of the interval [x_k, x_{k+1}] used for `x` (clamped to the end intervals, so
    /// that evaluation slightly outside the nodes extrapolates the end cubic).
    fn interval(&self, x: f64) -> usize {
        let last = self.x.len() - 2;
        match self.x.binary_search_by(|probe| probe.total_cmp(&x)) {
            Ok(k) => k.min(last),
            Err(k) => k.saturating_sub(1).min(last),
        }
    }

    /// Value and first derivative at `x` (paper Eq. 23 and its derivative).
    pub fn value_and_slope(&self, x: f64) -> (f64, f64) {
        let k = self.interval(x);
        let h = self.x[k + 1] - self.x[k];
        let (m0, m1) = (self.moments[k], self.moments[k + 1]);
        let a = (self.x[k + 1] - x) / h;
        let b = (x - self.x[k]) / h;
        let value = a * self.y[k]
            + b * self.y[k + 1]
            + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let slope = (self.y[k + 1] - self.y[k]) / h
            + (-(3.0 * a * a - 1.0) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
        (value, slope)
    }

    pub fn value(&self, x: f64) -> f64 {
        self.value_and_slope(x).0
    }

    /// Second derivatives at the nodes.
    pub fn moments(&self) -> &[f64] {
        &self.moments
    }

    /// First and last node abscissa.
    pub fn domain(&self) -> (f64, f64) {
        (self.x[0], self.x[self.x.len() - 1])
    }
}

/// Solves h_{k−1}M_{k−1} + 2(h_{k−1}+h_k)M_k + h_k M_{k+1} = 6(Δ_k − Δ_{k−1}) for the interior
/// moments with M₀ = M_{n−1} = 0 (natural end conditions), by the Thomas algorithm.
fn three_moment_solve(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut moments = vec![0.0; n];
    if n < 3 {
        return moments;
    }
    let interior = n - 2;
    let mut diag = vec![0.0; interior];
    let mut upper = vec![0.0; interior];
    let mut rhs = vec![0.0; interior];
    for i in 0..interior {
        let k = i + 1;
        let (h0, h1) = (x[k] - x[k - 1], x[k + 1] - x[k]);
        diag[i] = 2.0 * (h0 + h1);
        upper[i] = h1;
        rhs[i] = 6.0 * ((y[k + 1] - y[k]) / h1 - (y[k] - y[k - 1]) / h0);
    }
    // Forward elimination; the sub-diagonal of row i is h_{k−1} = x[k] − x[k−1].
    for i in 1..interior {
        let lower = x[i + 1] - x[i];
        let factor = lower / diag[i - 1];
        diag[i] -= factor * upper[i - 1];
        rhs[i] -= factor * rhs[i - 1];
    }
    for i in (0..interior).rev() {
        let next = if i + 1 < interior {
            moments[i + 2]
        } else {
            0.0
        };
        moments[i + 1] = (rhs[i] - upper[i] * next) / diag[i];
    }
    moments
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_its_nodes_with_zero_end_curvature() {
        let nodes = [(0.0, 1.0), (0.5, -0.3), (1.2, 2.0), (2.0, 0.7), (3.1, 1.5)];
        let s = NaturalSpline::new(&nodes).unwrap();
        for &(x, y) in &nodes {
            assert!((s.value(x) - y).abs() < 1e-13);
        }
        let m = s.moments();
        assert_eq!(m[0], 0.0);
        assert_eq!(m[m.len() - 1], 0.0);
    }

    #[test]
    fn is_exact_for_linear_data() {
        // A linear function is the only cubic with zero curvature at both ends, so the natural
        // spline must reproduce it exactly, slope included.
        let lin = NaturalSpline::new(&[(0.0, 1.0), (0.3, 1.6), (1.0, 3.0), (1.7, 4.4)]).unwrap();
        for i in 0..=50 {
            let x = 1.7 * i as f64 / 50.0;
            assert!((lin.value(x) - (1.0 + 2.0 * x)).abs() < 1e-13);
            assert!((lin.value_and_slope(x).1 - 2.0).abs() < 1e-12);
        }
    }

    #[test]
    fn matches_the_hand_solved_three_node_spline() {
        // Nodes (0,0), (1,1), (2,0): the three-moment equation 2(1+1)M₁ = 6(−1 − 1) gives
        // M₁ = −3, so on [0,1] y = x + (−3)(x³ − x)/6 = 1.5x − 0.5x³ (a cubic), mirrored on [1,2].
        let s = NaturalSpline::new(&[(0.0, 0.0), (1.0, 1.0), (2.0, 0.0)]).unwrap();
        assert!((s.moments()[1] + 3.0).abs() < 1e-14);
        for i in 0..=40 {
            let x = 2.0 * i as f64 / 40.0;
            let u = if x <= 1.0 { x } else { 2.0 - x };
            let exact = 1.5 * u - 0.5 * u * u * u;
            assert!((s.value(x) - exact).abs() < 1e-14, "x = {x}");
        }
    }

    #[test]
    fn moments_satisfy_the_three_moment_equations() {
        let nodes = [
            (-1.0, -1.0),
            (-0.4, 0.2),
            (0.1, 0.5),
            (0.7, -0.3),
            (1.0, 1.0),
        ];
        let s = NaturalSpline::new(&nodes).unwrap();
        let m = s.moments();
        for k in 1..4 {
            let (h0, h1) = (nodes[k].0 - nodes[k - 1].0, nodes[k + 1].0 - nodes[k].0);
            let lhs = h0 * m[k - 1] + 2.0 * (h0 + h1) * m[k] + h1 * m[k + 1];
            let rhs =
                6.0 * ((nodes[k + 1].1 - nodes[k].1) / h1 - (nodes[k].1 - nodes[k - 1].1) / h0);
            assert!((lhs - rhs).abs() < 1e-12, "equation {k}");
        }
        // Second derivative is continuous: the curvature from both sides of a node agrees.
        let d = 1e-4;
        for &(x, _) in &nodes[1..4] {
            let left = (s.value(x) - 2.0 * s.value(x - d) + s.value(x - 2.0 * d)) / (d * d);
            let right = (s.value(x + 2.0 * d) - 2.0 * s.value(x + d) + s.value(x)) / (d * d);
            assert!((left - right).abs() < 1e-2, "x = {x}: {left} vs {right}");
        }
    }

    #[test]
    fn slope_matches_finite_difference() {
        let s = NaturalSpline::new(&[(0.0, 0.0), (0.7, 0.3), (1.5, -0.2), (2.0, 0.4)]).unwrap();
        for i in 1..40 {
            let x = 2.0 * i as f64 / 40.0;
            let d = 1e-6;
            let fd = (s.value(x + d) - s.value(x - d)) / (2.0 * d);
            assert!((s.value_and_slope(x).1 - fd).abs() < 1e-6, "x = {x}");
        }
    }

    #[test]
    fn rejects_bad_node_lists() {
        assert_eq!(
            NaturalSpline::new(&[(0.0, 1.0)]),
            Err(SplineError::TooFewNodes)
        );
        assert_eq!(
            NaturalSpline::new(&[(0.0, 1.0), (0.0, 2.0)]),
            Err(SplineError::NotIncreasing)
        );
        assert_eq!(
            NaturalSpline::new(&[(0.0, f64::NAN), (1.0, 2.0)]),
            Err(SplineError::NonFinite)
        );
    }
}
