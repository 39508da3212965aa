//! The local fit: Levenberg–Marquardt (the `levenberg-marquardt` crate, a port of MINPACK's
//! `lmder` trust-region algorithm with its column scaling) on the bound-mapped parameters.
//!
//! The crate asks for residuals after each trial step and for the Jacobian after each
//! accepted one. Residuals come from the engine at x(u) (see `bounds`); the Jacobian is the
//! engine's finite-difference ∂T/∂x (see `jacobian`) times the residual weights and dx/du.
//! The crate cannot be interrupted, so an engine failure, a cancellation or the iteration
//! limit makes the next callback answer `None`, which ends the run; the cause is kept here.

use std::cell::{Cell, RefCell};

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};

use crate::bounds::BoxMap;
use crate::error::CalibrationError;
use crate::jacobian::torque_jacobian;
use crate::model::{Curves, Model};
use crate::residuals::{residual_jacobian, residuals};

/// Relative reduction of the sum of squares below which the fit has converged (MINPACK's
/// `ftol`): at 10⁻⁸ the parameters are within about 10⁻³ standard errors of the optimum.
const FTOL: f64 = 1e-8;
/// Relative size of the trust region below which the fit has converged (MINPACK's `xtol`).
const XTOL: f64 = 1e-8;
/// Cosine between the residual and every Jacobian column below which the fit has converged
/// (MINPACK's `gtol`).
const GTOL: f64 = 1e-8;

/// A parameter vector with its model values and residuals.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Evaluated {
    pub x: Vec<f64>,
    pub curves: Curves,
    pub residuals: DVector<f64>,
}

impl Evaluated {
    pub fn new(model: &Model, x: Vec<f64>, curves: Curves) -> Self {
        let residuals = residuals(model.problem, &curves);
        Self {
            x,
            curves,
            residuals,
        }
    }

    /// Weighted sum of squared relative residuals.
    pub fn rss(&self) -> f64 {
        self.residuals.norm_squared()
    }
}

/// The outcome of one Levenberg–Marquardt run.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LocalFit {
    pub start: Vec<f64>,
    pub start_rss: f64,
    pub optimum: Evaluated,
    /// Jacobians computed.
    pub iterations: usize,
    pub converged: bool,
    /// Why the run stopped, in words.
    pub termination: String,
}

struct LeastSquares<'m, 'p> {
    model: &'m Model<'p>,
    maps: Vec<BoxMap>,
    u: DVector<f64>,
    current: Option<Evaluated>,
    /// The last few evaluations: the crate re-sets the parameters of the accepted point
    /// after a rejected final trial.
    recent: Vec<Evaluated>,
    iterations: Cell<usize>,
    max_iterations: usize,
    out_of_iterations: Cell<bool>,
    failure: RefCell<Option<CalibrationError>>,
}

const RECENT: usize = 3;

impl LeastSquares<'_, '_> {
    fn remember(&mut self, evaluated: Evaluated) {
        if self.recent.len() == RECENT {
            self.recent.remove(0);
        }
        self.recent.push(evaluated);
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for LeastSquares<'_, '_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, u: &DVector<f64>) {
        self.u.copy_from(u);
        let x: Vec<f64> = self
            .maps
            .iter()
            .zip(u.iter())
            .map(|(m, &u)| m.to_bounded(u))
            .collect();
        if let Some(known) = self.recent.iter().find(|e| e.x == x) {
            self.current = Some(known.clone());
            return;
        }
        match self.model.curves(std::slice::from_ref(&x)) {
            Ok(mut curves) => {
                let evaluated = Evaluated::new(self.model, x, curves.remove(0));
                self.remember(evaluated.clone());
                self.current = Some(evaluated);
            }
            Err(e) => {
                self.current = None;
                self.failure.replace(Some(e));
            }
        }
    }

    fn params(&self) -> DVector<f64> {
        self.u.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.current.as_ref().map(|c| c.residuals.clone())
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let current = self.current.as_ref()?;
        if self.iterations.get() >= self.max_iterations {
            self.out_of_iterations.set(true);
            return None;
        }
        self.iterations.set(self.iterations.get() + 1);
        match torque_jacobian(self.model, &current.x, &current.curves) {
            Ok(j) => {
                let mut jr = residual_jacobian(self.model.problem, &j.matrix);
                for (mut column, (map, &u)) in jr
                    .column_iter_mut()
                    .zip(self.maps.iter().zip(self.u.iter()))
                {
                    column *= map.derivative(u);
                }
                Some(jr)
            }
            Err(e) => {
                self.failure.replace(Some(e));
                None
            }
        }
    }
}

/// Levenberg–Marquardt from `start` (already evaluated), at most `max_iterations` Jacobians.
pub(crate) fn local_fit(model: &Model, start: &Evaluated) -> Result<LocalFit, CalibrationError> {
    let parameters = &model.problem.parameters;
    let maps: Vec<BoxMap> = parameters
        .iter()
        .map(|p| BoxMap::new(p.lower, p.upper))
        .collect();
    let u0 = DVector::from_iterator(
        maps.len(),
        maps.iter()
            .zip(&start.x)
            .map(|(m, &x)| m.to_unbounded(m.interior(x))),
    );
    let mut problem = LeastSquares {
        model,
        maps,
        u: u0.clone(),
        current: None,
        recent: vec![start.clone()],
        iterations: Cell::new(0),
        max_iterations: model.problem.max_iterations,
        out_of_iterations: Cell::new(false),
        failure: RefCell::new(None),
    };
    problem.set_params(&u0);
    if let Some(e) = problem.failure.take() {
        return Err(e);
    }
    let (problem, report) = LevenbergMarquardt::new()
        .with_ftol(FTOL)
        .with_xtol(XTOL)
        .with_gtol(GTOL)
        .with_patience(4 * model.problem.max_iterations)
        .minimize(problem);
    if let Some(e) = problem.failure.take() {
        return Err(e);
    }
    let (converged, termination) = describe(&report.termination, problem.out_of_iterations.get());
    let optimum = problem
        .current
        .expect("without a failure the last evaluation succeeded");
    Ok(LocalFit {
        start: start.x.clone(),
        start_rss: start.rss(),
        optimum,
        iterations: problem.iterations.get(),
        converged,
        termination,
    })
}

/// Whether the run converged, and why it stopped.
fn describe(reason: &TerminationReason, out_of_iterations: bool) -> (bool, String) {
    if out_of_iterations {
        return (false, "iteration limit reached".into());
    }
    match reason {
        TerminationReason::ResidualsZero => (true, "the residuals vanish".into()),
        TerminationReason::Orthogonal => (
            true,
            "the residuals are orthogonal to the Jacobian (gradient test)".into(),
        ),
        TerminationReason::Converged { ftol: true, .. } => {
            (true, "the sum of squares no longer decreases (ftol)".into())
        }
        TerminationReason::Converged { .. } => {
            (true, "the parameter steps became negligible (xtol)".into())
        }
        TerminationReason::NoImprovementPossible(what) => (
            true,
            format!("no further improvement at machine precision ({what})"),
        ),
        TerminationReason::LostPatience => (false, "limit of trial evaluations reached".into()),
        other => (false, format!("stopped: {other:?}")),
    }
}
