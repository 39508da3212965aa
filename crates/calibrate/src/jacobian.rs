//! ∂T/∂x by finite differences on the engine, one-sided away from jumps of the model.
//!
//! **Step.** Forward differences with h_j = 10⁻⁴·max(|x_j|, 10⁻²·(upper_j − lower_j)). The
//! classical choice for forward differences is h ≈ √ε_f·|x| (Dennis & Schnabel, *Numerical
//! Methods for Unconstrained Optimization*, §5.4), ε_f the relative noise of the function. The
//! engine's inner solves (Brent on r_e to 10⁻⁹, the equilibrium Newton, the Dormand–Prince
//! integration of rubbing points) leave a noise of order 10⁻¹⁰ of the torque: on the
//! reference plates, derivatives in pump and wobble with relative steps from 10⁻³ to 10⁻⁶
//! agree to better than 10⁻³, rubbing points included. 10⁻⁴ keeps the truncation error
//! (∝ h) near 10⁻⁴ while tolerating a noise a hundred times larger than measured, and keeps
//! the band of speeds whose regime a step can flip narrow. The floor keeps the step finite
//! at x = 0. Where x + h would leave the bounds the step goes backwards.
//!
//! **Jumps.** The drag curve is not smooth in the parameters at every point: where contact
//! starts (the collision torque sets in, docs/model.md §5.3) and at the rupture fold (the film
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::request::{CalibrationOptions, CalibrationRequest, Experiment, Measurement};
    use crate::residuals::residual_jacobian;
    use crate::uncertainty::uncertainty;
    use crate::validate::Problem;
    use crate::ParameterSpec;
    use wetclutch_engine::{Design, Grooves, Pack};

    /// `spiral70` on a coarse grid with pump 0.09 and wobble 6 mrad. Just below its rupture
    /// fold it has a narrow contact band (docs/model.md §5.3 step 4) whose start moves down as the
    /// pump coefficient grows; inside the band the collision torque rises by ≈ 9 N·m per rpm.
    fn spiral(pump: f64) -> Design {
        let mut d = Design {
            grooves: Some(Grooves::spiral70()),
            ..Design::default()
        };
        d.model.radial_nodes = 101;
        d.model.strips = 18;
        d.model.revolutions = 20;
        d.model.pump_coefficient = pump;
        d.dynamics.wobble_rad = 6e-3;
        d
    }

    fn torque(design: &Design, rpm: f64) -> f64 {
        Pack::new(design)
            .expect("valid design")
            .evaluate(rpm)
            .expect("engine evaluates")
            .torque_total_nm
    }

    /// The lowest speed of [lo, hi] at which `design` rubs, by bisection on the engine's
    /// contact flag.
    fn band_start(design: &Design, mut lo: f64, mut hi: f64) -> f64 {
        let pack = Pack::new(design).expect("valid design");
        let rubs = |n: f64| pack.evaluate(n).expect("engine").contact;
        assert!(!rubs(lo) && rubs(hi));
        while hi - lo > 1e-7 {
            let mid = 0.5 * (lo + hi);
            if rubs(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    }

    /// A point just below the contact band: the forward pump step h moves the band over it,
    /// so the naive forward difference measures the collision torque's onset divided by h.
    /// The Jacobian must take that entry backwards, on the point's own (smooth) branch.
    #[test]
    fn a_step_across_a_contact_onset_is_taken_on_the_other_side() {
        let pump = 0.09;
        // The documented step: 1e-4 · max(|x|, 1 % of the default range 0–1).
        let h = 1e-4 * pump;
        let start = band_start(&spiral(pump), 430.0, 450.0);
        let shifted = band_start(&spiral(pump + h), 430.0, 450.0);
        assert!(shifted < start - 1e-3, "{shifted} vs {start}");
        let near = start - 0.5 * (start - shifted);
        let mut speeds: Vec<f64> = (1..=60).map(|k| 100.0 * f64::from(k)).collect();
        speeds.push(near);
        let truth = spiral(pump);
        let measurements = speeds
            .iter()
            .map(|&n| Measurement::new(n, torque(&truth, n)))
            .collect();
        let request = CalibrationRequest {
            experiments: vec![Experiment {
                design: spiral(0.06),
                measurements,
            }],
            parameters: vec![
                ParameterSpec::new("pump_coefficient"),
                ParameterSpec::new("wobble_mrad"),
            ],
            options: CalibrationOptions::default(),
        };
        let problem = Problem::validate(&request).expect("valid request");
        let model = Model::new(&problem, &());
        let x = vec![pump, 6.0];
        assert_eq!(signed_step(&model, &x, 0), h);
        let base = model
            .curves(std::slice::from_ref(&x))
            .expect("engine")
            .remove(0);
        let j = torque_jacobian(&model, &x, &base).expect("engine");
        assert_eq!((j.one_sided, j.excluded), (1, 0));

        let row = speeds.len() - 1;
        let t0 = torque(&truth, near);
        let naive = (torque(&spiral(pump + h), near) - t0) / h;
        let backward = (t0 - torque(&spiral(pump - h), near)) / h;
        assert_eq!(j.matrix[(row, 0)], backward);
        // Below the band the film is full, and a full film's torque does not involve c_pump
        // (docs/model.md §4: T_v = ∫2πμ|Δω|r³⟨1/h⟩dr): the branch derivative is exactly 0.
        assert_eq!(base[0][row].regime.film, crate::FilmState::Full);
        assert_eq!(backward, 0.0);
        // The naive difference is the collision torque's onset over h: far larger than the
        // pump sensitivity of any point of the curve.
        let largest = j.matrix.column(0).amax();
        assert!(naive.abs() > 100.0 * largest, "{naive} vs {largest}");

        // What the naive entry would do to the standard error of the pump coefficient: the
        // one point would claim to pin it. With the one-sided entry it adds what it should:
        // nothing.
        let jr = residual_jacobian(&problem, &j.matrix);
        let mut naive_jr = jr.clone();
        naive_jr[(row, 0)] = naive * problem.experiments[0].points[row].weight.sqrt()
            / problem.experiments[0].points[row].scale_nm;
        let without = jr.clone().remove_row(row);
        let params = &problem.parameters;
        let se = |m: &nalgebra::DMatrix<f64>| {
            uncertainty(m, 0.0244, 59, 61.0, params, &x).standard_errors[0].expect("identifiable")
        };
        let (aware, naive_se, reference) = (se(&jr), se(&naive_jr), se(&without));
        assert!(
            (aware / reference - 1.0).abs() < 1e-12,
            "{aware} vs {reference}"
        );
        assert!(naive_se < 0.1 * aware, "{naive_se} vs {aware}");
    }
}
