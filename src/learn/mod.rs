//! Learning the object-centric force policy: the virtual cube environment ([`env`]), Soft
//! Actor–Critic on candle ([`sac`]), the plain MLP evaluated at run time ([`mlp`]), and the
//! learning curve's CSV and picture ([`curve`]). See docs/POLICY.md.
//!
//! Invariant: no file I/O except in [`file`]; training reports progress through a callback.

pub mod actor;
pub mod curve;
pub mod env;
mod error;
pub mod file;
pub mod mlp;
mod net;
pub mod onnx;
pub mod rng;
pub mod sac;

pub use actor::{Actor, ActorFormat, InlineActor, SHIPPED_ACTOR, SHIPPED_ACTOR_PATH};
pub use env::{ACT_DIM, CubeConfig, CubeEnv, OBS_DIM, POS_SCALE, StepEnd, VEL_SCALE, observe};
pub use error::LearnError;
pub use mlp::{Dense, Mlp};
pub use onnx::OnnxPolicy;
pub use sac::{CurvePoint, TrainConfig, TrainOutput, evaluate, train};
