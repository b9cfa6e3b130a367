//! The lookahead a region that appears needs (docs/FILTERS.md, "Regions that appear"): the
//! loop leaves an appearing region along its escape field at the robot's speed, and must be
//! out of it (and of the robot's clearance around it) when its interval opens. The time the
//! robot needs is measured by running the loop's own escape from the centre of every cell
//! the region makes unsafe, plus the time to cross half a cell's diagonal at the speed bound
//! (a start anywhere in the cell) and one control period (the escape starts at the first
//! sample inside the region). A region whose lookahead is shorter is an error finding.

use super::field_audit::{Finding, Severity};
use crate::policy::PolicyKind;
use crate::problem::SolvedScenario;
use crate::scenario::PolicyConfig;
use crate::sim::{ClosedLoop, Nominal, SimOptions};

/// Escape steps tried from one cell before it counts as unable to leave.
pub const MAX_ESCAPE_STEPS: usize = 100_000;

/// What one appearing region needs, per phase where it is in the field.
#[derive(Clone, Debug, PartialEq)]
pub struct Lookahead {
    /// The constraint (index into the compiled specification).
    pub constraint: usize,
    /// Its interval's opening time (s).
    pub opens: f64,
    /// The time it is in the field before it opens (s): `min(lookahead, opens)`.
    pub has: f64,
    /// The time the robot needs to leave it from anywhere in it (s; ∞ if some cell cannot).
    pub needs: f64,
}

/// The lookahead every appearing region of `solved` has and needs, with a finding for each:
/// an error when it has less than it needs, else a line of information. Nothing when the
/// scenario's filter is `none` (no escape) or no region appears.
pub fn lookahead_findings(solved: &SolvedScenario) -> (Vec<Lookahead>, Vec<Finding>) {
    let problem = solved.problem();
    let sc = &problem.scenario;
    let schedule = &problem.schedule;
    let (mut out, mut findings) = (Vec::new(), Vec::new());
    if sc.filter.kind == crate::filter::FilterKind::None {
        return (out, findings);
    }
    let s = sc.filter.settings;
    let dt = s.dt();
    let speed = if s.speed().is_finite() {
        s.speed()
    } else {
        s.u_max()
    };
    let opts = SimOptions::stepper(sc.filter.kind, s, sc.filter.level, sc.policy.admittance);
    let cfg = PolicyConfig {
        kind: PolicyKind::Goal,
        ..sc.policy.clone()
    };
    let Ok(nominal) = Nominal::from_config(&cfg) else {
        return (out, findings);
    };
    let Ok(mut lp) = ClosedLoop::new(solved, &opts, nominal) else {
        return (out, findings);
    };
    let grid = &problem.grid;
    let half_diagonal = 0.5 * grid.cell() * std::f64::consts::SQRT_2;
    let mut needs_of: Vec<Option<f64>> = vec![None; schedule.spec.constraints.len()];
    for slot in 0..solved.fields().len() {
        let Some(escape) = solved.escape(slot) else {
            continue;
        };
        // The longest escape from a cell centre, in control steps.
        let mut worst = 0usize;
        for c in 0..grid.len() {
            if escape.mask.kind(c) != crate::grid::CellKind::Free {
                continue;
            }
            let (lo, hi) = grid.cell_square(c);
            let mut p = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
            let mut steps = 0;
            while lp.escaping(slot, p) && steps < MAX_ESCAPE_STEPS {
                match lp.filter_in(slot, p, [0.0, 0.0], 0.0) {
                    Ok(f) if f.next != p => p = f.next,
                    _ => {
                        steps = MAX_ESCAPE_STEPS;
                        break;
                    }
                }
                steps += 1;
            }
            worst = worst.max(steps);
        }
        let needs = if worst >= MAX_ESCAPE_STEPS {
            f64::INFINITY
        } else {
            worst as f64 * dt + half_diagonal / speed + dt
        };
        let key = &solved.fields()[slot].key;
        for (k, need) in needs_of.iter_mut().enumerate() {
            if key.active[k] && schedule.appears(k) {
                *need = Some(need.map_or(needs, |n: f64| n.max(needs)));
            }
        }
    }
    for (k, need) in needs_of.iter().enumerate() {
        if let Some(needs) = *need {
            let opens = schedule.spec.constraints[k].interval[0];
            out.push(Lookahead {
                constraint: k,
                opens,
                has: opens - schedule.window(k)[0],
                needs,
            });
        }
    }
    for l in &out {
        let source = &schedule.spec.constraints[l.constraint].source;
        if l.has < l.needs {
            let need = if l.needs.is_finite() {
                format!("{:.3} s", l.needs)
            } else {
                "more than any lookahead (some cell of it cannot be left)".to_owned()
            };
            let fix = if l.needs.is_finite() && l.needs <= l.opens {
                format!("raise `spec.lookahead` to at least {:.3}", l.needs)
            } else {
                "it opens too soon after t = 0 for any lookahead: open it later, make it smaller, or raise `robot.speed`".to_owned()
            };
            findings.push(Finding {
                severity: Severity::Error,
                check: "lookahead",
                message: format!(
                    "`{source}` opens at t = {} and is in the field {:.3} s before; the robot (speed {speed} m/s) needs {need} to leave it from its deepest cell: {fix}",
                    l.opens, l.has
                ),
            });
        } else {
            findings.push(Finding {
                severity: Severity::Info,
                check: "lookahead",
                message: format!(
                    "`{source}` opens at t = {} and is in the field {:.3} s before; the robot (speed {speed} m/s) needs {:.3} s to leave it from its deepest cell",
                    l.opens, l.has, l.needs
                ),
            });
        }
    }
    (out, findings)
}
