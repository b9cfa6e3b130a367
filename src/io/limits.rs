//! Input size limits, checked while reading: a file larger than its limit, or an endless
//! one (`/dev/zero`, a pipe that never closes), is refused after at most limit + 1 bytes,
//! never read whole into memory. The table of limits is in docs/ARCHITECTURE.md.

use std::io::Read;
use std::path::Path;

/// Largest scenario file (TOML): 1 MiB. A shipped scenario is under 2 kB; a formula of a
/// megabyte is already far beyond what the compiler is meant for.
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

/// Largest CSV trace: 64 MiB (a few million samples of a few signals).
pub const MAX_TRACE_BYTES: u64 = 64 << 20;

/// Largest file `hclbf replay` reads: a trajectory or robot episode (`hclbf-trajectory/1`),
/// a closed-loop counterexample (`hclbf-counterexample/1`) or a prover counterexample:
/// 64 MiB. A recorded episode is about 250 kB, a counterexample with a learned actor inline
/// about 50 kB.
pub const MAX_TRAJECTORY_BYTES: u64 = 64 << 20;

/// Largest actor file (`.safetensors` or `.onnx`): 64 MiB. The shipped actor is 19 kB.
pub const MAX_ACTOR_BYTES: u64 = 64 << 20;

/// Why a file was refused by its size limit (the inner error of the `std::io::Error` the
/// readers return, kind `FileTooLarge`).
#[derive(Debug, thiserror::Error)]
pub enum LimitError {
    /// The file holds more bytes than the limit for its kind of file.
    #[error(
        "the file is larger than {}, the limit for {what} files (docs/ARCHITECTURE.md, input limits); give a regular file of that size at most",
        bytes_text(*limit)
    )]
    TooLarge {
        /// The kind of file, e.g. `scenario`.
        what: &'static str,
        /// The limit in bytes.
        limit: u64,
    },
}

/// A byte count in words: `1 MiB`, `64 MiB`, `512 bytes`.
pub fn bytes_text(n: u64) -> String {
    if n >= 1 << 20 && n.is_multiple_of(1 << 20) {
        format!("{} MiB", n >> 20)
    } else if n >= 1 << 10 && n.is_multiple_of(1 << 10) {
        format!("{} KiB", n >> 10)
    } else {
        format!("{n} bytes")
    }
}

fn too_large(what: &'static str, limit: u64) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::FileTooLarge,
        LimitError::TooLarge { what, limit },
    )
}

/// The bytes of `path`, at most `limit` of them: a regular file whose size exceeds the
/// limit is refused before it is read, anything else (a device, a pipe) after `limit` + 1
/// bytes. `what` names the kind of file in the error.
pub fn read_limited(path: &Path, limit: u64, what: &'static str) -> std::io::Result<Vec<u8>> {
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    if meta.is_file() && meta.len() > limit {
        return Err(too_large(what, limit));
    }
    let mut bytes = Vec::with_capacity(if meta.is_file() {
        meta.len() as usize
    } else {
        0
    });
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(what, limit));
    }
    Ok(bytes)
}

/// [`read_limited`] for a text file: the bytes must be UTF-8.
pub fn read_text_limited(path: &Path, limit: u64, what: &'static str) -> std::io::Result<String> {
    String::from_utf8(read_limited(path, limit, what)?).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "the file is not UTF-8 text (byte {}); give a {what} file",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_endless_file_is_refused_at_its_limit() {
        let t = std::time::Instant::now();
        let e = read_limited(Path::new("/dev/zero"), 1 << 20, "scenario").unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::FileTooLarge);
        assert!(
            e.to_string()
                .contains("1 MiB, the limit for scenario files"),
            "{e}"
        );
        assert!(t.elapsed().as_secs() < 5);
    }

    #[test]
    fn a_regular_file_is_checked_by_its_size_first() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.txt");
        std::fs::write(&p, "abcdef").unwrap();
        assert_eq!(read_text_limited(&p, 6, "trace").unwrap(), "abcdef");
        let e = read_text_limited(&p, 5, "trace").unwrap_err();
        assert!(
            e.to_string().contains("5 bytes, the limit for trace files"),
            "{e}"
        );
        std::fs::write(&p, [0x61, 0xff]).unwrap();
        let e = read_text_limited(&p, 5, "trace").unwrap_err();
        assert!(e.to_string().contains("not UTF-8 text (byte 1)"), "{e}");
    }
}
