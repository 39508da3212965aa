//! The base design's part in a run (docs/model.md §7 v4, "The base design is a candidate",
//! "Outcome"): where its grooves are a point of the search space its variables seed every
//! stage; its true objectives are the yardstick a front design must beat; and when nothing is
//! feasible, the hint says which constraints the least-violating design breaks.

use super::{BaseCandidate, OptimizationRequest, ParetoDesign, Strategy};
use crate::problem::Stage;
use crate::variables::{GrooveVector, VARIABLE_NAMES};

/// The base design's eight variables when its grooves are a point of the run's search space:
/// grooves on the run's initial profile, every variable inside its bounds. Otherwise why not,
/// for the summary.
pub(super) fn point(request: &OptimizationRequest) -> Result<GrooveVector, String> {
    let Some(grooves) = &request.base.grooves else {
        return Err("the base design is a smooth plate: it has no grooves to search from".into());
    };
    if grooves.initial != request.initial {
        return Err(
            "its grooves lie on another initial profile than the run's, so no variables describe it"
                .into(),
        );
    }
    let v = GrooveVector::from_grooves(grooves);
    let variables = request.bounds.variables();
    for ((name, value), var) in VARIABLE_NAMES.iter().zip(v.0).zip(&variables) {
        if !(value >= var.lower && value <= var.upper) {
            return Err(format!(
                "its {name} = {value} lies outside the bounds [{}, {}]",
                var.lower, var.upper
            ));
        }
    }
    Ok(v)
}

/// The base's variables of `stage`, when it is a point of that stage's space: every variable of
/// a joint stage; the structure when its offsets are zero (the structure stage has none); its
/// offsets on the profile stage's fixed structure.
pub(super) fn stage_seed(base: &GrooveVector, stage: &Stage) -> Option<Vec<f64>> {
    let v = base.0;
    match stage {
        Stage::Structure if has_offsets(base) => None,
        _ => Some(v[stage.indices()].to_vec()),
    }
}

fn has_offsets(v: &GrooveVector) -> bool {
    v.0[4..].iter().any(|&o| o != 0.0)
}

/// Whether the base took part in every stage of the run, and why not.
pub(super) fn candidate(point: &Result<GrooveVector, String>, strategy: Strategy) -> BaseCandidate {
    let reason = match point {
        Err(reason) => Some(reason.clone()),
        Ok(v) if strategy == Strategy::Sequential && has_offsets(v) => Some(
            "its profile offsets are not zero, so it is not a point of the structure stage \
             (whose profile has none); the profile stage starts from its offsets"
                .into(),
        ),
        Ok(_) => None,
    };
    BaseCandidate {
        seeded: reason.is_none(),
        reason,
    }
}

/// Relative difference below which two objective values are the same design's: the base
/// seeded as variables goes through mm ↔ m and degree ↔ radian conversions, so its figures can
/// differ from those of the base in the last bits.
const SAME_VALUE_RELATIVE: f64 = 1e-9;

/// Pareto dominance of minimised objectives `a` over `b` that ignores differences of rounding:
/// no worse in any objective, and better in one by more than [`SAME_VALUE_RELATIVE`].
pub(super) fn dominates_beyond_rounding(a: &[f64], b: &[f64]) -> bool {
    let tolerance = |b: f64| SAME_VALUE_RELATIVE * b.abs().max(1.0);
    a.iter().zip(b).all(|(&a, &b)| a <= b + tolerance(b))
        && a.iter().zip(b).any(|(&a, &b)| a < b - tolerance(b))
}

/// The names of the constraints `design` violates (`valid_model` when the model rejects it).
pub(super) fn violated_constraints(design: &ParetoDesign) -> Vec<String> {
    match &design.design.metrics {
        Some(m) => m
            .constraints
            .iter()
            .filter(|c| c.violation > 0.0)
            .map(|c| c.name.clone())
            .collect(),
        None => vec!["valid_model".to_string()],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wetclutch_engine::{Design, Grooves};

    #[test]
    fn dominance_of_the_base_ignores_rounding() {
        let base = [4.21, 1.08];
        assert!(!dominates_beyond_rounding(
            &[4.21 * (1.0 - 1e-14), 1.08],
            &base
        ));
        assert!(dominates_beyond_rounding(&[4.0, 1.08], &base));
        assert!(!dominates_beyond_rounding(&[4.0, 1.09], &base));
        assert!(!dominates_beyond_rounding(&base, &base));
        // Negated speeds (maximised objectives) are compared the same way.
        assert!(dominates_beyond_rounding(
            &[4.21, -3400.0],
            &[4.21, -3277.0]
        ));
    }

    #[test]
    fn the_base_is_a_point_only_inside_the_bounds_and_on_the_runs_profile() {
        let request = |grooves: Option<Grooves>| OptimizationRequest {
            base: Design {
                grooves,
                ..Design::default()
            },
            ..OptimizationRequest::default()
        };
        let radial = point(&request(Some(Grooves::radial()))).unwrap();
        assert_eq!(radial.0, [18.0, 0.5, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(point(&request(None)).unwrap_err().contains("smooth"));
        assert!(point(&request(Some(Grooves::spiral70())))
            .unwrap_err()
            .contains("initial profile"));
        let deep = Grooves {
            depth_m: 1.2e-3,
            ..Grooves::radial()
        };
        assert!(point(&request(Some(deep)))
            .unwrap_err()
            .contains("groove_depth_mm = 1.2"));
        // Offsets keep a base out of the structure stage, and out of "seeded" in a sequential run.
        let bent = GrooveVector([18.0, 0.5, 3.0, 0.0, 5.0, 0.0, 0.0, 0.0]);
        assert_eq!(stage_seed(&bent, &Stage::Structure), None);
        let structure = [20.0, 0.4, 2.0, 0.1];
        assert_eq!(
            stage_seed(&bent, &Stage::Profile { structure }),
            Some(vec![5.0, 0.0, 0.0, 0.0])
        );
        assert!(!candidate(&Ok(bent), Strategy::Sequential).seeded);
        assert!(candidate(&Ok(bent), Strategy::Joint).seeded);
        assert!(candidate(&Ok(radial), Strategy::Sequential).seeded);
    }
}
