//! Generic, deterministic optimisation for the groove design pipeline of `docs/model.md` §7:
//! optimal Latin hypercube, sensitivity analysis, elliptical-basis surrogate, NSGA-II,
//! multi-island GA and front indicators.
//!
//! The crate knows nothing about clutches: the groove problem, the surrogate and the test
//! problems all implement [`Problem`]. No I/O, no async. All random numbers come from the
//! crate's own [`Rng`] and are drawn serially on the calling thread; only problem
//! evaluations run in parallel (rayon, order-preserving), so a seed gives the same result
//! whatever the number of threads.
//!
//! Module map:
//! - [`problem`]: the [`Problem`] trait and parallel batch evaluation.
//! - [`rng`]: SplitMix64-seeded xoshiro256**.
//! - [`lhs`]: optimal (maximin) Latin hypercube.
//! - [`sensitivity`](mod@sensitivity): standardised regression coefficients and Spearman correlations.
//! - [`surrogate`]: elliptical-basis-function networks with cross-validated quality.
//! - [`operators`]: pymoo's SBX, polynomial mutation, crowding.
//! - [`nondominated`]: non-dominated sorting into Pareto fronts.
//! - `duplicates` (internal): pymoo's duplicate elimination with a sorted design set.
//! - [`nsga2`](mod@nsga2): NSGA-II with pymoo 0.6 defaults, in process or with each generation's
//!   batch evaluated by the caller ([`nsga2_batched`], which may interrupt the run).
//! - [`island`]: multi-island GA on weighted sums of normalised objectives.
//! - [`indicators`]: exact 2-D and 3-D hypervolume and IGD.
//! - `staircase` (internal): the sorted 2-D non-dominated set behind both 3-D algorithms.
//! - [`knee`]: the knee of a front for any number of objectives.
//! - [`testproblems`]: ZDT1–3, DTLZ2, Branin, SRN, sphere, Rosenbrock.

mod duplicates;
pub mod error;
pub mod indicators;
pub mod island;
pub mod knee;
pub mod lhs;
pub mod nondominated;
pub mod nsga2;
pub mod operators;
pub mod problem;
pub mod rng;
pub mod sensitivity;
mod staircase;
pub mod surrogate;
pub mod testproblems;

pub use error::OptimError;
pub use indicators::{hypervolume, hypervolume_2d, hypervolume_3d, igd, non_dominated};
pub use island::{
    island_ga, IslandConfig, IslandRecord, IslandResult, ScalarIndividual, Scalarisation,
};
pub use knee::knee_index;
pub use lhs::{
    min_distance, optimal_latin_hypercube, random_latin_hypercube, LatinHypercube, LhsConfig,
};
pub use nsga2::{
    nsga2, nsga2_batched, BatchedError, Control, GenerationRecord, Individual, Nsga2Config,
    Nsga2Result,
};
pub use operators::{PolynomialMutation, Sbx};
pub use problem::{
    dominates, evaluate_batch, evaluate_each, validate_problem, BatchEvaluator, EvaluatedDesign,
    Evaluation, EvaluationError, Outcome, Problem, Variable,
};
pub use rng::Rng;
pub use sensitivity::{sensitivity, spearman, Sensitivity};
pub use surrogate::{EbfModel, Surrogate, SurrogateConfig, SurrogateProblem, SurrogateQuality};
