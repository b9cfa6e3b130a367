//! A learned actor as a [`Policy`]: the MLP maps the observation (layout in
//! [`crate::policy::cube`]) to the pre-tanh mean action; the force is `f_max · tanh(mean)`.
//! This is SAC's deterministic action (no sampling at run time).

use crate::{Point, Vector};
use std::collections::HashMap;

use super::Policy;
use super::{ACT_DIM, ActorError, Mlp, OBS_DIM};

/// The `format` metadata value of an hclbf actor file.
pub const ACTOR_FORMAT: &str = "hclbf-cube-actor-v1";

/// Observation layout, in words (for messages and metadata).
pub const OBS_LAYOUT: &str =
    "[(goal_x - x)/pos_scale, (goal_y - y)/pos_scale, v_x/vel_scale, v_y/vel_scale]";
/// Action layout, in words.
pub const ACT_LAYOUT: &str = "[a_x, a_y] before tanh; force = f_max * tanh(a)";

/// What the actor file says about the environment it was trained in.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ActorSpec {
    /// Per-component force bound (N).
    pub f_max: f64,
    /// Metres per observation unit of the relative goal.
    pub pos_scale: f64,
    /// Metres per second per observation unit of the velocity.
    pub vel_scale: f64,
    /// The admittance `α` of training: use `Admittance::new(alpha)` in the closed loop.
    pub alpha: f64,
}

/// The learned force policy.
#[derive(Debug, Clone)]
pub struct LearnedPolicy {
    mlp: Mlp,
    spec: ActorSpec,
    name: String,
}

impl LearnedPolicy {
    /// An actor with `OBS_DIM` inputs and `ACT_DIM` outputs; `place` names it in errors.
    pub fn new(mlp: Mlp, spec: ActorSpec, place: &str) -> Result<LearnedPolicy, ActorError> {
        check_layout(&mlp, place)?;
        Self::check_spec(&spec, place)?;
        Ok(LearnedPolicy {
            mlp,
            spec,
            name: "learned".into(),
        })
    }
    /// Checks that every scale of `spec` is finite and > 0.
    pub fn check_spec(spec: &ActorSpec, place: &str) -> Result<(), ActorError> {
        for (key, v) in [
            ("f_max", spec.f_max),
            ("pos_scale", spec.pos_scale),
            ("vel_scale", spec.vel_scale),
            ("alpha", spec.alpha),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ActorError::Metadata {
                    place: place.to_owned(),
                    key,
                    message: format!("= {v} must be a finite number > 0"),
                });
            }
        }
        Ok(())
    }
    /// Reads an hclbf actor file's bytes (see `docs/POLICY.md`).
    pub fn from_safetensors(bytes: &[u8], place: &str) -> Result<LearnedPolicy, ActorError> {
        let (mlp, meta) = Mlp::from_safetensors(bytes, place)?;
        let get = |key: &'static str| -> Result<f64, ActorError> {
            let s = meta.get(key).ok_or_else(|| ActorError::Metadata {
                place: place.to_owned(),
                key,
                message: "is missing; hclbf actor files carry the scales they were trained with"
                    .into(),
            })?;
            s.parse::<f64>().map_err(|e| ActorError::Metadata {
                place: place.to_owned(),
                key,
                message: format!("= {s:?} is not a number ({e})"),
            })
        };
        match meta.get("format").map(String::as_str) {
            Some(ACTOR_FORMAT) => {}
            other => {
                return Err(ActorError::Metadata {
                    place: place.to_owned(),
                    key: "format",
                    message: format!("= {other:?}, expected {ACTOR_FORMAT:?}"),
                });
            }
        }
        let spec = ActorSpec {
            f_max: get("f_max")?,
            pos_scale: get("pos_scale")?,
            vel_scale: get("vel_scale")?,
            alpha: get("alpha")?,
        };
        LearnedPolicy::new(mlp, spec, place)
    }
    /// The metadata an actor file carries for `spec` (with the layouts in words).
    pub fn metadata(spec: &ActorSpec) -> HashMap<String, String> {
        HashMap::from([
            ("format".into(), ACTOR_FORMAT.into()),
            ("observation".into(), OBS_LAYOUT.into()),
            ("action".into(), ACT_LAYOUT.into()),
            ("f_max".into(), spec.f_max.to_string()),
            ("pos_scale".into(), spec.pos_scale.to_string()),
            ("vel_scale".into(), spec.vel_scale.to_string()),
            ("alpha".into(), spec.alpha.to_string()),
        ])
    }
    /// The environment's constants.
    pub fn spec(&self) -> &ActorSpec {
        &self.spec
    }
    /// The network.
    pub fn mlp(&self) -> &Mlp {
        &self.mlp
    }
    /// The observation the network sees.
    pub fn observation(&self, p: [f64; 2], v: [f64; 2], goal: [f64; 2]) -> [f32; OBS_DIM] {
        let s = &self.spec;
        [
            ((goal[0] - p[0]) / s.pos_scale) as f32,
            ((goal[1] - p[1]) / s.pos_scale) as f32,
            (v[0] / s.vel_scale) as f32,
            (v[1] / s.vel_scale) as f32,
        ]
    }
}

fn check_layout(mlp: &Mlp, place: &str) -> Result<(), ActorError> {
    if mlp.inputs() != OBS_DIM {
        return Err(ActorError::Layout {
            place: place.to_owned(),
            which: "input",
            expected: OBS_DIM,
            found: mlp.inputs(),
            layout: OBS_LAYOUT,
        });
    }
    if mlp.outputs() != ACT_DIM {
        return Err(ActorError::Layout {
            place: place.to_owned(),
            which: "output",
            expected: ACT_DIM,
            found: mlp.outputs(),
            layout: ACT_LAYOUT,
        });
    }
    Ok(())
}

impl Policy for LearnedPolicy {
    fn name(&self) -> &str {
        &self.name
    }
    /// Non-finite inputs give a non-finite force, which the filters reject to their
    /// documented fallback.
    fn force(&mut self, p: Point, v: Vector, _t: f64, goal: Point) -> Vector {
        let m = self
            .mlp
            .forward(&self.observation(p.into(), v.into(), goal.into()));
        let f = |x: f32| self.spec.f_max * f64::from(x).tanh();
        if m.iter().all(|x| x.is_finite()) {
            crate::vector(f(m[0]), f(m[1]))
        } else {
            crate::vector(f64::NAN, f64::NAN)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::Dense;

    fn linear(inputs: usize, outputs: usize) -> Mlp {
        // Output k = observation k: a pure relative-goal pusher.
        let mut weight = vec![0.0; inputs * outputs];
        for k in 0..outputs.min(inputs) {
            weight[k * inputs + k] = 1.0;
        }
        Mlp::new(
            vec![Dense {
                inputs,
                outputs,
                weight,
                bias: vec![0.0; outputs],
            }],
            "t",
        )
        .unwrap()
    }

    const SPEC: ActorSpec = ActorSpec {
        f_max: 2.0,
        pos_scale: 0.4,
        vel_scale: 0.5,
        alpha: 0.5,
    };

    #[test]
    fn force_is_scaled_tanh_of_the_mean() {
        let mut p = LearnedPolicy::new(linear(4, 2), SPEC, "t").unwrap();
        let f = p.force(
            crate::point(0.1, 0.0),
            crate::vector(0.0, 0.0),
            0.0,
            crate::point(0.5, -0.4),
        );
        let want = [2.0 * (0.4f64 / 0.4).tanh(), 2.0 * (-0.4f64 / 0.4).tanh()];
        // f32 arithmetic in the network: 1e-6 relative.
        assert!(
            (f[0] - want[0]).abs() < 1e-6 && (f[1] - want[1]).abs() < 1e-6,
            "{f:?}"
        );
        let nan = p.force(
            crate::point(f64::NAN, 0.0),
            crate::Vector::from([0.0; 2]),
            0.0,
            crate::Point::from([0.0; 2]),
        );
        assert!(nan.iter().all(|x| x.is_nan()));
    }

    #[test]
    fn wrong_sizes_and_metadata_are_errors() {
        assert!(matches!(
            LearnedPolicy::new(linear(3, 2), SPEC, "t"),
            Err(ActorError::Layout {
                which: "input",
                expected: 4,
                found: 3,
                ..
            })
        ));
        assert!(matches!(
            LearnedPolicy::new(linear(4, 3), SPEC, "t"),
            Err(ActorError::Layout {
                which: "output",
                expected: 2,
                found: 3,
                ..
            })
        ));
        let bytes = linear(4, 2)
            .to_safetensors(LearnedPolicy::metadata(&SPEC))
            .unwrap();
        let p = LearnedPolicy::from_safetensors(&bytes, "t").unwrap();
        assert_eq!(p.spec(), &SPEC);
        let mut meta = LearnedPolicy::metadata(&SPEC);
        meta.remove("f_max");
        let bytes = linear(4, 2).to_safetensors(meta).unwrap();
        let e = LearnedPolicy::from_safetensors(&bytes, "t").unwrap_err();
        assert!(
            matches!(e, ActorError::Metadata { key: "f_max", .. }),
            "{e}"
        );
        let mut meta = LearnedPolicy::metadata(&SPEC);
        meta.insert("alpha".into(), "-1".into());
        let bytes = linear(4, 2).to_safetensors(meta).unwrap();
        assert!(LearnedPolicy::from_safetensors(&bytes, "t").is_err());
    }
}
