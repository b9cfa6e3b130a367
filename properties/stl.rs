//! Property suite of the STL core.
//!
//! The reference is a NAIVE evaluator written here straight from the definitions in
//! `docs/STL.md`: one loop per index and per window element, O(n·w) per operator (O(n·w²)
//! for until), nothing shared with `src/stl`. Robustness uses only min, max, negation and
//! one subtraction per atom, and both evaluators compute each atom by the same single
//! subtraction, so the fast evaluator must agree EXACTLY (`==`; the only latitude is the
//! sign of a zero, which `==` ignores). No tolerance is needed anywhere in this suite.

use hclbf::stl::strategy::{
    SPATIAL, arb_boolean_over, arb_box, arb_extended_formula, arb_formula, arb_op,
    arb_paper_formula, arb_trace,
};
use hclbf::{
    CmpOp, Formula, FragmentClass, SpanTree, TimeInterval, Trace, audit, parse, parse_with_spans,
    robustness, satisfied,
};
use proptest::prelude::*;

use crate::common::config;

const VARS: &[&str] = &["x", "y"];

/// A value domain for the naive evaluator.
trait Naive: Copy + PartialEq + std::fmt::Debug {
    const TOP: Self;
    const BOT: Self;
    fn min(self, o: Self) -> Self;
    fn max(self, o: Self) -> Self;
    fn neg(self) -> Self;
    fn atom(x: f64, op: CmpOp, c: f64) -> Self;
}

impl Naive for f64 {
    const TOP: f64 = f64::INFINITY;
    const BOT: f64 = f64::NEG_INFINITY;
    fn min(self, o: f64) -> f64 {
        f64::min(self, o)
    }
    fn max(self, o: f64) -> f64 {
        f64::max(self, o)
    }
    fn neg(self) -> f64 {
        -self
    }
    fn atom(x: f64, op: CmpOp, c: f64) -> f64 {
        match op {
            CmpOp::Ge | CmpOp::Gt => x - c,
            CmpOp::Le | CmpOp::Lt => c - x,
            CmpOp::Eq => -(x - c).abs(),
            CmpOp::Ne => (x - c).abs(),
        }
    }
}

impl Naive for bool {
    const TOP: bool = true;
    const BOT: bool = false;
    fn min(self, o: bool) -> bool {
        self && o
    }
    fn max(self, o: bool) -> bool {
        self || o
    }
    fn neg(self) -> bool {
        !self
    }
    fn atom(x: f64, op: CmpOp, c: f64) -> bool {
        match op {
            CmpOp::Ge => x >= c,
            CmpOp::Gt => x > c,
            CmpOp::Le => x <= c,
            CmpOp::Lt => x < c,
            CmpOp::Eq => x == c,
            CmpOp::Ne => x != c,
        }
    }
}

/// The index range `[i + a/p, i + b/p] ∩ [0, n)` (bounds here are whole multiples).
fn window(iv: &TimeInterval, p: f64, i: usize, n: usize) -> std::ops::Range<usize> {
    let lo = i + (iv.lo / p).round() as usize;
    let hi = match iv.hi {
        Some(h) => (i + (h / p).round() as usize).min(n - 1),
        None => n - 1,
    };
    lo..(hi + 1).max(lo)
}

fn naive<V: Naive>(f: &Formula, t: &Trace) -> Vec<V> {
    let n = t.len();
    let p = t.period();
    match f {
        Formula::True => vec![V::TOP; n],
        Formula::False => vec![V::BOT; n],
        Formula::Pred { var, op, c } => t
            .column(var)
            .unwrap()
            .iter()
            .map(|&x| V::atom(x, *op, *c))
            .collect(),
        Formula::Not(a) => naive::<V>(a, t).into_iter().map(V::neg).collect(),
        Formula::And(a, b) | Formula::Or(a, b) | Formula::Implies(a, b) => {
            let (a, b) = (naive::<V>(a, t), naive::<V>(b, t));
            (0..n)
                .map(|i| match f {
                    Formula::And(..) => a[i].min(b[i]),
                    Formula::Or(..) => a[i].max(b[i]),
                    _ => a[i].neg().max(b[i]),
                })
                .collect()
        }
        Formula::Always(iv, a) => {
            let a = naive::<V>(a, t);
            (0..n)
                .map(|i| window(iv, p, i, n).fold(V::TOP, |m, j| m.min(a[j])))
                .collect()
        }
        Formula::Eventually(iv, a) => {
            let a = naive::<V>(a, t);
            (0..n)
                .map(|i| window(iv, p, i, n).fold(V::BOT, |m, j| m.max(a[j])))
                .collect()
        }
        Formula::Until(iv, a, b) => {
            let (phi, psi) = (naive::<V>(a, t), naive::<V>(b, t));
            (0..n)
                .map(|i| {
                    window(iv, p, i, n).fold(V::BOT, |best, j| {
                        let held = (i..j).fold(V::TOP, |m, k| m.min(phi[k]));
                        best.max(psi[j].min(held))
                    })
                })
                .collect()
        }
    }
}

fn always(iv: TimeInterval, f: Formula) -> Formula {
    Formula::Always(iv, Box::new(f))
}

fn eventually(iv: TimeInterval, f: Formula) -> Formula {
    Formula::Eventually(iv, Box::new(f))
}

fn not(f: Formula) -> Formula {
    Formula::Not(Box::new(f))
}

/// Every span lies inside the source and the tree mirrors the formula.
fn spans_mirror(f: &Formula, s: &SpanTree, len: usize) -> bool {
    let kids: Vec<&Formula> = match f {
        Formula::True | Formula::False | Formula::Pred { .. } => vec![],
        Formula::Not(a) | Formula::Always(_, a) | Formula::Eventually(_, a) => vec![a],
        Formula::And(a, b)
        | Formula::Or(a, b)
        | Formula::Implies(a, b)
        | Formula::Until(_, a, b) => vec![a, b],
    };
    s.span.start < s.span.end
        && s.span.end <= len
        && kids.len() == s.children.len()
        && kids.iter().zip(&s.children).all(|(k, c)| {
            c.span.start >= s.span.start && c.span.end <= s.span.end && spans_mirror(k, c, len)
        })
}

/// A single-conjunct formula over spatial atoms (`!=` included) in any Boolean shape
/// under a (possibly negated, possibly doubled) temporal operator: the inputs whose
/// suggested rewrites are checked for equivalence.
fn arb_rewritable() -> impl Strategy<Value = Formula> {
    let leaf = prop_oneof![
        8 => hclbf::stl::strategy::arb_pred(SPATIAL, arb_op()),
        1 => Just(Formula::True),
        1 => Just(Formula::False),
    ];
    let body = arb_boolean_over(leaf, 4, 16, 2);
    let iv =
        || (0u32..=3, 0u32..=4).prop_map(|(a, w)| TimeInterval::bounded(a.into(), (a + w).into()));
    (0u8..6, iv(), iv(), body).prop_map(|(shape, iv, iv2, b)| match shape {
        0 => always(iv, b),
        1 => eventually(iv, b),
        2 => not(always(iv, b)),
        3 => not(eventually(iv, b)),
        4 => always(iv, always(iv2, b)),
        _ => eventually(iv, eventually(iv2, b)),
    })
}

/// A string with edits applied at byte positions (clamped to char boundaries).
fn mutate(src: &str, edits: &[(usize, u8, char)]) -> String {
    let mut s: Vec<char> = src.chars().collect();
    for &(pos, kind, c) in edits {
        let pos = if s.is_empty() { 0 } else { pos % (s.len() + 1) };
        match kind % 3 {
            0 if pos < s.len() => {
                s.remove(pos);
            }
            1 => s.insert(pos, c),
            _ if pos < s.len() => s[pos] = c,
            _ => s.push(c),
        }
    }
    s.into_iter().collect()
}

proptest! {
    #![proptest_config(config("counterexamples/proptest/stl.txt", 2000))]

    #[test]
    fn fast_robustness_equals_naive(f in arb_formula(VARS, 5), t in arb_trace(VARS, 1..18)) {
        let fast = robustness(&f, &t).unwrap();
        let slow = naive::<f64>(&f, &t);
        prop_assert!(fast.iter().all(|v| !v.is_nan()));
        prop_assert_eq!(fast, slow, "formula {}", f);
    }

    #[test]
    fn fast_boolean_equals_naive(f in arb_formula(VARS, 5), t in arb_trace(VARS, 1..18)) {
        prop_assert_eq!(satisfied(&f, &t).unwrap(), naive::<bool>(&f, &t), "formula {}", f);
    }

    #[test]
    fn robustness_sign_is_sound(f in arb_formula(VARS, 5), t in arb_trace(VARS, 1..18)) {
        let rho = robustness(&f, &t).unwrap();
        let sat = naive::<bool>(&f, &t);
        for (i, (r, s)) in rho.iter().zip(&sat).enumerate() {
            if *r > 0.0 {
                prop_assert!(*s, "rho {} > 0 but violated at {} of {}", r, i, f);
            }
            if *r < 0.0 {
                prop_assert!(!*s, "rho {} < 0 but satisfied at {} of {}", r, i, f);
            }
        }
    }

    #[test]
    fn negation_and_duality_are_exact(
        f in arb_formula(VARS, 4),
        iv in hclbf::stl::strategy::arb_interval(),
        t in arb_trace(VARS, 1..18),
    ) {
        let r = robustness(&f, &t).unwrap();
        let neg: Vec<f64> = r.iter().map(|v| -v).collect();
        prop_assert_eq!(robustness(&not(f.clone()), &t).unwrap(), neg);
        let g = robustness(&always(iv, f.clone()), &t).unwrap();
        let nfn: Vec<f64> = robustness(&not(eventually(iv, not(f.clone()))), &t).unwrap();
        prop_assert_eq!(g, nfn);
        let fv = robustness(&eventually(iv, f.clone()), &t).unwrap();
        let ngn: Vec<f64> = robustness(&not(always(iv, not(f))), &t).unwrap();
        prop_assert_eq!(fv, ngn);
    }

    #[test]
    fn widening_the_interval_is_monotone(
        f in arb_formula(VARS, 3),
        (a, w, da, db) in (0u32..=6, 0u32..=6, 0u32..=6, 0u32..=8),
        unbounded in any::<bool>(),
        t in arb_trace(VARS, 1..18),
    ) {
        let narrow = TimeInterval::bounded(a.into(), (a + w).into());
        let lo = a.saturating_sub(da);
        let wide = if unbounded {
            TimeInterval { lo: lo.into(), hi: None }
        } else {
            TimeInterval::bounded(lo.into(), (a + w + db).into())
        };
        let (gn, gw) = (
            robustness(&always(narrow, f.clone()), &t).unwrap(),
            robustness(&always(wide, f.clone()), &t).unwrap(),
        );
        let (fnw, fw) = (
            robustness(&eventually(narrow, f.clone()), &t).unwrap(),
            robustness(&eventually(wide, f), &t).unwrap(),
        );
        for i in 0..t.len() {
            prop_assert!(gw[i] <= gn[i], "G widened grew at {}: {} > {}", i, gw[i], gn[i]);
            prop_assert!(fw[i] >= fnw[i], "F widened shrank at {}: {} < {}", i, fw[i], fnw[i]);
        }
    }

    #[test]
    fn print_parse_round_trip(f in arb_formula(VARS, 6)) {
        let printed = f.to_string();
        let (back, spans) = parse_with_spans(&printed)
            .map_err(|e| TestCaseError::fail(format!("{printed}\n{e}")))?;
        prop_assert_eq!(&back, &f, "printed as {}", printed);
        prop_assert!(spans_mirror(&back, &spans, printed.len()));
        prop_assert_eq!(back.to_string(), printed);
    }

    #[test]
    fn parse_never_panics_on_arbitrary_strings(s in any::<String>()) {
        let _ = parse(&s);
    }

    #[test]
    fn parse_never_panics_on_token_soup(
        s in "[ xyzGFU()\\[\\],:&|!<>=0-9.eE+\\-]{0,60}|(always|eventually|until|and|or|not|implies|true|false|inf| |x|>=|<|\\(|\\)|\\[0,1\\]|-1e3|\\.5)*"
    ) {
        if let Err(e) = parse(&s) {
            // Every error points inside the input (or just past its end).
            prop_assert!(e.offset <= s.len());
            prop_assert!(e.line >= 1 && e.column >= 1);
            prop_assert!(e.to_string().contains('^'));
        }
    }

    #[test]
    fn parse_never_panics_on_mutated_formulas(
        f in arb_formula(VARS, 5),
        edits in proptest::collection::vec((any::<usize>(), any::<u8>(), any::<char>()), 1..6),
    ) {
        let src = mutate(&f.to_string(), &edits);
        if let Ok(g) = parse(&src) {
            // Whatever parses must print back to something that parses to the same tree.
            prop_assert_eq!(parse(&g.to_string()).ok(), Some(g));
        }
    }

    #[test]
    fn audit_never_panics(f in arb_formula(VARS, 5)) {
        let printed = f.to_string();
        let (g, spans) = parse_with_spans(&printed).unwrap();
        let a = audit(&g, Some(&spans));
        prop_assert_eq!(a.class == FragmentClass::Outside, !a.diagnostics.is_empty());
        for d in &a.diagnostics {
            if let Some(s) = d.span {
                prop_assert!(s.start < s.end && s.end <= printed.len());
            }
        }
        let _ = audit(&f, None);
    }

    #[test]
    fn paper_formulas_are_paper(f in arb_paper_formula()) {
        let (g, spans) = parse_with_spans(&f.to_string()).unwrap();
        let a = audit(&g, Some(&spans));
        prop_assert_eq!(a.class, FragmentClass::Paper, "{}: {:?}", f, a.diagnostics);
    }

    #[test]
    fn extended_formulas_are_extended(f in arb_extended_formula()) {
        let a = audit(&f, None);
        prop_assert_eq!(a.class, FragmentClass::Extended, "{}: {:?}", f, a.diagnostics);
    }

    /// The audit's rewrites (what the compiler compiles) are inside the fragments and
    /// equivalent to the formula as written, robustness included, by the naive evaluator.
    #[test]
    fn rewrites_are_inside_and_equivalent(
        f in arb_rewritable(),
        t in arb_trace(VARS, 1..14),
    ) {
        let a = audit(&f, None);
        if let Some(g) = a.rewritten.clone() {
            let s = g.to_string();
            prop_assert_eq!(parse(&s).ok(), Some(g.clone()), "{} prints as {}", g, s);
            prop_assert_ne!(audit(&g, None).class, FragmentClass::Outside, "{} -> {}", f, s);
            prop_assert_eq!(audit(&g, None).rewritten, None, "{} -> {} is not final", f, s);
            prop_assert_eq!(naive::<f64>(&g, &t), naive::<f64>(&f, &t), "{} -> {}", f, s);
            prop_assert_eq!(naive::<bool>(&g, &t), naive::<bool>(&f, &t), "{} -> {}", f, s);
        }
    }

    /// A suggestion (a response's nearest formula inside) is stronger than the conjunct:
    /// wherever it holds, the formula holds.
    #[test]
    fn suggestions_are_inside_and_stronger(
        trigger in arb_box(),
        goal in arb_box(),
        a in 0u32..4, w in 1u32..6, c in 0u32..3, d in 1u32..4,
        t in arb_trace(VARS, 1..14),
    ) {
        let f = Formula::Always(
            TimeInterval::bounded(f64::from(a), f64::from(a + w)),
            Box::new(Formula::Implies(
                Box::new(trigger),
                Box::new(Formula::Eventually(
                    TimeInterval::bounded(f64::from(c), f64::from(c + d)),
                    Box::new(goal),
                )),
            )),
        );
        let audit_f = audit(&f, None);
        if let Some(s) = audit_f.diagnostics.first().and_then(|d| d.suggestion.clone()) {
            let g = parse(&s).unwrap();
            prop_assert_ne!(audit(&g, None).class, FragmentClass::Outside, "{} -> {}", f, s);
            let (sg, sf) = (naive::<bool>(&g, &t), naive::<bool>(&f, &t));
            for (i, (&g_i, &f_i)) in sg.iter().zip(&sf).enumerate() {
                prop_assert!(!g_i || f_i, "{} -> {}: the suggestion holds at {} but the formula does not", f, s, i);
            }
        }
    }
}
