//! Variance-based sensitivity: first-order and total Sobol' indices of inputs and groups of
//! inputs by Saltelli's sampling scheme (MODEL.md §10 "Sensitivity").
//!
//! # References
//! - A. Saltelli, P. Annoni, I. Azzini, F. Campolongo, M. Ratto, S. Tarantola, "Variance based
//!   sensitivity analysis of model output. Design and estimator for the total sensitivity
//!   index", Comput. Phys. Commun. 181 (2010) 259–270: the plan (A, B, A_B^(i)), the
//!   first-order estimator (their table 2, (b)) and, from there, Jansen's total estimator
//!   (table 2, (f); M. J. W. Jansen, Comput. Phys. Commun. 117 (1999) 35–43).
//! - I. M. Sobol', "Global sensitivity indices for nonlinear mathematical models and their
//!   Monte Carlo estimates", Math. Comput. Simul. 55 (2001) 271–280: indices of groups of
//!   variables, estimated exactly like single ones with the group's columns swapped together.

use serde::{Deserialize, Serialize};
use wetclutch_optim::Rng;

use crate::sampling::{check_dims, unit_sample, Method, SamplingError, MAX_DIMENSIONS};
use crate::statistics::{
    percentile_interval, shifted_mean, Interval, StatisticsError, BOOTSTRAP_RESAMPLES,
};

/// Saltelli's plan: A and B are the first and last `dims` columns of one 2·dims-dimensional
/// unit sample of n points; for each factor (a set of columns: one input, or a group such as
/// every gap's clearance) A_B^(f) is A with the factor's columns taken from B. Since samples
/// are filled dimension by dimension, A is exactly `unit_sample(method, dims, n, seed)`.
#[derive(Clone, Debug)]
pub struct SaltelliPlan {
    dims: usize,
    factors: Vec<Vec<usize>>,
    /// n rows of 2·dims columns: A | B.
    sample: Vec<Vec<f64>>,
}

/// The indices of one factor, each with its 90 % bootstrap interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct FactorIndices {
    /// S_f: the share of the output variance the factor explains alone.
    pub first_order: f64,
    pub first_order_ci: Interval,
    /// S_Tf: the share of the variance that involves the factor, alone or with others.
    pub total: f64,
    pub total_ci: Interval,
}

impl SaltelliPlan {
    /// The plan for `dims` inputs and the given factors (each a non-empty set of distinct
    /// columns below `dims`; factors may overlap, e.g. each gap and the group of all gaps).
    /// 2·dims must not exceed [`MAX_DIMENSIONS`]; n and the method as in [`unit_sample`].
    pub fn new(
        method: Method,
        dims: usize,
        n: usize,
        seed: u64,
        factors: Vec<Vec<usize>>,
    ) -> Result<Self, SamplingError> {
        check_dims(dims)?;
        if 2 * dims > MAX_DIMENSIONS {
            return Err(SamplingError::Dimensions {
                dims,
                max: MAX_DIMENSIONS / 2,
            });
        }
        if factors.is_empty() {
            return Err(SamplingError::NoFactors);
        }
        for (factor, columns) in factors.iter().enumerate() {
            let message = if columns.is_empty() {
                Some("a factor needs at least one column".to_string())
            } else if let Some(&c) = columns.iter().find(|&&c| c >= dims) {
                Some(format!("column {c} is not below dims ({dims})"))
            } else {
                (1..columns.len())
                    .find_map(|i| columns[..i].contains(&columns[i]).then(|| columns[i]))
                    .map(|c| format!("column {c} appears twice"))
            };
            if let Some(message) = message {
                return Err(SamplingError::Factor { factor, message });
            }
        }
        let sample = unit_sample(method, 2 * dims, n, seed)?;
        Ok(Self {
            dims,
            factors,
            sample,
        })
    }

    /// Points per matrix (A, B and each A_B^(f) have n rows).
    pub fn n(&self) -> usize {
        self.sample.len()
    }

    /// The number of inputs (columns of each row).
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// The factors, as given.
    pub fn factors(&self) -> &[Vec<usize>] {
        &self.factors
    }

    /// The n·(factors + 2) unit rows to evaluate, in this order: A (n rows, the plain study's
    /// sample), B (n rows), then A_B^(f) for each factor f in order (n rows each).
    pub fn rows(&self) -> Vec<Vec<f64>> {
        let (a, b) = (self.matrix(0), self.matrix(self.dims));
        let mut rows = Vec::with_capacity(self.n() * (self.factors.len() + 2));
        rows.extend(a.iter().cloned());
        rows.extend(b.iter().cloned());
        for factor in &self.factors {
            rows.extend(a.iter().zip(&b).map(|(a_row, b_row)| {
                let mut row = a_row.clone();
                for &c in factor {
                    row[c] = b_row[c];
                }
                row
            }));
        }
        rows
    }

    /// Columns offset..offset + dims of the sample: A (offset 0) or B (offset dims).
    fn matrix(&self, offset: usize) -> Vec<Vec<f64>> {
        self.sample
            .iter()
            .map(|row| row[offset..offset + self.dims].to_vec())
            .collect()
    }

    /// The indices of every factor from the outputs of [`rows`](Self::rows) (same order, one
    /// finite scalar per row), with y = f − c centred on the mean c over A ∪ B (the
    /// estimators' expectations do not change; their variance does, as SALib also centres):
    /// - V = mean over A ∪ B of y² − (mean of y)² (2n values, ddof = 0);
    /// - S_f = mean(y_B·(y_{A_B^f} − y_A)) / V (Saltelli 2010);
    /// - S_Tf = ½·mean((y_A − y_{A_B^f})²) / V (Jansen 1999).
    ///
    /// The 90 % intervals are percentile bootstraps over [`BOOTSTRAP_RESAMPLES`] resamples of
    /// the n row indices, drawn jointly for A, B and every A_B^(f) (and V recomputed per
    /// resample), from `wetclutch_optim::Rng::new(seed)`. V = 0 (a constant output) gives
    /// indices 0 with zero-width intervals, as does any resample with V = 0.
    pub fn indices(
        &self,
        outputs: &[f64],
        seed: u64,
    ) -> Result<Vec<FactorIndices>, StatisticsError> {
        let n = self.n();
        let k = self.factors.len();
        let expected = n * (k + 2);
        if outputs.len() != expected {
            return Err(StatisticsError::Length {
                expected,
                got: outputs.len(),
            });
        }
        if let Some((index, value)) = outputs.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(StatisticsError::NotFinite {
                index,
                value: value.to_string(),
            });
        }
        // Exactly the output's value when the output is constant, so that V = 0 exactly then.
        let centre = shifted_mean(&outputs[..2 * n]);
        let y: Vec<f64> = outputs.iter().map(|v| v - centre).collect();
        let (y_a, y_b) = (&y[..n], &y[n..2 * n]);
        let y_ab: Vec<&[f64]> = (0..k).map(|f| &y[(f + 2) * n..(f + 3) * n]).collect();

        let all: Vec<usize> = (0..n).collect();
        let point = estimate(y_a, y_b, &y_ab, &all);

        let mut rng = Rng::new(seed);
        let mut draw = vec![0usize; n];
        let mut replicates = vec![(Vec::new(), Vec::new()); k];
        for _ in 0..BOOTSTRAP_RESAMPLES {
            draw.iter_mut().for_each(|j| *j = rng.below(n));
            for (f, (first, total)) in estimate(y_a, y_b, &y_ab, &draw).into_iter().enumerate() {
                replicates[f].0.push(first);
                replicates[f].1.push(total);
            }
        }
        Ok(point
            .into_iter()
            .zip(replicates)
            .map(
                |((first_order, total), (mut firsts, mut totals))| FactorIndices {
                    first_order,
                    first_order_ci: percentile_interval(&mut firsts),
                    total,
                    total_ci: percentile_interval(&mut totals),
                },
            )
            .collect())
    }
}

/// (S_f, S_Tf) for every factor over the rows `draw` (indices into the n rows, repeats
/// allowed), from centred outputs.
fn estimate(y_a: &[f64], y_b: &[f64], y_ab: &[&[f64]], draw: &[usize]) -> Vec<(f64, f64)> {
    let m = draw.len() as f64;
    let (mut sum, mut sum_sq) = (0.0, 0.0);
    for &j in draw {
        sum += y_a[j] + y_b[j];
        sum_sq += y_a[j] * y_a[j] + y_b[j] * y_b[j];
    }
    let mean = sum / (2.0 * m);
    let variance = sum_sq / (2.0 * m) - mean * mean;
    y_ab.iter()
        .map(|y_abf| {
            if variance <= 0.0 {
                return (0.0, 0.0);
            }
            let (mut first, mut total) = (0.0, 0.0);
            for &j in draw {
                let d = y_abf[j] - y_a[j];
                first += y_b[j] * d;
                total += d * d;
            }
            (first / m / variance, 0.5 * total / m / variance)
        })
        .collect()
}
