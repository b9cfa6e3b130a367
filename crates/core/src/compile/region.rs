//! Axis-aligned regions described by conjunctions of STL atoms, and their relation to grid
//! cells.

use serde::Serialize;

use crate::geometry::{DIM, Point};
use crate::stl::CmpOp;

/// Variables a region may constrain, in axis order.
pub const AXES: [&str; DIM] = ["x", "y"];

/// Cell squares are widened by this fraction of the cell side before a safety test against a
/// region (keep-out, keep-in), so that rounding in `origin + i * cell` can only make a cell
/// *more* unsafe, and shrunk by it before a goal test, so that a goal box aligned with cell
/// edges keeps its border cells (see docs/COMPILE.md).
pub const SQUARE_SLACK: f64 = 1e-9;

/// One end of an interval: a value and whether the end point belongs to the interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct End {
    /// The coordinate (may be ±∞).
    pub value: f64,
    /// Whether the end point itself is included.
    pub closed: bool,
}

/// An interval of one axis with open or closed ends.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AxisRange {
    /// Lower end.
    pub lo: End,
    /// Upper end.
    pub hi: End,
}

impl AxisRange {
    /// The whole line.
    pub const ALL: AxisRange = AxisRange {
        lo: End {
            value: f64::NEG_INFINITY,
            closed: false,
        },
        hi: End {
            value: f64::INFINITY,
            closed: false,
        },
    };

    /// Whether `v` lies in the range.
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo.closed {
            v >= self.lo.value
        } else {
            v > self.lo.value
        };
        let below = if self.hi.closed {
            v <= self.hi.value
        } else {
            v < self.hi.value
        };
        above && below
    }

    /// Whether no number lies in the range.
    pub fn is_empty(&self) -> bool {
        self.lo.value > self.hi.value
            || (self.lo.value == self.hi.value && !(self.lo.closed && self.hi.closed))
    }

    /// Whether the closed interval `[a, b]` meets the range.
    pub fn meets_closed(&self, a: f64, b: f64) -> bool {
        let lo_ok = if self.hi.closed {
            a <= self.hi.value
        } else {
            a < self.hi.value
        };
        let hi_ok = if self.lo.closed {
            b >= self.lo.value
        } else {
            b > self.lo.value
        };
        !self.is_empty() && lo_ok && hi_ok
    }

    /// Whether the closed interval `[a, b]` lies inside the range.
    pub fn contains_closed(&self, a: f64, b: f64) -> bool {
        self.contains(a) && self.contains(b)
    }

    /// Intersects with the half-line or point given by `op c`. `!=` is not an interval; the
    /// region keeps it as an excluded line.
    fn restrict(&mut self, op: CmpOp, c: f64) {
        let tighten_lo = |lo: &mut End, e: End| {
            if e.value > lo.value || (e.value == lo.value && !e.closed) {
                *lo = e;
            }
        };
        let tighten_hi = |hi: &mut End, e: End| {
            if e.value < hi.value || (e.value == hi.value && !e.closed) {
                *hi = e;
            }
        };
        let closed = End {
            value: c,
            closed: true,
        };
        let open = End {
            value: c,
            closed: false,
        };
        match op {
            CmpOp::Ge => tighten_lo(&mut self.lo, closed),
            CmpOp::Gt => tighten_lo(&mut self.lo, open),
            CmpOp::Le => tighten_hi(&mut self.hi, closed),
            CmpOp::Lt => tighten_hi(&mut self.hi, open),
            CmpOp::Eq => {
                tighten_lo(&mut self.lo, closed);
                tighten_hi(&mut self.hi, closed);
            }
            CmpOp::Ne => {}
        }
    }
}

/// A box: one [`AxisRange`] per axis of [`AXES`], the set where a conjunction of atoms holds,
/// less the lines `x = c` / `y = c` of its `!=` literals (`x != c`, `!(x == c)`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Region {
    /// Ranges along x and y.
    pub axes: [AxisRange; DIM],
    /// Per axis, the coordinates excluded by `!=` literals.
    pub excluded: [Vec<f64>; DIM],
}

impl Region {
    /// The whole plane.
    pub fn everything() -> Region {
        Region {
            axes: [AxisRange::ALL; DIM],
            excluded: std::array::from_fn(|_| Vec::new()),
        }
    }

    /// Intersects with the atom `axis op c`.
    pub fn restrict(&mut self, axis: usize, op: CmpOp, c: f64) {
        if op == CmpOp::Ne {
            self.excluded[axis].push(c);
        } else {
            self.axes[axis].restrict(op, c);
        }
    }

    /// Whether the point lies in the region.
    pub fn contains(&self, p: Point) -> bool {
        (0..DIM).all(|k| self.axes[k].contains(p[k]) && !self.excluded[k].contains(&p[k]))
    }

    /// Whether the region holds no point.
    pub fn is_empty(&self) -> bool {
        (0..DIM).any(|k| {
            let r = &self.axes[k];
            r.is_empty() || (r.lo.value == r.hi.value && self.excluded[k].contains(&r.lo.value))
        })
    }

    /// Whether an excluded line of axis `k` meets the closed interval `[a, b]`.
    fn cut(&self, k: usize, a: f64, b: f64) -> bool {
        self.excluded[k].iter().any(|&c| a <= c && c <= b)
    }

    /// Whether the closed square `[lo, hi]`, widened by [`SQUARE_SLACK`]·`side`, meets the
    /// box. Used for keep-out: a `true` here makes the cell unsafe. The `!=` lines are not
    /// subtracted (a square meeting the box only on such a line is still called meeting),
    /// which errs toward unsafe.
    pub fn meets_square(&self, lo: Point, hi: Point, side: f64) -> bool {
        let e = SQUARE_SLACK * side;
        (0..DIM).all(|k| self.axes[k].meets_closed(lo[k] - e, hi[k] + e))
    }

    /// Whether the closed square `[lo, hi]`, widened by [`SQUARE_SLACK`]·`side`, lies
    /// inside the region. Used for keep-in: a `false` makes the cell unsafe, and widening
    /// makes that conservative.
    pub fn contains_square(&self, lo: Point, hi: Point, side: f64) -> bool {
        let e = SQUARE_SLACK * side;
        (0..DIM).all(|k| {
            self.axes[k].contains_closed(lo[k] - e, hi[k] + e) && !self.cut(k, lo[k] - e, hi[k] + e)
        })
    }

    /// Whether the closed square `[lo, hi]` grown by `clearance` on every side (and by
    /// [`SQUARE_SLACK`]·`side`) meets the box: the cell holds a point within `clearance`
    /// (in the max norm, so within it in the Euclidean norm too) of the region. Used for
    /// keep-out regions around a robot's body; `clearance = 0` is [`Region::meets_square`].
    pub fn meets_square_within(&self, lo: Point, hi: Point, side: f64, clearance: f64) -> bool {
        if clearance == 0.0 {
            return self.meets_square(lo, hi, side);
        }
        let e = SQUARE_SLACK * side + clearance;
        (0..DIM).all(|k| self.axes[k].meets_closed(lo[k] - e, hi[k] + e))
    }

    /// Whether the closed square `[lo, hi]` grown by `clearance` on every side (and by
    /// [`SQUARE_SLACK`]·`side`) lies inside the region: every point of the cell keeps a
    /// disc of radius `clearance` inside a keep-in region. `clearance = 0` is
    /// [`Region::contains_square`].
    pub fn contains_square_within(&self, lo: Point, hi: Point, side: f64, clearance: f64) -> bool {
        if clearance == 0.0 {
            return self.contains_square(lo, hi, side);
        }
        let e = SQUARE_SLACK * side + clearance;
        (0..DIM).all(|k| {
            self.axes[k].contains_closed(lo[k] - e, hi[k] + e) && !self.cut(k, lo[k] - e, hi[k] + e)
        })
    }

    /// Whether the closed square `[lo, hi]`, shrunk by [`SQUARE_SLACK`]·`side`, lies inside
    /// the region. Used for goals: a goal box whose edges fall on cell edges (up to the
    /// rounding of `origin + i·cell`) keeps its border cells. Goals carry no safety claim;
    /// a goal cell may stick out of its box by at most the slack.
    pub fn holds_square(&self, lo: Point, hi: Point, side: f64) -> bool {
        let e = SQUARE_SLACK * side;
        (0..DIM).all(|k| {
            self.axes[k].contains_closed(lo[k] + e, hi[k] - e) && !self.cut(k, lo[k] + e, hi[k] - e)
        })
    }
}

impl std::fmt::Display for Region {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (k, r) in self.axes.iter().enumerate() {
            if k > 0 {
                write!(f, " × ")?;
            }
            let l = if r.lo.closed { '[' } else { '(' };
            let h = if r.hi.closed { ']' } else { ')' };
            write!(f, "{}{l}{}, {}{h}", AXES[k], r.lo.value, r.hi.value)?;
            for c in &self.excluded[k] {
                write!(f, " ≠ {c}")?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_and_closed_ends() {
        let mut r = Region::everything();
        r.restrict(0, CmpOp::Gt, 1.0);
        r.restrict(0, CmpOp::Le, 2.0);
        assert!(!r.contains(crate::geometry::point(1.0, 0.0)));
        assert!(r.contains(crate::geometry::point(2.0, 0.0)));
        // A square ending exactly at the open end does not meet it (up to the slack).
        assert!(!r.axes[0].meets_closed(0.0, 1.0));
        assert!(r.axes[0].meets_closed(0.0, 1.0 + 1e-12));
        assert!(r.axes[0].meets_closed(2.0, 3.0));
        r.restrict(0, CmpOp::Lt, 1.0);
        assert!(r.is_empty());
    }

    #[test]
    fn clearance_grows_keep_out_and_shrinks_keep_in() {
        let mut r = Region::everything();
        r.restrict(0, CmpOp::Ge, 1.0);
        r.restrict(0, CmpOp::Le, 2.0);
        r.restrict(1, CmpOp::Ge, 0.0);
        r.restrict(1, CmpOp::Le, 1.0);
        // A cell 0.05 left of the box: met within 0.06, not within 0.04.
        let (lo, hi) = ([0.85, 0.4], [0.95, 0.5]);
        assert!(!r.meets_square(
            crate::geometry::Point::from(lo),
            crate::geometry::Point::from(hi),
            0.1
        ));
        assert!(r.meets_square_within(
            crate::geometry::Point::from(lo),
            crate::geometry::Point::from(hi),
            0.1,
            0.06
        ));
        assert!(!r.meets_square_within(
            crate::geometry::Point::from(lo),
            crate::geometry::Point::from(hi),
            0.1,
            0.04
        ));
        // A cell inside, 0.05 from the left edge: kept in within 0.04, not within 0.06.
        let (lo, hi) = ([1.05, 0.4], [1.15, 0.5]);
        assert!(r.contains_square(
            crate::geometry::Point::from(lo),
            crate::geometry::Point::from(hi),
            0.1
        ));
        assert!(r.contains_square_within(
            crate::geometry::Point::from(lo),
            crate::geometry::Point::from(hi),
            0.1,
            0.04
        ));
        assert!(!r.contains_square_within(
            crate::geometry::Point::from(lo),
            crate::geometry::Point::from(hi),
            0.1,
            0.06
        ));
        // Zero clearance is the plain test, bit for bit.
        assert_eq!(
            r.meets_square_within(
                crate::geometry::Point::from(lo),
                crate::geometry::Point::from(hi),
                0.1,
                0.0
            ),
            r.meets_square(
                crate::geometry::Point::from(lo),
                crate::geometry::Point::from(hi),
                0.1
            )
        );
    }

    #[test]
    fn equality_is_a_closed_point() {
        let mut r = Region::everything();
        r.restrict(1, CmpOp::Eq, 0.5);
        assert!(r.contains(crate::geometry::point(7.0, 0.5)));
        assert!(!r.contains(crate::geometry::point(7.0, 0.5000001)));
        assert!(r.meets_square(
            crate::geometry::point(0.0, 0.4),
            crate::geometry::point(1.0, 0.5),
            0.1
        ));
        assert!(!r.contains_square(
            crate::geometry::point(0.0, 0.4),
            crate::geometry::point(1.0, 0.5),
            0.1
        ));
    }
}
