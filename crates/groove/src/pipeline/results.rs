//! The artefacts of a run (docs/model.md §7): every stage's samples, sensitivities, surrogate
//! quality, verified front and history, and the comparison. They are plain serde types, so the
//! service stores them as JSON and serves them back unchanged.

use serde::{Deserialize, Serialize};
use wetclutch_optim::{GenerationRecord, Sensitivity, SurrogateQuality};

use super::{Mode, Strategy};
use crate::metrics::{DesignMetrics, ObjectiveSettings};
use crate::objectives::Objective;
use crate::variables::GrooveVector;

/// One design evaluated on the true model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvaluatedGroove {
    /// All eight variables (groove_count, depth mm, width mm, dam ratio, offsets deg).
    pub variables: GrooveVector,
    /// `None` when the model rejects the design (its formulas break); see `error`.
    pub metrics: Option<DesignMetrics>,
    /// The run's objectives in their units, in the run's order (a rubbing speed without
    /// contact up to max_rpm scored as max_rpm + 100 rpm); `None` with `metrics`.
    pub objectives: Option<Vec<f64>>,
    pub error: Option<String>,
}

impl EvaluatedGroove {
    pub fn feasible(&self) -> bool {
        self.metrics.as_ref().is_some_and(|m| m.feasible)
    }

    /// Sum of the constraint violations (∞ when the model rejected the design).
    pub fn total_violation(&self) -> f64 {
        self.metrics.as_ref().map_or(f64::INFINITY, |m| {
            m.constraints.iter().map(|c| c.violation).sum()
        })
    }
}

/// Why a verified design is not on the served front.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Rejection {
    /// The true model rejects it (its formulas break).
    Invalid,
    /// It violates a constraint on the true model.
    Infeasible,
    /// Another verified feasible design is at least as good in every objective and better in
    /// one, on the true model.
    Dominated,
}

/// A verified member of a stage's front: true metrics and, in surrogate mode, the prediction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParetoDesign {
    #[serde(flatten)]
    pub design: EvaluatedGroove,
    /// The surrogate's objectives (absent in direct mode).
    pub surrogate_objectives: Option<Vec<f64>>,
    /// (surrogate − true)/true per objective.
    pub relative_error: Option<Vec<f64>>,
    /// The surrogate's figures of the active rubbing constraints (rubbing speeds, the transient
    /// width), in the order of the run's `constraints` (absent in direct mode).
    pub surrogate_rubbing_rpm: Option<Vec<f64>>,
    /// NSGA-II's rank and crowding distance of the design in the search; 0 and 0 for a
    /// candidate that did not come from the search (`origin`).
    pub rank: usize,
    pub crowding: f64,
    /// `None` on the served front; why not otherwise.
    pub rejected: Option<Rejection>,
    /// Feasible, and better than the base design in one of the run's objectives on the true
    /// model and worse in none (docs/model.md §7 "Outcome").
    #[serde(default)]
    pub dominates_base: bool,
    /// Where the candidate came from.
    #[serde(default)]
    pub origin: CandidateOrigin,
    /// A robust run's full tolerance study of a served front design (docs/model.md §10),
    /// beside its search values; absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study: Option<crate::robust::DesignStudy>,
}

/// Where a verified candidate came from (docs/model.md §7 stage 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum CandidateOrigin {
    /// The first front of the stage's NSGA-II search (on the surrogates, or on the true model in
    /// direct mode), re-evaluated on the true model.
    #[default]
    Search,
    /// A Latin-hypercube sample, feasible and not dominated by another feasible sample: already
    /// a true-model evaluation.
    Sample,
}

/// The single-objective optimum of one scalarisation, verified on the true model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScalarisedOptimum {
    /// Weights of the normalised objectives.
    pub weights: Vec<f64>,
    pub surrogate_objectives: Vec<f64>,
    #[serde(flatten)]
    pub design: EvaluatedGroove,
}

/// Cross-validated quality of one surrogate output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurrogateOutput {
    /// An objective's name, or the rubbing speed a constraint limits
    /// (`critical_rubbing_rpm`, `sustained_rubbing_rpm`).
    pub name: String,
    /// `objective` or `constraint`.
    pub role: String,
    #[serde(flatten)]
    pub quality: SurrogateQuality,
}

/// The surrogates of a stage (docs/model.md §7 stage 3): one per objective and one per rubbing
/// speed that a constraint limits. A constrained speed enters the search less its
/// cross-validated RMSE (a margin against the surrogate's error at the constraint boundary).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurrogateReport {
    pub outputs: Vec<SurrogateOutput>,
    pub training_samples: usize,
}

/// Sensitivities `[output][variable]` of the stage's variables, for every objective and every
/// constrained rubbing speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityReport {
    pub variables: Vec<String>,
    pub objectives: Vec<String>,
    #[serde(flatten)]
    pub values: Sensitivity,
}

/// How the verification of a stage's candidates went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct VerificationSummary {
    /// Candidates re-evaluated on the true model (the search's first front).
    pub candidates: usize,
    /// On the served front: feasible and not dominated on the true model.
    pub on_front: usize,
    pub infeasible: usize,
    pub dominated: usize,
    pub invalid: usize,
}

/// The artefacts of one stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageResult {
    /// `structure`, `profile` or `joint`.
    pub name: String,
    pub variables: Vec<String>,
    pub samples: Vec<EvaluatedGroove>,
    /// Sampled designs discarded before evaluation because their grooves overlap (γ ≥ 1).
    pub screened_out: usize,
    pub sensitivity: Option<SensitivityReport>,
    pub surrogate: Option<SurrogateReport>,
    /// The served front: the verified designs that are feasible and non-dominated on their
    /// true metrics, sorted by the first objective.
    pub pareto: Vec<ParetoDesign>,
    /// The other verified candidates, each with its [`Rejection`].
    pub rejected: Vec<ParetoDesign>,
    pub verification: VerificationSummary,
    /// Per generation of NSGA-II: hypervolume (reference point below, in minimised
    /// objectives) and feasible count.
    pub history: Vec<GenerationRecord>,
    pub hypervolume_reference: Vec<f64>,
    pub scalarised: Vec<ScalarisedOptimum>,
    /// Index into `pareto` of the knee; `None` when no verified design is feasible, and the
    /// stage's answer is then `fallback`.
    pub knee: Option<usize>,
    /// The verified design with the smallest total violation, when none is feasible.
    pub fallback: Option<ParetoDesign>,
}

impl StageResult {
    /// The stage's answer: the knee of the front, or the least-violating verified design.
    pub fn answer(&self) -> &ParetoDesign {
        match self.knee {
            Some(k) => &self.pareto[k],
            None => self
                .fallback
                .as_ref()
                .expect("a stage without a feasible front keeps its least-violating design"),
        }
    }
}

/// One speed point of a comparison curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    pub speed_rpm: f64,
    pub torque_total_nm: f64,
    pub torque_viscous_nm: f64,
    pub torque_collision_nm: f64,
}

/// One curve of the comparison (paper Table 4, Figure 12).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparisonEntry {
    /// `optimum` (absent without a feasible design), `base`, `radial`, `spiral70` or
    /// `random-1` … `random-5`.
    pub label: String,
    pub variables: Option<GrooveVector>,
    pub metrics: DesignMetrics,
    pub curve: Vec<CurvePoint>,
    /// % change of the optimum against this entry: 100·(optimum − entry)/entry; `None` when
    /// the run has no optimum.
    pub optimum_change_pct: Option<ChangePct>,
}

/// How a run ended (docs/model.md §7 "Outcome", v4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// A feasible verified front design dominates the base design.
    Improved,
    /// The verified front is not empty, but none of its designs dominates the base design.
    BaseIsBest,
    /// The verified front is empty: no design met every constraint on the true model.
    NoFeasibleDesign,
}

/// Whether the base design took part in the search (docs/model.md §7 "The base design is a
/// candidate").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaseCandidate {
    /// Its variables were the first Latin-hypercube sample and a member of every initial
    /// NSGA-II population.
    pub seeded: bool,
    /// Why not, when not (a smooth plate, another initial profile, variables outside the
    /// bounds).
    pub reason: Option<String>,
}

/// With [`Outcome::NoFeasibleDesign`]: the verified design that violates the constraints
/// least, and which ones it violates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoFeasibleHint {
    pub design: ParetoDesign,
    /// The names of its violated constraints, in the run's order.
    pub violated: Vec<String>,
}

/// % changes of the optimum against one comparison entry; a rubbing speed's change is `None`
/// where either side does not touch up to max_rpm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChangePct {
    pub peak_low_speed_torque: f64,
    pub torque_high: f64,
    pub mean_power_loss: f64,
    pub critical_rubbing_speed: Option<f64>,
    pub sustained_rubbing_speed: Option<f64>,
}

/// Where a rubbing limit came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum LimitSource {
    /// The base design's own figure, with its own grooves (the sustained and guard defaults).
    BaseDesign,
    /// Given in the request.
    Request,
    /// Switched off (`null`, and the first-contact default; a run stored before model v4 had
    /// no guard).
    #[default]
    Off,
}

/// The rubbing limits a run used, resolved (docs/model.md §7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct RubbingLimitsReport {
    /// The first-contact limit used [rpm]; null when off.
    pub critical_rubbing_min_rpm: Option<f64>,
    pub critical_source: LimitSource,
    /// The sustained-rubbing limit used [rpm]; null when off.
    pub sustained_rubbing_min_rpm: Option<f64>,
    pub sustained_source: LimitSource,
    /// The transient-contact guard used, on W_t [rpm]; null when off.
    #[serde(default)]
    pub transient_contact_max_rpm: Option<f64>,
    #[serde(default)]
    pub transient_source: LimitSource,
    /// The base design's own W_t [rpm] (null in runs stored before model v4).
    #[serde(default)]
    pub base_transient_contact_width_rpm: Option<f64>,
}

/// The whole run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimizationResult {
    pub strategy: Strategy,
    pub mode: Mode,
    pub seed: u64,
    /// The optimised objectives, in order.
    pub objectives: Vec<Objective>,
    /// The speeds the objectives were taken at.
    pub settings: ObjectiveSettings,
    /// Names of the constraint violations, in order (geometry, model validity, rubbing).
    pub constraints: Vec<String>,
    pub rubbing_limits: RubbingLimitsReport,
    /// The base design with its own grooves, on the true model.
    pub base: DesignMetrics,
    /// Whether the base design took part in the search.
    pub base_candidate: BaseCandidate,
    pub stages: Vec<StageResult>,
    pub outcome: Outcome,
    /// The answer: the knee of the last stage's front; `None` with
    /// [`Outcome::NoFeasibleDesign`].
    pub knee: Option<ParetoDesign>,
    /// With [`Outcome::NoFeasibleDesign`], the least-violating verified design.
    pub hint: Option<NoFeasibleHint>,
    /// `optimum` first when there is one, then `base`, the presets and the random designs.
    pub comparison: Vec<ComparisonEntry>,
    /// True-model evaluations spent (samples, NSGA-II in direct mode, verification, comparison).
    pub true_evaluations: usize,
}

impl OptimizationResult {
    /// The last stage: its front is the run's answer.
    pub fn final_stage(&self) -> &StageResult {
        self.stages
            .last()
            .expect("a result always has at least one stage")
    }
}
