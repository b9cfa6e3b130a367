//! The counterexamples of a certification as replayable files (`hclbf-counterexample/1`,
//! [`crate::sim::Counterexample`]): one per policy, its first unsafe run, with the scenario
//! inline (and a learned actor inline), and a file name derived from the content so that a
//! re-run finds the same file instead of adding a copy. No I/O: the binary writes them.

use super::{Certification, Run};
use crate::scenario::{PolicyKind, Scenario};
use crate::sim::{COUNTEREXAMPLE_FORMAT, Counterexample, Expectation};

/// The runs that refute safety: an unsafe entry not explained by a region appearing over
/// the point (that is the `phase-changes` check's finding, not a counterexample).
pub(super) fn is_counterexample(r: &Run) -> bool {
    // No excuse: a region that appeared over the point is escaped before it opens
    // (docs/FILTERS.md, "Regions that appear"), or the run is unsafe.
    !r.sim.violations.is_empty()
}

/// One replayable file per policy with an unsafe run: its first such run. `scenario_text`
/// is the scenario file's text (stored inline) and `origin` says how it was found (e.g.
/// the command line), for the file's description.
pub fn counterexamples(
    cert: &Certification,
    scenario: &Scenario,
    scenario_text: &str,
    origin: &str,
) -> Vec<Counterexample> {
    let mut seen: Vec<PolicyKind> = Vec::new();
    let mut out = Vec::new();
    for run in cert.runs.iter().filter(|r| is_counterexample(r)) {
        if seen.contains(&run.kind) {
            continue;
        }
        seen.push(run.kind);
        let actor = match run.kind {
            PolicyKind::Learned => scenario.policy.learned.actor.as_ref().map(|a| a.inline()),
            _ => None,
        };
        out.push(Counterexample {
            format: COUNTEREXAMPLE_FORMAT.into(),
            description: format!(
                "found by {origin}: {} policy from ({}, {}) through the {} filter enters an unsafe square",
                run.policy,
                run.start[0],
                run.start[1],
                cert.filter.name()
            ),
            expect: Expectation::Violation,
            scenario: scenario_text.to_owned(),
            filter: cert.filter,
            dt: scenario.filter.settings.dt(),
            policy: run.kind,
            seed: run.seed,
            start: run.start,
            steps: run.sim.summary.steps,
            violation: run.sim.violations.first().cloned(),
            stop_at_goal: run.stop_at_goal,
            actor,
            robot: Some(scenario.robot),
        });
    }
    out
}

/// `<scenario>-<policy>-<hash>.json`, the hash (FNV-1a, 16 hex digits) taken over the
/// file's JSON without its description: the same case found again, by whatever command
/// line, gets the same name.
pub fn counterexample_file_name(scenario_name: &str, cx: &Counterexample) -> String {
    let mut bare = cx.clone();
    bare.description.clear();
    let json = serde_json::to_string(&bare).expect("a counterexample serialises");
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in json.as_bytes() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{scenario_name}-{}-{h:016x}.json", cx.policy.name())
}
