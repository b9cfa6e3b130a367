//! Robot evidence for a certification: the recorded episodes of *this* scenario (same name
//! and same file hash), replayed by [`crate::sim::replay`] and summarised per filter, so the
//! report can cite what the filter did on a simulated Panda (`docs/ROBOSUITE.md`).
//!
//! No I/O here: the binary reads the episode folder and hands over the parsed files.

use serde::Serialize;

use crate::io::{TrajectoryFile, text_hash};
use crate::problem::{Problem, SolvedScenario};
use crate::scenario::RobotModel;
use crate::sim::{Strictness, replay};

/// The episodes of one filter kind.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FilterEvidence {
    /// `none`, `paper`, `barrier`, `clf-cbf`.
    pub filter: String,
    /// Episodes replayed.
    pub episodes: usize,
    /// Episodes with at least one unsafe entry (point or segment).
    pub unsafe_episodes: usize,
    /// Unsafe entries over all episodes.
    pub unsafe_entries: usize,
    /// Steps whose recomputed command differs from the recorded one.
    pub command_mismatches: usize,
    /// Episodes whose measured trajectory satisfies the formula.
    pub satisfied: usize,
    /// Smallest STL robustness.
    pub min_robustness: f64,
    /// Largest `|p_{k+1} − target_k|` (m).
    pub max_tracking_error: f64,
    /// Smallest distance of a sent target to an unsafe cell (m).
    pub min_target_clearance: f64,
    /// Smallest clearance of a measured position (m).
    pub min_clearance: f64,
}

/// What the episode folder says about the scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Evidence {
    /// The folder searched.
    pub dir: String,
    /// Per filter kind, sorted by name.
    pub filters: Vec<FilterEvidence>,
    /// Episodes of this scenario's name recorded with another version of its file (ignored).
    pub other_versions: usize,
    /// Episodes of this scenario that could not be read or replayed, with the reason.
    pub rejected: Vec<String>,
}

impl Evidence {
    /// Episodes replayed, over all filters.
    pub fn episodes(&self) -> usize {
        self.filters.iter().map(|f| f.episodes).sum()
    }

    /// The summary of one filter kind's episodes, if any were recorded.
    pub fn of(&self, filter: &str) -> Option<&FilterEvidence> {
        self.filters.iter().find(|f| f.filter == filter)
    }

    /// Episodes of `filter` with an unsafe entry, plus steps whose command the Rust filter
    /// does not reproduce (0 when none were recorded).
    pub fn failures_of(&self, filter: &str) -> usize {
        self.of(filter)
            .map_or(0, |f| f.unsafe_episodes + f.command_mismatches)
    }
}

/// Summarises the episodes of the solved scenario (whose file text is `scenario_text`)
/// among `files`: `(path, parsed file or the reading error)` for every file of `dir`.
pub fn gather(
    solved: &SolvedScenario,
    scenario_text: &str,
    dir: &str,
    files: &[(String, Result<TrajectoryFile, String>)],
) -> Evidence {
    let problem = solved.problem();
    let hash = text_hash(scenario_text);
    let mut others: Vec<(RobotModel, SolvedScenario)> = Vec::new();
    let mut ev = Evidence {
        dir: dir.to_owned(),
        filters: Vec::new(),
        other_versions: 0,
        rejected: Vec::new(),
    };
    for (path, file) in files {
        let file = match file {
            Ok(f) => f,
            Err(e) => {
                // Which scenario an unreadable file belongs to is unknown; cite it only when
                // its name says it is this scenario's (`<scenario>-<filter>-...json`).
                let stem = std::path::Path::new(path)
                    .file_name()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                if stem.starts_with(&format!("{}-", problem.scenario.name)) {
                    ev.rejected.push(e.clone());
                }
                continue;
            }
        };
        if file.scenario != problem.scenario.name {
            continue;
        }
        if file.scenario_hash.as_deref() != Some(hash.as_str()) {
            ev.other_versions += 1;
            continue;
        }
        // An episode replays with the robot model it was recorded with (the committed
        // episodes predate robot models: the ideal point), which may need the scenario
        // solved once more for that model.
        let model = file.robot.unwrap_or(RobotModel::IDEAL_POINT);
        let solved_for_model = if model == problem.scenario.robot {
            solved
        } else {
            match others.iter().position(|(m, _)| *m == model) {
                Some(i) => &others[i].1,
                None => {
                    let re = problem
                        .scenario
                        .clone()
                        .with_robot(model, path)
                        .map_err(|e| e.to_string())
                        .and_then(|sc| Problem::new(sc, &problem.place).map_err(|e| e.to_string()))
                        .and_then(|p| SolvedScenario::solve(p).map_err(|e| e.to_string()));
                    match re {
                        Ok(s) => {
                            others.push((model, s));
                            &others.last().expect("just pushed").1
                        }
                        Err(e) => {
                            ev.rejected.push(format!("{path}: {e}"));
                            continue;
                        }
                    }
                }
            }
        };
        let r = match replay(
            solved_for_model,
            scenario_text,
            file,
            path,
            Strictness::Episode,
        ) {
            Ok(r) => r,
            Err(e) => {
                ev.rejected.push(e.to_string());
                continue;
            }
        };
        let k = match ev.filters.iter().position(|f| f.filter == r.filter) {
            Some(k) => k,
            None => {
                ev.filters.push(FilterEvidence {
                    filter: r.filter.clone(),
                    episodes: 0,
                    unsafe_episodes: 0,
                    unsafe_entries: 0,
                    command_mismatches: 0,
                    satisfied: 0,
                    min_robustness: f64::INFINITY,
                    max_tracking_error: 0.0,
                    min_target_clearance: f64::INFINITY,
                    min_clearance: f64::INFINITY,
                });
                ev.filters.len() - 1
            }
        };
        let f = &mut ev.filters[k];
        f.episodes += 1;
        f.unsafe_episodes += usize::from(!r.violations.is_empty());
        f.unsafe_entries += r.violations.len();
        f.command_mismatches += r.commands.as_ref().map_or(0, |c| c.mismatches);
        f.satisfied += usize::from(r.satisfied == Some(true));
        if let Some(rho) = r.robustness {
            f.min_robustness = f.min_robustness.min(rho);
        }
        if let Some(t) = &r.tracking {
            f.max_tracking_error = f.max_tracking_error.max(t.max_error);
            f.min_target_clearance = f.min_target_clearance.min(t.min_target_clearance);
        }
        f.min_clearance = f.min_clearance.min(r.min_clearance);
    }
    ev.filters.sort_by(|a, b| a.filter.cmp(&b.filter));
    ev
}
