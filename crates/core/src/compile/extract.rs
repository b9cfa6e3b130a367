//! From a formula of the (extended) fragment to timed regions: keep-out and keep-in
//! constraints from `G`, goal regions from `F`.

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
}

/// One `F[a,b]` conjunct: reach one of the boxes at some time in `[a, b]`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Goal {
    /// The alternative boxes (a disjunction under `F`).
    pub regions: Vec<Region>,
    /// `[a, b]` in seconds.
    pub interval: [f64; 2],
    /// The conjunct as printed STL.
    pub source: String,
}

/// The regions of a specification; goals in the order they are visited (by deadline).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CompiledSpec {
    /// Always-constraints.
    pub constraints: Vec<Constraint>,
    /// Eventually-goals, sorted by deadline `b` (ties keep formula order).
    pub goals: Vec<Goal>,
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

/// Compiles a formula: a conjunction of `G[a,b]` and `F[a,b]` conjuncts over boxes.
pub fn compile_formula(f: &Formula) -> Result<CompiledSpec, CompileError> {
    let mut conjuncts = Vec::new();
    flatten_and(f, &mut conjuncts);
    let mut constraints = Vec::new();
    let mut goals = Vec::new();
    for c in conjuncts {
        match c {
            Formula::True => {}
            Formula::Always(i, body) => {
                let interval = bounded(c, i)?;
                // `G[a,b](l₁ ∧ … ∧ ¬B₁ ∧ …)` is `G[a,b](l₁ ∧ …) ∧ G[a,b] ¬B₁ ∧ …`: the
                // literals make one keep-in box, each negated box a keep-out box.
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
                    });
                }
            }
            Formula::Eventually(i, body) => {
                let interval = bounded(c, i)?;
                let mut alternatives = Vec::new();
                flatten_or(body, &mut alternatives);
                let regions = alternatives
                    .into_iter()
                    .map(literal_box)
                    .collect::<Result<Vec<_>, _>>()?;
                goals.push(Goal {
                    regions,
                    interval,
                    source: c.to_string(),
                });
            }
            _ => {
                return Err(unsupported(
                    c,
                    "each conjunct must be one bounded G[a,b] or F[a,b] over boxes",
                ));
            }
        }
    }
    if goals.is_empty() {
        return Err(CompileError::NoGoal);
    }
    goals.sort_by(|a, b| a.interval[1].total_cmp(&b.interval[1]));
    Ok(CompiledSpec { constraints, goals })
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
        assert!(c.constraints[0].region.contains([0.0, 0.0]));
        assert!(!c.constraints[0].region.contains([0.06, 0.0]));
        assert!(c.goals[0].regions[0].contains([0.25, 0.25]));
    }

    #[test]
    fn goals_sorted_by_deadline_and_disjunctions() {
        let c = compile("F[0,20](x > 0.5) & F[0,10](x < -0.5 | y < -0.5)").unwrap();
        assert_eq!(c.goals[0].interval, [0.0, 10.0]);
        assert_eq!(c.goals[0].regions.len(), 2);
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
            "G (x > 1) & F[0,1](x > 2)",
            "G[0,5](x > 1 | y > 1) & F[0,1](x > 2)",
            "x > 1 & F[0,1](x > 2)",
        ] {
            assert!(
                matches!(compile(s), Err(CompileError::Unsupported { .. })),
                "{s}"
            );
        }
    }
}
