//! The deadline findings of the audit: goals (and steps of a sequence) that no run can
//! reach in time at the speed bound, whatever the filter does.
//!
//! Every bound is a lower bound on travel time: the straight-line distance between the
//! boxes (goal cells lie inside their boxes, so no path between two goal cells is shorter)
//! divided by the largest speed a command can have, `min(speed, √2 · u_max)`. A finding is
//! therefore never a false alarm: the window cannot be met by any trajectory of the robot.

use super::field_audit::{Finding, Severity};
use crate::compile::{CompiledSpec, Region};
use crate::problem::SolvedScenario;

/// Distance between two regions' closed axis boxes (0 when they meet).
fn box_distance(a: &Region, b: &Region) -> f64 {
    let gap = |k: usize| {
        let (a0, a1) = (a.axes[k].lo.value, a.axes[k].hi.value);
        let (b0, b1) = (b.axes[k].lo.value, b.axes[k].hi.value);
        (b0 - a1).max(a0 - b1).max(0.0)
    };
    gap(0).hypot(gap(1))
}

/// Distance from a point to a region's closed axis box.
fn point_distance(p: [f64; 2], r: &Region) -> f64 {
    let gap = |k: usize| {
        let (lo, hi) = (r.axes[k].lo.value, r.axes[k].hi.value);
        (lo - p[k]).max(p[k] - hi).max(0.0)
    };
    gap(0).hypot(gap(1))
}

/// The least distance from any box of goal `from` to any box of goal `to`.
fn goal_distance(spec: &CompiledSpec, from: usize, to: usize) -> f64 {
    let mut d = f64::INFINITY;
    for a in &spec.goals[from].regions {
        for b in &spec.goals[to].regions {
            d = d.min(box_distance(a, b));
        }
    }
    d
}

/// The largest speed of any command of the scenario's filter.
pub fn top_speed(solved: &SolvedScenario) -> f64 {
    let s = solved.problem().scenario.filter.settings;
    s.speed().min(std::f64::consts::SQRT_2 * s.u_max())
}

/// The error finding of a goal that must follow an event (`after`) within `window` s but
/// lies `d` m away from where the event happens: `None` when `d / v` fits the window.
fn too_far(
    source: &str,
    window: f64,
    d: f64,
    v: f64,
    after: &str,
    lies: &str,
    from: &str,
) -> Option<Finding> {
    let needs = d / v;
    (needs > window).then(|| Finding {
        severity: Severity::Error,
        check: "deadline",
        message: format!(
            "`{source}` must be reached within {window} s of {after}, but {lies} {d:.4} m {from}: at least {needs:.3} s at the robot's top speed {v} m/s; widen the window, move the boxes closer or raise `robot.speed`"
        ),
    })
}

/// One error finding per goal that cannot be met: a later step of a sequence whose box
/// lies farther from the step before than its window allows, or a goal that, from a
/// scenario start and visiting the goals before it in order, cannot be reached by its
/// deadline.
pub fn deadline_findings(solved: &SolvedScenario) -> Vec<Finding> {
    let problem = solved.problem();
    let spec = &problem.schedule.spec;
    let v = top_speed(solved);
    let mut findings = Vec::new();
    for g in spec.goals.iter().filter(|g| g.response.is_some()) {
        let trigger = &g.response.as_ref().expect("filtered").trigger;
        let d = g
            .regions
            .iter()
            .map(|r| box_distance(trigger, r))
            .fold(f64::INFINITY, f64::min);
        findings.extend(too_far(
            &g.source,
            g.interval[1],
            d,
            v,
            "every sample in its trigger box",
            "its goal box lies",
            "from it",
        ));
    }
    for k in 1..spec.goals.len() {
        let g = &spec.goals[k];
        if !g.relative {
            continue;
        }
        let d = goal_distance(spec, k - 1, k);
        findings.extend(too_far(
            &g.source,
            g.interval[1],
            d,
            v,
            "the step before it",
            "its box lies",
            "from that step's box",
        ));
    }
    for &start in &problem.scenario.starts {
        // The earliest time each goal can be reached from `start`, visiting them in order.
        let mut earliest = 0.0f64;
        for k in 0..spec.ordered_goals() {
            let g = &spec.goals[k];
            let travel = if k == 0 {
                g.regions
                    .iter()
                    .map(|r| point_distance(start, r))
                    .fold(f64::INFINITY, f64::min)
            } else {
                goal_distance(spec, k - 1, k)
            } / v;
            let (reach, deadline) = if g.relative && k > 0 {
                (
                    earliest + travel.max(g.interval[0]),
                    earliest + g.interval[1],
                )
            } else {
                ((earliest + travel).max(g.interval[0]), g.interval[1])
            };
            // A patrol's first visit is checked like a goal's; it ends no earlier than
            // its last visit, at or after `until`.
            let done = g.patrol.map_or(reach, |p| reach.max(p.until));
            // A relative window that cannot be met is reported above, once.
            if reach > deadline && !g.relative {
                findings.push(Finding {
                    severity: Severity::Error,
                    check: "deadline",
                    message: format!(
                        "from the start ({}, {}), `{}` cannot be reached by t = {}: visiting the goals before it in order at the robot's top speed {v} m/s takes at least {reach:.3} s; widen its window, move the start or the boxes, or raise `robot.speed`",
                        start[0], start[1], g.source, g.interval[1]
                    ),
                });
                break;
            }
            earliest = done;
        }
    }
    findings
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stl::CmpOp;

    fn square(x: f64, y: f64, w: f64) -> Region {
        let mut r = Region::everything();
        r.restrict(0, CmpOp::Ge, x);
        r.restrict(0, CmpOp::Le, x + w);
        r.restrict(1, CmpOp::Ge, y);
        r.restrict(1, CmpOp::Le, y + w);
        r
    }

    #[test]
    fn distances_by_hand() {
        let a = square(0.0, 0.0, 0.1);
        assert_eq!(
            box_distance(&a, &square(0.4, 0.0, 0.1)),
            0.30000000000000004
        );
        assert_eq!(box_distance(&a, &square(0.05, 0.05, 0.1)), 0.0);
        assert!((box_distance(&a, &square(0.4, 0.5, 0.1)) - 0.5).abs() < 1e-12);
        assert_eq!(point_distance([0.05, 0.05], &a), 0.0);
        assert!((point_distance([-0.3, 0.5], &a) - 0.5).abs() < 1e-12);
    }
}
