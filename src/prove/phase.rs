//! Phase changes: the certified set of a phase must lie inside the certified set of the
//! phase that follows. Every state the loop is in when the switch happens is the successor
//! of a step of the old phase, hence (by that phase's claim) in the old certified set; the
//! containment makes it certified for the new phase's filter. It is sufficient, not
//! necessary (only the reachable part of the old set matters), and independent of Δt and
//! of the filter.

use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use super::enclose::{Rect, field_bounds, field_pieces, is_outside_piece};
use super::search::quarters;
use crate::field::Field;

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

/// One phase change (indices into [`crate::problem::SolvedScenario::phases`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwitchCheck {
    /// The phase before.
    pub from: usize,
    /// The phase after.
    pub to: usize,
    /// The switch time.
    pub t: f64,
    /// The finding.
    pub verdict: SwitchVerdict,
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
) -> Cell {
    let mut stack: Vec<(Rect, u32)> = quarters(from, idx).into_iter().map(|r| (r, 0)).collect();
    let (mut examined, mut unknown, mut area) = (0u64, 0u64, 0.0);
    while let Some((r, d)) = stack.pop() {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        if examined >= SWITCH_BUDGET {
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
            let (vf, vt) = (from.value(p), to.value(p));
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
/// fields are on the same grid (one scenario).
pub fn check_switch(a: &Field, b: &Field, c_a: f64, c_b: f64, depth: u32) -> SwitchVerdict {
    let stop = AtomicBool::new(false);
    let cells: Vec<Cell> = (0..a.grid().len())
        .into_par_iter()
        .map(|i| search(a, b, i, (c_a, c_b), depth, &stop))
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
