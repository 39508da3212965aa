//! Test problems with known optima, public so that the service's tests can use them too:
//! ZDT1–3 (Zitzler, Deb & Thiele 2000), DTLZ2 (Deb, Thiele, Laumanns & Zitzler 2002, any
//! number of objectives), Branin on [0, 1]², SRN (Srinivas & Deb 1994, a constrained
//! bi-objective problem), and the sphere and Rosenbrock functions.

use std::f64::consts::PI;

use crate::problem::{Evaluation, EvaluationError, Problem, Variable};

/// Which ZDT problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ZdtKind {
    Zdt1,
    Zdt2,
    Zdt3,
}

/// ZDT1–3 with `n` variables in [0, 1]: f1 = x1, g = 1 + 9/(n−1) Σ_{i≥2} x_i, f2 = g·h(f1/g).
/// The Pareto set is x_i = 0 for i ≥ 2 (g = 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Zdt {
    pub kind: ZdtKind,
    variables: Vec<Variable>,
}

impl Zdt {
    /// A ZDT problem with `n ≥ 2` variables (`n` is raised to 2 if smaller).
    pub fn new(kind: ZdtKind, n: usize) -> Self {
        Self {
            kind,
            variables: vec![Variable::continuous(0.0, 1.0); n.max(2)],
        }
    }

    fn h(&self, f1: f64, g: f64) -> f64 {
        let r = f1 / g;
        match self.kind {
            ZdtKind::Zdt1 => 1.0 - r.sqrt(),
            ZdtKind::Zdt2 => 1.0 - r * r,
            ZdtKind::Zdt3 => 1.0 - r.sqrt() - r * (10.0 * PI * f1).sin(),
        }
    }

    /// `points` points of the analytic Pareto front, evenly spaced in f1. ZDT1: f2 = 1 − √f1,
    /// ZDT2: f2 = 1 − f1², on f1 ∈ [0, 1]. ZDT3: f2 = 1 − √f1 − f1 sin(10πf1) restricted to its
    /// non-dominated pieces, found by filtering a sample 100 times denser for non-dominance and
    /// taking `points` of the survivors evenly by index.
    pub fn pareto_front(&self, points: usize) -> Vec<Vec<f64>> {
        let curve = |n: usize| -> Vec<Vec<f64>> {
            (0..n)
                .map(|i| {
                    let f1 = if n > 1 {
                        i as f64 / (n - 1) as f64
                    } else {
                        0.0
                    };
                    vec![f1, self.h(f1, 1.0)]
                })
                .collect()
        };
        match self.kind {
            ZdtKind::Zdt1 | ZdtKind::Zdt2 => curve(points),
            ZdtKind::Zdt3 => {
                let dense = curve(100 * points.max(1));
                // The dense curve is sorted by strictly increasing f1, so a point is non-dominated
                // exactly when its f2 is below that of every point before it.
                let mut best = f64::INFINITY;
                let pieces: Vec<Vec<f64>> = dense
                    .into_iter()
                    .filter(|p| {
                        let keep = p[1] < best;
                        best = best.min(p[1]);
                        keep
                    })
                    .collect();
                if points <= 1 || pieces.len() <= points {
                    return pieces.into_iter().take(points).collect();
                }
                (0..points)
                    .map(|i| pieces[i * (pieces.len() - 1) / (points - 1)].clone())
                    .collect()
            }
        }
    }
}

impl Problem for Zdt {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn n_objectives(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        let n = x.len();
        let f1 = x[0];
        let g = 1.0 + 9.0 / (n - 1) as f64 * x[1..].iter().sum::<f64>();
        Ok(Evaluation::unconstrained(vec![f1, g * self.h(f1, g)]))
    }
}

/// DTLZ2 with `m` objectives and `n` variables in [0, 1], as pymoo writes it: the first
/// m − 1 variables x₁… place a point on the sphere, the other k = n − m + 1 set its distance
/// through g = Σ_{i ≥ m} (x_i − ½)², and
///
///   f_j = (1 + g) · Π_{i ≤ m−j} cos(x_i π/2) · sin(x_{m−j+1} π/2)   (no sine for j = 1).
///
/// The Pareto set is x_i = ½ for i ≥ m (g = 0); the front is the part of the unit sphere in
/// the positive orthant.
#[derive(Clone, Debug, PartialEq)]
pub struct Dtlz2 {
    objectives: usize,
    variables: Vec<Variable>,
}

impl Dtlz2 {
    /// DTLZ2 with `m ≥ 2` objectives and `n ≥ m` variables (smaller values are raised to
    /// these minima); the usual choice is k = n − m + 1 = 10, e.g. `Dtlz2::new(3, 12)`.
    pub fn new(m: usize, n: usize) -> Self {
        let m = m.max(2);
        Self {
            objectives: m,
            variables: vec![Variable::continuous(0.0, 1.0); n.max(m)],
        }
    }

    /// pymoo's DTLZ2 front for a given number of Das–Dennis partitions: the reference
    /// directions of [`das_dennis`] scaled onto the unit sphere.
    pub fn pareto_front(&self, partitions: usize) -> Vec<Vec<f64>> {
        das_dennis(self.objectives, partitions)
            .into_iter()
            .map(|d| {
                let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
                d.iter().map(|v| v / norm).collect()
            })
            .collect()
    }
}

impl Problem for Dtlz2 {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn n_objectives(&self) -> usize {
        self.objectives
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        let m = self.objectives;
        let (position, distance) = x.split_at(m - 1);
        let g: f64 = distance.iter().map(|v| (v - 0.5).powi(2)).sum();
        let angle = |v: f64| v * PI / 2.0;
        let objectives = (0..m)
            .map(|j| {
                let cosines: f64 = position[..m - 1 - j]
                    .iter()
                    .map(|&v| angle(v).cos())
                    .product();
                let sine = if j > 0 {
                    angle(position[m - 1 - j]).sin()
                } else {
                    1.0
                };
                (1.0 + g) * cosines * sine
            })
            .collect();
        Ok(Evaluation::unconstrained(objectives))
    }
}

/// Das & Dennis's (1998) structured reference directions, as pymoo's `das-dennis`: every
/// point of the unit simplex in `m` dimensions whose coordinates are multiples of
/// 1/`partitions`, C(partitions + m − 1, m − 1) of them (91 for m = 3 and 12 partitions), in
/// pymoo's order. Zero partitions give the simplex centre alone.
pub fn das_dennis(m: usize, partitions: usize) -> Vec<Vec<f64>> {
    fn fill(out: &mut Vec<Vec<f64>>, prefix: &mut Vec<usize>, left: usize, m: usize, h: usize) {
        if prefix.len() + 1 == m {
            prefix.push(left);
            out.push(prefix.iter().map(|&c| c as f64 / h as f64).collect());
            prefix.pop();
            return;
        }
        for c in 0..=left {
            prefix.push(c);
            fill(out, prefix, left - c, m, h);
            prefix.pop();
        }
    }
    if m == 0 {
        return Vec::new();
    }
    if partitions == 0 {
        return vec![vec![1.0 / m as f64; m]];
    }
    let mut out = Vec::new();
    fill(
        &mut out,
        &mut Vec::with_capacity(m),
        partitions,
        m,
        partitions,
    );
    out
}

/// The Branin function with its inputs normalised to [0, 1]²: x1 = 15u − 5, x2 = 15v.
/// Global minimum 0.397887 at three points, e.g. (π, 2.275).
#[derive(Clone, Debug, PartialEq)]
pub struct Branin {
    variables: [Variable; 2],
}

impl Default for Branin {
    fn default() -> Self {
        Self {
            variables: [Variable::continuous(0.0, 1.0); 2],
        }
    }
}

impl Branin {
    /// The function value at a point of [0, 1]².
    pub fn value(u: f64, v: f64) -> f64 {
        let (x1, x2) = (15.0 * u - 5.0, 15.0 * v);
        let b = 5.1 / (4.0 * PI * PI);
        let c = 5.0 / PI;
        let t = 1.0 / (8.0 * PI);
        (x2 - b * x1 * x1 + c * x1 - 6.0).powi(2) + 10.0 * (1.0 - t) * x1.cos() + 10.0
    }
}

impl Problem for Branin {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn n_objectives(&self) -> usize {
        1
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        Ok(Evaluation::unconstrained(vec![Branin::value(x[0], x[1])]))
    }
}

/// SRN: x ∈ [−20, 20]², f1 = 2 + (x1−2)² + (x2−1)², f2 = 9x1 − (x2−1)², subject to
/// x1² + x2² ≤ 225 and x1 − 3x2 + 10 ≤ 0. Violations are the positive parts of the
/// constraint functions.
#[derive(Clone, Debug, PartialEq)]
pub struct Srn {
    variables: [Variable; 2],
}

impl Default for Srn {
    fn default() -> Self {
        Self {
            variables: [Variable::continuous(-20.0, 20.0); 2],
        }
    }
}

impl Srn {
    /// The constraint functions g(x) ≤ 0.
    pub fn constraints(x: &[f64]) -> [f64; 2] {
        [x[0] * x[0] + x[1] * x[1] - 225.0, x[0] - 3.0 * x[1] + 10.0]
    }
}

impl Problem for Srn {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn n_objectives(&self) -> usize {
        2
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        let f1 = 2.0 + (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2);
        let f2 = 9.0 * x[0] - (x[1] - 1.0).powi(2);
        let g = Self::constraints(x).map(|g| g.max(0.0));
        Ok(Evaluation::new(vec![f1, f2], g.to_vec()))
    }
}

/// Sphere Σ (x_i − shift)² on [−5, 5]ⁿ: minimum 0 at x_i = shift.
#[derive(Clone, Debug, PartialEq)]
pub struct Sphere {
    pub shift: f64,
    variables: Vec<Variable>,
}

impl Sphere {
    pub fn new(n: usize, shift: f64) -> Self {
        Self {
            shift,
            variables: vec![Variable::continuous(-5.0, 5.0); n.max(1)],
        }
    }
}

impl Problem for Sphere {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn n_objectives(&self) -> usize {
        1
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        Ok(Evaluation::unconstrained(vec![x
            .iter()
            .map(|v| (v - self.shift).powi(2))
            .sum()]))
    }
}

/// Rosenbrock 2-D, (1 − x)² + 100 (y − x²)² on [−2, 2]²: minimum 0 at (1, 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Rosenbrock {
    variables: [Variable; 2],
}

impl Default for Rosenbrock {
    fn default() -> Self {
        Self {
            variables: [Variable::continuous(-2.0, 2.0); 2],
        }
    }
}

impl Problem for Rosenbrock {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }
    fn n_objectives(&self) -> usize {
        1
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        let f = (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        Ok(Evaluation::unconstrained(vec![f]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zdt_fronts_are_analytic() {
        let f = Zdt::new(ZdtKind::Zdt1, 30).pareto_front(1000);
        assert_eq!(f.len(), 1000);
        assert_eq!(f[999], vec![1.0, 0.0]);
        let z3 = Zdt::new(ZdtKind::Zdt3, 30).pareto_front(1000);
        assert_eq!(z3.len(), 1000);
        // ZDT3's front has five disconnected pieces, its f1 range is [0, 0.852] and its f2
        // minimum ≈ −0.7733 (Zitzler et al. 2000).
        let max_f1 = z3.iter().map(|p| p[0]).fold(0.0, f64::max);
        let min_f2 = z3.iter().map(|p| p[1]).fold(1.0, f64::min);
        assert!((max_f1 - 0.8518).abs() < 1e-3, "{max_f1}");
        assert!((min_f2 + 0.7733).abs() < 1e-3, "{min_f2}");
        let gaps = z3.windows(2).filter(|w| w[1][0] - w[0][0] > 0.05).count();
        assert_eq!(gaps, 4);
        // On the Pareto set (x_i = 0, i ≥ 2) the objectives lie on the front.
        let mut x = vec![0.0; 30];
        x[0] = 0.25;
        let e = Zdt::new(ZdtKind::Zdt1, 30)
            .evaluate(&x)
            .expect("ZDT1 never fails");
        assert_eq!(e.objectives, vec![0.25, 0.5]);
    }

    #[test]
    fn dtlz2_objectives_lie_on_spheres_of_radius_one_plus_g() {
        // Σ f_j² = (1 + g)² follows from cos² + sin² = 1 applied from the last angle inward.
        let p = Dtlz2::new(3, 12);
        let mut rng = crate::rng::Rng::new(8);
        for _ in 0..100 {
            let x: Vec<f64> = (0..12).map(|_| rng.next_f64()).collect();
            let g: f64 = x[2..].iter().map(|v| (v - 0.5).powi(2)).sum();
            let f = p.evaluate(&x).expect("DTLZ2 never fails").objectives;
            let radius2: f64 = f.iter().map(|v| v * v).sum();
            assert!((radius2 - (1.0 + g).powi(2)).abs() < 1e-12, "{x:?}");
            assert!(f.iter().all(|v| *v >= 0.0));
        }
        // On the Pareto set (x_i = ½ for i ≥ 3) the corners of the front: x1 = 1 gives f3 = 1,
        // x1 = 0 and x2 = 0 give f1 = 1.
        let mut x = vec![0.5; 12];
        x[0] = 0.0;
        x[1] = 0.0;
        assert_eq!(
            p.evaluate(&x).expect("valid").objectives,
            vec![1.0, 0.0, 0.0]
        );
        x[0] = 1.0;
        let f = p.evaluate(&x).expect("valid").objectives;
        assert!(f[0].abs() < 1e-15 && f[1] == 0.0 && f[2] == 1.0, "{f:?}");
        assert_eq!((p.variables().len(), p.n_objectives()), (12, 3));
    }

    #[test]
    fn dtlz2_matches_pymoo() {
        // pymoo 0.6.2: get_problem("dtlz2", n_var=12, n_obj=3).evaluate(X) for designs drawn
        // by numpy's default_rng(0).
        let x = [
            0.6369616873214543,
            0.2697867137638703,
            0.04097352393619469,
            0.016527635528529094,
            0.8132702392002724,
            0.9127555772777217,
            0.6066357757671799,
            0.7294965609839984,
            0.5436249914654229,
            0.9350724237877682,
            0.8158535541215322,
            0.002738500170148095,
        ];
        let pymoo = [1.1393097305234228, 0.5139586189221971, 1.9488617812419593];
        let f = Dtlz2::new(3, 12).evaluate(&x).expect("valid").objectives;
        for (a, b) in f.iter().zip(pymoo) {
            assert!((a - b).abs() < 1e-14, "{f:?} vs {pymoo:?}");
        }
    }

    #[test]
    fn das_dennis_directions_and_the_dtlz2_front() {
        // C(h + m − 1, m − 1) points on the simplex.
        assert_eq!(das_dennis(3, 12).len(), 91);
        assert_eq!(das_dennis(2, 5).len(), 6);
        assert_eq!(das_dennis(4, 3).len(), 20);
        assert_eq!(das_dennis(3, 0), vec![vec![1.0 / 3.0; 3]]);
        let dirs = das_dennis(3, 12);
        // pymoo's order starts at (0, 0, 1) and ends at (1, 0, 0).
        assert_eq!(dirs[0], vec![0.0, 0.0, 1.0]);
        assert_eq!(dirs[1], vec![0.0, 1.0 / 12.0, 11.0 / 12.0]);
        assert_eq!(dirs[90], vec![1.0, 0.0, 0.0]);
        for (i, d) in dirs.iter().enumerate() {
            assert!((d.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(d
                .iter()
                .all(|v| (v * 12.0 - (v * 12.0).round()).abs() < 1e-12));
            assert!(dirs[..i].iter().all(|e| e != d), "repeated direction {d:?}");
        }
        let front = Dtlz2::new(3, 12).pareto_front(12);
        assert_eq!(front.len(), 91);
        for (p, d) in front.iter().zip(&dirs) {
            // The direction scaled to unit length, so on the unit sphere.
            let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!(p.iter().zip(d).all(|(a, b)| (a - b / norm).abs() < 1e-15));
            assert!((p.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
        }
        // pymoo's front for 12 partitions: its 6th point is (0, 5/12, 7/12) / |…|.
        let fifth = [0.0, 0.5812381937190965, 0.813733471206735];
        assert!(front[5]
            .iter()
            .zip(fifth)
            .all(|(a, b)| (a - b).abs() < 1e-15));
    }

    #[test]
    fn branin_minimum() {
        let u = (PI + 5.0) / 15.0;
        let v = 2.275 / 15.0;
        assert!((Branin::value(u, v) - 0.397_887).abs() < 1e-6);
    }
}
