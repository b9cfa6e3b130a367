//! Files are written whole or not at all: write a temporary file beside the target, then
//! rename it over the target (atomic on POSIX file systems). A symbolic link is followed
//! (its target is replaced, the link kept); a target that is not a regular file (a
//! device such as `/dev/stdout` or `/dev/null`, a FIFO) is written into directly, since
//! renaming over it would replace the device node with a file.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically, creating parent folders.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_all(&[(path, bytes)]).map_err(|(_, e)| e)
}

/// Checks, before any work, that a file can later be written at `path` by
/// [`write_atomic`]: not a folder, no file where one of its folders should be, and the
/// nearest existing folder on the way takes a new entry (probed with an empty folder that
/// is removed at once, so nothing is left behind). A device (`/dev/null`) passes.
pub fn check_writable_file(path: &Path) -> std::io::Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "a folder is in the way; remove it or choose another output name",
        )),
        Ok(m) if !m.is_file() => Ok(()),
        _ => probe(&folder_of(path)),
    }
}

/// Checks, before any work, that `dir` is a folder files can later be written into (an
/// existing folder, or one [`write_atomic`] can create): see [`check_writable_file`].
pub fn check_writable_dir(dir: &Path) -> std::io::Result<()> {
    probe(dir)
}

/// The folder a file `path` is written into (`.` for a bare name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Whether `dir` exists as a folder or can be created: its nearest existing ancestor must
/// be a folder that takes a new entry.
fn probe(dir: &Path) -> std::io::Result<()> {
    let existing = dir
        .ancestors()
        .map(|a| {
            if a.as_os_str().is_empty() {
                Path::new(".")
            } else {
                a
            }
        })
        .find(|a| std::fs::symlink_metadata(a).is_ok())
        .unwrap_or(Path::new("."));
    if !existing.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::NotADirectory,
            format!(
                "{} is a file, not a folder; choose another output path",
                existing.display()
            ),
        ));
    }
    let test = existing.join(format!(".hclbf-probe-{}", std::process::id()));
    std::fs::create_dir(&test).map_err(|e| {
        std::io::Error::new(
            e.kind(),
            format!(
                "cannot create anything in {} ({e}); choose a folder you can write",
                existing.display()
            ),
        )
    })?;
    std::fs::remove_dir(&test)
}

/// How one target of a set is written.
enum Plan {
    /// A synced temporary, renamed over `target` on commit.
    Rename { tmp: PathBuf, target: PathBuf },
    /// A device or FIFO: written into on commit (no atomicity is possible).
    Direct,
}

/// Writes a set of files that only make sense together (arrays of one field, the parts
/// of a report): every file's bytes go to a temporary beside its target first, and only
/// when all of them are on disk are they renamed over the targets. A failure while
/// writing (full disk, unwritable folder, a folder in the way) leaves no target touched
/// and no temporary behind; only a rename (or a write into a device) failing after an
/// earlier one succeeded can leave the set mixed. The error names the file that failed.
pub fn write_atomic_all<'a>(files: &[(&'a Path, &[u8])]) -> Result<(), (&'a Path, std::io::Error)> {
    let mut plans = Vec::with_capacity(files.len());
    let drop_temps = |plans: &[Plan]| {
        for p in plans {
            if let Plan::Rename { tmp, .. } = p {
                let _ = std::fs::remove_file(tmp);
            }
        }
    };
    for &(path, bytes) in files {
        match plan(path, bytes) {
            Ok(p) => plans.push(p),
            Err(e) => {
                drop_temps(&plans);
                return Err((path, e));
            }
        }
    }
    for (k, (&(path, bytes), p)) in files.iter().zip(&plans).enumerate() {
        let done = match p {
            Plan::Rename { tmp, target } => std::fs::rename(tmp, target),
            Plan::Direct => std::fs::OpenOptions::new()
                .write(true)
                .truncate(true)
                .open(path)
                .and_then(|mut f| f.write_all(bytes).and_then(|()| f.flush())),
        };
        if let Err(e) = done {
            drop_temps(&plans[k..]);
            return Err((path, e));
        }
    }
    Ok(())
}

/// Decides how `path` is written and, for a file, writes `bytes` to a synced temporary
/// beside it (creating the folder); removes the temporary again on failure. A folder at
/// `path` is refused here, before any rename, since a rename could not replace it.
fn plan(path: &Path, bytes: &[u8]) -> std::io::Result<Plan> {
    let target = match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => {
            return Err(std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "a folder is in the way; remove it or choose another output name",
            ));
        }
        Ok(m) if !m.is_file() => return Ok(Plan::Direct),
        // A link to a file: replace the file it points to, keep the link.
        Ok(_) => std::fs::canonicalize(path)?,
        // Not there (or a file where one of its folders should be: reported below).
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
            ) =>
        {
            path.to_path_buf()
        }
        Err(e) => return Err(e),
    };
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    // A file where a folder of the path should be: name it (the OS says only "Not a
    // directory" or "File exists").
    if let Some(file) = dir.ancestors().find(|a| a.exists() && !a.is_dir()) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::NotADirectory,
            format!(
                "{} is a file, not a folder; choose another output path",
                file.display()
            ),
        ));
    }
    std::fs::create_dir_all(&dir)?;
    let name = target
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
        Ok(()) => Ok(Plan::Rename { tmp, target }),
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
        let (failed, e) = write_atomic_all(&[(&a, b"new"), (&b, b"two")]).unwrap_err();
        assert_eq!(failed, b.as_path());
        assert!(
            e.to_string().contains("blocker is a file, not a folder"),
            "{e}"
        );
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

    #[cfg(unix)]
    #[test]
    fn links_are_followed_and_devices_written_into() {
        let d = tempfile::tempdir().unwrap();
        let real = d.path().join("real.json");
        std::fs::write(&real, b"old").unwrap();
        let link = d.path().join("link.json");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
        assert_eq!(names(d.path()), ["link.json", "real.json"]);
        // A device stays a device; a full one is an error, not a silent success.
        write_atomic(Path::new("/dev/null"), b"x").unwrap();
        let full = Path::new("/dev/full");
        if full.exists() {
            let e = write_atomic(full, b"x").unwrap_err();
            assert_eq!(e.kind(), std::io::ErrorKind::StorageFull);
            assert!(!std::fs::metadata(full).unwrap().is_file());
        }
        assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
    }
}
