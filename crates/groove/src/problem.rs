//! The groove problem of docs/model.md §7 as an [`wetclutch_optim::Problem`]: minimise two or three
//! objectives over the groove variables of one stage, subject to the geometric constraints of
//! §2 and the rubbing-threshold constraints of §7.

use crate::metrics::{
    self, DesignMetrics, Detail, ObjectiveSettings, RubbingLimits, RubbingSpeeds,
};
use crate::objectives::Objective;
use crate::variables::{GrooveBounds, GrooveVector};
use wetclutch_engine::groove::GrooveLimits;
use wetclutch_engine::{Design, InitialProfile, SweepError};
use wetclutch_optim::{Evaluation, EvaluationError, Problem, Variable};

/// Objective value given to a design whose formulas break (γ ≥ 1, a non-finite result). It is
/// also infeasible by its `valid_model` violation, so constraint-domination never compares
/// this value with a real one; it only keeps the objective vector finite.
pub const INVALID_OBJECTIVE: f64 = 1e6;

/// Names of the geometric constraint violations and of model validity, in order; the active
/// rubbing constraints follow them.
pub const GEOMETRY_CONSTRAINT_NAMES: [&str; 5] = [
    "contact_area_min",
    "contact_area_max",
    "groove_fraction_max",
    "groove_angle_max",
    "valid_model",
];

/// What a run optimises and under which constraints: the same for the true model and the
/// surrogate.
#[derive(Debug, Clone, PartialEq)]
pub struct Formulation {
    pub objectives: Vec<Objective>,
    pub settings: ObjectiveSettings,
    pub limits: GrooveLimits,
    pub rubbing: RubbingLimits,
}

impl Formulation {
    /// Every constraint's name, in the order of [`Self::violations`].
    pub fn constraint_names(&self) -> Vec<String> {
        GEOMETRY_CONSTRAINT_NAMES
            .iter()
            .copied()
            .chain(self.rubbing.names())
            .map(String::from)
            .collect()
    }

    /// The objectives of `m` in their units, in the run's order: in a robust run, each
    /// objective's statistic over the tolerance samples (docs/model.md §10).
    pub fn values(&self, m: &DesignMetrics) -> Vec<f64> {
        if let Some(r) = &m.robust {
            return r.objectives.clone();
        }
        self.objectives
            .iter()
            .map(|o| o.value(m, self.settings.max_rpm))
            .collect()
    }

    /// The values the optimisers minimise (maximised objectives negated).
    pub fn minimised(&self, values: &[f64]) -> Vec<f64> {
        self.objectives
            .iter()
            .zip(values)
            .map(|(o, &v)| o.minimised(v))
            .collect()
    }

    /// The detail every evaluation of the run needs: the reporting sweep when an objective or
    /// a constraint uses the first contact or the mean power loss, otherwise the search level.
    pub fn detail(&self) -> Detail {
        let needs_sweep = self.rubbing.needs_critical()
            || self
                .objectives
                .iter()
                .any(|o| *o == Objective::MeanPowerLoss || o.needs_bands());
        if needs_sweep {
            Detail::Report
        } else {
            Detail::Search
        }
    }

    /// The violations of §2, `valid_model` (1 when the formulas break) and the active rubbing
    /// constraints at the design's rubbing speeds (first contact, sustained).
    pub fn violations(
        &self,
        design: &Design,
        model_valid: bool,
        rubbing: RubbingSpeeds,
    ) -> Vec<f64> {
        let c = metrics::constraints(design, &self.limits);
        let geometric = c.len() == 4;
        let mut v: Vec<f64> = if geometric {
            c.iter().map(|c| c.violation).collect()
        } else {
            vec![0.0; 4]
        };
        v.push(if model_valid && geometric { 0.0 } else { 1.0 });
        v.extend(
            self.rubbing
                .constraints(rubbing)
                .iter()
                .map(|c| c.violation),
        );
        v
    }

    /// The full figures of a design at [`Self::detail`] or `at_least`, whichever is more.
    pub fn metrics(&self, design: &Design, at_least: Detail) -> Result<DesignMetrics, SweepError> {
        let detail = if at_least == Detail::Report {
            Detail::Report
        } else {
            self.detail()
        };
        metrics::evaluate_metrics(design, &self.settings, &self.limits, &self.rubbing, detail)
    }
}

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
    pub formulation: Formulation,
    pub stage: Stage,
    variables: Vec<Variable>,
}

impl GrooveProblem {
    pub fn new(
        base: &Design,
        initial: InitialProfile,
        bounds: &GrooveBounds,
        formulation: Formulation,
        stage: Stage,
    ) -> Self {
        let mut base = base.clone();
        base.model.low_speed_max_rpm = formulation.settings.low_speed_max_rpm;
        let variables = bounds.variables()[stage.indices()].to_vec();
        Self {
            base,
            initial,
            formulation,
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

    /// What the optimiser sees of `design` with its search-level figures: the minimised
    /// objectives and every violation; `None` (the formulas break) gives
    /// [`INVALID_OBJECTIVE`]s and the `valid_model` violation. One function for the
    /// in-process [`Problem::evaluate`] and for figures that come back in a batch result.
    pub fn evaluation(&self, design: &Design, metrics: Option<&DesignMetrics>) -> Evaluation {
        let f = &self.formulation;
        match metrics {
            Some(m) => {
                let rubbing = RubbingSpeeds {
                    critical_rpm: m.critical_rubbing_rpm(),
                    sustained_rpm: m.sustained_rubbing_rpm,
                    transient_width_rpm: m.transient_contact_width_rpm,
                    sustained_probability: m
                        .robust
                        .as_ref()
                        .and_then(|r| r.sustained_rubbing_probability),
                };
                Evaluation::new(
                    f.minimised(&f.values(m)),
                    f.violations(design, true, rubbing),
                )
            }
            None => Evaluation::new(
                vec![INVALID_OBJECTIVE; f.objectives.len()],
                f.violations(
                    design,
                    false,
                    RubbingSpeeds {
                        // No figures: the guard counts as met, like the speeds; `valid_model`
                        // makes the design infeasible anyway.
                        transient_width_rpm: Some(0.0),
                        sustained_probability: Some(0.0),
                        ..RubbingSpeeds::default()
                    },
                ),
            ),
        }
    }
}

impl Problem for GrooveProblem {
    fn variables(&self) -> &[Variable] {
        &self.variables
    }

    fn n_objectives(&self) -> usize {
        self.formulation.objectives.len()
    }

    fn n_constraints(&self) -> usize {
        GEOMETRY_CONSTRAINT_NAMES.len() + self.formulation.rubbing.names().len()
    }

    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        let design = self.design(x);
        let metrics = self.formulation.metrics(&design, Detail::Search).ok();
        Ok(self.evaluation(&design, metrics.as_ref()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objectives::DEFAULT_OBJECTIVES;
    use wetclutch_engine::Pack;

    fn formulation(objectives: &[Objective], rubbing: RubbingLimits) -> Formulation {
        Formulation {
            objectives: objectives.to_vec(),
            settings: ObjectiveSettings::default(),
            limits: GrooveLimits::default(),
            rubbing,
        }
    }

    fn problem(stage: Stage, f: Formulation) -> GrooveProblem {
        let mut base = Design::default();
        base.model.radial_nodes = 61;
        base.model.strips = 12;
        base.model.revolutions = 10;
        GrooveProblem::new(
            &base,
            InitialProfile::Radial,
            &GrooveBounds::default(),
            f,
            stage,
        )
    }

    #[test]
    fn stages_select_their_variables() {
        let f = formulation(&DEFAULT_OBJECTIVES, RubbingLimits::default());
        assert_eq!(problem(Stage::Joint, f.clone()).variables().len(), 8);
        assert_eq!(problem(Stage::Structure, f.clone()).variables().len(), 4);
        let p = problem(
            Stage::Profile {
                structure: [18.0, 0.5, 3.0, 0.0],
            },
            f,
        );
        assert_eq!(p.variables().len(), 4);
        let g = p.design(&[1.0, 2.0, 3.0, 4.0]).grooves.unwrap();
        assert_eq!(g.count, 18);
        assert!((g.offsets_rad[3] - 4f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn the_radial_preset_evaluates_to_its_engine_figures() {
        let rubbing = RubbingLimits {
            critical_min_rpm: None,
            sustained_min_rpm: Some(4000.0),
            transient_max_rpm: None,
            sustained_probability_max: None,
        };
        let p = problem(Stage::Structure, formulation(&DEFAULT_OBJECTIVES, rubbing));
        assert_eq!(p.n_constraints(), 6);
        let e = p.evaluate(&[18.0, 0.5, 3.0, 0.0]).unwrap();
        let mut d = p.base.clone();
        d.grooves = Some(wetclutch_engine::Grooves::radial());
        let pack = Pack::new(&d).unwrap();
        assert_eq!(e.objectives[0], pack.peak_low_speed().0);
        assert_eq!(
            e.objectives[1],
            pack.evaluate(5000.0).unwrap().torque_total_nm
        );
        // Geometrically feasible; rubs from its sustained onset, below the 4000 rpm limit.
        assert!(
            e.violations[..5].iter().all(|&v| v == 0.0),
            "{:?}",
            e.violations
        );
        let onset = pack
            .sweep(&ObjectiveSettings::default().report_grid(), &())
            .unwrap()
            .summary
            .sustained_rubbing_rpm
            .expect("radial rubs below 5000 rpm");
        assert_eq!(e.violations[5], (4000.0 - onset) / 4000.0);
    }

    #[test]
    fn three_objectives_come_from_the_reporting_sweep_with_the_speed_maximised() {
        let objectives = [
            Objective::PeakLowSpeedTorque,
            Objective::MeanPowerLoss,
            Objective::CriticalRubbingSpeed,
        ];
        let f = formulation(&objectives, RubbingLimits::default());
        assert_eq!(f.detail(), Detail::Report);
        let p = problem(Stage::Structure, f);
        let e = p.evaluate(&[18.0, 0.5, 3.0, 0.0]).unwrap();
        let m = metrics::evaluate_metrics(
            &p.design(&[18.0, 0.5, 3.0, 0.0]),
            &ObjectiveSettings::default(),
            &GrooveLimits::default(),
            &RubbingLimits::default(),
            Detail::Report,
        )
        .unwrap();
        assert_eq!(e.objectives[0], m.peak_low_speed_torque_nm);
        assert_eq!(e.objectives[1], m.reported().mean_power_loss_w);
        assert_eq!(
            e.objectives[2],
            -m.critical_rubbing_rpm().expect("radial touches")
        );
    }

    #[test]
    fn overlapping_grooves_are_infeasible_not_fatal() {
        let f = formulation(&DEFAULT_OBJECTIVES, RubbingLimits::default());
        let p = problem(Stage::Joint, f);
        // 36 wide grooves bent to ±45° offsets overlap somewhere (γ ≥ 1) or at least violate.
        let e = p
            .evaluate(&[36.0, 0.8, 4.0, 0.0, 45.0, -45.0, 45.0, -45.0])
            .unwrap();
        assert!(e.violations.iter().sum::<f64>() > 0.0);
        assert!(e.objectives.iter().all(|o| o.is_finite()));
    }
}
