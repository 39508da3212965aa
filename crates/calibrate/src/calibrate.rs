//! The calibration pipeline: validate, global start, local fits, uncertainty, curves.

use crate::error::CalibrationError;
use crate::global::global_start;
use crate::jacobian::{torque_jacobian, RELATIVE_STEP};
use crate::local::{local_fit, LocalFit};
use crate::model::{Curves, Model, Query};
use crate::observer::{CalibrationObserver, Stage};
use crate::request::CalibrationRequest;
use crate::residuals::residual_jacobian;
use crate::result::{
    CalibrationResult, Candidate, Convergence, CurvePoint, ExperimentFit, FittedParameter,
    JacobianDiagnostics, LocalFitRecord, PointFit, ResidualSummary, Warning, WarningKind,
    POOR_FIT_RELATIVE_RESIDUAL,
};
use crate::uncertainty::uncertainty;
use crate::validate::Problem;

/// Checks `request` field by field exactly as [`calibrate`] does before it runs, without
/// evaluating the engine: a service validates a calibration when it is submitted, long before
/// a worker runs it.
pub fn validate(request: &CalibrationRequest) -> Result<(), CalibrationError> {
    Problem::validate(request).map(drop)
}

/// Fits the requested parameters to the measured curves (see the crate documentation for the
/// method). Pure and deterministic: the same request gives bit-identical results on any
/// number of threads (it runs on the current rayon pool).
pub fn calibrate(
    request: &CalibrationRequest,
    observer: &dyn CalibrationObserver,
) -> Result<CalibrationResult, CalibrationError> {
    let problem = Problem::validate(request)?;
    let model = Model::new(&problem, observer);

    let candidates = 1 + problem.global_samples;
    observer.stage_started(Stage::GlobalStart { candidates });
    let ranked = global_start(&model)?;

    let starts = problem.local_starts.min(ranked.len());
    let mut fits: Vec<LocalFit> = Vec::with_capacity(starts);
    for (k, start) in ranked.iter().take(starts).enumerate() {
        observer.stage_started(Stage::LocalFit {
            start: k + 1,
            starts,
        });
        fits.push(local_fit(&model, start)?);
    }
    let best = fits
        .iter()
        .enumerate()
        .min_by(|(a, fa), (b, fb)| fa.optimum.rss().total_cmp(&fb.optimum.rss()).then(a.cmp(b)))
        .map(|(_, f)| f)
        .expect("at least one local fit: local_starts ≥ 1 and the start is a candidate");

    observer.stage_started(Stage::Uncertainty);
    let x = &best.optimum.x;
    let jacobian = torque_jacobian(&model, x, &best.optimum.curves)?;
    let n = problem.fitted_points();
    let dof = n - problem.parameters.len();
    let weight_sum: f64 = problem.points().map(|p| p.weight).sum();
    let rss = best.optimum.rss();
    let unc = uncertainty(
        &residual_jacobian(&problem, &jacobian.matrix),
        rss,
        dof,
        weight_sum,
        &problem.parameters,
        x,
    );

    observer.stage_started(Stage::Curves);
    let curves = plotting_curves(&model, x)?;

    let mut warnings = unc.warnings;
    if !best.converged {
        warnings.push(Warning::new(
            WarningKind::NotConverged,
            problem.parameters.iter().map(|p| p.parameter).collect(),
            format!(
                "the best local fit did not converge ({}); the values are its last iterate",
                best.termination
            ),
        ));
    }
    let experiments = experiment_fits(&problem, &best.optimum.curves, curves);
    warnings.extend(poor_fit_warnings(&experiments, &problem));
    Ok(CalibrationResult {
        parameters: problem
            .parameters
            .iter()
            .enumerate()
            .map(|(k, p)| FittedParameter {
                name: p.parameter,
                value: x[k],
                standard_error: unc.standard_errors[k],
                lower: p.lower,
                upper: p.upper,
                start: p.start,
                sensitivity: unc.sensitivities[k],
                identifiable: unc.identifiable[k],
            })
            .collect(),
        correlation: unc.correlation,
        residuals: ResidualSummary {
            weighted_rss: rss,
            points: n,
            degrees_of_freedom: dof,
            residual_variance: unc.residual_variance,
        },
        experiments,
        warnings,
        convergence: Convergence {
            converged: best.converged,
            termination: best.termination.clone(),
            iterations: best.iterations,
        },
        engine_evaluations: model.evaluations(),
        engine_rubbing_evaluations: model.rubbing_evaluations(),
        iterations: fits.iter().map(|f| f.iterations).sum(),
        global_start: ranked
            .iter()
            .map(|c| Candidate {
                values: c.x.clone(),
                weighted_rss: c.rss(),
            })
            .collect(),
        local_fits: fits
            .iter()
            .map(|f| LocalFitRecord {
                start: f.start.clone(),
                start_weighted_rss: f.start_rss,
                values: f.optimum.x.clone(),
                weighted_rss: f.optimum.rss(),
                iterations: f.iterations,
                converged: f.converged,
                termination: f.termination.clone(),
            })
            .collect(),
        jacobian: JacobianDiagnostics {
            relative_step: RELATIVE_STEP,
            one_sided_entries: jacobian.one_sided,
            excluded_entries: jacobian.excluded,
        },
    })
}

/// The fitted model of every experiment on `curve_points` even speeds from its lowest to its
/// highest measured speed.
fn plotting_curves(model: &Model, x: &[f64]) -> Result<Vec<Vec<CurvePoint>>, CalibrationError> {
    let problem = model.problem;
    let count = problem.curve_points;
    let grids: Vec<Vec<f64>> = problem
        .experiments
        .iter()
        .map(|e| {
            let lo = e
                .points
                .iter()
                .map(|p| p.speed_rpm)
                .fold(f64::INFINITY, f64::min);
            let hi = e.points.iter().map(|p| p.speed_rpm).fold(0.0, f64::max);
            match count {
                0 => Vec::new(),
                _ if lo == hi => vec![lo],
                _ => (0..count)
                    .map(|k| lo + (hi - lo) * k as f64 / (count - 1) as f64)
                    .collect(),
            }
        })
        .collect();
    let queries: Vec<Query> = grids
        .iter()
        .enumerate()
        .flat_map(|(experiment, speeds)| {
            speeds.iter().map(move |&speed_rpm| Query {
                candidate: 0,
                experiment,
                speed_rpm,
            })
        })
        .collect();
    let mut values = model.evaluate(&[x.to_vec()], &queries)?.into_iter();
    Ok(grids
        .iter()
        .map(|speeds| {
            speeds
                .iter()
                .zip(values.by_ref())
                .map(|(&speed_rpm, v)| CurvePoint {
                    speed_rpm,
                    torque_nm: v.torque_nm,
                    film: v.regime.film,
                    contact: v.regime.contact,
                })
                .collect()
        })
        .collect())
}

/// A `poor_fit` warning per experiment whose RMS relative residual is above
/// [`POOR_FIT_RELATIVE_RESIDUAL`], naming every fitted parameter (none of them can help).
fn poor_fit_warnings(experiments: &[ExperimentFit], problem: &Problem) -> Vec<Warning> {
    experiments
        .iter()
        .enumerate()
        .filter(|(_, e)| e.rms_relative_residual > POOR_FIT_RELATIVE_RESIDUAL)
        .map(|(k, e)| {
            Warning::new(
                WarningKind::PoorFit,
                problem.parameters.iter().map(|p| p.parameter).collect(),
                format!(
                    "experiment {k}: the fitted model misses the measurements by {:.0} % (RMS of \
                     the relative residuals); check the units of the measurements (torque in \
                     N·m, speed in rpm of the friction plate)",
                    100.0 * e.rms_relative_residual
                ),
            )
        })
        .collect()
}

fn experiment_fits(
    problem: &Problem,
    optimum: &Curves,
    curves: Vec<Vec<CurvePoint>>,
) -> Vec<ExperimentFit> {
    problem
        .experiments
        .iter()
        .zip(optimum)
        .zip(curves)
        .map(|((data, model), curve)| {
            let points: Vec<PointFit> = data
                .points
                .iter()
                .zip(model)
                .map(|(p, m)| PointFit {
                    speed_rpm: p.speed_rpm,
                    measured_nm: p.torque_nm,
                    model_nm: m.torque_nm,
                    residual_nm: m.torque_nm - p.torque_nm,
                    relative_residual: (m.torque_nm - p.torque_nm) / p.scale_nm,
                    weight: p.weight,
                    film: m.regime.film,
                    contact: m.regime.contact,
                })
                .collect();
            let rms = |f: &dyn Fn(&PointFit) -> f64| {
                (points.iter().map(|p| f(p).powi(2)).sum::<f64>() / points.len() as f64).sqrt()
            };
            ExperimentFit {
                rms_residual_nm: rms(&|p| p.residual_nm),
                rms_relative_residual: rms(&|p| p.relative_residual),
                points,
                curve,
            }
        })
        .collect()
}
