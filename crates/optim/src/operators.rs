//! Variation and ranking operators shared by NSGA-II and the island GA, written after pymoo
//! 0.6 (`pymoo/operators/crossover/sbx.py`, `pymoo/operators/mutation/pm.py`,
//! `pymoo/util/nds`, `pymoo/operators/survival/rank_and_crowding`) so that pymoo's defaults
//! (docs/model.md §7) mean the same thing here.

use serde::{Deserialize, Serialize};

use crate::error::{check_probability, invalid, OptimError};
use crate::problem::Variable;
use crate::rng::Rng;

pub use crate::nondominated::non_dominated_fronts;
use crate::nondominated::total_order_key;

/// Crowding distance given to boundary points. pymoo replaces their infinite distance by
/// 1e14; doing the same keeps every stored value finite (JSON has no infinity).
pub const BOUNDARY_CROWDING: f64 = 1e14;

/// Simulated binary crossover (Deb & Agrawal 1995) in pymoo's bounded form.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sbx {
    /// Distribution index η_c (pymoo default 15).
    pub eta: f64,
    /// Probability that a pair of parents is crossed at all (pymoo `prob`, default 0.9).
    pub probability: f64,
    /// Probability that a variable of a crossed pair takes part (pymoo `prob_var`, 0.5).
    pub variable_probability: f64,
    /// Probability that the two children exchange a crossed variable (pymoo `prob_bin`, 0.5).
    pub swap_probability: f64,
}

impl Default for Sbx {
    fn default() -> Self {
        Self {
            eta: 15.0,
            probability: 0.9,
            variable_probability: 0.5,
            swap_probability: 0.5,
        }
    }
}

/// pymoo's `calc_betaq`: the spread factor for a uniform draw `u`, with the bounded
/// distribution whose tail is cut at the variable's bound (β is the bound distance ratio).
fn sbx_betaq(beta: f64, u: f64, eta: f64) -> f64 {
    let alpha = 2.0 - beta.powf(-(eta + 1.0));
    if u <= 1.0 / alpha {
        (u * alpha).powf(1.0 / (eta + 1.0))
    } else {
        (1.0 / (2.0 - u * alpha)).powf(1.0 / (eta + 1.0))
    }
}

impl Sbx {
    pub(crate) fn validate(&self) -> Result<(), OptimError> {
        if !(self.eta.is_finite() && self.eta >= 0.0) {
            return Err(invalid("sbx.eta", "must be a finite number ≥ 0"));
        }
        check_probability("sbx.probability", self.probability)?;
        check_probability("sbx.variable_probability", self.variable_probability)?;
        check_probability("sbx.swap_probability", self.swap_probability)
    }

    /// Two children of `p1` and `p2` (pymoo `cross_sbx`). Variables whose parents are closer
    /// than 1e-14 are copied; children are clipped to the bounds.
    pub(crate) fn cross(
        &self,
        rng: &mut Rng,
        vars: &[Variable],
        p1: &[f64],
        p2: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let mut c1 = p1.to_vec();
        let mut c2 = p2.to_vec();
        if !rng.chance(self.probability) {
            return (c1, c2);
        }
        for (i, v) in vars.iter().enumerate() {
            if !rng.chance(self.variable_probability) || (p1[i] - p2[i]).abs() <= 1e-14 {
                continue;
            }
            let (y1, y2) = (p1[i].min(p2[i]), p1[i].max(p2[i]));
            let delta = y2 - y1;
            let u = rng.next_f64();
            let beta_low = 1.0 + 2.0 * (y1 - v.lower) / delta;
            let mut a = 0.5 * ((y1 + y2) - sbx_betaq(beta_low, u, self.eta) * delta);
            let beta_high = 1.0 + 2.0 * (v.upper - y2) / delta;
            let mut b = 0.5 * ((y1 + y2) + sbx_betaq(beta_high, u, self.eta) * delta);
            if rng.chance(self.swap_probability) {
                std::mem::swap(&mut a, &mut b);
            }
            c1[i] = a.clamp(v.lower, v.upper);
            c2[i] = b.clamp(v.lower, v.upper);
        }
        (c1, c2)
    }
}

/// Polynomial mutation (Deb & Goyal 1996) in pymoo's bounded form (`mut_pm`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolynomialMutation {
    /// Distribution index η_m (pymoo default 20).
    pub eta: f64,
    /// Probability that an individual is mutated at all (pymoo `PM(prob=0.9)`).
    pub probability: f64,
    /// Per-variable probability; `None` means pymoo's `min(0.5, 1/n_var)`.
    pub variable_probability: Option<f64>,
}

impl Default for PolynomialMutation {
    fn default() -> Self {
        Self {
            eta: 20.0,
            probability: 0.9,
            variable_probability: None,
        }
    }
}

impl PolynomialMutation {
    pub(crate) fn validate(&self) -> Result<(), OptimError> {
        if !(self.eta.is_finite() && self.eta >= 0.0) {
            return Err(invalid("mutation.eta", "must be a finite number ≥ 0"));
        }
        check_probability("mutation.probability", self.probability)?;
        match self.variable_probability {
            Some(p) => check_probability("mutation.variable_probability", p),
            None => Ok(()),
        }
    }

    /// Mutates `x` in place and then rounds integer variables (pymoo's `RoundingRepair`).
    pub(crate) fn mutate(&self, rng: &mut Rng, vars: &[Variable], x: &mut [f64]) {
        let p_var = self
            .variable_probability
            .unwrap_or((1.0 / vars.len() as f64).min(0.5));
        if rng.chance(self.probability) {
            let mut_pow = 1.0 / (self.eta + 1.0);
            for (xi, v) in x.iter_mut().zip(vars) {
                if !rng.chance(p_var) {
                    continue;
                }
                let range = v.upper - v.lower;
                let delta1 = (*xi - v.lower) / range;
                let delta2 = (v.upper - *xi) / range;
                let u = rng.next_f64();
                let deltaq = if u <= 0.5 {
                    let val = 2.0 * u + (1.0 - 2.0 * u) * (1.0 - delta1).powf(self.eta + 1.0);
                    val.powf(mut_pow) - 1.0
                } else {
                    let val =
                        2.0 * (1.0 - u) + 2.0 * (u - 0.5) * (1.0 - delta2).powf(self.eta + 1.0);
                    1.0 - val.powf(mut_pow)
                };
                *xi = (*xi + deltaq * range).clamp(v.lower, v.upper);
            }
        }
        for (xi, v) in x.iter_mut().zip(vars) {
            *xi = v.repair(*xi);
        }
    }
}

/// pymoo's crowding distance (`calc_crowding_distance` with duplicate filtering): for each
/// objective the gap between a point's two neighbours, normalised by the objective's range,
/// averaged over objectives. Boundary points get [`BOUNDARY_CROWDING`]; exact duplicates in
/// objective space get 0 after their first occurrence, so that survival drops them first.
pub fn crowding_distance(objectives: &[&[f64]]) -> Vec<f64> {
    let n = objectives.len();
    if n <= 2 {
        return vec![BOUNDARY_CROWDING; n];
    }
    let m = objectives[0].len();
    // Every point by its first objective, ties by index: this finds the repeated points and,
    // restricted to the others, is already the first objective's sorted order.
    let mut by_first: Vec<(u64, usize)> = objectives
        .iter()
        .enumerate()
        .map(|(i, o)| (o.first().map_or(0, |&v| total_order_key(v)), i))
        .collect();
    by_first.sort_unstable();
    let first = first_occurrences(objectives, &by_first);
    let unique: Vec<usize> = (0..n).filter(|&i| first[i]).collect();
    let mut position = vec![0; n];
    for (pos, &i) in unique.iter().enumerate() {
        position[i] = pos;
    }
    let mut cd = vec![0.0; unique.len()];
    let mut order: Vec<usize> = by_first
        .iter()
        .filter(|&&(_, i)| first[i])
        .map(|&(_, i)| position[i])
        .collect();
    let mut keyed: Vec<(u64, usize)> = Vec::with_capacity(unique.len());
    (0..m).for_each(|k| {
        let value = |pos: usize| objectives[unique[pos]][k];
        if k > 0 {
            keyed.clear();
            keyed.extend((0..unique.len()).map(|pos| (total_order_key(value(pos)), pos)));
            keyed.sort_unstable();
            order.clear();
            order.extend(keyed.iter().map(|&(_, pos)| pos));
        }
        add_gaps(&value, &order, &mut cd);
    });
    let mut out = vec![0.0; n];
    for (u, &i) in unique.iter().enumerate() {
        let d = cd[u] / m as f64;
        out[i] = if d.is_finite() { d } else { BOUNDARY_CROWDING };
    }
    out
}

/// Adds to `cd` each point's gap between its neighbours in one objective, normalised by the
/// objective's range (infinite at the ends). `order` lists the points by increasing value,
/// equal values in their order (as pymoo's stable mergesort).
fn add_gaps(value: &dyn Fn(usize) -> f64, order: &[usize], cd: &mut [f64]) {
    let at = |rank: usize| value(order[rank]);
    let norm = at(order.len() - 1) - at(0);
    for rank in 0..order.len() {
        let gap = if norm <= 0.0 {
            0.0
        } else if rank == 0 || rank + 1 == order.len() {
            f64::INFINITY
        } else {
            (at(rank + 1) - at(rank - 1)) / norm
        };
        cd[order[rank]] += gap;
    }
}

/// Whether each point equals (`==`) no point of smaller index. Equal points have equal first
/// objectives, so only points in one run of equal first objectives in `by_first` (the
/// points sorted by it) are compared; −0 and +0, equal under `==`, are adjacent in that
/// order; a point with NaN equals nothing.
fn first_occurrences(objectives: &[&[f64]], by_first: &[(u64, usize)]) -> Vec<bool> {
    let mut first = vec![true; objectives.len()];
    let leading = |i: usize| objectives[i].first();
    for run in by_first.chunk_by(|a, b| leading(a.1) == leading(b.1)) {
        for &(_, i) in run {
            first[i] = run
                .iter()
                .all(|&(_, j)| j >= i || objectives[j] != objectives[i]);
        }
    }
    first
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crowding_of_evenly_spaced_front() {
        // Points on f2 = 1 - f1 at f1 = 0, 0.25, 0.5, 0.75, 1: interior gap 0.5 of range 1 in
        // each objective, averaged over two objectives → 0.5.
        let pts: Vec<Vec<f64>> = (0..5)
            .map(|i| vec![i as f64 / 4.0, 1.0 - i as f64 / 4.0])
            .collect();
        let refs: Vec<&[f64]> = pts.iter().map(|p| p.as_slice()).collect();
        let cd = crowding_distance(&refs);
        assert_eq!(cd[0], BOUNDARY_CROWDING);
        assert_eq!(cd[4], BOUNDARY_CROWDING);
        for d in &cd[1..4] {
            assert!((d - 0.5).abs() < 1e-12);
        }
    }

    #[test]
    fn fronts_of_a_small_set() {
        let pts = [
            vec![1.0, 1.0],
            vec![2.0, 2.0],
            vec![0.5, 3.0],
            vec![3.0, 3.0],
            vec![2.0, 0.5],
        ];
        let refs: Vec<&[f64]> = pts.iter().map(|p| p.as_slice()).collect();
        let fronts = non_dominated_fronts(&refs, usize::MAX);
        assert_eq!(fronts, vec![vec![0, 2, 4], vec![1], vec![3]]);
    }

    #[test]
    fn operators_respect_bounds_and_integers() {
        let vars = [
            Variable::continuous(0.0, 1.0),
            Variable::integer(12.0, 36.0),
        ];
        let mut rng = Rng::new(3);
        let sbx = Sbx::default();
        let pm = PolynomialMutation {
            variable_probability: Some(1.0),
            ..Default::default()
        };
        for _ in 0..2000 {
            let p1 = [rng.next_f64(), 12.0 + rng.below(25) as f64];
            let p2 = [rng.next_f64(), 12.0 + rng.below(25) as f64];
            let (mut c1, c2) = sbx.cross(&mut rng, &vars, &p1, &p2);
            assert!(c2
                .iter()
                .zip(&vars)
                .all(|(x, v)| *x >= v.lower && *x <= v.upper));
            pm.mutate(&mut rng, &vars, &mut c1);
            assert!((0.0..=1.0).contains(&c1[0]));
            assert!(c1[1].fract() == 0.0 && (12.0..=36.0).contains(&c1[1]));
        }
    }
}
