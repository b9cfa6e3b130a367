//! Exact segment computations for bilinear fields on a uniform grid, and the
//! segment-vs-square test. Generic building blocks for `BarrierField` implementations.
//!
//! Why exact is possible: on one grid cell the bilinear interpolant restricted to a
//! straight segment is a quadratic in the segment parameter, so its maximum is attained at
//! an endpoint or at the single stationary point (when the quadratic is concave).

/// Maximum over `t ∈ [0, 1]` of the bilinear interpolant of one cell along the segment
/// from `s0` to `s1`, both in the cell's local coordinates (`[0,1]²` is the cell; points
/// slightly outside are evaluated with the same polynomial, which is what continuity of
/// the interpolant across cell borders makes harmless).
///
/// `f = [f00, f10, f01, f11]` are the corner values at local `(0,0), (1,0), (0,1), (1,1)`.
pub fn bilinear_segment_max(f: [f64; 4], s0: [f64; 2], s1: [f64; 2]) -> f64 {
    let g0 = bilinear(f, s0);
    let g1 = bilinear(f, s1);
    let mut m = g0.max(g1);
    let d = [s1[0] - s0[0], s1[1] - s0[1]];
    // g(t) = A t² + B t + C with A = (f00 − f10 − f01 + f11) dx dy.
    let a = (f[0] - f[1] - f[2] + f[3]) * d[0] * d[1];
    if a < 0.0 {
        let b = g1 - g0 - a;
        let t = -b / (2.0 * a);
        if t > 0.0 && t < 1.0 {
            // Evaluate the interpolant at the stationary point directly rather than via
            // the (cancellation-prone) coefficients.
            m = m.max(bilinear(f, [s0[0] + t * d[0], s0[1] + t * d[1]]));
        }
    }
    m
}

/// The bilinear interpolant of one cell at local coordinates `s`.
pub fn bilinear(f: [f64; 4], s: [f64; 2]) -> f64 {
    let (x, y) = (s[0], s[1]);
    (f[0] * (1.0 - x) + f[1] * x) * (1.0 - y) + (f[2] * (1.0 - x) + f[3] * x) * y
}

/// Split the segment `a → b` at the lines of the uniform grid with lower-left corner
/// `origin` and spacing `h`, calling `visit(i, j, t0, t1)` for each piece in order.
/// `(i, j)` is the (possibly out-of-range) cell containing the piece, found from the
/// piece's midpoint; `[t0, t1] ⊂ [0, 1]` is the piece's parameter range. A degenerate
/// segment (`a == b`) yields one piece `[0, 1]`. The points must be finite (the caller
/// guards: a non-finite point is never safe).
pub fn for_each_cell_piece(
    a: [f64; 2],
    b: [f64; 2],
    origin: [f64; 2],
    h: f64,
    mut visit: impl FnMut(i64, i64, f64, f64),
) {
    let d = [b[0] - a[0], b[1] - a[1]];
    // Crossing parameters per axis, each ascending; merged on the fly.
    let mut ts = [
        Crossings::new(a[0], d[0], origin[0], h),
        Crossings::new(a[1], d[1], origin[1], h),
    ];
    let mut t0 = 0.0;
    loop {
        let next = ts[0].peek().min(ts[1].peek()).min(1.0);
        if next > t0 || next >= 1.0 {
            let tm = 0.5 * (t0 + next);
            let i = ((a[0] + tm * d[0] - origin[0]) / h).floor() as i64;
            let j = ((a[1] + tm * d[1] - origin[1]) / h).floor() as i64;
            visit(i, j, t0, next);
            t0 = next;
        }
        if next >= 1.0 {
            break;
        }
        for c in &mut ts {
            if c.peek() <= next {
                c.advance();
            }
        }
    }
}

/// Parameters at which `x0 + t dx` crosses a grid line `origin + k h`, for `t ∈ (0, 1)`.
struct Crossings {
    next_t: f64,
    step_t: f64,
}

impl Crossings {
    fn new(x0: f64, dx: f64, origin: f64, h: f64) -> Self {
        if dx == 0.0 {
            return Crossings {
                next_t: f64::INFINITY,
                step_t: f64::INFINITY,
            };
        }
        let u = (x0 - origin) / h;
        // First grid line strictly ahead in the direction of motion.
        let k = if dx > 0.0 {
            u.floor() + 1.0
        } else {
            u.ceil() - 1.0
        };
        let next_t = ((origin + k * h) - x0) / dx;
        Crossings {
            next_t: next_t.max(0.0),
            step_t: (h / dx).abs(),
        }
    }
    fn peek(&self) -> f64 {
        self.next_t
    }
    fn advance(&mut self) {
        self.next_t += self.step_t;
    }
}

/// Whether the closed segment `[a, b]` meets the closed axis-aligned box `[lo, hi]`
/// (slab clipping; exact for finite inputs up to the rounding of one division per axis).
pub fn segment_meets_box(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for k in 0..2 {
        let d = b[k] - a[k];
        if d == 0.0 {
            if a[k] < lo[k] || a[k] > hi[k] {
                return false;
            }
        } else {
            let (mut ta, mut tb) = ((lo[k] - a[k]) / d, (hi[k] - a[k]) / d);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dense_max(f: [f64; 4], s0: [f64; 2], s1: [f64; 2]) -> f64 {
        let n = 20_000;
        (0..=n)
            .map(|k| {
                let t = k as f64 / n as f64;
                bilinear(
                    f,
                    [s0[0] + t * (s1[0] - s0[0]), s0[1] + t * (s1[1] - s0[1])],
                )
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    #[test]
    fn saddle_interior_max_found() {
        // f = x + y − 2xy style saddle: along the anti-diagonal the max is interior.
        let f = [0.0, 1.0, 1.0, 0.0];
        let (s0, s1) = ([0.0, 0.0], [1.0, 1.0]);
        let m = bilinear_segment_max(f, s0, s1);
        assert!((m - 0.5).abs() < 1e-15, "{m}");
        assert!(m >= dense_max(f, s0, s1) - 1e-15);
    }

    #[test]
    fn matches_dense_sampling_on_fixed_cases() {
        let cases = [
            ([0.2, 0.9, 0.4, 0.1], [0.1, 0.8], [0.9, 0.05]),
            ([1.0, 0.0, 0.0, 1.0], [0.0, 0.5], [1.0, 0.5]),
            ([0.3, 0.3, 0.3, 0.3], [0.5, 0.5], [0.5, 0.5]),
            ([0.0, 1.0, 1.0, 0.0], [0.9, 0.1], [0.1, 0.9]),
        ];
        for (f, s0, s1) in cases {
            let m = bilinear_segment_max(f, s0, s1);
            let r = dense_max(f, s0, s1);
            // Dense sampling undershoots by at most (curvature · spacing²); 1e-8 covers it.
            assert!(
                m >= r - 1e-14 && m <= r + 1e-8,
                "{f:?} {s0:?} {s1:?}: {m} vs {r}"
            );
        }
    }

    #[test]
    fn pieces_cover_segment_in_order() {
        let mut pieces = vec![];
        for_each_cell_piece(
            [0.05, 0.05],
            [0.95, 0.37],
            [0.0, 0.0],
            0.1,
            |i, j, t0, t1| pieces.push((i, j, t0, t1)),
        );
        assert_eq!(pieces.first().unwrap().2, 0.0);
        assert_eq!(pieces.last().unwrap().3, 1.0);
        for w in pieces.windows(2) {
            assert_eq!(w[0].3, w[1].2);
            let step = (w[0].0 - w[1].0).abs() + (w[0].1 - w[1].1).abs();
            assert!(step >= 1, "{pieces:?}");
        }
        // 9 x-crossings + 3 y-crossings (y = 0.1, 0.2, 0.3), none coinciding.
        assert_eq!(pieces.len(), 13, "{pieces:?}");
        assert_eq!((pieces[0].0, pieces[0].1), (0, 0));
        assert_eq!((pieces[12].0, pieces[12].1), (9, 3));
    }

    #[test]
    fn degenerate_segment_is_one_piece() {
        let mut n = 0;
        for_each_cell_piece(
            [0.35, 0.35],
            [0.35, 0.35],
            [0.0, 0.0],
            0.1,
            |i, j, t0, t1| {
                n += 1;
                assert_eq!((i, j, t0, t1), (3, 3, 0.0, 1.0));
            },
        );
        assert_eq!(n, 1);
    }

    #[test]
    fn box_test_basic_cases() {
        let (lo, hi) = ([1.0, 1.0], [2.0, 2.0]);
        assert!(segment_meets_box([0.0, 0.0], [3.0, 3.0], lo, hi));
        assert!(segment_meets_box([0.0, 1.0], [1.0, 1.0], lo, hi)); // touches a corner
        assert!(!segment_meets_box([0.0, 0.0], [0.99, 0.99], lo, hi));
        assert!(!segment_meets_box([0.0, 2.5], [3.0, 2.5], lo, hi));
        assert!(segment_meets_box([1.5, 1.5], [1.5, 1.5], lo, hi));
        assert!(!segment_meets_box([0.0, 2.1], [1.1, 3.0], lo, hi)); // passes the corner
    }
}
