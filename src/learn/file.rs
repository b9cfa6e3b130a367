//! Reading actor files (the only file access of the learning code).

use std::path::Path;

use super::LearnError;
use crate::policy::LearnedPolicy;

/// Reads an hclbf actor (safetensors) from `path`.
pub fn load_actor(path: &Path) -> Result<LearnedPolicy, LearnError> {
    let place = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| LearnError::Io {
        path: place.clone(),
        source,
    })?;
    LearnedPolicy::from_safetensors(&bytes, &place)
}
