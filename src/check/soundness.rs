//! Compilation soundness (docs/COMPILE.md), as a property that both the property suite
//! (`properties/compile.rs`) and `hclbf audit --self-check` run:
//!
//! 1. whatever the audit accepts, the compiler compiles;
//! 2. a point that violates an active `G` constraint lies in an unsafe cell (every cell
//!    whose closed square holds it);
//! 3. every goal cell's square (shrunk by the compiler's slack) satisfies its `F` body;
//! 4. a run that respects the phase automaton — every sample in a cell its phase leaves
//!    safe, every goal reached in a goal cell within its window (a sequence's later steps
//!    counted from the step before), the phase following the goals reached — satisfies
//!    the whole formula (the STL Boolean semantics on the run's sampled trace).
//!
//! Formulas come from the whole AST — the structured shapes the fragments name (literal
//! conjunctions, their negations and disjunctions) and any formula of
//! [`crate::stl::strategy::arb_formula`] (every operator, until and unbounded intervals
//! included) as a body or as a conjunct — and are kept when the audit accepts them, so a
//! construct the audit starts to accept is exercised here without new test code. The
//! reference is the STL Boolean semantics ([`crate::stl::satisfied`] on a one-sample trace),
//! never the compiler's regions. The reference judges state formulas: an accepted conjunct
//! that is not `G` or `F` over a formula without temporal operators is reported as a
//! failure ("no reference"), so a new temporal construct cannot pass unjudged.

use std::fmt;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestError, TestRng, TestRunner};
use serde::Serialize;

use crate::compile::{CompileError, Progress, SQUARE_SLACK, Schedule, compile_formula};
use crate::grid::{CellKind, Grid};
use crate::stl::strategy::{SPATIAL, arb_boolean_over, arb_formula, arb_op};
use crate::stl::{
    CmpOp, Formula, FragmentClass, TimeInterval, Trace, audit, normalized, satisfied,
};

/// Lookahead of the schedules under test (s): keep-out regions enter the field early, so
/// the claim is checked on phases where a region is active before its interval.
pub const LOOKAHEAD: f64 = 0.5;

/// A constant: on the lattice of cell edges and centres (where rounding bites) or anywhere.
fn arb_const() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => (-8i32..=8).prop_map(|k| f64::from(k) * 0.125),
        1 => (-10i32..=10).prop_map(|k| f64::from(k) * 0.1),
        1 => -1.2..1.2f64,
    ]
}

fn arb_atom() -> impl Strategy<Value = Formula> {
    (prop_oneof![Just("x"), Just("y")], arb_op(), arb_const()).prop_map(|(v, op, c)| {
        Formula::Pred {
            var: v.to_string(),
            op,
            c,
        }
    })
}

fn and_all(items: Vec<Formula>) -> Formula {
    items
        .into_iter()
        .reduce(|a, b| Formula::And(Box::new(a), Box::new(b)))
        .expect("non-empty")
}

/// Scales every constant by 1/4, so that [`arb_formula`]'s integers and halves land on the
/// 0.125 m and 0.25 m lattices of the grids below.
fn rescaled(f: Formula) -> Formula {
    let r = |a: Box<Formula>| Box::new(rescaled(*a));
    match f {
        Formula::Pred { var, op, c } => Formula::Pred {
            var,
            op,
            c: c * 0.25,
        },
        Formula::True | Formula::False => f,
        Formula::Not(a) => Formula::Not(r(a)),
        Formula::And(a, b) => Formula::And(r(a), r(b)),
        Formula::Or(a, b) => Formula::Or(r(a), r(b)),
        Formula::Implies(a, b) => Formula::Implies(r(a), r(b)),
        Formula::Always(iv, a) => Formula::Always(iv, r(a)),
        Formula::Eventually(iv, a) => Formula::Eventually(iv, r(a)),
        Formula::Until(iv, a, b) => Formula::Until(iv, r(a), r(b)),
    }
}

/// Any formula of the AST over `x` and `y`, constants on the grid lattices.
fn arb_whole_ast() -> impl Strategy<Value = Formula> {
    arb_formula(SPATIAL, 3).prop_map(rescaled)
}

/// A box: a conjunction of one to four literals.
fn arb_box() -> impl Strategy<Value = Formula> + Clone {
    let lit = prop_oneof![
        3 => arb_atom(),
        1 => arb_atom().prop_map(|a| Formula::Not(Box::new(a))),
    ];
    proptest::collection::vec(lit, 1..=4).prop_map(and_all)
}

/// A box with room for cells: `x` and `y` each between two bounds on the 0.125 lattice,
/// 0.25 to 1 apart, each bound strict or not (sometimes one axis left free).
fn arb_region_box() -> impl Strategy<Value = Formula> + Clone {
    let axis = |var: &'static str| {
        (-8i32..=6, 2i32..=8, any::<bool>(), any::<bool>()).prop_map(move |(lo, w, s0, s1)| {
            let atom = |op, c| Formula::Pred {
                var: var.to_string(),
                op,
                c,
            };
            let (a, b) = (f64::from(lo) * 0.125, f64::from(lo + w) * 0.125);
            Formula::And(
                Box::new(atom(if s0 { CmpOp::Gt } else { CmpOp::Ge }, a)),
                Box::new(atom(if s1 { CmpOp::Lt } else { CmpOp::Le }, b)),
            )
        })
    };
    (axis("x"), axis("y"), 0u8..6).prop_map(|(x, y, mode)| match mode {
        0 => x,
        1 => y,
        _ => Formula::And(Box::new(x), Box::new(y)),
    })
}

fn or_all(items: Vec<Formula>) -> Formula {
    items
        .into_iter()
        .reduce(|a, b| Formula::Or(Box::new(a), Box::new(b)))
        .expect("non-empty")
}

/// A box: mostly one with room for cells, sometimes any conjunction of literals.
fn arb_some_box() -> impl Strategy<Value = Formula> + Clone {
    prop_oneof![3 => arb_region_box(), 1 => arb_box()]
}

/// A goal: one box or a disjunction of two or three.
fn arb_goal_boxes() -> impl Strategy<Value = Formula> {
    prop_oneof![
        3 => arb_some_box(),
        1 => proptest::collection::vec(arb_some_box(), 2..=3).prop_map(or_all),
    ]
}

/// A sequence `F[i₁](B₁ & F[i₂](B₂ [& F[i₃] B₃]))` of two or three steps, the last one a
/// goal (a box or a disjunction).
fn arb_sequence() -> impl Strategy<Value = Formula> {
    (
        proptest::collection::vec((arb_interval(), arb_some_box()), 1..=2),
        arb_interval(),
        arb_goal_boxes(),
    )
        .prop_map(|(steps, iv, last)| {
            steps.into_iter().rev().fold(
                Formula::Eventually(iv, Box::new(last)),
                |rest, (iv_k, b)| {
                    Formula::Eventually(iv_k, Box::new(Formula::And(Box::new(b), Box::new(rest))))
                },
            )
        })
}

/// A response `G[i₁](A -> F[i₂] (goal))`.
fn arb_response() -> impl Strategy<Value = Formula> {
    (
        arb_interval(),
        arb_some_box(),
        arb_interval(),
        arb_goal_boxes(),
    )
        .prop_map(|(i1, a, i2, g)| {
            Formula::Always(
                i1,
                Box::new(Formula::Implies(
                    Box::new(a),
                    Box::new(Formula::Eventually(i2, Box::new(g))),
                )),
            )
        })
}

/// A patrol `G[i₁] F[i₂] (goal)`.
fn arb_patrol() -> impl Strategy<Value = Formula> {
    (arb_interval(), arb_interval(), arb_goal_boxes())
        .prop_map(|(i1, i2, g)| Formula::Always(i1, Box::new(Formula::Eventually(i2, Box::new(g)))))
}

/// `φ U[a,b] ψ` with φ an `always` body (literals and keep-out boxes) and ψ a goal.
fn arb_until() -> impl Strategy<Value = Formula> {
    let left = prop_oneof![
        3 => arb_some_box().prop_map(|b| Formula::Not(Box::new(b))),
        1 => arb_box(),
        1 => (arb_box(), arb_some_box()).prop_map(|(a, b)| {
            Formula::And(Box::new(a), Box::new(Formula::Not(Box::new(b))))
        }),
    ];
    (left, arb_interval(), arb_goal_boxes())
        .prop_map(|(l, iv, r)| Formula::Until(iv, Box::new(l), Box::new(r)))
}

/// A body: the shapes the fragments name, drawn often enough that accepted formulas
/// exercise every construct, and any formula of the AST.
fn arb_body() -> impl Strategy<Value = Formula> {
    let conj = arb_box();
    prop_oneof![
        2 => conj.clone(),
        2 => conj.clone().prop_map(|c| Formula::Not(Box::new(c))),
        1 => proptest::collection::vec(conj, 2..=3).prop_map(or_all),
        2 => arb_boolean_body(),
        1 => arb_whole_ast(),
    ]
}

/// Any Boolean combination of atoms (no temporal operator), depth ≤ 3.
fn arb_boolean_body() -> impl Strategy<Value = Formula> {
    arb_boolean_over(arb_atom(), 3, 12, 3)
}

fn arb_interval() -> impl Strategy<Value = TimeInterval> {
    (0u32..=4, 1u32..=8).prop_map(|(a, w)| TimeInterval::bounded(f64::from(a), f64::from(a + w)))
}

/// One goal conjunct first (a specification without one is rejected by design), then one
/// to three more conjuncts: `G`/`F` over a body, a sequence, an until, or any formula of
/// the AST.
pub fn arb_spec() -> impl Strategy<Value = Formula> {
    let temporal =
        (prop::bool::weighted(0.75), arb_interval(), arb_body()).prop_map(|(g, iv, b)| {
            if g {
                Formula::Always(iv, Box::new(b))
            } else {
                Formula::Eventually(iv, Box::new(b))
            }
        });
    let conjunct = prop_oneof![
        8 => temporal,
        1 => arb_sequence(),
        1 => arb_until(),
        1 => arb_patrol(),
        1 => arb_response(),
        1 => arb_whole_ast(),
    ];
    let goal = prop_oneof![
        4 => (arb_interval(), arb_body()).prop_map(|(iv, b)| Formula::Eventually(iv, Box::new(b))),
        1 => arb_sequence(),
        1 => arb_until(),
        1 => arb_patrol(),
    ];
    (goal, proptest::collection::vec(conjunct, 1..=3)).prop_map(|(g, rest)| {
        rest.into_iter()
            .fold(g, |acc, c| Formula::And(Box::new(acc), Box::new(c)))
    })
}

/// Specifications for claim 4: a sequence, an until or a goal first, then up to two
/// conjuncts of every kind (`G` bodies included, so the rewrites are run too).
pub fn arb_automaton_spec() -> impl Strategy<Value = Formula> {
    let goal = prop_oneof![
        2 => arb_sequence(),
        2 => arb_until(),
        2 => arb_patrol(),
        1 => (arb_interval(), arb_goal_boxes())
            .prop_map(|(iv, b)| Formula::Eventually(iv, Box::new(b))),
    ];
    let keep_out = proptest::collection::vec(arb_region_box(), 1..=2)
        .prop_map(|bs| Formula::Not(Box::new(or_all(bs))));
    let conjunct = prop_oneof![
        2 => (arb_interval(), keep_out).prop_map(|(iv, b)| Formula::Always(iv, Box::new(b))),
        1 => (arb_interval(), arb_body()).prop_map(|(iv, b)| Formula::Always(iv, Box::new(b))),
        1 => arb_sequence(),
        1 => arb_until(),
        1 => arb_patrol(),
        3 => arb_response(),
        1 => (arb_interval(), arb_goal_boxes())
            .prop_map(|(iv, b)| Formula::Eventually(iv, Box::new(b))),
    ];
    (goal, proptest::collection::vec(conjunct, 0..=2))
        .prop_map(|(g, rest)| {
            rest.into_iter()
                .fold(g, |acc, c| Formula::And(Box::new(acc), Box::new(c)))
        })
        .prop_filter("outside the fragments", |f| {
            audit(f, None).class != FragmentClass::Outside
        })
}

/// The specifications the audit accepts.
pub fn arb_accepted() -> impl Strategy<Value = Formula> {
    arb_spec().prop_filter("outside the fragments", |f| {
        audit(f, None).class != FragmentClass::Outside
    })
}

/// A grid: origins and cells on and off the constants' lattice.
pub fn arb_grid() -> impl Strategy<Value = Grid> {
    (
        prop_oneof![Just(-1.0), Just(-0.75), -1.1..-0.4f64],
        prop_oneof![Just(-1.0), Just(-0.5), -1.1..-0.4f64],
        prop_oneof![Just(0.125), Just(0.1), Just(0.25), 0.05..0.3f64],
        4usize..=24,
        4usize..=24,
    )
        .prop_map(|(ox, oy, h, nx, ny)| Grid::new([ox, oy], h, [nx, ny]).expect("valid grid"))
}

/// A grid that covers the boxes of [`arb_region_box`] (`[-1, 1.5]²` at least), cells on
/// and off their lattice, for the runs of claim 4.
fn arb_cover_grid() -> impl Strategy<Value = Grid> {
    (
        prop_oneof![Just(-1.0), -1.2..-1.0f64],
        prop_oneof![Just(-1.0), -1.2..-1.0f64],
        prop_oneof![Just(0.125), Just(0.1), 0.06..0.15f64],
    )
        .prop_map(|(ox, oy, h)| {
            let n = ((1.6 - ox.max(oy)) / h).ceil() as usize;
            Grid::new([ox, oy], h, [n, n]).expect("valid grid")
        })
}

/// How a probe point is chosen: anywhere in the grid, on a cell corner, on the 0.125
/// lattice, or on (or one ulp beside) a constant of the formula.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointChoice {
    mode: u8,
    u: f64,
    v: f64,
    a: i32,
    b: i32,
}

fn arb_choice() -> impl Strategy<Value = PointChoice> {
    (0u8..5, 0.0..1.0f64, 0.0..1.0f64, -8i32..=8, -8i32..=8)
        .prop_map(|(mode, u, v, a, b)| PointChoice { mode, u, v, a, b })
}

fn constants(f: &Formula, axis: &str, out: &mut Vec<f64>) {
    match f {
        Formula::Pred { var, c, .. } if var == axis => out.push(*c),
        Formula::Pred { .. } | Formula::True | Formula::False => {}
        Formula::Not(a) | Formula::Always(_, a) | Formula::Eventually(_, a) => {
            constants(a, axis, out)
        }
        Formula::And(a, b)
        | Formula::Or(a, b)
        | Formula::Implies(a, b)
        | Formula::Until(_, a, b) => {
            constants(a, axis, out);
            constants(b, axis, out);
        }
    }
}

fn point_in(grid: &Grid, f: &Formula, sel: PointChoice) -> [f64; 2] {
    let PointChoice { mode, u, v, a, b } = sel;
    let o = grid.origin();
    let up = grid.upper();
    if mode >= 3 {
        let pick = |axis: &str, u: f64, nudge: i32| -> Option<f64> {
            let mut cs = Vec::new();
            constants(f, axis, &mut cs);
            let c = *cs.get((u * cs.len() as f64) as usize)?;
            Some(match nudge.rem_euclid(3) {
                0 => c,
                1 => c.next_up(),
                _ => c.next_down(),
            })
        };
        let x = pick("x", u, a).unwrap_or(o[0] + u * (up[0] - o[0]));
        let y = if mode == 3 {
            o[1] + v * (up[1] - o[1])
        } else {
            pick("y", v, b).unwrap_or(o[1] + v * (up[1] - o[1]))
        };
        return [x, y];
    }
    let [nx, ny] = grid.shape();
    match mode {
        0 => [o[0] + u * (up[0] - o[0]), o[1] + v * (up[1] - o[1])],
        1 => [
            o[0] + ((u * nx as f64).floor()) * grid.cell(),
            o[1] + ((v * ny as f64).floor()) * grid.cell(),
        ],
        _ => [f64::from(a) * 0.125, f64::from(b) * 0.125],
    }
}

/// The reference: the Boolean STL semantics of a state formula at `p`.
fn holds(body: &Formula, p: [f64; 2]) -> bool {
    let trace = Trace::new(
        1.0,
        vec![("x".into(), vec![p[0]]), ("y".into(), vec![p[1]])],
    )
    .expect("finite one-sample trace");
    satisfied(body, &trace).expect("body over x and y")[0]
}

fn is_temporal(f: &Formula) -> bool {
    match f {
        Formula::Pred { .. } | Formula::True | Formula::False => false,
        Formula::Always(..) | Formula::Eventually(..) | Formula::Until(..) => true,
        Formula::Not(a) => is_temporal(a),
        Formula::And(a, b) | Formula::Or(a, b) | Formula::Implies(a, b) => {
            is_temporal(a) || is_temporal(b)
        }
    }
}

fn conjuncts(f: &Formula, out: &mut Vec<Formula>) {
    match f {
        Formula::And(a, b) => {
            conjuncts(a, out);
            conjuncts(b, out);
        }
        other => out.push(other.clone()),
    }
}

/// Every conjunct must be `G[a,b]` or `F[a,b]` over a state formula for the reference to
/// judge it.
fn judgeable(f: &Formula) -> Result<(), String> {
    let mut parts = Vec::new();
    conjuncts(f, &mut parts);
    for c in &parts {
        let ok = match c {
            Formula::Always(iv, body) => {
                iv.hi.is_some()
                    && match &**body {
                        // A patrol: `G[a,b] F[c,d]` over a state formula.
                        Formula::Eventually(iv2, goal) => iv2.hi.is_some() && !is_temporal(goal),
                        // A response: `G[a,b](A -> F[c,d] B)` over state formulas.
                        Formula::Implies(trigger, then) => match &**then {
                            Formula::Eventually(iv2, goal) => {
                                iv2.hi.is_some() && !is_temporal(trigger) && !is_temporal(goal)
                            }
                            _ => false,
                        },
                        other => !is_temporal(other),
                    }
            }
            Formula::Eventually(iv, body) => iv.hi.is_some() && step_judgeable(body),
            Formula::Until(iv, left, right) => {
                iv.hi.is_some() && !is_temporal(left) && !is_temporal(right)
            }
            _ => false,
        };
        if !ok {
            return Err(format!(
                "no reference for the accepted conjunct `{c}`: the soundness reference judges bounded `G`/`F`/`U` over state formulas and sequences of `F` steps; extend src/check/soundness.rs for the new construct"
            ));
        }
    }
    Ok(())
}

/// A state formula, or one step of a sequence: state conjuncts and one bounded `F` over a
/// step.
fn step_judgeable(body: &Formula) -> bool {
    let mut parts = Vec::new();
    conjuncts(body, &mut parts);
    let nested: Vec<_> = parts.iter().filter(|p| is_temporal(p)).collect();
    match nested[..] {
        [] => true,
        [Formula::Eventually(iv, inner)] => iv.hi.is_some() && step_judgeable(inner),
        _ => false,
    }
}

/// What a goal's cells must satisfy, read from the goal's own STL text: the body of an
/// `F` (for a step of a sequence, its state conjuncts: the step's box), or the right side
/// of a `U`.
fn goal_body(source: &str) -> Result<Formula, String> {
    match crate::stl::parse(source) {
        Ok(Formula::Eventually(_, body)) => {
            let mut parts = Vec::new();
            conjuncts(&body, &mut parts);
            if parts.iter().any(is_temporal) {
                parts.retain(|p| !is_temporal(p));
                Ok(parts
                    .into_iter()
                    .reduce(|a, b| Formula::And(Box::new(a), Box::new(b)))
                    .unwrap_or(Formula::True))
            } else {
                Ok(*body)
            }
        }
        Ok(Formula::Until(_, _, right)) => Ok(*right),
        Ok(Formula::Always(_, body)) => match *body {
            Formula::Eventually(_, goal) => Ok(*goal),
            Formula::Implies(_, then) => match *then {
                Formula::Eventually(_, goal) => Ok(*goal),
                _ => Err(format!(
                    "goal source `{source}` is an implication without a response"
                )),
            },
            _ => Err(format!(
                "goal source `{source}` is an always without a patrol"
            )),
        },
        _ => Err(format!(
            "goal source `{source}` is not an eventually or an until"
        )),
    }
}

/// Every cell whose closed square (as the grid computes it) contains `p`.
fn cells_containing(grid: &Grid, p: [f64; 2]) -> Vec<usize> {
    (0..grid.len())
        .filter(|&i| {
            let (lo, hi) = grid.cell_square(i);
            (0..2).all(|k| lo[k] <= p[k] && p[k] <= hi[k])
        })
        .collect()
}

/// Claim 1: an accepted formula compiles.
pub fn check_compiles(f: &Formula) -> Result<(), String> {
    compile_formula(f)
        .map(|_| ())
        .map_err(|e| format!("audit accepts `{f}` but compile says: {e}"))
}

/// A case of claim 2: a formula, a grid, probe points, a time and a goal index.
#[derive(Clone, Debug)]
pub struct ViolationCase {
    /// The formula (accepted by the audit).
    pub formula: Formula,
    /// The grid.
    pub grid: Grid,
    /// How the probe points are chosen.
    pub points: Vec<PointChoice>,
    /// The time of the phase.
    pub t: f64,
    /// The goal index of the phase (clamped by the schedule).
    pub goal: usize,
}

/// The line a failing case of claim 2 or 3 prints: the formula, the grid, the phase and
/// the probes (`what`: their name).
fn write_case(
    f: &mut fmt::Formatter<'_>,
    formula: &Formula,
    grid: &Grid,
    t: f64,
    goal: usize,
    what: &str,
    probes: &dyn fmt::Debug,
) -> fmt::Result {
    write!(
        f,
        "formula `{formula}`, grid {:?} cell {} shape {:?}, t = {t}, goal {goal}, {what} {probes:?}",
        grid.origin(),
        grid.cell(),
        grid.shape(),
    )
}

impl fmt::Display for ViolationCase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let points: Vec<_> = self
            .points
            .iter()
            .map(|&s| point_in(&self.grid, &self.formula, s))
            .collect();
        write_case(
            f,
            &self.formula,
            &self.grid,
            self.t,
            self.goal,
            "points",
            &points,
        )
    }
}

/// Cases of claim 2.
pub fn arb_violation_case() -> impl Strategy<Value = ViolationCase> {
    (
        arb_accepted(),
        arb_grid(),
        proptest::collection::vec(arb_choice(), 1..48),
        prop_oneof![0.0..10.0f64, (0u32..=10).prop_map(f64::from)],
        0usize..3,
    )
        .prop_map(|(formula, grid, points, t, goal)| ViolationCase {
            formula,
            grid,
            points,
            t,
            goal,
        })
}

/// Claim 2: points that violate an active `G` body lie in unsafe cells. The bodies are
/// those of the formula the compiler compiles, after the audit's equivalence rewrites
/// (their equivalence is a property of its own, `properties/stl.rs`, against a naive
/// evaluator; claim 4 judges the formula as written).
pub fn check_violations(case: &ViolationCase) -> Result<(), String> {
    let f = &normalized(&case.formula);
    judgeable(f)?;
    let spec = compile_formula(f).map_err(|e| format!("accepted `{f}` does not compile: {e}"))?;
    let schedule = Schedule::new(spec, LOOKAHEAD);
    let key = schedule.key_at(case.t, case.goal);
    // The claim holds for the cells whether or not a goal cell survives.
    let (mask, _) = schedule.mask_unchecked(&case.grid, &key);
    let mut parts = Vec::new();
    conjuncts(f, &mut parts);
    for &sel in &case.points {
        let p = point_in(&case.grid, f, sel);
        if case.grid.cell_of(p.into()).is_none() {
            continue; // outside the grid: unsafe by the border convention
        }
        for c in &parts {
            // `G[a,b] φ`: φ during [a, b]. `φ U[a,b] ψ`: φ during [0, b] while ψ's goal is
            // current or ahead (found by its own text among the goals).
            let (lo, hi, body) = match c {
                // A patrol makes no cell unsafe.
                Formula::Always(_, body) if is_temporal(body) => continue,
                Formula::Always(iv, body) => {
                    (iv.lo, iv.hi.expect("judgeable intervals are bounded"), body)
                }
                Formula::Until(iv, left, _) => {
                    let printed = c.to_string();
                    let mine = schedule
                        .spec
                        .goals
                        .iter()
                        .rposition(|g| g.source == printed)
                        .ok_or_else(|| format!("no goal of the until `{c}` was compiled"))?;
                    if key.goal > mine {
                        continue;
                    }
                    (0.0, iv.hi.expect("judgeable intervals are bounded"), left)
                }
                _ => continue,
            };
            if !(lo <= case.t && case.t <= hi) || holds(body, p) {
                continue;
            }
            for idx in cells_containing(&case.grid, p) {
                if mask.kind(idx) != CellKind::Unsafe {
                    return Err(format!(
                        "p = {p:?} violates `{c}` at t = {} but cell {idx} is {:?}",
                        case.t,
                        mask.kind(idx)
                    ));
                }
            }
        }
    }
    Ok(())
}

/// A case of claim 3.
#[derive(Clone, Debug)]
pub struct GoalCase {
    /// The formula (accepted by the audit).
    pub formula: Formula,
    /// The grid.
    pub grid: Grid,
    /// The time of the phase.
    pub t: f64,
    /// The goal index (clamped by the schedule).
    pub goal: usize,
    /// Probe points inside each goal cell, as fractions of the shrunk square.
    pub probes: Vec<(f64, f64)>,
}

impl fmt::Display for GoalCase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_case(
            f,
            &self.formula,
            &self.grid,
            self.t,
            self.goal,
            "probes",
            &self.probes,
        )
    }
}

/// Cases of claim 3.
pub fn arb_goal_case() -> impl Strategy<Value = GoalCase> {
    (
        arb_accepted(),
        arb_grid(),
        0.0..16.0f64,
        0usize..3,
        proptest::collection::vec((0.0..1.0f64, 0.0..1.0f64), 4),
    )
        .prop_map(|(formula, grid, t, goal, probes)| GoalCase {
            formula,
            grid,
            t,
            goal,
            probes,
        })
}

/// Claim 3: every goal cell's square, shrunk by the slack, satisfies its `F` body (its
/// corners and the probes); the goals of the formula after the rewrites, as in claim 2.
pub fn check_goal_cells(case: &GoalCase) -> Result<(), String> {
    judgeable(&normalized(&case.formula))?;
    let spec = compile_formula(&case.formula)
        .map_err(|e| format!("accepted `{}` does not compile: {e}", case.formula))?;
    let schedule = Schedule::new(spec, LOOKAHEAD);
    let key = schedule.key_at(case.t, case.goal);
    let body = goal_body(&schedule.spec.goals[key.goal].source)?;
    let mask = match schedule.mask(&case.grid, &key, case.t) {
        Ok((m, _)) => m,
        Err(CompileError::EmptyGoal { .. }) => return Ok(()),
        Err(e) => return Err(e.to_string()),
    };
    let grid = &case.grid;
    let e = 2.0 * SQUARE_SLACK * grid.cell();
    for idx in (0..grid.len()).filter(|&i| mask.kind(i) == CellKind::Goal) {
        let (lo, hi) = grid.cell_square(idx);
        let (lo, hi) = ([lo[0] + e, lo[1] + e], [hi[0] - e, hi[1] - e]);
        let corners = [lo, hi, [lo[0], hi[1]], [hi[0], lo[1]]];
        let inner = case
            .probes
            .iter()
            .map(|&(u, v)| [lo[0] + u * (hi[0] - lo[0]), lo[1] + v * (hi[1] - lo[1])]);
        for p in corners.into_iter().chain(inner) {
            if !holds(&body, p) {
                return Err(format!("goal cell {idx} point {p:?} violates `{body}`"));
            }
        }
    }
    Ok(())
}

/// A case of claim 4: a formula, a grid, a sampling period and the choices that make a run
/// (one per sample, reused cyclically).
#[derive(Clone, Debug)]
pub struct RunCase {
    /// The formula (accepted by the audit).
    pub formula: Formula,
    /// The grid.
    pub grid: Grid,
    /// The sampling period (s): divides every interval bound of the generators (integers).
    pub dt: f64,
    /// Per sample: whether to reach the current goal now (if its window is open; it is
    /// reached at the window's last sample anyway), and where, as fractions that pick a
    /// cell and a point inside it.
    pub choices: Vec<(bool, f64, f64)>,
}

impl fmt::Display for RunCase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "formula `{}`, grid {:?} cell {} shape {:?}, period {} s, choices {:?}",
            self.formula,
            self.grid.origin(),
            self.grid.cell(),
            self.grid.shape(),
            self.dt,
            self.choices
        )
    }
}

/// Cases of claim 4.
pub fn arb_run_case() -> impl Strategy<Value = RunCase> {
    (
        arb_automaton_spec(),
        arb_cover_grid(),
        prop_oneof![Just(0.5), Just(0.25), Just(1.0)],
        proptest::collection::vec((prop::bool::weighted(0.3), 0.0..1.0f64, 0.0..1.0f64), 1..64),
    )
        .prop_map(|(formula, grid, dt, choices)| RunCase {
            formula,
            grid,
            dt,
            choices,
        })
}

/// What [`run_of`] made of a case.
#[derive(Clone, Debug, PartialEq)]
pub enum RunOutcome {
    /// A run that respects the automaton, with its samples.
    Run(Vec<[f64; 2]>),
    /// No such run from these choices (why): a phase with no cell to stand in, or a goal
    /// with no goal cell left; nothing to judge.
    Vacuous(String),
}

/// A point of cell `idx` from the fractions `(u, v)`: inside the square shrunk by `inset`
/// (as a fraction of the side), so that it lies in no other cell's closed square.
fn point_of_cell(grid: &Grid, idx: usize, u: f64, v: f64, inset: f64) -> [f64; 2] {
    let (lo, hi) = grid.cell_square(idx);
    let side = |k: usize, w: f64| {
        let d = hi[k] - lo[k];
        lo[k] + inset * d + w * (1.0 - 2.0 * inset) * d
    };
    [side(0, u), side(1, v)]
}

/// The run a case's choices make, by the automaton the compiler built: at each sample
/// `t = k·Δt` up to the horizon, the phase of `t` for the current goal; when the current
/// goal's window (counted from the step before, for a sequence) is open and the choice
/// says so, or at its last sample, a point of one of its goal cells (shrunk by the goal
/// slack), which reaches it; otherwise a point inside a cell the phase leaves safe.
pub fn run_of(case: &RunCase) -> Result<RunOutcome, String> {
    let f = &case.formula;
    let spec = compile_formula(f).map_err(|e| format!("accepted `{f}` does not compile: {e}"))?;
    let schedule = Schedule::new(spec, LOOKAHEAD);
    let grid = &case.grid;
    let samples = (schedule.spec.horizon() / case.dt).ceil() as usize + 1;
    let goal_inset = 4.0 * SQUARE_SLACK;
    let mut progress = Progress::new(&schedule.spec);
    let mut points = Vec::with_capacity(samples + 1);
    for k in 0..=samples {
        let t = k as f64 * case.dt;
        let (now, u, v) = case.choices[k % case.choices.len()];
        let goal = progress.goal();
        let key = schedule.key_at(t, goal);
        let (mask, _) = schedule.mask_unchecked(grid, &key);
        let pending = progress.reached()[goal].is_none();
        let window = progress.window(&schedule.spec);
        if pending && window.is_none_or(|[_, b]| t > b) {
            return Ok(RunOutcome::Vacuous(format!(
                "goal {goal} was not reached in time"
            )));
        }
        let reach =
            pending && window.is_some_and(|[a, b]| a <= t && t <= b && (now || t + case.dt > b));
        let cells: Vec<usize> = (0..grid.len())
            .filter(|&i| {
                if reach {
                    mask.kind(i) == CellKind::Goal
                } else {
                    mask.kind(i) != CellKind::Unsafe
                }
            })
            .collect();
        if cells.is_empty() {
            return Ok(RunOutcome::Vacuous(format!(
                "no {} cell at t = {t} for goal {goal}",
                if reach { "goal" } else { "safe" }
            )));
        }
        let pick = ((u * cells.len() as f64) as usize).min(cells.len() - 1);
        let frac = (u * cells.len() as f64).fract();
        let inset = if reach { goal_inset } else { 0.01 };
        let p = point_of_cell(grid, cells[pick], frac, v, inset);
        // As the loop does: a sample in one of the current goal's cells is a visit.
        progress.observe(
            &schedule.spec,
            t,
            p.into(),
            mask.kind(cells[pick]) == CellKind::Goal,
        );
        points.push(p);
    }
    if !progress.done() {
        return Ok(RunOutcome::Vacuous(
            "a goal was not reached by the horizon".into(),
        ));
    }
    Ok(RunOutcome::Run(points))
}

/// Claim 4: a run that respects the automaton ([`run_of`]) satisfies the formula as
/// written (before the audit's rewrites), by the STL Boolean semantics at `t = 0` on its
/// sampled trace.
pub fn check_runs(case: &RunCase) -> Result<(), String> {
    judgeable(&normalized(&case.formula))?;
    let RunOutcome::Run(points) = run_of(case)? else {
        return Ok(());
    };
    let trace = Trace::new(
        case.dt,
        vec![
            ("x".into(), points.iter().map(|p| p[0]).collect()),
            ("y".into(), points.iter().map(|p| p[1]).collect()),
        ],
    )
    .map_err(|e| format!("the run is not a trace: {e}"))?;
    let sat = satisfied(&case.formula, &trace).map_err(|e| e.to_string())?;
    if sat[0] {
        Ok(())
    } else {
        Err(format!(
            "the run respects the automaton but violates the formula: {points:?}"
        ))
    }
}

/// Settings of [`self_check`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SelfCheckSettings {
    /// Cases per property.
    pub cases: u32,
    /// Seed of the case generator (the same seed draws the same cases).
    pub seed: u64,
}

impl Default for SelfCheckSettings {
    /// 256 cases per property (the suite's default), seed 0.
    fn default() -> Self {
        SelfCheckSettings {
            cases: DEFAULT_CASES,
            seed: 0,
        }
    }
}

/// Cases per property by default (the property suite's count).
pub const DEFAULT_CASES: u32 = 256;

/// The outcome of one property.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PropertyOutcome {
    /// Its name.
    pub name: &'static str,
    /// What it claims.
    pub claim: &'static str,
    /// Cases that passed.
    pub passed: u32,
    /// The shrunk counterexample and what it violates, if the property failed; or why the
    /// run stopped (too many formulas rejected by the audit).
    pub failure: Option<String>,
}

/// The outcome of [`self_check`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SelfCheckReport {
    /// The settings.
    pub cases: u32,
    /// The seed.
    pub seed: u64,
    /// One entry per property.
    pub properties: Vec<PropertyOutcome>,
}

impl SelfCheckReport {
    /// Whether every property passed.
    pub fn passed(&self) -> bool {
        self.properties.iter().all(|p| p.failure.is_none())
    }
}

/// The proptest configuration of the suite and of the self-check: accepted formulas are a
/// fraction of the AST's, so rejections are many.
pub fn config(cases: u32) -> Config {
    Config {
        cases,
        max_global_rejects: 100_000,
        max_local_rejects: 1_000_000,
        failure_persistence: None,
        ..Config::default()
    }
}

fn run_property<T: fmt::Display + fmt::Debug + Clone>(
    name: &'static str,
    claim: &'static str,
    settings: &SelfCheckSettings,
    salt: u64,
    strategy: impl Strategy<Value = T>,
    check: impl Fn(&T) -> Result<(), String>,
) -> PropertyOutcome {
    let mut seed = [0u8; 32];
    for (k, chunk) in seed.chunks_mut(8).enumerate() {
        let word = settings
            .seed
            .wrapping_add(salt.wrapping_mul(0x9E37_79B9_7F4A_7C15))
            .rotate_left(16 * k as u32);
        chunk.copy_from_slice(&word.to_le_bytes());
    }
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &seed);
    let mut runner = TestRunner::new_with_rng(config(settings.cases), rng);
    let failure = match runner.run(&strategy, |case| check(&case).map_err(TestCaseError::fail)) {
        Ok(()) => None,
        Err(TestError::Fail(reason, case)) => Some(format!("{case}: {reason}")),
        Err(TestError::Abort(reason)) => Some(format!("stopped: {reason}")),
    };
    PropertyOutcome {
        name,
        claim,
        passed: if failure.is_none() { settings.cases } else { 0 },
        failure,
    }
}

/// Formulas shown by their printed form in a shrunk case.
#[derive(Clone, Debug)]
struct Printed(Formula);

impl fmt::Display for Printed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "formula `{}`", self.0)
    }
}

/// Runs the four soundness properties over `settings.cases` generated cases each and
/// returns their outcomes, with the shrunk counterexample of a failure.
pub fn self_check(settings: &SelfCheckSettings) -> SelfCheckReport {
    let properties = vec![
        run_property(
            "accepted-formulas-compile",
            "whatever the audit accepts, the compiler compiles",
            settings,
            1,
            arb_accepted().prop_map(Printed),
            |f| check_compiles(&f.0),
        ),
        run_property(
            "violations-lie-in-unsafe-cells",
            "a point violating an active G constraint lies in an unsafe cell",
            settings,
            2,
            arb_violation_case(),
            check_violations,
        ),
        run_property(
            "goal-cells-satisfy-their-box",
            "every goal cell satisfies its F box",
            settings,
            3,
            arb_goal_case(),
            check_goal_cells,
        ),
        run_property(
            "automaton-runs-satisfy-the-formula",
            "a run that respects the phase automaton satisfies the formula",
            settings,
            4,
            arb_run_case(),
            check_runs,
        ),
    ];
    SelfCheckReport {
        cases: settings.cases,
        seed: settings.seed,
        properties,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stl::parse;
    use proptest::strategy::ValueTree;

    fn grid() -> Grid {
        Grid::new([-1.0, -1.0], 0.125, [4, 4]).unwrap()
    }

    /// The shrunk failures the suite once found (counterexamples/proptest/compile.txt),
    /// kept as concrete cases: the strategies changed, so the persisted seeds no longer
    /// draw them.
    #[test]
    fn persisted_regressions() {
        for src in [
            "F[0,1] !(x == 0)",
            "F[0,1] (x >= 0 | !(x == 0))",
            "F[0,1] (x >= 0) & G[0,1] (x >= 0 & !(x >= 0 & x >= 0))",
        ] {
            let formula = parse(src).unwrap();
            assert_ne!(audit(&formula, None).class, FragmentClass::Outside, "{src}");
            check_compiles(&formula).unwrap();
            let every_corner: Vec<PointChoice> = (0..=4)
                .flat_map(|i| {
                    (0..=4).map(move |j| PointChoice {
                        mode: 1,
                        u: f64::from(i) / 4.0,
                        v: f64::from(j) / 4.0,
                        a: 0,
                        b: 0,
                    })
                })
                .collect();
            check_violations(&ViolationCase {
                formula: formula.clone(),
                grid: grid(),
                points: every_corner,
                t: 0.0,
                goal: 0,
            })
            .unwrap();
            check_goal_cells(&GoalCase {
                formula,
                grid: grid(),
                t: 0.0,
                goal: 0,
                probes: vec![(0.0, 0.0), (0.5, 0.5), (1.0, 0.0), (0.25, 0.75)],
            })
            .unwrap();
        }
    }

    /// The reference refuses what it cannot judge instead of passing it.
    #[test]
    fn temporal_bodies_have_no_reference() {
        let f = parse("F[0,1] (x >= 0) & G[0,2] (x >= 0 & F[0,1] (y >= 0))").unwrap();
        assert!(judgeable(&f).unwrap_err().contains("no reference"));
        let f = parse("F[0,1] (x >= 0) & G[0,2] !(y >= 0 & x <= 0.5)").unwrap();
        judgeable(&f).unwrap();
    }

    /// The reference is the STL semantics, closed bounds included.
    #[test]
    fn holds_is_the_stl_semantics() {
        let body = parse("!(x >= 0 & x <= 0.5)").unwrap();
        assert!(!holds(&body, [0.25, 0.0]));
        assert!(holds(&body, [0.75, 0.0]));
        assert!(!holds(&body, [0.5, 0.0]), "closed bound");
    }

    /// Claim 4 judges real runs: most cases make a run that reaches every goal, and the
    /// generator draws sequences and untils.
    #[test]
    fn most_automaton_cases_make_a_run() {
        let mut runner = TestRunner::new_with_rng(
            config(400),
            TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]),
        );
        let strategy = arb_run_case();
        let (mut runs, mut sequences, mut untils, mut patrols, mut responses) = (0, 0, 0, 0, 0);
        for _ in 0..400 {
            let case = strategy.new_tree(&mut runner).unwrap().current();
            let printed = case.formula.to_string();
            if let RunOutcome::Run(_) = run_of(&case).unwrap() {
                runs += 1;
                sequences += usize::from(printed.contains("and (eventually"));
                untils += usize::from(printed.contains("until"));
                patrols += usize::from(printed.contains("] eventually["));
                responses += usize::from(printed.contains("implies"));
            }
        }
        assert!(runs >= 200, "{runs} of 400 cases made a run");
        assert!(
            sequences >= 40 && untils >= 40 && patrols >= 40 && responses >= 40,
            "{sequences} sequences, {untils} untils, {patrols} patrols, {responses} responses"
        );
    }

    /// The claim-4 judge catches a run that ignores the until: it enters the box before
    /// the goal is reached.
    #[test]
    fn a_run_that_ignores_the_until_violates_it() {
        let f = parse("!(x >= 0 & x <= 0.5) U[0,2] (x <= -0.5)").unwrap();
        let trace = |xs: Vec<f64>| {
            Trace::new(
                1.0,
                vec![("y".into(), vec![0.0; xs.len()]), ("x".into(), xs)],
            )
            .unwrap()
        };
        assert!(satisfied(&f, &trace(vec![0.75, -0.75, 0.25])).unwrap()[0]);
        assert!(!satisfied(&f, &trace(vec![0.25, -0.75, 0.25])).unwrap()[0]);
    }

    #[test]
    fn self_check_runs_and_is_reproducible() {
        let s = SelfCheckSettings { cases: 8, seed: 5 };
        let a = self_check(&s);
        assert!(a.passed(), "{:?}", a.properties);
        assert_eq!(a.properties.len(), 4);
        assert!(a.properties.iter().all(|p| p.passed == 8));
        assert_eq!(self_check(&s), a);
    }
}
