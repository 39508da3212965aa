//! A stage in surrogate mode (docs/model.md §7 stages 1–5): samples on the true model, sensitivity,
//! surrogates for the objectives and the constrained rubbing speeds, NSGA-II and the island GA
//! on the surrogates, and verification of the candidates on the true model.

use wetclutch_engine::Pack;
use wetclutch_optim::{
    dominates, evaluate_each, island_ga, optimal_latin_hypercube, random_latin_hypercube,
    sensitivity, Control, Evaluation, EvaluationError, IslandConfig, LhsConfig, OptimError,
    Problem, Scalarisation, Surrogate, SurrogateConfig, Variable,
};

use super::progress::Report;
use super::{
    hypervolume_reference, BatchStep, CandidateOrigin, EvaluatedGroove, Halt, ParetoDesign,
    PipelineError, Run, ScalarisedOptimum, SensitivityReport, StageSearch, SurrogateOutput,
    SurrogateReport,
};
use crate::metrics::{
    DesignMetrics, Detail, RubbingSpeeds, CRITICAL_RUBBING_CONSTRAINT,
    RUBBING_PROBABILITY_CONSTRAINT, TRANSIENT_CONTACT_CONSTRAINT,
};
use crate::objectives::no_contact_score;
use crate::problem::{Formulation, GrooveProblem};

/// Latin hypercubes drawn at most to find `samples` designs the model can evaluate.
const MAX_SAMPLE_BATCHES: usize = 200;

/// The figure a rubbing constraint limits, as a surrogate output: a rubbing speed (no contact
/// up to max_rpm scored as [`no_contact_score`]) or the transient width as ln(1 + W_t/rpm).
///
/// W_t is 0 to a few tens of rpm for a design with narrow fold bands and hundreds for one with
/// wide bands, so a surrogate of W_t itself has an RMSE of the order of the guard's limit, and
/// the margin of one RMSE then rejects nearly every design (seen: the default run's guarded
/// structure stage found nothing but the base). On the logarithm the error, and the margin,
/// are relative.
fn rubbing_output(name: &str, m: &DesignMetrics, max_rpm: f64) -> f64 {
    let speed = match name {
        CRITICAL_RUBBING_CONSTRAINT => m.critical_rubbing_rpm(),
        TRANSIENT_CONTACT_CONSTRAINT => {
            return m
                .transient_contact_width_rpm
                .expect("a guarded run's samples have their transient width searched")
                .ln_1p()
        }
        RUBBING_PROBABILITY_CONSTRAINT => {
            return m
                .robust
                .as_ref()
                .and_then(|r| r.sustained_rubbing_probability)
                .expect("a robust run's samples carry their sustained-rubbing probability")
        }
        _ => m.sustained_rubbing_rpm,
    };
    speed.unwrap_or_else(|| no_contact_score(max_rpm))
}

/// The name of the surrogate output behind a rubbing constraint.
fn rubbing_output_name(constraint: &str) -> &'static str {
    match constraint {
        CRITICAL_RUBBING_CONSTRAINT => "critical_rubbing_rpm",
        TRANSIENT_CONTACT_CONSTRAINT => "transient_contact_width_log1p",
        RUBBING_PROBABILITY_CONSTRAINT => "sustained_rubbing_probability",
        _ => "sustained_rubbing_rpm",
    }
}

/// The groove problem on the surrogates: objectives predicted (first outputs), geometric
/// constraints exact, rubbing constraints on the predicted speeds (last outputs), where a
/// prediction at or above the no-contact score counts as no contact.
///
/// A rubbing speed enters the constraint less its surrogate's cross-validated RMSE: NSGA-II
/// drives designs onto the predicted boundary of a constraint, where an unbiased surrogate is
/// wrong half of the time, so without a margin about half of the verified front fails the limit
/// on the true model (in the default run without it, every one of the 116 verified candidates
/// did). One RMSE makes a predicted boundary design a likely feasible one.
struct SurrogateGrooveProblem<'a> {
    surrogate: &'a Surrogate,
    problem: &'a GrooveProblem,
    /// The margin of each rubbing output [rpm], in the order of the rubbing constraints.
    margins: Vec<f64>,
}

impl SurrogateGrooveProblem<'_> {
    fn formulation(&self) -> &Formulation {
        &self.problem.formulation
    }

    /// Predicted rubbing figures in the order of the rubbing constraints [rpm], and, each
    /// moved by its margin towards violation (a speed less it, the transient width's logarithm
    /// plus it), as [`RubbingSpeeds`] for the constraint check.
    fn rubbing(&self, outputs: &[f64]) -> (Vec<f64>, RubbingSpeeds) {
        let f = self.formulation();
        let k = f.objectives.len();
        let none = no_contact_score(f.settings.max_rpm);
        let mut figures = Vec::with_capacity(outputs.len() - k);
        let mut cautious = RubbingSpeeds::default();
        for ((name, &v), margin) in f
            .rubbing
            .names()
            .iter()
            .zip(&outputs[k..])
            .zip(&self.margins)
        {
            let speed = (v < none).then_some(v - margin);
            match *name {
                CRITICAL_RUBBING_CONSTRAINT => cautious.critical_rpm = speed,
                TRANSIENT_CONTACT_CONSTRAINT => {
                    cautious.transient_width_rpm = Some((v + margin).exp_m1().max(0.0));
                    figures.push(v.exp_m1().max(0.0));
                    continue;
                }
                // The chance constraint's probability, moved up by its margin (docs/model.md §10).
                RUBBING_PROBABILITY_CONSTRAINT => {
                    cautious.sustained_probability = Some((v + margin).clamp(0.0, 1.0));
                    figures.push(v.clamp(0.0, 1.0));
                    continue;
                }
                _ => cautious.sustained_rpm = speed,
            }
            figures.push(v);
        }
        (figures, cautious)
    }

    /// A candidate of the stage: `design` as the true model gave it, beside what the
    /// surrogates predict for its stage vector `x` (objectives, their relative error, the
    /// rubbing figures).
    fn candidate(
        &self,
        design: EvaluatedGroove,
        x: &[f64],
        rank: usize,
        crowding: f64,
        origin: CandidateOrigin,
    ) -> Result<ParetoDesign, PipelineError> {
        let outputs = self.surrogate.predict(x)?;
        let k = self.formulation().objectives.len();
        let predicted = outputs[..k].to_vec();
        let (rubbing, _) = self.rubbing(&outputs);
        let relative_error = design
            .objectives
            .as_ref()
            .map(|t| predicted.iter().zip(t).map(|(p, t)| (p - t) / t).collect());
        Ok(ParetoDesign {
            design,
            surrogate_objectives: Some(predicted),
            relative_error,
            surrogate_rubbing_rpm: Some(rubbing),
            rank,
            crowding,
            rejected: None,
            dominates_base: false,
            origin,
            study: None,
        })
    }
}

impl Problem for SurrogateGrooveProblem<'_> {
    fn variables(&self) -> &[Variable] {
        self.problem.variables()
    }

    fn n_objectives(&self) -> usize {
        self.formulation().objectives.len()
    }

    fn n_constraints(&self) -> usize {
        self.problem.n_constraints()
    }

    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvaluationError> {
        let outputs = self
            .surrogate
            .predict(x)
            .map_err(|e| EvaluationError(e.to_string()))?;
        let f = self.formulation();
        let k = f.objectives.len();
        let (_, rubbing) = self.rubbing(&outputs);
        Ok(Evaluation::new(
            f.minimised(&outputs[..k]),
            f.violations(&self.problem.design(x), true, rubbing),
        ))
    }
}

/// Stages 1–5 of one stage in surrogate mode.
pub(super) fn search(
    run: &Run,
    problem: &GrooveProblem,
    name: &str,
    names: &[String],
    seed: u64,
    span: (f64, f64),
) -> Result<StageSearch, Halt> {
    let r = run.request;
    let f = run.formulation;
    let at = |fraction: f64| span.0 + (span.1 - span.0) * fraction;
    // 1. Optimal Latin hypercube on the true model.
    run.observer.progress(
        at(0.0),
        &Report::says(&format!("{name}: Latin hypercube of {} samples", r.samples)).in_stage(name),
    );
    let (xs, drawn) = draw_samples(run, problem, names.len(), seed)?;
    let samples = run.evaluate_all(
        name,
        BatchStep::Samples,
        xs.iter().map(|x| problem.stage.full(x)).collect(),
        Detail::Search,
        (at(0.0), at(0.45)),
        &format!("{name} samples"),
    )?;
    let (train_x, train_y) = training_data(f, &xs, &samples);
    if train_x.len() < 10 {
        return Err(Halt::Failed(too_few_valid(
            name,
            train_x.len(),
            drawn,
            &samples,
        )));
    }
    let output_names = output_names(f);
    // 2. Sensitivity of every output.
    let sensitivity_report = SensitivityReport {
        variables: names.to_vec(),
        objectives: output_names.clone(),
        values: sensitivity(&train_x, &train_y)?,
    };
    // 3. Surrogates.
    run.check_cancel()?;
    run.observer.progress(
        at(0.45),
        &Report::says(&format!("{name}: fitting the surrogates")).in_stage(name),
    );
    let (surrogate, surrogate_report) =
        fit_surrogates(problem, &train_x, &train_y, &output_names, f, seed)?;
    // 4. NSGA-II on the surrogates with the exact geometry constraints, and the island GA.
    let k = f.objectives.len();
    let train_min: Vec<Vec<f64>> = train_y.iter().map(|y| f.minimised(&y[..k])).collect();
    let reference = hypervolume_reference(&train_min);
    let on_surrogate = SurrogateGrooveProblem {
        surrogate: &surrogate,
        problem,
        margins: surrogate.quality[k..].iter().map(|q| q.cv_rmse).collect(),
    };
    let (front, history) = run.nsga(
        &on_surrogate,
        problem.stage,
        &mut |designs| Ok(evaluate_each(&on_surrogate, designs)),
        seed,
        &reference,
        (at(0.5), at(0.65)),
        name,
    )?;
    let scalar_runs = scalarise(run, &on_surrogate, &train_min, seed)?;
    // 5. Verification on the true model.
    let verified = run.evaluate_all(
        name,
        BatchStep::Verification,
        front.iter().map(|i| problem.stage.full(&i.x)).collect(),
        Detail::Search,
        (at(0.65), at(0.95)),
        &format!("{name} front verification"),
    )?;
    let mut candidates = front
        .iter()
        .zip(verified)
        .map(|(ind, design)| {
            on_surrogate.candidate(
                design,
                &ind.x,
                ind.rank,
                ind.crowding,
                CandidateOrigin::Search,
            )
        })
        .collect::<Result<Vec<_>, PipelineError>>()?;
    add_best_samples(&mut candidates, &on_surrogate, f, &xs, &samples)?;
    let scalarised = scalarised_optima(run, &on_surrogate, name, scalar_runs, (at(0.95), at(1.0)))?;
    Ok(StageSearch {
        samples,
        screened_out: drawn - xs.len(),
        sensitivity: Some(sensitivity_report),
        surrogate: Some(surrogate_report),
        candidates,
        history,
        hypervolume_reference: reference,
        scalarised,
    })
}

/// The stage vectors of stage 1's samples, and how many points were drawn for them. Designs
/// whose formulas break (γ ≥ 1: grooves that overlap) cannot be evaluated; they are screened
/// out by geometry alone (microseconds) and further, plain Latin hypercubes are drawn until
/// `samples` valid designs are found (docs/model.md's ±45° offsets make most random profiles of
/// many wide grooves overlap: for 36 × 4 mm grooves only about one profile in a hundred is
/// valid).
fn draw_samples(
    run: &Run,
    problem: &GrooveProblem,
    dimensions: usize,
    seed: u64,
) -> Result<(Vec<Vec<f64>>, usize), Halt> {
    let r = run.request;
    let mut xs: Vec<Vec<f64>> = Vec::with_capacity(r.samples);
    let mut drawn = 0;
    // The base design is the first sample where it is a point of the stage (docs/model.md §7).
    if let Some(x) = run.stage_seed(&problem.stage) {
        if Pack::new(&problem.design(&x)).is_ok() {
            drawn += 1;
            xs.push(x);
        }
    }
    for batch in 0..MAX_SAMPLE_BATCHES as u64 {
        if xs.len() >= r.samples {
            break;
        }
        run.check_cancel()?;
        let unit = if batch == 0 {
            optimal_latin_hypercube(&LhsConfig::new(r.samples, dimensions, seed))?.points
        } else {
            random_latin_hypercube(r.samples, dimensions, seed.wrapping_add(batch))?
        };
        let vars = problem.variables();
        for u in unit {
            let x: Vec<f64> = u.iter().zip(vars).map(|(&u, v)| v.from_unit(u)).collect();
            drawn += 1;
            if xs.len() < r.samples && Pack::new(&problem.design(&x)).is_ok() {
                xs.push(x);
            }
        }
    }
    Ok((xs, drawn))
}

/// The surrogates' training data: the stage vectors of the samples the model evaluated, and
/// their outputs (the objectives, then the figures the rubbing constraints limit).
fn training_data(
    f: &Formulation,
    xs: &[Vec<f64>],
    samples: &[EvaluatedGroove],
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let rubbing_names = f.rubbing.names();
    let max_rpm = f.settings.max_rpm;
    xs.iter()
        .zip(samples)
        .filter_map(|(x, s)| {
            let m = s.metrics.as_ref()?;
            let mut y = f.values(m);
            y.extend(rubbing_names.iter().map(|n| rubbing_output(n, m, max_rpm)));
            Some((x.clone(), y))
        })
        .unzip()
}

/// Why a stage cannot fit its surrogates: only `valid` of the `drawn` designs could be
/// evaluated, with the model's first refusal as the example.
fn too_few_valid(
    name: &str,
    valid: usize,
    drawn: usize,
    samples: &[EvaluatedGroove],
) -> PipelineError {
    PipelineError::Invalid {
        field: "bounds".into(),
        reason: format!(
            "{name}: only {valid} of {drawn} sampled designs can be evaluated ({}); narrow the offset bounds or use fewer or narrower grooves",
            samples
                .iter()
                .find_map(|s| s.error.clone())
                .unwrap_or_else(|| "grooves overlap".into())
        ),
    }
}

/// The names of the surrogate outputs: the objectives' columns, then the rubbing figures.
fn output_names(f: &Formulation) -> Vec<String> {
    f.objectives
        .iter()
        .map(|o| o.column().to_string())
        .chain(
            f.rubbing
                .names()
                .iter()
                .map(|n| rubbing_output_name(n).to_string()),
        )
        .collect()
}

/// Stage 3: the surrogates fitted on the training data, and their report (each output's
/// role and cross-validated quality).
fn fit_surrogates(
    problem: &GrooveProblem,
    train_x: &[Vec<f64>],
    train_y: &[Vec<f64>],
    output_names: &[String],
    f: &Formulation,
    seed: u64,
) -> Result<(Surrogate, SurrogateReport), OptimError> {
    let config = SurrogateConfig {
        seed,
        ..SurrogateConfig::default()
    };
    let surrogate = Surrogate::fit(problem.variables(), train_x, train_y, &config)?;
    let k = f.objectives.len();
    let report = SurrogateReport {
        outputs: output_names
            .iter()
            .zip(&surrogate.quality)
            .enumerate()
            .map(|(i, (name, quality))| SurrogateOutput {
                name: name.clone(),
                role: if i < k { "objective" } else { "constraint" }.into(),
                quality: quality.clone(),
            })
            .collect(),
        training_samples: train_x.len(),
    };
    Ok((surrogate, report))
}

/// A scalarisation's weights, and the best stage vector the island GA found for it.
type ScalarRun = (Vec<f64>, Vec<f64>);

/// Scalarisations by the island GA on the surrogates: each objective alone, and all with
/// equal weights. Returns each one's weights and best stage vector.
fn scalarise(
    run: &Run,
    on_surrogate: &SurrogateGrooveProblem,
    train_min: &[Vec<f64>],
    seed: u64,
) -> Result<Vec<ScalarRun>, Halt> {
    let r = run.request;
    let k = on_surrogate.formulation().objectives.len();
    let mut weights: Vec<Vec<f64>> = (0..k)
        .map(|i| (0..k).map(|j| f64::from(u8::from(i == j))).collect())
        .collect();
    weights.push(vec![1.0 / k as f64; k]);
    let mut scalar_runs = Vec::new();
    for (j, w) in weights.iter().enumerate() {
        run.check_cancel()?;
        let s = Scalarisation::from_samples(w.clone(), train_min)?;
        let islands = IslandConfig {
            islands: r.islands.islands,
            island_population: (r.population / r.islands.islands.max(1)).max(4),
            generations: r.generations,
            migration_interval: r.islands.migration_interval,
            migration_rate: r.islands.migration_rate,
            seed: seed.wrapping_add(101 + j as u64),
            ..IslandConfig::default()
        };
        let best = island_ga(on_surrogate, &s, &islands, &mut |_| {
            if run.observer.cancelled() {
                Control::Cancel
            } else {
                Control::Continue
            }
        })?
        .best;
        scalar_runs.push((w.clone(), best.x));
    }
    Ok(scalar_runs)
}

/// The samples are true-model evaluations already: the feasible ones that no other feasible
/// sample dominates are candidates too (the base design, the first sample, among them when
/// it is one), so that a surrogate's error at a constraint's boundary — the transient width
/// above all, which jumps from a few rpm to hundreds — cannot hide a feasible design the run
/// has already found (docs/model.md §7 stage 5).
fn add_best_samples(
    candidates: &mut Vec<ParetoDesign>,
    on_surrogate: &SurrogateGrooveProblem,
    f: &Formulation,
    xs: &[Vec<f64>],
    samples: &[EvaluatedGroove],
) -> Result<(), PipelineError> {
    for (x, sample) in best_samples(f, xs, samples) {
        if candidates
            .iter()
            .any(|c| c.design.variables == sample.variables)
        {
            continue;
        }
        candidates.push(on_surrogate.candidate(
            sample.clone(),
            x,
            0,
            0.0,
            CandidateOrigin::Sample,
        )?);
    }
    Ok(())
}

/// The scalarised optima verified on the true model, beside their predicted objectives.
fn scalarised_optima(
    run: &Run,
    on_surrogate: &SurrogateGrooveProblem,
    name: &str,
    scalar_runs: Vec<ScalarRun>,
    span: (f64, f64),
) -> Result<Vec<ScalarisedOptimum>, Halt> {
    let stage = on_surrogate.problem.stage;
    let scalar_true: Vec<EvaluatedGroove> = run.evaluate_all(
        name,
        BatchStep::Scalarised,
        scalar_runs.iter().map(|s| stage.full(&s.1)).collect(),
        Detail::Search,
        span,
        &format!("{name} scalarised optima"),
    )?;
    let k = on_surrogate.formulation().objectives.len();
    let scalarised = scalar_runs
        .into_iter()
        .zip(scalar_true)
        .map(|((weights, x), design)| {
            Ok(ScalarisedOptimum {
                weights,
                surrogate_objectives: on_surrogate.surrogate.predict(&x)?[..k].to_vec(),
                design,
            })
        })
        .collect::<Result<Vec<_>, PipelineError>>()?;
    Ok(scalarised)
}

/// The feasible samples that no other feasible sample dominates on the true model, with their
/// stage vectors, in sample order.
fn best_samples<'a>(
    f: &Formulation,
    xs: &'a [Vec<f64>],
    samples: &'a [EvaluatedGroove],
) -> Vec<(&'a Vec<f64>, &'a EvaluatedGroove)> {
    let feasible: Vec<(&Vec<f64>, &EvaluatedGroove, Vec<f64>)> = xs
        .iter()
        .zip(samples)
        .filter(|(_, s)| s.feasible())
        .filter_map(|(x, s)| Some((x, s, f.minimised(s.objectives.as_ref()?))))
        .collect();
    feasible
        .iter()
        .filter(|(_, _, o)| !feasible.iter().any(|(_, _, q)| dominates(q, o)))
        .map(|(x, s, _)| (*x, *s))
        .collect()
}
