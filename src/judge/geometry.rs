//! Exact segment/box geometry of the judge, written for it alone (the cell checker has its
//! own, `sim::check`): whether a closed segment meets a closed axis-aligned box, and how
//! far apart they are. Boxes may have infinite bounds (a half-plane, a strip).

/// Distance from the point `x` to the closed box `[lo, hi]`: the length of the per-axis
/// gaps (0 inside).
pub(crate) fn point_box_distance(x: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    let gap = |j: usize| (lo[j] - x[j]).max(x[j] - hi[j]).max(0.0);
    gap(0).hypot(gap(1))
}

/// Whether the closed segment `[p, q]` meets the closed box `[lo, hi]`, by the separating
/// axis theorem for two convex polygons: they are disjoint exactly when the x axis, the y
/// axis or the segment's normal separates them. The box is first cut to the segment's
/// bounding box (which changes nothing: the segment lies in it), so that every corner is
/// finite. Exact up to the rounding of one cross product per corner.
pub(crate) fn segment_meets_box(p: [f64; 2], q: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    let mut a = [0.0; 2];
    let mut b = [0.0; 2];
    for j in 0..2 {
        a[j] = lo[j].max(p[j].min(q[j]));
        b[j] = hi[j].min(p[j].max(q[j]));
        // The x or y axis separates them.
        if a[j] > b[j] {
            return false;
        }
    }
    // The segment's normal separates them when every corner of the cut box lies strictly
    // on one side of the segment's line.
    let d = [q[0] - p[0], q[1] - p[1]];
    let side = |c: [f64; 2]| d[0] * (c[1] - p[1]) - d[1] * (c[0] - p[0]);
    let s = [
        side([a[0], a[1]]),
        side([b[0], a[1]]),
        side([a[0], b[1]]),
        side([b[0], b[1]]),
    ];
    !(s.iter().all(|&v| v > 0.0) || s.iter().all(|&v| v < 0.0))
}

/// Euclidean distance from the closed segment `[p, q]` to the closed box `[lo, hi]`.
///
/// Along the segment `x(s) = p + s (q − p)`, `s ∈ [0, 1]`, the squared distance to the box
/// is `Σ_j g_j(s)²` with `g_j = max(lo_j − x_j, 0, x_j − hi_j)`: between the (at most four)
/// values of `s` where `x_j` crosses `lo_j` or `hi_j` each `g_j` is 0 or affine, so the
/// squared distance is a quadratic there. Its minimum over a piece is at the vertex of the
/// quadratic, clamped to the piece; the distance is the least over the pieces of the true
/// distance at that point. 0 when they meet ([`segment_meets_box`]).
pub(crate) fn segment_box_distance(p: [f64; 2], q: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    if segment_meets_box(p, q, lo, hi) {
        return 0.0;
    }
    let d = [q[0] - p[0], q[1] - p[1]];
    let at = |s: f64| [p[0] + s * d[0], p[1] + s * d[1]];
    let mut cuts = vec![0.0, 1.0];
    for j in 0..2 {
        if d[j] != 0.0 {
            for bound in [lo[j], hi[j]] {
                let s = (bound - p[j]) / d[j];
                if s.is_finite() && 0.0 < s && s < 1.0 {
                    cuts.push(s);
                }
            }
        }
    }
    cuts.sort_by(f64::total_cmp);
    let mut best = point_box_distance(p, lo, hi).min(point_box_distance(q, lo, hi));
    for w in cuts.windows(2) {
        let (s0, s1) = (w[0], w[1]);
        let mid = at(0.5 * (s0 + s1));
        // On this piece g_j = c_j + e_j s for the axes that are outside the box.
        let (mut num, mut den) = (0.0, 0.0);
        for j in 0..2 {
            let (c, e) = if mid[j] < lo[j] {
                (lo[j] - p[j], -d[j])
            } else if mid[j] > hi[j] {
                (p[j] - hi[j], d[j])
            } else {
                continue;
            };
            num -= c * e;
            den += e * e;
        }
        let s = if den > 0.0 {
            (num / den).clamp(s0, s1)
        } else {
            s0
        };
        best = best.min(point_box_distance(at(s), lo, hi));
    }
    best
}

/// How far the point `x` lies inside the closed box `[lo, hi]`: its distance to the box's
/// boundary, negative outside (the largest per-axis overshoot, negated). A disc of radius
/// `r` around `x` lies in the box exactly when this is at least `r`.
pub(crate) fn depth_in_box(x: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    (x[0] - lo[0])
        .min(hi[0] - x[0])
        .min(x[1] - lo[1])
        .min(hi[1] - x[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    const UNIT: ([f64; 2], [f64; 2]) = ([0.0, 0.0], [1.0, 1.0]);

    #[test]
    fn meeting_by_hand() {
        let (lo, hi) = UNIT;
        // Through, touching a corner, along an edge, a point on the boundary, inside.
        assert!(segment_meets_box([-1.0, 0.5], [2.0, 0.5], lo, hi));
        assert!(segment_meets_box([-1.0, -1.0], [0.0, 0.0], lo, hi));
        assert!(segment_meets_box([1.0, -3.0], [1.0, 3.0], lo, hi));
        assert!(segment_meets_box([1.0, 0.25], [1.0, 0.25], lo, hi));
        assert!(segment_meets_box([0.2, 0.2], [0.3, 0.4], lo, hi));
        // Beside a corner (the diagonal x + y = -0.5 misses it), short of an edge.
        assert!(!segment_meets_box([-1.0, 0.5], [0.5, -1.0], lo, hi));
        assert!(!segment_meets_box([-1.0, 0.5], [-1e-12, 0.5], lo, hi));
        // A half-plane x <= 0.
        let (l, h) = ([f64::NEG_INFINITY, f64::NEG_INFINITY], [0.0, f64::INFINITY]);
        assert!(segment_meets_box([0.5, 7.0], [-0.5, -7.0], l, h));
        assert!(!segment_meets_box([0.5, 7.0], [1e-9, -7.0], l, h));
    }

    #[test]
    fn distances_by_hand() {
        let (lo, hi) = UNIT;
        // The anti-diagonal from (1.2, 1) to (1, 1.2) passes the corner (1, 1) at 0.1·√2.
        let d = segment_box_distance([1.2, 1.0], [1.0, 1.2], lo, hi);
        assert!((d - 0.1 * 2f64.sqrt()).abs() < 1e-15, "{d}");
        // Parallel to the left edge at 0.05; ending 0.3 short of the bottom edge; a point
        // 3-4-5 from the corner (1, 0).
        let d = segment_box_distance([-0.05, -1.0], [-0.05, 2.0], lo, hi);
        assert!((d - 0.05).abs() < 1e-15, "{d}");
        assert!((segment_box_distance([0.5, -2.0], [0.5, -0.3], lo, hi) - 0.3).abs() < 1e-15);
        assert_eq!(segment_box_distance([4.0, -4.0], [4.0, -4.0], lo, hi), 5.0);
        // Crossing: 0.
        assert_eq!(segment_box_distance([-1.0, 0.5], [2.0, 0.5], lo, hi), 0.0);
        // Depth: inside, on the boundary, outside by the larger overshoot.
        assert_eq!(depth_in_box([0.5, 0.9], lo, hi), 1.0 - 0.9);
        assert_eq!(depth_in_box([1.0, 0.5], lo, hi), 0.0);
        assert_eq!(depth_in_box([1.5, 2.0], lo, hi), -1.0);
    }

    use proptest::prelude::*;

    /// The distance from a segment to a box by dense sampling (each sample's distance in
    /// closed form): the reference for [`segment_box_distance`].
    fn sampled(p: [f64; 2], q: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
        (0..=10_000)
            .map(|k| {
                let s = f64::from(k) / 10_000.0;
                point_box_distance([p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])], lo, hi)
            })
            .fold(f64::INFINITY, f64::min)
    }

    proptest! {
        /// Within one sampling step above the sampled minimum, never above it; and meeting
        /// exactly when a sample lies in the box or the distance is 0.
        #[test]
        fn distance_is_the_sampled_minimum(
            p in (-3.0..3.0f64, -3.0..3.0f64),
            q in (-3.0..3.0f64, -3.0..3.0f64),
            lo in (-1.0..1.0f64, -1.0..1.0f64),
            size in (0.0..1.5f64, 0.0..1.5f64),
            strip in 0..3usize,
        ) {
            let (p, q) = ([p.0, p.1], [q.0, q.1]);
            let mut lo = [lo.0, lo.1];
            let mut hi = [lo[0] + size.0, lo[1] + size.1];
            if strip == 1 {
                lo[1] = f64::NEG_INFINITY;
                hi[1] = f64::INFINITY;
            }
            let d = segment_box_distance(p, q, lo, hi);
            let s = sampled(p, q, lo, hi);
            // The distance is 1-Lipschitz along the segment, so the sampled minimum is at
            // most half a step above the true one; 1e-12 covers the rounding of both.
            let step = (q[0] - p[0]).hypot(q[1] - p[1]) / 10_000.0;
            prop_assert!(d <= s + 1e-12, "closed form {d} above sampled {s}");
            prop_assert!(d >= s - step - 1e-12, "closed form {d} below sampled {s}");
            if s == 0.0 {
                prop_assert!(segment_meets_box(p, q, lo, hi));
            }
        }
    }
}
