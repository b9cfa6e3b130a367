//! The field interface the filters are written against.
//!
//! The grid's solved field implements it (bilinear interpolation); so do the analytic
//! fields in [`super::analytic`], which serve as independent references in the tests.

use crate::geometry::{Point, Vector};

/// A scalar field `V` on the plane with a certified unsafe set, as seen by a safety filter.
///
/// Contract (the sampled-data theorem in `docs/FILTERS.md` relies on it):
/// - `certified_level()` is a number `c*` such that every point of every unsafe region has
///   `V ≥ c*` (for the grid: the minimum of the interpolated `V` over the unsafe squares).
/// - `segment_max(a, b)` is the maximum of `V` over the closed segment `[a, b]`, exact up
///   to a few ulps of rounding (never more than the filter's `margin` below the true max).
/// - `segment_meets_unsafe(a, b)` is `true` if the closed segment meets an unsafe region;
///   it may also say `true` when the segment only passes within a tiny implementer-stated
///   distance of one (conservative), but never `false` when it meets one.
/// - All methods accept any finite point; points outside the modelled domain are treated
///   as unsafe (`V` there is at least `c*`).
pub trait BarrierField {
    /// `V(p)`.
    fn value(&self, p: Point) -> f64;
    /// `∇V(p)` in world units.
    fn gradient(&self, p: Point) -> Vector;
    /// `(V(p), ∇V(p))`, bit for bit `(self.value(p), self.gradient(p))`; fields that can
    /// share the work of the two (the grid: one patch lookup) override it.
    fn value_and_gradient(&self, p: Point) -> (f64, Vector) {
        (self.value(p), self.gradient(p))
    }
    /// `c*`: a lower bound of `V` over the unsafe set.
    fn certified_level(&self) -> f64;
    /// `max { V(a + t (b − a)) : t ∈ [0, 1] }`.
    fn segment_max(&self, a: Point, b: Point) -> f64;
    /// Whether the closed segment `[a, b]` meets an unsafe region (conservative).
    fn segment_meets_unsafe(&self, a: Point, b: Point) -> bool;
}

impl<F: BarrierField + ?Sized> BarrierField for &F {
    fn value(&self, p: Point) -> f64 {
        (**self).value(p)
    }
    fn gradient(&self, p: Point) -> Vector {
        (**self).gradient(p)
    }
    fn value_and_gradient(&self, p: Point) -> (f64, Vector) {
        (**self).value_and_gradient(p)
    }
    fn certified_level(&self) -> f64 {
        (**self).certified_level()
    }
    fn segment_max(&self, a: Point, b: Point) -> f64 {
        (**self).segment_max(a, b)
    }
    fn segment_meets_unsafe(&self, a: Point, b: Point) -> bool {
        (**self).segment_meets_unsafe(a, b)
    }
}
