//! The inverse CDFs (MODEL.md §10 "Inputs") against closed forms and high-precision values.

// The reference values keep the 20 digits mpmath printed, so that they can be checked.
#![allow(clippy::excessive_precision)]

use wetclutch_tolerance::Distribution;

/// |got − want| ≤ tol·max(|want|, floor).
fn assert_close(got: f64, want: f64, tol: f64, what: &str) {
    assert!(
        (got - want).abs() <= tol * want.abs().max(1e-300),
        "{what}: got {got}, want {want} (relative error {:e})",
        (got - want).abs() / want.abs()
    );
}

fn standard_normal() -> Distribution {
    Distribution::Normal {
        mean: 0.0,
        sd: 1.0,
        low: f64::NEG_INFINITY,
        high: f64::INFINITY,
    }
}

/// Published quantiles of the standard normal: Φ⁻¹(0.975) = 1.959963984540054 (the 95 %
/// two-sided z value), Φ⁻¹(0.95) = 1.6448536269514722, Φ⁻¹(0.995) = 2.5758293035489004,
/// and far-tail values to 20 digits by mpmath 1.4.1 (`findroot(lambda x: ncdf(x) - mpf(p))`
/// at 60 digits, for the exact binary p).
#[test]
fn untruncated_normal_gives_known_quantiles() {
    let n = standard_normal();
    for (u, z) in [
        (0.975, 1.959_963_984_540_054),
        (0.95, 1.644_853_626_951_472_2),
        (0.995, 2.575_829_303_548_900_4),
        (0.025, -1.959_963_984_540_054_2),
        (1e-10, -6.361_340_902_404_056),
        (1e-20, -9.262_340_089_798_408),
        (1e-300, -37.047_096_299_361_2),
    ] {
        // 1 − u rounds for u near 1 (0.975 is 0.97499999999999997780 in binary): allow that
        // representation error, 2·10⁻¹⁶ relative at these z, on top of ~1e-16 of AS 241.
        assert_close(n.inverse_cdf(u), z, 1e-15, &format!("Φ⁻¹({u:e})"));
    }
    assert_eq!(n.inverse_cdf(0.5), 0.0);
    // Symmetry: F⁻¹(1 − u) = −F⁻¹(u) where 1 − u is exact.
    for u in [0.1, 0.25, 0.375] {
        assert_eq!(n.inverse_cdf(1.0 - u), -n.inverse_cdf(u), "u = {u}");
    }
    assert_eq!(n.inverse_cdf(0.0), f64::NEG_INFINITY);
    assert_eq!(n.inverse_cdf(1.0), f64::INFINITY);
}

/// A non-standard normal is mean + sd·z.
#[test]
fn normal_scales_and_shifts() {
    let n = Distribution::Normal {
        mean: 0.2,
        sd: 0.01,
        low: f64::NEG_INFINITY,
        high: f64::INFINITY,
    };
    assert_close(
        n.inverse_cdf(0.975),
        0.2 + 0.01 * 1.959_963_984_540_054,
        1e-15,
        "0.2 + 0.01·Φ⁻¹(0.975)",
    );
}

/// The truncated normal's quantile x = mean + sd·Φ⁻¹(Φ(α) + u·(Φ(β) − Φ(α))), evaluated by
/// mpmath 1.4.1 at 60 digits (`ncdf` and `findroot`, rounded to 20), including intervals far
/// in either tail, where Φ(α) and Φ(β) agree in all 16 digits of a naive 1 − Q.
#[test]
fn truncated_normal_matches_the_closed_form_also_far_in_the_tails() {
    let inf = f64::INFINITY;
    let cases = [
        (0.2, 0.02, 0.15, 0.3, 0.3, 0.189_761_210_206_350_144_87),
        (0.2, 0.02, 0.15, 0.3, 0.5, 0.200_155_647_612_656_822_01),
        (0.0, 1.0, 8.0, 9.0, 0.5, 8.084_888_899_018_166_433_3),
        (0.0, 1.0, 8.0, 9.0, 0.01, 8.001_237_199_059_591_830_7),
        (0.0, 1.0, 8.0, 9.0, 0.99, 8.546_703_681_127_418_235_6),
        (0.0, 1.0, -30.0, -29.0, 0.7, -29.012_281_968_781_263_022),
        (40.0, 5.0, 0.0, inf, 0.5, 40.000_000_000_000_003_898),
        (40.0, 5.0, 45.0, inf, 0.2, 45.705_258_534_432_008_973),
        (1.0, 2.0, -inf, -20.0, 0.9, -20.019_882_134_169_378_087),
    ];
    for (mean, sd, low, high, u, want) in cases {
        let d = Distribution::Normal {
            mean,
            sd,
            low,
            high,
        };
        d.validate().unwrap();
        // Three functions of ~1e-16 each, and the subtraction mean + sd·z: 1e-14 relative.
        assert_close(
            d.inverse_cdf(u),
            want,
            1e-14,
            &format!("N({mean}, {sd}) on [{low}, {high}] at {u}"),
        );
    }
}

/// Every value of a truncated normal lies in [low, high], the ends included, and the median
/// of a symmetric truncation is the mean.
#[test]
fn truncated_normal_stays_within_its_interval() {
    let d = Distribution::Normal {
        mean: 0.2,
        sd: 0.05,
        low: 0.18,
        high: 0.21,
    };
    let mut previous = f64::NEG_INFINITY;
    for k in 0..=1000 {
        let x = d.inverse_cdf(k as f64 / 1000.0);
        assert!((0.18..=0.21).contains(&x), "u = {k}/1000: {x}");
        assert!(x >= previous, "monotone at u = {k}/1000");
        previous = x;
    }
    assert_eq!(d.inverse_cdf(0.0), 0.18);
    assert_eq!(d.inverse_cdf(1.0), 0.21);
    let symmetric = Distribution::Normal {
        mean: 0.2,
        sd: 0.05,
        low: 0.1,
        high: 0.3,
    };
    assert_close(symmetric.inverse_cdf(0.5), 0.2, 1e-15, "symmetric median");
}

#[test]
fn uniform_is_linear() {
    let d = Distribution::Uniform {
        low: 0.18,
        high: 0.22,
    };
    for (u, want) in [
        (0.0, 0.18),
        (0.25, 0.19),
        (0.5, 0.2),
        (0.75, 0.21),
        (1.0, 0.22),
    ] {
        assert_close(
            d.inverse_cdf(u),
            want,
            1e-15,
            &format!("U(0.18, 0.22) at {u}"),
        );
    }
}

/// F(x) = (x − a)²/((b − a)(c − a)) below the mode c, 1 − (b − x)²/((b − a)(b − c)) above:
/// on [1, 4] with mode 2, F(2) = 1/3, F(1.5) = 0.25/3, F(3) = 1 − 1/6.
#[test]
fn triangular_inverts_its_cdf() {
    let d = Distribution::Triangular {
        low: 1.0,
        mode: 2.0,
        high: 4.0,
    };
    for (u, want) in [
        (0.0, 1.0),
        (0.25 / 3.0, 1.5),
        (1.0 / 3.0, 2.0),
        (5.0 / 6.0, 3.0),
        (1.0, 4.0),
    ] {
        assert_close(d.inverse_cdf(u), want, 1e-15, &format!("triangular at {u}"));
    }
    // A mode at an end: F(x) = ((x − a)/(b − a))² for mode = high.
    let right = Distribution::Triangular {
        low: 0.0,
        mode: 2.0,
        high: 2.0,
    };
    assert_close(right.inverse_cdf(0.25), 1.0, 1e-15, "mode at high");
}

/// median·exp(σ·Φ⁻¹(u)) with the published Φ⁻¹(0.975) = 1.959963984540054.
#[test]
fn lognormal_goes_through_the_normal_quantile() {
    let d = Distribution::Lognormal {
        median: 40.0,
        sigma_log: 0.1,
    };
    assert_eq!(d.inverse_cdf(0.5), 40.0);
    assert_close(
        d.inverse_cdf(0.975),
        40.0 * (0.1_f64 * 1.959_963_984_540_054).exp(),
        1e-15,
        "lognormal at 0.975",
    );
    assert_close(
        d.inverse_cdf(0.025),
        40.0 * (-0.1_f64 * 1.959_963_984_540_054).exp(),
        1e-15,
        "lognormal at 0.025",
    );
    assert_eq!(d.support(), (0.0, f64::INFINITY));
}

/// A zero-width distribution returns its value bit for bit at every u.
#[test]
fn zero_width_returns_the_value_exactly() {
    let value = 0.123_456_789_012_345_67;
    let cases = [
        Distribution::Normal {
            mean: value,
            sd: 0.0,
            low: f64::NEG_INFINITY,
            high: f64::INFINITY,
        },
        Distribution::Normal {
            mean: value,
            sd: 0.3,
            low: value,
            high: value,
        },
        Distribution::Uniform {
            low: value,
            high: value,
        },
        Distribution::Triangular {
            low: value,
            mode: value,
            high: value,
        },
        Distribution::Lognormal {
            median: value,
            sigma_log: 0.0,
        },
    ];
    for d in cases {
        d.validate().unwrap();
        assert_eq!(d.fixed_value(), Some(value), "{d:?}");
        assert_eq!(d.support(), (value, value), "{d:?}");
        for u in [0.0, 1e-12, 0.3, 0.5, 0.999_999, 1.0] {
            assert_eq!(d.inverse_cdf(u).to_bits(), value.to_bits(), "{d:?} at {u}");
        }
    }
    assert_eq!(standard_normal().fixed_value(), None);
}
