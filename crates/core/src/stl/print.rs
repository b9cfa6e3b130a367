//! Printing formulas back to concrete syntax.
//!
//! The output uses RTAMT's keywords and parenthesises every operand that is not a
//! predicate, a constant or a negation, so it reads the same under this crate's
//! precedence and under RTAMT's (which differs: there `or` binds tighter than `and`, and
//! a prefix temporal operator's body extends over `and`/`or`/`implies`).
//! `parse(&f.to_string()) == Ok(f)` for every formula whose variables are identifiers
//! ([`super::parse::is_identifier`]), whose constants are finite and whose intervals are
//! valid. Numbers print in Rust's shortest round-trip form, so the round trip is exact.

use std::fmt;

use super::ast::{Formula, TimeInterval};

/// A float in the shortest form that parses back to the same value.
fn number(v: f64) -> String {
    let plain = format!("{v}");
    // `{}` never uses an exponent, which is long for large or tiny magnitudes.
    if plain.len() <= 24 {
        plain
    } else {
        format!("{v:?}")
    }
}

fn interval(iv: &TimeInterval) -> String {
    match iv.hi {
        None if iv.lo == 0.0 => String::new(),
        None => format!("[{},inf]", number(iv.lo)),
        Some(hi) => format!("[{},{}]", number(iv.lo), number(hi)),
    }
}

/// Operands printed without parentheses.
fn is_simple(f: &Formula) -> bool {
    matches!(
        f,
        Formula::True | Formula::False | Formula::Pred { .. } | Formula::Not(_)
    )
}

struct Operand<'a>(&'a Formula);

impl fmt::Display for Operand<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if is_simple(self.0) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "({})", self.0)
        }
    }
}

/// The body of a prefix temporal operator may also be another prefix operator.
struct Body<'a>(&'a Formula);

impl fmt::Display for Body<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Formula::Always(..) | Formula::Eventually(..) => write!(f, "{}", self.0),
            other => write!(f, "{}", Operand(other)),
        }
    }
}

impl fmt::Display for Formula {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Formula::True => write!(f, "true"),
            Formula::False => write!(f, "false"),
            Formula::Pred { var, op, c } => write!(f, "{var} {} {}", op.symbol(), number(*c)),
            Formula::Not(a) => write!(f, "not {}", Operand(a)),
            Formula::And(a, b) => write!(f, "{} and {}", Operand(a), Operand(b)),
            Formula::Or(a, b) => write!(f, "{} or {}", Operand(a), Operand(b)),
            Formula::Implies(a, b) => write!(f, "{} implies {}", Operand(a), Operand(b)),
            Formula::Always(iv, a) => write!(f, "always{} {}", interval(iv), Body(a)),
            Formula::Eventually(iv, a) => write!(f, "eventually{} {}", interval(iv), Body(a)),
            Formula::Until(iv, a, b) => {
                write!(f, "{} until{} {}", Operand(a), interval(iv), Operand(b))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::stl::parse::parse;

    #[test]
    fn prints_concrete_syntax() {
        for (src, printed) in [
            (
                "G[0,5] (x > 0 & !(y < 1e-7))",
                "always[0,5] (x > 0 and not y < 0.0000001)",
            ),
            ("F x >= -2.5", "eventually x >= -2.5"),
            (
                "(G[1,inf] x > 0) U[0.5,2] y == 3",
                "(always[1,inf] x > 0) until[0.5,2] y == 3",
            ),
            (
                "a > 0 -> (b > 0 | c > 1e300)",
                "a > 0 implies (b > 0 or c > 1e300)",
            ),
            (
                "G F[0,1] (true & false)",
                "always eventually[0,1] (true and false)",
            ),
            (
                "G F[0,1] true & false",
                "(always eventually[0,1] true) and false",
            ),
            ("!!(x != 0)", "not not x != 0"),
            ("!(G x>0)", "not (always x > 0)"),
        ] {
            let f = parse(src).unwrap();
            assert_eq!(f.to_string(), printed);
            assert_eq!(parse(printed).unwrap(), f);
        }
    }
}
