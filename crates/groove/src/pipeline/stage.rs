//! One stage of a run (docs/model.md §7 stages 1–5 for one group of variables): its search
//! (`surrogate` or `direct`), the verification and classification of the candidates, the
//! reporting sweeps of the designs it answers with, and their dominance over the base design;
//! with the state the stages of one run share and the true-model evaluations they ask for.

use super::base;
use super::batches::Batches;
use super::front;
use super::progress::Report;
use super::run::Halt;
use super::{
    direct, surrogate, BatchStep, Evaluated, EvaluatedGroove, GrooveSource, Mode,
    OptimizationRequest, ParetoDesign, PipelineError, PipelineObserver, ScalarisedOptimum,
    SensitivityReport, StageResult, SurrogateReport,
};
use crate::metrics::Detail;
use crate::problem::{Formulation, GrooveProblem, Stage};
use crate::variables::GrooveVector;
use wetclutch_optim::GenerationRecord;

/// What one stage's search leaves behind, before verification (`surrogate` or `direct`).
pub(super) struct StageSearch {
    pub(super) samples: Vec<EvaluatedGroove>,
    pub(super) screened_out: usize,
    pub(super) sensitivity: Option<SensitivityReport>,
    pub(super) surrogate: Option<SurrogateReport>,
    /// The search's first front, verified on the true model (not yet classified).
    pub(super) candidates: Vec<ParetoDesign>,
    pub(super) history: Vec<GenerationRecord>,
    pub(super) hypervolume_reference: Vec<f64>,
    pub(super) scalarised: Vec<ScalarisedOptimum>,
}

/// State shared by the stages of one run.
pub(super) struct Run<'a> {
    pub(super) request: &'a OptimizationRequest,
    pub(super) formulation: &'a Formulation,
    pub(super) observer: &'a dyn PipelineObserver,
    pub(super) batches: Batches<'a>,
    /// The base design's variables, when they are a point of the search space.
    pub(super) base_point: Option<GrooveVector>,
    /// The base design's objectives as the optimisers minimise them.
    pub(super) base_minimised: Vec<f64>,
}

impl Run<'_> {
    /// The base design's variables of `stage`, when it is a point of that stage's space: every
    /// variable of a joint stage; the structure when its offsets are zero (the structure stage
    /// has none); its offsets on the profile stage's fixed structure.
    pub(super) fn stage_seed(&self, stage: &Stage) -> Option<Vec<f64>> {
        base::stage_seed(&self.base_point?, stage)
    }

    /// Marks the verified designs that dominate the base design on the true model.
    fn mark_dominance(&self, designs: &mut [ParetoDesign]) {
        for p in designs {
            p.dominates_base = p.design.feasible()
                && p.design.objectives.as_ref().is_some_and(|o| {
                    base::dominates_beyond_rounding(
                        &self.formulation.minimised(o),
                        &self.base_minimised,
                    )
                });
        }
    }

    pub(super) fn check_cancel(&self) -> Result<(), PipelineError> {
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
            self.formulation.clone(),
            stage,
        )
    }

    /// The detail an evaluation at `at_least` gets in this run: the formulation's, or the
    /// reporting sweep when asked for.
    fn detail(&self, at_least: Detail) -> Detail {
        match at_least {
            Detail::Report => Detail::Report,
            Detail::Search => self.formulation.detail(),
        }
    }

    /// The figures of the groove designs `sources` on the run's formulation at `at_least`,
    /// asked as one batch, over `span` of the run's progress.
    pub(super) fn evaluate(
        &self,
        stage: &str,
        step: BatchStep,
        sources: Vec<GrooveSource>,
        at_least: Detail,
        span: (f64, f64),
        what: &str,
    ) -> Result<Vec<Evaluated>, Halt> {
        self.batches.ask(
            stage,
            step,
            self.detail(at_least),
            self.formulation.rubbing,
            false,
            sources,
            span,
            what,
        )
    }

    /// True-model figures of the designs with the full groove vectors `variables`, as
    /// artefacts (objectives in their units, or the model's refusal).
    pub(super) fn evaluate_all(
        &self,
        stage: &str,
        step: BatchStep,
        variables: Vec<GrooveVector>,
        at_least: Detail,
        span: (f64, f64),
        what: &str,
    ) -> Result<Vec<EvaluatedGroove>, Halt> {
        let sources = variables
            .iter()
            .copied()
            .map(GrooveSource::Variables)
            .collect();
        let items = self.evaluate(stage, step, sources, at_least, span, what)?;
        let f = self.formulation;
        Ok(variables
            .into_iter()
            .zip(items)
            .map(|(variables, item)| match item.metrics {
                Ok(m) => EvaluatedGroove {
                    variables,
                    objectives: Some(f.values(&m)),
                    metrics: Some(m),
                    error: None,
                },
                Err(e) => EvaluatedGroove {
                    variables,
                    metrics: None,
                    objectives: None,
                    error: Some(e.message),
                },
            })
            .collect())
    }

    /// Stages 1–5 for one group of variables, over `span` of the run's progress.
    pub(super) fn stage(
        &self,
        name: &str,
        stage: Stage,
        span: (f64, f64),
    ) -> Result<StageResult, Halt> {
        self.check_cancel()?;
        let problem = self.problem(stage);
        let names: Vec<String> = crate::variables::VARIABLE_NAMES[stage.indices()]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let seed = self.request.seed ^ stage_salt(name);
        let search = match self.request.mode {
            Mode::Surrogate => surrogate::search(self, &problem, name, &names, seed, span)?,
            Mode::Direct => direct::search(self, &problem, name, seed, span)?,
        };
        let mut verified = front::classify(search.candidates, self.formulation);
        // The designs the stage reports as its answer get the reporting sweep.
        self.observer.progress(
            span.1,
            &Report::says(&format!("{name}: contact bands of the front designs")).in_stage(name),
        );
        let with_sweep = |designs: &mut Vec<ParetoDesign>, step: BatchStep| -> Result<(), Halt> {
            let variables = designs.iter().map(|p| p.design.variables).collect();
            let reported = self.evaluate_all(
                name,
                step,
                variables,
                Detail::Report,
                (span.1, span.1),
                &format!("{name} front"),
            )?;
            for (p, r) in designs.iter_mut().zip(reported) {
                p.design = r;
            }
            Ok(())
        };
        with_sweep(&mut verified.front, BatchStep::FrontReport)?;
        front::recheck_on_report(&mut verified, self.formulation);
        self.mark_dominance(&mut verified.front);
        self.mark_dominance(&mut verified.rejected);
        if let Some(fallback) = verified.fallback.take() {
            let mut one = vec![fallback];
            with_sweep(&mut one, BatchStep::FallbackReport)?;
            verified.fallback = one.pop();
        }
        Ok(StageResult {
            name: name.into(),
            variables: names,
            samples: search.samples,
            screened_out: search.screened_out,
            sensitivity: search.sensitivity,
            surrogate: search.surrogate,
            pareto: verified.front,
            rejected: verified.rejected,
            verification: verified.summary,
            history: search.history,
            hypervolume_reference: search.hypervolume_reference,
            scalarised: search.scalarised,
            knee: verified.knee,
            fallback: verified.fallback,
        })
    }
}

/// A salt per stage so that stages draw independent random streams from one seed.
pub(super) fn stage_salt(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}
