//! Proptest strategies for formulas and traces, public so that every suite (differential
//! tests, benchmarks' sanity checks) draws from the same distributions.
//!
//! Constants and samples share a small grid of values (integers and halves) most of the
//! time, so ties — the cases that separate `>` from `>=` and that stress the sliding
//! window — are common; the rest are arbitrary finite floats. Time bounds are whole
//! seconds, hence multiples of both periods [`arb_trace`] uses (1 s and 0.5 s), and reach
//! past the end of short traces.

use std::ops::Range;

use proptest::prelude::*;

use super::ast::{CmpOp, Formula, TimeInterval};
use super::trace::Trace;

/// A finite constant or sample value, often on a coarse grid so that ties occur.
pub fn arb_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => (-4i32..=4).prop_map(f64::from),
        2 => (-8i32..=8).prop_map(|k| f64::from(k) * 0.5),
        1 => -100.0..100.0f64,
    ]
}

/// Any comparison operator.
pub fn arb_op() -> impl Strategy<Value = CmpOp> {
    prop_oneof![
        Just(CmpOp::Ge),
        Just(CmpOp::Gt),
        Just(CmpOp::Le),
        Just(CmpOp::Lt),
        Just(CmpOp::Eq),
        Just(CmpOp::Ne),
    ]
}

/// A predicate `var op c` over one of `vars`.
pub fn arb_pred(
    vars: &'static [&'static str],
    ops: impl Strategy<Value = CmpOp>,
) -> impl Strategy<Value = Formula> {
    (proptest::sample::select(vars), ops, arb_value()).prop_map(|(var, op, c)| Formula::Pred {
        var: var.to_string(),
        op,
        c,
    })
}

/// Boolean combinations (`!`, `&`, `|`, `->`, no temporal operator) of `leaf`, nested as
/// `prop_recursive(depth, size, branch)` allows.
pub fn arb_boolean_over(
    leaf: impl Strategy<Value = Formula> + 'static,
    depth: u32,
    size: u32,
    branch: u32,
) -> impl Strategy<Value = Formula> {
    leaf.prop_recursive(depth, size, branch, |inner| {
        prop_oneof![
            inner.clone().prop_map(|a| Formula::Not(Box::new(a))),
            (inner.clone(), inner.clone())
                .prop_map(|(a, b)| Formula::And(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Formula::Or(Box::new(a), Box::new(b))),
            (inner.clone(), inner).prop_map(|(a, b)| Formula::Implies(Box::new(a), Box::new(b))),
        ]
    })
}

/// A bounded interval `[a, a + w]` in whole seconds (`w = 0` included).
pub fn arb_bounded_interval() -> impl Strategy<Value = TimeInterval> {
    prop_oneof![
        4 => (0u32..=5, 0u32..=6).prop_map(|(a, w)| TimeInterval::bounded(f64::from(a), f64::from(a + w))),
        1 => (0u32..=3, 15u32..=40).prop_map(|(a, w)| TimeInterval::bounded(f64::from(a), f64::from(a + w))),
    ]
}

/// Any interval: bounded, `[0, inf)`, or `[a, inf)`.
pub fn arb_interval() -> impl Strategy<Value = TimeInterval> {
    prop_oneof![
        5 => arb_bounded_interval(),
        1 => Just(TimeInterval::unbounded()),
        1 => (1u32..=4).prop_map(|a| TimeInterval { lo: f64::from(a), hi: None }),
    ]
}

/// A formula over `vars` with every operator (until included) nested up to `depth`
/// levels of operators.
pub fn arb_formula(vars: &'static [&'static str], depth: u32) -> impl Strategy<Value = Formula> {
    let leaf = prop_oneof![
        1 => Just(Formula::True),
        1 => Just(Formula::False),
        10 => arb_pred(vars, arb_op()),
    ];
    leaf.prop_recursive(depth, 48, 2, |inner| {
        let b = |f: Formula| Box::new(f);
        prop_oneof![
            inner.clone().prop_map(move |a| Formula::Not(b(a))),
            (inner.clone(), inner.clone()).prop_map(move |(l, r)| Formula::And(b(l), b(r))),
            (inner.clone(), inner.clone()).prop_map(move |(l, r)| Formula::Or(b(l), b(r))),
            (inner.clone(), inner.clone()).prop_map(move |(l, r)| Formula::Implies(b(l), b(r))),
            (arb_interval(), inner.clone()).prop_map(move |(iv, a)| Formula::Always(iv, b(a))),
            (arb_interval(), inner.clone()).prop_map(move |(iv, a)| Formula::Eventually(iv, b(a))),
            (arb_interval(), inner.clone(), inner).prop_map(move |(iv, l, r)| Formula::Until(
                iv,
                b(l),
                b(r)
            )),
        ]
    })
}

/// A trace with one column per name in `vars` (non-empty, distinct), a length drawn from
/// `len` (non-empty, starting at 1 or more) and a period of 1 s or 0.5 s.
pub fn arb_trace(vars: &'static [&'static str], len: Range<usize>) -> impl Strategy<Value = Trace> {
    assert!(
        !vars.is_empty() && len.start >= 1 && len.start < len.end,
        "arb_trace needs at least one variable and a length range within 1.."
    );
    (prop_oneof![Just(1.0), Just(0.5)], len).prop_flat_map(move |(period, n)| {
        proptest::collection::vec(proptest::collection::vec(arb_value(), n), vars.len()).prop_map(
            move |cols| {
                let columns = vars.iter().map(|v| v.to_string()).zip(cols).collect();
                Trace::new(period, columns).expect("finite samples, equal lengths, distinct names")
            },
        )
    })
}

/// The variables of the paper's fragment.
pub const SPATIAL: &[&str] = &["x", "y"];

fn conj(items: Vec<Formula>) -> Formula {
    items
        .into_iter()
        .reduce(|a, b| Formula::And(Box::new(a), Box::new(b)))
        .expect("at least one item")
}

fn disj(items: Vec<Formula>) -> Formula {
    items
        .into_iter()
        .reduce(|a, b| Formula::Or(Box::new(a), Box::new(b)))
        .expect("at least one item")
}

/// An atom of the fragment (`x`/`y`, any operator but `!=`) or its negation.
pub fn arb_paper_literal() -> impl Strategy<Value = Formula> {
    let ops = prop_oneof![
        Just(CmpOp::Ge),
        Just(CmpOp::Gt),
        Just(CmpOp::Le),
        Just(CmpOp::Lt),
        Just(CmpOp::Eq),
    ];
    (arb_pred(SPATIAL, ops), any::<bool>())
        .prop_map(|(a, neg)| if neg { Formula::Not(Box::new(a)) } else { a })
}

/// A box: a conjunction of one to three fragment literals.
pub fn arb_box() -> impl Strategy<Value = Formula> {
    proptest::collection::vec(arb_paper_literal(), 1..=3).prop_map(conj)
}

/// An interval `[a, b]` with `0 <= a < b`, whole seconds.
pub fn arb_paper_interval() -> impl Strategy<Value = TimeInterval> {
    (0u32..=5, 1u32..=6).prop_map(|(a, w)| TimeInterval::bounded(f64::from(a), f64::from(a + w)))
}

/// A formula of the paper's fragment: a conjunction of one to four bounded `always` or
/// `eventually` over boxes.
pub fn arb_paper_formula() -> impl Strategy<Value = Formula> {
    let conjunct = (any::<bool>(), arb_paper_interval(), arb_box()).prop_map(|(g, iv, body)| {
        if g {
            Formula::Always(iv, Box::new(body))
        } else {
            Formula::Eventually(iv, Box::new(body))
        }
    });
    proptest::collection::vec(conjunct, 1..=4).prop_map(conj)
}

/// A formula of the extended fragment that is not in the paper's: paper conjuncts plus at
/// least one keep-out `always[a,b] not (box)` (box of two or more literals) or goal union
/// `eventually[a,b] (box or box ...)`.
pub fn arb_extended_formula() -> impl Strategy<Value = Formula> {
    let keep_out = (
        arb_paper_interval(),
        proptest::collection::vec(arb_paper_literal(), 2..=4),
    )
        .prop_map(|(iv, lits)| Formula::Always(iv, Box::new(Formula::Not(Box::new(conj(lits))))));
    let goals = (
        arb_paper_interval(),
        proptest::collection::vec(arb_box(), 2..=3),
    )
        .prop_map(|(iv, boxes)| Formula::Eventually(iv, Box::new(disj(boxes))));
    let extra = prop_oneof![keep_out, goals];
    (
        extra,
        proptest::collection::vec(arb_paper_formula(), 0..=1),
        any::<bool>(),
    )
        .prop_map(|(e, rest, first)| {
            let mut items = rest;
            if first {
                items.insert(0, e);
            } else {
                items.push(e);
            }
            conj(items)
        })
}
