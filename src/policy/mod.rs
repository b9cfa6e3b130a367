//! Nominal policies: a force on the (virtual) manipulated object, turned into a velocity
//! by the admittance map `u = α F` ([`Admittance`]). Policies know nothing of safety; the
//! filters in [`crate::filter`] make their commands safe.
//!
//! - [`GoalPolicy`]: `F = K (x_goal − x) − D v`, a spring-damper on a virtual cube,
//!   blind to obstacles;
//! - [`TowardNearestUnsafe`], [`AlongGradient`]: adversaries (full force toward the
//!   nearest unsafe cell centre, or along ∇V, the worst direction for a barrier);
//! - [`RandomPolicy`]: bounded uniform forces from a seeded SplitMix64 stream;
//! - [`FnPolicy`] and `Box<dyn Policy>`: the hook for learned policies;
//! - [`LearnedPolicy`], [`OnnxPolicy`]: learned actors ([`Actor`], an MLP from a
//!   safetensors file run by [`Mlp`], or an ONNX model with the `onnx` feature), trained for
//!   the virtual cube of [`cube`].
//!
//! Invariant: no I/O in this module. Policies may return non-finite forces (a learned
//! model can); the filters reject those to their documented fallback.

mod actor;
mod actor_error;
mod adversarial;
mod basic;
pub mod cube;
mod kind;
mod learned;
mod mlp;
#[cfg(feature = "onnx")]
mod onnx;
#[cfg(not(feature = "onnx"))]
#[path = "onnx_absent.rs"]
mod onnx;
mod rng;

pub use actor::{Actor, ActorFormat, InlineActor, SHIPPED_ACTOR, SHIPPED_ACTOR_PATH};
pub use actor_error::ActorError;
pub use adversarial::{AlongGradient, TowardNearestUnsafe, unsafe_centres};
pub use basic::{FnPolicy, GoalPolicy, RandomPolicy};
pub use cube::{ACT_DIM, OBS_DIM, POS_SCALE, VEL_SCALE, observe};
pub use kind::PolicyKind;
pub use learned::{ACT_LAYOUT, ACTOR_FORMAT, ActorSpec, LearnedPolicy, OBS_LAYOUT};
pub use mlp::{Dense, Mlp};
pub use onnx::{ONNX_ACT_LAYOUT, OnnxPolicy};
pub use rng::Rng;

use crate::{Point, Vector};
use thiserror::Error;

/// A nominal policy.
pub trait Policy {
    /// Short name for reports.
    fn name(&self) -> &str;
    /// The force on the object at position `p`, velocity `v`, time `t`, current goal
    /// `goal` (world units).
    fn force(&mut self, p: Point, v: Vector, t: f64, goal: Point) -> Vector;
}

impl<P: Policy + ?Sized> Policy for Box<P> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn force(&mut self, p: Point, v: Vector, t: f64, goal: Point) -> Vector {
        (**self).force(p, v, t, goal)
    }
}

/// Invalid policy parameters.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PolicyError {
    /// A parameter is outside its valid range; the message names it and the range.
    #[error("policy parameter `{name}` = {value} is invalid: it must be {requirement}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The valid range, in words.
        requirement: &'static str,
    },
    /// An adversary toward unsafe cells was given no unsafe cell.
    #[error("TowardNearestUnsafe needs at least one target: the field has no unsafe cell")]
    NoTargets,
    /// A learned policy was asked for but its actor was never loaded: a scenario parsed
    /// from text with `[policy] path` (in Rust, `hclbf::io::read_scenario` or
    /// `hclbf::io::attach_actor` loads it), or a counterexample file of a learned run
    /// without its inline `actor`. The message speaks to a command-line user.
    #[error("{}", actor_not_loaded(.0))]
    ActorNotLoaded(String),
}

fn actor_not_loaded(path: &str) -> String {
    if path.is_empty() {
        "the learned policy has no actor: give the scenario's `[policy] path` (or \
         `--policy-path FILE`); a counterexample file of a learned run must carry its inline \
         `actor` (re-run `hclbf certify` to write it again)"
            .to_owned()
    } else {
        format!(
            "the learned policy's actor `{path}` was not loaded; check that the file exists \
             beside the scenario, or pass `--policy-path FILE`"
        )
    }
}

pub(crate) fn check(
    name: &'static str,
    value: f64,
    ok: bool,
    requirement: &'static str,
) -> Result<(), PolicyError> {
    if ok {
        Ok(())
    } else {
        Err(PolicyError::InvalidParameter {
            name,
            value,
            requirement,
        })
    }
}

/// `value` finite and > 0, else the error naming `name`.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), PolicyError> {
    check(
        name,
        value,
        value.is_finite() && value > 0.0,
        "a finite number > 0",
    )
}

/// The admittance map `u = α F` (velocity per unit force).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Admittance {
    alpha: f64,
}

impl Admittance {
    /// `α` finite and > 0.
    pub fn new(alpha: f64) -> Result<Self, PolicyError> {
        check_positive("alpha", alpha)?;
        Ok(Admittance { alpha })
    }
    /// `α`.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
    /// `α F` (non-finite forces give non-finite velocities, for the filter to reject).
    pub fn velocity(&self, f: Vector) -> Vector {
        Vector::new(self.alpha * f[0], self.alpha * f[1])
    }
    /// The nominal velocity of `policy`: `α F(p, v, t, goal)`.
    pub fn nominal<P: Policy + ?Sized>(
        &self,
        policy: &mut P,
        p: Point,
        v: Vector,
        t: f64,
        goal: Point,
    ) -> Vector {
        self.velocity(policy.force(p, v, t, goal))
    }
}
