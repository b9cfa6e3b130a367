//! The fragment audit: is a formula inside the STL fragment the HCLBF construction
//! accepts (Fawn & Scheutz, FMAS 2025, §3.1), inside its extension, or outside — and if
//! outside, where, why, and what equivalent formula would be inside.
//!
//! The classes and every reason are listed in `docs/STL.md`. The audit is syntactic: it
//! judges the formula as written, and a conjunct that is outside as written but has an
//! equivalent formula inside is rewritten; the rewritten formula is returned
//! ([`Audit::rewritten`]), printed by `hclbf audit`, and it is what the compiler compiles
//! ([`normalized`]). Every rewrite is equivalent to the conjunct it replaces in both
//! semantics, robustness included, because it is built only from lattice identities (De
//! Morgan, distributivity, `¬(x ≥ c) ≡ x < c`, `¬G ≡ F¬`, `G[a,b] G[c,d] ≡ G[a+c,b+d]`,
//! `a → b ≡ ¬a ∨ b`); no tautology or absorption is simplified away.

use serde::{Deserialize, Serialize};

use super::ast::{CmpOp, Formula, Span, SpanTree, TimeInterval};
use super::parse::MAX_DEPTH;

/// Where a formula stands relative to the paper's fragment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FragmentClass {
    /// A conjunction of `G[a,b]`/`F[a,b]` (`0 <= a < b`) over conjunctions of (negated)
    /// atoms on `x`/`y`.
    Paper,
    /// Additionally keep-out boxes `G[a,b] not (box)` and goal unions `F[a,b] (box or box)`.
    Extended,
    /// Additionally goals and constraints that switch on the trajectory, compiled into a
    /// phase automaton: sequences `F[a,b](box & F[c,d] (...))` (the next goal's window counts
    /// from the time the previous one is reached), `φ U[a,b] (box or box)` with `φ` an
    /// `always` body (its constraints hold until the goal is reached), and patrols
    /// `G[a,b] F[c,d] (box or box)` (visits at least every `d − c`).
    Automaton,
    /// Anything else; the diagnostics say why.
    Outside,
}

impl FragmentClass {
    /// `paper`, `extended` or `outside` (as in JSON).
    pub fn name(self) -> &'static str {
        match self {
            FragmentClass::Paper => "paper",
            FragmentClass::Extended => "extended",
            FragmentClass::Automaton => "automaton",
            FragmentClass::Outside => "outside",
        }
    }
}

/// One offending subformula.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Diagnostic {
    /// Its source span, when the parser's [`SpanTree`] was given.
    pub span: Option<Span>,
    /// The offending subformula, printed.
    pub subformula: String,
    /// Why it is outside the fragment.
    pub reason: String,
    /// The nearest formula inside the fragments, when one is known (given on the
    /// conjunct's first diagnostic only). It is *stronger* than the conjunct (it implies
    /// it, so a run that satisfies it satisfies the conjunct), never equivalent: an
    /// equivalent one would have been applied as a rewrite.
    pub suggestion: Option<String>,
}

/// The result of [`audit`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Audit {
    /// The class of the whole formula (after the rewrites).
    pub class: FragmentClass,
    /// Empty unless `class` is `Outside`.
    pub diagnostics: Vec<Diagnostic>,
    /// The formula with every conjunct that is outside as written replaced by an
    /// equivalent one inside (`None`: no conjunct needed it, or the formula is outside).
    /// This is the formula the compiler compiles.
    pub rewritten: Option<Formula>,
}

/// The formula the compiler compiles: `f` with the audit's equivalence rewrites applied
/// ([`Audit::rewritten`]), or `f` itself.
pub fn normalized(f: &Formula) -> Formula {
    audit(f, None).rewritten.unwrap_or_else(|| f.clone())
}

/// The spatial coordinates the fragment's atoms may read.
pub const SPATIAL_VARS: [&str; 2] = ["x", "y"];

/// Largest number of clauses (or of literals per clause) a suggested rewrite may have.
const REWRITE_LIMIT: usize = 64;

/// Classifies `f`; with `spans` (from [`super::parse::parse_with_spans`] on the same
/// formula) the diagnostics carry source spans. Never fails.
pub fn audit(f: &Formula, spans: Option<&SpanTree>) -> Audit {
    let root = At { f, s: spans };
    if f.depth() > MAX_DEPTH {
        return Audit {
            class: FragmentClass::Outside,
            diagnostics: vec![Diagnostic {
                span: spans.map(|s| s.span),
                subformula: "(formula)".to_string(),
                reason: format!("the formula is nested deeper than {MAX_DEPTH} levels"),
                suggestion: None,
            }],
            rewritten: None,
        };
    }
    let mut class = FragmentClass::Paper;
    let mut diagnostics = Vec::new();
    let mut parts = Vec::new();
    let mut any_rewrite = false;
    for c in flatten(root, Kind::And) {
        let mut diags = Vec::new();
        let level = conjunct(c, &mut diags);
        if diags.is_empty() {
            class = class.max(level);
            parts.push(c.f.clone());
        } else if let Some((r, level)) = rewrite_conjunct(c.f) {
            class = class.max(level);
            parts.push(r);
            any_rewrite = true;
        } else {
            if let Some(s) = strengthen(c.f) {
                diags[0].suggestion = Some(s.to_string());
            }
            class = FragmentClass::Outside;
            diagnostics.extend(diags);
        }
    }
    // A response interrupts the goals, which the until's release cannot follow yet.
    let is_response = |f: &Formula| matches!(f, Formula::Always(_, b) if matches!(&**b, Formula::Implies(_, t) if matches!(**t, Formula::Eventually(..))));
    if class == FragmentClass::Automaton
        && parts.iter().any(|f| matches!(f, Formula::Until(..)))
        && let Some(c) = flatten(root, Kind::And)
            .into_iter()
            .find(|c| is_response(c.f))
    {
        diagnostics.push(c.diag(
            "a response and an until in one specification are not compiled yet (a response \
             interrupts the goals, and the until's constraints are released by goal order)",
        ));
        class = FragmentClass::Outside;
    }
    let rewritten = (any_rewrite && class != FragmentClass::Outside)
        .then(|| conjunction(parts))
        .flatten();
    Audit {
        class,
        diagnostics,
        rewritten,
    }
}

fn child(f: &Formula, k: usize) -> Option<&Formula> {
    match (f, k) {
        (Formula::Not(a) | Formula::Always(_, a) | Formula::Eventually(_, a), 0) => Some(a),
        (
            Formula::And(a, b)
            | Formula::Or(a, b)
            | Formula::Implies(a, b)
            | Formula::Until(_, a, b),
            _,
        ) => Some(if k == 0 { a } else { b }),
        _ => None,
    }
}

/// A subformula with its spans, if known.
#[derive(Clone, Copy)]
struct At<'a> {
    f: &'a Formula,
    s: Option<&'a SpanTree>,
}

impl<'a> At<'a> {
    fn child(self, k: usize) -> At<'a> {
        At {
            f: child(self.f, k).expect("caller matched the node kind"),
            s: self.s.and_then(|s| s.children.get(k)),
        }
    }

    fn diag(self, reason: impl Into<String>) -> Diagnostic {
        Diagnostic {
            span: self.s.map(|s| s.span),
            subformula: self.f.to_string(),
            reason: reason.into(),
            suggestion: None,
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    And,
    Or,
}

/// The operands of a (nested) conjunction or disjunction, left to right.
fn flatten(at: At<'_>, kind: Kind) -> Vec<At<'_>> {
    let mut out = Vec::new();
    let mut stack = vec![at];
    while let Some(a) = stack.pop() {
        let split = matches!(
            (a.f, kind),
            (Formula::And(..), Kind::And) | (Formula::Or(..), Kind::Or)
        );
        if split {
            stack.push(a.child(1));
            stack.push(a.child(0));
        } else {
            out.push(a);
        }
    }
    out
}

fn spatial(var: &str) -> bool {
    SPATIAL_VARS.contains(&var)
}

fn atom_ok(f: &Formula) -> bool {
    matches!(f, Formula::Pred { var, op, c } if spatial(var) && *op != CmpOp::Ne && c.is_finite())
}

/// An atom or a negated atom of the fragment.
fn literal_ok(f: &Formula) -> bool {
    match f {
        Formula::Not(a) => atom_ok(a),
        other => atom_ok(other),
    }
}

/// Classifies one top-level conjunct, pushing a diagnostic per offending subformula.
fn conjunct(c: At<'_>, out: &mut Vec<Diagnostic>) -> FragmentClass {
    match c.f {
        Formula::Always(iv, body) => {
            interval(c, iv, out);
            if let Formula::Implies(_, then) = &**body
                && let Formula::Eventually(iv2, _) = &**then
            {
                // A response `G[a,b](box -> F[c,d] (goal))`.
                let before = out.len();
                let imp = c.child(0);
                for lit in flatten(imp.child(0), Kind::And) {
                    if !literal_ok(lit.f) {
                        offence(lit, Context::Box, out);
                    }
                }
                let class = timed_goal(imp.child(1), iv2, out);
                if out.len() == before {
                    class
                } else {
                    FragmentClass::Outside
                }
            } else if let Formula::Eventually(iv2, _) = &**body {
                // A patrol `G[a,b] F[c,d] (goal)`: visits of the goal at least every d − c.
                timed_goal(c.child(0), iv2, out)
            } else {
                always_body(c.child(0), out)
            }
        }
        Formula::Eventually(iv, _) => {
            interval(c, iv, out);
            eventually_body(c.child(0), out)
        }
        Formula::Until(iv, _, _) => {
            // `φ U[a,b] ψ`: φ compiles as an `always` body that holds from 0 until ψ is
            // reached, ψ as a goal (one box or a disjunction of boxes, no sequence).
            interval(c, iv, out);
            let before = out.len();
            always_body(c.child(0), out);
            goal_boxes(c.child(1), out);
            if out.len() == before {
                FragmentClass::Automaton
            } else {
                FragmentClass::Outside
            }
        }
        Formula::Not(a) if matches!(**a, Formula::Always(..) | Formula::Eventually(..)) => {
            out.push(c.diag(
                "negation of a temporal operator: only atoms may be negated \
                 (`not always φ` is `eventually not φ`)",
            ));
            FragmentClass::Outside
        }
        Formula::Pred { .. } | Formula::True | Formula::False => {
            out.push(c.diag(
                "a bare atom with no temporal operator: every conjunct must be a single \
                 bounded `always` or `eventually`",
            ));
            FragmentClass::Outside
        }
        Formula::Not(a) if matches!(**a, Formula::Pred { .. }) => {
            out.push(c.diag(
                "a bare negated atom with no temporal operator: every conjunct must be a \
                 single bounded `always` or `eventually`",
            ));
            FragmentClass::Outside
        }
        Formula::Or(..) => {
            out.push(c.diag(
                "disjunction at the top level: the fragment is a conjunction of \
                 temporal constraints",
            ));
            FragmentClass::Outside
        }
        Formula::Implies(..) => {
            out.push(c.diag(
                "implication is outside the fragment: the fragment is a conjunction of \
                 temporal constraints",
            ));
            FragmentClass::Outside
        }
        Formula::Not(_) => {
            out.push(c.diag("negation of a non-atom: only atoms may be negated"));
            FragmentClass::Outside
        }
        Formula::And(..) => unreachable!("conjunctions are flattened"),
    }
}

fn interval(c: At<'_>, iv: &TimeInterval, out: &mut Vec<Diagnostic>) {
    let op = match c.f {
        Formula::Always(..) => "always",
        Formula::Until(..) => "until",
        _ => "eventually",
    };
    match iv.hi {
        None => out.push(c.diag(format!(
            "unbounded interval: the fragment needs a bounded `{op}[a,b]` with 0 <= a < b"
        ))),
        Some(hi) if !(iv.lo.is_finite() && hi.is_finite() && iv.lo >= 0.0 && hi >= iv.lo) => out
            .push(c.diag(format!(
                "invalid interval [{}, {hi}]: bounds must be finite with 0 <= a < b",
                iv.lo
            ))),
        Some(hi) if hi == iv.lo => out.push(c.diag(format!(
            "point interval [{hi}, {hi}]: the fragment needs 0 <= a < b"
        ))),
        Some(_) => {}
    }
}

/// `G` body: a conjunction of literals (paper) and keep-out boxes `not (box)` (extended).
fn always_body(body: At<'_>, out: &mut Vec<Diagnostic>) -> FragmentClass {
    let mut class = FragmentClass::Paper;
    for item in flatten(body, Kind::And) {
        if literal_ok(item.f) {
            continue;
        }
        if let Formula::Not(inner) = item.f
            && matches!(**inner, Formula::And(..))
        {
            let before = out.len();
            for lit in flatten(item.child(0), Kind::And) {
                if !literal_ok(lit.f) {
                    offence(lit, Context::Box, out);
                }
            }
            if out.len() == before {
                class = class.max(FragmentClass::Extended);
            }
            continue;
        }
        offence(item, Context::Always, out);
    }
    class
}

/// `F` body: one box (paper), a disjunction of boxes (extended), or one step of a
/// sequence, a box and one nested `F[c,d]` over the rest of the sequence (automaton).
fn eventually_body(body: At<'_>, out: &mut Vec<Diagnostic>) -> FragmentClass {
    let items = flatten(body, Kind::And);
    if items.iter().any(|i| matches!(i.f, Formula::Eventually(..))) {
        let before = out.len();
        let mut nested = 0;
        for item in items {
            match item.f {
                Formula::Eventually(iv, _) => {
                    nested += 1;
                    if nested > 1 {
                        out.push(item.diag(
                            "two `eventually` in one step of a sequence: a step is one box and \
                             at most one `eventually[c,d]`; nest the later steps inside it",
                        ));
                        continue;
                    }
                    interval(item, iv, out);
                    eventually_body(item.child(0), out);
                }
                f if literal_ok(f) => {}
                _ => offence(item, Context::Box, out),
            }
        }
        return if out.len() == before {
            FragmentClass::Automaton
        } else {
            FragmentClass::Outside
        };
    }
    goal_boxes(body, out)
}

/// `F[c,d] (goal)` nested in an automaton construct (a patrol's, a response's): its interval
/// and its boxes; `Automaton` when both are fine.
fn timed_goal(at: At<'_>, iv: &TimeInterval, out: &mut Vec<Diagnostic>) -> FragmentClass {
    let before = out.len();
    interval(at, iv, out);
    goal_boxes(at.child(0), out);
    if out.len() == before {
        FragmentClass::Automaton
    } else {
        FragmentClass::Outside
    }
}

/// A goal: one box (paper) or a disjunction of boxes (extended).
fn goal_boxes(body: At<'_>, out: &mut Vec<Diagnostic>) -> FragmentClass {
    let boxes = flatten(body, Kind::Or);
    for b in &boxes {
        for lit in flatten(*b, Kind::And) {
            if !literal_ok(lit.f) {
                offence(lit, Context::Box, out);
            }
        }
    }
    if boxes.len() > 1 {
        FragmentClass::Extended
    } else {
        FragmentClass::Paper
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Context {
    /// Directly in an `always` body's conjunction.
    Always,
    /// Inside a box: a conjunction of literals.
    Box,
}

/// Reports why `at` (not a fragment literal) is out of place, and descends into its
/// operands to report what else is wrong in them.
fn offence(at: At<'_>, ctx: Context, out: &mut Vec<Diagnostic>) {
    match at.f {
        Formula::Pred { var, op, c } => {
            let mut why = Vec::new();
            if !spatial(var) {
                why.push(format!(
                    "variable `{var}` is not a spatial coordinate (only `x` and `y`)"
                ));
            }
            if *op == CmpOp::Ne {
                why.push(format!(
                    "`!=` is not an atom of the fragment (write `not ({var} == {c})`)"
                ));
            }
            if !c.is_finite() {
                why.push(format!("the constant {c} is not finite"));
            }
            out.push(at.diag(why.join("; ")));
        }
        Formula::True | Formula::False => out.push(
            at.diag("a constant `true`/`false` is not an atom of the fragment (simplify it away)"),
        ),
        Formula::Not(a) if matches!(**a, Formula::Pred { .. }) => offence(at.child(0), ctx, out),
        Formula::Not(_) => {
            let hint = if ctx == Context::Always {
                " (directly under `always`, `not (a and b)` is allowed as a keep-out box)"
            } else {
                ""
            };
            out.push(at.diag(format!(
                "negation of a non-atom: only atoms may be negated{hint}"
            )));
            descend(at.child(0), out);
        }
        Formula::Always(..) | Formula::Eventually(..) | Formula::Until(..) => out.push(at.diag(
            "nested temporal operator: the nestings compiled are a sequence \
             `eventually[a,b] (box and eventually[c,d] (...))` and a patrol \
             `always[a,b] eventually[c,d] (box)`; `always`, `until` and `eventually` \
             elsewhere must be top-level conjuncts",
        )),
        Formula::Or(..) => {
            let reason = if ctx == Context::Always {
                "disjunction under `always` (a keep-out box is written `not (a and b)`)"
            } else {
                "disjunction inside a box: a box is a conjunction of atoms (a goal under \
                 `eventually` may be a disjunction of boxes, nothing else may)"
            };
            out.push(at.diag(reason));
            descend(at.child(0), out);
            descend(at.child(1), out);
        }
        Formula::Implies(..) => {
            out.push(at.diag("implication is outside the fragment"));
            descend(at.child(0), out);
            descend(at.child(1), out);
        }
        Formula::And(..) => {
            descend(at.child(0), out);
            descend(at.child(1), out);
        }
    }
}

/// Inside an already reported node: reports only atoms and temporal operators that are
/// wrong in themselves.
fn descend(at: At<'_>, out: &mut Vec<Diagnostic>) {
    match at.f {
        Formula::Pred { .. } if !atom_ok(at.f) => offence(at, Context::Box, out),
        Formula::Always(..) | Formula::Eventually(..) | Formula::Until(..) => {
            offence(at, Context::Box, out)
        }
        Formula::Not(_) | Formula::And(..) | Formula::Or(..) | Formula::Implies(..) => {
            descend(at.child(0), out);
            if !matches!(at.f, Formula::Not(_)) {
                descend(at.child(1), out);
            }
        }
        _ => {}
    }
}

// ---- Suggested rewrites -------------------------------------------------------------

/// A Boolean combination of fragment literals, negations pushed to the atoms.
enum Nnf {
    Top,
    Bot,
    Lit(Formula),
    And(Vec<Nnf>),
    Or(Vec<Nnf>),
}

/// `¬l` as a fragment literal: flips the comparison (exact in both semantics, since
/// `-(x - c) == c - x` in floating point); `¬(x == c)` stays a negated atom and
/// `¬(x != c)` is the atom `x == c`.
fn negate_literal(l: &Formula) -> Formula {
    match l {
        Formula::Not(a) => (**a).clone(),
        Formula::Pred { var, op, c } => {
            let pred = |op| Formula::Pred {
                var: var.clone(),
                op,
                c: *c,
            };
            match op {
                CmpOp::Eq => Formula::Not(Box::new(pred(CmpOp::Eq))),
                CmpOp::Ne => pred(CmpOp::Eq),
                _ => pred(op.negate()),
            }
        }
        other => Formula::Not(Box::new(other.clone())),
    }
}

/// `f` (or `¬f` when `neg`) in negation normal form over fragment literals; `None` if it
/// contains a temporal operator or a non-spatial or non-finite atom.
fn nnf(f: &Formula, neg: bool) -> Option<Nnf> {
    Some(match f {
        Formula::True => {
            if neg {
                Nnf::Bot
            } else {
                Nnf::Top
            }
        }
        Formula::False => {
            if neg {
                Nnf::Top
            } else {
                Nnf::Bot
            }
        }
        Formula::Pred { var, op, c } => {
            if !spatial(var) || !c.is_finite() {
                return None;
            }
            // `x != c` is the negated atom `not (x == c)`.
            let lit = if *op == CmpOp::Ne {
                Formula::Not(Box::new(Formula::Pred {
                    var: var.clone(),
                    op: CmpOp::Eq,
                    c: *c,
                }))
            } else {
                f.clone()
            };
            Nnf::Lit(if neg { negate_literal(&lit) } else { lit })
        }
        Formula::Not(a) => nnf(a, !neg)?,
        Formula::And(a, b) | Formula::Or(a, b) => {
            let conj = matches!(f, Formula::And(..)) != neg;
            let parts = vec![nnf(a, neg)?, nnf(b, neg)?];
            if conj {
                Nnf::And(parts)
            } else {
                Nnf::Or(parts)
            }
        }
        Formula::Implies(a, b) => {
            // a -> b = ¬a ∨ b; negated: a ∧ ¬b.
            if neg {
                Nnf::And(vec![nnf(a, false)?, nnf(b, true)?])
            } else {
                Nnf::Or(vec![nnf(a, true)?, nnf(b, false)?])
            }
        }
        Formula::Always(..) | Formula::Eventually(..) | Formula::Until(..) => return None,
    })
}

/// Conjunctive normal form as clauses of literals (`dual`: disjunctive normal form as
/// terms), by distribution, which is exact for min/max. `Ok(None)` is the neutral
/// element (no clauses), `Err(())` a size blow-up or an absorbing constant.
fn normal_form(n: &Nnf, dual: bool) -> Result<Vec<Vec<Formula>>, ()> {
    // In CNF, `And` concatenates and `Or` distributes; in DNF the roles swap.
    let (concat, distribute) = match (n, dual) {
        (Nnf::And(p), false) | (Nnf::Or(p), true) => (Some(p), None),
        (Nnf::Or(p), false) | (Nnf::And(p), true) => (None, Some(p)),
        _ => (None, None),
    };
    if let Some(parts) = concat {
        let mut out = Vec::new();
        for p in parts {
            out.extend(normal_form(p, dual)?);
            if out.len() > REWRITE_LIMIT {
                return Err(());
            }
        }
        return Ok(out);
    }
    if let Some(parts) = distribute {
        let mut acc: Vec<Vec<Formula>> = vec![vec![]];
        for p in parts {
            let cs = normal_form(p, dual)?;
            let mut next = Vec::new();
            for a in &acc {
                for c in &cs {
                    let mut merged = a.clone();
                    for l in c {
                        if !merged.contains(l) {
                            merged.push(l.clone());
                        }
                    }
                    if merged.len() > REWRITE_LIMIT {
                        return Err(());
                    }
                    next.push(merged);
                }
            }
            if next.len() > REWRITE_LIMIT {
                return Err(());
            }
            acc = next;
        }
        return Ok(acc);
    }
    match n {
        Nnf::Lit(l) => Ok(vec![vec![l.clone()]]),
        // Constants would need absorption or a neutral element the fragment cannot
        // write; no rewrite is offered.
        _ => Err(()),
    }
}

fn conjunction(items: Vec<Formula>) -> Option<Formula> {
    items
        .into_iter()
        .reduce(|a, b| Formula::And(Box::new(a), Box::new(b)))
}

fn disjunction(items: Vec<Formula>) -> Option<Formula> {
    items
        .into_iter()
        .reduce(|a, b| Formula::Or(Box::new(a), Box::new(b)))
}

/// `0 <= lo <= hi`, both finite.
fn valid(iv: &TimeInterval) -> bool {
    matches!(iv.hi, Some(hi) if iv.lo.is_finite() && hi.is_finite() && iv.lo >= 0.0 && hi >= iv.lo)
}

fn good_interval(iv: &TimeInterval) -> bool {
    matches!(iv.hi, Some(hi) if iv.lo.is_finite() && hi.is_finite() && iv.lo >= 0.0 && hi > iv.lo)
}

/// A stronger formula inside the fragments for a conjunct that is outside, when one is
/// known: `G[a,b](box → ψ)` with a temporal `ψ` (a response) is implied by `G[a,b] ¬box`
/// (never entering the box leaves nothing to respond to).
fn strengthen(f: &Formula) -> Option<Formula> {
    let Formula::Always(iv, body) = f else {
        return None;
    };
    let Formula::Implies(trigger, _) = &**body else {
        return None;
    };
    let r = Formula::Always(*iv, Box::new(Formula::Not(trigger.clone())));
    let mut scratch = Vec::new();
    let level = conjunct(At { f: &r, s: None }, &mut scratch);
    if scratch.is_empty() && level != FragmentClass::Outside {
        return Some(r);
    }
    rewrite_conjunct(&r).map(|(r, _)| r)
}

/// An equivalent formula for a top-level conjunct that is inside the fragment, with its
/// class.
fn rewrite_conjunct(f: &Formula) -> Option<(Formula, FragmentClass)> {
    let r = match f {
        Formula::Not(a) => {
            return match &**a {
                Formula::Always(iv, b) => {
                    rewrite_conjunct(&Formula::Eventually(*iv, Box::new(Formula::Not(b.clone()))))
                }
                Formula::Eventually(iv, b) => {
                    rewrite_conjunct(&Formula::Always(*iv, Box::new(Formula::Not(b.clone()))))
                }
                Formula::Not(b) => rewrite_conjunct(b),
                _ => None,
            };
        }
        Formula::Always(iv, b) | Formula::Eventually(iv, b) => {
            let always = matches!(f, Formula::Always(..));
            // G[a,b] G[c,d] φ = G[a+c, b+d] φ, also at the end of a finite trace, since
            // the inner windows tile the outer one and empty windows are neutral.
            match (&**b, always) {
                (Formula::Always(iv2, b2), true) | (Formula::Eventually(iv2, b2), false) => {
                    if let (Some(h1), Some(h2)) = (iv.hi, iv2.hi)
                        && valid(iv)
                        && valid(iv2)
                    {
                        let merged = TimeInterval::bounded(iv.lo + iv2.lo, h1 + h2);
                        let inner = (**b2).clone();
                        return rewrite_conjunct(&if always {
                            Formula::Always(merged, Box::new(inner))
                        } else {
                            Formula::Eventually(merged, Box::new(inner))
                        });
                    }
                    return None;
                }
                _ => {}
            }
            if !good_interval(iv) {
                return None;
            }
            let n = nnf(b, false)?;
            if always {
                let clauses = normal_form(&n, false).ok()?;
                let mut units = Vec::new();
                let mut conjuncts = Vec::new();
                for c in clauses {
                    if c.len() == 1 {
                        units.extend(c);
                    } else {
                        // l1 ∨ … ∨ lk = ¬(¬l1 ∧ … ∧ ¬lk): a keep-out box.
                        let keep_out = conjunction(c.iter().map(negate_literal).collect())?;
                        conjuncts.push(Formula::Always(
                            *iv,
                            Box::new(Formula::Not(Box::new(keep_out))),
                        ));
                    }
                }
                if let Some(u) = conjunction(units) {
                    conjuncts.insert(0, Formula::Always(*iv, Box::new(u)));
                }
                conjunction(conjuncts)
            } else {
                let terms = normal_form(&n, true).ok()?;
                let boxes = terms
                    .into_iter()
                    .map(conjunction)
                    .collect::<Option<Vec<_>>>()?;
                Some(Formula::Eventually(*iv, Box::new(disjunction(boxes)?)))
            }
        }
        _ => None,
    }?;
    // Apply only what the audit itself accepts.
    let mut scratch = Vec::new();
    let mut class = FragmentClass::Paper;
    for c in flatten(At { f: &r, s: None }, Kind::And) {
        class = class.max(conjunct(c, &mut scratch));
    }
    (class != FragmentClass::Outside && scratch.is_empty()).then_some((r, class))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stl::parse::{parse, parse_with_spans};

    /// Every literal's negation holds exactly where the literal fails (Boolean
    /// semantics, at values below, on and above the constant).
    #[test]
    fn negated_literals_are_complements() {
        use crate::stl::eval::satisfied;
        use crate::stl::trace::Trace;
        let t = Trace::new(1.0, vec![("x".into(), vec![0.5, 1.0, 1.5])]).unwrap();
        for op in ["<", "<=", ">", ">=", "==", "!="] {
            let lit = parse(&format!("x {op} 1")).unwrap();
            for l in [lit.clone(), Formula::Not(Box::new(lit))] {
                let (a, b) = (
                    satisfied(&l, &t).unwrap(),
                    satisfied(&negate_literal(&l), &t).unwrap(),
                );
                assert!(
                    a.iter().zip(&b).all(|(a, b)| a != b),
                    "{l:?}: {a:?} vs {b:?}"
                );
            }
        }
    }

    fn run(src: &str) -> Audit {
        let (f, s) = parse_with_spans(src).unwrap();
        audit(&f, Some(&s))
    }

    #[test]
    fn paper_examples_are_paper() {
        for src in [
            "F[1,2] (x > 0 and not x > 2)",
            "G[0,3] (x > 0 & y > 0)",
            "G[0,5] x >= 1 & F[2,9] (y == 3 & x < 4 & !(y <= 1))",
        ] {
            assert_eq!(run(src).class, FragmentClass::Paper, "{src}");
            assert!(run(src).diagnostics.is_empty());
        }
    }

    #[test]
    fn extended_boxes() {
        for src in [
            "G[0,5] not (x > 1 and x < 2 and y > 1 and y < 2)",
            "F[0,5] ((x > 1 and x < 2) or (y > 3 and y < 4))",
            "G[0,5] (x >= 0 & !(x > 1 & y > 1)) & F[1,2] x > 3",
        ] {
            let a = run(src);
            assert_eq!(a.class, FragmentClass::Extended, "{src}: {a:?}");
            assert!(a.diagnostics.is_empty());
        }
    }

    /// The rewritten formula of `src`, parsed from `want`.
    fn rewritten(src: &str, want: &str) {
        let a = run(src);
        assert!(a.diagnostics.is_empty(), "{src}: {:?}", a.diagnostics);
        assert_eq!(a.rewritten, Some(parse(want).unwrap()), "{src}");
        assert_eq!(normalized(&parse(src).unwrap()), parse(want).unwrap());
    }

    #[test]
    fn equivalent_rewrites_are_applied() {
        rewritten(
            "G[0,5] !((x > 1 & x < 2) | (y > 1 & y < 2))",
            "G[0,5] !(x > 1 & x < 2) & G[0,5] !(y > 1 & y < 2)",
        );
        rewritten("G[0,5] (x > 1 | y > 2)", "G[0,5] !(x <= 1 & y <= 2)");
        rewritten(
            "!(G[0,2] x > 1) & F[0,1] x > 2",
            "F[0,2] x <= 1 & F[0,1] x > 2",
        );
        rewritten("G[0,2] x != 1", "G[0,2] !(x == 1)");
        rewritten("G[0,1] G[2,3] x > 0", "G[2,4] x > 0");
        // An implication between boxes is a keep-out box: `a → b ≡ ¬(a ∧ ¬b)`.
        rewritten("G[0,3] (x > 1 -> y > 2)", "G[0,3] !(x > 1 & y <= 2)");
        // Conjuncts inside as written are kept as written.
        let a = run("F[0,1] x > 2 & G[0,5] !(x > 1 | y > 1)");
        assert_eq!(
            a.rewritten,
            Some(parse("F[0,1] x > 2 & G[0,5] (x <= 1 & y <= 1)").unwrap())
        );
        assert_eq!(a.class, FragmentClass::Paper);
        assert_eq!(run("F[0,1] x > 2").rewritten, None);
    }

    #[test]
    fn sequences_and_until_are_automaton() {
        for src in [
            "F[0,20] (x > 1 & x < 2 & F[0,10] (y > 1 & y < 2))",
            "F[0,20] (x > 1 & F[1,10] (y > 1 & F[0,5] (x < 0 | y < 0)))",
            "!(x > 1 & x < 2) U[0,15] (y > 1 & y < 2)",
            "G[0,60] F[0,20] (x > 1 & x < 2)",
            "G[0,60] F[5,20] ((x > 1 & x < 2) | y > 3)",
            "(x > -1 & !(x > 1 & y > 1)) U[2,15] (y > 1 | y < -1) & G[0,3] x < 5",
        ] {
            let a = run(src);
            assert_eq!(a.class, FragmentClass::Automaton, "{src}: {a:?}");
        }
        for (src, reason) in [
            (
                "F[0,20] (x > 1 & F[0,10] y > 1 & F[0,10] y < 0)",
                "two `eventually`",
            ),
            ("F[0,20] (x > 1 | F[0,10] y > 1)", "nested temporal"),
            ("F[0,20] (x > 1 & G[0,10] y > 1)", "nested temporal"),
            ("G[0,20] F[0,10] (x > 1 & F[0,1] y > 1)", "nested temporal"),
            ("G[0,20] F[3,3] (x > 1)", "point interval"),
            ("x > 0 U y > 0", "unbounded interval"),
            ("F[0,1] x > 0 U[0,1] y > 0", "nested temporal"),
            ("x > 0 U[0,1] (y > 0 & F[0,1] x > 1)", "nested temporal"),
        ] {
            let a = run(src);
            assert_eq!(a.class, FragmentClass::Outside, "{src}");
            assert!(
                a.diagnostics.iter().any(|d| d.reason.contains(reason)),
                "{src}: {:?}",
                a.diagnostics
            );
        }
    }

    #[test]
    fn a_response_is_automaton_and_a_harder_one_gets_a_stronger_suggestion() {
        for src in [
            "G[0,30] ((x > 1 & x < 2) -> F[0,5] y > 1) & F[0,9] x > 3",
            "G[0,30] (x > 1 -> F[0,5] (y > 1 | y < -1)) & F[0,9] x > 3",
        ] {
            assert_eq!(run(src).class, FragmentClass::Automaton, "{src}");
        }
        let a = run("G[0,30] (x > 1 -> F[0,5] y > 1) & !(x > 2) U[0,5] y > 3");
        assert_eq!(a.class, FragmentClass::Outside);
        assert!(
            a.diagnostics[0].reason.contains("a response and an until"),
            "{a:?}"
        );
        let a = run("G[0,30] ((x > 1 & x < 2) -> G[0,5] y > 1)");
        assert_eq!(a.class, FragmentClass::Outside);
        assert!(a.diagnostics[0].reason.contains("implication"));
        assert_eq!(
            parse(a.diagnostics[0].suggestion.as_ref().unwrap()).unwrap(),
            parse("G[0,30] !(x > 1 & x < 2)").unwrap()
        );
        let (f, _) = parse_with_spans("G[0,30] ((x > 1 & x < 2) -> G[0,5] y > 1)").unwrap();
        assert_eq!(normalized(&f), f, "an outside formula is not rewritten");
    }

    #[test]
    fn every_reason() {
        let cases = [
            ("x > 1", "bare atom"),
            ("!(x > 1)", "bare negated atom"),
            ("G x > 1", "unbounded interval"),
            ("F[2,2] x > 1", "point interval"),
            ("G[0,1] z > 1", "variable `z`"),
            ("x > 0 U[0,1] y > 0 U[0,1] x > 1", "nested temporal"),
            ("G[0,1] (x > 0 -> G[0,1] y > 0)", "implication"),
            ("x > 0 -> G[0,1] y > 0", "implication"),
            (
                "G[0,1] x > 0 | F[0,1] y > 0",
                "disjunction at the top level",
            ),
            ("G[0,1] (x > 0 & F[0,1] y > 0)", "nested temporal"),
            (
                "F[0,1] (z > 0 & (y > 0 | y < -1))",
                "disjunction inside a box",
            ),
            ("F[0,1] !(z > 0 & y > 0)", "negation of a non-atom"),
            ("G[0,1] true", "constant"),
            (
                "G[0,1] !(z > 0 & (y > 0 | y < -1))",
                "disjunction inside a box",
            ),
            ("G[0,1] !!(z > 0)", "negation of a non-atom"),
            ("!(x > 0 & y > 0)", "negation of a non-atom"),
        ];
        for (src, reason) in cases {
            let a = run(src);
            assert_eq!(a.class, FragmentClass::Outside, "{src}");
            assert!(
                a.diagnostics.iter().any(|d| d.reason.contains(reason)),
                "{src}: {:?}",
                a.diagnostics
            );
        }
        let bad = Formula::Always(
            TimeInterval::bounded(0.0, 1.0),
            Box::new(Formula::Pred {
                var: "x".into(),
                op: CmpOp::Gt,
                c: f64::INFINITY,
            }),
        );
        assert!(
            audit(&bad, None).diagnostics[0]
                .reason
                .contains("not finite")
        );
        // One diagnostic per offending subformula.
        let a = run("G[0,1] (z > 0 & w > 0) & F x > 0");
        assert_eq!(a.diagnostics.len(), 3);
    }

    #[test]
    fn serde_names_are_lowercase() {
        assert_eq!(
            serde_json::to_string(&FragmentClass::Extended).unwrap(),
            "\"extended\""
        );
    }

    #[test]
    fn deep_formula_is_reported_not_overflowed() {
        let mut f = parse("x > 0").unwrap();
        for _ in 0..10_000 {
            f = Formula::Not(Box::new(f));
        }
        let a = audit(&f, None);
        assert_eq!(a.class, FragmentClass::Outside);
        assert!(a.diagnostics[0].reason.contains("deeper"));
        while let Formula::Not(inner) = f {
            f = *inner;
        }
    }
}
