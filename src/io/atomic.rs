//! Files are written whole or not at all: write a temporary file beside the target, then
//! rename it over the target (atomic on POSIX file systems).

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically, creating parent folders.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_all(&[(path, bytes)]).map_err(|(_, e)| e)
}

/// Writes a set of files that only make sense together (arrays of one field, the parts
/// of a report): every file's bytes go to a temporary beside its target first, and only
/// when all of them are on disk are they renamed over the targets. A failure while
/// writing (full disk, unwritable folder) leaves no target touched and no temporary
/// behind; only a rename failing after an earlier one succeeded (within one folder, a
/// failing disk) can leave the set mixed. The error names the file that failed.
pub fn write_atomic_all<'a>(files: &[(&'a Path, &[u8])]) -> Result<(), (&'a Path, std::io::Error)> {
    let mut temps = Vec::with_capacity(files.len());
    for &(path, bytes) in files {
        match write_temp(path, bytes) {
            Ok(tmp) => temps.push(tmp),
            Err(e) => {
                for t in &temps {
                    let _ = std::fs::remove_file(t);
                }
                return Err((path, e));
            }
        }
    }
    for (k, (&(path, _), tmp)) in files.iter().zip(&temps).enumerate() {
        if let Err(e) = std::fs::rename(tmp, path) {
            for t in &temps[k..] {
                let _ = std::fs::remove_file(t);
            }
            return Err((path, e));
        }
    }
    Ok(())
}

/// Writes `bytes` to a synced temporary file beside `path` (creating the folder) and
/// returns its path; removes it again on failure. A folder at `path` is refused here,
/// before any rename, since a rename could not replace it.
fn write_temp(path: &Path, bytes: &[u8]) -> std::io::Result<std::path::PathBuf> {
    if path.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "a folder is in the way; remove it or choose another output name",
        ));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    match result {
        Ok(()) => Ok(tmp),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_set_is_written_whole() {
        let d = tempfile::tempdir().unwrap();
        let (a, b) = (d.path().join("a.npy"), d.path().join("sub/b.npy"));
        std::fs::write(&a, b"old").unwrap();
        write_atomic_all(&[(&a, b"one"), (&b, b"two")]).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"one");
        assert_eq!(std::fs::read(&b).unwrap(), b"two");
        assert_eq!(names(d.path()), ["a.npy", "sub"]);
    }

    #[test]
    fn a_set_that_cannot_be_written_touches_nothing() {
        let d = tempfile::tempdir().unwrap();
        let a = d.path().join("a.npy");
        std::fs::write(&a, b"old").unwrap();
        // A regular file where the second target's folder should be.
        std::fs::write(d.path().join("blocker"), b"").unwrap();
        let b = d.path().join("blocker/b.npy");
        let (failed, _) = write_atomic_all(&[(&a, b"new"), (&b, b"two")]).unwrap_err();
        assert_eq!(failed, b.as_path());
        assert_eq!(std::fs::read(&a).unwrap(), b"old");
        assert_eq!(names(d.path()), ["a.npy", "blocker"]);
        // A folder at a later target is found before the first rename.
        let c = d.path().join("c.npy");
        std::fs::create_dir(&c).unwrap();
        let (failed, e) = write_atomic_all(&[(&a, b"new"), (&c, b"three")]).unwrap_err();
        assert_eq!(
            (failed, e.kind()),
            (c.as_path(), std::io::ErrorKind::IsADirectory)
        );
        assert_eq!(std::fs::read(&a).unwrap(), b"old");
        assert_eq!(names(d.path()), ["a.npy", "blocker", "c.npy"]);
    }
}
