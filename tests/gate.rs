//! The certification gate: `cargo test --release` certifies every scenario in `examples/`
//! (and in the folder named by `HCLBF_GATE_DIR`, for a user's own scenarios) and fails,
//! naming the scenario and the command that writes its report, on any verdict but
//! `certified`. Scenarios meant to fail live in `examples/failing/` and must fail.
//! The gate calls the library, never the binary: it writes no report and no counterexample
//! file (the repository's `reports/` and `counterexamples/` stay as committed).

use std::path::{Path, PathBuf};

use hclbf::certify::{CertifyOptions, Verdict, certify};
use hclbf::io::read_scenario;
use hclbf::{Problem, SolvedScenario};

/// Shipped scenarios whose verdict is known not to be `certified`, with the reason. The
/// entry must match the real verdict (a stale entry fails). User scenarios get no exceptions.
const KNOWN: [(&str, Verdict, &str); 1] = [(
    "moving_obstacle",
    Verdict::Inconclusive,
    "random and adversarial policies from random certified starts are inside the box's area \
     when it enters the field (assumption C3: a region appearing over the point); no unsafe \
     entry is found, but the claim does not cover those runs",
)];

const OPTS: CertifyOptions = CertifyOptions { cases: 8, seed: 0 };

fn scenarios(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("toml"))
        .collect();
    v.sort();
    v
}

fn verdict(path: &Path) -> Verdict {
    let scenario = read_scenario(path).unwrap_or_else(|e| panic!("{e}"));
    let problem =
        Problem::new(scenario, &path.display().to_string()).unwrap_or_else(|e| panic!("{e}"));
    let solved = SolvedScenario::solve(problem).unwrap_or_else(|e| panic!("{e}"));
    certify(&solved, &OPTS, &mut |_, _| {})
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .verdict
}

#[test]
fn shipped_scenarios_are_certified() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut failures = Vec::new();
    let paths = scenarios(&dir);
    assert!(paths.len() >= 5, "examples/ is missing scenarios");
    // A user adds their own scenarios with `HCLBF_GATE_DIR=folder cargo test --release`;
    // they get no exceptions.
    let user: Vec<PathBuf> = std::env::var("HCLBF_GATE_DIR")
        .map(|d| scenarios(Path::new(&d)))
        .unwrap_or_default();
    let shipped = paths.len();
    for (k, path) in paths.into_iter().chain(user).enumerate() {
        let name = path.file_stem().unwrap().to_str().unwrap().to_owned();
        let v = verdict(&path);
        let known = if k < shipped {
            KNOWN.iter().find(|(n, _, _)| *n == name)
        } else {
            None
        };
        match known {
            Some((_, want, why)) if v == *want => eprintln!("{name}: {v:?} as documented ({why})"),
            Some((_, want, _)) => failures.push(format!("{name}: {v:?}, documented as {want:?}: update KNOWN")),
            None if v == Verdict::Certified => {}
            None => failures.push(format!(
                "{name}: {v:?}; see the report: cargo run --release -- certify {} (reports/{name}/report.md)",
                path.display()
            )),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn scenarios_meant_to_fail_do_fail() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/failing");
    let paths = scenarios(&dir);
    assert!(!paths.is_empty());
    for path in paths {
        assert_eq!(
            verdict(&path),
            Verdict::Counterexample,
            "{}",
            path.display()
        );
    }
}
