//! `hclbf prove` and the replay of its counterexample, through the binary.

/// Runs `hclbf prove` on a scenario text; returns (exit code, stdout, stderr).
fn cli_prove(scenario: &str, args: &[&str]) -> (i32, String, String) {
    let dir = std::env::temp_dir().join(format!("hclbf-prove-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("s{}.toml", hclbf::io::text_hash(scenario)));
    std::fs::write(&path, scenario).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hclbf"))
        .arg("prove")
        .arg(&path)
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const SMALL: &str = r#"
name = "small"
[workspace]
x = [0.0, 1.0]
y = [0.0, 1.0]
cell = 0.1
[spec]
formula = "F[0,10](x >= 0.7 & x <= 0.9 & y >= 0.7 & y <= 0.9) & G[0,10] !(x >= 0.3 & x <= 0.5 & y >= 0.3 & y <= 0.5)"
"#;

#[test]
fn cli_reads_the_filter_table_and_flags_override_it() {
    let sc = format!("{SMALL}[filter]\nkind = \"clf-cbf\"\ndt = 0.02\n");
    let (code, out, err) = cli_prove(&sc, &[]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("clf-cbf filter, dt = 0.02, c = auto"), "{out}");
    let (code, out, err) = cli_prove(
        &sc,
        &["--filter", "barrier", "--dt", "0.1", "--level", "0.5"],
    );
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("barrier filter, dt = 0.1, c = 0.5,"), "{out}");
    let (code, _, err) = cli_prove(&sc, &["--level", "high"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--level high"), "{err}");
}

#[test]
fn cli_filter_none_exits_2_with_the_fix() {
    let sc = format!("{SMALL}[filter]\nkind = \"none\"\n");
    let (code, out, err) = cli_prove(&sc, &[]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains("filter kind `none` cannot be proved"), "{err}");
    // The flag overrides the table.
    let (code, out, err) = cli_prove(&sc, &["--filter", "barrier"]);
    assert_eq!(code, 0, "{out}{err}");
}

/// A counterexample `hclbf prove --counterexample` writes (the paper's filter at its
/// scenario's Δt = 2 s across a thin wall) is replayed by `hclbf replay`: the
/// same step is taken again and the same violation found (exit 1); the file edited to start
/// at rest in the goal (V = 0, the step stays put) replays safe (exit 0), so the replay is
/// not a formality.
#[test]
fn cli_replay_reproduces_a_prover_counterexample() {
    let dir = std::env::temp_dir().join(format!("hclbf-prove-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cx = dir.join("cx.json");
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/failing/paper_thin_wall.toml"
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hclbf"))
        .args(["prove", scenario])
        .arg("--counterexample")
        .arg(&cx)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("counterexample"), "{text}");
    let replay = |file: &std::path::Path| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_hclbf"))
            .arg("replay")
            .arg(file)
            .arg("--json")
            .output()
            .unwrap();
        let v: serde_json::Value = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)));
        (out.status.code(), v)
    };
    let (code, v) = replay(&cx);
    assert_eq!(code, Some(1), "{v}");
    assert_eq!(v["violation"], v["recorded_violation"], "{v}");
    let mut edited: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cx).unwrap()).unwrap();
    edited["u"] = serde_json::json!([0.0, 0.0]);
    edited["p"] = serde_json::json!([0.65, 0.5]);
    let safe = dir.join("cx_in_goal.json");
    std::fs::write(&safe, edited.to_string()).unwrap();
    let (code, v) = replay(&safe);
    assert_eq!(code, Some(0), "{v}");
    assert!(v["violation"].is_null(), "{v}");
}

/// `--time-limit`: past it the verdict is `unknown` (exit 1) and the report says the time
/// limit, not the depth limit, left the boxes; `certify` then calls the prover check
/// inconclusive. A limit of a nanosecond has passed before the first box is bounded.
#[test]
fn cli_time_limit_makes_the_verdict_unknown_and_says_why() {
    let (code, out, err) = cli_prove(
        SMALL,
        &["--no-check-lemma", "--time-limit", "1e-9", "--json"],
    );
    assert_eq!(code, 1, "{out}{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["verdict"], "unknown", "{v}");
    assert_eq!(v["timed_out"], true);
    let (code, out, _) = cli_prove(SMALL, &["--time-limit", "1e-9"]);
    assert_eq!(code, 1);
    assert!(
        out.contains("the time limit (--time-limit) was reached"),
        "{out}"
    );
    // Without a limit the same proof is done.
    let (code, out, err) = cli_prove(SMALL, &["--json"]);
    assert_eq!(code, 0, "{out}{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["timed_out"], false);
    for bad in ["0", "-1", "nan", "1e30"] {
        let (code, _, err) = cli_prove(SMALL, &["--time-limit", bad]);
        assert_eq!(code, 2, "--time-limit {bad}: {err}");
        assert!(err.contains("--time-limit"), "{err}");
    }

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("small.toml");
    std::fs::write(&path, SMALL).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hclbf"))
        .arg("certify")
        .arg(&path)
        .args(["--cases", "2", "--time-limit", "1e-9", "--out"])
        .arg(dir.path().join("report"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("prover"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(line.contains("inconclusive"), "{line}");
}
