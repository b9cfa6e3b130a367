//! From a formula of the fragments to timed regions: keep-out and keep-in constraints from
//! `G` (and from the left side of `U`, released when its goal is reached), goal regions
//! from `F` (and from the right side of `U`), the steps of a sequence as goals whose
//! windows count from the previous step.

use serde::Serialize;

use super::region::{AXES, Region};
use crate::stl::{CmpOp, Formula, TimeInterval};

/// What an always-constraint forbids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ConstraintKind {
    /// `G[a,b] !(box)`: every cell whose closed square meets the box is unsafe.
    KeepOut,
    /// `G[a,b](box)`: every cell not entirely inside the box is unsafe.
    KeepIn,
}

/// One `G[a,b]` conjunct.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Constraint {
    /// Keep-out or keep-in.
    pub kind: ConstraintKind,
    /// The box.
    pub region: Region,
    /// `[a, b]` in seconds.
    pub interval: [f64; 2],
    /// The conjunct as printed STL.
    pub source: String,
    /// For the left side of `φ U[a,b] ψ`: the index (into [`CompiledSpec::goals`]) of the
    /// goal ψ whose reaching releases the constraint (it is active while that goal or an
    /// earlier one is current). `None`: active over its whole interval.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub released_by: Option<usize>,
}

/// One `F[a,b]` conjunct (or one step of a sequence, or the right side of a `U`): reach
/// one of the boxes at some time in `[a, b]`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Goal {
    /// The alternative boxes (a disjunction under `F`).
    pub regions: Vec<Region>,
    /// `[a, b]` in seconds; counted from the time the previous goal was reached when
    /// `relative`.
    pub interval: [f64; 2],
    /// The conjunct as printed STL (for a later step of a sequence: that step,
    /// `F[c,d](...)`).
    pub source: String,
    /// A later step of a sequence `F[a,b](A & F[c,d] B)`: the window `[c, d]` counts from
    /// the time the previous goal (this one's index − 1, the step before it) was reached.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub relative: bool,
    /// A patrol `G[a,b] F[c,d] B`: `interval` is the first visit's window `[a + c, a + d]`,
    /// and the visits go on (each within `every` of the one before) until one at or after
    /// `until`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub patrol: Option<Patrol>,
    /// A response `G[a,b](A → F[c,d] B)`: `interval` is `[c, d]`, counted from each time
    /// the run is in the trigger box `A` during `[a, b]`. Responses come after every other
    /// goal in [`CompiledSpec::goals`] and interrupt them while an obligation is pending.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub response: Option<Response>,
}

/// The trigger of a response `G[a,b](A → F[c,d] B)`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Response {
    /// The box `A` whose every sample (during `window`) obliges a visit to the goal.
    pub trigger: Region,
    /// `[a, b]`: when a sample in `A` is a trigger.
    pub window: [f64; 2],
}

/// The recurrence of a patrol `G[a,b] F[c,d] B`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Patrol {
    /// The longest gap between two visits, `d − c` (s).
    pub every: f64,
    /// The patrol is complete at its first visit at or after `b + c` (s).
    pub until: f64,
}

/// The regions of a specification; goals in the order they are visited: by deadline, the
/// steps of a sequence one after the other at the place of its first step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CompiledSpec {
    /// Always-constraints.
    pub constraints: Vec<Constraint>,
    /// Eventually-goals, sorted by deadline `b` (ties keep formula order); a sequence's
    /// steps in order, at the place of its first step's deadline.
    pub goals: Vec<Goal>,
}

impl CompiledSpec {
    /// How many goals are pursued in order (the rest are responses).
    pub fn ordered_goals(&self) -> usize {
        self.goals
            .iter()
            .take_while(|g| g.response.is_none())
            .count()
    }

    /// Every goal change the automaton can make: from one ordered goal to the next, and
    /// between any goal and a response (a response interrupts whatever is current, and
    /// hands back to it).
    pub fn goal_changes(&self) -> Vec<(usize, usize)> {
        let n = self.ordered_goals();
        let mut out: Vec<(usize, usize)> = (1..n).map(|g| (g - 1, g)).collect();
        for r in n..self.goals.len() {
            for g in 0..self.goals.len() {
                if g != r {
                    out.push((g, r));
                    out.push((r, g));
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The latest time goal `k` can be reached: its deadline, plus the deadlines of the
    /// steps before it when it is a later step of a sequence.
    pub fn latest_deadline(&self, k: usize) -> f64 {
        let g = &self.goals[k];
        if let Some(r) = &g.response {
            // The last trigger, at the end of its window, plus the delay.
            r.window[1] + g.interval[1]
        } else if let Some(p) = g.patrol {
            // The last visit is at or after `until`, within `every` of the one before it.
            p.until + p.every
        } else if g.relative && k > 0 {
            self.latest_deadline(k - 1) + g.interval[1]
        } else {
            g.interval[1]
        }
    }

    /// The time by which the specification is decided: the latest interval end over every
    /// constraint and every goal (sequences summed along their steps).
    pub fn horizon(&self) -> f64 {
        (0..self.goals.len())
            .map(|k| self.latest_deadline(k))
            .chain(self.constraints.iter().map(|c| c.interval[1]))
            .fold(0.0, f64::max)
    }

    /// The window of goal `k` in absolute time, given the time each goal was reached so far
    /// (`reached[j]`): `None` for a later step of a sequence whose previous step was not
    /// reached (it can no longer be met).
    pub fn goal_window(&self, k: usize, reached: &[Option<f64>]) -> Option<[f64; 2]> {
        let g = &self.goals[k];
        if g.response.is_some() {
            // Counted from its triggers, which only the run knows (`Progress`).
            return None;
        }
        if !g.relative || k == 0 {
            return Some(g.interval);
        }
        let t = reached.get(k - 1).copied().flatten()?;
        Some([t + g.interval[0], t + g.interval[1]])
    }
}

/// Why a formula cannot be compiled into regions.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CompileError {
    /// A subformula is outside the fragments the compiler handles; `hclbf audit` explains.
    #[error(
        "`{subformula}` cannot be compiled: {reason} (run `hclbf audit` for the fragment rules)"
    )]
    Unsupported {
        /// The offending subformula, printed.
        subformula: String,
        /// Why.
        reason: String,
    },
    /// The specification has no `F` conjunct, so there is nothing for V = 0.
    #[error(
        "the specification has no goal: add an `F[a,b](box)` conjunct (the field needs at least one goal cell)"
    )]
    NoGoal,
    /// No cell of the grid is a goal cell in this phase.
    #[error("goal `{goal}` holds no goal cell at t = {t}: {why}")]
    EmptyGoal {
        /// The goal conjunct.
        goal: String,
        /// The time of the phase.
        t: f64,
        /// Which of the two reasons, with the fix.
        why: String,
    },
}

fn unsupported(f: &Formula, reason: &str) -> CompileError {
    CompileError::Unsupported {
        subformula: f.to_string(),
        reason: reason.to_owned(),
    }
}

/// Compiles a formula: a conjunction of `G[a,b]`, `F[a,b]` (sequences included) and
/// `φ U[a,b] ψ` conjuncts over boxes, after the audit's equivalence rewrites
/// ([`crate::stl::audit::normalized`]).
pub fn compile_formula(f: &Formula) -> Result<CompiledSpec, CompileError> {
    let f = crate::stl::audit::normalized(f);
    let mut conjuncts = Vec::new();
    flatten_and(&f, &mut conjuncts);
    let mut constraints = Vec::new();
    // Goals as chains (a sequence's steps; one goal otherwise), sorted by the first
    // step's deadline below; `released` names a chain for the until constraints.
    let mut chains: Vec<Vec<Goal>> = Vec::new();
    let mut released: Vec<(usize, usize)> = Vec::new();
    let mut responses: Vec<Goal> = Vec::new();
    for c in conjuncts {
        match c {
            Formula::True => {}
            Formula::Always(i, body) => {
                let [a, b] = bounded(c, i)?;
                if let Formula::Eventually(j, goal) = &**body {
                    // A patrol: visits of the goal that meet every window [t + c, t + d].
                    let [c0, d0] = bounded(body, j)?;
                    chains.push(vec![Goal {
                        regions: boxes(goal)?,
                        interval: [a + c0, a + d0],
                        source: c.to_string(),
                        relative: false,
                        patrol: Some(Patrol {
                            every: d0 - c0,
                            until: b + c0,
                        }),
                        response: None,
                    }]);
                } else if let Formula::Implies(trigger, then) = &**body
                    && let Formula::Eventually(j, goal) = &**then
                {
                    // A response: every sample in the trigger box obliges a visit.
                    responses.push(Goal {
                        regions: boxes(goal)?,
                        interval: bounded(then, j)?,
                        source: c.to_string(),
                        relative: false,
                        patrol: None,
                        response: Some(Response {
                            trigger: literal_box(trigger)?,
                            window: [a, b],
                        }),
                    });
                } else {
                    always_constraints(c, body, [a, b], &mut constraints)?;
                }
            }
            Formula::Eventually(i, body) => {
                let interval = bounded(c, i)?;
                let mut chain = Vec::new();
                sequence(c, body, interval, false, &mut chain)?;
                chains.push(chain);
            }
            Formula::Until(i, left, right) => {
                let [a, b] = bounded(c, i)?;
                let first = constraints.len();
                // The left side holds from 0 (the formula's time) until the goal is met.
                always_constraints(c, left, [0.0, b], &mut constraints)?;
                released.extend((first..constraints.len()).map(|k| (k, chains.len())));
                chains.push(vec![Goal {
                    regions: boxes(right)?,
                    interval: [a, b],
                    source: c.to_string(),
                    relative: false,
                    patrol: None,
                    response: None,
                }]);
            }
            _ => {
                return Err(unsupported(
                    c,
                    "each conjunct must be one bounded G[a,b], F[a,b] or U[a,b] over boxes",
                ));
            }
        }
    }
    if chains.is_empty() {
        return Err(CompileError::NoGoal);
    }
    if !responses.is_empty() && !released.is_empty() {
        return Err(CompileError::Unsupported {
            subformula: f.to_string(),
            reason: "an until and a response in one specification are not compiled yet (a response interrupts the goals, which would release the until's constraints)".into(),
        });
    }
    let mut order: Vec<usize> = (0..chains.len()).collect();
    order.sort_by(|&a, &b| chains[a][0].interval[1].total_cmp(&chains[b][0].interval[1]));
    // Where each chain's last step lands once flattened: reaching it releases the chain's
    // until constraints.
    let mut last_index = vec![0; chains.len()];
    let mut goals = Vec::new();
    for &ci in &order {
        goals.extend(chains[ci].iter().cloned());
        last_index[ci] = goals.len() - 1;
    }
    for (k, ci) in released {
        constraints[k].released_by = Some(last_index[ci]);
    }
    goals.extend(responses);
    Ok(CompiledSpec { constraints, goals })
}

/// The constraints of a `G` body (or of the left side of a `U`): the literals make one
/// keep-in box, each negated box a keep-out box (`G(l₁ ∧ … ∧ ¬B₁ ∧ …)` is
/// `G(l₁ ∧ …) ∧ G ¬B₁ ∧ …`).
fn always_constraints(
    c: &Formula,
    body: &Formula,
    interval: [f64; 2],
    constraints: &mut Vec<Constraint>,
) -> Result<(), CompileError> {
    let mut parts = Vec::new();
    flatten_and(body, &mut parts);
    let mut literals = Region::everything();
    let mut any_literal = false;
    for part in parts {
        match add_literals(part, &mut literals) {
            Ok(()) => any_literal = true,
            Err(literal_err) => match part {
                Formula::Not(inner) => constraints.push(Constraint {
                    kind: ConstraintKind::KeepOut,
                    region: literal_box(inner).map_err(|_| literal_err)?,
                    interval,
                    source: c.to_string(),
                    released_by: None,
                }),
                _ => return Err(literal_err),
            },
        }
    }
    if any_literal {
        constraints.push(Constraint {
            kind: ConstraintKind::KeepIn,
            region: literals,
            interval,
            source: c.to_string(),
            released_by: None,
        });
    }
    Ok(())
}

/// The goals of an `F[a,b]` body: a disjunction of boxes, or one step of a sequence, a
/// box and one nested `F[c,d]` whose goals follow it with windows relative to it.
fn sequence(
    c: &Formula,
    body: &Formula,
    interval: [f64; 2],
    relative: bool,
    chain: &mut Vec<Goal>,
) -> Result<(), CompileError> {
    let mut parts = Vec::new();
    flatten_and(body, &mut parts);
    let (nested, literals): (Vec<&Formula>, Vec<&Formula>) = parts
        .into_iter()
        .partition(|p| matches!(p, Formula::Eventually(..)));
    match nested[..] {
        [] => {
            chain.push(Goal {
                regions: boxes(body)?,
                interval,
                source: c.to_string(),
                relative,
                patrol: None,
                response: None,
            });
            Ok(())
        }
        [next @ Formula::Eventually(i, rest)] => {
            let mut region = Region::everything();
            for l in literals {
                add_literals(l, &mut region)?;
            }
            chain.push(Goal {
                regions: vec![region],
                interval,
                source: c.to_string(),
                relative,
                patrol: None,
                response: None,
            });
            let inner = bounded(next, i)?;
            sequence(next, rest, inner, true, chain)
        }
        _ => Err(unsupported(
            body,
            "a step of a sequence is one box and at most one nested F[c,d]",
        )),
    }
}

/// A goal's boxes: a disjunction of boxes.
fn boxes(body: &Formula) -> Result<Vec<Region>, CompileError> {
    let mut alternatives = Vec::new();
    flatten_or(body, &mut alternatives);
    alternatives.into_iter().map(literal_box).collect()
}

fn flatten_and<'a>(f: &'a Formula, out: &mut Vec<&'a Formula>) {
    match f {
        Formula::And(a, b) => {
            flatten_and(a, out);
            flatten_and(b, out);
        }
        _ => out.push(f),
    }
}

fn flatten_or<'a>(f: &'a Formula, out: &mut Vec<&'a Formula>) {
    match f {
        Formula::Or(a, b) => {
            flatten_or(a, out);
            flatten_or(b, out);
        }
        _ => out.push(f),
    }
}

fn bounded(f: &Formula, i: &TimeInterval) -> Result<[f64; 2], CompileError> {
    match i.hi {
        Some(hi) if i.lo.is_finite() && hi.is_finite() && 0.0 <= i.lo && i.lo <= hi => {
            Ok([i.lo, hi])
        }
        _ => Err(unsupported(
            f,
            "the interval must be bounded, [a,b] with 0 <= a <= b",
        )),
    }
}

/// The box where a conjunction of literals (atoms and negated atoms on `x`/`y`) holds; a
/// `!=` literal (written `x != c` or `!(x == c)`) removes a line from it.
fn literal_box(f: &Formula) -> Result<Region, CompileError> {
    let mut region = Region::everything();
    add_literals(f, &mut region)?;
    Ok(region)
}

fn add_literals(f: &Formula, region: &mut Region) -> Result<(), CompileError> {
    match f {
        Formula::True => Ok(()),
        Formula::And(a, b) => {
            add_literals(a, region)?;
            add_literals(b, region)
        }
        Formula::Pred { var, op, c } => add_atom(f, var, *op, *c, region),
        Formula::Not(inner) => match &**inner {
            Formula::Pred { var, op, c } => add_atom(f, var, op.negate(), *c, region),
            Formula::Not(atom) => add_literals(atom, region),
            _ => Err(unsupported(
                f,
                "only atoms may be negated inside a box (write !(A & B) only directly under G)",
            )),
        },
        _ => Err(unsupported(
            f,
            "a box is a conjunction of atoms `x op c` / `y op c` and negated atoms",
        )),
    }
}

fn add_atom(
    f: &Formula,
    var: &str,
    op: CmpOp,
    c: f64,
    region: &mut Region,
) -> Result<(), CompileError> {
    let axis = AXES.iter().position(|a| *a == var).ok_or_else(|| {
        unsupported(
            f,
            &format!("the variable `{var}` is not a workspace axis (use x or y)"),
        )
    })?;
    region.restrict(axis, op, c);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stl::parse;

    fn compile(s: &str) -> Result<CompiledSpec, CompileError> {
        compile_formula(&parse(s).unwrap())
    }

    #[test]
    fn tabletop_spec() {
        let c = compile(
            "F[0,30](x >= 0.20 & x <= 0.30 & y >= 0.20 & y <= 0.30) & G[0,30] !(x >= -0.10 & x <= 0.05 & y >= -0.05 & y <= 0.15)",
        )
        .unwrap();
        assert_eq!(c.goals.len(), 1);
        assert_eq!(c.constraints.len(), 1);
        assert_eq!(c.constraints[0].kind, ConstraintKind::KeepOut);
        assert!(
            c.constraints[0]
                .region
                .contains(crate::geometry::point(0.0, 0.0))
        );
        assert!(
            !c.constraints[0]
                .region
                .contains(crate::geometry::point(0.06, 0.0))
        );
        assert!(c.goals[0].regions[0].contains(crate::geometry::point(0.25, 0.25)));
    }

    #[test]
    fn goals_sorted_by_deadline_and_disjunctions() {
        let c = compile("F[0,20](x > 0.5) & F[0,10](x < -0.5 | y < -0.5)").unwrap();
        assert_eq!(c.goals[0].interval, [0.0, 10.0]);
        assert_eq!(c.goals[0].regions.len(), 2);
    }

    #[test]
    fn a_sequence_is_a_chain_of_relative_goals() {
        let c = compile(
            "F[0,40] (x > 0.9) & F[0,20] (x < 0.1 & F[2,10] (y > 0.5 & F[0,5] (y < -0.5)))",
        )
        .unwrap();
        // The chain sorts by its first step's deadline (20 < 40) and keeps its order.
        let windows: Vec<_> = c.goals.iter().map(|g| (g.interval, g.relative)).collect();
        assert_eq!(
            windows,
            [
                ([0.0, 20.0], false),
                ([2.0, 10.0], true),
                ([0.0, 5.0], true),
                ([0.0, 40.0], false)
            ]
        );
        assert!(c.goals[0].regions[0].contains(crate::geometry::point(0.0, 7.0)));
        assert!(!c.goals[0].regions[0].contains(crate::geometry::point(0.2, 0.0)));
        assert!(c.goals[1].regions[0].contains(crate::geometry::point(3.0, 0.6)));
        assert!(c.goals[2].regions[0].contains(crate::geometry::point(3.0, -0.6)));
        assert_eq!(c.latest_deadline(2), 35.0);
        assert_eq!(c.horizon(), 40.0);
        assert_eq!(
            c.goal_window(1, &[Some(4.0), None, None, None]),
            Some([6.0, 14.0])
        );
        assert_eq!(c.goal_window(1, &[None, None, None, None]), None);
        assert_eq!(
            c.goal_window(3, &[None, None, None, None]),
            Some([0.0, 40.0])
        );
    }

    #[test]
    fn until_constraints_are_released_by_their_goal() {
        let c = compile(
            "F[0,5] (x > 0.9) & !(x > 0.4 & x < 0.6) U[1,15] (y > 0.5 | y < -0.5) & G[0,30] !(y > 2)",
        )
        .unwrap();
        assert_eq!(c.goals.len(), 2);
        assert_eq!(c.goals[1].regions.len(), 2);
        assert_eq!(c.goals[1].interval, [1.0, 15.0]);
        let until = &c.constraints[0];
        assert_eq!(until.kind, ConstraintKind::KeepOut);
        assert_eq!(until.interval, [0.0, 15.0]);
        assert_eq!(until.released_by, Some(1));
        assert_eq!(c.constraints[1].released_by, None);
    }

    #[test]
    fn a_patrol_is_one_recurring_goal() {
        let c = compile("G[10,30] F[2,5] (x > 0.5 | y > 0.5) & F[0,4] (x < 0)").unwrap();
        assert_eq!(c.goals.len(), 2);
        let p = &c.goals[1];
        assert_eq!(p.interval, [12.0, 15.0], "the first visit: [a + c, a + d]");
        assert_eq!(
            p.patrol,
            Some(Patrol {
                every: 3.0,
                until: 32.0
            })
        );
        assert_eq!(p.regions.len(), 2);
        assert!(c.constraints.is_empty(), "a patrol makes no cell unsafe");
        assert_eq!(c.latest_deadline(1), 35.0);
    }

    #[test]
    fn rewrites_are_compiled() {
        // `G !(A | B)` is two keep-out boxes.
        let c =
            compile("F[0,5] (x > 0.9) & G[0,5] !((x > 0 & x < 0.1) | (y > 0 & y < 0.1))").unwrap();
        assert_eq!(c.constraints.len(), 2);
        assert!(
            c.constraints
                .iter()
                .all(|k| k.kind == ConstraintKind::KeepOut)
        );
    }

    #[test]
    fn rejections() {
        assert_eq!(
            compile("G[0,5] !(x > 1)").unwrap_err(),
            CompileError::NoGoal
        );
        for s in [
            "F[0,5](z > 1)",
            "F[0,5] G[0,1] (x > 1)",
            "F[0,5] (x > 1 & F[0,1] (y > 1) & F[0,1] (y < 0))",
            "G (x > 1) & F[0,1](x > 2)",
            "x > 1 & F[0,1](x > 2)",
        ] {
            assert!(
                matches!(compile(s), Err(CompileError::Unsupported { .. })),
                "{s}"
            );
        }
    }
}
