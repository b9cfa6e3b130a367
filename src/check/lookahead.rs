//! The lookahead findings of the audit (docs/FILTERS.md, "Regions that appear"): for every
//! region that appears, the lookahead it has against the one the robot needs
//! ([`crate::sim::lookaheads`]); an error when it has less.

use super::field_audit::{Finding, Severity};
use crate::problem::SolvedScenario;
use crate::sim::{Lookahead, lookaheads};

/// The lookahead every appearing region of `solved` has and needs, with a finding for each:
/// an error when it has less than it needs, else a line of information.
pub fn lookahead_findings(solved: &SolvedScenario) -> (Vec<Lookahead>, Vec<Finding>) {
    let problem = solved.problem();
    let sc = &problem.scenario;
    let schedule = &problem.schedule;
    let s = sc.filter.settings;
    let speed = if s.speed().is_finite() {
        s.speed()
    } else {
        s.u_max()
    };
    let out = lookaheads(solved);
    let mut findings = Vec::new();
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
                    "`{source}` opens at t = {} and is in the field {:.3} s before; the robot (speed {speed} m/s) needs {need} to leave it from its deepest cell ({}): {fix}",
                    l.opens, l.has, how_known(l)
                ),
            });
        } else {
            findings.push(Finding {
                severity: Severity::Info,
                check: "lookahead",
                message: format!(
                    "`{source}` opens at t = {} and is in the field {:.3} s before; the robot (speed {speed} m/s) needs {:.3} s to leave it from its deepest cell ({})",
                    l.opens, l.has, l.needs, how_known(l)
                ),
            });
        }
    }
    (out, findings)
}

/// How the needed time is known, in words.
fn how_known(l: &Lookahead) -> String {
    if l.proved {
        format!(
            "proved: straight escapes, {:.3} s from the farthest point",
            l.geometric
        )
    } else if l.modified_steps > 0 {
        format!(
            "measured from cell centres: the filter slowed {} escape step(s) near regions that stay",
            l.modified_steps
        )
    } else {
        "measured from cell centres: one step at the speed bound is longer than half a cell"
            .to_owned()
    }
}
