//! The unit samples (MODEL.md §10 "Sampling"): the Sobol' sequence against independent
//! points, the stratification a digital scramble keeps, determinism, and the errors.

use wetclutch_tolerance::{unit_sample, Method, SamplingError, SobolSequence, MAX_DIMENSIONS};

/// The fixture's points: (index, x_j·2³² per dimension). See the file's header for how scipy
/// produced them.
fn scipy_points() -> Vec<(u32, Vec<u64>)> {
    include_str!("fixtures/sobol_scipy.txt")
        .lines()
        .filter(|line| !line.starts_with('#'))
        .map(|line| {
            let mut fields = line.split_whitespace().map(|f| f.parse::<u64>().unwrap());
            let index = fields.next().unwrap() as u32;
            (index, fields.collect())
        })
        .collect()
}

/// scipy's `qmc.Sobol(d, scramble=False)` (Joe–Kuo new-joe-kuo-6.21201): the first 64 points
/// in 16 dimensions and four far points in all 256, bit for bit. Both start at the origin
/// and use Gray-code order, so point i is scipy's i-th row with no offset.
#[test]
fn unscrambled_points_match_scipy() {
    let points = scipy_points();
    assert_eq!(points.len(), 68);
    for (index, want) in points {
        let sequence = SobolSequence::new(want.len()).unwrap();
        let got: Vec<u64> = sequence
            .point(index)
            .iter()
            .map(|&x| (x * 4_294_967_296.0) as u64)
            .collect();
        assert_eq!(got, want, "point {index} in {} dimensions", want.len());
    }
}

/// Dimension 1 is the van der Corput sequence in base 2, visited in Gray-code order:
/// x_i = φ₂(g(i)), g(i) = i ⊕ (i >> 1), φ₂ the bit-reversed binary fraction.
#[test]
fn dimension_one_is_van_der_corput() {
    let sequence = SobolSequence::new(1).unwrap();
    for i in 0..4096u32 {
        let gray = i ^ (i >> 1);
        let radical_inverse = f64::from(gray.reverse_bits()) / 4_294_967_296.0;
        assert_eq!(sequence.point(i)[0], radical_inverse, "point {i}");
    }
}

/// The first two Sobol' dimensions form a (0, m, 2)-net in base 2: each of the 2^m
/// elementary boxes [a/2^k, (a+1)/2^k) × [b/2^(m−k), (b+1)/2^(m−k)) holds exactly one of the
/// first 2^m points (Sobol' 1967; Joe and Kuo keep t = 0 for this pair).
#[test]
fn first_two_dimensions_are_a_zero_net() {
    let m = 8;
    let n = 1usize << m;
    let sequence = SobolSequence::new(2).unwrap();
    let points: Vec<Vec<f64>> = (0..n as u32).map(|i| sequence.point(i)).collect();
    assert_zero_net(&points, m);
    // A digital scramble keeps the net.
    let scrambled = unit_sample(Method::Sobol, 2, n, 99).unwrap();
    assert_zero_net(&scrambled, m);
}

fn assert_zero_net(points: &[Vec<f64>], m: u32) {
    for k in 0..=m {
        let (cols, rows) = (1usize << k, 1usize << (m - k));
        let mut seen = vec![false; cols * rows];
        for p in points {
            let cell = (p[0] * cols as f64) as usize * rows + (p[1] * rows as f64) as usize;
            assert!(!seen[cell], "two points in one box of shape {cols}×{rows}");
            seen[cell] = true;
        }
    }
}

/// For n = 2^m every dimension's n scrambled points fall one in each [k/n, (k+1)/n): the
/// one-dimensional projections of a digitally scrambled Sobol' net stay (0, m, 1)-nets.
#[test]
fn scrambled_points_are_stratified_in_every_dimension() {
    for (m, dims) in [(0, 3), (1, 5), (4, MAX_DIMENSIONS), (10, 40), (12, 96)] {
        let n = 1usize << m;
        let sample = unit_sample(Method::Sobol, dims, n, 2026).unwrap();
        assert_eq!(sample.len(), n);
        for j in 0..dims {
            let mut seen = vec![false; n];
            for row in &sample {
                let x = row[j];
                assert!(x > 0.0 && x < 1.0, "coordinate {x} not inside (0, 1)");
                let k = (x * n as f64) as usize;
                assert!(
                    !seen[k],
                    "n = {n}, dimension {j}: two points in [{k}/n, {}/n)",
                    k + 1
                );
                seen[k] = true;
            }
        }
    }
}

/// Same seed → the same sample bit for bit; another seed → another sample.
#[test]
fn samples_are_deterministic_for_a_seed() {
    for method in [Method::Sobol, Method::Random] {
        let a = unit_sample(method, 7, 256, 42).unwrap();
        let b = unit_sample(method, 7, 256, 42).unwrap();
        let c = unit_sample(method, 7, 256, 43).unwrap();
        assert_eq!(a, b, "{method:?}");
        let differing = a
            .iter()
            .flatten()
            .zip(c.iter().flatten())
            .filter(|(x, y)| x != y)
            .count();
        assert!(
            differing > 7 * 256 * 9 / 10,
            "{method:?}: only {differing} coordinates differ"
        );
    }
}

/// The first d columns do not depend on how many columns follow (what lets a Saltelli plan's
/// A be the plain study's sample).
#[test]
fn leading_columns_do_not_depend_on_the_total() {
    for method in [Method::Sobol, Method::Random] {
        let narrow = unit_sample(method, 3, 64, 5).unwrap();
        let wide = unit_sample(method, 8, 64, 5).unwrap();
        for (n_row, w_row) in narrow.iter().zip(&wide) {
            assert_eq!(n_row[..], w_row[..3], "{method:?}");
        }
    }
}

/// The random method's coordinates are inside (0, 1) and their mean is within 4 standard
/// errors of ½ (σ = 1/√12 per coordinate; a false alarm once in 16 000 runs of a seed).
#[test]
fn random_coordinates_are_uniform() {
    let n = 4096;
    let sample = unit_sample(Method::Random, 4, n, 11).unwrap();
    for j in 0..4 {
        let column: Vec<f64> = sample.iter().map(|row| row[j]).collect();
        assert!(column.iter().all(|&x| x > 0.0 && x < 1.0));
        let mean = column.iter().sum::<f64>() / n as f64;
        let standard_error = (1.0 / 12.0 / n as f64).sqrt();
        assert!(
            (mean - 0.5).abs() < 4.0 * standard_error,
            "dimension {j}: mean {mean}"
        );
    }
    // Random samples need no power of two.
    assert_eq!(unit_sample(Method::Random, 2, 100, 1).unwrap().len(), 100);
}

#[test]
fn bad_requests_are_errors_naming_the_parameter() {
    let err = unit_sample(Method::Sobol, 3, 100, 0).unwrap_err();
    assert_eq!(err, SamplingError::NotPowerOfTwo { n: 100 });
    assert!(err.to_string().starts_with("n:"), "{err}");
    let err = unit_sample(Method::Random, 3, 0, 0).unwrap_err();
    assert!(err.to_string().starts_with("n:"), "{err}");
    let err = unit_sample(Method::Sobol, 0, 16, 0).unwrap_err();
    assert!(err.to_string().starts_with("dims:"), "{err}");
    let err = SobolSequence::new(MAX_DIMENSIONS + 1).unwrap_err();
    assert!(err.to_string().starts_with("dims:"), "{err}");
    assert!(unit_sample(Method::Random, 2, (1 << 20) + 1, 0).is_err());
}

#[test]
fn method_serialises_in_snake_case() {
    assert_eq!(serde_json::to_string(&Method::Sobol).unwrap(), "\"sobol\"");
    assert_eq!(
        serde_json::from_str::<Method>("\"random\"").unwrap(),
        Method::Random
    );
    assert_eq!(Method::default(), Method::Sobol);
}
