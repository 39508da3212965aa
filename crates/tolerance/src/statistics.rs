//! Summary statistics of a sampled metric with bootstrap confidence intervals (MODEL.md §10
//! "Statistics"). A metric that does not occur (a rubbing speed beyond the top speed) is +∞:
//! it sorts last, makes the mean, sd and max +∞ and a quantile +∞ exactly when the
//! interpolation touches it, and never produces a NaN.

use serde::{Deserialize, Serialize};
use wetclutch_optim::Rng;

/// Bootstrap resamples behind every confidence interval.
pub const BOOTSTRAP_RESAMPLES: usize = 1000;

/// The probability each confidence interval leaves out on either side: the intervals are
/// the 5 % and 95 % percentiles of the bootstrap distribution, a 90 % confidence level.
pub const CONFIDENCE_TAIL: f64 = 0.05;

/// Reads a number that JSON wrote as `null`, as +∞. A metric that does not occur is +∞ (the
/// module docs), JSON has no infinity, and `serde_json` writes every non-finite number as
/// `null`; +∞ is the only non-finite value a summary holds (NaN and −∞ are refused by
/// [`summarize`]), so a stored summary reads back as it was written.
fn null_is_infinite<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(deserializer)?.unwrap_or(f64::INFINITY))
}

/// A closed interval [low, high].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Interval {
    #[serde(deserialize_with = "null_is_infinite")]
    pub low: f64,
    #[serde(deserialize_with = "null_is_infinite")]
    pub high: f64,
}

/// The statistics of one metric over a study's samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Summary {
    /// The arithmetic mean (+∞ if any value is).
    #[serde(deserialize_with = "null_is_infinite")]
    pub mean: f64,
    /// The sample standard deviation with Bessel's correction (ddof = 1, numpy's
    /// `std(ddof=1)`): the estimate of the population's spread; 0 for a single value, +∞ if
    /// any value is +∞.
    #[serde(deserialize_with = "null_is_infinite")]
    pub sd: f64,
    #[serde(deserialize_with = "null_is_infinite")]
    pub min: f64,
    #[serde(deserialize_with = "null_is_infinite")]
    pub max: f64,
    #[serde(deserialize_with = "null_is_infinite")]
    pub p05: f64,
    #[serde(deserialize_with = "null_is_infinite")]
    pub p25: f64,
    #[serde(deserialize_with = "null_is_infinite")]
    pub p50: f64,
    #[serde(deserialize_with = "null_is_infinite")]
    pub p75: f64,
    #[serde(deserialize_with = "null_is_infinite")]
    pub p95: f64,
    /// 90 % confidence intervals: percentile bootstrap over [`BOOTSTRAP_RESAMPLES`] seeded
    /// resamples (with replacement, of the sample's size).
    pub mean_ci: Interval,
    pub p05_ci: Interval,
    pub p50_ci: Interval,
    pub p95_ci: Interval,
}

/// A sample or an output vector that cannot be summarised. The message names the field.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum StatisticsError {
    #[error("values: the sample is empty")]
    Empty,
    #[error("values[{index}]: is NaN")]
    NotANumber { index: usize },
    #[error("values[{index}]: is -inf (only +inf, a metric that does not occur, is allowed)")]
    NegativeInfinity { index: usize },
    #[error("outputs: expected {expected} values (one per plan row), got {got}")]
    Length { expected: usize, got: usize },
    #[error("outputs[{index}]: must be finite for the sensitivity indices, got {value}")]
    NotFinite { index: usize, value: String },
}

/// numpy's default quantile (`np.quantile(a, p)`, method "linear", Hyndman and Fan's
/// definition 7) of an ascending slice: h = (n − 1)·p, then linear interpolation between the
/// order statistics ⌊h⌋ and ⌊h⌋ + 1, computed as numpy's `_lerp` does (a + (b − a)·t, or
/// b − (b − a)·(1 − t) when t ≥ ½) so that the results agree with numpy to the last bit.
/// p is clamped into [0, 1]. With +∞ values: a quantile whose interpolation involves +∞ with
/// a non-zero weight is +∞, one that lands exactly on a finite order statistic is that
/// value. An empty slice gives NaN (there is no quantile; [`summarize`] reports it as an
/// error).
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    let h = (n - 1) as f64 * p.clamp(0.0, 1.0);
    let below = (h.floor() as usize).min(n - 1);
    let above = (below + 1).min(n - 1);
    let t = h - below as f64;
    let (a, b) = (sorted[below], sorted[above]);
    if t == 0.0 || a == b {
        a
    } else if b == f64::INFINITY {
        b
    } else if t >= 0.5 {
        b - (b - a) * (1.0 - t)
    } else {
        a + (b - a) * t
    }
}

/// The summary of a sample in any order, +∞ allowed (see the module doc). Deterministic for a
/// seed: the bootstrap draws from `wetclutch_optim::Rng::new(seed)`. An empty sample, a NaN
/// or a −∞ is an error naming the value.
pub fn summarize(values: &[f64], seed: u64) -> Result<Summary, StatisticsError> {
    if values.is_empty() {
        return Err(StatisticsError::Empty);
    }
    for (index, &v) in values.iter().enumerate() {
        if v.is_nan() {
            return Err(StatisticsError::NotANumber { index });
        }
        if v == f64::NEG_INFINITY {
            return Err(StatisticsError::NegativeInfinity { index });
        }
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let mean = shifted_mean(&sorted);
    let sd = if mean == f64::INFINITY {
        f64::INFINITY
    } else if n == 1 {
        0.0
    } else {
        (sorted.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    };

    // Percentile bootstrap. A resample is a multiset of the sample's values: drawing the
    // multiplicity of each sorted value and expanding them in order gives the sorted
    // resample without sorting (O(n) per resample).
    let mut rng = Rng::new(seed);
    let mut counts = vec![0usize; n];
    let mut resample = Vec::with_capacity(n);
    let mut boot: [Vec<f64>; 4] = std::array::from_fn(|_| Vec::with_capacity(BOOTSTRAP_RESAMPLES));
    for _ in 0..BOOTSTRAP_RESAMPLES {
        counts.iter_mut().for_each(|c| *c = 0);
        for _ in 0..n {
            counts[rng.below(n)] += 1;
        }
        resample.clear();
        for (&v, &c) in sorted.iter().zip(&counts) {
            resample.extend(std::iter::repeat_n(v, c));
        }
        boot[0].push(shifted_mean(&resample));
        boot[1].push(quantile(&resample, 0.05));
        boot[2].push(quantile(&resample, 0.50));
        boot[3].push(quantile(&resample, 0.95));
    }
    let [mean_ci, p05_ci, p50_ci, p95_ci] = boot.map(|mut b| percentile_interval(&mut b));

    Ok(Summary {
        mean,
        sd,
        min: sorted[0],
        max: sorted[n - 1],
        p05: quantile(&sorted, 0.05),
        p25: quantile(&sorted, 0.25),
        p50: quantile(&sorted, 0.50),
        p75: quantile(&sorted, 0.75),
        p95: quantile(&sorted, 0.95),
        mean_ci,
        p05_ci,
        p50_ci,
        p95_ci,
    })
}

/// The mean of a non-empty slice of numbers that are finite or +∞: +∞ if any value is;
/// otherwise x₀ + Σ(xᵢ − x₀)/n, which is exactly x₀ for a constant sample (a plain Σxᵢ/n is
/// not: a zero-width study must reproduce the nominal value bit for bit) and loses less to
/// cancellation when the values sit far from zero.
pub fn shifted_mean(values: &[f64]) -> f64 {
    if values.contains(&f64::INFINITY) {
        return f64::INFINITY;
    }
    let x0 = values[0];
    x0 + values.iter().map(|v| v - x0).sum::<f64>() / values.len() as f64
}

/// The 90 % percentile interval of bootstrap replicates: their [`CONFIDENCE_TAIL`] and
/// 1 − [`CONFIDENCE_TAIL`] quantiles (numpy's linear definition, [`quantile`]). Sorts the
/// replicates in place.
pub(crate) fn percentile_interval(replicates: &mut [f64]) -> Interval {
    replicates.sort_by(f64::total_cmp);
    Interval {
        low: quantile(replicates, CONFIDENCE_TAIL),
        high: quantile(replicates, 1.0 - CONFIDENCE_TAIL),
    }
}
