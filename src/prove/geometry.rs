//! Distances between boxes or segments and the unsafe cells' squares.

use super::enclose::Rect;
use super::interval::Interval;
use crate::field::Field;
use crate::filter::segment::segment_meets_box;
use crate::grid::CellKind;

/// Scanning more cells than this for one box is not attempted (the box is reported as not
/// provably clear, which is never unsound).
const MAX_SCAN: i64 = 1 << 10;

/// Index range of cells whose square may come within `pad` of `[lo, hi]` on axis `k`.
pub(super) fn cell_range(field: &Field, lo: f64, hi: f64, pad: f64, k: usize) -> (i64, i64) {
    let g = field.grid();
    let n = g.shape()[k] as i64;
    let o = g.origin()[k];
    let h = g.cell();
    let a = ((lo - pad - o) / h).floor() as i64 - 1;
    let b = ((hi + pad - o) / h).floor() as i64 + 1;
    (a.clamp(0, n), b.clamp(-1, n - 1))
}

/// Outer bounds of the real square of cell `(i, j)`: `[o + i h, o + (i+1) h]` per axis,
/// with the products and sums rounded outward.
pub(super) fn unsafe_square(field: &Field, i: i64, j: i64) -> Rect {
    square(field, i, j)
}

fn square(field: &Field, i: i64, j: i64) -> Rect {
    let g = field.grid();
    let o = g.origin();
    let h = Interval::point(g.cell());
    let lo = |k: usize, c: i64| (Interval::point(o[k]) + Interval::point(c as f64) * h).lo;
    let hi = |k: usize, c: i64| (Interval::point(o[k]) + Interval::point((c + 1) as f64) * h).hi;
    Rect {
        lo: [lo(0, i), lo(1, j)],
        hi: [hi(0, i), hi(1, j)],
    }
}

/// Whether every point of `rect` is provably farther than `e` from every unsafe square:
/// for each square, one axis separates them by more than `e` (which bounds the Euclidean
/// distance from below). Boxes outside the grid are judged by their unsafe squares only;
/// leaving the grid is a matter of `V` (it is 1 outside).
pub fn provably_clear(field: &Field, rect: &Rect, e: f64) -> bool {
    let (i0, i1) = cell_range(field, rect.lo[0], rect.hi[0], e, 0);
    let (j0, j1) = cell_range(field, rect.lo[1], rect.hi[1], e, 1);
    if (i1 - i0 + 1).max(0) * (j1 - j0 + 1).max(0) > MAX_SCAN {
        return false;
    }
    let lo = [(rect.lo[0] - e).next_down(), (rect.lo[1] - e).next_down()];
    let hi = [(rect.hi[0] + e).next_up(), (rect.hi[1] + e).next_up()];
    let nx = field.grid().nx() as i64;
    let kinds = field.kinds();
    for j in j0..=j1 {
        for i in i0..=i1 {
            if kinds[(j * nx + i) as usize] != CellKind::Unsafe {
                continue;
            }
            let q = square(field, i, j);
            let separated = (0..2).any(|k| hi[k] < q.lo[k] || lo[k] > q.hi[k]);
            if !separated {
                return false;
            }
        }
    }
    true
}

fn dist_point_box(p: [f64; 2], q: &Rect) -> f64 {
    let dx = (q.lo[0] - p[0]).max(0.0).max(p[0] - q.hi[0]);
    let dy = (q.lo[1] - p[1]).max(0.0).max(p[1] - q.hi[1]);
    dx.hypot(dy)
}

fn dist_point_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let n2 = d[0] * d[0] + d[1] * d[1];
    let t = if n2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / n2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - (a[0] + t * d[0])).hypot(p[1] - (a[1] + t * d[1]))
}

/// Euclidean distance from the segment `[a, b]` to the closed box `q` (0 when they meet).
/// For disjoint convex sets in the plane the nearest pair has a vertex of one of them, so
/// the minimum over the two endpoints and the four corners is exact (up to rounding).
pub fn segment_box_distance(a: [f64; 2], b: [f64; 2], q: &Rect) -> f64 {
    if segment_meets_box(a, b, q.lo, q.hi) {
        return 0.0;
    }
    let corners = [q.lo, [q.hi[0], q.lo[1]], [q.lo[0], q.hi[1]], q.hi];
    let mut m = dist_point_box(a, q).min(dist_point_box(b, q));
    for c in corners {
        m = m.min(dist_point_segment(c, a, b));
    }
    m
}

/// The first unsafe cell (index, distance) whose square the segment `[a, b]` meets or
/// passes within `e` of (distance ≤ `e`), in plain float arithmetic; `None` when there is
/// none or the segment is not finite (a non-finite successor is reported by the caller).
pub fn segment_violation(field: &Field, a: [f64; 2], b: [f64; 2], e: f64) -> Option<(usize, f64)> {
    if !(a.iter().chain(&b).all(|x| x.is_finite())) {
        return None;
    }
    let (i0, i1) = cell_range(field, a[0].min(b[0]), a[0].max(b[0]), e, 0);
    let (j0, j1) = cell_range(field, a[1].min(b[1]), a[1].max(b[1]), e, 1);
    let nx = field.grid().nx() as i64;
    let kinds = field.kinds();
    let g = field.grid();
    for j in j0..=j1 {
        for i in i0..=i1 {
            let idx = (j * nx + i) as usize;
            if kinds[idx] != CellKind::Unsafe {
                continue;
            }
            let (lo, hi) = g.cell_square(idx);
            let d = segment_box_distance(
                a,
                b,
                &Rect {
                    lo: lo.into(),
                    hi: hi.into(),
                },
            );
            if d <= e {
                return Some((idx, d));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_by_hand() {
        let q = Rect {
            lo: [1.0, 1.0],
            hi: [2.0, 2.0],
        };
        assert_eq!(segment_box_distance([0.0, 0.0], [3.0, 3.0], &q), 0.0);
        // Horizontal segment 0.5 below the box.
        assert_eq!(segment_box_distance([0.0, 0.5], [3.0, 0.5], &q), 0.5);
        // Passing the corner (1, 2) diagonally: distance from the corner to the line
        // x − y + 1.5 = 0... line through (0, 2.5) and (0.5, 3): y = x + 2.5.
        let d = segment_box_distance([0.0, 2.5], [0.5, 3.0], &q);
        let want = (1.0_f64 - 2.0 + 2.5).abs() / 2.0_f64.sqrt();
        assert!((d - want).abs() < 1e-15, "{d} vs {want}");
    }
}
