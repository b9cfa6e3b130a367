//! The claim at one point, in plain arithmetic, through the real filter on the real field:
//! the counterexample test of the branch and bound, and the replay of a counterexample.

use super::geometry::segment_violation;
use super::{FilterKind, ProveError};
use crate::field::Field;
use crate::filter::{BarrierField, FilterOutput, FilterSettings, GridField, SafetyFilter};

/// How the claim fails at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepViolation {
    /// The successor has `V > c`.
    LeavesSet {
        /// `V(p')`.
        value_next: f64,
    },
    /// The segment `p → p'` comes within the clearance `E` of (or meets) an unsafe square.
    NearUnsafe {
        /// The unsafe cell.
        cell: usize,
        /// The segment's distance to its square (0 when it meets it).
        distance: f64,
    },
    /// The filter returned a non-finite successor.
    NonFinite,
}

impl StepViolation {
    /// One line for reports.
    pub fn describe(&self, c: f64, e: f64) -> String {
        match *self {
            StepViolation::LeavesSet { value_next } => {
                format!("the successor has V = {value_next} > c = {c}")
            }
            StepViolation::NearUnsafe { cell, distance } => format!(
                "the step passes at distance {distance} (clearance required: > {e}) from unsafe cell {cell}"
            ),
            StepViolation::NonFinite => "the successor is not finite".to_owned(),
        }
    }
}

/// A boxed filter of `kind` for `gf`.
pub fn make_filter<'a>(
    kind: FilterKind,
    settings: FilterSettings,
    gf: &GridField<'a>,
) -> Result<Box<dyn SafetyFilter<GridField<'a>> + 'a>, ProveError> {
    let err = |error| ProveError::Filter {
        filter: kind.name(),
        error,
    };
    kind.build(settings, gf)
        .map_err(err)?
        .map(|f| f as Box<dyn SafetyFilter<GridField<'a>> + 'a>)
        .ok_or(ProveError::NoFilter)
}

/// Runs the filter at `(p, u)` and tests the claim: `None` when `p` is not certified
/// (`V(p) > c`) or the claim holds; otherwise the filter's output and the violation.
pub fn check_point<'a>(
    filter: &mut (dyn SafetyFilter<GridField<'a>> + 'a),
    gf: &GridField<'a>,
    p: [f64; 2],
    u: [f64; 2],
    c: f64,
    clearance: f64,
) -> Option<(FilterOutput, StepViolation)> {
    let v = gf.value(p.into());
    // Written so that a NaN value counts as not certified / violated.
    if v.is_nan() || v > c {
        return None;
    }
    let out = filter.filter(gf, p.into(), u.into(), 0.0);
    let next = out.next;
    if !(next[0].is_finite() && next[1].is_finite()) {
        return Some((out, StepViolation::NonFinite));
    }
    let vn = gf.value(next);
    if vn.is_nan() || vn > c {
        return Some((out, StepViolation::LeavesSet { value_next: vn }));
    }
    segment_violation(gf.field(), p, next.into(), clearance)
        .map(|(cell, distance)| (out, StepViolation::NearUnsafe { cell, distance }))
}

/// Replays `(p, u)` on `field` with a fresh filter: the violation, if the claim fails there.
pub fn replay(
    field: &Field,
    kind: FilterKind,
    settings: FilterSettings,
    clearance: f64,
    p: [f64; 2],
    u: [f64; 2],
) -> Result<Option<(FilterOutput, StepViolation)>, ProveError> {
    let gf = GridField::new(field);
    let mut f = make_filter(kind, settings, &gf)?;
    Ok(check_point(
        f.as_mut(),
        &gf,
        p,
        u,
        settings.level(),
        clearance,
    ))
}
