//! A learned actor as the closed loop uses it: the policy, and the bytes it was built from,
//! so that a counterexample file can carry the very network that produced it and a report
//! can name it by hash. Built from bytes only (no I/O): [`super::file::load_actor_file`]
//! reads files, and the shipped actor is embedded at build time ([`Actor::shipped`]).

use std::sync::Arc;

use base64::Engine as _;
use serde::{Deserialize, Serialize};

use super::{ActorError, ActorSpec, LearnedPolicy, OnnxPolicy, Policy};

/// The shipped actor, `policies/cube_sac.safetensors`, embedded when the crate is built.
pub const SHIPPED_ACTOR: &[u8] = include_bytes!("../../policies/cube_sac.safetensors");
/// Where the shipped actor lives in the repository (for messages and reports).
pub const SHIPPED_ACTOR_PATH: &str = "policies/cube_sac.safetensors";

/// The file format of an actor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActorFormat {
    /// An hclbf actor file (`hclbf train-policy`): the scales are in its metadata.
    Safetensors,
    /// An ONNX actor (e.g. Stable-Baselines3): the scales come from the scenario.
    Onnx,
}

impl ActorFormat {
    /// The format a file name implies: `.onnx` is ONNX, `.safetensors` an hclbf actor.
    pub fn from_name(name: &str) -> Option<ActorFormat> {
        let lower = name.to_ascii_lowercase();
        if lower.ends_with(".onnx") {
            Some(ActorFormat::Onnx)
        } else if lower.ends_with(".safetensors") {
            Some(ActorFormat::Safetensors)
        } else {
            None
        }
    }
}

#[derive(Clone, Debug)]
enum Net {
    Mlp(LearnedPolicy),
    Onnx(OnnxPolicy),
}

/// A loaded learned actor with its source bytes.
#[derive(Clone, Debug)]
pub struct Actor {
    source: String,
    format: ActorFormat,
    bytes: Arc<[u8]>,
    onnx_spec: Option<ActorSpec>,
    net: Net,
}

/// Two actors are equal when they run the same bytes with the same scales.
impl PartialEq for Actor {
    fn eq(&self, other: &Actor) -> bool {
        self.format == other.format
            && self.bytes == other.bytes
            && self.onnx_spec == other.onnx_spec
    }
}

/// What a report or a scenario dump says about an actor: where it came from and its hash
/// (the network itself is in the file).
impl Serialize for Actor {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct as _;
        let mut st = s.serialize_struct("Actor", 4)?;
        st.serialize_field("source", &self.source)?;
        st.serialize_field("format", &self.format)?;
        st.serialize_field("hash", &self.hash())?;
        st.serialize_field("spec", &spec_json(self.spec()))?;
        st.end()
    }
}

fn spec_json(s: &ActorSpec) -> serde_json::Value {
    serde_json::json!({
        "f_max": s.f_max, "pos_scale": s.pos_scale, "vel_scale": s.vel_scale, "alpha": s.alpha,
    })
}

impl Actor {
    /// Builds an actor from a file's bytes; `onnx_spec` gives the scales an ONNX file does
    /// not carry (required for ONNX, ignored for safetensors, whose metadata holds them);
    /// `source` names the file in errors and reports.
    pub fn from_bytes(
        bytes: Vec<u8>,
        format: ActorFormat,
        onnx_spec: Option<ActorSpec>,
        source: &str,
    ) -> Result<Actor, ActorError> {
        let (net, onnx_spec) = match (format, onnx_spec) {
            (ActorFormat::Safetensors, _) => (
                Net::Mlp(LearnedPolicy::from_safetensors(&bytes, source)?),
                None,
            ),
            (ActorFormat::Onnx, Some(spec)) => (
                Net::Onnx(OnnxPolicy::from_onnx(&bytes, spec, source)?),
                Some(spec),
            ),
            (ActorFormat::Onnx, None) => {
                return Err(ActorError::Metadata {
                    place: source.to_owned(),
                    key: "spec",
                    message:
                        "is missing; an ONNX actor needs its f_max, pos_scale, vel_scale and alpha"
                            .into(),
                });
            }
        };
        Ok(Actor {
            source: source.to_owned(),
            format,
            bytes: bytes.into(),
            onnx_spec,
            net,
        })
    }

    /// The shipped actor (embedded at build time).
    pub fn shipped() -> Actor {
        Actor::from_bytes(
            SHIPPED_ACTOR.to_vec(),
            ActorFormat::Safetensors,
            None,
            SHIPPED_ACTOR_PATH,
        )
        .expect("the shipped actor is checked by tests/learned_policy.rs")
    }

    /// Where it came from.
    pub fn source(&self) -> &str {
        &self.source
    }
    /// Its file format.
    pub fn format(&self) -> ActorFormat {
        self.format
    }
    /// The file's bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }
    /// The scales and force bound it runs with.
    pub fn spec(&self) -> &ActorSpec {
        match &self.net {
            Net::Mlp(p) => p.spec(),
            Net::Onnx(p) => p.spec(),
        }
    }
    /// FNV-1a of the bytes (hex), naming the network in reports.
    pub fn hash(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in self.bytes.iter() {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        format!("{h:016x}")
    }
    /// A fresh policy running this actor (policies are stateless; each run gets its own).
    pub fn policy(&self) -> Box<dyn Policy> {
        match &self.net {
            Net::Mlp(p) => Box::new(p.clone()),
            Net::Onnx(p) => p.boxed(),
        }
    }
    /// The actor inline, for a self-contained counterexample file.
    pub fn inline(&self) -> InlineActor {
        InlineActor {
            source: self.source.clone(),
            format: self.format,
            spec: self.onnx_spec,
            base64: base64::engine::general_purpose::STANDARD.encode(&self.bytes),
        }
    }
}

/// An actor written into a file (base64 of its bytes), so that a counterexample replays
/// with the network that produced it even after the policy file changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InlineActor {
    /// Where it came from when it was recorded.
    pub source: String,
    /// The file format.
    pub format: ActorFormat,
    /// The scales of an ONNX actor (absent for safetensors, which carries its own).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spec: Option<ActorSpec>,
    /// The file's bytes, base64 (standard alphabet, padded).
    pub base64: String,
}

impl InlineActor {
    /// Decodes and builds the actor.
    pub fn actor(&self) -> Result<Actor, ActorError> {
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(self.base64.as_bytes())
            .map_err(|e| ActorError::Safetensors {
                place: format!("inline actor from {}", self.source),
                message: format!("not base64: {e}"),
            })?;
        Actor::from_bytes(bytes, self.format, self.spec, &self.source)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_actor_round_trips_inline() {
        let a = Actor::shipped();
        assert_eq!(a.format(), ActorFormat::Safetensors);
        assert_eq!(
            a.spec().alpha,
            crate::policy::cube::CubeConfig::default().alpha
        );
        let b = a.inline().actor().unwrap();
        assert_eq!(a, b);
        assert_eq!(a.hash(), b.hash());
        let mut p = a.policy();
        let f = p.force(
            crate::point(0.0, 0.0),
            crate::vector(0.0, 0.0),
            0.0,
            crate::point(0.2, 0.1),
        );
        assert!(f.iter().all(|x| x.is_finite() && x.abs() <= a.spec().f_max));
    }

    #[test]
    fn format_from_name_and_bad_inline() {
        assert_eq!(ActorFormat::from_name("a.ONNX"), Some(ActorFormat::Onnx));
        assert_eq!(
            ActorFormat::from_name("p/x.safetensors"),
            Some(ActorFormat::Safetensors)
        );
        assert_eq!(ActorFormat::from_name("x.pt"), None);
        let mut i = Actor::shipped().inline();
        i.base64 = "!!".into();
        assert!(i.actor().is_err());
        i.format = ActorFormat::Onnx;
        assert!(i.actor().is_err());
    }
}
