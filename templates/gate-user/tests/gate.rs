//! The safety gate of this crate: every scenario in `scenarios/` is certified by hclbf
//! (the field of every phase, the closed loop from the scenario's starts and random starts
//! under goal-seeking, random, adversarial and the learned policy, and the exhaustive
//! prover). A failure names each scenario that is not certified, its failing checks with
//! their figures, and the command that writes its report.

use std::path::Path;

fn scenarios() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios")
}

#[test]
fn every_scenario_is_certified() {
    hclbf::gate::assert_certified(scenarios());
}

// The same gate without a panic, for a test that wants the figures:
//
//     let report = hclbf::gate::run(&[scenarios()], &hclbf::gate::GateOptions::default(), &|_| {})?;
//     for r in &report.results { println!("{}", r.line()); }
//     assert!(report.passed(), "{}", hclbf::gate::failure_text(&report));
//
// (`GateOptions { out: Some("target/hclbf-reports".into()), .. }` also writes each
// scenario's report folder, to keep as a CI artifact.)
