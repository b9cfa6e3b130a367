//! hclbf-train: Soft Actor–Critic on candle for the object-centric force policy of the
//! virtual cube (`hclbf::policy::cube`), and its learning curve's CSV and picture
//! ([`curve`]). The trained actor is a plain MLP (`hclbf::policy::Mlp`) that `hclbf` runs
//! without candle. See docs/POLICY.md.
//!
//! Invariant: no file I/O; training reports progress through a callback.

#![warn(missing_docs)]

pub mod curve;
mod error;
mod net;
pub mod sac;

pub use error::TrainError;
pub use sac::{CurvePoint, EVAL_SEED, TrainConfig, TrainOutput, train};
