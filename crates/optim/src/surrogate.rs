//! Elliptical-basis-function surrogate (docs/model.md §7 stage 3): one Gaussian network per
//! objective, centred on the samples, on inputs normalised to [0, 1] by the variable bounds,
//!
//!   ŷ(u) = c + Σ_i w_i exp(−Σ_k ((u_k − u_ik)/σ_k)²),
//!
//! with per-dimension widths σ_k (the "elliptical" basis) and weights from ridge-regularised
//! least squares, (K + λI) w = y − c, solved by Cholesky (nalgebra); c is the sample mean.
//!
//! Width selection, per objective, by k-fold cross-validation (folds assigned by a seeded
//! shuffle):
//! 1. base widths from the sample spacing: σ⁰_k = √12·sd(u_k)·n^(−1/d), the typical distance
//!    between neighbouring samples along dimension k (√12·sd is the extent of a uniformly
//!    spread coordinate, n^(−1/d) the fraction of it per sample);
//! 2. a common factor s and the ridge λ from the grids of [`SurrogateConfig`]: σ_k = s·σ⁰_k;
//! 3. `refinement_passes` sweeps over the dimensions, halving or doubling one σ_k at a time
//!    while that lowers the cross-validated error, so that dimensions along which the
//!    objective varies slowly get wider basis functions;
//! 4. a last scan of λ at the final widths.
//!
//! The reported cross-validated R² and RMSE are those of the selected hyperparameters, pooled
//! over the out-of-fold predictions. Because the same folds chose the hyperparameters they are
//! slightly optimistic, as with every CV-tuned model.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{invalid, OptimError};
use crate::problem::{validate_variables, Evaluation, EvaluationError, Problem, Variable};
use crate::rng::Rng;

/// Parameters of [`Surrogate::fit`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurrogateConfig {
    /// Number of cross-validation folds (2 ≤ folds ≤ samples).
    pub folds: usize,
    /// Seed of the fold assignment.
    pub seed: u64,
    /// Grid of factors s on the base widths.
    pub width_factors: Vec<f64>,
    /// Grid of ridge parameters λ (relative to the unit diagonal of K).
    pub ridges: Vec<f64>,
    /// Sweeps of per-dimension width refinement (0 keeps the widths proportional to the base).
    pub refinement_passes: usize,
}

impl Default for SurrogateConfig {
    fn default() -> Self {
        Self {
            folds: 5,
            seed: 0,
            width_factors: vec![0.5, 1.0, 2.0, 4.0, 8.0, 16.0],
            ridges: vec![1e-10, 1e-8, 1e-6, 1e-4, 1e-2],
            refinement_passes: 2,
        }
    }
}

/// One objective's network.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EbfModel {
    /// σ_k in normalised units, per variable.
    pub widths: Vec<f64>,
    /// Normalised sample positions u_i.
    pub centres: Vec<Vec<f64>>,
    /// w_i, in the objective's units.
    pub weights: Vec<f64>,
    /// c, the sample mean of the objective.
    pub intercept: f64,
    pub ridge: f64,
}

impl EbfModel {
    fn predict_unit(&self, u: &[f64]) -> f64 {
        self.intercept
            + self
                .centres
                .iter()
                .zip(&self.weights)
                .map(|(c, w)| w * kernel(u, c, &self.widths))
                .sum::<f64>()
    }
}

/// Cross-validated quality of one objective's network.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurrogateQuality {
    /// 1 − SSE_cv / SST, SSE_cv from out-of-fold predictions (1 for a constant objective).
    pub cv_r2: f64,
    /// √(SSE_cv / n), in the objective's units.
    pub cv_rmse: f64,
    pub folds: usize,
    /// The selected common width factor s.
    pub width_factor: f64,
    pub ridge: f64,
}

/// One network per objective over the variables' bounds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Surrogate {
    pub variables: Vec<Variable>,
    pub models: Vec<EbfModel>,
    pub quality: Vec<SurrogateQuality>,
}

fn kernel(u: &[f64], c: &[f64], widths: &[f64]) -> f64 {
    let r2: f64 = u
        .iter()
        .zip(c)
        .zip(widths)
        .map(|((a, b), w)| ((a - b) / w).powi(2))
        .sum();
    (-r2).exp()
}

fn kernel_matrix(u: &[Vec<f64>], widths: &[f64]) -> DMatrix<f64> {
    let n = u.len();
    DMatrix::from_fn(n, n, |i, j| kernel(&u[i], &u[j], widths))
}

/// Ridge solution on the rows/columns `train` of the full kernel matrix; `None` if the system
/// is not numerically positive definite.
fn solve(k: &DMatrix<f64>, y: &[f64], train: &[usize], ridge: f64) -> Option<(f64, DVector<f64>)> {
    let m = train.len();
    let mean = train.iter().map(|&i| y[i]).sum::<f64>() / m as f64;
    let a = DMatrix::from_fn(m, m, |r, c| {
        k[(train[r], train[c])] + if r == c { ridge } else { 0.0 }
    });
    let b = DVector::from_iterator(m, train.iter().map(|&i| y[i] - mean));
    let w = a.cholesky()?.solve(&b);
    w.iter().all(|v| v.is_finite()).then_some((mean, w))
}

/// Pooled out-of-fold sum of squared errors; infinite if some fold's system cannot be solved.
fn cv_sse(k: &DMatrix<f64>, y: &[f64], folds: &[Vec<usize>], ridge: f64) -> f64 {
    let n = y.len();
    let mut sse = 0.0;
    for test in folds {
        let train: Vec<usize> = (0..n).filter(|i| !test.contains(i)).collect();
        let Some((mean, w)) = solve(k, y, &train, ridge) else {
            return f64::INFINITY;
        };
        for &t in test {
            let pred = mean
                + train
                    .iter()
                    .zip(w.iter())
                    .map(|(&j, wj)| k[(t, j)] * wj)
                    .sum::<f64>();
            sse += (y[t] - pred).powi(2);
        }
    }
    sse
}

fn check_grid(name: &'static str, grid: &[f64]) -> Result<(), OptimError> {
    if grid.is_empty() || grid.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(invalid(
            name,
            "must be a non-empty list of finite positive numbers",
        ));
    }
    Ok(())
}

impl Surrogate {
    /// Fits one network per objective to samples `x` (designs inside the bounds of
    /// `variables`) and `y` (their objectives), choosing widths and ridge by cross-validation
    /// (module documentation).
    pub fn fit(
        variables: &[Variable],
        x: &[Vec<f64>],
        y: &[Vec<f64>],
        config: &SurrogateConfig,
    ) -> Result<Surrogate, OptimError> {
        validate_variables(variables)?;
        let n = x.len();
        if n == 0 {
            return Err(OptimError::InvalidData("no samples".into()));
        }
        if y.len() != n {
            return Err(OptimError::InvalidData(format!(
                "{n} designs but {} objective rows",
                y.len()
            )));
        }
        if config.folds < 2 || config.folds > n {
            return Err(invalid(
                "folds",
                format!(
                    "must be between 2 and the {n} samples, got {}",
                    config.folds
                ),
            ));
        }
        check_grid("width_factors", &config.width_factors)?;
        check_grid("ridges", &config.ridges)?;
        let n_obj = y[0].len();
        if n_obj == 0 {
            return Err(OptimError::InvalidData(
                "the samples have no objectives".into(),
            ));
        }
        for (i, (xi, yi)) in x.iter().zip(y).enumerate() {
            if xi.len() != variables.len() || yi.len() != n_obj {
                return Err(OptimError::InvalidData(format!(
                    "sample {i} has the wrong number of values"
                )));
            }
            if xi.iter().chain(yi).any(|v| !v.is_finite()) {
                return Err(OptimError::InvalidData(format!("sample {i} is not finite")));
            }
        }
        let u: Vec<Vec<f64>> = x.iter().map(|p| normalise(variables, p)).collect();
        let base = base_widths(&u);

        let mut perm = Rng::new(config.seed).permutation(n);
        let mut folds = vec![Vec::new(); config.folds];
        for (pos, i) in perm.drain(..).enumerate() {
            folds[pos % config.folds].push(i);
        }

        let mut models = Vec::with_capacity(n_obj);
        let mut quality = Vec::with_capacity(n_obj);
        for m in 0..n_obj {
            let col: Vec<f64> = y.iter().map(|r| r[m]).collect();
            let (model, q) = fit_one(&u, &col, &base, &folds, config)?;
            models.push(model);
            quality.push(q);
        }
        Ok(Surrogate {
            variables: variables.to_vec(),
            models,
            quality,
        })
    }

    /// Predicted objectives at a design.
    pub fn predict(&self, x: &[f64]) -> Result<Vec<f64>, OptimError> {
        if x.len() != self.variables.len() || x.iter().any(|v| !v.is_finite()) {
            return Err(OptimError::InvalidData(format!(
                "a design of {} finite values is needed, got {x:?}",
                self.variables.len()
            )));
        }
        let u = normalise(&self.variables, x);
        Ok(self.models.iter().map(|m| m.predict_unit(&u)).collect())
    }

    /// The surrogate as a [`Problem`] with the same variables and no constraints, for running
    /// NSGA-II or the island GA on it (docs/model.md §7 stage 4).
    pub fn problem(&self) -> SurrogateProblem<'_> {
        SurrogateProblem {
            surrogate: self,
            constraints: None,
        }
    }
}

fn normalise(variables: &[Variable], x: &[f64]) -> Vec<f64> {
    x.iter()
        .zip(variables)
        .map(|(v, b)| (v - b.lower) / (b.upper - b.lower))
        .collect()
}

fn base_widths(u: &[Vec<f64>]) -> Vec<f64> {
    let n = u.len() as f64;
    let d = u[0].len();
    (0..d)
        .map(|k| {
            let mean = u.iter().map(|p| p[k]).sum::<f64>() / n;
            let sd = (u.iter().map(|p| (p[k] - mean).powi(2)).sum::<f64>() / n).sqrt();
            let w = 12f64.sqrt() * sd * n.powf(-1.0 / d as f64);
            // A constant coordinate carries no spacing information; any width is equivalent.
            if w > 0.0 {
                w
            } else {
                1.0
            }
        })
        .collect()
}

fn fit_one(
    u: &[Vec<f64>],
    y: &[f64],
    base: &[f64],
    folds: &[Vec<usize>],
    config: &SurrogateConfig,
) -> Result<(EbfModel, SurrogateQuality), OptimError> {
    let n = y.len();
    let mean = y.iter().sum::<f64>() / n as f64;
    let sst: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let all: Vec<usize> = (0..n).collect();
    if sst == 0.0 {
        let model = EbfModel {
            widths: base.to_vec(),
            centres: u.to_vec(),
            weights: vec![0.0; n],
            intercept: mean,
            ridge: config.ridges[0],
        };
        let q = SurrogateQuality {
            cv_r2: 1.0,
            cv_rmse: 0.0,
            folds: folds.len(),
            width_factor: config.width_factors[0],
            ridge: config.ridges[0],
        };
        return Ok((model, q));
    }
    // Work on the standardised objective so that the ridge grid is scale-free.
    let sd = (sst / n as f64).sqrt();
    let ys: Vec<f64> = y.iter().map(|v| (v - mean) / sd).collect();
    let scaled = |factor: f64, mult: &[f64]| -> Vec<f64> {
        base.iter().zip(mult).map(|(b, m)| b * factor * m).collect()
    };

    let mut best = (f64::INFINITY, config.width_factors[0], config.ridges[0]);
    let ones = vec![1.0; base.len()];
    for &factor in &config.width_factors {
        let k = kernel_matrix(u, &scaled(factor, &ones));
        for &ridge in &config.ridges {
            let sse = cv_sse(&k, &ys, folds, ridge);
            if sse < best.0 {
                best = (sse, factor, ridge);
            }
        }
    }
    let (mut best_sse, factor, mut ridge) = best;
    if !best_sse.is_finite() {
        return Err(OptimError::Numerical(
            "no width and ridge of the grids gives a solvable surrogate system".into(),
        ));
    }
    let mut mult = ones;
    for _ in 0..config.refinement_passes {
        for k in 0..mult.len() {
            for step in [0.5, 2.0] {
                let mut trial = mult.clone();
                trial[k] *= step;
                let sse = cv_sse(
                    &kernel_matrix(u, &scaled(factor, &trial)),
                    &ys,
                    folds,
                    ridge,
                );
                if sse < best_sse * (1.0 - 1e-9) {
                    best_sse = sse;
                    mult = trial;
                }
            }
        }
    }
    let widths = scaled(factor, &mult);
    let k = kernel_matrix(u, &widths);
    for &r in &config.ridges {
        let sse = cv_sse(&k, &ys, folds, r);
        if sse < best_sse {
            best_sse = sse;
            ridge = r;
        }
    }
    let (c, w) = solve(&k, &ys, &all, ridge).ok_or_else(|| {
        OptimError::Numerical("the surrogate system of all samples is singular".into())
    })?;
    let model = EbfModel {
        widths,
        centres: u.to_vec(),
        weights: w.iter().map(|v| v * sd).collect(),
        intercept: mean + c * sd,
        ridge,
    };
    let q = SurrogateQuality {
        cv_r2: 1.0 - best_sse / (sst / (sd * sd)),
        cv_rmse: (best_sse * sd * sd / n as f64).sqrt(),
        folds: folds.len(),
        width_factor: factor,
        ridge,
    };
    Ok((model, q))
}

/// Constraint violations of a design, for [`SurrogateProblem::with_constraints`].
pub type ConstraintFn<'a> = dyn Fn(&[f64]) -> Vec<f64> + Sync + 'a;

/// A [`Surrogate`] seen as a [`Problem`]: the objectives are the networks' predictions;
/// constraints, usually cheap closed forms of the design (geometry), can be attached.
pub struct SurrogateProblem<'a> {
    surrogate: &'a Surrogate,
    constraints: Option<(usize, Box<ConstraintFn<'a>>)>,
}

impl<'a> SurrogateProblem<'a> {
    /// Attaches `count` constraints whose violations (≥ 0, 0 = satisfied) `violations`
    /// returns for a design.
    pub fn with_constraints(
        mut self,
        count: usize,
        violations: impl Fn(&[f64]) -> Vec<f64> + Sync + 'a,
    ) -> Self {
        self.constraints = Some((count, Box::new(violations)));
        self
    }
}

impl Problem for SurrogateProblem<'_> {
    fn variables(&self) -> &[Variable] {
        &self.surrogate.variables
    }
    fn n_objectives(&self) -> usize {
        self.surrogate.models.len()
    }
    fn n_constraints(&self) -> usize {
        self.constraints.as_ref().map_or(0, |c| c.0)
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        let objectives = self
            .surrogate
            .predict(x)
            .map_err(|e| EvaluationError(e.to_string()))?;
        let violations = self
            .constraints
            .as_ref()
            .map_or_else(Vec::new, |(_, f)| f(x));
        Ok(Evaluation::new(objectives, violations))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lhs::{optimal_latin_hypercube, LhsConfig};
    use crate::problem::evaluate_batch;
    use crate::testproblems::Branin;

    #[test]
    fn reproduces_branin_at_150_samples() {
        let branin = Branin::default();
        let lhs = optimal_latin_hypercube(&LhsConfig::new(150, 2, 11)).expect("valid sizes");
        let designs = lhs.scale(branin.variables()).expect("two dimensions");
        let samples = evaluate_batch(&branin, &designs).expect("Branin never fails");
        let x: Vec<Vec<f64>> = samples.iter().map(|s| s.x.clone()).collect();
        let y: Vec<Vec<f64>> = samples.iter().map(|s| s.objectives.clone()).collect();
        let s = Surrogate::fit(branin.variables(), &x, &y, &SurrogateConfig::default())
            .expect("well-posed fit");
        let q = &s.quality[0];
        eprintln!("Branin surrogate: {q:?}, widths {:?}", s.models[0].widths);
        assert!(q.cv_r2 > 0.95, "{q:?}");
        // Independent check on a grid the surrogate never saw, against the closed form.
        let mut sse = 0.0;
        let mut sst = 0.0;
        let grid: Vec<(f64, f64)> = (0..21)
            .flat_map(|i| (0..21).map(move |j| (i as f64 / 20.0, j as f64 / 20.0)))
            .collect();
        let truth: Vec<f64> = grid.iter().map(|&(a, b)| Branin::value(a, b)).collect();
        let mean = truth.iter().sum::<f64>() / truth.len() as f64;
        for (&(a, b), t) in grid.iter().zip(&truth) {
            let p = s.predict(&[a, b]).expect("valid design")[0];
            sse += (p - t).powi(2);
            sst += (t - mean).powi(2);
        }
        assert!(1.0 - sse / sst > 0.95, "grid R² {}", 1.0 - sse / sst);
    }

    #[test]
    fn invalid_inputs_are_errors() {
        let vars = [Variable::continuous(0.0, 1.0)];
        let x = vec![vec![0.1], vec![0.5], vec![0.9]];
        let y = vec![vec![1.0], vec![2.0], vec![3.0]];
        let cfg = SurrogateConfig::default();
        assert!(Surrogate::fit(&vars, &[], &[], &cfg).is_err());
        assert!(Surrogate::fit(&vars, &x, &y, &cfg).is_err()); // 5 folds > 3 samples
        let cfg3 = SurrogateConfig {
            folds: 3,
            ..cfg.clone()
        };
        assert!(Surrogate::fit(&vars, &x, &y, &cfg3).is_ok());
        let nan = vec![vec![0.1], vec![f64::NAN], vec![0.9]];
        assert!(Surrogate::fit(&vars, &nan, &y, &cfg3).is_err());
        let bad_vars = [Variable::continuous(1.0, 1.0)];
        assert!(Surrogate::fit(&bad_vars, &x, &y, &cfg3).is_err());
        let bad_grid = SurrogateConfig {
            ridges: vec![],
            ..cfg3
        };
        assert!(Surrogate::fit(&vars, &x, &y, &bad_grid).is_err());
    }
}
