//! Standard errors, correlations and identifiability at the optimum.
//!
//! The linearised covariance of weighted least squares (Bates & Watts, *Nonlinear Regression
//! Analysis and Its Applications*, §2.3): Cov(x̂) = s²·(JᵀJ)⁻¹ with J = ∂r/∂x at the optimum, in
//! the parameters' own units (not in the internal variables of `bounds`), and the residual
//! variance s² = RSS/(n − p), n the points with positive weight. Estimating s² from the fit
//! rather than trusting the weights' absolute size makes the errors right whatever the noise
//! level, provided the relative weighting is.
//!
//! **Sensitivity** of parameter j: its bound range times the weighted RMS of ∂r_i/∂x_j,
//! S_j = (u_j − l_j)·√(Σ_i J_ij² / Σ_i w_i). As r_i is a relative residual, S_j is the RMS
//! relative change of the model torque when x_j moves across its whole allowed range,
//! linearised at the optimum. Below [`SENSITIVITY_THRESHOLD`] (0.1 % over the whole range, an
//! order below what a good rig resolves) the data cannot tell the parameter's values apart: it
//! is reported without a standard error and left out of the covariance of the others (its
//! column is numerically zero and would make JᵀJ singular). A parameter that is sensitive but
//! whose standard error exceeds half its range is equally flagged: the data constrain it less
//! than the bounds do. Pairs with |correlation| > [`CORRELATION_THRESHOLD`] are flagged too.

use nalgebra::DMatrix;

use crate::result::{Warning, WarningKind};
use crate::validate::FitParameter;

/// Smallest sensitivity S_j of an identifiable parameter (see the module documentation).
pub const SENSITIVITY_THRESHOLD: f64 = 1e-3;
/// |correlation| above which a pair is reported as not separately identifiable.
pub const CORRELATION_THRESHOLD: f64 = 0.95;
/// Smallest eigenvalue of the unit-diagonal JᵀJ below which it counts as singular.
const SINGULAR_EIGENVALUE: f64 = 1e-10;
/// Distance from a bound, as a fraction of the range, at which a value counts as on it.
const AT_BOUND_FRACTION: f64 = 1e-3;

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Uncertainty {
    pub residual_variance: f64,
    pub standard_errors: Vec<Option<f64>>,
    pub correlation: Vec<Vec<Option<f64>>>,
    pub sensitivities: Vec<f64>,
    pub identifiable: Vec<bool>,
    pub warnings: Vec<Warning>,
}

/// The uncertainty of the fitted values `x`, from the residual Jacobian `j` (∂r/∂x), the
/// weighted sum of squares `rss` with `dof` = n − p degrees of freedom, and the sum of the
/// weights of the fitted points.
pub(crate) fn uncertainty(
    j: &DMatrix<f64>,
    rss: f64,
    dof: usize,
    weight_sum: f64,
    parameters: &[FitParameter],
    x: &[f64],
) -> Uncertainty {
    let p = parameters.len();
    let residual_variance = rss / dof as f64;
    let sensitivities: Vec<f64> = (0..p)
        .map(|k| parameters[k].range() * (j.column(k).norm_squared() / weight_sum).sqrt())
        .collect();
    let mut warnings = Vec::new();
    let mut identifiable = vec![true; p];
    let sensitive: Vec<usize> = (0..p)
        .filter(|&k| sensitivities[k] >= SENSITIVITY_THRESHOLD)
        .collect();
    for k in (0..p).filter(|k| !sensitive.contains(k)) {
        identifiable[k] = false;
        let fp = &parameters[k];
        warnings.push(Warning::new(
            WarningKind::NotIdentifiable,
            vec![fp.parameter],
            format!(
                "the data are insensitive to {}: across its whole range [{}, {}] it changes \
                 the model by {:.1e} (RMS, relative), below {SENSITIVITY_THRESHOLD:.0e}; its \
                 value is where the fit left it, not an estimate",
                fp.parameter, fp.lower, fp.upper, sensitivities[k]
            ),
        ));
    }

    let mut standard_errors = vec![None; p];
    let mut correlation = vec![vec![None; p]; p];
    if !sensitive.is_empty() {
        let js = j.select_columns(&sensitive);
        let normal = js.transpose() * &js;
        let scale: Vec<f64> = (0..sensitive.len())
            .map(|a| 1.0 / normal[(a, a)].sqrt())
            .collect();
        let unit = DMatrix::from_fn(sensitive.len(), sensitive.len(), |a, b| {
            normal[(a, b)] * scale[a] * scale[b]
        });
        let smallest = unit.symmetric_eigenvalues().min();
        match unit
            .clone()
            .cholesky()
            .filter(|_| smallest > SINGULAR_EIGENVALUE)
        {
            Some(cholesky) => {
                let inverse = cholesky.inverse();
                for (a, &ka) in sensitive.iter().enumerate() {
                    standard_errors[ka] =
                        Some((residual_variance * inverse[(a, a)]).sqrt() * scale[a]);
                    // The inverse of a symmetric matrix is symmetric; the Cholesky inverse is
                    // only to rounding, so one triangle is computed and mirrored.
                    for (b, &kb) in sensitive.iter().enumerate().skip(a) {
                        let rho = inverse[(a, b)] / (inverse[(a, a)] * inverse[(b, b)]).sqrt();
                        correlation[ka][kb] = Some(rho);
                        correlation[kb][ka] = Some(rho);
                    }
                }
            }
            None => {
                for &k in &sensitive {
                    identifiable[k] = false;
                }
                warnings.push(Warning::new(
                    WarningKind::NotIdentifiable,
                    sensitive.iter().map(|&k| parameters[k].parameter).collect(),
                    format!(
                        "JᵀJ is singular (smallest eigenvalue of its unit-diagonal form \
                         {smallest:.1e}): these parameters act on the data only in \
                         combination"
                    ),
                ));
            }
        }
    }

    for (k, fp) in parameters.iter().enumerate() {
        if let Some(se) = standard_errors[k].filter(|&se| se > 0.5 * fp.range()) {
            identifiable[k] = false;
            warnings.push(Warning::new(
                WarningKind::NotIdentifiable,
                vec![fp.parameter],
                format!(
                    "the standard error of {} ({se:.3e}) exceeds half its range [{}, {}]: \
                     the data constrain it less than the bounds do",
                    fp.parameter, fp.lower, fp.upper
                ),
            ));
        }
    }
    for a in 0..p {
        for b in (a + 1)..p {
            if let Some(rho) = correlation[a][b].filter(|r| r.abs() > CORRELATION_THRESHOLD) {
                warnings.push(Warning::new(
                    WarningKind::StronglyCorrelated,
                    vec![parameters[a].parameter, parameters[b].parameter],
                    format!(
                        "{} and {} are correlated ({rho:.3}): the data determine mainly a \
                         combination of the two",
                        parameters[a].parameter, parameters[b].parameter
                    ),
                ));
            }
        }
    }
    for (fp, &value) in parameters.iter().zip(x) {
        let margin = AT_BOUND_FRACTION * fp.range();
        let bound = if value <= fp.lower + margin {
            Some(("lower", fp.lower))
        } else if value >= fp.upper - margin {
            Some(("upper", fp.upper))
        } else {
            None
        };
        if let Some((side, at)) = bound {
            warnings.push(Warning::new(
                WarningKind::AtBound,
                vec![fp.parameter],
                format!(
                    "{} ended at its {side} bound {at}: the best fit may lie beyond it, and \
                     its standard error describes the curvature there only",
                    fp.parameter
                ),
            ));
        }
    }
    Uncertainty {
        residual_variance,
        standard_errors,
        correlation,
        sensitivities,
        identifiable,
        warnings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parameter::Parameter;

    fn param(parameter: Parameter, lower: f64, upper: f64) -> FitParameter {
        FitParameter {
            parameter,
            lower,
            upper,
            start: 0.5 * (lower + upper),
        }
    }

    /// Straight-line regression y = a + b·t: the textbook variances are
    /// Var(b) = s²/Σ(t − t̄)², Var(a) = s²·Σt²/(n·Σ(t − t̄)²), Corr(a, b) = −t̄·√(n/Σt²).
    #[test]
    fn a_straight_line_has_the_textbook_covariance() {
        let t: Vec<f64> = (0..10).map(|k| 0.5 + f64::from(k)).collect();
        let n = t.len() as f64;
        let j = DMatrix::from_fn(t.len(), 2, |i, c| if c == 0 { 1.0 } else { t[i] });
        let rss = 3.2;
        let dof = t.len() - 2;
        let s2 = rss / dof as f64;
        let mean = t.iter().sum::<f64>() / n;
        let sxx: f64 = t.iter().map(|v| (v - mean).powi(2)).sum();
        let stt: f64 = t.iter().map(|v| v * v).sum();
        let params = [
            param(Parameter::PumpCoefficient, -100.0, 100.0),
            param(Parameter::FrictionCoefficient, -100.0, 100.0),
        ];
        let u = uncertainty(&j, rss, dof, n, &params, &[1.0, 2.0]);
        let se_a = u.standard_errors[0].expect("identifiable");
        let se_b = u.standard_errors[1].expect("identifiable");
        assert!((se_b - (s2 / sxx).sqrt()).abs() < 1e-12);
        assert!((se_a - (s2 * stt / (n * sxx)).sqrt()).abs() < 1e-12);
        let rho = u.correlation[0][1].expect("both identifiable");
        assert!((rho + mean * (n / stt).sqrt()).abs() < 1e-12, "{rho}");
        assert_eq!(u.correlation[0][0], Some(1.0));
        assert_eq!(u.residual_variance, s2);
        // |ρ| = 0.88 here: no warning of any kind.
        assert!(u.warnings.is_empty(), "{:?}", u.warnings);
    }

    /// A correlation matrix is symmetric, exactly: a client comparing ρ_ab with ρ_ba must not
    /// see the last bit of the Cholesky inverse's rounding.
    #[test]
    fn the_correlation_matrix_is_exactly_symmetric() {
        let j = DMatrix::from_fn(12, 3, |i, c| {
            let t = 0.37 + i as f64 * 0.61;
            match c {
                0 => t.sin() + 0.3,
                1 => (0.7 * t).cos() * t,
                _ => (t * 1.3).exp().ln_1p(),
            }
        });
        let params = [
            param(Parameter::PumpCoefficient, -100.0, 100.0),
            param(Parameter::FrictionCoefficient, -100.0, 100.0),
            param(Parameter::WobbleMrad, -100.0, 100.0),
        ];
        let u = uncertainty(&j, 0.7, 9, 12.0, &params, &[1.0, 1.0, 1.0]);
        for a in 0..3 {
            assert_eq!(u.correlation[a][a], Some(1.0));
            for b in 0..3 {
                let (ab, ba) = (u.correlation[a][b], u.correlation[b][a]);
                assert!(ab.is_some(), "{a} {b}");
                assert_eq!(ab.map(f64::to_bits), ba.map(f64::to_bits), "{a} {b}");
            }
        }
    }

    #[test]
    fn a_dead_column_is_not_identifiable_and_leaves_the_other_alone() {
        let j = DMatrix::from_fn(6, 2, |i, c| if c == 0 { 0.1 * (i + 1) as f64 } else { 0.0 });
        let params = [
            param(Parameter::WobbleMrad, 0.0, 30.0),
            param(Parameter::FrictionCoefficient, 0.01, 0.5),
        ];
        let u = uncertainty(&j, 0.01, 4, 6.0, &params, &[6.0, 0.12]);
        assert_eq!(u.sensitivities[1], 0.0);
        assert_eq!(u.standard_errors[1], None);
        assert!(!u.identifiable[1] && u.identifiable[0]);
        // One parameter alone: Var = s²/ΣJ².
        let expected = (0.01 / 4.0 / j.column(0).norm_squared()).sqrt();
        assert!((u.standard_errors[0].expect("sensitive") - expected).abs() < 1e-15);
        assert_eq!(u.warnings.len(), 1);
        assert_eq!(u.warnings[0].kind, WarningKind::NotIdentifiable);
        assert_eq!(
            u.warnings[0].parameters,
            vec![Parameter::FrictionCoefficient]
        );
    }

    #[test]
    fn proportional_columns_are_singular_and_near_proportional_ones_correlated() {
        let base: Vec<f64> = (0..8).map(|i| 1.0 + 0.3 * f64::from(i)).collect();
        let params = [
            param(Parameter::PumpCoefficient, 0.0, 1.0),
            param(Parameter::ViscosityFactor, 0.3, 3.0),
        ];
        let singular = DMatrix::from_fn(8, 2, |i, c| base[i] * if c == 0 { 1.0 } else { 2.0 });
        let u = uncertainty(&singular, 0.1, 6, 8.0, &params, &[0.5, 1.0]);
        assert_eq!(u.standard_errors, vec![None, None]);
        assert!(u
            .warnings
            .iter()
            .any(|w| w.kind == WarningKind::NotIdentifiable && w.parameters.len() == 2));

        let near = DMatrix::from_fn(8, 2, |i, c| {
            base[i] * if c == 0 { 1.0 } else { 2.0 } + if c == 1 && i % 2 == 0 { 0.1 } else { 0.0 }
        });
        let u = uncertainty(&near, 1e-6, 6, 8.0, &params, &[0.5, 1.0]);
        let rho = u.correlation[0][1].expect("not singular");
        assert!(rho.abs() > CORRELATION_THRESHOLD, "{rho}");
        assert!(u
            .warnings
            .iter()
            .any(|w| w.kind == WarningKind::StronglyCorrelated));
    }

    #[test]
    fn values_on_a_bound_are_reported() {
        let j = DMatrix::from_fn(5, 1, |i, _| 1.0 + i as f64);
        let params = [param(Parameter::WobbleMrad, 0.0, 30.0)];
        let u = uncertainty(&j, 0.01, 4, 5.0, &params, &[0.01]);
        assert_eq!(u.warnings.len(), 1);
        assert_eq!(u.warnings[0].kind, WarningKind::AtBound);
    }
}
