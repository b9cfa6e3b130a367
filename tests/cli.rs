//! The `hclbf` binary end to end: outputs, exit codes (0 ok, 1 problem, 2 input error), and
//! error messages that name the place.

use std::path::PathBuf;
use std::process::{Command, Output};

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
    let cases: [(&[&str], &str); 4] = [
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
