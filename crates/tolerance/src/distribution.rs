//! The input distributions of a tolerance study and their inverse CDFs (MODEL.md §10
//! "Inputs"): a unit sample u ∈ (0, 1) becomes an input value x = F⁻¹(u), so that a
//! stratified unit sample stays stratified in every input.

use serde::{Deserialize, Serialize};

use crate::normal;

/// One input's distribution. Serialised with the tag `distribution`
/// (`{"distribution": "uniform", "low": 0.18, "high": 0.22}`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(tag = "distribution", rename_all = "snake_case")]
pub enum Distribution {
    /// Normal(mean, sd) truncated to [low, high] (either may be infinite): the density is the
    /// normal's, renormalised over the interval.
    Normal {
        mean: f64,
        sd: f64,
        low: f64,
        high: f64,
    },
    /// Uniform on [low, high].
    Uniform { low: f64, high: f64 },
    /// Triangular on [low, high] with its peak at `mode`.
    Triangular { low: f64, mode: f64, high: f64 },
    /// exp(N(ln median, sigma_log²)): a positive quantity whose logarithm is normal.
    Lognormal { median: f64, sigma_log: f64 },
}

/// A distribution parameter that is out of its domain.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{parameter}: {message}")]
pub struct DistributionError {
    /// The parameter's name as serialised (`"sd"`, `"low"`, `"mode"`, ...).
    pub parameter: &'static str,
    /// What is wrong with it.
    pub message: String,
}

fn error(parameter: &'static str, message: impl Into<String>) -> DistributionError {
    DistributionError {
        parameter,
        message: message.into(),
    }
}

/// A finite number, or the error naming it.
fn finite(parameter: &'static str, value: f64) -> Result<(), DistributionError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(error(
            parameter,
            format!("must be a finite number, got {value}"),
        ))
    }
}

/// `low <= high` for an interval's ends (NaN already excluded).
fn ordered(low: f64, high: f64) -> Result<(), DistributionError> {
    if low <= high {
        Ok(())
    } else {
        Err(error(
            "high",
            format!("must be at least low ({low}), got {high}"),
        ))
    }
}

impl Distribution {
    /// Checks every parameter: finite numbers (a normal's `low`/`high` may be ∓∞, not NaN),
    /// `sd >= 0`, `low <= high`, `low <= mode <= high`, `median > 0`, `sigma_log >= 0`, and
    /// for the normal a truncation interval whose probability is a normal f64 (at least
    /// 2.2·10⁻³⁰⁸: the interval may lie in a far tail, even away from the mean, but not
    /// beyond about 37 sd; with sd = 0 the mean must lie in it). The error names the
    /// parameter.
    pub fn validate(&self) -> Result<(), DistributionError> {
        match *self {
            Distribution::Normal {
                mean,
                sd,
                low,
                high,
            } => {
                finite("mean", mean)?;
                finite("sd", sd)?;
                if sd < 0.0 {
                    return Err(error("sd", format!("must be at least 0, got {sd}")));
                }
                if low.is_nan() || low == f64::INFINITY {
                    return Err(error(
                        "low",
                        format!("must be a number below +inf, got {low}"),
                    ));
                }
                if high.is_nan() || high == f64::NEG_INFINITY {
                    return Err(error(
                        "high",
                        format!("must be a number above -inf, got {high}"),
                    ));
                }
                ordered(low, high)?;
                if sd == 0.0 && !(low..=high).contains(&mean) {
                    return Err(error(
                        "mean",
                        format!("with sd 0 the value is the mean, which must lie inside [{low}, {high}], got {mean}"),
                    ));
                }
                if self.fixed_value().is_none()
                    && truncated_mass(mean, sd, low, high) < f64::MIN_POSITIVE
                {
                    // Name the end that cuts the mass away: the interval lies far above the
                    // mean (low), far below it (high), or is too narrow for the spread (sd).
                    let parameter = if low > mean {
                        "low"
                    } else if high < mean {
                        "high"
                    } else {
                        "sd"
                    };
                    return Err(error(
                        parameter,
                        format!("[{low}, {high}] holds no probability the arithmetic can represent under a normal of mean {mean} and sd {sd}"),
                    ));
                }
                Ok(())
            }
            Distribution::Uniform { low, high } => {
                finite("low", low)?;
                finite("high", high)?;
                ordered(low, high)
            }
            Distribution::Triangular { low, mode, high } => {
                finite("low", low)?;
                finite("mode", mode)?;
                finite("high", high)?;
                ordered(low, high)?;
                if mode < low || mode > high {
                    return Err(error(
                        "mode",
                        format!("must lie inside [low, high] = [{low}, {high}], got {mode}"),
                    ));
                }
                Ok(())
            }
            Distribution::Lognormal { median, sigma_log } => {
                finite("median", median)?;
                finite("sigma_log", sigma_log)?;
                if median <= 0.0 {
                    return Err(error(
                        "median",
                        format!("must be greater than 0, got {median}"),
                    ));
                }
                if sigma_log < 0.0 {
                    return Err(error(
                        "sigma_log",
                        format!("must be at least 0, got {sigma_log}"),
                    ));
                }
                Ok(())
            }
        }
    }

    /// The inverse CDF F⁻¹(u) for u in [0, 1] (u = 0 and 1 give the support's ends), of a
    /// distribution that passed [`validate`](Self::validate). A zero-width distribution
    /// returns its value bit for bit ([`fixed_value`](Self::fixed_value)); every result is
    /// clamped into [`support`](Self::support) so that rounding never leaves it.
    ///
    /// - normal: mean + sd·Φ⁻¹(Φ(α) + u·Z), α = (low − mean)/sd, β = (high − mean)/sd,
    ///   Z = Φ(β) − Φ(α), evaluated on the side of the mean where the probability is at most
    ///   ½ (upper side: −Φ⁻¹(Q(β) + (1 − u)·Z), Q(x) = Φ(−x)), so that a truncation far in a
    ///   tail keeps full precision;
    /// - uniform: low + u·(high − low);
    /// - triangular: low + √(u·(high − low)·(mode − low)) for u ≤ (mode − low)/(high − low),
    ///   else high − √((1 − u)·(high − low)·(high − mode));
    /// - lognormal: median·exp(sigma_log·Φ⁻¹(u)).
    pub fn inverse_cdf(&self, u: f64) -> f64 {
        if let Some(value) = self.fixed_value() {
            return value;
        }
        let (low_end, high_end) = self.support();
        let x = match *self {
            Distribution::Normal {
                mean,
                sd,
                low,
                high,
            } => mean + sd * truncated_standard_quantile((low - mean) / sd, (high - mean) / sd, u),
            Distribution::Uniform { low, high } => low + u * (high - low),
            Distribution::Triangular { low, mode, high } => {
                let width = high - low;
                if u * width <= mode - low {
                    low + (u * width * (mode - low)).sqrt()
                } else {
                    high - ((1.0 - u) * width * (high - mode)).sqrt()
                }
            }
            Distribution::Lognormal { median, sigma_log } => {
                median * (sigma_log * normal::quantile(u)).exp()
            }
        };
        x.clamp(low_end, high_end)
    }

    /// The closed interval of values the distribution can produce: [low, high] for the
    /// normal (so (−∞, ∞) untruncated), uniform and triangular; (0, ∞) for the lognormal;
    /// [v, v] for a zero-width distribution of value v.
    pub fn support(&self) -> (f64, f64) {
        if let Some(value) = self.fixed_value() {
            return (value, value);
        }
        match *self {
            Distribution::Normal { low, high, .. }
            | Distribution::Uniform { low, high }
            | Distribution::Triangular { low, high, .. } => (low, high),
            Distribution::Lognormal { .. } => (0.0, f64::INFINITY),
        }
    }

    /// `Some(value)` when the distribution has zero width (sd = 0 → the mean, low = high →
    /// low, sigma_log = 0 → the median): the input is then held at exactly that value.
    pub fn fixed_value(&self) -> Option<f64> {
        match *self {
            Distribution::Normal {
                mean,
                sd,
                low,
                high,
            } => {
                if sd == 0.0 {
                    Some(mean)
                } else if low == high {
                    Some(low)
                } else {
                    None
                }
            }
            Distribution::Uniform { low, high } | Distribution::Triangular { low, high, .. } => {
                (low == high).then_some(low)
            }
            Distribution::Lognormal { median, sigma_log } => (sigma_log == 0.0).then_some(median),
        }
    }
}

/// The probability of [low, high] under Normal(mean, sd), from the tail on the interval's side
/// of the mean (the complementary form above it), so that far tails keep their precision.
fn truncated_mass(mean: f64, sd: f64, low: f64, high: f64) -> f64 {
    let (alpha, beta) = ((low - mean) / sd, (high - mean) / sd);
    standard_mass(alpha, beta)
}

/// Z = P(α ≤ Z ≤ β) for a standard normal, α ≤ β: Φ(β) − Φ(α) below the mean,
/// Q(α) − Q(β) above it, 1 − Φ(α) − Q(β) across it (Q(x) = Φ(−x)).
fn standard_mass(alpha: f64, beta: f64) -> f64 {
    if beta <= 0.0 {
        normal::cdf(beta) - normal::cdf(alpha)
    } else if alpha >= 0.0 {
        normal::cdf(-alpha) - normal::cdf(-beta)
    } else {
        1.0 - normal::cdf(alpha) - normal::cdf(-beta)
    }
}

/// The u-quantile of a standard normal truncated to [α, β]: z with
/// Φ(z) = Φ(α) + u·Z, equivalently Q(z) = Q(β) + (1 − u)·Z; the form whose probability is at
/// most ½ is inverted (Φ⁻¹ of a number near 1 would have lost its digits to rounding).
fn truncated_standard_quantile(alpha: f64, beta: f64, u: f64) -> f64 {
    let mass = standard_mass(alpha, beta);
    let lower = normal::cdf(alpha) + u * mass;
    if lower <= 0.5 {
        normal::quantile(lower)
    } else {
        -normal::quantile(normal::cdf(-beta) + (1.0 - u) * mass)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_names_the_parameter() {
        let cases = [
            (
                Distribution::Normal {
                    mean: 1.0,
                    sd: -0.1,
                    low: f64::NEG_INFINITY,
                    high: f64::INFINITY,
                },
                "sd",
            ),
            (
                Distribution::Normal {
                    mean: 1.0,
                    sd: 0.1,
                    low: 5.0,
                    high: 6.0,
                },
                "low",
            ),
            (
                Distribution::Normal {
                    mean: 1.0,
                    sd: 0.1,
                    low: -6.0,
                    high: -5.0,
                },
                "high",
            ),
            (
                Distribution::Normal {
                    mean: f64::INFINITY,
                    sd: 0.1,
                    low: 0.0,
                    high: 2.0,
                },
                "mean",
            ),
            (
                Distribution::Normal {
                    mean: 1.0,
                    sd: 0.1,
                    low: f64::NAN,
                    high: 2.0,
                },
                "low",
            ),
            (
                Distribution::Uniform {
                    low: 2.0,
                    high: 1.0,
                },
                "high",
            ),
            (
                Distribution::Uniform {
                    low: 0.0,
                    high: f64::INFINITY,
                },
                "high",
            ),
            (
                Distribution::Triangular {
                    low: 0.0,
                    mode: 3.0,
                    high: 2.0,
                },
                "mode",
            ),
            (
                Distribution::Lognormal {
                    median: 0.0,
                    sigma_log: 0.1,
                },
                "median",
            ),
            (
                Distribution::Lognormal {
                    median: 1.0,
                    sigma_log: f64::NAN,
                },
                "sigma_log",
            ),
        ];
        for (distribution, parameter) in cases {
            let err = distribution.validate().unwrap_err();
            assert_eq!(err.parameter, parameter, "{distribution:?}: {err}");
        }
    }

    #[test]
    fn serialises_with_the_distribution_tag() {
        let d: Distribution = serde_json::from_str(
            r#"{"distribution": "triangular", "low": 1, "mode": 2, "high": 4}"#,
        )
        .unwrap();
        assert_eq!(
            d,
            Distribution::Triangular {
                low: 1.0,
                mode: 2.0,
                high: 4.0
            }
        );
    }
}
