//! The field audit: every phase of the schedule, as solved in the [`SolvedScenario`], checked
//! for what makes a field unusable or surprising (stall cells, free cells cut off from the
//! goal, goal cells overruled by unsafe ones, starts that are not in a free cell).

use serde::Serialize;

use crate::field::stall_cells;
use crate::grid::CellKind;
use crate::problem::{Problem, SolvedScenario};

/// How much a finding matters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// Worth knowing; nothing is wrong.
    Info,
    /// Allowed, but probably not what the author meant.
    Warning,
    /// The field or the scenario cannot deliver what the specification asks.
    Error,
}

impl Severity {
    /// `info`, `warning` or `error`.
    pub fn name(self) -> &'static str {
        match self {
            Severity::Info => "info",
            Severity::Warning => "warning",
            Severity::Error => "error",
        }
    }
}

/// One finding of the audit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Finding {
    /// How much it matters.
    pub severity: Severity,
    /// Which check found it (`stall-cells`, `goal-overruled`, ...).
    pub check: &'static str,
    /// What was found, with numbers and the fix.
    pub message: String,
}

/// The checks of one phase.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PhaseReport {
    /// Index of the current goal.
    pub goal: usize,
    /// Start of the phase's stretch of time (s).
    pub t0: f64,
    /// End of the stretch (s; ∞ is written as a large number in JSON by the caller).
    pub t1: f64,
    /// The active constraints, printed.
    pub active: Vec<String>,
    /// Free cells.
    pub free_cells: usize,
    /// Goal cells (after overruling).
    pub goal_cells: usize,
    /// Unsafe cells.
    pub unsafe_cells: usize,
    /// Goal cells overruled by unsafe ones.
    pub goal_cells_overruled: usize,
    /// Free cells joined to a goal with no strictly descending neighbour.
    pub stall_cells: Vec<usize>,
    /// Free cells with no free path to a goal.
    pub unreachable_free_cells: usize,
    /// Free cells whose W the solver could not resolve.
    pub unresolved_cells: usize,
    /// Linear solver iterations of the one solve of the phase's key (cold for the first key,
    /// else warm-started from the field solved before it; see [`SolvedScenario`]).
    pub iterations: usize,
    /// Relative residual of that linear solve.
    pub relative_residual: f64,
}

/// The audit of all phases.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FieldAudit {
    /// One report per (goal, stretch of time).
    pub phases: Vec<PhaseReport>,
    /// Everything worth saying, most severe first.
    pub findings: Vec<Finding>,
    /// Stall cells summed over phases.
    pub stall_cells: usize,
    /// Unreachable free cells summed over phases.
    pub unreachable_free_cells: usize,
}

impl FieldAudit {
    /// Whether any finding is an error.
    pub fn has_errors(&self) -> bool {
        self.findings.iter().any(|f| f.severity == Severity::Error)
    }
}

/// Checks the solved field of every phase of the schedule, and the start points. Solves
/// nothing: a phase whose key recurs is reported for each of its stretches of time, from
/// the one solve of its key.
pub fn audit_fields(scenario: &SolvedScenario) -> FieldAudit {
    let problem = scenario.problem();
    let spec = &problem.schedule.spec;
    let mut phases = Vec::new();
    let mut findings = Vec::new();
    for phase in scenario.phases() {
        let goal = phase.goal;
        let solved = phase.solved;
        let field = &solved.field;
        let count = |k: CellKind| field.kinds().iter().filter(|&&c| c == k).count();
        let stalls = stall_cells(field);
        let when = format!(
            "goal {goal}, t in [{}, {}]",
            phase.t0,
            if phase.t1.is_finite() {
                phase.t1.to_string()
            } else {
                "inf".into()
            }
        );
        let ms = solved.mask_stats;
        if ms.goal_cells_overruled > 0 {
            findings.push(Finding {
                severity: Severity::Warning,
                check: "goal-overruled",
                message: format!(
                    "{when}: {} of {} goal cells are overruled by active unsafe regions (unsafe overrules goal)",
                    ms.goal_cells_overruled, ms.goal_cells_requested
                ),
            });
        }
        if !stalls.is_empty() {
            findings.push(Finding {
                severity: Severity::Error,
                check: "stall-cells",
                message: format!(
                    "{when}: {} free cells joined to the goal have no neighbour with smaller V as stored (first: cell {}); descent stalls there",
                    stalls.len(),
                    stalls[0]
                ),
            });
        }
        let s = &solved.stats;
        if !s.unresolved.is_empty() {
            findings.push(Finding {
                severity: Severity::Error,
                check: "unresolved-cells",
                message: format!(
                    "{when}: the solver could not resolve W in {} cells joined to the goal",
                    s.unresolved.len()
                ),
            });
        }
        if !s.unreachable.is_empty() {
            findings.push(Finding {
                severity: Severity::Warning,
                check: "unreachable-free-cells",
                message: format!(
                    "{when}: {} free cells have no free path to the goal (V = 1 there, no descent direction)",
                    s.unreachable.len()
                ),
            });
        }
        phases.push(PhaseReport {
            goal,
            t0: phase.t0,
            t1: phase.t1,
            active: spec
                .constraints
                .iter()
                .zip(&solved.key.active)
                .filter(|(_, on)| **on)
                .map(|(c, _)| c.source.clone())
                .collect(),
            free_cells: count(CellKind::Free),
            goal_cells: count(CellKind::Goal),
            unsafe_cells: count(CellKind::Unsafe),
            goal_cells_overruled: ms.goal_cells_overruled,
            stall_cells: stalls,
            unreachable_free_cells: s.unreachable.len(),
            unresolved_cells: s.unresolved.len(),
            iterations: s.iterations,
            relative_residual: s.relative_residual,
        });
        if goal == 0 && phase.t0 == 0.0 {
            check_starts(problem, field, &s.unreachable, &mut findings);
        }
    }
    for c in &spec.constraints {
        if c.region.is_empty() {
            findings.push(Finding {
                severity: Severity::Warning,
                check: "empty-region",
                message: format!("`{}` constrains an empty box: it has no effect", c.source),
            });
        }
    }
    // Regions that appear: the lookahead each has against the one the robot needs.
    findings.extend(super::lookahead::lookahead_findings(scenario).1);
    // Goals no run can reach in time at the speed bound.
    findings.extend(super::deadline::deadline_findings(scenario));
    findings.sort_by_key(|f| std::cmp::Reverse(f.severity));
    FieldAudit {
        stall_cells: phases.iter().map(|p| p.stall_cells.len()).sum(),
        unreachable_free_cells: phases.iter().map(|p| p.unreachable_free_cells).sum(),
        phases,
        findings,
    }
}

fn check_starts(
    problem: &Problem,
    field: &crate::field::Field,
    unreachable: &[usize],
    findings: &mut Vec<Finding>,
) {
    for (k, &p) in problem.scenario.starts.iter().enumerate() {
        let Some(idx) = problem.grid.cell_of(p.into()) else {
            findings.push(Finding {
                severity: Severity::Error,
                check: "start-outside",
                message: format!("start[{k}] = ({}, {}) is outside the workspace", p[0], p[1]),
            });
            continue;
        };
        if field.kinds()[idx] == CellKind::Unsafe {
            findings.push(Finding {
                severity: Severity::Error,
                check: "start-unsafe",
                message: format!(
                    "start[{k}] = ({}, {}) lies in an unsafe cell at t = 0; move it into a free cell",
                    p[0], p[1]
                ),
            });
        } else if unreachable.contains(&idx) {
            findings.push(Finding {
                severity: Severity::Error,
                check: "start-unreachable",
                message: format!(
                    "start[{k}] = ({}, {}) has no free path to the goal at t = 0",
                    p[0], p[1]
                ),
            });
        }
    }
}
