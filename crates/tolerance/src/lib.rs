//! The numerical side of tolerance studies (MODEL.md §10): input distributions, seeded
//! (quasi-)random unit samples, summary statistics with bootstrap confidence intervals, and
//! Sobol' sensitivity indices by Saltelli's scheme.
//!
//! Pure, synchronous and deterministic: no I/O, no async, no threads, no knowledge of
//! clutches. Every function works on plain numbers, so the same code serves any model: the
//! caller maps a unit sample through [`Distribution::inverse_cdf`], evaluates its function on
//! each row, and hands the outputs back to [`summarize`] or [`SaltelliPlan::indices`].
//! Randomness comes only from `wetclutch_optim::Rng` (xoshiro256**) seeded by the caller: the
//! same seed gives the same numbers, bit for bit, on any machine and thread count.
//!
//! # Modules
//! - [`distribution`]: normal (truncated), uniform, triangular and lognormal inverse CDFs,
//!   on the normal CDF and quantile of `normal` (Cody's ANORM, Wichura's AS 241).
//! - [`sampling`]: the Sobol' sequence (Joe–Kuo direction numbers, Gray-code order) with a
//!   linear matrix scramble and digital shift, or plain Monte Carlo.
//! - [`statistics`]: numpy's linear quantile and the percentile-bootstrap summary.
//! - [`sensitivity`]: the Saltelli plan and the Saltelli 2010 / Jansen 1999 estimators.
//!
//! # The API agreed with the service (plans/tolerance-api.md), as built
//! ```text
//! enum Distribution { Normal { mean, sd, low, high }, Uniform { low, high },
//!                     Triangular { low, mode, high }, Lognormal { median, sigma_log } }
//!   fn validate(&self) -> Result<(), DistributionError>     // error names the parameter
//!   fn inverse_cdf(&self, u: f64) -> f64                    // zero width: the value exactly
//!   fn support(&self) -> (f64, f64)
//!   fn fixed_value(&self) -> Option<f64>
//! struct DistributionError { parameter: &'static str, message: String }
//!
//! enum Method { Sobol, Random }                             // serde snake_case, default Sobol
//! const MAX_DIMENSIONS: usize = 256;  const MAX_SAMPLES: usize = 1 << 20;
//! fn unit_sample(method, dims, n, seed) -> Result<Vec<Vec<f64>>, SamplingError>
//! struct SobolSequence;  fn new(dims) -> Result<Self, SamplingError>;  fn point(&self, u32) -> Vec<f64>
//!
//! struct Interval { low, high }
//! struct Summary { mean, sd, min, max, p05, p25, p50, p75, p95,
//!                  mean_ci, p05_ci, p50_ci, p95_ci }
//! fn quantile(sorted: &[f64], p: f64) -> f64
//! fn summarize(values: &[f64], seed: u64) -> Result<Summary, StatisticsError>
//!
//! struct SaltelliPlan;
//!   fn new(method, dims, n, seed, factors: Vec<Vec<usize>>) -> Result<Self, SamplingError>
//!   fn rows(&self) -> Vec<Vec<f64>>     // A, B, then A_B^(f) per factor: n·(factors + 2)
//!   fn n(&self) -> usize;  fn dims(&self) -> usize;  fn factors(&self) -> &[Vec<usize>]
//!   fn indices(&self, outputs: &[f64], seed: u64) -> Result<Vec<FactorIndices>, StatisticsError>
//! struct FactorIndices { first_order, first_order_ci, total, total_ci }
//! ```
//! Deviations from the plan, each for a reason:
//! - `SobolSequence::point` takes a `u32` index: 32-bit direction numbers define 2³² points,
//!   and a `u64` would silently repeat them beyond.
//! - `SaltelliPlan` also has `dims()` and `factors()`; the plan's "rows of A alone" is
//!   `rows()[..n()]`, which equals `unit_sample(method, dims, n, seed)` exactly (samples fill
//!   dimension by dimension), so a study with sensitivity shares its plain sample.
//! - `Distribution` is `Copy` and serialises with the tag `distribution`. The normal's
//!   truncation interval may lie anywhere its probability is representable (≥ 2.2·10⁻³⁰⁸),
//!   also away from the mean: the service checks the mean against the input's valid range.
//! - `Method` derives `Default` (Sobol, MODEL.md §10's default).
//! - `StatisticsError::NotFinite` is what `indices` returns for a non-finite output (MODEL.md
//!   §10: a rubbing speed enters the indices capped at the top speed, so the caller caps it).

pub mod distribution;
mod normal;
pub mod sampling;
pub mod sensitivity;
pub mod statistics;

pub use distribution::{Distribution, DistributionError};
pub use sampling::{
    unit_sample, Method, SamplingError, SobolSequence, MAX_DIMENSIONS, MAX_SAMPLES,
};
pub use sensitivity::{FactorIndices, SaltelliPlan};
pub use statistics::{quantile, shifted_mean, summarize, Interval, StatisticsError, Summary};
