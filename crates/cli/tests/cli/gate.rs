//! `hclbf gate`: a line per scenario, the summary, report folders, JUnit XML checked
//! against the JUnit schema, exit codes, and arguments refused before any work.
//!
//! The schema check: the JUnit XML schema most CI systems follow (the Ant/Jenkins
//! `JUnit.xsd`) has no validator crate light enough to add, so the document is parsed with
//! `roxmltree` and checked against that schema's rules by hand: the elements it allows
//! and their order (`testsuites` ⊃ `testsuite` ⊃ `properties`, `testcase`*, `system-out`,
//! `system-err`; `testcase` ⊃ at most one `failure` or `error`), every required
//! attribute, no undeclared attribute, and the attribute types (`xs:int`, `xs:decimal`,
//! the timestamp pattern without a zone, non-empty tokens).

use std::collections::BTreeMap;
use std::path::Path;

use super::{ROOT, code, hclbf, text};

/// The attributes the schema declares for an element: (name, required, type).
fn declared(element: &str) -> &'static [(&'static str, bool, &'static str)] {
    match element {
        "testsuites" => &[],
        "testsuite" => &[
            ("name", true, "token"),
            ("package", true, "token"),
            ("id", true, "int"),
            ("timestamp", true, "timestamp"),
            ("hostname", true, "token"),
            ("tests", true, "int"),
            ("failures", true, "int"),
            ("errors", true, "int"),
            ("time", true, "decimal"),
        ],
        "property" => &[("name", true, "token"), ("value", true, "string")],
        "testcase" => &[
            ("name", true, "token"),
            ("classname", true, "token"),
            ("time", true, "decimal"),
        ],
        "failure" | "error" => &[("message", false, "string"), ("type", true, "token")],
        "properties" | "system-out" | "system-err" => &[],
        other => panic!("element <{other}> is not in the JUnit schema"),
    }
}

fn check_type(element: &str, attr: &str, ty: &str, v: &str) {
    let ok = match ty {
        "int" => v.parse::<i32>().is_ok(),
        "decimal" => {
            !v.is_empty()
                && v.chars().all(|c| c.is_ascii_digit() || c == '.')
                && v.matches('.').count() <= 1
        }
        "timestamp" => {
            let b = v.as_bytes();
            b.len() == 19
                && b.iter().enumerate().all(|(i, &c)| match i {
                    4 | 7 => c == b'-',
                    10 => c == b'T',
                    13 | 16 => c == b':',
                    _ => c.is_ascii_digit(),
                })
        }
        "token" => !v.is_empty() && v.trim() == v && !v.contains("  ") && !v.contains('\n'),
        _ => true,
    };
    assert!(ok, "<{element} {attr}=\"{v}\">: not an {ty}");
}

fn check_attributes(n: roxmltree::Node) {
    let name = n.tag_name().name();
    let decl = declared(name);
    for a in n.attributes() {
        let Some(&(_, _, ty)) = decl.iter().find(|d| d.0 == a.name()) else {
            panic!("<{name}> has the undeclared attribute `{}`", a.name());
        };
        check_type(name, a.name(), ty, a.value());
    }
    for &(attr, required, _) in decl {
        assert!(
            !required || n.attribute(attr).is_some(),
            "<{name}> lacks the required attribute `{attr}`"
        );
    }
}

fn elements<'a>(n: roxmltree::Node<'a, 'a>) -> Vec<roxmltree::Node<'a, 'a>> {
    n.children().filter(|c| c.is_element()).collect()
}

/// Checks `xml` against the schema's rules and returns, per testsuite name, its
/// testcases: (name, `failure`/`error`/`ok`, type, body); the first suite of a name.
fn validate(xml: &str) -> BTreeMap<String, Vec<(String, String, String, String)>> {
    let doc = roxmltree::Document::parse(xml).expect("well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "testsuites");
    check_attributes(root);
    let mut out = BTreeMap::new();
    for suite in elements(root) {
        assert_eq!(suite.tag_name().name(), "testsuite");
        check_attributes(suite);
        let kids = elements(suite);
        let names: Vec<&str> = kids.iter().map(|k| k.tag_name().name()).collect();
        assert!(names.len() >= 3, "{names:?}");
        assert_eq!(names[0], "properties", "{names:?}");
        assert_eq!(&names[names.len() - 2..], ["system-out", "system-err"]);
        for p in elements(kids[0]) {
            assert_eq!(p.tag_name().name(), "property");
            check_attributes(p);
        }
        let mut cases = Vec::new();
        let (mut failures, mut errors) = (0, 0);
        for case in &kids[1..kids.len() - 2] {
            assert_eq!(case.tag_name().name(), "testcase", "{names:?}");
            check_attributes(*case);
            let inner = elements(*case);
            assert!(
                inner.len() <= 1,
                "a testcase has one failure or error at most"
            );
            let (kind, ty, body) = match inner.first() {
                None => ("ok".to_owned(), String::new(), String::new()),
                Some(f) => {
                    check_attributes(*f);
                    let kind = f.tag_name().name().to_owned();
                    if kind == "failure" {
                        failures += 1;
                    } else {
                        errors += 1;
                    }
                    (
                        kind,
                        f.attribute("type").unwrap().to_owned(),
                        f.text().unwrap_or("").to_owned(),
                    )
                }
            };
            cases.push((case.attribute("name").unwrap().to_owned(), kind, ty, body));
        }
        let count = |a: &str| suite.attribute(a).unwrap().parse::<usize>().unwrap();
        assert_eq!(count("tests"), cases.len());
        assert_eq!(count("failures"), failures);
        assert_eq!(count("errors"), errors);
        // The first suite of a name (a duplicate scenario name is a later error suite).
        out.entry(suite.attribute("name").unwrap().to_owned())
            .or_insert(cases);
    }
    out
}

const CHECKS: [&str; 7] = [
    "field",
    "closed-loop-safety",
    "phase-changes",
    "judge",
    "goal-reaching",
    "filter-feasibility",
    "prover",
];

#[test]
fn gate_over_the_examples_writes_reports_and_valid_junit() {
    let tmp = tempfile::tempdir().unwrap();
    // A folder of bad scenarios: a malformed file and one with the name of a shipped
    // scenario (its report folder would collide); each is an error testcase.
    let extra = tmp.path().join("extra");
    std::fs::create_dir(&extra).unwrap();
    std::fs::write(extra.join("broken.toml"), "name = \"broken\"\n[workspace\n").unwrap();
    let tabletop = std::fs::read_to_string(Path::new(ROOT).join("examples/tabletop.toml")).unwrap();
    std::fs::write(extra.join("again.toml"), &tabletop).unwrap();
    let out = tmp.path().join("reports");
    let junit = tmp.path().join("ci/junit.xml");
    let examples = format!("{ROOT}/examples");
    let failing = format!("{ROOT}/examples/failing");
    let o = hclbf(&[
        "gate",
        &examples,
        &failing,
        extra.to_str().unwrap(),
        "--cases",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--junit",
        junit.to_str().unwrap(),
    ]);
    let t = text(&o);
    assert_eq!(code(&o), 1, "{t}");
    // A line per scenario, then the summary.
    for (verdict, name) in [
        ("certified", "tabletop"),
        ("certified", "maze"),
        ("counterexample", "paper_thin_wall"),
        ("counterexample", "appear_too_late"),
        ("error", "broken"),
        ("error", "tabletop"),
    ] {
        assert!(
            t.lines()
                .any(|l| l.starts_with(verdict) && l.contains(&format!(" {name} ("))),
            "no `{verdict} {name}` line:\n{t}"
        );
    }
    assert!(
        t.contains(
            "16 scenarios: 11 certified, 0 inconclusive, 3 counterexample, 2 error; the gate fails"
        ),
        "{t}"
    );
    // A report folder per certified scenario.
    for name in ["tabletop", "maze", "paper_thin_wall"] {
        for f in ["report.md", "report.json", "field.png", "trajectories.png"] {
            assert!(out.join(name).join(f).is_file(), "{name}/{f}");
        }
    }
    let cx: Vec<_> = std::fs::read_dir(out.join("paper_thin_wall/counterexamples"))
        .unwrap()
        .collect();
    assert!(!cx.is_empty());

    let xml = std::fs::read_to_string(&junit).unwrap();
    let suites = validate(&xml);
    let mut shipped: Vec<String> = std::fs::read_dir(&examples)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    shipped.sort();
    assert!(shipped.len() >= 6);
    // Every shipped scenario: one passing testcase per check.
    for name in &shipped {
        let cases = &suites[name];
        let names: Vec<&str> = cases.iter().map(|c| c.0.as_str()).collect();
        assert_eq!(names, CHECKS, "{name}");
        assert!(cases.iter().all(|c| c.1 == "ok"), "{name}: {cases:?}");
    }
    // The sequence whose deadline is too short for the speed bound: refused by the
    // goal-reaching check, which names the deadline no run can meet.
    let soon = &suites["place_too_soon"];
    let goal = &soon[CHECKS.iter().position(|c| *c == "goal-reaching").unwrap()];
    assert_eq!(
        (goal.1.as_str(), goal.2.as_str()),
        ("failure", "counterexample")
    );
    assert!(goal.3.contains("no run can meet"), "{}", goal.3);
    // The scenarios meant to fail: the safety check fails as a counterexample, with the
    // figures and a replay command.
    for name in ["paper_thin_wall", "appear_too_late"] {
        let cases = &suites[name];
        let names: Vec<&str> = cases.iter().map(|c| c.0.as_str()).collect();
        assert_eq!(names, CHECKS, "{name}");
        let safety = &cases[CHECKS
            .iter()
            .position(|c| *c == "closed-loop-safety")
            .unwrap()];
        assert_eq!(
            (safety.1.as_str(), safety.2.as_str()),
            ("failure", "counterexample"),
            "{name}"
        );
        assert!(
            safety.3.contains("runs with an unsafe entry"),
            "{}",
            safety.3
        );
        assert!(
            safety.3.contains("replay: hclbf replay ") && safety.3.contains("counterexamples/"),
            "{}",
            safety.3
        );
        // By name, not position: the list of checks grows (the judge came after these).
        let case = |check: &str| {
            let i = CHECKS
                .iter()
                .position(|c| *c == check)
                .expect("a known check");
            &cases[i]
        };
        assert_eq!(
            case("judge").1,
            "failure",
            "{name}: the judge, by the formula's boxes, finds the entries too"
        );
        assert_eq!(case("prover").1, "failure", "{name}: the prover refutes it");
        assert_eq!(
            case("filter-feasibility").1,
            "ok",
            "{name}: feasibility is reported, not judged"
        );
    }
    // The bad scenarios: one error testcase each, naming the file.
    let broken = &suites["broken"];
    assert_eq!(broken.len(), 1);
    assert_eq!(
        (broken[0].1.as_str(), broken[0].2.as_str()),
        ("error", "input-error")
    );
    assert!(broken[0].3.contains("broken.toml"), "{}", broken[0].3);
    // The duplicate is a second suite named `tabletop`, an error.
    assert_eq!(xml.matches("<testsuite name=\"tabletop\"").count(), 2);
    assert!(xml.contains("share the report folder"), "{xml}");
    let failing_files = std::fs::read_dir(&failing)
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension() == Some("toml".as_ref()))
        .count();
    // The shipped and the failing scenarios, and `broken` (the duplicate `tabletop` shares
    // its suite name with the shipped one).
    assert_eq!(suites.len(), shipped.len() + failing_files + 1);
    assert_eq!(xml.matches("<error ").count(), 2, "{xml}");
}

#[test]
fn a_certified_folder_passes_the_gate() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("mine");
    std::fs::create_dir(&dir).unwrap();
    std::fs::copy(
        Path::new(ROOT).join("examples/appear_and_leave.toml"),
        dir.join("appear_and_leave.toml"),
    )
    .unwrap();
    let out = tmp.path().join("out");
    let o = hclbf(&[
        "gate",
        dir.to_str().unwrap(),
        "--cases",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert!(text(&o).contains("1 scenario: 1 certified"), "{}", text(&o));
    assert!(out.join("appear_and_leave/report.md").is_file());
}

#[test]
fn gate_arguments_are_refused_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let file = tmp.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let out = tmp.path().join("out");
    let examples = format!("{ROOT}/examples");
    let cases: [(Vec<String>, &str); 5] = [
        (
            vec![tmp.path().join("nope").display().to_string()],
            "no such folder",
        ),
        (vec![file.display().to_string()], "is a file, not a folder"),
        (vec![empty.display().to_string()], "no scenario file"),
        (
            vec![
                examples.clone(),
                "--junit".into(),
                file.join("j.xml").display().to_string(),
            ],
            "--junit",
        ),
        (
            vec![
                examples,
                "--out".into(),
                file.join("r").display().to_string(),
            ],
            "is a file, not a folder",
        ),
    ];
    for (args, says) in cases {
        let mut a = vec!["gate".to_owned()];
        a.extend(args);
        if !a.iter().any(|x| x == "--out") {
            a.extend(["--out".to_owned(), out.display().to_string()]);
        }
        let argv: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = hclbf(&argv);
        assert_eq!(code(&o), 2, "{argv:?}: {}", text(&o));
        assert!(text(&o).contains(says), "{argv:?}: {}", text(&o));
        assert!(
            !text(&o).contains("certified"),
            "{argv:?}: work was done: {}",
            text(&o)
        );
        assert!(!out.exists(), "{argv:?}: wrote {}", out.display());
    }
}
