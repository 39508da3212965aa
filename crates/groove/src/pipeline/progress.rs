//! How a run reports its progress and learns of its cancellation: the observer a caller
//! gives, and the same observer as one batch sees it, scaled onto the batch's span of the run.

/// One progress report: the sentence for people, and its parts as data for programs (the
/// service stores them beside the sentence, so that no client parses it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report<'a> {
    /// What is running, for people ("structure: NSGA-II generation 3 of 20, …").
    pub message: &'a str,
    /// The optimisation stage the report is within (`structure`, `profile`, `joint`), if any.
    pub stage: Option<&'a str>,
    /// The count the current task has reached: a generation, a design on the true model.
    pub step: Option<u64>,
    /// … out of this many.
    pub of: Option<u64>,
    /// What `step` counts: `generation` or `design`.
    pub unit: Option<&'a str>,
    /// The hypervolume of the front after an NSGA-II generation.
    pub hypervolume: Option<f64>,
}

impl<'a> Report<'a> {
    /// A report that is only a sentence.
    pub fn says(message: &'a str) -> Self {
        Report {
            message,
            ..Report::default()
        }
    }

    /// The same report within `stage`.
    pub fn in_stage(self, stage: &'a str) -> Self {
        Report {
            stage: Some(stage),
            ..self
        }
    }

    /// The same report at `step` of `of` `unit`s.
    pub fn at(self, step: usize, of: usize, unit: &'a str) -> Self {
        Report {
            step: Some(step as u64),
            of: Some(of as u64),
            unit: Some(unit),
            ..self
        }
    }
}

/// Progress and cooperative cancellation of a run (called from worker threads).
pub trait PipelineObserver: Sync {
    /// `fraction` of the whole run is done; `report` says what is running.
    fn progress(&self, _fraction: f64, _report: &Report<'_>) {}
    fn cancelled(&self) -> bool {
        false
    }
}

impl PipelineObserver for () {}

/// The run's observer as a batch sees it: the batch's fractions mapped onto its span of the
/// run, its messages prefixed with what the batch is, its reports placed in the batch's stage
/// and, for a generation's batch (direct mode), counted in the run's generations, which is
/// where a client follows a direct run (the designs within it stay in the message).
pub(super) struct SpanObserver<'a> {
    pub(super) run: &'a dyn PipelineObserver,
    pub(super) span: (f64, f64),
    pub(super) stage: &'a str,
    /// `(generation, generations)` when the batch is an NSGA-II generation.
    pub(super) generation: Option<(usize, usize)>,
    pub(super) what: &'a str,
}

impl PipelineObserver for SpanObserver<'_> {
    fn progress(&self, fraction: f64, report: &Report<'_>) {
        let (from, to) = self.span;
        let message = format!("{}: {}", self.what, report.message);
        let scoped = Report {
            message: &message,
            stage: report.stage.or(Some(self.stage)),
            ..report.clone()
        };
        let scoped = match self.generation {
            Some((generation, generations)) => scoped.at(generation, generations, "generation"),
            None => scoped,
        };
        self.run.progress(from + (to - from) * fraction, &scoped);
    }

    fn cancelled(&self) -> bool {
        self.run.cancelled()
    }
}
