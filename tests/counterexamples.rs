//! Replays every counterexample file under `counterexamples/` (`hclbf-counterexample/1`):
//! an expected failure must still fail, a regression case must stay safe.

use hclbf::scenario::FilterKind;
use hclbf::sim::{COUNTEREXAMPLE_FORMAT, Counterexample, Expectation};

fn load() -> Vec<(String, Counterexample)> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/counterexamples");
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).expect("counterexamples/ exists") {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("json") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let cx: Counterexample = serde_json::from_str(&text)
            .unwrap_or_else(|e| panic!("{}: not a counterexample file: {e}", path.display()));
        assert_eq!(cx.format, COUNTEREXAMPLE_FORMAT, "{}", path.display());
        out.push((path.display().to_string(), cx));
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

#[test]
fn every_counterexample_replays_as_recorded() {
    let cases = load();
    assert!(
        cases.len() >= 3,
        "the documented counterexamples are missing"
    );
    for (path, cx) in &cases {
        let sim = cx
            .replay()
            .unwrap_or_else(|e| panic!("{path}: replay failed: {e}"));
        match cx.expect {
            Expectation::Violation => assert!(
                !sim.violations.is_empty(),
                "{path}: expected a violation ({}) but the run is safe",
                cx.description
            ),
            Expectation::Safe => assert!(
                sim.violations.is_empty(),
                "{path}: regression case violates again: {:?}",
                sim.violations.first()
            ),
        }
        if let Some(v) = &cx.violation {
            let again = sim
                .violations
                .first()
                .expect("a recorded violation replays");
            assert_eq!((again.step, again.kind), (v.step, v.kind), "{path}");
        }
    }
}

/// The paper filter's large-Δt failure is the filter's, not the scenario's: the sampled-data
/// barrier filter on the very same case is safe.
#[test]
fn the_barrier_filter_survives_the_paper_counterexamples() {
    for (path, cx) in load() {
        if cx.filter != FilterKind::Paper {
            continue;
        }
        for filter in [FilterKind::Barrier, FilterKind::ClfCbf] {
            let mut fixed = cx.clone();
            fixed.filter = filter;
            let sim = fixed.replay().unwrap();
            assert!(
                sim.violations.is_empty(),
                "{path} with {filter:?}: {:?}",
                sim.violations.first()
            );
        }
    }
}

/// Goal-reaching misses (`properties/goal_reaching.rs`) carry a `goal_reaching` record: the
/// replay must still miss the goal (the suite checks the recorded classification).
#[test]
fn goal_reaching_misses_still_miss() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/counterexamples");
    let mut seen = 0;
    for (path, cx) in load() {
        let text = std::fs::read_to_string(std::path::Path::new(dir).join(&path)).unwrap();
        let raw: serde_json::Value = serde_json::from_str(&text).unwrap();
        let Some(rec) = raw.get("goal_reaching") else {
            continue;
        };
        let sim = cx.replay().unwrap();
        assert_eq!(
            Some(sim.summary.goal_reached),
            rec["reached"].as_bool(),
            "{path}: {}",
            cx.description
        );
        seen += 1;
    }
    assert!(seen >= 1, "the goal-reaching counterexamples are missing");
}
