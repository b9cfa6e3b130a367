//! Errors of a training run.

use hclbf::policy::ActorError;

/// Why a training run could not be done or its actor not be written.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// A training parameter is outside its range.
    #[error("training parameter `{name}` = {value} is invalid: it must be {requirement}")]
    InvalidConfig {
        /// The parameter.
        name: &'static str,
        /// The value.
        value: f64,
        /// The valid range.
        requirement: &'static str,
    },
    /// The tensor library failed (shapes are fixed by the code, so this is a bug or an
    /// out-of-memory condition).
    #[error("tensor library: {0}")]
    Tensor(String),
    /// Training produced NaN or infinite losses or weights.
    #[error(
        "training diverged at step {step}: {what} is not finite; try a smaller learning rate or another seed"
    )]
    Diverged {
        /// The environment step.
        step: usize,
        /// What went non-finite.
        what: &'static str,
    },
    /// A learning-curve CSV (as [`crate::curve::curve_csv`] writes it) could not be read.
    #[error("learning curve, line {line}: {reason}")]
    CurveCsv {
        /// 1-based line of the CSV text.
        line: usize,
        /// What is wrong there.
        reason: String,
    },
    /// The trained network could not be turned into an actor.
    #[error(transparent)]
    Actor(#[from] ActorError),
}

impl From<candle_core::Error> for TrainError {
    fn from(e: candle_core::Error) -> Self {
        TrainError::Tensor(e.to_string())
    }
}
