//! `report.json` as types: what [`super::report`] writes, one struct per object of the
//! document (docs/REPORT.md documents every key). The document is written through a
//! `serde_json::Value`, whose map keeps its keys sorted, so field order here is free and
//! the bytes are what the report always held.

use serde::Serialize;

use super::{Check, ProverSummary, Verdict};
use crate::io::{FilterRecord, Float, PolicyRecord};
use crate::scenario::RobotModel;
use crate::sim::{SimSummary, Violation};
use crate::stl::FragmentClass;

/// `report.json`.
#[derive(Clone, Debug, Serialize)]
pub struct ReportDocument {
    /// The one-screen summary (`report.md` opens with the same).
    pub summary: ReportSummary,
    /// The certification's verdict.
    pub verdict: Verdict,
    /// The scenario file.
    pub scenario: ScenarioRef,
    /// The formula, as printed.
    pub formula: String,
    /// The fragment the audit placed it in.
    pub fragment: FragmentClass,
    /// The filter certified.
    pub filter: FilterRecord,
    /// The robot model every check is about.
    pub robot: RobotModel,
    /// The scenario's `[policy]` (the learned keys only when the learned policy ran).
    pub policy: PolicyRecord,
    /// Random starts on top of the scenario's.
    pub cases: usize,
    /// Seed of the random starts and the random policy.
    pub seed: u64,
    /// Every check, with its verdict and figures.
    pub checks: Vec<Check>,
    /// The field audit.
    pub field: FieldSummary,
    /// Every closed-loop run.
    pub runs: Vec<RunLine>,
    /// The closed-loop counterexample files.
    pub counterexamples: Vec<CounterexampleLine>,
    /// The prover's check in figures.
    pub prover: ProverSummary,
    /// The prover's counterexample file, if any.
    pub prover_counterexample: Option<String>,
    /// The recorded robot episodes cited (`certify --evidence`, or the default folder).
    pub evidence: Option<EvidenceRecord>,
}

/// `summary`: the verdict, what was certified, every check with its headline, the runs,
/// the counterexamples, the pictures and how to regenerate.
#[derive(Clone, Debug, Serialize)]
pub struct ReportSummary {
    /// The verdict.
    pub verdict: Verdict,
    /// The scenario's name.
    pub scenario: String,
    /// The scenario file as given.
    pub path: String,
    /// The filter's name.
    pub filter: String,
    /// Closed-loop runs.
    pub runs: usize,
    /// Distinct start points.
    pub starts: usize,
    /// The policies, in the order of the runs.
    pub policies: Vec<String>,
    /// Runs with an unsafe entry.
    pub runs_with_unsafe_entry: usize,
    /// Each check in one line.
    pub checks: Vec<CheckLine>,
    /// Closed-loop counterexample files.
    pub counterexamples: usize,
    /// The command that replays the first of them.
    pub replay: Option<String>,
    /// The command that replays the prover's counterexample.
    pub prover_counterexample: Option<String>,
    /// The pictures' file names.
    pub pictures: Pictures,
    /// The command that makes this report again.
    pub regenerate: String,
}

/// A check in the summary.
#[derive(Clone, Debug, Serialize)]
pub struct CheckLine {
    /// The check's name.
    pub name: String,
    /// Its verdict.
    pub verdict: Verdict,
    /// Its figures in one line.
    pub headline: String,
}

/// The pictures of a report folder.
#[derive(Clone, Debug, Serialize)]
pub struct Pictures {
    /// `field.png`.
    pub field: String,
    /// `trajectories.png`.
    pub trajectories: String,
}

/// The scenario file a report is about.
#[derive(Clone, Debug, Serialize)]
pub struct ScenarioRef {
    /// Its name.
    pub name: String,
    /// The file as given.
    pub path: String,
    /// The hash of its text.
    pub hash: String,
}

/// `field`: the field audit in figures, with its findings.
#[derive(Clone, Debug, Serialize)]
pub struct FieldSummary {
    /// Phases solved.
    pub phases: usize,
    /// Free cells where the field stalls.
    pub stall_cells: usize,
    /// Free cells with no path to a goal.
    pub unreachable_free_cells: usize,
    /// Every finding.
    pub findings: Vec<crate::check::Finding>,
}

/// One closed-loop run of `runs`.
#[derive(Clone, Debug, Serialize)]
pub struct RunLine {
    /// Where it started.
    pub start: [f64; 2],
    /// Whether that is one of the scenario's starts.
    pub scenario_start: bool,
    /// The policy's name.
    pub policy: String,
    /// The random policy's seed.
    pub seed: u64,
    /// The run's summary.
    pub summary: SimSummary,
}

/// One closed-loop counterexample file of `counterexamples`.
#[derive(Clone, Debug, Serialize)]
pub struct CounterexampleLine {
    /// The file.
    pub path: String,
    /// Its copy in the report folder.
    pub report_copy: String,
    /// The policy of the run.
    pub policy: String,
    /// Where the run started.
    pub start: [f64; 2],
    /// The random policy's seed.
    pub seed: u64,
    /// The first unsafe entry.
    pub violation: Option<Violation>,
    /// The command that replays it.
    pub replay: String,
}

/// `evidence`: the recorded robot episodes of the scenario, replayed.
#[derive(Clone, Debug, Serialize)]
pub struct EvidenceRecord {
    /// The folder.
    pub dir: String,
    /// Episodes of this version of the scenario.
    pub episodes: usize,
    /// Episodes of other versions (ignored).
    pub other_versions: usize,
    /// Files that could not be read, with the reason.
    pub rejected: Vec<String>,
    /// Per filter.
    pub filters: Vec<FilterEvidenceRecord>,
}

/// The episodes of one filter in `evidence.filters`.
#[derive(Clone, Debug, Serialize)]
pub struct FilterEvidenceRecord {
    /// The filter's name.
    pub filter: String,
    /// Episodes.
    pub episodes: usize,
    /// Episodes with an unsafe entry.
    pub unsafe_episodes: usize,
    /// Unsafe entries over all of them.
    pub unsafe_entries: usize,
    /// Commands the Rust filter did not reproduce.
    pub command_mismatches: usize,
    /// Episodes that satisfy the formula.
    pub satisfied: usize,
    /// The least robustness.
    pub min_robustness: Float,
    /// The largest tracking error (m).
    pub max_tracking_error: f64,
    /// The least distance of a target to an unsafe cell (m).
    pub min_target_clearance: Float,
    /// The least distance of a measured position to an unsafe cell (m).
    pub min_clearance: Float,
}
