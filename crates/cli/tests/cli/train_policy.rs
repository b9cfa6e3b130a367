//! `hclbf train-policy` through the binary.

#[test]
fn train_policy_cli_writes_actor_and_curve() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a.safetensors");
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_hclbf"))
            .args(args)
            .output()
            .unwrap()
    };
    // 200 steps of seed 5, written to `to`.
    let train = |to: &std::path::Path| {
        run(&[
            "train-policy",
            "--steps",
            "200",
            "--seed",
            "5",
            "--out",
            to.to_str().unwrap(),
        ])
    };
    let o = train(&out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let actor = hclbf::io::load_actor(&out).unwrap();
    assert_eq!(
        actor.spec().alpha,
        hclbf::policy::cube::CubeConfig::default().alpha
    );
    let csv = std::fs::read_to_string(dir.path().join("a_curve.csv")).unwrap();
    assert!(csv.starts_with(hclbf_train::curve::CURVE_HEADER), "{csv}");
    assert_eq!(
        csv.lines().count(),
        2,
        "one evaluation at the end of 200 steps: {csv}"
    );
    let png = std::fs::read(dir.path().join("a_curve.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // Same seed, same bytes (sorted header, deterministic training).
    let again = dir.path().join("b.safetensors");
    let o = train(&again);
    assert!(o.status.success());
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&again).unwrap());
    // --redraw: the picture again from the CSV, byte for byte, without training.
    std::fs::remove_file(dir.path().join("a_curve.png")).unwrap();
    let o = run(&["train-policy", "--redraw", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(dir.path().join("a_curve.png")).unwrap(), png);
    let o = run(&[
        "train-policy",
        "--redraw",
        "--out",
        dir.path().join("none.safetensors").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("none_curve.csv"));
    let bad = run(&["train-policy", "--steps", "10", "--out", "x.bin"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains(".safetensors"));
}
