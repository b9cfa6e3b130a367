//! Bad input, second pass (issue 19): bounded reads, negative numbers as option values,
//! validation before any work or write, names that would be paths, starts outside the
//! workspace or in an obstacle, bounded work, and messages in the user's words. Each test
//! is a case the bad-input campaign found.

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use super::{FAILING, TABLETOP, code, hclbf, scenario_file, text};

/// A small scenario (10 x 10 cells, one obstacle), quick to solve.
pub const SMALL: &str = r#"name = "small"
[workspace]
x = [0.0, 1.0]
y = [0.0, 1.0]
cell = 0.1
[spec]
formula = "F[0,10](x >= 0.7 & x <= 0.9 & y >= 0.7 & y <= 0.9) & G[0,10] !(x >= 0.4 & x <= 0.6 & y >= 0.4 & y <= 0.6)"
[[start]]
x = 0.15
y = 0.15
"#;

/// Runs the binary in `cwd` under an address-space limit of 1 GB (the campaign saw 8 GB
/// in 5 s on an endless input).
fn hclbf_limited(cwd: &Path, args: &[&str]) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 1000000 && exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_hclbf"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("sh runs")
}

fn hclbf_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hclbf"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("the binary runs")
}

/// Asserts exit 2 with every needle in the output, and no panic.
fn refused(o: &Output, needles: &[&str], what: &str) {
    let t = text(o);
    assert_eq!(code(o), 2, "{what}: {t}");
    for n in needles {
        assert!(t.contains(n), "{what}: `{n}` not in: {t}");
    }
    assert!(!t.contains("panicked"), "{what}: {t}");
}

/// Every entry of `dir`, recursively (the files a command left behind).
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.push(format!("{}/", p.display()));
            out.extend(files_in(&p));
        } else {
            out.push(p.display().to_string());
        }
    }
    out
}

#[test]
fn endless_and_oversized_inputs_are_refused_fast_with_bounded_memory() {
    let d = tempfile::tempdir().unwrap();
    let (_s, small) = scenario_file(SMALL);
    // A sparse regular file just over each limit: refused by its size, before reading.
    let big = d.path().join("big.toml");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(hclbf::io::MAX_SCENARIO_BYTES + 1)
        .unwrap();
    let big_csv = d.path().join("big.csv");
    std::fs::File::create(&big_csv)
        .unwrap()
        .set_len(hclbf::io::MAX_TRACE_BYTES + 1)
        .unwrap();
    let big_json = d.path().join("big.json");
    std::fs::File::create(&big_json)
        .unwrap()
        .set_len(hclbf::io::MAX_TRAJECTORY_BYTES + 1)
        .unwrap();
    let big_actor = d.path().join("big.safetensors");
    std::fs::File::create(&big_actor)
        .unwrap()
        .set_len(hclbf::io::MAX_ACTOR_BYTES + 1)
        .unwrap();
    let (b, c, j, a) = (
        big.to_str().unwrap(),
        big_csv.to_str().unwrap(),
        big_json.to_str().unwrap(),
        big_actor.to_str().unwrap(),
    );
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["audit", "/dev/zero"],
            "1 MiB, the limit for scenario files",
        ),
        (
            vec!["solve", "/dev/zero"],
            "1 MiB, the limit for scenario files",
        ),
        (
            vec!["robustness", "--formula", "x>0", "--trace", "/dev/zero"],
            "64 MiB, the limit for CSV trace files",
        ),
        (
            vec!["replay", "/dev/zero"],
            "64 MiB, the limit for trajectory",
        ),
        (
            vec!["replay", "/dev/zero", "--scenario", &small],
            "64 MiB, the limit for trajectory",
        ),
        (vec!["audit", b], "1 MiB, the limit for scenario files"),
        (
            vec!["robustness", "--formula", "x>0", "--trace", c],
            "the limit for CSV trace files",
        ),
        (
            vec!["replay", j, "--scenario", &small],
            "the limit for trajectory",
        ),
        (
            vec!["simulate", &small, "--policy-path", a, "--steps", "2"],
            "64 MiB, the limit for actor files",
        ),
    ];
    for (args, needle) in cases {
        let t = Instant::now();
        let o = hclbf_limited(d.path(), &args);
        refused(&o, &[needle], &format!("{args:?}"));
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "{args:?} took {:?}",
            t.elapsed()
        );
    }
}

#[test]
fn negative_numbers_are_option_values_that_reach_the_range_check() {
    let (_d, small) = scenario_file(SMALL);
    let s = small.as_str();
    // Every shipped example has negative coordinates.
    let o = hclbf(&["simulate", TABLETOP, "--start", "-0.3,-0.3", "--steps", "3"]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert!(text(&o).contains("from (-0.3, -0.3)"), "{}", text(&o));
    let (_t, trace) = super::trace_file("t.csv", "x\n0.1\n0.2\n");
    let trace = trace.to_str().unwrap();
    let cases: [(&[&str], &[&str]); 9] = [
        (
            &[
                "robustness",
                "--formula",
                "x>0",
                "--trace",
                trace,
                "--period",
                "-1",
            ],
            &["period -1", "positive"],
        ),
        (
            &["simulate", s, "--seed", "-1"],
            &["--seed", "-1 is below 0"],
        ),
        (
            &["certify", s, "--seed", "-1"],
            &["--seed", "-1 is below 0"],
        ),
        (
            &["certify", s, "--cases", "-1"],
            &["--cases", "-1 is below 0"],
        ),
        (
            &["simulate", s, "--steps", "-1"],
            &["--steps", "-1 is below 1"],
        ),
        (&["simulate", s, "--dt", "-0.5"], &["--dt -0.5"]),
        (&["solve", s, "--at", "-1"], &["--at -1"]),
        (
            &["prove", s, "--level", "-0.5"],
            &["--level -0.5", "(0, 1)"],
        ),
        (
            &["audit", "--self-check", "--cases", "-1"],
            &["--cases", "-1 is below 1"],
        ),
    ];
    for (args, needles) in cases {
        refused(&hclbf(args), needles, &format!("{args:?}"));
    }
}

#[test]
fn certify_checks_every_place_before_any_work_or_write() {
    let d = tempfile::tempdir().unwrap();
    let cx = d.path().join("D");
    let file = d.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let (cx, f) = (cx.to_str().unwrap(), file.to_str().unwrap());
    let under_file = format!("{f}/r");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        // The campaign's case: the whole certification ran, wrote a counterexample into D,
        // then failed on --out.
        (
            vec![
                "certify",
                FAILING,
                "--out",
                "/proc/r",
                "--counterexamples",
                cx,
            ],
            "--out /proc/r",
        ),
        (
            vec![
                "certify",
                FAILING,
                "--out",
                &under_file,
                "--counterexamples",
                cx,
            ],
            "is a file, not a folder",
        ),
        (
            vec!["certify", FAILING, "--counterexamples", f],
            "--counterexamples",
        ),
        (
            vec![
                "certify",
                TABLETOP,
                "--evidence",
                "/nonexistent",
                "--out",
                cx,
            ],
            "--evidence /nonexistent: no such folder",
        ),
        (
            vec!["certify", TABLETOP, "--evidence", f, "--out", cx],
            "--evidence",
        ),
    ];
    for (args, needle) in cases {
        let t = Instant::now();
        let o = hclbf_in(d.path(), &args);
        refused(&o, &[needle], &format!("{args:?}"));
        // Refused before the solve and the runs (certify takes seconds).
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "{args:?}: {:?}",
            t.elapsed()
        );
        assert_eq!(files_in(d.path()), vec![f.to_owned()], "{args:?}");
    }
    // Zero runs or steps would report success having checked nothing.
    for (args, needle) in [
        (vec!["simulate", TABLETOP, "--steps", "0"], "0 is below 1"),
        (
            vec!["prove", TABLETOP, "--max-dt", "--max-runs", "0"],
            "0 is below 1",
        ),
    ] {
        refused(&hclbf(&args), &[needle], &format!("{args:?}"));
    }
    // Every command's output file is checked before any work: nothing else is written.
    let (_s, small) = scenario_file(SMALL);
    let cx_out = format!("{under_file}/cx.json");
    for args in [
        vec!["simulate", &small, "--out", &under_file],
        vec!["solve", &small, "--out", &under_file],
        vec!["plot", &small, "--out", "/proc/x/f.png"],
        vec!["prove", &small, "--counterexample", &cx_out],
        vec!["prove", &small, "--picture", "/proc/x/p.svg"],
    ] {
        let o = hclbf_in(d.path(), &args);
        refused(&o, &[args[2]], &format!("{args:?}"));
        assert_eq!(files_in(d.path()), vec![f.to_owned()], "{args:?}");
    }
}

#[test]
fn scenario_names_are_checked_before_they_become_file_names() {
    let long = "a".repeat(65);
    for name in [
        "..",
        ".",
        "a/b",
        "../up",
        "",
        ".hidden",
        "-x",
        "a b",
        long.as_str(),
    ] {
        let d = tempfile::tempdir().unwrap();
        let body = SMALL.replace("name = \"small\"", &format!("name = \"{name}\""));
        let path = d.path().join("s.toml");
        std::fs::write(&path, &body).unwrap();
        let o = hclbf_in(d.path(), &["certify", "s.toml", "--cases", "0"]);
        refused(&o, &["`name`", "64 letters"], name);
        assert_eq!(
            files_in(d.path()),
            vec![path.display().to_string()],
            "{name}"
        );
    }
    for name in [
        "a",
        "tabletop",
        "v1.2",
        "_x",
        "A-b_c.9",
        "a".repeat(64).as_str(),
    ] {
        let body = SMALL.replace("name = \"small\"", &format!("name = \"{name}\""));
        let (_d, s) = scenario_file(&body);
        let o = hclbf(&["audit", &s]);
        assert_eq!(code(&o), 0, "{name}: {}", text(&o));
    }
}

#[test]
fn starts_outside_or_in_an_obstacle_are_input_errors_in_every_command() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o.png");
    let out = out.to_str().unwrap();
    for (start, needle) in [
        (
            "x = 5.0\ny = 5.0",
            "start[1] = (5, 5) lies outside the workspace [0, 1] x [0, 1]",
        ),
        (
            "x = 1.0\ny = 0.5",
            "start[1] = (1, 0.5) lies outside the workspace",
        ),
        (
            "x = 0.5\ny = 0.5",
            "start[1] = (0.5, 0.5) lies in the cell [0.4, 0.5] x [0.4, 0.5]",
        ),
        // On the obstacle's border: the closed square counts, as for the checker.
        ("x = 0.4\ny = 0.45", "unsafe at t = 0"),
    ] {
        let body = format!("{SMALL}[[start]]\n{start}\n");
        let (_s, s) = scenario_file(&body);
        for args in [
            vec!["audit", &s],
            vec!["solve", &s],
            vec!["plot", &s, "--out", out],
            vec!["simulate", &s],
            vec!["prove", &s],
            vec!["certify", &s, "--out", d.path().to_str().unwrap()],
        ] {
            refused(&hclbf_in(d.path(), &args), &[needle], &format!("{args:?}"));
        }
    }
    assert!(files_in(d.path()).is_empty());
    let (_s, s) = scenario_file(SMALL);
    for (start, needle) in [
        ("5,5", "--start = (5, 5) lies outside the workspace"),
        ("0.5,0.5", "--start = (0.5, 0.5) lies in the cell"),
    ] {
        refused(
            &hclbf(&["simulate", &s, "--start", start]),
            &[needle],
            start,
        );
    }
    // A start one cell from the obstacle is fine (the cell touching it is unsafe: the
    // compilation errs toward unsafe, and the checker judges by those cells).
    let o = hclbf(&["simulate", &s, "--start", "0.25,0.5", "--steps", "2"]);
    assert_eq!(code(&o), 0, "{}", text(&o));
}

#[test]
fn work_is_bounded_and_numbers_in_messages_are_short() {
    // `level = 1e-300` made `prove` examine 9 million boxes and print c in 300 digits.
    let body = format!("{SMALL}[filter]\nlevel = 1e-300\n");
    let (_s, s) = scenario_file(&body);
    for cmd in ["prove", "solve", "simulate"] {
        let t = Instant::now();
        let o = hclbf(&[cmd, &s]);
        refused(&o, &["filter.level", "= 1e-300", "at least 1e-6"], cmd);
        assert!(!text(&o).contains("00000000"), "{}", text(&o));
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "{cmd}: {:?}",
            t.elapsed()
        );
    }
    let (_t, small) = scenario_file(SMALL);
    let o = hclbf(&["prove", &small, "--level", "1e-300"]);
    refused(&o, &["--level 1e-300", "at least 1e-6"], "--level");
    // More starts than the limit, more cases than the limit.
    let many: String = (0..=hclbf::scenario::MAX_STARTS)
        .map(|_| "[[start]]\nx = 0.15\ny = 0.15\n")
        .collect();
    let (_m, m) = scenario_file(&format!("{SMALL}{many}"));
    refused(
        &hclbf(&["audit", &m]),
        &["`start`", "limit of 1000"],
        "starts",
    );
    refused(
        &hclbf(&["certify", &small, "--cases", "1000000"]),
        &["--cases", "1000000 is above 10000"],
        "--cases",
    );
    // An automaton of more phases than the limit: refused before any solve.
    let boxes: String = (0..200)
        .map(|k| {
            let t = f64::from(k) * 0.5;
            format!(
                " & G[{t},{}] !(x >= 0.4 & x <= 0.5 & y >= 0.4 & y <= 0.5)",
                t + 0.25
            )
        })
        .collect();
    let body = SMALL.replace(
        "formula = \"F[0,10](x >= 0.7 & x <= 0.9 & y >= 0.7 & y <= 0.9)",
        &format!("formula = \"F[0,200](x >= 0.7 & x <= 0.9 & y >= 0.7 & y <= 0.9){boxes}"),
    );
    assert_ne!(body, SMALL);
    let (_p, p) = scenario_file(&body);
    for cmd in ["audit", "certify", "solve"] {
        let t = Instant::now();
        refused(
            &hclbf(&[cmd, &p]),
            &["distinct phases", "the limit is 256 phases"],
            cmd,
        );
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "{cmd}: {:?}",
            t.elapsed()
        );
    }
}

#[test]
fn messages_speak_to_a_command_line_user() {
    // A goal box entirely outside the workspace: not "a finer workspace.cell".
    let body = SMALL.replace("x >= 0.7 & x <= 0.9", "x >= 2.7 & x <= 2.9");
    let (_s, s) = scenario_file(&body);
    let o = hclbf(&["solve", &s]);
    refused(
        &o,
        &[
            "lies outside the workspace [0, 1] x [0, 1]",
            "move the goal box",
        ],
        "goal outside",
    );
    assert!(!text(&o).contains("finer"), "{}", text(&o));
    // A tiny control period: not "inf control steps".
    let body = format!("{SMALL}[filter]\ndt = 5e-324\n");
    let (_d, s) = scenario_file(&body);
    let o = hclbf(&["simulate", &s]);
    refused(&o, &["control steps", "5e-324"], "dt");
    assert!(!text(&o).contains("inf control"), "{}", text(&o));
    // A learned counterexample without its actor: no Rust API hint.
    let cx = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../counterexamples/goal_paper_unsafe.json"
    ))
    .unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&cx).unwrap();
    v["policy"] = "learned".into();
    v.as_object_mut().unwrap().remove("actor");
    let (_c, c) = super::trace_file("cx.json", &v.to_string());
    let o = hclbf(&["replay", c.to_str().unwrap()]);
    refused(&o, &["learned policy", "actor"], "learned");
    assert!(!text(&o).contains("hclbf::"), "{}", text(&o));
}

#[test]
fn files_that_do_not_belong_together_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let pcx = d.path().join("pcx.json");
    let pcx = pcx.to_str().unwrap();
    let o = hclbf(&["prove", FAILING, "--counterexample", pcx]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    // Its own scenario: the violation is reproduced.
    let o = hclbf(&["replay", pcx]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    // Another scenario said "the step is now safe", exit 0.
    refused(
        &hclbf(&["replay", pcx, "--scenario", TABLETOP]),
        &["made with a scenario of hash", "tabletop.toml has hash"],
        "prover counterexample",
    );
    // A closed-loop counterexample carries its scenario: --scenario was silently ignored.
    let cx = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../counterexamples/goal_paper_unsafe.json"
    );
    refused(
        &hclbf(&["replay", cx, "--scenario", TABLETOP]),
        &["carries its scenario inline", "drop --scenario"],
        "counterexample",
    );
}
