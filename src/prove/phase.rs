//! Phase changes (a time switch of one goal's schedule, or the switch to the next goal).
//! Two claims are checked, both independent of Δt and of the filter:
//!
//! - **safety** ([`check_switch_safety`]): no point certified before the switch lies in a
//!   square the new phase makes unsafe, except where the new phase's escape field covers it
//!   (a region that appears, which the loop leaves before it opens: docs/FILTERS.md,
//!   "Regions that appear"). Every other state is outside the new unsafe squares, where the
//!   sampled-data step keeps every step clear of them (in recovery mode if need be), so the
//!   switch cannot make the loop unsafe. Exact, cell by cell: the minimum of `V_from` over a
//!   new unsafe cell's square against `c_from`.
//! - **invariance** ([`check_switch`]): the certified set of a phase lies inside the
//!   certified set of the phase that follows, so a certified state stays certified. It is
//!   sufficient, not necessary (only the reachable part of the old set matters). When it
//!   fails (a region leaves and the automatic level falls, or the goal changes), the states
//!   outside the new set recover; that is reported, and it is not a safety failure.

use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use super::limits::Limits;

use super::enclose::{Rect, field_bounds, field_pieces, is_outside_piece};
use super::search::quarters;
use crate::field::Field;
use crate::grid::CellKind;

/// Result of one phase-change check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SwitchVerdict {
    /// `{V_from ≤ c} ⊆ {V_to ≤ c}`.
    Proved {
        /// Boxes bounded.
        examined: u64,
    },
    /// A point certified before the switch and not after it.
    Counterexample {
        /// The point.
        p: [f64; 2],
        /// `V_from(p) ≤ c_from`.
        v_from: f64,
        /// `V_to(p) > c_to`.
        v_to: f64,
    },
    /// Undecided boxes at the depth limit.
    Unknown {
        /// How many.
        boxes: u64,
        /// Their area.
        area: f64,
    },
}

/// Whether a phase change can put a certified state in a new unsafe square.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SwitchSafety {
    /// No certified state before the switch lies in a new unsafe square the escape does not
    /// cover.
    Safe {
        /// Cells unsafe after the switch and not before.
        new_unsafe: usize,
        /// Of those, cells of appearing regions, covered by the escape field.
        escaped: usize,
    },
    /// A certified state before the switch lies in a square the new phase makes unsafe and
    /// no escape covers (an engulfment).
    Engulfed {
        /// The cell.
        cell: usize,
        /// Its centre.
        p: [f64; 2],
        /// The least `V_from` over its square (≤ `c_from`).
        v_from: f64,
    },
}

/// What changes at a phase change.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SwitchCause {
    /// Time: a constraint's window opens or closes.
    Time,
    /// The goal: the current one is reached (or its deadline passed), the next takes over.
    Goal,
}

/// One phase change (indices into [`crate::problem::SolvedScenario::phases`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwitchCheck {
    /// The phase before.
    pub from: usize,
    /// The phase after.
    pub to: usize,
    /// The switch time (for a goal change: the earliest time it can happen).
    pub t: f64,
    /// Time or goal.
    pub cause: SwitchCause,
    /// The safety claim.
    pub safety: SwitchSafety,
    /// The invariance claim.
    pub verdict: SwitchVerdict,
}

/// Checks the safety of a switch from field `from` (level `c_from`) to field `to`, whose
/// escape mask is `escape_to`: every cell unsafe in `to` and not in `from` is either an
/// escape cell or has `V_from > c_from` on its whole closed square (`Field::min_on_cell`,
/// the exact minimum of the bilinear interpolant over the square).
pub fn check_switch_safety(
    from: &Field,
    to: &Field,
    escape_to: Option<&crate::grid::Mask>,
    c_from: f64,
) -> SwitchSafety {
    let (mut new_unsafe, mut escaped) = (0, 0);
    for idx in 0..to.grid().len() {
        if to.kinds()[idx] != CellKind::Unsafe || from.kinds()[idx] == CellKind::Unsafe {
            continue;
        }
        new_unsafe += 1;
        if escape_to.is_some_and(|e| e.kind(idx) == CellKind::Free) {
            escaped += 1;
            continue;
        }
        let v = from.min_on_cell(idx);
        if v.is_nan() || v <= c_from {
            let (lo, hi) = to.grid().cell_square(idx);
            return SwitchSafety::Engulfed {
                cell: idx,
                p: [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])],
                v_from: v,
            };
        }
    }
    SwitchSafety::Safe {
        new_unsafe,
        escaped,
    }
}

/// Boxes bounded per cell before the rest of the cell is left undecided.
const SWITCH_BUDGET: u64 = 100_000;

enum Cell {
    Done(u64),
    Cx([f64; 2], f64, f64, u64),
    Unknown(u64, f64, u64),
}

fn search(
    from: &Field,
    to: &Field,
    idx: usize,
    (c_from, c_to): (f64, f64),
    depth: u32,
    stop: &AtomicBool,
    limits: &Limits,
) -> Cell {
    let mut stack: Vec<(Rect, u32)> = quarters(from, idx).into_iter().map(|r| (r, 0)).collect();
    let (mut examined, mut unknown, mut area) = (0u64, 0u64, 0.0);
    while let Some((r, d)) = stack.pop() {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        if examined >= SWITCH_BUDGET || super::limits::late(limits, examined) {
            unknown += 1 + stack.len() as u64;
            area += (r.hi[0] - r.lo[0]) * (r.hi[1] - r.lo[1]);
            area += stack
                .iter()
                .map(|(b, _)| (b.hi[0] - b.lo[0]) * (b.hi[1] - b.lo[1]))
                .sum::<f64>();
            break;
        }
        examined += 1;
        // Points the float inside test puts outside the grid have V = 1 in both phases;
        // with c_from < 1 they are not certified before the switch, so the `to` bound
        // leaves out the outside piece (else every border box would stay undecided).
        let to_bound = field_pieces(to, &r, false).map(|ps| {
            let mut it = ps
                .into_iter()
                .filter(|fb| !(c_from < 1.0 && is_outside_piece(fb)));
            let first = it.next();
            first.map(|f| it.fold(f.value, |v, fb| v.hull(fb.value)))
        });
        let (Some(a), Some(b)) = (field_bounds(from, &r, false), to_bound) else {
            unknown += 1;
            continue;
        };
        let Some(b) = b else {
            // Only outside points: not certified before the switch.
            continue;
        };
        if a.value.lo > c_from || b.hi <= c_to {
            continue;
        }
        let mut probes = vec![r.centre()];
        if d >= depth {
            probes.extend([r.lo, r.hi, [r.lo[0], r.hi[1]], [r.hi[0], r.lo[1]]]);
        }
        for p in probes {
            let (vf, vt) = (from.value(p.into()), to.value(p.into()));
            if vf <= c_from && vt > c_to {
                stop.store(true, Ordering::Relaxed);
                return Cell::Cx(p, vf, vt, examined);
            }
        }
        if d >= depth {
            unknown += 1;
            area += (r.hi[0] - r.lo[0]) * (r.hi[1] - r.lo[1]);
            continue;
        }
        let k = usize::from(r.hi[1] - r.lo[1] > r.hi[0] - r.lo[0]);
        let mid = 0.5 * (r.lo[k] + r.hi[k]);
        let (mut a, mut b) = (r, r);
        a.hi[k] = mid;
        b.lo[k] = mid;
        stack.push((a, d + 1));
        stack.push((b, d + 1));
    }
    if unknown > 0 {
        Cell::Unknown(unknown, area, examined)
    } else {
        Cell::Done(examined)
    }
}

/// Checks `{V_a ≤ c_a} ⊆ {V_b ≤ c_b}` for the field `a` before a switch and `b` after it,
/// by branch and bound over position boxes (depth limit `depth` splits per cell). Both
/// fields are on the same grid (one scenario). Past `limits`' deadline what is left is
/// undecided (`Unknown`).
pub fn check_switch(
    a: &Field,
    b: &Field,
    c_a: f64,
    c_b: f64,
    depth: u32,
    limits: &Limits,
) -> SwitchVerdict {
    let stop = AtomicBool::new(false);
    limits.cells(a.grid().len());
    let cells: Vec<Cell> = (0..a.grid().len())
        .into_par_iter()
        .map(|i| {
            let c = search(a, b, i, (c_a, c_b), depth, &stop, limits);
            limits.step();
            c
        })
        .collect();
    let (mut examined, mut boxes, mut area) = (0u64, 0u64, 0.0);
    let mut cx = None;
    for cell in cells {
        match cell {
            Cell::Done(e) => examined += e,
            Cell::Unknown(n, ar, e) => {
                boxes += n;
                area += ar;
                examined += e;
            }
            Cell::Cx(p, vf, vt, e) => {
                examined += e;
                cx.get_or_insert(SwitchVerdict::Counterexample {
                    p,
                    v_from: vf,
                    v_to: vt,
                });
            }
        }
    }
    match cx {
        Some(v) => v,
        None if boxes > 0 => SwitchVerdict::Unknown { boxes, area },
        None => SwitchVerdict::Proved { examined },
    }
}
