//! Actors exported from other frameworks as ONNX (e.g. a Stable-Baselines3 SAC actor through
//! `torch.onnx.export`), run with tract.
//!
//! Layout, checked on import: one input of `[batch, 4]` (or `[4]`) `f32` observations in
//! the hclbf layout ([`crate::policy::OBS_LAYOUT`]), one output of `[batch, 2]` (or `[2]`)
//! actions in `[−1, 1]` *after* the tanh squashing (SB3's deterministic `actor(obs)`); the
//! force is `f_max · action`. The scales are not in the ONNX file, so the caller gives them
//! as an [`ActorSpec`].

use crate::{Point, Vector};
use std::sync::Arc;

use tract_onnx::prelude::*;
use tract_onnx::tract_hir::infer::Factoid;

use super::{ACT_DIM, ACT_LAYOUT, ActorError, ActorSpec, OBS_DIM, OBS_LAYOUT, Policy};

/// Layout of an ONNX actor's output, in words.
pub const ONNX_ACT_LAYOUT: &str = "[a_x, a_y] in [-1, 1] after tanh; force = f_max * a";

/// An ONNX actor as a policy.
#[derive(Debug, Clone)]
pub struct OnnxPolicy {
    plan: Arc<TypedRunnableModel>,
    /// `[1, 4]`, or `[4]` for a model declared without a batch axis.
    input_shape: Vec<usize>,
    spec: ActorSpec,
    name: String,
}

fn onnx_err(place: &str) -> impl Fn(TractError) -> ActorError + '_ {
    move |e| ActorError::Onnx {
        place: place.to_owned(),
        message: format!("{e:#}"),
    }
}

/// The last dimension of a declared shape, if the file states it.
fn declared_last(fact: &InferenceFact) -> Option<i64> {
    fact.shape
        .dims()
        .last()
        .and_then(|d| d.concretize())
        .and_then(|d| d.to_i64().ok())
}

impl OnnxPolicy {
    /// Imports the ONNX bytes; `place` names the file in errors.
    pub fn from_onnx(bytes: &[u8], spec: ActorSpec, place: &str) -> Result<OnnxPolicy, ActorError> {
        crate::policy::LearnedPolicy::check_spec(&spec, place)?;
        let model = tract_onnx::onnx()
            .model_for_read(&mut std::io::Cursor::new(bytes))
            .map_err(onnx_err(place))?;
        let layout = |which, expected, found: usize, layout| ActorError::Layout {
            place: place.to_owned(),
            which,
            expected,
            found,
            layout,
        };
        if model.inputs.len() != 1 {
            return Err(layout("input count", 1, model.inputs.len(), OBS_LAYOUT));
        }
        if model.outputs.len() != 1 {
            return Err(layout("output count", 1, model.outputs.len(), ACT_LAYOUT));
        }
        let fact = model.input_fact(0).map_err(onnx_err(place))?;
        if let Some(n) = declared_last(fact)
            && n != OBS_DIM as i64
        {
            return Err(layout("input", OBS_DIM, n.max(0) as usize, OBS_LAYOUT));
        }
        let unbatched = fact.shape.rank().concretize() == Some(1);
        let input_shape = if unbatched {
            vec![OBS_DIM]
        } else {
            vec![1, OBS_DIM]
        };
        let typed = model
            .with_input_fact(0, f32::fact(&input_shape).into())
            .and_then(|m| m.into_optimized())
            .map_err(onnx_err(place))?;
        let out = typed.output_fact(0).map_err(onnx_err(place))?;
        let dims: Vec<Option<i64>> = out.shape.iter().map(|d| d.to_i64().ok()).collect();
        let found = dims.last().copied().flatten();
        if found != Some(ACT_DIM as i64) || dims.iter().rev().skip(1).any(|d| *d != Some(1)) {
            return Err(layout(
                "output",
                ACT_DIM,
                found.unwrap_or(0).max(0) as usize,
                ONNX_ACT_LAYOUT,
            ));
        }
        let plan = typed.into_runnable().map_err(onnx_err(place))?;
        Ok(OnnxPolicy {
            plan,
            input_shape,
            spec,
            name: "learned-onnx".into(),
        })
    }
    /// A fresh boxed copy, as a policy.
    pub fn boxed(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
    /// The scales given at import.
    pub fn spec(&self) -> &ActorSpec {
        &self.spec
    }
    /// The network's action for one observation (NaN if tract fails, which the filters
    /// reject to their fallback).
    pub fn action(&self, obs: &[f32; OBS_DIM]) -> [f32; ACT_DIM] {
        let run = || -> TractResult<[f32; ACT_DIM]> {
            let x = Tensor::from_shape(&self.input_shape, obs)?;
            let y = self.plan.run(tvec!(x.into()))?;
            let view = y[0].try_as_plain_ram()?;
            let v = view.as_slice::<f32>()?;
            Ok([v[0], v[1]])
        };
        run().unwrap_or([f32::NAN; ACT_DIM])
    }
}

impl Policy for OnnxPolicy {
    fn name(&self) -> &str {
        &self.name
    }
    fn force(&mut self, p: Point, v: Vector, _t: f64, goal: Point) -> Vector {
        let s = &self.spec;
        let obs = [
            ((goal[0] - p[0]) / s.pos_scale) as f32,
            ((goal[1] - p[1]) / s.pos_scale) as f32,
            (v[0] / s.vel_scale) as f32,
            (v[1] / s.vel_scale) as f32,
        ];
        let a = self.action(&obs);
        // An out-of-range action is the exporter's mistake; saturate rather than exceed
        // the force bound.
        let f = |x: f32| s.f_max * f64::from(x).clamp(-1.0, 1.0);
        if a.iter().all(|x| x.is_finite()) {
            crate::vector(f(a[0]), f(a[1]))
        } else {
            crate::vector(f64::NAN, f64::NAN)
        }
    }
}
