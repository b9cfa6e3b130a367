//! Replays every counterexample file under `counterexamples/` (`hclbf-counterexample/1`),
//! and under the folder named by `HCLBF_COUNTEREXAMPLES` if set (e.g. where `hclbf certify
//! --counterexamples DIR` wrote them): an expected failure must still fail, a regression
//! case must stay safe. And what `certify` writes replays: certify → file → replay.

use std::path::Path;

use hclbf::certify::{CertifyOptions, certify, counterexample_file_name, counterexamples};
use hclbf::scenario::{FilterKind, PolicyKind, Scenario};
use hclbf::sim::{COUNTEREXAMPLE_FORMAT, Counterexample, Expectation};

fn load() -> Vec<(String, Counterexample)> {
    let mut out = load_dir(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/counterexamples"
    )));
    if let Ok(dir) = std::env::var("HCLBF_COUNTEREXAMPLES") {
        out.extend(load_dir(Path::new(&dir)));
    }
    out
}

fn load_dir(dir: &Path) -> Vec<(String, Counterexample)> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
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

/// Certifies `text`, writes its counterexamples as files into a temporary folder under
/// their content-derived names, reads them back and replays them: each must reproduce its
/// recorded first violation (step and kind) and the run's step count. Returns the policies.
fn certify_write_replay(text: &str) -> Vec<PolicyKind> {
    let scenario = Scenario::from_toml(text, "case").unwrap();
    let name = scenario.name.clone();
    let problem = hclbf::Problem::new(scenario, "case").unwrap();
    let solved = hclbf::SolvedScenario::solve(problem).unwrap();
    let cert = certify(
        &solved,
        &CertifyOptions {
            cases: 4,
            seed: 3,
            ..CertifyOptions::default()
        },
        &mut |_, _| {},
    )
    .unwrap();
    let found = counterexamples(
        &cert,
        &solved.problem().scenario,
        text,
        "the round-trip test",
    );
    assert!(!found.is_empty(), "the case has counterexamples");
    let dir = tempfile::tempdir().unwrap();
    for cx in &found {
        let path = dir.path().join(counterexample_file_name(&name, cx));
        hclbf::io::write_atomic(&path, serde_json::to_string_pretty(cx).unwrap().as_bytes())
            .unwrap();
    }
    let back = load_dir(dir.path());
    assert_eq!(
        back.len(),
        found.len(),
        "one file per counterexample, no name clash"
    );
    let mut kinds = Vec::new();
    for (path, cx) in back {
        let run = cert
            .runs
            .iter()
            .find(|r| r.kind == cx.policy && r.start == cx.start && r.seed == cx.seed)
            .expect("the file names a certified run");
        let sim = cx.replay().unwrap_or_else(|e| panic!("{path}: {e}"));
        assert_eq!(sim.summary.steps, run.sim.summary.steps, "{path}");
        let (a, b) = (&sim.violations[0], &run.sim.violations[0]);
        assert_eq!(
            (a.step, a.kind, a.p, a.q),
            (b.step, b.kind, b.p, b.q),
            "{path}"
        );
        assert_eq!(cx.violation.as_ref(), Some(b), "{path}");
        kinds.push(cx.policy);
    }
    kinds
}

#[test]
fn what_certify_writes_replays_to_the_same_violation() {
    let failing = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/failing/paper_thin_wall.toml"
    ))
    .unwrap();
    let kinds = certify_write_replay(&failing);
    // Random and adversarial runs go to the horizon (stop_at_goal = false in the file).
    assert!(kinds.contains(&PolicyKind::Random), "{kinds:?}");
}

#[test]
fn a_learned_counterexample_carries_its_actor() {
    // The tabletop without a filter and with the learned policy: the actor is blind to the
    // obstacles, so its runs enter them; the files carry the actor inline and replay.
    let tabletop = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/tabletop.toml"
    ))
    .unwrap();
    let text = tabletop.replace("[policy]", "[policy]\nkind = \"learned\"")
        + "\n[filter]\nkind = \"none\"\n";
    assert!(text.contains("kind = \"none\"") && text.contains("kind = \"learned\""));
    let kinds = certify_write_replay(&text);
    assert!(kinds.contains(&PolicyKind::Learned), "{kinds:?}");
}

#[test]
fn file_names_are_content_derived() {
    let failing = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/counterexamples/paper_large_dt_thin_wall.json"
    ))
    .unwrap();
    let cx: Counterexample = serde_json::from_str(&failing).unwrap();
    let name = counterexample_file_name("s", &cx);
    let mut other = cx.clone();
    other.description = "found another way".into();
    assert_eq!(
        counterexample_file_name("s", &other),
        name,
        "the description is not content"
    );
    other.seed += 1;
    assert_ne!(counterexample_file_name("s", &other), name);
    assert!(name.starts_with("s-") && name.ends_with(".json"), "{name}");
}
