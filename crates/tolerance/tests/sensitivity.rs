//! Sobol' indices by Saltelli's scheme (MODEL.md §10 "Sensitivity") on functions whose
//! variance decomposition is known in closed form.

use std::f64::consts::PI;

use wetclutch_tolerance::{
    unit_sample, Distribution, FactorIndices, Method, SaltelliPlan, SamplingError, StatisticsError,
};

/// Evaluates `f` on every row of the plan, each unit coordinate mapped through `inputs`.
fn outputs(plan: &SaltelliPlan, inputs: &[Distribution], f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    plan.rows()
        .iter()
        .map(|row| {
            let x: Vec<f64> = row
                .iter()
                .zip(inputs)
                .map(|(&u, d)| d.inverse_cdf(u))
                .collect();
            f(&x)
        })
        .collect()
}

fn assert_index(
    name: &str,
    estimate: f64,
    ci: wetclutch_tolerance::Interval,
    truth: f64,
    tol: f64,
) {
    assert!(
        (estimate - truth).abs() <= tol,
        "{name}: {estimate} is not within {tol} of {truth}"
    );
    assert!(
        ci.low <= truth && truth <= ci.high,
        "{name}: 90 % interval [{}, {}] misses {truth} (estimate {estimate})",
        ci.low,
        ci.high
    );
}

/// The Ishigami function f = sin x₁ + a·sin² x₂ + b·x₃⁴·sin x₁, xᵢ ~ U(−π, π), a = 7,
/// b = 0.1 (Ishigami and Homma 1990), at N = 4096.
///
/// Its ANOVA decomposition (Sobol' 2001; Saltelli et al. 2010 §5) has
/// f₁(x₁) = (1 + b·π⁴/5)·sin x₁, f₂(x₂) = a·(sin² x₂ − ½), f₁₃ = b·sin x₁·(x₃⁴ − π⁴/5) and no
/// other terms (E[f | x₃] = a/2 is constant, so V₃ = 0), with
/// - V₁ = ½·(1 + b·π⁴/5)² (E sin² x₁ = ½),
/// - V₂ = a²·Var(sin² x₂) = a²/8,
/// - V₁₃ = b²·E[sin² x₁]·Var(x₃⁴) = b²·½·(π⁸/9 − π⁸/25) = 8·b²·π⁸/225,
/// - V = V₁ + V₂ + V₁₃.
///
/// So S₁ = V₁/V = 0.3139, S₂ = V₂/V = 0.4424, S₃ = 0, S_T1 = (V₁ + V₁₃)/V = 0.5576,
/// S_T2 = S₂, S_T3 = V₁₃/V = 0.2437. For the group {x₁, x₃}: its first-order (closed) index
/// is Var(E[f | x₁, x₃])/V = (V₁ + V₃ + V₁₃)/V, and its total index is
/// 1 − Var(E[f | x₂])/V = 1 − S₂; since x₂ interacts with neither, both equal
/// (V₁ + V₁₃)/V = 1 − S₂ = 0.5576.
///
/// Tolerance: Saltelli's first-order estimator has a Monte Carlo standard error of about
/// 1/√N ≈ 0.016 on this function; a scrambled Sobol' sample does better. Each estimate must
/// lie within 0.03 of the truth and each 90 % bootstrap interval must contain it.
#[test]
fn ishigami_indices() {
    let (a, b) = (7.0, 0.1);
    let pi4 = PI.powi(4);
    let v1 = 0.5 * (1.0 + b * pi4 / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = 8.0 * b * b * PI.powi(8) / 225.0;
    let v = v1 + v2 + v13;
    // The published values, to their 4 digits.
    for (closed, published) in [
        (v1 / v, 0.3139),
        (v2 / v, 0.4424),
        ((v1 + v13) / v, 0.5576),
        (v13 / v, 0.2437),
    ] {
        assert!((closed - published).abs() < 5e-5, "{closed} vs {published}");
    }

    let factors = vec![vec![0], vec![1], vec![2], vec![0, 2]];
    let plan = SaltelliPlan::new(Method::Sobol, 3, 4096, 2010, factors).unwrap();
    let u = Distribution::Uniform { low: -PI, high: PI };
    let y = outputs(&plan, &[u; 3], |x| {
        x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
    });
    let indices = plan.indices(&y, 7).unwrap();
    let truth = [
        (v1 / v, (v1 + v13) / v),
        (v2 / v, v2 / v),
        (0.0, v13 / v),
        ((v1 + v13) / v, 1.0 - v2 / v),
    ];
    for (
        f,
        (
            FactorIndices {
                first_order,
                first_order_ci,
                total,
                total_ci,
            },
            (s, st),
        ),
    ) in indices.iter().zip(truth).enumerate()
    {
        assert_index(&format!("S[{f}]"), *first_order, *first_order_ci, s, 0.03);
        assert_index(&format!("S_T[{f}]"), *total, *total_ci, st, 0.03);
    }
}

/// f = c + Σ aᵢ·xᵢ with independent xᵢ: additive, so S_i = S_Ti = aᵢ²·Var(xᵢ)/Σⱼ aⱼ²·Var(xⱼ).
/// Here x₁ ~ U(0, 1) (Var 1/12), x₂ ~ N(0, 0.5) untruncated (Var 0.25), x₃ ~ U(−1, 1)
/// (Var 1/3), a = (3, −2, 1), c = 1000 (the estimators must not suffer from a large mean):
/// parts 9/12 = 0.75, 4·0.25 = 1, 1/3, total 25/12. With Jansen's estimator an additive
/// function's difference f(A) − f(A_B^i) is aᵢ·(xᵢᴬ − xᵢᴮ) exactly, so S_Ti is sharp;
/// 0.02 bounds both at N = 4096.
///
/// With the scrambled Sobol' sample each 90 % interval must hold the truth (the iid
/// bootstrap overstates a QMC estimate's error, so it covers). With plain Monte Carlo six
/// 90 % intervals all covering happens only about half the time, so there each estimate must
/// lie within 4 bootstrap standard errors instead (the interval's half-width / 1.645; a
/// false alarm about once in 16 000 per index).
#[test]
fn linear_additive_indices() {
    let inputs = [
        Distribution::Uniform {
            low: 0.0,
            high: 1.0,
        },
        Distribution::Normal {
            mean: 0.0,
            sd: 0.5,
            low: f64::NEG_INFINITY,
            high: f64::INFINITY,
        },
        Distribution::Uniform {
            low: -1.0,
            high: 1.0,
        },
    ];
    let parts = [0.75, 1.0, 1.0 / 3.0];
    let total: f64 = parts.iter().sum();
    for method in [Method::Sobol, Method::Random] {
        let plan =
            SaltelliPlan::new(method, 3, 4096, 1999, vec![vec![0], vec![1], vec![2]]).unwrap();
        let y = outputs(&plan, &inputs, |x| 1000.0 + 3.0 * x[0] - 2.0 * x[1] + x[2]);
        for (f, index) in plan.indices(&y, 3).unwrap().iter().enumerate() {
            let truth = parts[f] / total;
            let what = format!("{method:?} factor {f}");
            for (estimate, ci) in [
                (index.first_order, index.first_order_ci),
                (index.total, index.total_ci),
            ] {
                match method {
                    Method::Sobol => assert_index(&what, estimate, ci, truth, 0.02),
                    Method::Random => {
                        let standard_error = (ci.high - ci.low) / 2.0 / 1.644_853_626_951_472_2;
                        assert!(
                            (estimate - truth).abs() <= (4.0 * standard_error).min(0.04),
                            "{what}: {estimate} vs {truth}, standard error {standard_error}"
                        );
                    }
                }
            }
        }
    }
}

/// A constant output has V = 0: every index 0 with a zero-width interval.
#[test]
fn constant_output_gives_zero_indices() {
    let plan = SaltelliPlan::new(Method::Sobol, 2, 64, 1, vec![vec![0], vec![0, 1]]).unwrap();
    let y = vec![0.1 + 0.2; plan.rows().len()];
    for index in plan.indices(&y, 1).unwrap() {
        assert_eq!(index.first_order, 0.0);
        assert_eq!(index.total, 0.0);
        assert_eq!(
            (index.first_order_ci.low, index.first_order_ci.high),
            (0.0, 0.0)
        );
        assert_eq!((index.total_ci.low, index.total_ci.high), (0.0, 0.0));
    }
}

/// rows(): A, B, then for each factor A with the factor's columns from B; A is the plain
/// study's sample for the same method and seed.
#[test]
fn plan_rows_follow_saltellis_scheme() {
    let (dims, n) = (4, 32);
    let factors = vec![vec![1], vec![0, 3]];
    for method in [Method::Sobol, Method::Random] {
        let plan = SaltelliPlan::new(method, dims, n, 8, factors.clone()).unwrap();
        assert_eq!(
            (plan.n(), plan.dims(), plan.factors()),
            (n, dims, &factors[..])
        );
        let rows = plan.rows();
        assert_eq!(rows.len(), n * (factors.len() + 2));
        let (a, b) = (&rows[..n], &rows[n..2 * n]);
        assert_eq!(a, &unit_sample(method, dims, n, 8).unwrap()[..]);
        let wide = unit_sample(method, 2 * dims, n, 8).unwrap();
        for j in 0..n {
            assert_eq!(b[j][..], wide[j][dims..]);
            for (f, factor) in factors.iter().enumerate() {
                let row = &rows[(f + 2) * n + j];
                for c in 0..dims {
                    let want = if factor.contains(&c) {
                        b[j][c]
                    } else {
                        a[j][c]
                    };
                    assert_eq!(row[c], want, "{method:?} factor {f} row {j} column {c}");
                }
            }
        }
    }
}

/// Same seeds, same indices; another bootstrap seed moves only the intervals.
#[test]
fn indices_are_deterministic() {
    let plan = SaltelliPlan::new(Method::Sobol, 2, 256, 4, vec![vec![0], vec![1]]).unwrap();
    let u = Distribution::Uniform {
        low: 0.0,
        high: 1.0,
    };
    let y = outputs(&plan, &[u; 2], |x| x[0] * x[1] + x[0]);
    let first = plan.indices(&y, 10).unwrap();
    assert_eq!(first, plan.indices(&y, 10).unwrap());
    let other = plan.indices(&y, 11).unwrap();
    for (p, q) in first.iter().zip(&other) {
        assert_eq!((p.first_order, p.total), (q.first_order, q.total));
        assert_ne!(p.first_order_ci, q.first_order_ci);
    }
}

#[test]
fn bad_plans_and_outputs_are_errors() {
    let new = |dims, factors| SaltelliPlan::new(Method::Sobol, dims, 16, 0, factors);
    assert_eq!(new(2, vec![]).unwrap_err(), SamplingError::NoFactors);
    for (factors, message) in [
        (
            vec![vec![0], vec![]],
            "factors[1]: a factor needs at least one column",
        ),
        (vec![vec![2]], "factors[0]: column 2 is not below dims (2)"),
        (vec![vec![1, 0, 1]], "factors[0]: column 1 appears twice"),
    ] {
        assert_eq!(new(2, factors).unwrap_err().to_string(), message);
    }
    assert!(new(129, vec![vec![0]])
        .unwrap_err()
        .to_string()
        .starts_with("dims:"));
    assert!(matches!(
        SaltelliPlan::new(Method::Sobol, 2, 12, 0, vec![vec![0]]),
        Err(SamplingError::NotPowerOfTwo { n: 12 })
    ));

    let plan = new(2, vec![vec![0]]).unwrap();
    assert_eq!(
        plan.indices(&[1.0; 47], 0).unwrap_err(),
        StatisticsError::Length {
            expected: 48,
            got: 47
        }
    );
    let mut y = vec![1.0; 48];
    y[20] = f64::INFINITY;
    let err = plan.indices(&y, 0).unwrap_err();
    assert_eq!(
        err.to_string(),
        "outputs[20]: must be finite for the sensitivity indices, got inf"
    );
}
