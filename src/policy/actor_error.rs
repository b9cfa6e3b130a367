//! Errors of loading and running learned actors.

/// Why an actor could not be loaded, checked or written.
#[derive(Debug, thiserror::Error)]
pub enum ActorError {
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
    /// The actor file could not be encoded (a bug: the header is built by the code).
    #[error("cannot encode the actor file: {0}")]
    Encode(String),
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
    /// An ONNX actor was given to a build of hclbf without the `onnx` feature.
    #[error(
        "{place}: this build of hclbf reads no ONNX actors; enable the `onnx` feature of the `hclbf` crate (the `hclbf` command has it) or export the actor as safetensors (docs/POLICY.md)"
    )]
    OnnxUnavailable {
        /// The file.
        place: String,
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
