//! How a run reports its progress and learns of its cancellation: the observer a caller
//! gives, and the same observer as one batch sees it, scaled onto the batch's span of the run.

/// Progress and cooperative cancellation of a run (called from worker threads).
pub trait PipelineObserver: Sync {
    /// `fraction` of the whole run is done; `message` says what is running.
    fn progress(&self, _fraction: f64, _message: &str) {}
    fn cancelled(&self) -> bool {
        false
    }
}

impl PipelineObserver for () {}

/// The run's observer as a batch sees it: the batch's fractions mapped onto its span of the
/// run, its messages prefixed with what the batch is.
pub(super) struct SpanObserver<'a> {
    pub(super) run: &'a dyn PipelineObserver,
    pub(super) span: (f64, f64),
    pub(super) what: &'a str,
}

impl PipelineObserver for SpanObserver<'_> {
    fn progress(&self, fraction: f64, message: &str) {
        let (from, to) = self.span;
        self.run.progress(
            from + (to - from) * fraction,
            &format!("{}: {message}", self.what),
        );
    }

    fn cancelled(&self) -> bool {
        self.run.cancelled()
    }
}
