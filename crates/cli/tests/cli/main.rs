//! The `hclbf` binary end to end: outputs, exit codes (0 ok, 1 problem, 2 input error), and
//! error messages that name the place.

mod bad_input;
mod fuzz;
mod gate;
mod prove;
mod report_files;
mod train_policy;
mod words;

use std::path::PathBuf;
use std::process::{Command, Output};

/// The repository root (this crate is `crates/cli`).
const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn hclbf(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hclbf"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn code(o: &Output) -> i32 {
    o.status.code().expect("exited normally")
}

fn text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr)
}

fn trace_file(name: &str, body: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, body).unwrap();
    (dir, path)
}

const TRACE: &str = "time,x,y\n0,0.1,0\n0.5,0.3,1\n1.0,0.6,2\n1.5,0.2,3\n";

#[test]
fn robustness_verdict_and_exit_code() {
    let (_d, t) = trace_file("t.csv", TRACE);
    let t = t.to_str().unwrap();
    let ok = hclbf(&["robustness", "--formula", "G[0,1](x >= 0.05)", "--trace", t]);
    assert_eq!(code(&ok), 0, "{}", text(&ok));
    assert!(text(&ok).contains("0.05") && text(&ok).contains("satisfied"));
    let bad = hclbf(&["robustness", "--formula", "G[0,1](x >= 0.2)", "--trace", t]);
    assert_eq!(code(&bad), 1, "{}", text(&bad));
    assert!(text(&bad).contains("violated"));
}

#[test]
fn robustness_json_every_index_with_infinities() {
    let (_d, t) = trace_file("t.csv", TRACE);
    // Past the end of the trace `eventually` has nothing to look at: -inf by convention.
    let o = hclbf(&[
        "robustness",
        "--formula",
        "F[1,1](x > 0)",
        "--trace",
        t.to_str().unwrap(),
        "--all",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
    let rho = v["robustness"].as_array().unwrap();
    assert_eq!(rho.len(), 4);
    assert_eq!(rho[0].as_f64(), Some(0.6));
    assert_eq!(rho[2], serde_json::Value::from("-inf"));
    assert_eq!(rho[3], serde_json::Value::from("-inf"));
    assert_eq!(v["satisfied"][0], serde_json::Value::Bool(true));
    assert_eq!(v["satisfied"][3], serde_json::Value::Bool(false));
}

#[test]
fn robustness_input_errors_exit_2_and_say_where() {
    let (_d, t) = trace_file("t.csv", TRACE);
    let t = t.to_str().unwrap();
    let period_message = format!("{t}: --period -1 is not a positive");
    let cases: [(&[&str], &str); 5] = [
        (
            &[
                "robustness",
                "--formula",
                "x > 0",
                "--trace",
                t,
                "--period",
                "-1",
            ],
            &period_message,
        ),
        (
            &[
                "robustness",
                "--formula",
                "G[0,1](x > 0) &&& y",
                "--trace",
                t,
            ],
            "column 17",
        ),
        (
            &["robustness", "--formula", "G[0,1](z > 0)", "--trace", t],
            "`z`",
        ),
        (
            &["robustness", "--formula", "G[0,0.3](x > 0)", "--trace", t],
            "0.3",
        ),
        (
            &[
                "robustness",
                "--formula",
                "x > 0",
                "--trace",
                "/nonexistent.csv",
            ],
            "/nonexistent.csv",
        ),
    ];
    for (args, needle) in cases {
        let o = hclbf(args);
        assert_eq!(code(&o), 2, "{args:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{args:?}: {}", text(&o));
        assert!(!text(&o).contains("panicked"), "{}", text(&o));
    }
    let (_d2, gap) = trace_file("gap.csv", "time,x\n0,1\n1,2\n3,4\n");
    let o = hclbf(&[
        "robustness",
        "--formula",
        "x > 0",
        "--trace",
        gap.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 2);
    assert!(text(&o).contains("gap.csv:4") && text(&o).contains("uniformly"));
}

#[test]
fn help_documents_exit_codes() {
    let o = hclbf(&["--help"]);
    assert_eq!(code(&o), 0);
    assert!(text(&o).contains("Exit codes"));
    let o = hclbf(&["robustness"]);
    assert_eq!(code(&o), 2, "missing arguments are usage errors");
}

const TABLETOP: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/tabletop.toml");

fn scenario_file(body: &str) -> (tempfile::TempDir, String) {
    let (d, p) = trace_file("s.toml", body);
    (d, p.to_str().unwrap().to_owned())
}

#[test]
fn audit_formula_outside_the_fragment_points_at_the_subformula() {
    let o = hclbf(&[
        "audit",
        "--formula",
        "G[0,5] !(x > 1 | y < 2) & F[0,3](z < 1)",
    ]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("outside"), "{t}");
    assert!(t.contains("^^^"), "a caret line under the span: {t}");
    assert!(t.contains("`z`"), "{t}");
    // The disjunctive keep-out is rewritten, not reported: only `z` is outside.
    assert!(!t.contains("disjunction under"), "{t}");
    let r = hclbf(&[
        "audit",
        "--formula",
        "G[0,5] !(x > 1 | y < 2) & F[0,3](x < 1)",
        "--json",
    ]);
    assert_eq!(code(&r), 0, "{}", text(&r));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["fragment"], "paper");
    assert_eq!(
        v["rewritten"],
        "(always[0,5] (x <= 1 and y >= 2)) and (eventually[0,3] x < 1)"
    );
    let t = text(&hclbf(&[
        "audit",
        "--formula",
        "G[0,30]((x > 0 & x < 1) -> G[0,5] y > 1) & F[0,3](x < 1)",
    ]));
    assert!(
        t.contains("nearest formula inside the fragments (stronger"),
        "{t}"
    );
    let ok = hclbf(&["audit", "--formula", "F[0,3](x > 0 & y < 1)", "--json"]);
    assert_eq!(code(&ok), 0);
    let v: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    assert_eq!(v["fragment"], "paper");
}

#[test]
fn audit_scenario_reports_phases_and_findings() {
    let o = hclbf(&["audit", TABLETOP, "--json"]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "fragment",
        "stall_cells",
        "unreachable_free_cells",
        "findings",
        "phases",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    assert_eq!(v["stall_cells"], 0);
    // A start inside an obstacle at t = 0 is an input error, exit 2, as in every command
    // (bad_input.rs).
    let body = std::fs::read_to_string(TABLETOP).unwrap() + "\n[[start]]\nx = 0.0\ny = 0.0\n";
    let (_d, s) = scenario_file(&body);
    let o = hclbf(&["audit", &s]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    let name = format!("start[{}] = (0, 0)", body.matches("[[start]]").count() - 1);
    assert!(
        text(&o).contains(&name) && text(&o).contains("unsafe at t = 0"),
        "{}",
        text(&o)
    );
}

#[test]
fn solve_writes_json_and_npy() {
    let d = tempfile::tempdir().unwrap();
    let json_out = d.path().join("f.json");
    let o = hclbf(&["solve", TABLETOP, "--out", json_out.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_out).unwrap()).unwrap();
    assert_eq!((v["nx"].as_u64(), v["ny"].as_u64()), (Some(80), Some(80)));
    assert_eq!(v["kinds"].as_array().unwrap().len(), 6400);
    assert_eq!(v["v"].as_array().unwrap().len(), 6400);
    assert!(v["representation"].as_str().unwrap().contains("log_w"));
    let npy = |out: &std::path::Path| {
        hclbf(&[
            "solve",
            TABLETOP,
            "--format",
            "npy",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let o = npy(&d.path().join("f.npy"));
    assert_eq!(code(&o), 0, "{}", text(&o));
    for f in ["f.npy", "f.log_w.npy", "f.kinds.npy"] {
        let b = std::fs::read(d.path().join(f)).unwrap();
        assert_eq!(&b[..6], b"\x93NUMPY", "{f}");
    }
    // Only the last extension is replaced.
    let o = npy(&d.path().join("run.v2.npy"));
    assert_eq!(code(&o), 0, "{}", text(&o));
    for f in ["run.v2.npy", "run.v2.log_w.npy", "run.v2.kinds.npy"] {
        assert!(d.path().join(f).is_file(), "{f}");
    }
    // The three arrays are one set: when one cannot be written, none is.
    std::fs::create_dir(d.path().join("g.log_w.npy")).unwrap();
    let g = d.path().join("g.npy");
    let o = npy(&g);
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(text(&o).contains("g.log_w.npy"), "{}", text(&o));
    assert!(!g.exists() && !d.path().join("g.kinds.npy").exists());
}

#[test]
fn plot_writes_png_and_svg() {
    let d = tempfile::tempdir().unwrap();
    for ext in ["png", "svg"] {
        let out = d.path().join(format!("f.{ext}"));
        let o = hclbf(&[
            "plot",
            TABLETOP,
            "--out",
            out.to_str().unwrap(),
            "--size",
            "160",
        ]);
        assert_eq!(code(&o), 0, "{}", text(&o));
        let b = std::fs::read(&out).unwrap();
        if ext == "png" {
            assert_eq!(&b[1..4], b"PNG");
        } else {
            assert!(String::from_utf8(b).unwrap().contains("<svg"));
        }
    }
    let o = hclbf(&[
        "plot",
        TABLETOP,
        "--out",
        d.path().join("f.gif").to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 2);
}

#[test]
fn bad_scenarios_are_input_errors_naming_the_key() {
    let base = std::fs::read_to_string(TABLETOP).unwrap();
    let cases = [
        (
            base.replace("cell = 0.01", "cell = 0.01\ncolour = 1"),
            "colour",
        ),
        (base.replace("cell = 0.01", "cell = 0.0001"), "limit"),
        (
            base.replace("x = [-0.40, 0.40]", "x = [0.40, -0.40]"),
            "workspace.x",
        ),
        (base.replace("F[0,30]", "F[0,30] G"), "spec.formula"),
        (base.replace("y <= 0.30)", "y <= 0.30"), "spec.formula"),
        (
            base.replace("x >= 0.20 & x <= 0.30", "x >= 0.20 & x <= 0.205"),
            "goal",
        ),
        (
            base.replace("x >= 0.20 & x <= 0.30", "x >= 1 & x <= 0"),
            "the goal box is empty",
        ),
        (
            base.replace("x = [-0.40, 0.40]", "x = [-1e308, 1e308]"),
            "workspace.x",
        ),
        // A third bound is an error, not silently dropped.
        (
            base.replace("x = [-0.40, 0.40]", "x = [-0.40, 0.0, 0.40]"),
            "expected an array of 2 elements",
        ),
        (
            base.replace("cell = 0.01", "cells = [80, 80, 7]"),
            "expected an array of 2 elements",
        ),
        // A level at or below 0 would make every check of {V ≤ c} vacuous.
        (format!("{base}\n[filter]\nlevel = -1\n"), "filter.level"),
    ];
    for (body, needle) in cases {
        let (_d, s) = scenario_file(&body);
        for cmd in ["solve", "simulate"] {
            let o = hclbf(&[cmd, &s]);
            assert_eq!(code(&o), 2, "{cmd} {needle}: {}", text(&o));
            assert!(text(&o).contains(needle), "{cmd} {needle}: {}", text(&o));
            assert!(!text(&o).contains("panicked"), "{}", text(&o));
        }
    }
    // More control steps than the limit, from the horizon or asked for: an input error
    // before anything is allocated, not an abort.
    let (_d, s) = scenario_file(&base.replace("F[0,30]", "F[0,1e300]"));
    let (e, t) = scenario_file(&base);
    let rep = e.path().join("rep");
    let rep = rep.to_str().unwrap();
    for args in [
        vec!["simulate", s.as_str()],
        vec!["certify", s.as_str(), "--cases", "1", "--out", rep],
        vec!["simulate", t.as_str(), "--steps", "18446744073709551615"],
        vec!["simulate", t.as_str(), "--dt", "1e-300"],
    ] {
        let o = hclbf(&args);
        assert_eq!(code(&o), 2, "{args:?}: {}", text(&o));
        assert!(text(&o).contains("control steps"), "{args:?}: {}", text(&o));
    }
    assert!(!e.path().join("rep").exists());
    for level in ["-1", "0", "1.5", "nan"] {
        let o = hclbf(&["prove", TABLETOP, &format!("--level={level}")]);
        assert_eq!(code(&o), 2, "--level {level}: {}", text(&o));
        assert!(text(&o).contains("(0, 1)"), "--level {level}: {}", text(&o));
    }
}

/// The phase automaton's scenarios replay as they ran: the until's tray is free once its
/// goal is reached (the replay's checker releases it at the same sample as the loop), the
/// sequence's and the response's goals are reached again in the replay.
#[test]
fn automaton_scenarios_simulate_and_replay_alike() {
    let d = tempfile::tempdir().unwrap();
    for (name, start) in [
        ("keep_out_until", "0.3,0.3"),
        ("pick_then_place", "0.3,0.3"),
        ("respond", "-0.3,-0.3"),
        ("patrol", "0.3,0.3"),
    ] {
        let scenario = format!("{}/../../examples/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let out = d.path().join(format!("{name}.json"));
        let o = hclbf(&[
            "simulate",
            &scenario,
            "--policy",
            "goal",
            "--start",
            start,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code(&o), 0, "{name}: {}", text(&o));
        let r = hclbf(&[
            "replay",
            out.to_str().unwrap(),
            "--scenario",
            &scenario,
            "--json",
        ]);
        assert_eq!(code(&r), 0, "{name}: {}", text(&r));
        let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
        assert!(
            v["unsafe_entries"].as_array().unwrap().is_empty(),
            "{name}: {v}"
        );
        assert!(v["robustness"].as_f64().unwrap() >= 0.0, "{name}: {v}");
    }
}

#[test]
fn simulate_and_replay_agree_and_catch_unfiltered_entries() {
    let d = tempfile::tempdir().unwrap();
    let unf = d.path().join("none.json");
    let o = hclbf(&[
        "simulate",
        TABLETOP,
        "--filter",
        "none",
        "--out",
        unf.to_str().unwrap(),
    ]);
    assert_eq!(
        code(&o),
        1,
        "the blind goal policy hits the obstacle: {}",
        text(&o)
    );
    let r = hclbf(&[
        "replay",
        unf.to_str().unwrap(),
        "--scenario",
        TABLETOP,
        "--json",
    ]);
    assert_eq!(code(&r), 1, "{}", text(&r));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert!(!v["unsafe_entries"].as_array().unwrap().is_empty());
    let safe = d.path().join("barrier.json");
    let o = hclbf(&[
        "simulate",
        TABLETOP,
        "--filter",
        "barrier",
        "--start",
        "0.15,0.15",
        "--out",
        safe.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let r = hclbf(&["replay", safe.to_str().unwrap(), "--scenario", TABLETOP]);
    assert_eq!(code(&r), 0, "{}", text(&r));
    assert!(text(&r).contains("0 entries"), "{}", text(&r));
    // A corrupted file is an input error, not a panic.
    let bad = d.path().join("bad.json");
    std::fs::write(&bad, "{\"format\": \"hclbf-trajectory/1\", \"steps\": [").unwrap();
    let r = hclbf(&["replay", bad.to_str().unwrap(), "--scenario", TABLETOP]);
    assert_eq!(code(&r), 2, "{}", text(&r));
    assert!(text(&r).contains("bad.json"), "{}", text(&r));
}

const FAILING: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../examples/failing/paper_thin_wall.toml"
);

fn listing(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn certify_writes_replayable_counterexamples_once() {
    let repo_cx = std::path::Path::new(ROOT).join("counterexamples");
    let before = listing(&repo_cx);
    let dir = tempfile::tempdir().unwrap();
    let (out, cx) = (dir.path().join("report"), dir.path().join("cx"));
    let certify = |scenario: &str| {
        hclbf(&[
            "certify",
            scenario,
            "--cases",
            "2",
            "--out",
            out.to_str().unwrap(),
            "--counterexamples",
            cx.to_str().unwrap(),
        ])
    };
    let o = certify(FAILING);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let files = listing(&cx);
    assert!(!files.is_empty(), "{}", text(&o));
    // A re-run finds the same cases under the same names: nothing piles up.
    let o = certify(FAILING);
    assert_eq!(code(&o), 1);
    assert_eq!(listing(&cx), files);
    assert_eq!(
        listing(&out.join("counterexamples")),
        files,
        "copies in the report"
    );
    // The prover refutes the paper's filter on the thin wall too; its one-step counterexample
    // sits beside the report, and `hclbf replay` reproduces it.
    let prover_cx = out.join("prover_counterexample.json");
    assert!(prover_cx.exists(), "{}", text(&o));
    let r = hclbf(&["replay", prover_cx.to_str().unwrap()]);
    assert_eq!(code(&r), 1, "{}", text(&r));
    assert!(text(&r).contains("reproduced"), "{}", text(&r));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for name in &files {
        let path = cx.join(name);
        let replay = format!("hclbf replay {}", path.display());
        assert!(md.contains(&replay), "report.md shows `{replay}`");
        assert!(text(&o).contains(&replay));
        let r = hclbf(&["replay", path.to_str().unwrap()]);
        assert_eq!(code(&r), 1, "{}", text(&r));
        assert!(
            text(&r).contains("the same first violation as recorded"),
            "{}",
            text(&r)
        );
    }
    assert_eq!(
        json["counterexamples"].as_array().unwrap().len(),
        files.len()
    );
    // The same scenario with a sound filter, into the same folder: certified, and the
    // earlier run's counterexamples are gone from the report (a stale one beside a
    // "certified" report.md would contradict it); files not ours stay.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let fixed = std::fs::read_to_string(FAILING).unwrap().replace(
        "kind = \"paper\"\ndt = 2.0",
        "kind = \"barrier\"\ndt = 0.05",
    );
    let (_f, fixed) = scenario_file(&fixed);
    let o = certify(&fixed);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert!(!prover_cx.exists(), "{}", text(&o));
    assert!(listing(&out.join("counterexamples")).is_empty());
    assert!(out.join("notes.txt").exists());
    // Likewise `prove --counterexample`: a refuted run writes it, a proved run removes it.
    let pcx = dir.path().join("pcx.json");
    let pcx_s = pcx.to_str().unwrap();
    let o = hclbf(&["prove", FAILING, "--counterexample", pcx_s]);
    assert_eq!((code(&o), pcx.exists()), (1, true), "{}", text(&o));
    let o = hclbf(&["prove", &fixed, "--counterexample", pcx_s]);
    assert_eq!((code(&o), pcx.exists()), (0, false), "{}", text(&o));
    // The tests never write into the repository's counterexamples/.
    assert_eq!(listing(&repo_cx), before);
    // A trajectory still needs its scenario.
    let r = hclbf(&["replay", FAILING]);
    assert_eq!(code(&r), 2, "{}", text(&r));
}

#[test]
fn simulate_with_the_learned_policy() {
    let run = |filter: &str| {
        hclbf(&[
            "simulate",
            TABLETOP,
            "--policy",
            "learned",
            "--filter",
            filter,
            "--start=-0.3,-0.3",
        ])
    };
    let bad = run("none");
    assert_eq!(code(&bad), 1, "{}", text(&bad));
    assert!(text(&bad).contains("policy learned"), "{}", text(&bad));
    let ok = run("barrier");
    assert_eq!(code(&ok), 0, "{}", text(&ok));
    // A wrong observation size is an input error naming the file and the layout.
    let in3 = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/fixtures/onnx/actor_in3.onnx"
    );
    let o = hclbf(&["simulate", TABLETOP, "--policy-path", in3]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("actor_in3.onnx")
            && t.contains("input size is 3")
            && t.contains("(goal_x - x)/pos_scale"),
        "{t}"
    );
    let o = hclbf(&["simulate", TABLETOP, "--policy-path", "policy.pt"]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    let o = hclbf(&[
        "simulate",
        TABLETOP,
        "--policy",
        "goal",
        "--policy-path",
        in3,
    ]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(text(&o).contains("drop one"), "{}", text(&o));
}

#[test]
fn scenario_learned_policy_path_is_relative_to_the_scenario() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("nets")).unwrap();
    let fixtures = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/fixtures/onnx/");
    for f in ["actor.onnx", "actor_out3.onnx"] {
        std::fs::copy(format!("{fixtures}{f}"), dir.path().join("nets").join(f)).unwrap();
    }
    let base = std::fs::read_to_string(TABLETOP).unwrap();
    let write = |path: &str| {
        let body = base.replace(
            "[policy]",
            &format!("[policy]\nkind = \"learned\"\npath = \"{path}\"\nadmittance = 0.5"),
        );
        let file = dir.path().join("s.toml");
        std::fs::write(&file, body).unwrap();
        file
    };
    let s = write("nets/actor.onnx");
    let o = hclbf(&["simulate", s.to_str().unwrap(), "--filter", "barrier"]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert!(text(&o).contains("policy learned-onnx"), "{}", text(&o));
    let s = write("nets/actor_out3.onnx");
    let o = hclbf(&["simulate", s.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("policy.path")
            && t.contains("actor_out3.onnx")
            && t.contains("output size is 3"),
        "{t}"
    );
    let s = write("nets/missing.safetensors");
    let o = hclbf(&["audit", s.to_str().unwrap()]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(text(&o).contains("missing.safetensors"), "{}", text(&o));
}

#[test]
fn certify_with_the_learned_policy() {
    let dir = tempfile::tempdir().unwrap();
    let o = hclbf(&[
        "certify",
        TABLETOP,
        "--cases",
        "2",
        "--policy",
        "learned",
        "--out",
        dir.path().join("r").to_str().unwrap(),
        "--counterexamples",
        dir.path().join("cx").to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert!(text(&o).contains("x 5 policies"), "{}", text(&o));
    let md = std::fs::read_to_string(dir.path().join("r/report.md")).unwrap();
    assert!(
        md.contains("**learned**") && md.contains("| learned |"),
        "{md}"
    );
}

#[test]
fn audit_self_check_runs_the_soundness_property() {
    let o = hclbf(&["audit", "--self-check", "--cases", "16", "--seed", "3"]);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let t = text(&o);
    assert_eq!(t.matches("  ok  ").count(), 4, "{t}");
    assert!(t.contains("16 cases per property, seed 3"), "{t}");
    let j = hclbf(&["audit", "--self-check", "--cases", "4", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).expect("JSON");
    assert_eq!(v["properties"].as_array().unwrap().len(), 4);
    assert!(
        v["properties"]
            .as_array()
            .unwrap()
            .iter()
            .all(|p| p["failure"].is_null())
    );
    let bad = hclbf(&["audit", TABLETOP, "--cases", "4"]);
    assert_eq!(code(&bad), 2, "{}", text(&bad));
    let bad = hclbf(&["audit", "--self-check", "--cases", "0"]);
    assert_eq!(code(&bad), 2, "{}", text(&bad));
}

#[test]
fn replay_holds_a_robot_episode_to_what_the_recorder_writes() {
    let root = ROOT;
    let episode = format!("{root}/tests/robosuite/episodes/moving_obstacle-barrier-goal-0.json");
    let scenario = format!("{root}/examples/moving_obstacle.toml");
    let o = hclbf(&["replay", &episode, "--scenario", &scenario]);
    // The episode ends at the goal (479 steps since the issue 17 recording), every command
    // reproduced, the robot model held.
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert!(
        text(&o).contains("recomputed on 479 steps, max difference 0.000e0 m/s, 0 above"),
        "{}",
        text(&o)
    );
    // One step's command removed: a damaged episode, not a step to skip.
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&episode).unwrap()).unwrap();
    v["steps"][3].as_object_mut().unwrap().remove("u");
    let (_d, damaged) = trace_file("e.json", &v.to_string());
    let o = hclbf(&["replay", damaged.to_str().unwrap(), "--scenario", &scenario]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(text(&o).contains("step 3: `u` is missing"), "{}", text(&o));
}

#[test]
fn bad_robot_tables_are_input_errors_naming_the_key_and_the_fix() {
    let base = std::fs::read_to_string(TABLETOP).unwrap();
    let cases = [
        ("radius = -0.1", "robot.radius"),
        ("speed = 0", "robot.speed"),
        ("speed = nan", "robot.speed"),
        ("tracking = inf", "robot.tracking"),
        ("colour = 2", "unknown field `colour`"),
        // A footprint that swallows the goal: the message names the robot's clearance.
        (
            "radius = 0.5\ntracking = 0.005",
            "robot's clearance of 0.505 m",
        ),
    ];
    for (line, needle) in cases {
        let (d, s) = scenario_file(&format!("{base}\n[robot]\n{line}\n"));
        let out = d.path().join("f.json");
        for args in [
            vec!["solve", s.as_str(), "--out", out.to_str().unwrap()],
            vec!["simulate", s.as_str(), "--out", out.to_str().unwrap()],
            vec!["audit", s.as_str()],
        ] {
            let o = hclbf(&args);
            assert_eq!(code(&o), 2, "{args:?} {line}: {}", text(&o));
            assert!(text(&o).contains(needle), "{args:?} {line}: {}", text(&o));
            assert!(!out.exists(), "{args:?} {line}: wrote {}", out.display());
        }
    }
    // A lookahead longer than the horizon (30 s here).
    let (_d, s) = scenario_file(&base.replace("[spec]", "[spec]\nlookahead = 100"));
    let o = hclbf(&["solve", &s]);
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(
        text(&o).contains("`spec.lookahead` = 100 s"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("use at most 30"), "{}", text(&o));
}

/// A region that appears with too short a lookahead is refused by audit, certify and prove
/// with the region, the lookahead it has and the one it needs; with enough, all three pass.
#[test]
fn too_short_a_lookahead_is_refused_with_the_numbers() {
    let late = format!("{ROOT}/examples/failing/appear_too_late.toml");
    let enough = format!("{ROOT}/examples/appear_and_leave.toml");
    let region = "always[5,10] not ((x >= -0.1 and x <= 0.1) and (y >= -0.2 and y <= 0.2))";
    let d = tempfile::tempdir().unwrap();
    let (rep, cx) = (d.path().join("rep"), d.path().join("cx"));
    let (rep, cx) = (rep.to_str().unwrap(), cx.to_str().unwrap());
    let o = hclbf(&["audit", &late]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("error: [lookahead]") && t.contains(region),
        "{t}"
    );
    assert!(t.contains("in the field 1.000 s before"), "{t}");
    assert!(t.contains("needs 1.250 s"), "{t}");
    assert!(
        t.contains("raise `spec.lookahead` to at least 1.250"),
        "{t}"
    );
    let o = hclbf(&["prove", &late]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    assert!(
        text(&o).contains("lookahead 1.000 s, the escape needs 1.250 s: TOO SHORT"),
        "{}",
        text(&o)
    );
    let o = hclbf(&[
        "certify",
        &late,
        "--cases",
        "4",
        "--out",
        rep,
        "--counterexamples",
        cx,
    ]);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("lookahead 1.000 s, the escape needs 1.250 s: too short"),
        "{t}"
    );
    let md = std::fs::read_to_string(d.path().join("rep/report.md")).unwrap();
    assert!(
        md.contains("raise `spec.lookahead` to at least 1.250"),
        "{md}"
    );
    for cmd in ["audit", "prove"] {
        let o = hclbf(&[cmd, &enough]);
        assert_eq!(code(&o), 0, "{cmd}: {}", text(&o));
        assert!(text(&o).contains("needs 1.250 s"), "{cmd}: {}", text(&o));
    }
}
