//! Why a run stopped without a result: the one error type of the pipeline, which the service
//! maps to its answers.

use wetclutch_engine::SweepError;
use wetclutch_optim::OptimError;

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
    /// A design the run cannot do without failed on the model for a reason other than an
    /// invalid design (the engine's message, as a batch result keeps it).
    #[error("model: {0}")]
    ModelFailed(String),
    /// A batch or a batch result that does not belong where it was found: a stored result of
    /// another run or of another version of the pipeline, a tampered batch, parts that do not
    /// cover their batch.
    #[error("{batch}: {reason}")]
    BatchMismatch { batch: String, reason: String },
    /// The model rejected every design a stage verified, so the stage has no answer to go on
    /// with (a budget too small to find a design whose grooves fit, most often).
    #[error(
        "the model rejects every design the {stage} stage verified ({candidates} of them: their \
         grooves do not fit or their formulas break), so it has no answer; give it more samples, \
         a larger population or more generations, or narrower bounds"
    )]
    NoValidDesign { stage: String, candidates: usize },
}

impl From<OptimError> for PipelineError {
    fn from(e: OptimError) -> Self {
        match e {
            OptimError::Cancelled { .. } => PipelineError::Cancelled,
            other => PipelineError::Optimiser(other),
        }
    }
}
