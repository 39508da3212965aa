//! ∂T/∂x by finite differences on the engine, one-sided away from jumps of the model.
//!
//! **Step.** Forward differences with h_j = 10⁻⁴·max(|x_j|, 10⁻²·(upper_j − lower_j)). The
//! classical choice for forward differences is h ≈ √ε_f·|x| (Dennis & Schnabel, *Numerical
//! Methods for Unconstrained Optimization*, §5.4), ε_f the relative noise of the function. The
//! engine's inner solves (Brent on r_e to 10⁻⁹, the equilibrium Newton, the Dormand–Prince
//! integration of rubbing points) leave a noise measured below 10⁻⁹ of the torque: derivatives
//! with relative steps from 10⁻³ to 10⁻⁶ agree to 10⁻⁴. 10⁻⁴ keeps the truncation error
//! (∝ h) and the rounding error (∝ ε_f/h) both near 10⁻⁴, and keeps the band of speeds whose
//! regime a step can flip narrow. The floor keeps the step finite at x = 0. Where x + h would
//! leave the bounds the step goes backwards.
//!
//! **Jumps.** The drag curve is not smooth in the parameters at every point: where contact
//! starts (the collision torque sets in, MODEL.md §5.3) and at the rupture fold (the film
//! aerates and the viscous torque jumps, §4; contact bands sit there too, §5.3 step 4). A
//! difference across such an edge measures the jump divided by h, not a derivative. So every
//! evaluation carries the point's [`Regime`] (film state and contact flag); where the
//! perturbed point's regime differs from the base point's, the difference is taken on the
//! other side instead (x − h, one more evaluation of that point only), which lies on the
//! base point's smooth branch: the one-sided derivative of the branch the point is on. If the
//! other side also changes regime (a band narrower than 2h) or would leave the bounds, the
//! entry is set to 0: the point is left out of that column of the Jacobian, which then only
//! steers the step by the points it can describe. The residual itself always includes every
//! point, so a step that moves a point across an edge is judged by its true effect.

use nalgebra::DMatrix;

use crate::error::CalibrationError;
use crate::model::{Curves, Model, Query};

/// Relative finite-difference step (see the module documentation).
pub(crate) const RELATIVE_STEP: f64 = 1e-4;

/// Floor of the step as a fraction of the bounds' range.
const STEP_FLOOR_FRACTION: f64 = 1e-2;

/// ∂T/∂x at the measured points and how the jumps were handled.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct TorqueJacobian {
    /// Rows in residual order (experiment by experiment), one column per parameter, in N·m
    /// per unit of the parameter.
    pub matrix: DMatrix<f64>,
    /// Entries taken on the other side because the first step changed the point's regime.
    pub one_sided: usize,
    /// Entries set to 0 because both sides changed the regime.
    pub excluded: usize,
}

/// The signed step of parameter `j` at `x`: forward unless that leaves the bounds.
pub(crate) fn signed_step(model: &Model, x: &[f64], j: usize) -> f64 {
    let p = &model.problem.parameters[j];
    let h = RELATIVE_STEP * x[j].abs().max(STEP_FLOOR_FRACTION * p.range());
    if x[j] + h <= p.upper {
        h
    } else {
        -h
    }
}

/// ∂T/∂x at `x`, where the model values are `base`.
pub(crate) fn torque_jacobian(
    model: &Model,
    x: &[f64],
    base: &Curves,
) -> Result<TorqueJacobian, CalibrationError> {
    let problem = model.problem;
    let n_params = problem.parameters.len();
    let steps: Vec<f64> = (0..n_params).map(|j| signed_step(model, x, j)).collect();
    let shifted = |sign: f64| -> Vec<Vec<f64>> {
        (0..n_params)
            .map(|j| {
                let mut y = x.to_vec();
                y[j] += sign * steps[j];
                y
            })
            .collect()
    };
    let first = shifted(1.0);
    let first_side = model.curves(&first)?;

    let base_points: Vec<_> = base.iter().flatten().copied().collect();
    let speeds: Vec<(usize, f64)> = problem
        .experiments
        .iter()
        .enumerate()
        .flat_map(|(e, data)| data.points.iter().map(move |p| (e, p.speed_rpm)))
        .collect();
    let mut matrix = DMatrix::zeros(base_points.len(), n_params);
    let mut retries = Vec::new();
    let mut retry_queries = Vec::new();
    for (j, curves) in first_side.iter().enumerate() {
        for (i, perturbed) in curves.iter().flatten().enumerate() {
            if perturbed.regime == base_points[i].regime {
                matrix[(i, j)] = (perturbed.torque_nm - base_points[i].torque_nm) / steps[j];
            } else {
                let p = &problem.parameters[j];
                let other = x[j] - steps[j];
                if (p.lower..=p.upper).contains(&other) {
                    retries.push((i, j));
                    retry_queries.push(Query {
                        candidate: j,
                        experiment: speeds[i].0,
                        speed_rpm: speeds[i].1,
                    });
                }
            }
        }
    }
    let other_side = model.evaluate(&shifted(-1.0), &retry_queries)?;
    let mut one_sided = 0;
    for (&(i, j), point) in retries.iter().zip(&other_side) {
        if point.regime == base_points[i].regime {
            matrix[(i, j)] = (base_points[i].torque_nm - point.torque_nm) / steps[j];
            one_sided += 1;
        }
    }
    let flipped = first_side
        .iter()
        .flat_map(|curves| curves.iter().flatten())
        .zip(base_points.iter().cycle())
        .filter(|(perturbed, b)| perturbed.regime != b.regime)
        .count();
    Ok(TorqueJacobian {
        matrix,
        one_sided,
        excluded: flipped - one_sided,
    })
}
