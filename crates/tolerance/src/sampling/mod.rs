//! Unit samples for a tolerance study (MODEL.md §10 "Sampling"): n points in the open unit
//! cube, which the inputs' inverse CDFs map onto the inputs.

mod joe_kuo;
mod sobol;

use serde::{Deserialize, Serialize};
use wetclutch_optim::Rng;

pub use sobol::SobolSequence;

/// How the unit sample is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Randomised quasi-Monte Carlo: a scrambled Sobol' sequence (n a power of two).
    #[default]
    Sobol,
    /// Plain Monte Carlo from the seeded xoshiro256** generator.
    Random,
}

/// The dimensions the embedded Joe–Kuo table covers (a Saltelli plan needs twice its inputs).
pub const MAX_DIMENSIONS: usize = 256;

/// The largest sample the library draws, 2²⁰ (the service allows fewer). The 32-bit Sobol'
/// points have resolution 2⁻³², far finer than 1/n.
pub const MAX_SAMPLES: usize = 1 << 20;

/// A sampling request that cannot be met. The message names the parameter.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SamplingError {
    #[error("dims: must be between 1 and {max}, got {dims}")]
    Dimensions { dims: usize, max: usize },
    #[error("n: must be between 1 and {max}, got {n}")]
    Samples { n: usize, max: usize },
    #[error(
        "n: a Sobol' sample must have a power-of-two size (it is then a balanced net), got {n}"
    )]
    NotPowerOfTwo { n: usize },
    #[error("factors: at least one factor is needed")]
    NoFactors,
    #[error("factors[{factor}]: {message}")]
    Factor { factor: usize, message: String },
}

pub(crate) fn check_dims(dims: usize) -> Result<(), SamplingError> {
    if (1..=MAX_DIMENSIONS).contains(&dims) {
        Ok(())
    } else {
        Err(SamplingError::Dimensions {
            dims,
            max: MAX_DIMENSIONS,
        })
    }
}

/// n points in `dims` dimensions, every coordinate in the open interval (0, 1); row i is
/// point i. Same arguments → same points, bit for bit, on any machine and thread count.
///
/// - [`Method::Sobol`]: the scrambled Sobol' sequence (linear matrix scramble and digital
///   shift seeded by `seed`, see [`SobolSequence`]); n must be a power of two, so that every
///   dimension holds exactly one point in each [k/n, (k+1)/n).
/// - [`Method::Random`]: `wetclutch_optim::Rng::new(seed)`, drawn column by column (all n
///   values of dimension 1, then of dimension 2, ...) as (k + ½)·2⁻⁵³ with k the top 53 bits
///   of each draw, so never 0 or 1.
///
/// Both fill dimension by dimension, so the first d columns do not depend on how many
/// columns follow: a Saltelli plan's matrix A is the plain study's sample for the same seed.
pub fn unit_sample(
    method: Method,
    dims: usize,
    n: usize,
    seed: u64,
) -> Result<Vec<Vec<f64>>, SamplingError> {
    check_dims(dims)?;
    if !(1..=MAX_SAMPLES).contains(&n) {
        return Err(SamplingError::Samples {
            n,
            max: MAX_SAMPLES,
        });
    }
    match method {
        Method::Sobol => {
            if !n.is_power_of_two() {
                return Err(SamplingError::NotPowerOfTwo { n });
            }
            Ok(SobolSequence::new(dims)?.scrambled(n, seed))
        }
        Method::Random => {
            let mut rng = Rng::new(seed);
            let mut rows = vec![vec![0.0; dims]; n];
            for j in 0..dims {
                for row in rows.iter_mut() {
                    row[j] = ((rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
                }
            }
            Ok(rows)
        }
    }
}
