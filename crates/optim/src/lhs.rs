//! Optimal Latin hypercube designs (docs/model.md §7 stage 1): a random Latin hypercube improved
//! towards maximin distance by exchanging elements within columns.
//!
//! Each of the `samples` strata of every dimension holds exactly one point; the point's
//! position inside its stratum is random. An element exchange swaps the coordinates of two
//! points in one dimension, which keeps every column a permutation of the strata, so the
//! Latin property survives every step.
//!
//! The search is greedy on the maximin criterion: a swap always moves one point of the
//! currently closest pair (the only move that can raise the minimum distance), and it is kept
//! if it raises the minimum distance, or leaves it unchanged and lowers the Morris–Mitchell
//! criterion φ_p = (Σ d_ij^−p)^(1/p) with p = 50 (Morris & Mitchell 1995), which breaks the
//! ties of the pure maximin criterion by the number and closeness of near-minimal pairs.
//! The minimum distance therefore never decreases.

use serde::{Deserialize, Serialize};

use crate::error::{invalid, OptimError};
use crate::problem::Variable;
use crate::rng::Rng;

/// Morris–Mitchell exponent, used through (d_min²/d²)^(p/2).
const PHI_HALF_P: i32 = 25;

/// Parameters of [`optimal_latin_hypercube`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LhsConfig {
    /// Number of points (docs/model.md §7 default 150).
    pub samples: usize,
    /// Number of dimensions.
    pub dimensions: usize,
    pub seed: u64,
    /// Number of element exchanges tried.
    pub iterations: usize,
}

impl LhsConfig {
    /// `samples` points in `dimensions` dimensions with 20 exchanges tried per point.
    pub fn new(samples: usize, dimensions: usize, seed: u64) -> Self {
        Self {
            samples,
            dimensions,
            seed,
            iterations: 20 * samples,
        }
    }
}

/// An optimised Latin hypercube in the unit cube [0, 1)^d.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatinHypercube {
    /// `samples` points of `dimensions` coordinates in [0, 1).
    pub points: Vec<Vec<f64>>,
    /// Smallest pairwise Euclidean distance of the optimised design.
    pub min_distance: f64,
    /// Smallest pairwise distance of the random starting design.
    pub initial_min_distance: f64,
    /// Exchanges tried and kept.
    pub iterations: usize,
    pub accepted_swaps: usize,
    pub seed: u64,
}

impl LatinHypercube {
    /// The points mapped onto the bounds of `variables` (see [`Variable::from_unit`]: integer
    /// variables are rounded, each integer receiving an equal share of the strata).
    pub fn scale(&self, variables: &[Variable]) -> Result<Vec<Vec<f64>>, OptimError> {
        if self
            .points
            .first()
            .is_some_and(|p| p.len() != variables.len())
        {
            return Err(OptimError::InvalidData(format!(
                "the design has {} dimensions, the problem {} variables",
                self.points[0].len(),
                variables.len()
            )));
        }
        Ok(self
            .points
            .iter()
            .map(|p| {
                p.iter()
                    .zip(variables)
                    .map(|(&u, v)| v.from_unit(u))
                    .collect()
            })
            .collect())
    }
}

fn validate(samples: usize, dimensions: usize) -> Result<(), OptimError> {
    if samples < 2 {
        return Err(invalid(
            "samples",
            format!("must be at least 2, got {samples}"),
        ));
    }
    if dimensions == 0 {
        return Err(invalid("dimensions", "must be at least 1"));
    }
    Ok(())
}

/// A random Latin hypercube from `rng`: an independent random permutation of the strata per
/// dimension and a uniform position inside each stratum.
fn random_design(rng: &mut Rng, samples: usize, dimensions: usize) -> Vec<Vec<f64>> {
    let mut points = vec![vec![0.0; dimensions]; samples];
    for d in 0..dimensions {
        let perm = rng.permutation(samples);
        for (point, stratum) in points.iter_mut().zip(perm) {
            point[d] = (stratum as f64 + rng.next_f64()) / samples as f64;
        }
    }
    points
}

/// The random Latin hypercube that [`optimal_latin_hypercube`] starts from for the same seed.
pub fn random_latin_hypercube(
    samples: usize,
    dimensions: usize,
    seed: u64,
) -> Result<Vec<Vec<f64>>, OptimError> {
    validate(samples, dimensions)?;
    Ok(random_design(&mut Rng::new(seed), samples, dimensions))
}

/// Smallest pairwise Euclidean distance of a point set (infinite for fewer than two points).
pub fn min_distance(points: &[Vec<f64>]) -> f64 {
    let mut best = f64::INFINITY;
    for (i, a) in points.iter().enumerate() {
        for b in &points[i + 1..] {
            best = best.min(squared_distance(a, b));
        }
    }
    best.sqrt()
}

fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Pairwise squared distances, kept up to date under exchanges.
struct Distances {
    n: usize,
    d2: Vec<f64>,
}

impl Distances {
    fn new(points: &[Vec<f64>]) -> Self {
        let n = points.len();
        let mut d2 = vec![0.0; n * n];
        for i in 0..n {
            for j in (i + 1)..n {
                let d = squared_distance(&points[i], &points[j]);
                d2[i * n + j] = d;
                d2[j * n + i] = d;
            }
        }
        Self { n, d2 }
    }

    fn update_row(&mut self, points: &[Vec<f64>], i: usize) {
        for j in 0..self.n {
            if j != i {
                let d = squared_distance(&points[i], &points[j]);
                self.d2[i * self.n + j] = d;
                self.d2[j * self.n + i] = d;
            }
        }
    }

    /// The closest pair and its squared distance.
    fn closest(&self) -> (usize, usize, f64) {
        let mut best = (0, 1, f64::INFINITY);
        for i in 0..self.n {
            for j in (i + 1)..self.n {
                let d = self.d2[i * self.n + j];
                if d < best.2 {
                    best = (i, j, d);
                }
            }
        }
        best
    }

    /// Σ (d_ref² / d²)^(p/2): φ_p^p scaled by d_ref^p, which stays finite for d ≥ d_ref.
    fn phi_scaled(&self, d_ref2: f64) -> f64 {
        let mut sum = 0.0;
        for i in 0..self.n {
            for j in (i + 1)..self.n {
                sum += (d_ref2 / self.d2[i * self.n + j]).powi(PHI_HALF_P);
            }
        }
        sum
    }
}

/// An optimal Latin hypercube in [0, 1)^d: the random design of
/// [`random_latin_hypercube`] for `config.seed`, improved by `config.iterations` element
/// exchanges (see the module documentation).
pub fn optimal_latin_hypercube(config: &LhsConfig) -> Result<LatinHypercube, OptimError> {
    validate(config.samples, config.dimensions)?;
    let (n, dims) = (config.samples, config.dimensions);
    let mut rng = Rng::new(config.seed);
    let mut points = random_design(&mut rng, n, dims);
    let mut dist = Distances::new(&points);
    let (mut ci, mut cj, mut best_d2) = dist.closest();
    let initial_min_distance = best_d2.sqrt();
    let mut best_phi = dist.phi_scaled(best_d2);
    let mut accepted_swaps = 0;

    for _ in 0..config.iterations {
        let a = if rng.chance(0.5) { ci } else { cj };
        let b = (a + 1 + rng.below(n - 1)) % n;
        let k = rng.below(dims);
        let swap = |points: &mut Vec<Vec<f64>>| {
            let t = points[a][k];
            points[a][k] = points[b][k];
            points[b][k] = t;
        };
        swap(&mut points);
        dist.update_row(&points, a);
        dist.update_row(&points, b);
        let (ni, nj, d2) = dist.closest();
        let better = d2 > best_d2 || (d2 == best_d2 && dist.phi_scaled(best_d2) < best_phi);
        if better {
            best_phi = dist.phi_scaled(d2);
            (ci, cj, best_d2) = (ni, nj, d2);
            accepted_swaps += 1;
        } else {
            swap(&mut points);
            dist.update_row(&points, a);
            dist.update_row(&points, b);
        }
    }
    Ok(LatinHypercube {
        points,
        min_distance: best_d2.sqrt(),
        initial_min_distance,
        iterations: config.iterations,
        accepted_swaps,
        seed: config.seed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_latin(points: &[Vec<f64>]) {
        let n = points.len();
        for d in 0..points[0].len() {
            let mut hits = vec![0; n];
            for p in points {
                assert!((0.0..1.0).contains(&p[d]));
                hits[(p[d] * n as f64).floor() as usize] += 1;
            }
            assert!(hits.iter().all(|&h| h == 1), "dimension {d}: {hits:?}");
        }
    }

    #[test]
    fn every_stratum_is_hit_once_and_maximin_improves() {
        let config = LhsConfig::new(150, 8, 42);
        let random = random_latin_hypercube(150, 8, 42).expect("valid sizes");
        let optimal = optimal_latin_hypercube(&config).expect("valid sizes");
        assert_latin(&random);
        assert_latin(&optimal.points);
        assert_eq!(min_distance(&random), optimal.initial_min_distance);
        assert_eq!(min_distance(&optimal.points), optimal.min_distance);
        assert!(
            optimal.min_distance > min_distance(&random),
            "{} vs {}",
            optimal.min_distance,
            min_distance(&random)
        );
        assert!(optimal.accepted_swaps > 0);
    }

    #[test]
    fn integer_scaling_shares_strata_evenly_and_invalid_sizes_are_errors() {
        let lhs = optimal_latin_hypercube(&LhsConfig::new(50, 1, 1)).expect("valid sizes");
        let x = lhs
            .scale(&[Variable::integer(1.0, 5.0)])
            .expect("one dimension");
        for value in 1..=5 {
            assert_eq!(x.iter().filter(|p| p[0] == value as f64).count(), 10);
        }
        assert!(optimal_latin_hypercube(&LhsConfig::new(0, 3, 1)).is_err());
        assert!(optimal_latin_hypercube(&LhsConfig::new(10, 0, 1)).is_err());
        assert!(lhs.scale(&[Variable::continuous(0.0, 1.0); 2]).is_err());
    }
}
