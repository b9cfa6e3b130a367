//! Offline evaluation of a formula at every sample of a trace: quantitative robustness
//! and Boolean satisfaction, with the discrete-time conventions of `docs/STL.md`.
//!
//! The formula is evaluated bottom-up over whole signals: each node turns its operands'
//! signals into its own signal with one O(n) pass, and the tree is walked with an
//! explicit stack, so neither the trace length nor the formula depth uses the call stack.

use thiserror::Error;

use super::ast::{CmpOp, Formula, TimeInterval};
use super::trace::Trace;
use super::window::{self, Extremum, Lattice, join, meet};

/// Relative tolerance for a time bound to count as a whole number of sampling periods.
pub const PERIOD_TOLERANCE: f64 = 1e-9;

/// Why a formula could not be evaluated on a trace.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum EvalError {
    /// The formula reads a variable the trace does not have.
    #[error("unknown variable `{name}`: the trace has {available}; rename it or add that column")]
    UnknownVariable {
        /// The missing variable.
        name: String,
        /// The trace's variables, comma-separated.
        available: String,
    },
    /// A predicate constant is NaN or infinite (only possible in a hand-built AST).
    #[error("predicate `{var} {op} {c}` has a non-finite constant: use a finite number")]
    NonFiniteConstant {
        /// The predicate's variable.
        var: String,
        /// The operator symbol.
        op: &'static str,
        /// The constant.
        c: f64,
    },
    /// An interval violates `0 <= a <= b`, both finite (only possible in a hand-built AST).
    #[error("interval [{lo}, {hi}] is invalid: bounds must be finite with 0 <= a <= b")]
    InvalidInterval {
        /// Lower bound.
        lo: f64,
        /// Upper bound (`inf` if unbounded).
        hi: f64,
    },
    /// A time bound is not a whole number of sampling periods.
    #[error(
        "time bound {bound} s is not a whole multiple of the sampling period {period} s: \
         choose bounds that are multiples of the period, or resample the trace"
    )]
    BoundNotMultiple {
        /// The bound, seconds.
        bound: f64,
        /// The trace's period, seconds.
        period: f64,
    },
}

/// Robustness of `f` at every sample of `trace` (`+∞`/`−∞` for `true`/`false` and for
/// empty windows, as documented in `docs/STL.md`). Never NaN.
pub fn robustness(f: &Formula, trace: &Trace) -> Result<Vec<f64>, EvalError> {
    evaluate::<f64>(f, trace)
}

/// Boolean satisfaction of `f` at every sample of `trace`.
pub fn satisfied(f: &Formula, trace: &Trace) -> Result<Vec<bool>, EvalError> {
    evaluate::<bool>(f, trace)
}

/// A value domain with an atom semantics.
trait Semantics: Lattice {
    fn atom(column: &[f64], op: CmpOp, c: f64) -> Vec<Self>;
}

impl Semantics for f64 {
    fn atom(column: &[f64], op: CmpOp, c: f64) -> Vec<f64> {
        match op {
            CmpOp::Ge | CmpOp::Gt => column.iter().map(|&x| x - c).collect(),
            CmpOp::Le | CmpOp::Lt => column.iter().map(|&x| c - x).collect(),
            CmpOp::Eq => column.iter().map(|&x| -(x - c).abs()).collect(),
            CmpOp::Ne => column.iter().map(|&x| (x - c).abs()).collect(),
        }
    }
}

impl Semantics for bool {
    fn atom(column: &[f64], op: CmpOp, c: f64) -> Vec<bool> {
        match op {
            CmpOp::Ge => column.iter().map(|&x| x >= c).collect(),
            CmpOp::Gt => column.iter().map(|&x| x > c).collect(),
            CmpOp::Le => column.iter().map(|&x| x <= c).collect(),
            CmpOp::Lt => column.iter().map(|&x| x < c).collect(),
            CmpOp::Eq => column.iter().map(|&x| x == c).collect(),
            CmpOp::Ne => column.iter().map(|&x| x != c).collect(),
        }
    }
}

/// A time interval converted to sample indices, each clamped to `n` (any index `>= n` is
/// past the end and behaves like `n`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct IndexWindow {
    pub lo: usize,
    pub hi: Option<usize>,
}

/// Converts seconds to a whole number of periods, or says why not.
fn to_index(bound: f64, period: f64, n: usize) -> Result<usize, EvalError> {
    let q = bound / period;
    let k = q.round();
    if (q - k).abs() > PERIOD_TOLERANCE * k.abs().max(1.0) {
        return Err(EvalError::BoundNotMultiple { bound, period });
    }
    // `as` saturates; anything at or past n is equivalent to n.
    Ok((k as usize).min(n))
}

pub(crate) fn index_window(
    iv: &TimeInterval,
    period: f64,
    n: usize,
) -> Result<IndexWindow, EvalError> {
    let bad = || EvalError::InvalidInterval {
        lo: iv.lo,
        hi: iv.hi.unwrap_or(f64::INFINITY),
    };
    if !(iv.lo.is_finite() && iv.lo >= 0.0) {
        return Err(bad());
    }
    if let Some(hi) = iv.hi
        && !(hi.is_finite() && hi >= iv.lo)
    {
        return Err(bad());
    }
    let lo = to_index(iv.lo, period, n)?;
    let hi = iv.hi.map(|h| to_index(h, period, n)).transpose()?;
    Ok(IndexWindow { lo, hi })
}

/// Children of a node, in operand order.
fn children(f: &Formula) -> (Option<&Formula>, Option<&Formula>) {
    match f {
        Formula::True | Formula::False | Formula::Pred { .. } => (None, None),
        Formula::Not(a) | Formula::Always(_, a) | Formula::Eventually(_, a) => (Some(a), None),
        Formula::And(a, b)
        | Formula::Or(a, b)
        | Formula::Implies(a, b)
        | Formula::Until(_, a, b) => (Some(a), Some(b)),
    }
}

/// The nodes of `f` in post-order (operands before their operator), without recursion.
pub(crate) fn postorder(f: &Formula) -> Vec<&Formula> {
    let mut out = Vec::new();
    let mut stack: Vec<(&Formula, bool)> = vec![(f, false)];
    while let Some((node, expanded)) = stack.pop() {
        if expanded {
            out.push(node);
            continue;
        }
        stack.push((node, true));
        let (a, b) = children(node);
        // Pushed in reverse so that the left operand is finished first.
        if let Some(b) = b {
            stack.push((b, false));
        }
        if let Some(a) = a {
            stack.push((a, false));
        }
    }
    out
}

fn evaluate<T: Semantics>(f: &Formula, trace: &Trace) -> Result<Vec<T>, EvalError> {
    let n = trace.len();
    let period = trace.period();
    let order = postorder(f);
    // Validate everything before computing anything, so errors are cheap.
    for node in &order {
        match node {
            Formula::Pred { var, op, c } => {
                if trace.column(var).is_none() {
                    return Err(EvalError::UnknownVariable {
                        name: var.clone(),
                        available: trace.names().join(", "),
                    });
                }
                if !c.is_finite() {
                    return Err(EvalError::NonFiniteConstant {
                        var: var.clone(),
                        op: op.symbol(),
                        c: *c,
                    });
                }
            }
            Formula::Always(iv, _) | Formula::Eventually(iv, _) | Formula::Until(iv, _, _) => {
                index_window(iv, period, n)?;
            }
            _ => {}
        }
    }
    let mut values: Vec<Vec<T>> = Vec::new();
    for node in order {
        let v = match node {
            Formula::True => vec![T::TOP; n],
            Formula::False => vec![T::BOT; n],
            Formula::Pred { var, op, c } => {
                let col = trace.column(var).expect("validated above");
                T::atom(col, *op, *c)
            }
            Formula::Not(_) => {
                let mut a = values.pop().expect("operand evaluated");
                a.iter_mut().for_each(|x| *x = x.neg());
                a
            }
            Formula::And(_, _) | Formula::Or(_, _) | Formula::Implies(_, _) => {
                let b = values.pop().expect("operand evaluated");
                let mut a = values.pop().expect("operand evaluated");
                match node {
                    Formula::And(..) => a.iter_mut().zip(&b).for_each(|(x, &y)| *x = meet(*x, y)),
                    Formula::Or(..) => a.iter_mut().zip(&b).for_each(|(x, &y)| *x = join(*x, y)),
                    _ => a
                        .iter_mut()
                        .zip(&b)
                        .for_each(|(x, &y)| *x = join(x.neg(), y)),
                }
                a
            }
            Formula::Always(iv, _) | Formula::Eventually(iv, _) => {
                let a = values.pop().expect("operand evaluated");
                let w = index_window(iv, period, n)?;
                let ext = if matches!(node, Formula::Always(..)) {
                    Extremum::Min
                } else {
                    Extremum::Max
                };
                window::temporal(&a, w.lo, w.hi, ext)
            }
            Formula::Until(iv, _, _) => {
                let b = values.pop().expect("operand evaluated");
                let a = values.pop().expect("operand evaluated");
                let w = index_window(iv, period, n)?;
                window::until(&a, &b, w.lo, w.hi)
            }
        };
        values.push(v);
    }
    Ok(values.pop().expect("the root is evaluated last"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stl::parse::parse;

    const INF: f64 = f64::INFINITY;

    fn trace(period: f64, x: &[f64]) -> Trace {
        Trace::new(period, vec![("x".into(), x.to_vec())]).unwrap()
    }

    fn rob(src: &str, t: &Trace) -> Vec<f64> {
        robustness(&parse(src).unwrap(), t).unwrap()
    }

    fn sat(src: &str, t: &Trace) -> Vec<bool> {
        satisfied(&parse(src).unwrap(), t).unwrap()
    }

    #[test]
    fn atoms_hand_computed() {
        let t = trace(1.0, &[1.0, 2.0, 3.0]);
        assert_eq!(rob("x >= 2", &t), vec![-1.0, 0.0, 1.0]);
        assert_eq!(rob("x > 2", &t), vec![-1.0, 0.0, 1.0]);
        assert_eq!(rob("x <= 2", &t), vec![1.0, 0.0, -1.0]);
        assert_eq!(rob("2 > x", &t), vec![1.0, 0.0, -1.0]);
        assert_eq!(rob("x == 2", &t), vec![-1.0, 0.0, -1.0]);
        assert_eq!(rob("x != 2", &t), vec![1.0, 0.0, 1.0]);
        assert_eq!(sat("x >= 2", &t), vec![false, true, true]);
        assert_eq!(sat("x > 2", &t), vec![false, false, true]);
        assert_eq!(sat("x <= 2", &t), vec![true, true, false]);
        assert_eq!(sat("x < 2", &t), vec![true, false, false]);
        assert_eq!(sat("x == 2", &t), vec![false, true, false]);
        assert_eq!(sat("x != 2", &t), vec![true, false, true]);
        assert_eq!(rob("true", &t), vec![INF; 3]);
        assert_eq!(rob("false", &t), vec![-INF; 3]);
    }

    #[test]
    fn boolean_connectives_hand_computed() {
        let t = Trace::new(
            1.0,
            vec![("x".into(), vec![1.0, -2.0]), ("y".into(), vec![3.0, -1.0])],
        )
        .unwrap();
        assert_eq!(rob("x > 0 and y > 0", &t), vec![1.0, -2.0]);
        assert_eq!(rob("x > 0 or y > 0", &t), vec![3.0, -1.0]);
        assert_eq!(rob("not x > 0", &t), vec![-1.0, 2.0]);
        // implies = max(-a, b)
        assert_eq!(rob("x > 0 -> y > 0", &t), vec![3.0, 2.0]);
        assert_eq!(sat("x > 0 -> y > 0", &t), vec![true, true]);
    }

    #[test]
    fn bounded_temporal_and_end_of_trace() {
        let t = trace(0.5, &[0.0, 3.0, 1.0, 2.0]);
        // [0.5, 1] s = indices [1, 2].
        assert_eq!(rob("always[0.5,1] x > 0", &t), vec![1.0, 1.0, 2.0, INF]);
        assert_eq!(
            rob("eventually[0.5,1] x > 0", &t),
            vec![3.0, 2.0, 2.0, -INF]
        );
        assert_eq!(sat("always[0.5,1] x > 0", &t), vec![true, true, true, true]);
        assert_eq!(
            sat("eventually[0.5,1] x > 0", &t),
            vec![true, true, true, false]
        );
        // Window longer than the trace.
        assert_eq!(rob("G[0,100] x > 0", &t), vec![0.0, 1.0, 1.0, 2.0]);
        assert_eq!(rob("F[0:100] x > 0", &t), vec![3.0, 3.0, 2.0, 2.0]);
        assert_eq!(rob("G[5,6] x > 0", &t), vec![INF; 4]);
        // Unbounded forms run to the end.
        assert_eq!(rob("always x > 0", &t), vec![0.0, 1.0, 1.0, 2.0]);
        assert_eq!(rob("eventually x > 0", &t), vec![3.0, 3.0, 2.0, 2.0]);
        assert_eq!(rob("always[1,inf] x > 0", &t), vec![1.0, 2.0, INF, INF]);
    }

    #[test]
    fn until_hand_computed_and_end_of_trace() {
        let t = Trace::new(
            1.0,
            vec![
                ("x".into(), vec![2.0, 2.0, -1.0, 5.0]),
                ("y".into(), vec![-4.0, 1.0, 3.0, 0.5]),
            ],
        )
        .unwrap();
        // i=0, j in [0,2]: j=0: -4; j=1: min(1, 2)=1; j=2: min(3, min(2,2))=2 -> 2.
        // i=1, j in [1,3]: j=1: 1; j=2: min(3, 2)=2; j=3: min(0.5, min(2,-1))=-1 -> 2.
        // i=2, j in [2,3]: 3; i=3: 0.5.
        assert_eq!(rob("x > 0 until[0,2] y > 0", &t), vec![2.0, 2.0, 3.0, 0.5]);
        // i=0, j in [1,2]: j=1: min(1, 2)=1; j=2: 2 -> 2. i=2, j=3: min(0.5,-1)=-1.
        // i=3: window past the end -> -inf.
        assert_eq!(rob("x > 0 U[1,2] y > 0", &t), vec![2.0, 2.0, -1.0, -INF]);
        assert_eq!(
            sat("x > 0 U[1,2] y > 0", &t),
            vec![true, true, false, false]
        );
        assert_eq!(rob("x > 0 until y > 0", &t), vec![2.0, 2.0, 3.0, 0.5]);
    }

    #[test]
    fn errors_name_the_problem() {
        let t = trace(0.5, &[0.0, 1.0]);
        let e = robustness(&parse("z > 0").unwrap(), &t).unwrap_err();
        assert_eq!(
            e,
            EvalError::UnknownVariable {
                name: "z".into(),
                available: "x".into()
            }
        );
        assert!(e.to_string().contains("`z`"));
        let e = robustness(&parse("G[0,0.75] x > 0").unwrap(), &t).unwrap_err();
        assert_eq!(
            e,
            EvalError::BoundNotMultiple {
                bound: 0.75,
                period: 0.5
            }
        );
        assert!(e.to_string().contains("0.75") && e.to_string().contains("0.5"));
        // Within tolerance: 0.1 * 3 is not exactly 0.3 in binary.
        let t = trace(0.1, &[0.0, 1.0, 2.0, 3.0]);
        assert_eq!(rob("F[0.3,0.3] x > 0", &t), vec![3.0, -INF, -INF, -INF]);
        let bad = Formula::Always(TimeInterval::bounded(2.0, 1.0), Box::new(Formula::True));
        assert!(matches!(
            robustness(&bad, &t),
            Err(EvalError::InvalidInterval { .. })
        ));
        let bad = Formula::Pred {
            var: "x".into(),
            op: CmpOp::Ge,
            c: f64::NAN,
        };
        assert!(matches!(
            satisfied(&bad, &t),
            Err(EvalError::NonFiniteConstant { .. })
        ));
    }

    #[test]
    fn deep_formula_does_not_recurse() {
        let mut f = Formula::Pred {
            var: "x".into(),
            op: CmpOp::Gt,
            c: 0.0,
        };
        for _ in 0..10_000 {
            f = Formula::Not(Box::new(f));
        }
        let t = trace(1.0, &[1.0]);
        assert_eq!(robustness(&f, &t).unwrap(), vec![1.0]);
        // Dropping a deep Box chain recurses; unwind it by hand.
        while let Formula::Not(inner) = f {
            f = *inner;
        }
    }
}
