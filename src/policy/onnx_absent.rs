//! Stands in for [`OnnxPolicy`] when hclbf is built without the `onnx` feature (the crate a
//! user adds for the gate does not pull tract): importing an ONNX actor is then an error
//! that names the feature, and no value of the type can exist.

use super::{ACT_DIM, ActorError, ActorSpec, OBS_DIM, Policy};
use crate::{Point, Vector};

/// Layout of an ONNX actor's output, in words.
pub const ONNX_ACT_LAYOUT: &str = "[a_x, a_y] in [-1, 1] after tanh; force = f_max * a";

/// An ONNX actor; uninhabited in a build without the `onnx` feature.
#[derive(Debug, Clone)]
pub enum OnnxPolicy {}

impl OnnxPolicy {
    /// Always [`ActorError::OnnxUnavailable`] in this build.
    pub fn from_onnx(
        _bytes: &[u8],
        _spec: ActorSpec,
        place: &str,
    ) -> Result<OnnxPolicy, ActorError> {
        Err(ActorError::OnnxUnavailable {
            place: place.to_owned(),
        })
    }
    /// The scales it runs with.
    pub fn spec(&self) -> &ActorSpec {
        match *self {}
    }
    /// A fresh boxed copy, as a policy.
    pub fn boxed(&self) -> Box<dyn Policy> {
        match *self {}
    }
    /// The action for one observation.
    pub fn action(&self, _obs: &[f32; OBS_DIM]) -> [f32; ACT_DIM] {
        match *self {}
    }
}

impl Policy for OnnxPolicy {
    fn name(&self) -> &str {
        match *self {}
    }
    fn force(&mut self, _p: Point, _v: Vector, _t: f64, _goal: Point) -> Vector {
        match *self {}
    }
}
