//! The STL abstract syntax tree.
//!
//! The tree is normalised: a predicate always reads `var op constant` (the parser flips
//! `3 < x` into `x > 3`), so printing and re-parsing gives back the same tree. Source
//! positions are not stored here; the parser returns them in a parallel [`SpanTree`].

use serde::{Deserialize, Serialize};

/// A comparison operator of an atomic predicate `var op c`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum CmpOp {
    /// `>=`
    Ge,
    /// `>`
    Gt,
    /// `<=`
    Le,
    /// `<`
    Lt,
    /// `==`
    Eq,
    /// `!=`
    Ne,
}

impl CmpOp {
    /// The operator with its sides swapped: `c op x` is `x op.flip() c`.
    pub fn flip(self) -> CmpOp {
        match self {
            CmpOp::Ge => CmpOp::Le,
            CmpOp::Gt => CmpOp::Lt,
            CmpOp::Le => CmpOp::Ge,
            CmpOp::Lt => CmpOp::Gt,
            CmpOp::Eq => CmpOp::Eq,
            CmpOp::Ne => CmpOp::Ne,
        }
    }

    /// The complement: `!(x op c)` holds exactly where `x op.negate() c` does (finite
    /// values; `>=` and `<`, `>` and `<=`, `==` and `!=` swap).
    pub fn negate(self) -> CmpOp {
        match self {
            CmpOp::Ge => CmpOp::Lt,
            CmpOp::Gt => CmpOp::Le,
            CmpOp::Le => CmpOp::Gt,
            CmpOp::Lt => CmpOp::Ge,
            CmpOp::Eq => CmpOp::Ne,
            CmpOp::Ne => CmpOp::Eq,
        }
    }

    /// The concrete syntax of the operator.
    pub fn symbol(self) -> &'static str {
        match self {
            CmpOp::Ge => ">=",
            CmpOp::Gt => ">",
            CmpOp::Le => "<=",
            CmpOp::Lt => "<",
            CmpOp::Eq => "==",
            CmpOp::Ne => "!=",
        }
    }
}

/// A time interval `[lo, hi]` in seconds, `hi = None` meaning unbounded (`[lo, inf)`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeInterval {
    /// Lower bound in seconds, finite and `>= 0`.
    pub lo: f64,
    /// Upper bound in seconds, finite and `>= lo`, or `None` for unbounded.
    pub hi: Option<f64>,
}

impl TimeInterval {
    /// A bounded interval.
    pub fn bounded(lo: f64, hi: f64) -> TimeInterval {
        TimeInterval { lo, hi: Some(hi) }
    }

    /// The interval `[0, inf)`, used by the unbounded operator forms.
    pub fn unbounded() -> TimeInterval {
        TimeInterval { lo: 0.0, hi: None }
    }
}

/// An STL formula.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Formula {
    /// `true`
    True,
    /// `false`
    False,
    /// `var op c` with `c` finite.
    Pred {
        /// Signal variable name.
        var: String,
        /// Comparison operator.
        op: CmpOp,
        /// The constant, finite.
        c: f64,
    },
    /// `not φ`
    Not(Box<Formula>),
    /// `φ and ψ`
    And(Box<Formula>, Box<Formula>),
    /// `φ or ψ`
    Or(Box<Formula>, Box<Formula>),
    /// `φ implies ψ`
    Implies(Box<Formula>, Box<Formula>),
    /// `always[a,b] φ`
    Always(TimeInterval, Box<Formula>),
    /// `eventually[a,b] φ`
    Eventually(TimeInterval, Box<Formula>),
    /// `φ until[a,b] ψ`
    Until(TimeInterval, Box<Formula>, Box<Formula>),
}

/// A byte range `[start, end)` in the source text.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Span {
    /// First byte.
    pub start: usize,
    /// One past the last byte.
    pub end: usize,
}

/// Source spans of a parsed formula, mirroring its tree: `children` are in the order of
/// the node's operands (`Not`/`Always`/`Eventually`: one; binary nodes and `Until`: two).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SpanTree {
    /// The span of this subformula, parentheses excluded.
    pub span: Span,
    /// The spans of the operands.
    pub children: Vec<SpanTree>,
}
