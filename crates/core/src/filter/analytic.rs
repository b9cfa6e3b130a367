//! Analytic quadratic fields with box-shaped unsafe sets: known values, gradients, exact
//! segment maxima and exact certified levels. Test and benchmark references for the
//! filters, independent of the grid.

use super::BarrierField;
use super::segment::segment_meets_box;
use crate::geometry::{Point, Vector};

/// An axis-aligned closed box `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisBox {
    /// Lower-left corner.
    pub lo: [f64; 2],
    /// Upper-right corner.
    pub hi: [f64; 2],
}

/// `V(p) = v0 + gᵀp + ½ pᵀ H p` with `H` symmetric, and a list of unsafe boxes.
#[derive(Debug, Clone, PartialEq)]
pub struct QuadraticField {
    v0: f64,
    g: [f64; 2],
    h: [[f64; 2]; 2],
    unsafe_boxes: Vec<AxisBox>,
    c_star: f64,
}

impl QuadraticField {
    /// General quadratic; `h[0][1]` is used for both off-diagonal entries.
    pub fn new(v0: f64, g: [f64; 2], h: [[f64; 2]; 2], unsafe_boxes: Vec<AxisBox>) -> Self {
        let h = [[h[0][0], h[0][1]], [h[0][1], h[1][1]]];
        let mut f = QuadraticField {
            v0,
            g,
            h,
            unsafe_boxes,
            c_star: f64::INFINITY,
        };
        f.c_star = f
            .unsafe_boxes
            .iter()
            .map(|r| f.min_on_box(r))
            .fold(f64::INFINITY, f64::min);
        f
    }
    /// `V(p) = v0 + gᵀp`.
    pub fn linear(v0: f64, g: [f64; 2], unsafe_boxes: Vec<AxisBox>) -> Self {
        Self::new(v0, g, [[0.0; 2]; 2], unsafe_boxes)
    }
    /// `V(p) = ‖p − o‖² / R²` (a bowl around the goal `o`).
    pub fn radial(o: [f64; 2], r: f64, unsafe_boxes: Vec<AxisBox>) -> Self {
        let k = 2.0 / (r * r);
        let v0 = (o[0] * o[0] + o[1] * o[1]) / (r * r);
        Self::new(
            v0,
            [-k * o[0], -k * o[1]],
            [[k, 0.0], [0.0, k]],
            unsafe_boxes,
        )
    }
    /// The unsafe boxes.
    pub fn unsafe_boxes(&self) -> &[AxisBox] {
        &self.unsafe_boxes
    }

    fn quad_coeffs(&self, a: [f64; 2], b: [f64; 2]) -> (f64, f64, f64) {
        // V(a + t d) = A t² + B t + C.
        let d = [b[0] - a[0], b[1] - a[1]];
        let hd = [
            self.h[0][0] * d[0] + self.h[0][1] * d[1],
            self.h[1][0] * d[0] + self.h[1][1] * d[1],
        ];
        let ga = self.gradient_at(a);
        (
            0.5 * (d[0] * hd[0] + d[1] * hd[1]),
            ga[0] * d[0] + ga[1] * d[1],
            self.value_at(a),
        )
    }

    /// Exact minimum over the closed box: corners, edge stationary points, interior
    /// stationary point.
    fn min_on_box(&self, r: &AxisBox) -> f64 {
        let corners = [
            [r.lo[0], r.lo[1]],
            [r.hi[0], r.lo[1]],
            [r.hi[0], r.hi[1]],
            [r.lo[0], r.hi[1]],
        ];
        let mut m = f64::INFINITY;
        for k in 0..4 {
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            m = m.min(self.segment_min(a, b));
        }
        let det = self.h[0][0] * self.h[1][1] - self.h[0][1] * self.h[1][0];
        if det > 0.0 && self.h[0][0] > 0.0 {
            // Interior minimiser of a convex quadratic: H p = −g.
            let p = [
                (-self.g[0] * self.h[1][1] + self.g[1] * self.h[0][1]) / det,
                (-self.g[1] * self.h[0][0] + self.g[0] * self.h[1][0]) / det,
            ];
            if (r.lo[0]..=r.hi[0]).contains(&p[0]) && (r.lo[1]..=r.hi[1]).contains(&p[1]) {
                m = m.min(self.value_at(p));
            }
        }
        m
    }

    fn segment_min(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        let (qa, qb, _) = self.quad_coeffs(a, b);
        let mut m = self.value_at(a).min(self.value_at(b));
        if qa > 0.0 {
            let t = -qb / (2.0 * qa);
            if t > 0.0 && t < 1.0 {
                m = m.min(self.value_at(lerp(a, b, t)));
            }
        }
        m
    }
}

fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}

// The field's own arithmetic works on coordinate arrays; the trait's points and vectors
// are converted at the boundary (bit for bit).
impl QuadraticField {
    fn value_at(&self, p: [f64; 2]) -> f64 {
        let hp = [
            self.h[0][0] * p[0] + self.h[0][1] * p[1],
            self.h[1][0] * p[0] + self.h[1][1] * p[1],
        ];
        self.v0 + self.g[0] * p[0] + self.g[1] * p[1] + 0.5 * (p[0] * hp[0] + p[1] * hp[1])
    }
    fn gradient_at(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.g[0] + self.h[0][0] * p[0] + self.h[0][1] * p[1],
            self.g[1] + self.h[1][0] * p[0] + self.h[1][1] * p[1],
        ]
    }
}

impl BarrierField for QuadraticField {
    fn value(&self, p: Point) -> f64 {
        self.value_at(p.into())
    }
    fn gradient(&self, p: Point) -> Vector {
        self.gradient_at(p.into()).into()
    }
    fn certified_level(&self) -> f64 {
        self.c_star
    }
    fn segment_max(&self, a: Point, b: Point) -> f64 {
        let (a, b): ([f64; 2], [f64; 2]) = (a.into(), b.into());
        let (qa, qb, _) = self.quad_coeffs(a, b);
        let mut m = self.value_at(a).max(self.value_at(b));
        if qa < 0.0 {
            let t = -qb / (2.0 * qa);
            if t > 0.0 && t < 1.0 {
                m = m.max(self.value_at(lerp(a, b, t)));
            }
        }
        m
    }
    fn segment_meets_unsafe(&self, a: Point, b: Point) -> bool {
        self.unsafe_boxes
            .iter()
            .any(|r| segment_meets_box(a.into(), b.into(), r.lo, r.hi))
    }
}

/// The unit-tests' bowl: `V = ‖p‖²` with one unsafe box `[1, 2] × [−1, 1]` at distance 1,
/// so `c* = 1`.
#[cfg(test)]
pub(crate) fn unit_bowl() -> QuadraticField {
    QuadraticField::radial(
        [0.0, 0.0],
        1.0,
        vec![AxisBox {
            lo: [1.0, -1.0],
            hi: [2.0, 1.0],
        }],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radial_gradient_matches_finite_differences() {
        let f = QuadraticField::radial([0.3, -0.2], 2.0, vec![]);
        let p = [0.7, 0.4];
        let e = 1e-6;
        let g = f.gradient(p.into());
        let fd = [
            (f.value(crate::geometry::Point::from([p[0] + e, p[1]]))
                - f.value(crate::geometry::Point::from([p[0] - e, p[1]])))
                / (2.0 * e),
            (f.value(crate::geometry::Point::from([p[0], p[1] + e]))
                - f.value(crate::geometry::Point::from([p[0], p[1] - e])))
                / (2.0 * e),
        ];
        assert!((g[0] - fd[0]).abs() < 1e-8 && (g[1] - fd[1]).abs() < 1e-8);
        // ‖p − o‖²/R² directly.
        let direct = ((0.4f64).powi(2) + (0.6f64).powi(2)) / 4.0;
        assert!((f.value(p.into()) - direct).abs() < 1e-15);
    }

    #[test]
    fn certified_level_of_radial_is_squared_distance() {
        let b = AxisBox {
            lo: [1.0, -0.5],
            hi: [2.0, 0.5],
        };
        let f = QuadraticField::radial([0.0, 0.0], 2.0, vec![b]);
        assert!((f.certified_level() - 0.25).abs() < 1e-15);
        // A box whose nearest point is a corner.
        let b = AxisBox {
            lo: [1.0, 1.0],
            hi: [2.0, 2.0],
        };
        let f = QuadraticField::radial([0.0, 0.0], 1.0, vec![b]);
        assert!((f.certified_level() - 2.0).abs() < 1e-15);
    }

    #[test]
    fn concave_segment_max_is_interior() {
        // V = 1 − ‖p‖²: along the segment from (−1, 0.5) to (1, 0.5) the max is at x = 0.
        let f = QuadraticField::new(1.0, [0.0, 0.0], [[-2.0, 0.0], [0.0, -2.0]], vec![]);
        assert!(
            (f.segment_max(
                crate::geometry::point(-1.0, 0.5),
                crate::geometry::point(1.0, 0.5)
            ) - 0.75)
                .abs()
                < 1e-15
        );
    }
}
