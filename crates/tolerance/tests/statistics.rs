//! Quantiles and summaries (MODEL.md §10 "Statistics") against closed forms and numpy.

use wetclutch_tolerance::{
    quantile, summarize, unit_sample, Distribution, Method, StatisticsError, Summary,
};

/// Hyndman–Fan definition 7 by hand: h = (n − 1)p, x[⌊h⌋] + (h − ⌊h⌋)(x[⌊h⌋+1] − x[⌊h⌋]).
#[test]
fn quantile_is_numpy_linear_by_hand() {
    let x = [1.0, 2.0, 3.0, 4.0];
    assert_eq!(quantile(&x, 0.0), 1.0);
    assert_eq!(quantile(&x, 0.25), 1.75); // h = 0.75
    assert_eq!(quantile(&x, 0.5), 2.5); // h = 1.5
    assert_eq!(quantile(&x, 1.0), 4.0);
    assert_eq!(quantile(&[0.0, 10.0], 0.3), 3.0);
    assert_eq!(quantile(&[7.5], 0.9), 7.5);
    // p outside [0, 1] is clamped; an empty slice has no quantile.
    assert_eq!(quantile(&x, -0.5), 1.0);
    assert_eq!(quantile(&x, 2.0), 4.0);
    assert!(quantile(&[], 0.5).is_nan());
}

/// numpy 2.4.6, `np.quantile(np.sort([0.1, 0.7, 0.2, 3.3, 1.9, 0.45, 2.05]), p)`, bit for bit
/// (numpy interpolates from the upper neighbour when t ≥ ½: 2.924999999999999 at p = 0.95,
/// against the hand value 2.05 + 0.7·1.25 = 2.925).
#[test]
fn quantile_agrees_with_numpy_to_the_bit() {
    let x = [0.1, 0.2, 0.45, 0.7, 1.9, 2.05, 3.3];
    for (p, numpy) in [
        (0.05, 0.13),
        (0.25, 0.325),
        (0.5, 0.7),
        (0.75, 1.974_999_999_999_999_9),
        (0.9, 2.550_000_000_000_000_3),
        (0.95, 2.924_999_999_999_999),
    ] {
        assert_eq!(quantile(&x, p).to_bits(), f64::to_bits(numpy), "p = {p}");
    }
    assert!((quantile(&x, 0.95) - 2.925).abs() < 1e-15);
}

/// +∞ (an event that never happens) sorts last: a quantile that lands on a finite order
/// statistic keeps it, one interpolating towards +∞ is +∞, never NaN (numpy gives NaN for
/// both: 0·∞ and ∞ − ∞ in its lerp).
#[test]
fn quantile_with_infinity() {
    let inf = f64::INFINITY;
    let x = [1.0, 2.0, inf];
    assert_eq!(quantile(&x, 0.25), 1.5);
    assert_eq!(quantile(&x, 0.5), 2.0);
    assert_eq!(quantile(&x, 0.75), inf);
    assert_eq!(quantile(&x, 1.0), inf);
    assert_eq!(quantile(&[inf, inf], 0.5), inf);
}

/// A stored summary reads back as it was written, +∞ included: JSON writes +∞ as `null` (a
/// robust run stores its front designs' studies, whose rubbing speeds may never occur).
#[test]
fn a_summary_with_infinity_survives_json() {
    let inf = f64::INFINITY;
    let s = summarize(&[3000.0, 3500.0, inf, inf], 1).unwrap();
    assert_eq!((s.mean, s.max, s.p95, s.p95_ci.high), (inf, inf, inf, inf));
    assert_eq!(s.min, 3000.0);
    let text = serde_json::to_string(&s).unwrap();
    assert!(text.contains("\"max\":null"), "{text}");
    let back: Summary = serde_json::from_str(&text).unwrap();
    assert_eq!(back, s);
}

/// [1, 2, 3, 4]: mean 2.5, sd with ddof = 1 √(5/3) (Σ(x − 2.5)² = 5 over n − 1 = 3).
#[test]
fn summary_by_hand() {
    let s = summarize(&[3.0, 1.0, 4.0, 2.0], 1).unwrap();
    assert_eq!(s.mean, 2.5);
    assert!((s.sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-15, "{}", s.sd);
    assert_eq!((s.min, s.max), (1.0, 4.0));
    assert_eq!((s.p25, s.p50, s.p75), (1.75, 2.5, 3.25));
    assert!((s.p05 - 1.15).abs() < 1e-15 && (s.p95 - 3.85).abs() < 1e-15);
    for (ci, point) in [
        (s.mean_ci, s.mean),
        (s.p05_ci, s.p05),
        (s.p50_ci, s.p50),
        (s.p95_ci, s.p95),
    ] {
        assert!(ci.low <= point && point <= ci.high, "{ci:?} around {point}");
        assert!(
            ci.low >= 1.0 && ci.high <= 4.0,
            "{ci:?} outside the sample's range"
        );
    }
}

/// A constant sample (every input at zero width) reproduces its value bit for bit in every
/// statistic and every interval, with sd 0.
#[test]
fn constant_sample_is_exact() {
    let value = 0.1 + 0.2; // 0.30000000000000004: a plain Σx/n would not give it back
    let s = summarize(&vec![value; 256], 3).unwrap();
    for v in [
        s.mean,
        s.min,
        s.max,
        s.p05,
        s.p25,
        s.p50,
        s.p75,
        s.p95,
        s.mean_ci.low,
        s.mean_ci.high,
        s.p05_ci.low,
        s.p05_ci.high,
        s.p50_ci.low,
        s.p50_ci.high,
        s.p95_ci.low,
        s.p95_ci.high,
    ] {
        assert_eq!(v.to_bits(), value.to_bits());
    }
    assert_eq!(s.sd, 0.0);
    assert_eq!(summarize(&[value], 3).unwrap().sd, 0.0);
}

fn values(s: &Summary) -> [f64; 17] {
    [
        s.mean,
        s.sd,
        s.min,
        s.max,
        s.p05,
        s.p25,
        s.p50,
        s.p75,
        s.p95,
        s.mean_ci.low,
        s.mean_ci.high,
        s.p05_ci.low,
        s.p05_ci.high,
        s.p50_ci.low,
        s.p50_ci.high,
        s.p95_ci.low,
        s.p95_ci.high,
    ]
}

/// A rubbing speed that never occurs is +∞: 20 of 100 samples. Mean, sd, max and p95 are +∞,
/// the lower quantiles finite, nothing NaN.
#[test]
fn infinity_in_a_sample() {
    let mut sample: Vec<f64> = (1..=80).map(f64::from).collect();
    sample.extend([f64::INFINITY; 20]);
    let s = summarize(&sample, 9).unwrap();
    assert!(values(&s).iter().all(|v| !v.is_nan()), "{s:?}");
    assert_eq!(
        (s.mean, s.sd, s.max),
        (f64::INFINITY, f64::INFINITY, f64::INFINITY)
    );
    assert_eq!(s.p95, f64::INFINITY);
    assert_eq!(s.min, 1.0);
    // h = 99·0.5 = 49.5: between the 50th and 51st values, 50 and 51.
    assert_eq!(s.p50, 50.5);
    // h = 99·0.05 = 4.95: between 5 and 6.
    assert!((s.p05 - 5.95).abs() < 1e-14, "{}", s.p05);
}

/// 4096 scrambled Sobol' points through U(2, 5): the mean's, median's and tails' intervals
/// hold the closed forms 3.5, 3.5, 2 + 3·0.05 and 2 + 3·0.95, the sd is 3/√12 to 0.1 %, and
/// the mean's 90 % interval is as wide as the normal theory says, 2·1.645·σ/√n, to 15 %
/// (1000 resamples estimate a percentile to a few per cent).
#[test]
fn summary_of_a_known_distribution() {
    let d = Distribution::Uniform {
        low: 2.0,
        high: 5.0,
    };
    let n = 4096;
    let sample: Vec<f64> = unit_sample(Method::Sobol, 1, n, 17)
        .unwrap()
        .iter()
        .map(|row| d.inverse_cdf(row[0]))
        .collect();
    let s = summarize(&sample, 17).unwrap();
    let sigma = 3.0 / 12f64.sqrt();
    assert!((s.sd / sigma - 1.0).abs() < 1e-3, "sd {}", s.sd);
    for (ci, truth, name) in [
        (s.mean_ci, 3.5, "mean"),
        (s.p50_ci, 3.5, "p50"),
        (s.p05_ci, 2.15, "p05"),
        (s.p95_ci, 4.85, "p95"),
    ] {
        assert!(
            ci.low <= truth && truth <= ci.high,
            "{name}: {ci:?} misses {truth}"
        );
    }
    let width = s.mean_ci.high - s.mean_ci.low;
    let theory = 2.0 * 1.644_853_626_951_472_2 * sigma / (n as f64).sqrt();
    assert!(
        (width / theory - 1.0).abs() < 0.15,
        "width {width}, theory {theory}"
    );
}

/// Same seed, same numbers; the seed moves only the intervals.
#[test]
fn summary_is_deterministic() {
    let sample: Vec<f64> = (0..500).map(|i| f64::from(i * 37 % 101) * 0.25).collect();
    let a = summarize(&sample, 5).unwrap();
    assert_eq!(a, summarize(&sample, 5).unwrap());
    let b = summarize(&sample, 6).unwrap();
    assert_eq!((a.mean, a.p50, a.p95), (b.mean, b.p50, b.p95));
    assert_ne!(a.mean_ci, b.mean_ci);
    // The order of the values does not matter.
    let mut reversed = sample.clone();
    reversed.reverse();
    assert_eq!(a, summarize(&reversed, 5).unwrap());
}

#[test]
fn bad_samples_are_errors_naming_the_value() {
    assert_eq!(summarize(&[], 0), Err(StatisticsError::Empty));
    let err = summarize(&[1.0, f64::NAN], 0).unwrap_err();
    assert_eq!(err, StatisticsError::NotANumber { index: 1 });
    assert_eq!(err.to_string(), "values[1]: is NaN");
    let err = summarize(&[f64::NEG_INFINITY, 1.0], 0).unwrap_err();
    assert_eq!(err, StatisticsError::NegativeInfinity { index: 0 });
}
