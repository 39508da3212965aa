//! The groove problem of MODEL.md §7 as an [`wetclutch_optim::Problem`]: minimise
//! [T_s, T_high] over the groove variables of one stage, subject to the constraints of §2.

use crate::metrics::{self, ObjectiveSettings};
use crate::variables::{GrooveBounds, GrooveVector};
use wetclutch_engine::groove::GrooveLimits;
use wetclutch_engine::{Design, InitialProfile, Pack};
use wetclutch_optim::{Evaluation, EvaluationError, Problem, Variable};

/// Objective value given to a design whose formulas break (γ ≥ 1, a non-finite result). It is
/// also infeasible by its `valid_model` violation, so constraint-domination never compares
/// this value with a real torque; it only keeps the objective vector finite.
pub const INVALID_OBJECTIVE_NM: f64 = 1e6;

/// Names of the constraint violations, in order.
pub const CONSTRAINT_NAMES: [&str; 5] = [
    "contact_area_min",
    "contact_area_max",
    "groove_fraction_max",
    "groove_angle_max",
    "valid_model",
];

/// Which variables a run optimises (paper §4.3's two groups, or all eight).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stage {
    /// All eight variables.
    Joint,
    /// [N_g, h_g, w_g, δ_r] on the initial profile without offsets.
    Structure,
    /// [φ₁..φ₄] with the structure fixed.
    Profile { structure: [f64; 4] },
}

impl Stage {
    /// Indices into the eight-vector of the variables this stage optimises.
    pub fn indices(&self) -> std::ops::Range<usize> {
        match self {
            Stage::Joint => 0..8,
            Stage::Structure => 0..4,
            Stage::Profile { .. } => 4..8,
        }
    }

    /// The full eight-vector of the stage vector `x`.
    pub fn full(&self, x: &[f64]) -> GrooveVector {
        let mut v = [0.0; 8];
        match self {
            Stage::Joint => v.copy_from_slice(x),
            Stage::Structure => v[..4].copy_from_slice(x),
            Stage::Profile { structure } => {
                v[..4].copy_from_slice(structure);
                v[4..].copy_from_slice(x);
            }
        }
        GrooveVector(v)
    }
}

/// The groove problem on the true model.
pub struct GrooveProblem {
    /// Geometry, oil, operation, dynamics and model options; its grooves are replaced.
    pub base: Design,
    pub initial: InitialProfile,
    pub limits: GrooveLimits,
    pub settings: ObjectiveSettings,
    pub stage: Stage,
    variables: Vec<Variable>,
}

impl GrooveProblem {
    pub fn new(
        base: &Design,
        initial: InitialProfile,
        bounds: &GrooveBounds,
        limits: GrooveLimits,
        settings: ObjectiveSettings,
        stage: Stage,
    ) -> Self {
        let mut base = base.clone();
        base.model.low_speed_max_rpm = settings.low_speed_max_rpm;
        let variables = bounds.variables()[stage.indices()].to_vec();
        Self {
            base,
            initial,
            limits,
            settings,
            stage,
            variables,
        }
    }

    /// The design of stage vector `x`.
    pub fn design(&self, x: &[f64]) -> Design {
        let mut d = self.base.clone();
        d.grooves = Some(self.stage.full(x).grooves(&self.initial));
        d
    }

    /// The violations of §2 plus `valid_model` (1 when the formulas break), from geometry.
    pub fn violations(&self, design: &Design, model_valid: bool) -> Vec<f64> {
        let c = metrics::constraints(design, &self.limits);
        let mut v: Vec<f64> = if c.len() == 4 {
            c.iter().map(|c| c.violation).collect()
        } else {
            vec![0.0; 4]
        };
        v.push(if model_valid && c.len() == 4 {
            0.0
        } else {
            1.0
        });
        v
    }
}

impl Problem for GrooveProblem {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }

    fn n_objectives(&self) -> usize {
        2
    }

    fn n_constraints(&self) -> usize {
        CONSTRAINT_NAMES.len()
    }

    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        let design = self.design(x);
        let objectives = Pack::new(&design)
            .map_err(wetclutch_engine::SweepError::from)
            .and_then(|pack| metrics::objectives(&pack, &self.settings));
        Ok(match objectives {
            Ok((peak, _, high)) => {
                Evaluation::new(vec![peak, high], self.violations(&design, true))
            }
            Err(_) => Evaluation::new(
                vec![INVALID_OBJECTIVE_NM, INVALID_OBJECTIVE_NM],
                self.violations(&design, false),
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem(stage: Stage) -> GrooveProblem {
        let mut base = Design::default();
        base.model.radial_nodes = 61;
        base.model.strips = 12;
        base.model.revolutions = 10;
        GrooveProblem::new(
            &base,
            InitialProfile::Radial,
            &GrooveBounds::default(),
            GrooveLimits::default(),
            ObjectiveSettings::default(),
            stage,
        )
    }

    #[test]
    fn stages_select_their_variables() {
        assert_eq!(problem(Stage::Joint).variables().len(), 8);
        assert_eq!(problem(Stage::Structure).variables().len(), 4);
        let p = problem(Stage::Profile {
            structure: [18.0, 0.5, 3.0, 0.0],
        });
        assert_eq!(p.variables().len(), 4);
        let g = p.design(&[1.0, 2.0, 3.0, 4.0]).grooves.unwrap();
        assert_eq!(g.count, 18);
        assert!((g.offsets_rad[3] - 4f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn the_radial_preset_evaluates_to_its_engine_figures() {
        let p = problem(Stage::Structure);
        let e = p.evaluate(&[18.0, 0.5, 3.0, 0.0]).unwrap();
        let mut d = p.base.clone();
        d.grooves = Some(wetclutch_engine::Grooves::radial());
        let pack = Pack::new(&d).unwrap();
        assert_eq!(e.objectives[0], pack.peak_low_speed().0);
        assert_eq!(
            e.objectives[1],
            pack.evaluate(5000.0).unwrap().torque_total_nm
        );
        assert!(
            e.violations.iter().all(|&v| v == 0.0),
            "radial is feasible: {:?}",
            e.violations
        );
    }

    #[test]
    fn overlapping_grooves_are_infeasible_not_fatal() {
        let p = problem(Stage::Joint);
        // 36 wide grooves bent to ±45° offsets overlap somewhere (γ ≥ 1) or at least violate.
        let e = p
            .evaluate(&[36.0, 0.8, 4.0, 0.0, 45.0, -45.0, 45.0, -45.0])
            .unwrap();
        assert!(e.violations.iter().sum::<f64>() > 0.0);
        assert!(e.objectives.iter().all(|o| o.is_finite()));
    }
}
