//! Global sensitivity of each objective to each variable from a sample (docs/model.md §7 stage 2):
//! standardised regression coefficients (SRC) and Spearman rank correlations.
//!
//! SRC: the least-squares coefficients of the linear model fitted to the z-scored variables
//! and the z-scored objective, i.e. b_j·s_xj/s_y for the raw-unit coefficients b_j. They rank
//! the linear influence of each variable with its sign; `linear_r2` tells how much of the
//! objective's variance the linear model explains, hence how far the SRCs can be trusted.
//! Spearman's ρ: the Pearson correlation of the ranks (ties get their average rank); it
//! captures any monotone influence, linear or not.
//!
//! A variable or objective without variation in the sample has no measurable influence: its
//! coefficients are reported as 0.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::OptimError;

/// Sensitivities of every objective to every variable, indexed `[objective][variable]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sensitivity {
    pub src: Vec<Vec<f64>>,
    pub spearman: Vec<Vec<f64>>,
    /// Coefficient of determination of the linear fit behind the SRCs, per objective.
    pub linear_r2: Vec<f64>,
}

fn check_matrix(rows: &[Vec<f64>], what: &str) -> Result<usize, OptimError> {
    let width = rows.first().map_or(0, Vec::len);
    if width == 0 {
        return Err(OptimError::InvalidData(format!("{what} have no columns")));
    }
    for (i, r) in rows.iter().enumerate() {
        if r.len() != width {
            return Err(OptimError::InvalidData(format!(
                "{what} row {i} has {} values, expected {width}",
                r.len()
            )));
        }
        if r.iter().any(|v| !v.is_finite()) {
            return Err(OptimError::InvalidData(format!(
                "{what} row {i} is not finite"
            )));
        }
    }
    Ok(width)
}

/// A column z-scored (mean 0, sample standard deviation 1); a constant
/// column becomes all zeros.
fn z_scores(column: &[f64]) -> Vec<f64> {
    let n = column.len() as f64;
    let mean = column.iter().sum::<f64>() / n;
    let var = column.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
    let sd = var.sqrt();
    if sd > 0.0 && sd > 1e-14 * mean.abs() {
        column.iter().map(|v| (v - mean) / sd).collect()
    } else {
        vec![0.0; column.len()]
    }
}

/// Pearson correlation of two equally long vectors; 0 if either is constant.
fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let (za, zb) = (z_scores(a), z_scores(b));
    let n = a.len() as f64;
    (za.iter().zip(&zb).map(|(x, y)| x * y).sum::<f64>() / (n - 1.0)).clamp(-1.0, 1.0)
}

/// Ranks 1..n with ties given their average rank.
pub fn average_ranks(values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && values[order[end]] == values[order[start]] {
            end += 1;
        }
        // Positions start..end (0-based) share the mean of the ranks start+1..=end.
        let rank = (start + end + 1) as f64 / 2.0;
        for &i in &order[start..end] {
            ranks[i] = rank;
        }
        start = end;
    }
    ranks
}

/// Spearman's rank correlation with average ranks for ties.
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    pearson(&average_ranks(a), &average_ranks(b))
}

/// SRC and Spearman sensitivities of the objectives `y` (one row per sample) to the variables
/// `x` (one row per sample). Needs more samples than variables + 1, so that the linear fit is
/// overdetermined.
pub fn sensitivity(x: &[Vec<f64>], y: &[Vec<f64>]) -> Result<Sensitivity, OptimError> {
    if x.len() != y.len() {
        return Err(OptimError::InvalidData(format!(
            "{} designs but {} objective rows",
            x.len(),
            y.len()
        )));
    }
    let n_var = check_matrix(x, "designs")?;
    let n_obj = check_matrix(y, "objectives")?;
    let n = x.len();
    if n < n_var + 2 {
        return Err(OptimError::InvalidData(format!(
            "{n} samples cannot determine a linear model of {n_var} variables; at least {} are needed",
            n_var + 2
        )));
    }
    let x_cols: Vec<Vec<f64>> = (0..n_var)
        .map(|k| x.iter().map(|r| r[k]).collect())
        .collect();
    let zx: Vec<Vec<f64>> = x_cols.iter().map(|c| z_scores(c)).collect();
    let design = DMatrix::from_fn(n, n_var, |i, k| zx[k][i]);
    let svd = design.clone().svd(true, true);

    let mut out = Sensitivity {
        src: Vec::new(),
        spearman: Vec::new(),
        linear_r2: Vec::new(),
    };
    for m in 0..n_obj {
        let y_col: Vec<f64> = y.iter().map(|r| r[m]).collect();
        let zy = DVector::from_vec(z_scores(&y_col));
        let coef = svd
            .solve(&zy, 1e-12)
            .map_err(|e| OptimError::Numerical(e.to_string()))?;
        let residual = &zy - &design * &coef;
        let total = zy.norm_squared();
        out.linear_r2.push(if total > 0.0 {
            1.0 - residual.norm_squared() / total
        } else {
            0.0
        });
        out.src.push(coef.iter().copied().collect());
        out.spearman
            .push(x_cols.iter().map(|c| spearman(c, &y_col)).collect());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lhs::random_latin_hypercube;

    fn sd(v: &[f64]) -> f64 {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    }

    #[test]
    fn src_of_a_linear_function_is_analytic() {
        // y = 3 x1 − x2 + 0 x3: the exact linear fit gives SRC_j = a_j s_j / s_y.
        let x = random_latin_hypercube(60, 3, 5).expect("valid sizes");
        let a = [3.0, -1.0, 0.0];
        let y: Vec<Vec<f64>> = x
            .iter()
            .map(|p| vec![a[0] * p[0] + a[1] * p[1] + a[2] * p[2]])
            .collect();
        let s = sensitivity(&x, &y).expect("well-posed fit");
        let y_col: Vec<f64> = y.iter().map(|r| r[0]).collect();
        for k in 0..3 {
            let col: Vec<f64> = x.iter().map(|p| p[k]).collect();
            let expected = a[k] * sd(&col) / sd(&y_col);
            assert!(
                (s.src[0][k] - expected).abs() < 1e-10,
                "{k}: {} vs {expected}",
                s.src[0][k]
            );
        }
        assert!(s.src[0][0] > 0.0 && s.src[0][1] < 0.0 && s.src[0][2].abs() < 1e-10);
        // A Latin hypercube gives (nearly) equal spreads, so the ratio is that of the
        // coefficients: 3 : −1, and SRC₁ ≈ 3/√10.
        assert!((s.src[0][0] / s.src[0][1] + 3.0).abs() < 0.05);
        assert!((s.src[0][0] - 3.0 / 10f64.sqrt()).abs() < 0.01);
        assert!((s.linear_r2[0] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn spearman_of_a_monotone_function_is_one_and_ties_average() {
        let x = random_latin_hypercube(40, 2, 9).expect("valid sizes");
        let y: Vec<Vec<f64>> = x
            .iter()
            .map(|p| vec![p[0].exp() + p[0].powi(3), -p[1].powi(5)])
            .collect();
        let s = sensitivity(&x, &y).expect("well-posed fit");
        assert!((s.spearman[0][0] - 1.0).abs() < 1e-12);
        assert!((s.spearman[1][1] + 1.0).abs() < 1e-12);
        assert_eq!(
            average_ranks(&[10.0, 20.0, 10.0, 30.0]),
            vec![1.5, 3.0, 1.5, 4.0]
        );
    }

    #[test]
    fn too_few_or_ragged_samples_are_errors() {
        let x = vec![vec![0.0, 1.0], vec![1.0, 0.0], vec![0.5, 0.5]];
        let y = vec![vec![1.0], vec![2.0], vec![3.0]];
        assert!(sensitivity(&x, &y).is_err());
        assert!(sensitivity(&x, &y[..2]).is_err());
        assert!(sensitivity(&[], &[]).is_err());
    }
}
