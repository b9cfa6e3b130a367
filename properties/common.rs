//! Shared configuration of the property suites.

use proptest::test_runner::{Config, FileFailurePersistence};

/// The proptest configuration of suite `suite`: `default_cases` cases unless the
/// `PROPTEST_CASES` environment variable says otherwise, and failures persisted to
/// `counterexamples/proptest/<suite>.txt` (the path is relative to the package root, which
/// is the working directory of `cargo test`).
#[allow(dead_code)]
pub fn config(persistence: &'static str, default_cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default_cases);
    Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(persistence))),
        ..Config::default()
    }
}
