//! [`BarrierField`] for the solved grid [`Field`]: exact segment maxima of its bilinear
//! interpolant and the exact segment-vs-unsafe-square test.

use super::BarrierField;
use super::segment::{bilinear_segment_max, for_each_cell_piece, segment_meets_box};
use crate::field::Field;
use crate::geometry::{Point, Vector};
use crate::grid::CellKind;

/// Relative (to the cell size) inflation of unsafe squares in
/// [`GridField::segment_meets_unsafe`]: a segment passing within `1e-9 h` of an unsafe
/// square counts as meeting it, which absorbs the rounding of the slab test.
pub const SQUARE_INFLATION: f64 = 1e-9;

/// A solved field with its certified level `c*` computed once (`O(cells)`).
#[derive(Debug, Clone)]
pub struct GridField<'a> {
    field: &'a Field,
    c_star: f64,
}

impl<'a> GridField<'a> {
    /// Wrap `field`; computes `c* = min(1, min over unsafe cells of the exact minimum of
    /// the interpolated V on the cell's square)` (outside the grid V = 1).
    pub fn new(field: &'a Field) -> Self {
        let c_star = field
            .kinds()
            .iter()
            .enumerate()
            .filter(|(_, k)| **k == CellKind::Unsafe)
            .map(|(i, _)| field.min_on_cell(i))
            .fold(1.0, f64::min);
        GridField { field, c_star }
    }

    /// The wrapped field.
    pub fn field(&self) -> &'a Field {
        self.field
    }

    /// Whether `p` lies in the grid's half-open box (where the interpolant is defined).
    fn inside(&self, p: Point) -> bool {
        self.field.grid().cell_of(p).is_some()
    }

    /// W at cell `(i, j)`, 0 for ghost cells outside the grid.
    fn w_at(&self, i: i64, j: i64) -> f64 {
        let g = self.field.grid();
        let (nx, ny) = (g.nx() as i64, g.ny() as i64);
        if i < 0 || j < 0 || i >= nx || j >= ny {
            0.0
        } else {
            self.field.w_values()[(j * nx + i) as usize]
        }
    }
}

impl BarrierField for GridField<'_> {
    fn value(&self, p: Point) -> f64 {
        self.field.value(p)
    }
    fn gradient(&self, p: Point) -> Vector {
        self.field.gradient(p)
    }
    #[inline]
    fn value_and_gradient(&self, p: Point) -> (f64, Vector) {
        self.field.value_and_gradient(p)
    }
    fn certified_level(&self) -> f64 {
        self.c_star
    }

    /// 1 when an endpoint is outside the grid (V = 1 there, and V ≤ 1 everywhere);
    /// otherwise the segment lies in the (convex) grid box and is split at the lines
    /// through cell centres, where the interpolation patches meet. On each patch V = 1 − W
    /// with W bilinear, so `max V = 1 − min W` is exact per piece.
    fn segment_max(&self, a: Point, b: Point) -> f64 {
        if !(a.iter().chain(b.iter()).all(|x| x.is_finite())) {
            return f64::INFINITY;
        }
        if !(self.inside(a) && self.inside(b)) {
            return 1.0;
        }
        // The segment kernels work on coordinate arrays.
        let (a, b): ([f64; 2], [f64; 2]) = (a.into(), b.into());
        let g = self.field.grid();
        let h = g.cell();
        let o: [f64; 2] = g.origin().into();
        let centre0 = [o[0] + 0.5 * h, o[1] + 0.5 * h];
        let (nx, ny) = (g.nx() as i64, g.ny() as i64);
        let mut m = f64::NEG_INFINITY;
        for_each_cell_piece(a, b, centre0, h, |i, j, t0, t1| {
            // Same patch clamp as the field's own interpolation.
            let i = i.clamp(-1, nx - 1);
            let j = j.clamp(-1, ny - 1);
            let base = [centre0[0] + i as f64 * h, centre0[1] + j as f64 * h];
            let local = |t: f64| {
                let q = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                [(q[0] - base[0]) / h, (q[1] - base[1]) / h]
            };
            let neg_w = [
                -self.w_at(i, j),
                -self.w_at(i + 1, j),
                -self.w_at(i, j + 1),
                -self.w_at(i + 1, j + 1),
            ];
            m = m.max(1.0 + bilinear_segment_max(neg_w, local(t0), local(t1)));
        });
        m
    }

    /// `true` when an endpoint is outside the grid, or when the closed segment meets the
    /// closed square (inflated by [`SQUARE_INFLATION`] · h) of an unsafe cell. Each piece
    /// of the segment within one cell is tested against the unsafe squares among that
    /// cell and its 8 neighbours (a piece can touch a neighbour's square only on the
    /// shared border).
    fn segment_meets_unsafe(&self, a: Point, b: Point) -> bool {
        if !(a.iter().chain(b.iter()).all(|x| x.is_finite()) && self.inside(a) && self.inside(b)) {
            return true;
        }
        let (a, b): ([f64; 2], [f64; 2]) = (a.into(), b.into());
        let g = self.field.grid();
        let h = g.cell();
        let o: [f64; 2] = g.origin().into();
        let e = SQUARE_INFLATION * h;
        let (nx, ny) = (g.nx() as i64, g.ny() as i64);
        let kinds = self.field.kinds();
        let mut hit = false;
        for_each_cell_piece(a, b, o, h, |i, j, t0, t1| {
            if hit {
                return;
            }
            let q0 = [a[0] + t0 * (b[0] - a[0]), a[1] + t0 * (b[1] - a[1])];
            let q1 = [a[0] + t1 * (b[0] - a[0]), a[1] + t1 * (b[1] - a[1])];
            for jj in (j - 1)..=(j + 1) {
                for ii in (i - 1)..=(i + 1) {
                    if ii < 0 || jj < 0 || ii >= nx || jj >= ny {
                        continue;
                    }
                    if kinds[(jj * nx + ii) as usize] != CellKind::Unsafe {
                        continue;
                    }
                    let lo = [o[0] + ii as f64 * h - e, o[1] + jj as f64 * h - e];
                    let hi = [
                        o[0] + (ii + 1) as f64 * h + e,
                        o[1] + (jj + 1) as f64 * h + e,
                    ];
                    if segment_meets_box(q0, q1, lo, hi) {
                        hit = true;
                        return;
                    }
                }
            }
        });
        hit
    }
}
