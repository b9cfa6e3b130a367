//! Reading actor files.

use std::path::Path;

use crate::policy::{Actor, ActorError, ActorFormat, ActorSpec, LearnedPolicy};

/// Reads an hclbf actor (safetensors) from `path` (at most [`super::MAX_ACTOR_BYTES`]).
pub fn load_actor(path: &Path) -> Result<LearnedPolicy, ActorError> {
    let place = path.display().to_string();
    let bytes = super::read_limited(path, super::MAX_ACTOR_BYTES, "actor").map_err(|source| {
        ActorError::Io {
            path: place.clone(),
            source,
        }
    })?;
    LearnedPolicy::from_safetensors(&bytes, &place)
}

/// Reads an actor file: `.safetensors` (an hclbf actor, scales in its metadata) or `.onnx`
/// (scales from `onnx_spec`, required for ONNX). Any other extension is an error naming the
/// two accepted ones. At most [`super::MAX_ACTOR_BYTES`] are read.
pub fn load_actor_file(path: &Path, onnx_spec: Option<ActorSpec>) -> Result<Actor, ActorError> {
    let place = path.display().to_string();
    let format = ActorFormat::from_name(&place).ok_or_else(|| ActorError::Metadata {
        place: place.clone(),
        key: "extension",
        message: "is neither `.safetensors` (an hclbf actor) nor `.onnx`".into(),
    })?;
    let bytes = super::read_limited(path, super::MAX_ACTOR_BYTES, "actor").map_err(|source| {
        ActorError::Io {
            path: place.clone(),
            source,
        }
    })?;
    Actor::from_bytes(bytes, format, onnx_spec, &place)
}

/// Loads the actor of `cfg.learned` unless one is attached: `path` resolved against `base`
/// (the scenario file's folder; an absolute path stays as it is), or the shipped actor when
/// no path is given.
pub fn attach_actor(
    cfg: &mut crate::scenario::PolicyConfig,
    base: &Path,
) -> Result<(), ActorError> {
    if cfg.learned.actor.is_some() {
        return Ok(());
    }
    let actor = match &cfg.learned.path {
        None => Actor::shipped(),
        Some(p) => load_actor_file(&base.join(p), Some(cfg.onnx_spec()))?,
    };
    cfg.learned.actor = Some(actor);
    Ok(())
}
