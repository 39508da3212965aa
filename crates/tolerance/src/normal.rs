//! The standard normal distribution's CDF and quantile, to full double precision in both
//! tails (MODEL.md §10 "Distributions": the truncated normal's inverse CDF needs Φ(a) and
//! Φ(b) far in the tails, where 1 − Φ(x) computed as a difference would be all rounding).
//!
//! # References
//! - W. J. Cody, "Rational Chebyshev approximations for the error function", Math. Comp. 23
//!   (1969) 631–637, and ALGORITHM 715 (SPECFUN), ACM TOMS 19 (1993) 22–32, function ANORM:
//!   the coefficients of [`cdf`] (near-minimax rational approximations, at least 18 digits).
//! - M. J. Wichura, "Algorithm AS 241: The percentage points of the normal distribution",
//!   Applied Statistics 37 (1988) 477–484, PPND16: the coefficients of [`quantile`] (about
//!   1 part in 10¹⁶).

// The coefficients are kept with every digit the papers print, so that a reader can check
// the transcription against them.
#![allow(clippy::excessive_precision)]

/// 1/√(2π).
const FRAC_1_SQRT_2PI: f64 = 0.398_942_280_401_432_677_94;

/// Φ(x) = P(Z ≤ x) for a standard normal Z, with full relative precision when Φ(x) is small
/// (x ≪ 0): the upper tail 1 − Φ(x) is `cdf(-x)`, never `1.0 - cdf(x)`.
/// Cody's ANORM: |x| ≤ 0.66291 by a rational function of x²; beyond, the smaller tail
/// exp(−x²/2)·R(|x|) with R rational in |x| (up to √32) or in 1/x² (beyond), and
/// exp(−x²/2) split as exp(−x̃²/2)·exp(−(x−x̃)(x+x̃)/2), x̃ = x rounded down to 1/16, so
/// that squaring a large x loses nothing. Φ underflows to 0 below x ≈ −38.5.
pub(crate) fn cdf(x: f64) -> f64 {
    const A: [f64; 5] = [
        2.235_252_035_460_683_928_7,
        1.610_282_310_685_558_788_1e2,
        1.067_689_485_460_370_958_2e3,
        1.815_498_125_334_356_124_9e4,
        6.568_233_791_820_744_911_3e-2,
    ];
    const B: [f64; 4] = [
        4.720_258_190_468_824_187e1,
        9.760_985_517_377_766_932_2e2,
        1.026_093_220_861_897_820_5e4,
        4.550_778_933_502_672_995_6e4,
    ];
    const C: [f64; 9] = [
        3.989_415_120_881_346_676_4e-1,
        8.883_149_794_388_375_941_2,
        9.350_665_613_217_785_597_9e1,
        5.972_702_763_948_002_622_6e2,
        2.494_537_585_290_372_671_1e3,
        6.848_190_450_536_282_332_6e3,
        1.160_265_143_764_735_012_4e4,
        9.842_714_838_383_978_021_8e3,
        1.076_557_677_372_019_231_7e-8,
    ];
    const D: [f64; 8] = [
        2.226_668_804_432_811_569_1e1,
        2.353_879_017_826_249_986_1e2,
        1.519_377_599_407_554_805e3,
        6.485_558_298_266_760_755e3,
        1.861_557_164_088_509_809_1e4,
        3.490_095_272_114_597_726_6e4,
        3.891_200_328_609_327_141_1e4,
        1.968_542_967_685_999_072_7e4,
    ];
    const P: [f64; 6] = [
        2.158_985_340_579_569_9e-1,
        1.274_011_611_602_473_639e-1,
        2.223_527_787_064_980_7e-2,
        1.421_619_193_227_893_466e-3,
        2.911_287_495_116_879_2e-5,
        2.307_344_176_494_017_303e-2,
    ];
    const Q: [f64; 5] = [
        1.284_260_096_144_911_21,
        4.682_382_124_808_651_18e-1,
        6.598_813_786_892_855_15e-2,
        3.782_396_332_027_582_44e-3,
        7.297_515_550_839_662_05e-5,
    ];
    if x.is_nan() {
        return x;
    }
    let y = x.abs();
    if y <= 0.66291 {
        let xsq = if y > f64::EPSILON / 2.0 { x * x } else { 0.0 };
        let mut num = A[4] * xsq;
        let mut den = xsq;
        for (a, b) in A.iter().zip(&B).take(3) {
            num = (num + a) * xsq;
            den = (den + b) * xsq;
        }
        return 0.5 + x * (num + A[3]) / (den + B[3]);
    }
    if y > 40.0 {
        return if x > 0.0 { 1.0 } else { 0.0 };
    }
    let rational = if y <= 32f64.sqrt() {
        let mut num = C[8] * y;
        let mut den = y;
        for (c, d) in C.iter().zip(&D).take(7) {
            num = (num + c) * y;
            den = (den + d) * y;
        }
        (num + C[7]) / (den + D[7])
    } else {
        let xsq = 1.0 / (y * y);
        let mut num = P[5] * xsq;
        let mut den = xsq;
        for (p, q) in P.iter().zip(&Q).take(4) {
            num = (num + p) * xsq;
            den = (den + q) * xsq;
        }
        (FRAC_1_SQRT_2PI - xsq * (num + P[4]) / (den + Q[4])) / y
    };
    let y_rounded = (y * 16.0).trunc() / 16.0;
    let del = (y - y_rounded) * (y + y_rounded);
    let small_tail = (-y_rounded * y_rounded * 0.5).exp() * (-del * 0.5).exp() * rational;
    if x > 0.0 {
        1.0 - small_tail
    } else {
        small_tail
    }
}

/// Φ⁻¹(p), the standard normal quantile, for p in [0, 1] (−∞ at 0, +∞ at 1, NaN outside or
/// for NaN). Wichura's PPND16: a rational function of (p − ½)² in the centre
/// (|p − ½| ≤ 0.425), of √(−ln r) − 1.6 or √(−ln r) − 5 in the tails, r = min(p, 1 − p).
/// An upper-tail probability q is best passed as `-quantile(q)`: 1 − q rounds.
pub(crate) fn quantile(p: f64) -> f64 {
    const A: [f64; 8] = [
        3.387_132_872_796_366_608,
        1.331_416_678_917_843_774_5e2,
        1.971_590_950_306_551_442_7e3,
        1.373_169_376_550_946_112_5e4,
        4.592_195_393_154_987_145_7e4,
        6.726_577_092_700_870_085_3e4,
        3.343_057_558_358_812_810_5e4,
        2.509_080_928_730_122_672_7e3,
    ];
    const B: [f64; 8] = [
        1.0,
        4.231_333_070_160_091_125_2e1,
        6.871_870_074_920_579_083e2,
        5.394_196_021_424_751_107_7e3,
        2.121_379_430_158_659_586_7e4,
        3.930_789_580_009_271_061e4,
        2.872_908_573_572_194_267_4e4,
        5.226_495_278_852_854_561e3,
    ];
    const C: [f64; 8] = [
        1.423_437_110_749_683_577_34,
        4.630_337_846_156_545_295_9,
        5.769_497_221_460_691_405_5,
        3.647_848_324_763_204_605_04,
        1.270_458_252_452_368_382_58,
        2.417_807_251_774_506_117_7e-1,
        2.272_384_498_926_918_458_33e-2,
        7.745_450_142_783_414_076_4e-4,
    ];
    const D: [f64; 8] = [
        1.0,
        2.053_191_626_637_758_821_87,
        1.676_384_830_183_803_849_4,
        6.897_673_349_851_000_045_5e-1,
        1.481_039_764_274_800_745_9e-1,
        1.519_866_656_361_645_719_66e-2,
        5.475_938_084_995_344_946e-4,
        1.050_750_071_644_416_843_24e-9,
    ];
    const E: [f64; 8] = [
        6.657_904_643_501_103_777_2,
        5.463_784_911_164_114_369_9,
        1.784_826_539_917_291_335_8,
        2.965_605_718_285_048_912_3e-1,
        2.653_218_952_657_612_309_3e-2,
        1.242_660_947_388_078_438_6e-3,
        2.711_555_568_743_487_578_15e-5,
        2.010_334_399_292_288_132_65e-7,
    ];
    const F: [f64; 8] = [
        1.0,
        5.998_322_065_558_879_376_9e-1,
        1.369_298_809_227_358_053_1e-1,
        1.487_536_129_085_061_485_25e-2,
        7.868_691_311_456_132_591e-4,
        1.846_318_317_510_054_681_8e-5,
        1.421_511_758_316_445_888_7e-7,
        2.044_263_103_389_939_785_64e-15,
    ];
    if !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180_625 - q * q;
        return q * polynomial(&A, r) / polynomial(&B, r);
    }
    let tail = if q < 0.0 { p } else { 1.0 - p };
    if tail == 0.0 {
        return if q < 0.0 {
            f64::NEG_INFINITY
        } else {
            f64::INFINITY
        };
    }
    let r = (-tail.ln()).sqrt();
    let z = if r <= 5.0 {
        let r = r - 1.6;
        polynomial(&C, r) / polynomial(&D, r)
    } else {
        let r = r - 5.0;
        polynomial(&E, r) / polynomial(&F, r)
    };
    if q < 0.0 {
        -z
    } else {
        z
    }
}

/// Σ coefficients[k]·x^k by Horner's rule.
fn polynomial(coefficients: &[f64], x: f64) -> f64 {
    coefficients.iter().rev().fold(0.0, |acc, &c| acc * x + c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |got − want| ≤ tol·|want|.
    fn close(got: f64, want: f64, tol: f64) -> bool {
        (got - want).abs() <= tol * want.abs()
    }

    /// Φ(x) to 60 digits by mpmath 1.4.1 (`mp.dps = 60; mp.ncdf(mpf(x))`), rounded to 20: on
    /// both sides of each of Cody's breakpoints (0.66291, √32 ≈ 5.657) and deep in the tail.
    #[test]
    fn cdf_matches_mpmath_to_full_precision_in_both_tails() {
        let reference = [
            (-37.0, 5.725_571_222_524_576_822_7e-300),
            (-35.0, 1.124_910_706_472_406_244e-268),
            (-30.0, 4.906_713_927_148_187_059_5e-198),
            (-20.0, 2.753_624_118_606_233_695_1e-89),
            (-10.0, 7.619_853_024_160_526_066e-24),
            (-6.5, 4.016_000_583_859_117_808_3e-11),
            (-5.7, 5.990_371_401_063_528_187_8e-9),
            (-5.656, 7.747_073_323_749_067_710_2e-9),
            (-5.0, 2.866_515_718_791_939_116_7e-7),
            (-2.0, 0.022_750_131_948_179_207_2),
            (-1.0, 0.158_655_253_931_457_051_41),
            (-0.66, 0.254_626_914_671_336_137_64),
            (-0.5, 0.308_537_538_725_986_896_36),
            (-0.1, 0.460_172_162_722_971_016_33),
            (0.0, 0.5),
            (0.3, 0.617_911_422_188_952_633_07),
            (0.67, 0.748_571_104_904_689_898_45),
            (1.0, 0.841_344_746_068_542_948_59),
            (3.0, 0.998_650_101_968_369_905_47),
        ];
        for (x, want) in reference {
            let got = cdf(x);
            assert!(close(got, want, 1e-15), "Φ({x}) = {got:e}, mpmath {want:e}");
        }
        // Above the mean, Φ is 1 − (a small tail): within an ulp of 1 at x = 8.
        assert!((cdf(8.0) - 0.999_999_999_999_999_377_9).abs() <= f64::EPSILON);
        assert_eq!(cdf(f64::NEG_INFINITY), 0.0);
        assert_eq!(cdf(f64::INFINITY), 1.0);
        assert!(cdf(f64::NAN).is_nan());
    }

    /// Φ⁻¹(p) of the exact binary value of each p, to 60 digits by mpmath 1.4.1
    /// (`findroot(lambda x: ncdf(x) - mpf(p), start)`), rounded to 20 digits.
    #[test]
    fn quantile_matches_mpmath_to_full_precision() {
        let reference = [
            (1e-300, -37.047_096_299_361_199_237),
            (1e-100, -21.273_453_560_965_324_294),
            (1e-20, -9.262_340_089_798_407_579_6),
            (1e-10, -6.361_340_902_404_056_199_1),
            (1e-5, -4.264_890_793_922_824_610_2),
            (0.001, -3.090_232_306_167_813_535_4),
            (0.025, -1.959_963_984_540_054_211_8),
            (0.1, -1.281_551_565_544_600_435_3),
            (0.3, -0.524_400_512_708_040_815_97),
            (0.45, -0.125_661_346_855_074_006_16),
            (0.6, 0.253_347_103_135_799_741_32),
            (0.9, 1.281_551_565_544_600_593_5),
            (0.975, 1.959_963_984_540_053_855_6),
            (0.999, 3.090_232_306_167_813_277_8),
        ];
        for (p, want) in reference {
            let got = quantile(p);
            assert!(close(got, want, 1e-15), "Φ⁻¹({p:e}) = {got}, mpmath {want}");
        }
        assert_eq!(quantile(0.5), 0.0);
        assert_eq!(quantile(0.0), f64::NEG_INFINITY);
        assert_eq!(quantile(1.0), f64::INFINITY);
        assert!(quantile(-0.1).is_nan() && quantile(1.5).is_nan() && quantile(f64::NAN).is_nan());
    }

    /// The two functions invert each other across the range, tails included.
    #[test]
    fn quantile_inverts_cdf() {
        for &x in &[-36.0, -25.0, -12.5, -7.0, -3.3, -1.2, -0.4, 0.0, 0.2] {
            let back = quantile(cdf(x));
            assert!(
                (back - x).abs() <= 1e-14 * x.abs().max(1.0),
                "x = {x}: {back}"
            );
        }
    }
}
