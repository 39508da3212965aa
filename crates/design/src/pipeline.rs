//! The optimisation pipeline of MODEL.md §7 (paper §4.3–4.4). Every stage leaves an artefact
//! in [`OptimizationResult`], so a decision can be audited later:
//!
//! 1. optimal Latin hypercube, each sample evaluated on the true model (full metrics);
//! 2. sensitivity (standardised regression coefficients, Spearman) of each variable;
//! 3. elliptical-basis surrogate per objective with k-fold cross-validated R² and RMSE;
//! 4. NSGA-II on the surrogate (geometry constraints exact) for the Pareto front, and the
//!    multi-island GA for the single-objective scalarisations;
//! 5. verification: every front design re-evaluated on the true model.
//!
//! Strategy `sequential` runs stages 1–5 on the structure [N_g, h_g, w_g, δ_r] with a radial
//! profile, then again on the profile [φ₁..φ₄] with the structure of the first knee fixed;
//! `joint` runs them once on all eight variables. Mode `direct` replaces 1–4 by NSGA-II on the
//! true model. Finally the knee design is swept against `radial`, `spiral70` and five random
//! feasible samples (paper Table 4, Figure 12).
//!
//! Determinism: every random choice comes from the request's seed, drawn serially; designs are
//! evaluated in parallel with order-preserving collection, so the result is the same on any
//! number of threads.

use crate::metrics::{self, DesignMetrics, ObjectiveSettings, REPORT_GRID_STEP_RPM};
use crate::problem::{GrooveProblem, Stage, CONSTRAINT_NAMES};
use crate::variables::{GrooveBounds, GrooveVector, VARIABLE_NAMES};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};
use wetclutch_engine::groove::GrooveLimits;
use wetclutch_engine::{speed_grid, Design, Grooves, InitialProfile, Pack, SweepError};
use wetclutch_optim::{
    island_ga, nsga2, optimal_latin_hypercube, random_latin_hypercube, sensitivity, Control,
    GenerationRecord, IslandConfig, LhsConfig, Nsga2Config, OptimError, Problem, Rng,
    Scalarisation, Sensitivity, Surrogate, SurrogateConfig, SurrogateQuality,
};

/// How the variables are grouped (paper §4.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    Sequential,
    Joint,
}

/// Where NSGA-II runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    Surrogate,
    Direct,
}

/// Island GA settings for the scalarisations (MODEL.md §7 stage 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IslandSettings {
    pub islands: usize,
    pub migration_interval: usize,
    pub migration_rate: f64,
}

impl Default for IslandSettings {
    fn default() -> Self {
        Self {
            islands: 4,
            migration_interval: 5,
            migration_rate: 0.1,
        }
    }
}

/// Everything a run needs. The base design supplies geometry, oil, operation, dynamics and
/// model options; its grooves are what is optimised.
#[derive(Debug, Clone, PartialEq)]
pub struct OptimizationRequest {
    pub base: Design,
    /// θ⁰ of the optimised grooves (radial unless the base design has another profile).
    pub initial: InitialProfile,
    pub bounds: GrooveBounds,
    pub limits: GrooveLimits,
    pub settings: ObjectiveSettings,
    pub strategy: Strategy,
    pub mode: Mode,
    pub samples: usize,
    pub population: usize,
    pub generations: usize,
    pub islands: IslandSettings,
    pub seed: u64,
}

impl Default for OptimizationRequest {
    /// MODEL.md §7 defaults on the reference design.
    fn default() -> Self {
        Self {
            base: Design::default(),
            initial: InitialProfile::Radial,
            bounds: GrooveBounds::default(),
            limits: GrooveLimits::default(),
            settings: ObjectiveSettings::default(),
            strategy: Strategy::Sequential,
            mode: Mode::Surrogate,
            samples: 150,
            population: 100,
            generations: 200,
            islands: IslandSettings::default(),
            seed: 1,
        }
    }
}

/// Progress and cooperative cancellation of a run (called from worker threads).
pub trait PipelineObserver: Sync {
    /// `fraction` of the whole run is done; `message` says what is running.
    fn progress(&self, _fraction: f64, _message: &str) {}
    fn cancelled(&self) -> bool {
        false
    }
}

impl PipelineObserver for () {}

/// Why a run stopped without a result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PipelineError {
    #[error("{field}: {reason}")]
    Invalid { field: String, reason: String },
    #[error("cancelled")]
    Cancelled,
    #[error("optimiser: {0}")]
    Optimiser(OptimError),
    #[error("model: {0}")]
    Model(#[from] SweepError),
}

impl From<OptimError> for PipelineError {
    fn from(e: OptimError) -> Self {
        match e {
            OptimError::Cancelled { .. } => PipelineError::Cancelled,
            other => PipelineError::Optimiser(other),
        }
    }
}

/// One design evaluated on the true model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvaluatedGroove {
    /// All eight variables (groove_count, depth mm, width mm, dam ratio, offsets deg).
    pub variables: GrooveVector,
    /// `None` when the model rejects the design (its formulas break); see `error`.
    pub metrics: Option<DesignMetrics>,
    pub error: Option<String>,
}

impl EvaluatedGroove {
    /// [T_s, T_high] when the model accepted the design.
    pub fn objectives(&self) -> Option<[f64; 2]> {
        self.metrics
            .as_ref()
            .map(|m| [m.peak_low_speed_torque_nm, m.torque_high_nm])
    }

    pub fn feasible(&self) -> bool {
        self.metrics.as_ref().is_some_and(|m| m.feasible)
    }
}

/// A verified member of the Pareto front.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParetoDesign {
    #[serde(flatten)]
    pub design: EvaluatedGroove,
    /// The surrogate's [T_s, T_high] (absent in direct mode).
    pub surrogate_objectives: Option<[f64; 2]>,
    /// (surrogate − true)/true per objective.
    pub relative_error: Option<[f64; 2]>,
    pub rank: usize,
    pub crowding: f64,
}

/// The single-objective optimum of one scalarisation, verified on the true model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScalarisedOptimum {
    /// Weights of the normalised [T_s, T_high].
    pub weights: [f64; 2],
    pub surrogate_objectives: [f64; 2],
    #[serde(flatten)]
    pub design: EvaluatedGroove,
}

/// Cross-validated quality of the surrogate, per objective.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurrogateReport {
    pub objectives: Vec<String>,
    pub quality: Vec<SurrogateQuality>,
    pub training_samples: usize,
}

/// Sensitivities `[objective][variable]` of the stage's variables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityReport {
    pub variables: Vec<String>,
    pub objectives: Vec<String>,
    #[serde(flatten)]
    pub values: Sensitivity,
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
    pub pareto: Vec<ParetoDesign>,
    /// Per generation of NSGA-II: hypervolume (reference point below) and feasible count.
    pub history: Vec<GenerationRecord>,
    pub hypervolume_reference: [f64; 2],
    pub scalarised: Vec<ScalarisedOptimum>,
    /// Index into `pareto` of the knee.
    pub knee: usize,
}

/// One speed point of a comparison curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    pub speed_rpm: f64,
    pub torque_total_nm: f64,
    pub torque_viscous_nm: f64,
    pub torque_collision_nm: f64,
}

/// One curve of the comparison (paper Figure 12).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparisonEntry {
    /// `optimum`, `radial`, `spiral70` or `random-1` … `random-5`.
    pub label: String,
    pub variables: Option<GrooveVector>,
    pub metrics: DesignMetrics,
    pub curve: Vec<CurvePoint>,
    /// % change of the optimum against this entry: 100·(optimum − entry)/entry, for T_s,
    /// T_high and n_c (`None` where n_c is undefined on either side).
    pub optimum_change_pct: ChangePct,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChangePct {
    pub peak_low_speed_torque: f64,
    pub torque_high: f64,
    pub critical_rubbing_speed: Option<f64>,
}

/// The whole run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimizationResult {
    pub strategy: Strategy,
    pub mode: Mode,
    pub seed: u64,
    pub objectives: Vec<String>,
    pub constraints: Vec<String>,
    pub stages: Vec<StageResult>,
    /// The knee of the last stage.
    pub knee: ParetoDesign,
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

const OBJECTIVE_NAMES: [&str; 2] = ["peak_low_speed_torque_nm", "torque_high_nm"];
const SCALARISATION_WEIGHTS: [[f64; 2]; 3] = [[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]];
const RANDOM_BASELINES: usize = 5;
/// Latin hypercubes drawn at most to find `samples` designs the model can evaluate.
const MAX_SAMPLE_BATCHES: usize = 200;

/// Checks the request's own parameters (design validity is checked by the engine).
pub fn validate(request: &OptimizationRequest) -> Result<(), PipelineError> {
    let invalid = |field: &str, reason: String| PipelineError::Invalid {
        field: field.into(),
        reason,
    };
    request
        .bounds
        .validate()
        .map_err(|(f, r)| invalid(&format!("bounds.{f}"), r))?;
    if request.mode == Mode::Surrogate && request.samples < 10 {
        return Err(invalid(
            "samples",
            "the surrogate needs at least 10 samples".into(),
        ));
    }
    if request.population < 4 {
        return Err(invalid("population", "must be at least 4".into()));
    }
    if request.generations == 0 {
        return Err(invalid("generations", "must be at least 1".into()));
    }
    let s = &request.settings;
    if !(s.max_rpm.is_finite() && s.max_rpm >= REPORT_GRID_STEP_RPM) {
        return Err(invalid(
            "objectives.max_rpm",
            format!("must be at least {REPORT_GRID_STEP_RPM} rpm"),
        ));
    }
    if !(s.low_speed_max_rpm.is_finite() && s.low_speed_max_rpm >= 10.0) {
        return Err(invalid(
            "objectives.low_speed_max_rpm",
            "must be at least 10 rpm".into(),
        ));
    }
    let l = &request.limits;
    let finite = [
        l.contact_area_min,
        l.contact_area_max,
        l.groove_fraction_max,
        l.groove_angle_max_rad,
    ];
    if finite.iter().any(|v| !v.is_finite()) || l.contact_area_min >= l.contact_area_max {
        return Err(invalid(
            "constraints",
            "limits must be finite with contact_area_min < contact_area_max".into(),
        ));
    }
    Pack::new(&request.base).map_err(|e| invalid(&format!("design.{}", e.field), e.reason))?;
    Ok(())
}

/// Runs the pipeline (module documentation).
pub fn optimize(
    request: &OptimizationRequest,
    observer: &dyn PipelineObserver,
) -> Result<OptimizationResult, PipelineError> {
    validate(request)?;
    let mut run = Run {
        request,
        observer,
        evaluations: AtomicUsize::new(0),
    };
    let stages = match request.strategy {
        Strategy::Joint => vec![run.stage("joint", Stage::Joint, (0.0, 0.9))?],
        Strategy::Sequential => {
            let structure = run.stage("structure", Stage::Structure, (0.0, 0.45))?;
            let knee = structure.pareto[structure.knee].design.variables.0;
            let fixed = [knee[0], knee[1], knee[2], knee[3]];
            let profile = run.stage("profile", Stage::Profile { structure: fixed }, (0.45, 0.9))?;
            vec![structure, profile]
        }
    };
    let last = stages.last().expect("one stage at least");
    let knee = last.pareto[last.knee].clone();
    observer.progress(
        0.9,
        "comparison with radial, spiral70 and random feasible designs",
    );
    let comparison = run.comparison(&knee, &stages)?;
    observer.progress(1.0, "done");
    Ok(OptimizationResult {
        strategy: request.strategy,
        mode: request.mode,
        seed: request.seed,
        objectives: OBJECTIVE_NAMES.map(String::from).to_vec(),
        constraints: CONSTRAINT_NAMES.map(String::from).to_vec(),
        stages,
        knee,
        comparison,
        true_evaluations: run.evaluations.into_inner(),
    })
}

struct Run<'a> {
    request: &'a OptimizationRequest,
    observer: &'a dyn PipelineObserver,
    evaluations: AtomicUsize,
}

impl Run<'_> {
    fn check_cancel(&self) -> Result<(), PipelineError> {
        if self.observer.cancelled() {
            Err(PipelineError::Cancelled)
        } else {
            Ok(())
        }
    }

    fn problem(&self, stage: Stage) -> GrooveProblem {
        let r = self.request;
        GrooveProblem::new(
            &r.base,
            r.initial.clone(),
            &r.bounds,
            r.limits,
            r.settings,
            stage,
        )
    }

    /// Full true-model metrics of many designs in parallel (order kept), with progress over
    /// `span` of the run.
    fn evaluate_all(
        &self,
        problem: &GrooveProblem,
        designs: &[Vec<f64>],
        span: (f64, f64),
        what: &str,
    ) -> Result<Vec<EvaluatedGroove>, PipelineError> {
        let done = AtomicUsize::new(0);
        let total = designs.len().max(1);
        designs
            .par_iter()
            .map(|x| {
                self.check_cancel()?;
                let out = self.evaluate_one(problem, x);
                let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                let fraction = span.0 + (span.1 - span.0) * k as f64 / total as f64;
                self.observer.progress(
                    fraction,
                    &format!("{what}: {k} of {total} designs on the true model"),
                );
                Ok(out)
            })
            .collect()
    }

    fn evaluate_one(&self, problem: &GrooveProblem, x: &[f64]) -> EvaluatedGroove {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let design = problem.design(x);
        let variables = problem.stage.full(x);
        match metrics::evaluate_metrics(&design, &self.request.settings, &self.request.limits) {
            Ok(m) => EvaluatedGroove {
                variables,
                metrics: Some(m),
                error: None,
            },
            Err(e) => EvaluatedGroove {
                variables,
                metrics: None,
                error: Some(e.to_string()),
            },
        }
    }

    /// Stages 1–5 for one group of variables, over `span` of the run's progress.
    fn stage(
        &mut self,
        name: &str,
        stage: Stage,
        span: (f64, f64),
    ) -> Result<StageResult, PipelineError> {
        self.check_cancel()?;
        let r = self.request;
        let problem = self.problem(stage);
        let names: Vec<String> = VARIABLE_NAMES[stage.indices()]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let at = |f: f64| span.0 + (span.1 - span.0) * f;
        let seed = r.seed ^ stage_salt(name);
        let mut screened_out = 0;

        let (samples, sensitivity_report, surrogate_report, front, history, reference, scalarised) =
            match r.mode {
                Mode::Surrogate => {
                    // 1. Optimal Latin hypercube on the true model. Designs whose formulas break
                    // (γ ≥ 1: grooves that overlap) cannot be evaluated; they are screened out by
                    // geometry alone (microseconds) and further, plain Latin hypercubes are drawn
                    // until `samples` valid designs are found (MODEL.md's ±45° offsets make most
                    // random profiles of many wide grooves overlap: for 36 × 4 mm grooves only
                    // about one profile in a hundred is valid).
                    self.observer.progress(
                        at(0.0),
                        &format!("{name}: Latin hypercube of {} samples", r.samples),
                    );
                    let mut xs: Vec<Vec<f64>> = Vec::with_capacity(r.samples);
                    let mut drawn = 0;
                    for batch in 0..MAX_SAMPLE_BATCHES as u64 {
                        if xs.len() >= r.samples {
                            break;
                        }
                        self.check_cancel()?;
                        let unit = if batch == 0 {
                            optimal_latin_hypercube(&LhsConfig::new(r.samples, names.len(), seed))?
                                .points
                        } else {
                            random_latin_hypercube(
                                r.samples,
                                names.len(),
                                seed.wrapping_add(batch),
                            )?
                        };
                        let vars = problem.variables();
                        for u in unit {
                            let x: Vec<f64> =
                                u.iter().zip(vars).map(|(&u, v)| v.from_unit(u)).collect();
                            drawn += 1;
                            if xs.len() < r.samples && Pack::new(&problem.design(&x)).is_ok() {
                                xs.push(x);
                            }
                        }
                    }
                    screened_out = drawn - xs.len();
                    let samples = self.evaluate_all(
                        &problem,
                        &xs,
                        (at(0.0), at(0.45)),
                        &format!("{name} samples"),
                    )?;
                    let (train_x, train_y): (Vec<Vec<f64>>, Vec<Vec<f64>>) = xs
                        .iter()
                        .zip(&samples)
                        .filter_map(|(x, s)| s.objectives().map(|o| (x.clone(), o.to_vec())))
                        .unzip();
                    if train_x.len() < 10 {
                        return Err(PipelineError::Invalid {
                        field: "bounds".into(),
                        reason: format!(
                            "{name}: only {} of {drawn} sampled designs can be evaluated ({}); narrow the offset bounds or use fewer or narrower grooves",
                            train_x.len(),
                            samples.iter().find_map(|s| s.error.clone()).unwrap_or_else(|| "grooves overlap".into())
                        ),
                    });
                    }
                    // 2. Sensitivity.
                    let sens = sensitivity(&train_x, &train_y)?;
                    let sensitivity_report = SensitivityReport {
                        variables: names.clone(),
                        objectives: OBJECTIVE_NAMES.map(String::from).to_vec(),
                        values: sens,
                    };
                    // 3. Surrogate.
                    self.check_cancel()?;
                    self.observer
                        .progress(at(0.45), &format!("{name}: fitting the surrogate"));
                    let config = SurrogateConfig {
                        seed,
                        ..SurrogateConfig::default()
                    };
                    let surrogate =
                        Surrogate::fit(problem.variables(), &train_x, &train_y, &config)?;
                    let surrogate_report = SurrogateReport {
                        objectives: OBJECTIVE_NAMES.map(String::from).to_vec(),
                        quality: surrogate.quality.clone(),
                        training_samples: train_x.len(),
                    };
                    // 4. NSGA-II on the surrogate with the exact geometry constraints.
                    let reference = hypervolume_reference(&train_y);
                    let constrained = surrogate
                        .problem()
                        .with_constraints(CONSTRAINT_NAMES.len(), |x| {
                            problem.violations(&problem.design(x), true)
                        });
                    let nsga =
                        self.nsga(&constrained, seed, reference, (at(0.5), at(0.65)), name)?;
                    // Scalarisations by the island GA.
                    let mut scalar_runs = Vec::new();
                    for (k, w) in SCALARISATION_WEIGHTS.iter().enumerate() {
                        self.check_cancel()?;
                        let s = Scalarisation::from_samples(w.to_vec(), &train_y)?;
                        let config = IslandConfig {
                            islands: r.islands.islands,
                            island_population: (r.population / r.islands.islands.max(1)).max(4),
                            generations: r.generations,
                            migration_interval: r.islands.migration_interval,
                            migration_rate: r.islands.migration_rate,
                            seed: seed.wrapping_add(101 + k as u64),
                            ..IslandConfig::default()
                        };
                        let cancelled = || self.observer.cancelled();
                        let best = island_ga(&constrained, &s, &config, &mut |_| {
                            if cancelled() {
                                Control::Cancel
                            } else {
                                Control::Continue
                            }
                        })?
                        .best;
                        scalar_runs.push((*w, best.x, [best.objectives[0], best.objectives[1]]));
                    }
                    // 5. Verification on the true model.
                    let front_x: Vec<Vec<f64>> = nsga.0.iter().map(|i| i.x.clone()).collect();
                    let verified = self.evaluate_all(
                        &problem,
                        &front_x,
                        (at(0.65), at(0.95)),
                        &format!("{name} front verification"),
                    )?;
                    let front: Vec<ParetoDesign> = nsga
                        .0
                        .iter()
                        .zip(verified)
                        .map(|(ind, design)| {
                            let predicted = [ind.objectives[0], ind.objectives[1]];
                            let error = design.objectives().map(|t| {
                                [(predicted[0] - t[0]) / t[0], (predicted[1] - t[1]) / t[1]]
                            });
                            ParetoDesign {
                                design,
                                surrogate_objectives: Some(predicted),
                                relative_error: error,
                                rank: ind.rank,
                                crowding: ind.crowding,
                            }
                        })
                        .collect();
                    let scalar_x: Vec<Vec<f64>> = scalar_runs.iter().map(|s| s.1.clone()).collect();
                    let scalar_true = self.evaluate_all(
                        &problem,
                        &scalar_x,
                        (at(0.95), at(1.0)),
                        &format!("{name} scalarised optima"),
                    )?;
                    let scalarised = scalar_runs
                        .iter()
                        .zip(scalar_true)
                        .map(|(s, design)| ScalarisedOptimum {
                            weights: s.0,
                            surrogate_objectives: s.2,
                            design,
                        })
                        .collect();
                    (
                        samples,
                        Some(sensitivity_report),
                        Some(surrogate_report),
                        front,
                        nsga.1,
                        reference,
                        scalarised,
                    )
                }
                Mode::Direct => {
                    // A rough reference from the radial preset keeps the hypervolume history
                    // meaningful without samples: twice its objectives.
                    let radial = self.baseline(Grooves::radial())?;
                    let reference = [
                        2.0 * radial.peak_low_speed_torque_nm,
                        2.0 * radial.torque_high_nm,
                    ];
                    let nsga = self.nsga(&problem, seed, reference, (at(0.0), at(0.7)), name)?;
                    self.evaluations.fetch_add(nsga.2, Ordering::Relaxed);
                    let front_x: Vec<Vec<f64>> = nsga.0.iter().map(|i| i.x.clone()).collect();
                    let verified = self.evaluate_all(
                        &problem,
                        &front_x,
                        (at(0.7), at(1.0)),
                        &format!("{name} front metrics"),
                    )?;
                    let front = nsga
                        .0
                        .iter()
                        .zip(verified)
                        .map(|(ind, design)| ParetoDesign {
                            design,
                            surrogate_objectives: None,
                            relative_error: None,
                            rank: ind.rank,
                            crowding: ind.crowding,
                        })
                        .collect();
                    (Vec::new(), None, None, front, nsga.1, reference, Vec::new())
                }
            };
        let front: Vec<ParetoDesign> = front.into_iter().filter(|p| p.design.feasible()).collect();
        if front.is_empty() {
            return Err(PipelineError::Invalid {
                field: "constraints".into(),
                reason: format!(
                    "{name}: no feasible design was found; relax the constraints or the bounds"
                ),
            });
        }
        let knee = knee_index(&front);
        Ok(StageResult {
            name: name.into(),
            variables: names,
            samples,
            sensitivity: sensitivity_report,
            surrogate: surrogate_report,
            pareto: front,
            history,
            hypervolume_reference: reference,
            scalarised,
            knee,
            screened_out,
        })
    }

    /// NSGA-II with progress per generation and cancellation between generations. Returns
    /// the unique feasible first front (sorted by T_s), the history and the evaluations spent.
    fn nsga(
        &self,
        problem: &dyn Problem,
        seed: u64,
        reference: [f64; 2],
        span: (f64, f64),
        name: &str,
    ) -> Result<
        (
            Vec<wetclutch_optim::Individual>,
            Vec<GenerationRecord>,
            usize,
        ),
        PipelineError,
    > {
        let r = self.request;
        let config = Nsga2Config {
            population: r.population,
            generations: r.generations,
            seed,
            hypervolume_reference: Some(reference.to_vec()),
            ..Nsga2Config::default()
        };
        let generations = r.generations as f64;
        let result = nsga2(problem, &config, &mut |g| {
            let f = span.0 + (span.1 - span.0) * g.generation as f64 / generations;
            self.observer.progress(
                f,
                &format!(
                    "{name}: NSGA-II generation {} of {}",
                    g.generation, r.generations
                ),
            );
            if self.observer.cancelled() {
                Control::Cancel
            } else {
                Control::Continue
            }
        })?;
        let mut front: Vec<wetclutch_optim::Individual> = Vec::new();
        for ind in result.pareto_front() {
            if !front.iter().any(|f| f.x == ind.x) {
                front.push(ind.clone());
            }
        }
        front.sort_by(|a, b| a.objectives[0].total_cmp(&b.objectives[0]));
        Ok((front, result.history, result.evaluations))
    }

    fn baseline(&self, grooves: Grooves) -> Result<DesignMetrics, PipelineError> {
        let mut d = self.request.base.clone();
        d.model.low_speed_max_rpm = self.request.settings.low_speed_max_rpm;
        d.grooves = Some(grooves);
        Ok(metrics::evaluate_metrics(
            &d,
            &self.request.settings,
            &self.request.limits,
        )?)
    }

    /// The knee's sweep against radial, spiral70 and random feasible samples.
    fn comparison(
        &self,
        knee: &ParetoDesign,
        stages: &[StageResult],
    ) -> Result<Vec<ComparisonEntry>, PipelineError> {
        let r = self.request;
        let mut rng = Rng::new(r.seed ^ stage_salt("comparison"));
        let pool: Vec<&EvaluatedGroove> = stages
            .iter()
            .flat_map(|s| s.samples.iter())
            .filter(|s| s.feasible())
            .collect();
        let mut picks: Vec<usize> = (0..pool.len()).collect();
        rng.shuffle(&mut picks);
        let mut entries: Vec<(String, Option<GrooveVector>, Grooves)> = vec![
            (
                "optimum".into(),
                Some(knee.design.variables),
                knee.design.variables.grooves(&r.initial),
            ),
            ("radial".into(), None, Grooves::radial()),
            ("spiral70".into(), None, Grooves::spiral70()),
        ];
        for (k, &i) in picks.iter().take(RANDOM_BASELINES).enumerate() {
            let v = pool[i].variables;
            entries.push((format!("random-{}", k + 1), Some(v), v.grooves(&r.initial)));
        }
        let grid = speed_grid(
            REPORT_GRID_STEP_RPM,
            r.settings.max_rpm,
            REPORT_GRID_STEP_RPM,
        );
        let evaluated: Vec<(DesignMetrics, Vec<CurvePoint>)> = entries
            .par_iter()
            .map(|(_, _, grooves)| {
                self.check_cancel()?;
                self.evaluations.fetch_add(1, Ordering::Relaxed);
                let mut d = r.base.clone();
                d.model.low_speed_max_rpm = r.settings.low_speed_max_rpm;
                d.grooves = Some(grooves.clone());
                let m = metrics::evaluate_metrics(&d, &r.settings, &r.limits)?;
                let sweep = Pack::new(&d).map_err(SweepError::from)?.sweep(&grid, &())?;
                let curve = sweep
                    .points
                    .iter()
                    .map(|p| CurvePoint {
                        speed_rpm: p.speed_rpm,
                        torque_total_nm: p.torque_total_nm,
                        torque_viscous_nm: p.torque_viscous_nm,
                        torque_collision_nm: p.torque_collision_nm,
                    })
                    .collect();
                Ok((m, curve))
            })
            .collect::<Result<_, PipelineError>>()?;
        let optimum = evaluated[0].0.clone();
        let pct = |opt: f64, other: f64| 100.0 * (opt - other) / other;
        Ok(entries
            .into_iter()
            .zip(evaluated)
            .map(|((label, variables, _), (metrics, curve))| {
                let optimum_change_pct = ChangePct {
                    peak_low_speed_torque: pct(
                        optimum.peak_low_speed_torque_nm,
                        metrics.peak_low_speed_torque_nm,
                    ),
                    torque_high: pct(optimum.torque_high_nm, metrics.torque_high_nm),
                    critical_rubbing_speed: match (
                        optimum.critical_rubbing_rpm,
                        metrics.critical_rubbing_rpm,
                    ) {
                        (Some(a), Some(b)) => Some(pct(a, b)),
                        _ => None,
                    },
                };
                ComparisonEntry {
                    label,
                    variables,
                    metrics,
                    curve,
                    optimum_change_pct,
                }
            })
            .collect())
    }
}

/// A salt per stage so that stages draw independent random streams from one seed.
fn stage_salt(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Hypervolume reference point: 10 % beyond the worst sampled value of each objective.
fn hypervolume_reference(objectives: &[Vec<f64>]) -> [f64; 2] {
    let worst = |k: usize| {
        objectives
            .iter()
            .map(|o| o[k])
            .fold(f64::NEG_INFINITY, f64::max)
    };
    [1.1 * worst(0), 1.1 * worst(1)]
}

/// The knee of a front: the design closest to the ideal point after normalising each true
/// objective to [0, 1] over the front (a single design is its own knee).
pub fn knee_index(front: &[ParetoDesign]) -> usize {
    let objectives: Vec<[f64; 2]> = front
        .iter()
        .map(|p| p.design.objectives().unwrap_or([f64::INFINITY; 2]))
        .collect();
    let range = |k: usize| {
        let lo = objectives
            .iter()
            .map(|o| o[k])
            .fold(f64::INFINITY, f64::min);
        let hi = objectives
            .iter()
            .map(|o| o[k])
            .fold(f64::NEG_INFINITY, f64::max);
        (lo, if hi > lo { hi - lo } else { 1.0 })
    };
    let (r0, r1) = (range(0), range(1));
    let distance = |o: &[f64; 2]| {
        let a = (o[0] - r0.0) / r0.1;
        let b = (o[1] - r1.0) / r1.1;
        a * a + b * b
    };
    (0..front.len())
        .min_by(|&i, &j| distance(&objectives[i]).total_cmp(&distance(&objectives[j])))
        .unwrap_or(0)
}
