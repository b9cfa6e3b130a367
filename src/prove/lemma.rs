//! The sampled-data lemma: for `barrier` and `clf-cbf` the claim holds for every certified
//! `p`, every nominal `u` and every Δt, once one Δt-independent fact about the field is
//! shown — no certified point lies in the *collar* of the unsafe squares (the points within
//! the clearance `E` of one). `docs/PROVE.md` ("The sampled-data lemma") has the theorem.
//!
//! Why it suffices. Both filters end in the sampled-data step (`filter::sampled_step`, via
//! the shared `checked_output`) or hold the position (`hold`): for `V(p) ≤ c` the successor
//! is either `p` itself or a point whose step passed `value(next) ≤ c`,
//! `segment_max(p, next) ≤ c` and `!segment_meets_unsafe(p, next)`. Membership is then the
//! check's own test (the same float `Field::value` at the same point); the clearance
//! follows from the collar: a held `p` is certified, so not in the collar; an accepted
//! segment has `V ≤ c + margin` at every real point (the `segment_max` contract), and with
//! `E > 0` the collar is shown to have `V > c + margin`, so the segment misses it; with
//! `E = 0` the segment test itself never passes a segment that meets a square (the
//! `segment_meets_unsafe` contract) and the collar is the squares.
//!
//! The collar is checked by a 2-D branch and bound over boxes covering each unsafe square
//! grown by `E`: a box is done when it is provably farther than `E` from the square or its
//! sound lower bound of `V` exceeds the threshold; otherwise its centre (at the depth limit
//! also its corners) is run through the real filter with `u = 0` — a certified point within
//! `E` of a square violates the claim for every `u`, since every step starts there — and it
//! is split. Invariant: no I/O.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::enclose::{Rect, field_bounds};
use super::geometry::unsafe_square;
use super::point::{check_point, make_filter};
use super::search::{FieldProof, Found, PartResult, UnknownBox, merge};
use super::{ProveError, ProveSettings};
use crate::field::Field;
use crate::filter::{GridField, SafetyFilter};
use crate::grid::CellKind;

/// Splits allowed below each unsafe square's collar box (2-D: 30 splits halve each side
/// 15 times).
pub const COLLAR_MAX_DEPTH: u32 = 30;

/// Boxes bounded per unsafe square before the rest of its collar is left undecided.
const COLLAR_BUDGET: u64 = 20_000;

/// A lower bound of the Euclidean distance between two boxes (0 when they overlap): the
/// per-axis gaps rounded down, their norm shrunk by a few ulps.
fn distance_lower_bound(r: &Rect, q: &Rect) -> f64 {
    let gap = |k: usize| {
        let a = (q.lo[k] - r.hi[k]).next_down();
        let b = (r.lo[k] - q.hi[k]).next_down();
        a.max(b).max(0.0)
    };
    gap(0).hypot(gap(1)) * (1.0 - 4.0 * f64::EPSILON)
}

/// The collar search around one unsafe cell's square.
fn search_square<'a>(
    field: &'a Field,
    gf: &GridField<'a>,
    filter: &mut (dyn SafetyFilter<GridField<'a>> + 'a),
    s: &ProveSettings,
    idx: usize,
    stop: &AtomicBool,
) -> PartResult {
    let g = field.grid();
    let [i, j] = g.coords(idx);
    let q = unsafe_square(field, i as i64, j as i64);
    let c = s.settings.level();
    let e = s.clearance;
    // E = 0: the held point must not lie in a square (float V > c there); E > 0: accepted
    // segments reach up to V = c + margin (the segment_max contract), so the collar needs
    // V above that.
    let threshold = if e > 0.0 { c + s.settings.margin() } else { c };
    let m = s.settings.u_max();
    let u_all = Rect {
        lo: [-m, -m],
        hi: [m, m],
    };
    let start = Rect {
        lo: [(q.lo[0] - e).next_down(), (q.lo[1] - e).next_down()],
        hi: [(q.hi[0] + e).next_up(), (q.hi[1] + e).next_up()],
    };
    let mut r = PartResult::new();
    let mut stack = vec![(start, 0u32)];
    let keep_unknown = |r: &mut PartResult, b: Rect, depth: u32| {
        let area = (b.hi[0] - b.lo[0]) * (b.hi[1] - b.lo[1]);
        let ub = UnknownBox {
            p: b,
            u: u_all,
            depth,
        };
        r.undecided(ub, area, s.keep_unknown);
    };
    while let Some((b, depth)) = stack.pop() {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        if r.stats.examined >= COLLAR_BUDGET || super::limits::late(&s.limits, r.stats.examined) {
            keep_unknown(&mut r, b, depth);
            while let Some((b, d)) = stack.pop() {
                keep_unknown(&mut r, b, d);
            }
            break;
        }
        r.stats.examined += 1;
        r.stats.max_depth = r.stats.max_depth.max(depth);
        if distance_lower_bound(&b, &q) > e {
            continue;
        }
        if field_bounds(field, &b, false).is_some_and(|fb| fb.value.lo > threshold) {
            continue;
        }
        let mut probes = vec![b.centre()];
        if depth >= COLLAR_MAX_DEPTH {
            probes.extend([b.lo, b.hi, [b.lo[0], b.hi[1]], [b.hi[0], b.lo[1]]]);
        }
        for p in probes {
            if let Some((out, violation)) = check_point(filter, gf, p, [0.0, 0.0], c, e) {
                r.found = Some(Found {
                    p,
                    u: [0.0, 0.0],
                    out,
                    violation,
                });
                stop.store(true, Ordering::Relaxed);
                return r;
            }
        }
        if depth >= COLLAR_MAX_DEPTH {
            keep_unknown(&mut r, b, depth);
            continue;
        }
        let k = usize::from(b.hi[1] - b.lo[1] > b.hi[0] - b.lo[0]);
        let mid = 0.5 * (b.lo[k] + b.hi[k]);
        let (mut lo, mut hi) = (b, b);
        lo.hi[k] = mid;
        hi.lo[k] = mid;
        stack.push((lo, depth + 1));
        stack.push((hi, depth + 1));
    }
    r
}

/// Proves the claim on one field for `barrier` / `clf-cbf` by the sampled-data lemma
/// (every Δt at once): the collar search over every unsafe square, in parallel. The whole
/// grid's measure is `proved_by_lemma` minus what the collar search leaves undecided.
pub fn prove_by_lemma(field: &Field, s: &ProveSettings) -> Result<FieldProof, ProveError> {
    s.validate()?;
    let start = Instant::now();
    let gf = GridField::new(field);
    make_filter(s.filter, s.settings, &gf)?;
    let stop = AtomicBool::new(false);
    let unsafe_cells: Vec<usize> = (0..field.grid().len())
        .filter(|&i| field.kinds()[i] == CellKind::Unsafe)
        .collect();
    s.limits.cells(unsafe_cells.len());
    let results: Vec<PartResult> = unsafe_cells
        .into_par_iter()
        .map_init(
            || {
                make_filter(s.filter, s.settings, &gf)
                    .expect("built once above with the same inputs")
            },
            |filter, idx| {
                let r = search_square(field, &gf, filter.as_mut(), s, idx, &stop);
                s.limits.step();
                r
            },
        )
        .collect();
    // Only the collar's counters add up: its measures are not the grid's (set below).
    let mut proof = merge(results, s.keep_unknown, |total, part| {
        total.examined += part.examined;
        total.max_depth = total.max_depth.max(part.max_depth);
        total.unknown += part.unknown;
    });
    let g = field.grid();
    let area = (g.upper()[0] - g.origin()[0]) * (g.upper()[1] - g.origin()[1]);
    if proof.counterexample.is_none() {
        proof.stats.proved_by_lemma = (area - proof.stats.unknown).max(0.0);
    }
    proof.lemma = true;
    proof.seconds = start.elapsed().as_secs_f64();
    Ok(proof)
}
