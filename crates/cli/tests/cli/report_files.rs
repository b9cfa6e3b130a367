//! What a report folder holds and says: a failing certification writes its counterexamples
//! into the report folder and nowhere else (not into the repository's `counterexamples/`),
//! and every key of `report.json` is documented in docs/REPORT.md.

use std::collections::BTreeSet;
use std::process::Command;

use super::{FAILING, ROOT, TABLETOP, code, listing, text};

#[test]
fn a_failing_certification_writes_only_into_its_report_folder() {
    let repo_cx = std::path::Path::new(ROOT).join("counterexamples");
    let before = listing(&repo_cx);
    let cwd = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_hclbf"))
        .args(["certify", FAILING, "--cases", "2", "--out", "report"])
        .current_dir(cwd.path())
        .output()
        .unwrap();
    assert_eq!(code(&o), 1, "{}", text(&o));
    assert_eq!(listing(cwd.path()), ["report"], "{}", text(&o));
    let files = listing(&cwd.path().join("report/counterexamples"));
    assert!(!files.is_empty(), "{}", text(&o));
    assert_eq!(
        listing(&repo_cx),
        before,
        "the repository's counterexamples/ changed"
    );
    // The report names each file by its place in the folder and shows its replay.
    let md = std::fs::read_to_string(cwd.path().join("report/report.md")).unwrap();
    for name in &files {
        let replay = format!("hclbf replay report/counterexamples/{name}");
        assert!(md.contains(&replay), "report.md lacks `{replay}`");
        let r = Command::new(env!("CARGO_BIN_EXE_hclbf"))
            .args(["replay", &format!("report/counterexamples/{name}")])
            .current_dir(cwd.path())
            .output()
            .unwrap();
        assert_eq!(code(&r), 1, "{}", text(&r));
    }
    // The summary at the top says it too.
    let head: String = md.lines().take(4).collect::<Vec<_>>().join("\n");
    assert!(head.contains("**Verdict: counterexample**"), "{head}");
}

/// Every identifier inside a code span of the text.
fn documented(md: &str) -> BTreeSet<String> {
    md.split('`')
        .skip(1)
        .step_by(2)
        .flat_map(|span| {
            span.split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .filter(|w| !w.is_empty())
                .map(str::to_owned)
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The keys of an object and of the objects under it (an array's first element stands for
/// all), with their path.
fn keys(v: &serde_json::Value, path: &str, out: &mut Vec<(String, String)>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                out.push((format!("{path}{k}"), k.clone()));
                // The prover's counterexample and the learned actor are documented as whole
                // records in docs/PROVE.md and docs/POLICY.md.
                if k != "counterexample" && k != "learned" {
                    keys(x, &format!("{path}{k}."), out);
                }
            }
        }
        serde_json::Value::Array(a) => {
            if let Some(x) = a.first() {
                keys(x, path, out);
            }
        }
        _ => {}
    }
}

#[test]
fn every_report_json_key_is_documented() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("r");
    let episodes = format!("{ROOT}/tests/robosuite/episodes");
    let o = super::hclbf(&[
        "certify",
        TABLETOP,
        "--cases",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--evidence",
        &episodes,
    ]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let doc = documented(&std::fs::read_to_string(format!("{ROOT}/docs/REPORT.md")).unwrap());
    let mut all = Vec::new();
    keys(&json, "", &mut all);
    assert!(all.len() > 60, "{} keys", all.len());
    let missing: Vec<&String> = all
        .iter()
        .filter(|(_, k)| !doc.contains(k))
        .map(|(p, _)| p)
        .collect();
    assert!(missing.is_empty(), "not in docs/REPORT.md: {missing:?}");
    // The summary repeats the verdict and links both pictures, which are in the folder.
    assert_eq!(json["summary"]["verdict"], json["verdict"]);
    for p in ["field", "trajectories"] {
        let f = json["summary"]["pictures"][p].as_str().unwrap();
        assert!(out.join(f).is_file(), "{f}");
    }
}
