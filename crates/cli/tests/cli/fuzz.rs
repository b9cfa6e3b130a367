//! The bad-input campaign's families as a property test (issue 19, "Keep"): random
//! argument vectors over every fast subcommand, and mutated scenario, CSV, trajectory and
//! counterexample files. For every invocation: no panic, an exit code in {0, 1, 2}, an
//! `error:` message on exit 2 and no output file left behind, bounded memory (each run
//! under a 1 GB address-space limit and a time limit). All randomness comes from the
//! strategies; the case counts are bounded (`PROPTEST_CASES` raises them for a deep run).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};

use super::bad_input::{SMALL, files_in};

fn config(cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(cases);
    Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../counterexamples/proptest/cli_bad_input.txt"
        )))),
        ..Config::default()
    }
}

/// The input files every case may name, made once: a small scenario, a CSV trace, a
/// trajectory and a counterexample of that scenario, a folder.
struct Inputs {
    _dir: tempfile::TempDir,
    small: PathBuf,
    trace: PathBuf,
    trajectory: PathBuf,
    counterexample: PathBuf,
    folder: PathBuf,
}

const TRACE: &str = "time,x,y\n0,0.1,0\n0.5,0.3,1\n1.0,0.6,2\n1.5,0.2,3\n";

fn inputs() -> &'static Inputs {
    static INPUTS: OnceLock<Inputs> = OnceLock::new();
    INPUTS.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let small = dir.path().join("small.toml");
        std::fs::write(&small, SMALL).unwrap();
        let trace = dir.path().join("t.csv");
        std::fs::write(&trace, TRACE).unwrap();
        let trajectory = dir.path().join("traj.json");
        let o = Command::new(env!("CARGO_BIN_EXE_hclbf"))
            .args([
                "simulate",
                small.to_str().unwrap(),
                "--steps",
                "20",
                "--out",
            ])
            .arg(&trajectory)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let counterexample = dir.path().join("cx.json");
        std::fs::copy(
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../counterexamples/goal_paper_unsafe.json"
            ),
            &counterexample,
        )
        .unwrap();
        let folder = dir.path().join("folder");
        std::fs::create_dir(&folder).unwrap();
        Inputs {
            _dir: dir,
            small,
            trace,
            trajectory,
            counterexample,
            folder,
        }
    })
}

/// Runs the binary in a fresh folder under a 1 GB address-space limit and a 60 s time
/// limit, and checks the invariants; `args` may name files of [`inputs`].
fn check_run(args: &[String]) -> Result<(), TestCaseError> {
    let cwd = tempfile::tempdir().unwrap();
    let o: Output = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 1000000 && exec timeout 60 \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_hclbf"))
        .args(args)
        .current_dir(cwd.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    let code = o.status.code();
    prop_assert!(
        matches!(code, Some(0..=2)),
        "{args:?}: exit {code:?} (124: the time limit; none: a signal)\n{err}"
    );
    prop_assert!(!err.contains("panicked"), "{args:?}: {err}");
    if code == Some(2) {
        prop_assert!(err.starts_with("error:"), "{args:?}: {err}");
        let left = files_in(cwd.path());
        prop_assert!(
            left.is_empty(),
            "{args:?}: exit 2 but wrote {left:?}\n{err}"
        );
    }
    Ok(())
}

fn path(p: &Path) -> String {
    p.display().to_string()
}

/// The positional argument: an input file, an endless or empty one, a folder, nothing.
fn positional() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => Just(path(&inputs().small)),
        1 => Just(path(&inputs().trace)),
        1 => Just(path(&inputs().trajectory)),
        1 => Just(path(&inputs().counterexample)),
        1 => Just(path(&inputs().folder)),
        1 => Just("/dev/zero".to_owned()),
        1 => Just("/dev/null".to_owned()),
        1 => Just("missing.toml".to_owned()),
        1 => Just("-".to_owned()),
    ]
}

/// Option values: negative, zero, huge, non-finite, malformed numbers, points, paths.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("-1".to_owned()),
        Just("0".to_owned()),
        Just("1".to_owned()),
        Just("2".to_owned()),
        Just("-0.3,-0.3".to_owned()),
        Just("0.15,0.15".to_owned()),
        Just("0.5,0.5".to_owned()),
        Just("5,5".to_owned()),
        Just("1e-300".to_owned()),
        Just("1e308".to_owned()),
        Just("nan".to_owned()),
        Just("-inf".to_owned()),
        Just("18446744073709551616".to_owned()),
        Just(String::new()),
        Just("abc".to_owned()),
        Just("auto".to_owned()),
        Just("G[0,1](x > 0)".to_owned()),
        Just("barrier".to_owned()),
        Just("learned".to_owned()),
        Just("npy".to_owned()),
        Just("/dev/zero".to_owned()),
        Just(path(&inputs().small)),
        Just(path(&inputs().trace)),
        Just(path(&inputs().folder)),
        "[ -~]{0,12}",
    ]
}

fn flag() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "--start",
        "--steps",
        "--dt",
        "--seed",
        "--cases",
        "--at",
        "--goal",
        "--level",
        "--margin",
        "--period",
        "--evidence",
        "--max-runs",
        "--bisect-steps",
        "--formula",
        "--trace",
        "--scenario",
        "--filter",
        "--policy",
        "--policy-path",
        "--format",
        "--size",
        "--shade",
    ])
}

/// Output options, with values in the case's own folder (or places that cannot be
/// written), never the shared input files.
fn output() -> impl Strategy<Value = (&'static str, String)> {
    let flag = prop::sample::select(vec![
        "--out",
        "--counterexamples",
        "--counterexample",
        "--picture",
    ]);
    let place = prop::sample::select(vec![
        "out.json",
        "o.png",
        "o.svg",
        "sub/o.npy",
        "rep",
        ".",
        "",
        "-1",
        "/proc/x/o",
        "/dev/null",
    ]);
    (flag, place.prop_map(str::to_owned))
}

fn switch() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "--json",
        "--all",
        "--no-stop",
        "--max-dt",
        "--self-check",
    ])
}

/// One argument vector: a subcommand (all but `train-policy`, which trains for minutes
/// with valid arguments), a positional, then flags with values and switches.
fn argv() -> impl Strategy<Value = Vec<String>> {
    let cmd = prop::sample::select(vec![
        "audit",
        "solve",
        "plot",
        "simulate",
        "replay",
        "robustness",
        "prove",
        "certify",
    ]);
    let opt = prop_oneof![
        3 => (flag(), value()).prop_map(|(f, v)| vec![f.to_owned(), v]),
        1 => (flag(), value()).prop_map(|(f, v)| vec![format!("{f}={v}")]),
        2 => output().prop_map(|(f, v)| vec![f.to_owned(), v]),
        1 => switch().prop_map(|s| vec![s.to_owned()]),
    ];
    (
        cmd,
        prop::option::weighted(0.9, positional()),
        prop::collection::vec(opt, 0..5),
    )
        .prop_map(|(cmd, pos, opts)| {
            let mut v = vec![cmd.to_owned()];
            v.extend(pos);
            // `certify` draws 16 random starts by default: keep the runs short.
            if cmd == "certify" {
                v.extend(["--cases".to_owned(), "1".to_owned()]);
            }
            v.extend(opts.into_iter().flatten());
            v
        })
}

/// A mutation of a text: at fractional positions, delete a span, insert a fragment, or
/// overwrite with a byte.
#[derive(Clone, Debug)]
enum Edit {
    Delete(f64, usize),
    Insert(f64, String),
    Byte(f64, u8),
}

fn edit() -> impl Strategy<Value = Edit> {
    let fragment = prop_oneof![
        Just("-".to_owned()),
        Just("1e308".to_owned()),
        Just("nan".to_owned()),
        Just("\"".to_owned()),
        Just("[".to_owned()),
        Just("]".to_owned()),
        Just("{".to_owned()),
        Just(",".to_owned()),
        Just("\n".to_owned()),
        Just("\n[[start]]\nx = 9\ny = 9\n".to_owned()),
        Just("\n[filter]\nlevel = 1e-300\n".to_owned()),
        Just("..".to_owned()),
        Just("/".to_owned()),
        Just("\u{feff}".to_owned()),
        "[ -~]{1,8}",
    ];
    prop_oneof![
        (0.0..1.0f64, 1usize..40).prop_map(|(at, n)| Edit::Delete(at, n)),
        (0.0..1.0f64, fragment).prop_map(|(at, s)| Edit::Insert(at, s)),
        (0.0..1.0f64, any::<u8>()).prop_map(|(at, b)| Edit::Byte(at, b)),
    ]
}

fn mutate(text: &str, edits: &[Edit]) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    for e in edits {
        let at = |f: f64, len: usize| ((f * len as f64) as usize).min(len);
        match e {
            Edit::Delete(f, n) => {
                let i = at(*f, b.len());
                let j = (i + n).min(b.len());
                b.drain(i..j);
            }
            Edit::Insert(f, s) => {
                let i = at(*f, b.len());
                b.splice(i..i, s.bytes());
            }
            Edit::Byte(f, x) => {
                if !b.is_empty() {
                    let i = at(*f, b.len() - 1);
                    b[i] = *x;
                }
            }
        }
    }
    b
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn any_argument_vector_keeps_the_exit_code_contract(args in argv()) {
        check_run(&args)?;
    }

    #[test]
    fn mutated_input_files_are_read_or_refused_cleanly(
        kind in 0usize..4,
        edits in prop::collection::vec(edit(), 1..5),
    ) {
        let inp = inputs();
        let (base, name) = match kind {
            0 => (SMALL.to_owned(), "s.toml"),
            1 => (TRACE.to_owned(), "t.csv"),
            2 => (std::fs::read_to_string(&inp.trajectory).unwrap(), "traj.json"),
            _ => (std::fs::read_to_string(&inp.counterexample).unwrap(), "cx.json"),
        };
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join(name);
        std::fs::write(&file, mutate(&base, &edits)).unwrap();
        let f = path(&file);
        let small = path(&inp.small);
        let runs: Vec<Vec<String>> = match kind {
            0 => vec![
                vec!["audit".into(), f.clone()],
                vec!["simulate".into(), f.clone(), "--steps".into(), "20".into()],
            ],
            1 => vec![vec![
                "robustness".into(), "--formula".into(), "G[0,1](x > 0)".into(),
                "--trace".into(), f.clone(), "--all".into(),
            ]],
            2 => vec![vec!["replay".into(), f.clone(), "--scenario".into(), small]],
            _ => vec![vec!["replay".into(), f.clone()]],
        };
        for args in runs {
            check_run(&args)?;
        }
    }
}
