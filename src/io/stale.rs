//! Files an earlier run of the same command wrote and this run did not: removed, so that
//! a report folder never shows a counterexample the current verdict does not have. Only
//! files of our own formats are touched (a JSON file whose `key` has our `value`).

use std::path::{Path, PathBuf};

use super::{MAX_TRAJECTORY_BYTES, read_text_limited};

/// Whether `path` is a JSON file whose `key` is `value` (a file this tool wrote: only
/// such files are removed as stale).
pub fn is_ours(path: &Path, key: &str, value: &str) -> bool {
    read_text_limited(path, MAX_TRAJECTORY_BYTES, "JSON")
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| v[key] == value)
}

/// Removes `path` if an earlier run wrote it ([`is_ours`] with `key` = `value`); whether
/// it did. The error carries the path.
pub fn remove_if_ours(
    path: &Path,
    key: &str,
    value: &str,
) -> Result<bool, (PathBuf, std::io::Error)> {
    if !is_ours(path, key, value) {
        return Ok(false);
    }
    std::fs::remove_file(path).map_err(|e| (path.to_path_buf(), e))?;
    Ok(true)
}

/// Removes the files in `dir` that an earlier run wrote (`ours`) and this run did not
/// (`keep`, file names). Returns the removed paths; a missing folder removes nothing.
pub fn remove_stale(
    dir: &Path,
    keep: &[&str],
    ours: impl Fn(&Path) -> bool,
) -> Result<Vec<PathBuf>, (PathBuf, std::io::Error)> {
    let mut removed = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(removed);
    };
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if path.is_file() && !keep.contains(&name.as_str()) && ours(&path) {
            std::fs::remove_file(&path).map_err(|e| (path.clone(), e))?;
            removed.push(path);
        }
    }
    Ok(removed)
}
