//! Errors of training and of loading actors.

/// Why an actor could not be loaded or a training run could not be done.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// The bytes are not a safetensors file.
    #[error(
        "{place}: not a safetensors file ({message}); write it with `hclbf train-policy` or safetensors' `save_file`"
    )]
    Safetensors {
        /// The file.
        place: String,
        /// The parser's message.
        message: String,
    },
    /// A tensor the actor needs is absent.
    #[error(
        "{place}: tensor `{name}` is missing; an actor has `layers.K.weight` [out, in] and `layers.K.bias` [out] for K = 0, 1, …"
    )]
    MissingTensor {
        /// The file.
        place: String,
        /// The tensor's name.
        name: String,
    },
    /// A tensor has the wrong shape, dtype, or does not chain with its neighbours.
    #[error("{place}: tensor `{name}` is {found}, expected {expected}")]
    BadTensor {
        /// The file.
        place: String,
        /// The tensor's name.
        name: String,
        /// What was expected.
        expected: String,
        /// What was found.
        found: String,
    },
    /// The network's input or output size does not match the observation/action layout.
    #[error(
        "{place}: the network's {which} size is {found} but the cube policy's {which} has {expected} numbers ({layout}); re-export the actor with that layout (docs/POLICY.md)"
    )]
    Layout {
        /// The file.
        place: String,
        /// `input` or `output`.
        which: &'static str,
        /// What the layout needs.
        expected: usize,
        /// What the network has.
        found: usize,
        /// The layout, in words.
        layout: &'static str,
    },
    /// A metadata entry is missing or unreadable.
    #[error("{place}: metadata `{key}` {message}")]
    Metadata {
        /// The file.
        place: String,
        /// The key.
        key: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A weight or metadata number is NaN or infinite.
    #[error(
        "{place}: `{name}` holds a NaN or infinite number; the actor is unusable (retrain or re-export)"
    )]
    NonFinite {
        /// The file.
        place: String,
        /// The tensor or metadata key.
        name: String,
    },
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
    /// tract could not read, type or run the ONNX model.
    #[error(
        "{place}: ONNX import failed: {message}; export a plain MLP actor with opset ≥ 9 (docs/POLICY.md)"
    )]
    Onnx {
        /// The file.
        place: String,
        /// tract's message.
        message: String,
    },
    /// A file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
}

impl From<candle_core::Error> for LearnError {
    fn from(e: candle_core::Error) -> Self {
        LearnError::Tensor(e.to_string())
    }
}
