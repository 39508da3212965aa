//! The optimisation pipeline of docs/model.md §7 (paper §4.3–4.4). Every stage leaves an artefact
//! in [`OptimizationResult`], so a decision can be audited later:
//!
//! 1. optimal Latin hypercube, each sample evaluated on the true model (full metrics);
//! 2. sensitivity (standardised regression coefficients, Spearman) of each variable;
//! 3. elliptical-basis surrogates, one per objective and one per constrained rubbing speed,
//!    with k-fold cross-validated R² and RMSE;
//! 4. NSGA-II on the surrogates (geometry constraints exact, rubbing constraints from their
//!    surrogates) for the Pareto front, and the multi-island GA for single-objective
//!    scalarisations;
//! 5. verification: every candidate re-evaluated on the true model, which decides feasibility;
//!    the served front is the non-dominated subset of the feasible verified designs, and the
//!    others are kept, marked.
//!
//! Strategy `sequential` runs stages 1–5 on the structure [N_g, h_g, w_g, δ_r] with the base
//! design's initial profile θ⁰ and zero offsets (radial unless the base has another), then again on the profile [φ₁..φ₄] with the structure of the first knee fixed;
//! `joint` runs them once on all eight variables. Mode `direct` replaces 1–4 by NSGA-II on the
//! true model. Finally the knee design is swept against the base design, `radial`, `spiral70`
//! and five random feasible samples (paper Table 4, Figure 12).
//!
//! The rubbing threshold (docs/model.md §7): every true-model evaluation yields its contact bands up
//! to max_rpm, hence the first-contact speed n_c and the sustained rubbing speed. By default
//! the optimum may not start rubbing earlier than the base design with its own grooves (that
//! speed is computed once per run and reported); the first-contact limit is off by default.
//!
//! Determinism: every random choice comes from the request's seed, drawn serially; designs are
//! evaluated in parallel with order-preserving collection, so the result is the same on any
//! number of threads.
//!
//! True-model evaluations: every one of them (the base design, the samples, each direct-mode
//! generation, every verification, the reporting sweeps, the comparison) is asked of an
//! [`Evaluator`] as an [`EvaluationBatch`]. [`optimize`] evaluates them in process;
//! [`optimize_with`] takes any evaluator, and with [`Replay`] a run can stop at a batch that
//! is not evaluated yet ([`RunOutcome::Suspended`]) and be executed again once it is, by any
//! worker ([`evaluate_part`]): the result is the same, bit for bit (issue 13).
//!
//! Module map: `request` (what a run is asked and its invariants), `run` (the entry points
//! and a run from the base design to the comparison), `stage` (one stage: search,
//! verification, reporting sweeps), `nsga` (NSGA-II as the searches drive it), `batches` (the
//! one door to the true model), `progress` (the observer and its scaling onto a batch),
//! `error` ([`PipelineError`]), [`results`] (the artefact types), [`batch`] (evaluation batches
//! and their results), [`evaluator`] (the seam and its two evaluators), `worker` (the
//! evaluation of a batch), `surrogate` and `direct` (the two searches of a stage), `front`
//! (verification and the knee), `base` (the base design as a candidate and the yardstick of
//! the outcome), `comparison` (paper Table 4).

mod base;
pub mod batch;
mod batches;
mod comparison;
mod direct;
mod error;
pub mod evaluator;
mod fingerprint;
mod front;
mod nsga;
mod progress;
mod request;
pub mod results;
mod run;
mod stage;
mod surrogate;
mod worker;

pub use batch::{
    BatchId, BatchPart, BatchResult, BatchStep, ContentHash, Evaluated, EvaluationBatch,
    GrooveSource, ModelFailure,
};
pub use error::PipelineError;
pub use evaluator::{BatchStore, Evaluator, InProcess, Replay};
pub use progress::{PipelineObserver, Report};
pub use request::{validate, IslandSettings, LimitRequest, Mode, OptimizationRequest, Strategy};
pub use results::{
    BaseCandidate, CandidateOrigin, ChangePct, ComparisonEntry, CurvePoint, EvaluatedGroove,
    LimitSource, NoFeasibleHint, OptimizationResult, Outcome, ParetoDesign, Rejection,
    RubbingLimitsReport, ScalarisedOptimum, SensitivityReport, StageResult, SurrogateOutput,
    SurrogateReport, VerificationSummary,
};
pub use run::{optimize, optimize_with, resume, RunOutcome, Suspension};
pub use worker::{evaluate_batch, evaluate_part};

// What the searches and the comparison (`surrogate`, `direct`, `comparison`) take from their
// parent, where they have always found it.
use nsga::hypervolume_reference;
use run::Halt;
use stage::{stage_salt, Run, StageSearch};

/// The random feasible samples the comparison sweeps besides the named designs (paper Table 4).
const RANDOM_BASELINES: usize = 5;
