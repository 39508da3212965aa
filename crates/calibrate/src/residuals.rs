//! The weighted relative residuals the fit minimises.
//!
//! r_i = √w_i · (T_model(n_i) − T_meas,i) / s_i, with s_i the measured torque (floored at 1 %
//! of the curve's largest, see [`crate::validate::TORQUE_FLOOR_FRACTION`]).
//!
//! Why relative: a drag curve spans more than a decade of torque (≈ 0.5 N·m at 100 rpm, ≈ 4 N·m
//! at the peak, ≈ 1 N·m at high speed), and a torque transducer's error is a fraction of its
//! reading. With multiplicative noise T_meas = T_true·(1 + σ·z), the variance of point i is
//! (σ·T_i)², so the maximum-likelihood (and minimum-variance linear) estimator weights each
//! squared residual by 1/T_i²: absolute residuals would let the low-speed peak dominate and
//! give standard errors that are wrong where the noise is not uniform. The scale is the
//! measured torque, not the model's: the weights then do not depend on the parameters (a true
//! weighted least-squares problem with a simple Jacobian). Dividing by the noisy reading biases
//! the fitted torque level by about −2σ² (−0.08 % at 2 % noise), far below the scatter of a
//! level fitted to n points, σ/√n (0.18 % for 120 points).

use nalgebra::{DMatrix, DVector};

use crate::model::Curves;
use crate::validate::Problem;

/// √w_i / s_i for every measured point, in residual order.
pub(crate) fn row_factors(problem: &Problem) -> Vec<f64> {
    problem
        .points()
        .map(|p| p.weight.sqrt() / p.scale_nm)
        .collect()
}

/// The residual vector at the model values `curves`.
pub(crate) fn residuals(problem: &Problem, curves: &Curves) -> DVector<f64> {
    let model = curves.iter().flatten();
    DVector::from_iterator(
        problem.points().count(),
        problem
            .points()
            .zip(model)
            .map(|(p, m)| p.weight.sqrt() * (m.torque_nm - p.torque_nm) / p.scale_nm),
    )
}

/// ∂r/∂x from ∂T/∂x (rows in residual order).
pub(crate) fn residual_jacobian(problem: &Problem, torque_jacobian: &DMatrix<f64>) -> DMatrix<f64> {
    let mut j = torque_jacobian.clone();
    for (mut row, factor) in j.row_iter_mut().zip(row_factors(problem)) {
        row *= factor;
    }
    j
}
