//! The `Problem` trait that every optimiser of this crate works on (docs/model.md §7: one trait for
//! the groove problem, its surrogate and the test problems), and the parallel, order-preserving
//! batch evaluation.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::OptimError;

/// One design variable: its bounds and whether it is an integer (such as the groove count
/// N_g of docs/model.md §7, "integer, rounded in evaluation").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variable {
    pub lower: f64,
    pub upper: f64,
    pub integer: bool,
}

impl Variable {
    /// A continuous variable in `[lower, upper]`.
    pub fn continuous(lower: f64, upper: f64) -> Self {
        Self {
            lower,
            upper,
            integer: false,
        }
    }

    /// An integer variable in `[lower, upper]`; designs are rounded to the nearest integer
    /// inside the bounds before evaluation.
    pub fn integer(lower: f64, upper: f64) -> Self {
        Self {
            lower,
            upper,
            integer: true,
        }
    }

    /// Maps a unit coordinate `u` ∈ [0, 1] onto the variable. For an integer variable the
    /// interval is widened by half a unit at each end before rounding, so that every integer
    /// in the bounds receives an equal share of [0, 1] (the end values would otherwise get half).
    pub fn from_unit(&self, u: f64) -> f64 {
        if self.integer {
            let (lo, hi) = (self.lower.ceil() - 0.5, self.upper.floor() + 0.5);
            self.repair(lo + u * (hi - lo))
        } else {
            (self.lower + u * (self.upper - self.lower)).clamp(self.lower, self.upper)
        }
    }

    /// The value actually evaluated: integers rounded to the nearest integer inside the
    /// bounds, continuous values unchanged.
    pub fn repair(&self, x: f64) -> f64 {
        if self.integer {
            x.round().clamp(self.lower.ceil(), self.upper.floor())
        } else {
            x
        }
    }
}

/// What a problem returns for one design: all objectives are minimised; each constraint gives
/// a violation ≥ 0, where 0 means satisfied (pymoo's `CV` convention).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub objectives: Vec<f64>,
    pub violations: Vec<f64>,
}

impl Evaluation {
    pub fn new(objectives: Vec<f64>, violations: Vec<f64>) -> Self {
        Self {
            objectives,
            violations,
        }
    }

    /// An evaluation of a problem without constraints.
    pub fn unconstrained(objectives: Vec<f64>) -> Self {
        Self {
            objectives,
            violations: Vec::new(),
        }
    }
}

/// A failure of the problem's own model for one design (for example the physics refusing a
/// geometry). It aborts the optimisation with [`OptimError::Evaluation`]; a design that is
/// merely undesirable should be reported through a constraint violation instead.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct EvaluationError(pub String);

/// A minimisation problem with box bounds, optional integer variables and inequality
/// constraints expressed as violations.
///
/// The trait is object safe, so optimisers accept `&dyn Problem` as well as concrete types.
/// `Sync` is required because batches are evaluated in parallel with rayon; `evaluate` must
/// therefore be a pure function of `x` for the results to be reproducible.
pub trait Problem: Sync {
    /// Bounds and integrality of each variable, in the order of the design vector.
    fn variables(&self) -> &[Variable];

    /// Number of objectives, all minimised.
    fn n_objectives(&self) -> usize;

    /// Number of constraints, i.e. the length of [`Evaluation::violations`].
    fn n_constraints(&self) -> usize {
        0
    }

    /// Evaluates one design. Integer variables of `x` are already rounded and every value
    /// lies inside its bounds.
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError>;
}

/// A design together with its evaluation, as stored by the optimisers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvaluatedDesign {
    /// The design as evaluated (integer variables rounded).
    pub x: Vec<f64>,
    pub objectives: Vec<f64>,
    pub violations: Vec<f64>,
    /// Sum of the violations (pymoo's `CV`); 0 for a feasible design.
    pub total_violation: f64,
}

impl EvaluatedDesign {
    pub fn is_feasible(&self) -> bool {
        self.total_violation <= 0.0
    }
}

/// Checks the declared shape of a problem: at least one variable and one objective, finite
/// bounds with lower < upper, and an integer inside the bounds of every integer variable.
pub fn validate_problem<P: Problem + ?Sized>(problem: &P) -> Result<(), OptimError> {
    let vars = problem.variables();
    if vars.is_empty() {
        return Err(OptimError::InvalidData(
            "the problem has no variables".into(),
        ));
    }
    if problem.n_objectives() == 0 {
        return Err(OptimError::InvalidData(
            "the problem has no objectives".into(),
        ));
    }
    validate_variables(problem.variables())
}

/// Checks that there is at least one variable, finite bounds with lower < upper and an integer inside the bounds of every integer
/// variable.
pub(crate) fn validate_variables(vars: &[Variable]) -> Result<(), OptimError> {
    if vars.is_empty() {
        return Err(OptimError::InvalidData(
            "the problem has no variables".into(),
        ));
    }
    for (index, v) in vars.iter().enumerate() {
        if !v.lower.is_finite() || !v.upper.is_finite() {
            return Err(OptimError::InvalidVariable {
                index,
                reason: "bounds must be finite".into(),
            });
        }
        if v.lower >= v.upper {
            return Err(OptimError::InvalidVariable {
                index,
                reason: format!(
                    "lower bound {} must be below upper bound {}",
                    v.lower, v.upper
                ),
            });
        }
        if v.integer && v.lower.ceil() > v.upper.floor() {
            return Err(OptimError::InvalidVariable {
                index,
                reason: "no integer lies inside the bounds".into(),
            });
        }
    }
    Ok(())
}

/// Rounds integer variables and checks that the design is finite and inside the bounds.
fn prepare(vars: &[Variable], x: &[f64], index: usize) -> Result<Vec<f64>, OptimError> {
    if x.len() != vars.len() {
        return Err(OptimError::InvalidData(format!(
            "design {index} has {} values, the problem {} variables",
            x.len(),
            vars.len()
        )));
    }
    x.iter()
        .zip(vars)
        .enumerate()
        .map(|(k, (&value, v))| {
            if value.is_finite() && value >= v.lower && value <= v.upper {
                Ok(v.repair(value))
            } else {
                Err(OptimError::InvalidData(format!(
                    "design {index}, variable {k}: {value} is outside [{}, {}]",
                    v.lower, v.upper
                )))
            }
        })
        .collect()
}

/// Checks an evaluation against the problem's declared shape.
fn check(
    eval: Evaluation,
    x: Vec<f64>,
    n_obj: usize,
    n_con: usize,
    index: usize,
) -> Result<EvaluatedDesign, OptimError> {
    let bad = |reason: String| OptimError::InvalidEvaluation { index, reason };
    if eval.objectives.len() != n_obj {
        return Err(bad(format!(
            "{} objectives, expected {n_obj}",
            eval.objectives.len()
        )));
    }
    if eval.violations.len() != n_con {
        return Err(bad(format!(
            "{} violations, expected {n_con}",
            eval.violations.len()
        )));
    }
    if let Some(f) = eval.objectives.iter().find(|f| !f.is_finite()) {
        return Err(bad(format!("objective {f} is not finite")));
    }
    if let Some(g) = eval
        .violations
        .iter()
        .find(|g| !(g.is_finite() && **g >= 0.0))
    {
        return Err(bad(format!("violation {g} is not a finite number ≥ 0")));
    }
    let total_violation = eval.violations.iter().sum();
    Ok(EvaluatedDesign {
        x,
        objectives: eval.objectives,
        violations: eval.violations,
        total_violation,
    })
}

/// Evaluates a batch of designs in parallel (rayon) and returns the results in the order of
/// `designs`, whatever the number of threads. Integer variables are rounded first. If several
/// designs fail, the error of the first one in batch order is returned, so that even failures
/// are reproducible.
pub fn evaluate_batch<P: Problem + ?Sized>(
    problem: &P,
    designs: &[Vec<f64>],
) -> Result<Vec<EvaluatedDesign>, OptimError> {
    validate_problem(problem)?;
    let vars = problem.variables();
    let prepared = designs
        .iter()
        .enumerate()
        .map(|(i, x)| prepare(vars, x, i))
        .collect::<Result<Vec<_>, _>>()?;
    evaluate_prepared(problem, prepared)
}

/// Parallel evaluation of designs that are already rounded and inside the bounds.
pub(crate) fn evaluate_prepared<P: Problem + ?Sized>(
    problem: &P,
    designs: Vec<Vec<f64>>,
) -> Result<Vec<EvaluatedDesign>, OptimError> {
    let outcomes = evaluate_each(problem, &designs);
    check_outcomes(problem, designs, outcomes)
}

/// One design's evaluation as a batch evaluator hands it back: the problem's answer or its
/// failure (which aborts the optimisation with [`OptimError::Evaluation`]).
pub type Outcome = Result<Evaluation, EvaluationError>;

/// An evaluator of whole batches: the designs of one batch in, one [`Outcome`] per design out
/// in their order, or `Err(I)` to interrupt the optimiser (see [`crate::nsga2_batched`]).
pub type BatchEvaluator<'a, I> = dyn FnMut(&[Vec<f64>]) -> Result<Vec<Outcome>, I> + 'a;

/// `problem.evaluate` of every design in parallel (rayon), in the order of `designs` whatever
/// the number of threads: the in-process batch evaluator of the optimisers.
pub fn evaluate_each<P: Problem + ?Sized>(problem: &P, designs: &[Vec<f64>]) -> Vec<Outcome> {
    designs.par_iter().map(|x| problem.evaluate(x)).collect()
}

/// Pairs each design with its outcome and checks it against the problem's declared shape; the
/// error of the first failing design in batch order is returned, so that even failures are
/// reproducible.
pub(crate) fn check_outcomes<P: Problem + ?Sized>(
    problem: &P,
    designs: Vec<Vec<f64>>,
    outcomes: Vec<Outcome>,
) -> Result<Vec<EvaluatedDesign>, OptimError> {
    if outcomes.len() != designs.len() {
        return Err(OptimError::InvalidData(format!(
            "the batch evaluator returned {} evaluations for {} designs",
            outcomes.len(),
            designs.len()
        )));
    }
    let (n_obj, n_con) = (problem.n_objectives(), problem.n_constraints());
    designs
        .into_iter()
        .zip(outcomes)
        .enumerate()
        .map(|(index, (x, outcome))| match outcome {
            Ok(eval) => check(eval, x, n_obj, n_con, index),
            Err(e) => Err(OptimError::Evaluation {
                index,
                message: e.0,
            }),
        })
        .collect()
}

/// Pareto dominance for minimisation: `a` dominates `b` if it is no worse in every objective
/// and better in at least one.
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    let mut better = false;
    for (x, y) in a.iter().zip(b) {
        if x > y {
            return false;
        }
        if x < y {
            better = true;
        }
    }
    better
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Square;
    impl Problem for Square {
        fn variables(&self) -> &[Variable] {
            const V: [Variable; 2] = [
                Variable {
                    lower: -2.0,
                    upper: 2.0,
                    integer: false,
                },
                Variable {
                    lower: 0.0,
                    upper: 10.0,
                    integer: true,
                },
            ];
            &V
        }
        fn n_objectives(&self) -> usize {
            1
        }
        fn n_constraints(&self) -> usize {
            1
        }
        fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
            if x[0] > 1.5 {
                return Err(EvaluationError("too large".into()));
            }
            Ok(Evaluation::new(
                vec![x[0] * x[0] + x[1]],
                vec![(x[1] - 5.0).max(0.0)],
            ))
        }
    }

    #[test]
    fn batch_rounds_integers_keeps_order_and_reports_first_failure() {
        let designs: Vec<Vec<f64>> = (0..40).map(|i| vec![-1.0 + 0.05 * i as f64, 6.6]).collect();
        let out = evaluate_batch(&Square, &designs).expect("all designs are valid");
        for (d, e) in designs.iter().zip(&out) {
            assert_eq!(e.x[1], 7.0);
            assert_eq!(e.objectives[0], d[0] * d[0] + 7.0);
            assert_eq!(e.total_violation, 2.0);
        }
        let failing = vec![vec![0.0, 1.0], vec![1.8, 1.0], vec![1.9, 1.0]];
        assert_eq!(
            evaluate_batch(&Square, &failing),
            Err(OptimError::Evaluation {
                index: 1,
                message: "too large".into()
            })
        );
        assert!(evaluate_batch(&Square, &[vec![f64::NAN, 1.0]]).is_err());
        assert!(evaluate_batch(&Square, &[vec![0.0, 11.0]]).is_err());
    }

    #[test]
    fn dominance_is_strict() {
        assert!(dominates(&[1.0, 2.0], &[1.0, 3.0]));
        assert!(!dominates(&[1.0, 2.0], &[1.0, 2.0]));
        assert!(!dominates(&[0.0, 3.0], &[1.0, 2.0]));
    }
}
