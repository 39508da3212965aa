//! The groove optimisation of docs/model.md §7 (paper §4.2–4.4): the clutch-specific problem that
//! connects the drag-torque engine (`wetclutch-engine`) to the generic optimisers
//! (`wetclutch-optim`), and the staged pipeline whose every artefact is kept for audit.
//!
//! Module map:
//! - [`variables`]: the eight groove variables, their bounds and the mapping to a design.
//! - [`objectives`]: the objectives a run may name, and how they are minimised.
//! - [`metrics`]: everything reported for one groove design (objectives, contact bands and
//!   rubbing speeds, power, ψ, constraints).
//! - [`problem`]: the formulation and the groove problem as an `optim::Problem`.
//! - [`robust`]: objectives as statistics over tolerance samples and the chance constraint
//!   on sustained rubbing (docs/model.md §10).
//! - [`pipeline`]: LHS → sensitivity → surrogates → NSGA-II → verification → comparison, with
//!   every true-model evaluation asked of an evaluator as a batch, in process or distributed.

pub mod metrics;
pub mod objectives;
pub mod pipeline;
pub mod problem;
pub mod robust;
pub mod variables;

pub use metrics::{
    evaluate_metrics, Band, Constraint, DesignMetrics, ObjectiveSettings, RubbingLimits,
};
pub use objectives::{Objective, DEFAULT_OBJECTIVES};
pub use pipeline::{
    evaluate_batch, evaluate_part, optimize, optimize_with, resume, validate, BaseCandidate,
    BatchId, BatchPart, BatchResult, BatchStep, BatchStore, CandidateOrigin, ChangePct,
    ComparisonEntry, ContentHash, CurvePoint, Evaluated, EvaluatedGroove, EvaluationBatch,
    Evaluator, GrooveSource, InProcess, IslandSettings, LimitRequest, LimitSource, Mode,
    ModelFailure, NoFeasibleHint, OptimizationRequest, OptimizationResult, Outcome, ParetoDesign,
    PipelineError, PipelineObserver, Rejection, Replay, Report, RubbingLimitsReport, RunOutcome,
    ScalarisedOptimum, SensitivityReport, StageResult, Strategy, SurrogateOutput, SurrogateReport,
    Suspension, VerificationSummary,
};
pub use problem::{Formulation, GrooveProblem, Stage};
pub use robust::{RobustFigures, Robustness, Statistic};
pub use variables::{GrooveBounds, GrooveValues, GrooveVector, VARIABLE_NAMES};
