//! The solved field and its interpolation.
//!
//! # What is stored, and what is derived
//! The field holds **W and log W per cell**, where W = 1 − V is the harmonic function
//! with W = 1 on goal cells and W = 0 on unsafe cells and outside. Far from the goal V
//! rounds to 1 in `f64` (and W itself underflows in long corridors), but log W keeps
//! every cell's ordering, so the descent direction survives. Each cell has one primary
//! value, the other is its rounding: W where the linear solve resolved the cell (log W =
//! ln W), log W where it was refined in log space or the field was built from log W
//! (W = exp log W). log W, where derived, and `V = 1 − W` are computed on first use.
//!
//! # Interpolation
//! `value` and `gradient` use the bilinear interpolant of the cell-centre W values,
//! including the ring of ghost cells outside the grid (W = 0): V(p) = 1 − W(p),
//! ∇V(p) = −∇W(p) in world units, the exact derivative of that interpolant (on the
//! lines through cell centres, where the interpolant has a kink, the patch above/right
//! is used). Outside the grid (half-open box `[origin, upper)`), and for any NaN
//! coordinate, V = 1 and ∇V = 0. Nothing returned is ever NaN or infinite, except
//! `log_w` values, which are −∞ exactly where W = 0.

mod stall;

pub use stall::{Descent, descend, stall_cells};

use crate::geometry::{Point, Vector};
use crate::grid::{CellKind, Grid, Mask};
use std::sync::OnceLock;

/// Why a field could not be built from given values.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FieldError {
    /// One log W value is needed per grid cell.
    #[error("{got} log-W values for a grid of {expected} cells: give one per cell")]
    LengthMismatch {
        /// Cells of the grid.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// Goal cells carry log W = 0, unsafe cells −∞, free cells a value ≤ 0 or −∞.
    #[error("cell {idx} ({kind:?}) has log W = {value}, which its kind does not allow")]
    BadValue {
        /// The cell.
        idx: usize,
        /// Its kind.
        kind: CellKind,
        /// The value given.
        value: f64,
    },
}

/// A solved harmonic field on a 2-D grid.
#[derive(Clone, Debug)]
pub struct Field {
    grid: Grid,
    kinds: Vec<CellKind>,
    w: Vec<f64>,
    /// Given (log-space cells primary) or `ln W` on first use.
    log_w: OnceLock<Vec<f64>>,
    /// `1 − W`, on first use.
    v: OnceLock<Vec<f64>>,
}

/// Fields are equal when their grids, kinds and values are (however far each has
/// computed its derived values).
impl PartialEq for Field {
    fn eq(&self, o: &Self) -> bool {
        self.grid == o.grid && self.kinds == o.kinds && self.w == o.w && self.log_w() == o.log_w()
    }
}

impl Field {
    /// A field from per-cell log W values on `mask`; rejects values that break the
    /// boundary conditions (goal 0, unsafe −∞, free in [−∞, 0], never NaN).
    pub fn from_log_w(mask: &Mask, log_w: Vec<f64>) -> Result<Self, FieldError> {
        if log_w.len() != mask.grid().len() {
            return Err(FieldError::LengthMismatch {
                expected: mask.grid().len(),
                got: log_w.len(),
            });
        }
        for (idx, (&kind, &value)) in mask.kinds().iter().zip(&log_w).enumerate() {
            let ok = match kind {
                CellKind::Goal => value == 0.0,
                CellKind::Unsafe => value == f64::NEG_INFINITY,
                CellKind::Free => value <= 0.0,
            };
            if !ok {
                return Err(FieldError::BadValue { idx, kind, value });
            }
        }
        Ok(Self::from_parts(mask, log_w))
    }

    /// Callers guarantee the invariants checked by [`Field::from_log_w`].
    pub(crate) fn from_parts(mask: &Mask, log_w: Vec<f64>) -> Self {
        let w = log_w.iter().map(|&l| l.exp()).collect();
        Self::with_log_w(mask, w, log_w)
    }

    /// W and log W both given (each cell's primary value and its rounding). Callers
    /// guarantee `w[c] = exp(log_w[c])` or `log_w[c] = ln w[c]` and the kinds' values.
    pub(crate) fn with_log_w(mask: &Mask, w: Vec<f64>, log_w: Vec<f64>) -> Self {
        Self::assemble(mask, w, OnceLock::from(log_w))
    }

    /// W per cell as the linear solve left it (log W derived when first asked for).
    /// Callers guarantee goal 1, unsafe 0, free in [0, 1].
    pub(crate) fn from_w(mask: &Mask, w: Vec<f64>) -> Self {
        Self::assemble(mask, w, OnceLock::new())
    }

    fn assemble(mask: &Mask, w: Vec<f64>, log_w: OnceLock<Vec<f64>>) -> Self {
        Self {
            grid: mask.grid().clone(),
            kinds: mask.kinds().to_vec(),
            w,
            log_w,
            v: OnceLock::new(),
        }
    }

    /// The geometry.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Kind per cell (the mask that was solved).
    pub fn kinds(&self) -> &[CellKind] {
        &self.kinds
    }

    /// The mask that was solved, rebuilt.
    pub fn mask(&self) -> Mask {
        Mask::new(self.grid.clone(), self.kinds.clone()).expect("lengths agree by construction")
    }

    /// V per cell (`1 − W`, rounded): 0 on goals, 1 on unsafe cells. Computed on the
    /// first call.
    pub fn values(&self) -> &[f64] {
        self.v
            .get_or_init(|| self.w.iter().map(|&w| 1.0 - w).collect())
    }

    /// W = 1 − V per cell: the linear solve's value, or `exp(log W)` for cells refined in
    /// log space (underflows to 0 below ~1e-308).
    pub fn w_values(&self) -> &[f64] {
        &self.w
    }

    /// Natural log of W per cell (−∞ where W = 0): the refined value for cells resolved
    /// in log space, `ln W` for the others (computed on the first call).
    pub fn log_w(&self) -> &[f64] {
        // ln 0 = −∞ by IEEE 754, the value unsafe and unresolved cells carry.
        self.log_w
            .get_or_init(|| self.w.iter().map(|&w| w.ln()).collect())
    }

    /// Kind of the cell containing `p`; `Unsafe` outside the grid or for NaN input.
    pub fn kind_at(&self, p: Point) -> CellKind {
        self.grid
            .cell_of(p)
            .map_or(CellKind::Unsafe, |i| self.kinds[i])
    }

    /// V(p) = 1 − W(p), bilinear in cell-centre values; 1 outside the grid or for NaN.
    pub fn value(&self, p: Point) -> f64 {
        match self.local(p) {
            Some(t) => 1.0 - self.interp(t).0,
            None => 1.0,
        }
    }

    /// ∇V(p) in world units (derivative of the bilinear interpolant); `[0, 0]` outside
    /// the grid or for NaN input.
    pub fn gradient(&self, p: Point) -> Vector {
        match self.local(p) {
            Some(t) => {
                let (_, gx, gy) = self.interp(t);
                let h = self.grid.cell();
                Vector::new(-gx / h, -gy / h)
            }
            None => Vector::zeros(),
        }
    }

    /// `(V(p), ∇V(p))` from one patch location and four corner reads: bit for bit
    /// `(self.value(p), self.gradient(p))` (same interpolation, same operations), at
    /// about half the cost. The filters need both at every step.
    #[inline]
    pub fn value_and_gradient(&self, p: Point) -> (f64, Vector) {
        match self.local(p) {
            Some(t) => {
                let (w, gx, gy) = self.interp(t);
                let h = self.grid.cell();
                (1.0 - w, Vector::new(-gx / h, -gy / h))
            }
            None => (1.0, Vector::zeros()),
        }
    }

    /// Unit vector along −∇V(p), computed from log W so that it survives where W
    /// underflows; `[0, 0]` outside the grid, for NaN input, or where the interpolant
    /// is flat or identically zero.
    pub fn direction(&self, p: Point) -> Vector {
        let Some(t) = self.local(p) else {
            return Vector::zeros();
        };
        let (_, gx, gy) = self.interp_scaled(t);
        let n = gx.hypot(gy);
        if n > 0.0 && n.is_finite() {
            Vector::new(gx / n, gy / n)
        } else {
            Vector::zeros()
        }
    }

    /// log W(p) of the interpolant (−∞ where it is 0, and outside the grid or for NaN).
    pub fn log_w_at(&self, p: Point) -> f64 {
        let Some(t) = self.local(p) else {
            return f64::NEG_INFINITY;
        };
        // log-sum-exp over the corners that carry weight, scaled by the largest of them,
        // so that a zero-weight goal corner does not flush the others to 0.
        let ([i0, j0], [fx, fy]) = self.patch(t);
        let ninf = f64::NEG_INFINITY;
        let terms = [
            (
                (1.0 - fx) * (1.0 - fy),
                self.cell_value(self.log_w(), i0, j0, ninf),
            ),
            (
                fx * (1.0 - fy),
                self.cell_value(self.log_w(), i0 + 1, j0, ninf),
            ),
            (
                (1.0 - fx) * fy,
                self.cell_value(self.log_w(), i0, j0 + 1, ninf),
            ),
            (fx * fy, self.cell_value(self.log_w(), i0 + 1, j0 + 1, ninf)),
        ];
        let m = terms
            .iter()
            .filter(|(wt, _)| *wt > 0.0)
            .map(|&(_, l)| l)
            .fold(ninf, f64::max);
        if m == ninf {
            return ninf;
        }
        let s: f64 = terms
            .iter()
            .filter(|(wt, _)| *wt > 0.0)
            .map(|&(wt, l)| wt * (l - m).exp())
            .sum();
        m + s.ln()
    }

    /// Exact minimum of the interpolated V over the closed square of cell `idx`
    /// (1 for an index outside the grid). The interpolant is bilinear on each quarter
    /// of the square, so the minimum sits at one of the 9 quarter corners.
    pub fn min_on_cell(&self, idx: usize) -> f64 {
        if idx >= self.grid.len() {
            return 1.0;
        }
        let [ci, cj] = self.grid.coords(idx);
        let mut wmax: f64 = 0.0;
        for dj in [0.0, 0.5, 1.0] {
            for di in [0.0, 0.5, 1.0] {
                // Local coordinates are in cell units, measured from the first centre.
                let t = [ci as f64 - 0.5 + di, cj as f64 - 0.5 + dj];
                wmax = wmax.max(self.interp(t).0);
            }
        }
        1.0 - wmax
    }

    /// Grid-local coordinates (cell units, 0 at the first cell centre) of an inside point.
    /// The inside test is `Grid::cell_of`'s, on the very same quotients (so the
    /// half-open box and NaN handling agree bit for bit), without computing the index.
    #[inline]
    fn local(&self, p: Point) -> Option<[f64; 2]> {
        let o = self.grid.origin();
        let h = self.grid.cell();
        let [nx, ny] = self.grid.shape();
        let tx = (p[0] - o[0]) / h;
        let ty = (p[1] - o[1]) / h;
        // `!(t >= 0)` also rejects NaN.
        if !(tx >= 0.0 && tx < nx as f64 && ty >= 0.0 && ty < ny as f64) {
            return None;
        }
        Some([tx - 0.5, ty - 0.5])
    }

    /// Lower-left centre of the interpolation patch holding `t`, and the offsets in it.
    #[inline]
    fn patch(&self, t: [f64; 2]) -> ([isize; 2], [f64; 2]) {
        let [nx, ny] = self.grid.shape();
        // Clamp so that the patch always touches the grid (t is within [-0.5, n-0.5]).
        let i0 = (t[0].floor() as isize).clamp(-1, nx as isize - 1);
        let j0 = (t[1].floor() as isize).clamp(-1, ny as isize - 1);
        let fx = (t[0] - i0 as f64).clamp(0.0, 1.0);
        let fy = (t[1] - j0 as f64).clamp(0.0, 1.0);
        ([i0, j0], [fx, fy])
    }

    #[inline]
    fn cell_value(&self, values: &[f64], i: isize, j: isize, ghost: f64) -> f64 {
        let [nx, ny] = self.grid.shape();
        if i < 0 || j < 0 || i >= nx as isize || j >= ny as isize {
            ghost
        } else {
            values[j as usize * nx + i as usize]
        }
    }

    /// W and its derivatives in cell units at local coordinates `t`.
    #[inline]
    fn interp(&self, t: [f64; 2]) -> (f64, f64, f64) {
        let ([i0, j0], f) = self.patch(t);
        let [nx, ny] = self.grid.shape();
        // Interior patch (the common case): the four corners are two adjacent pairs of
        // one slice, read without per-corner ghost tests. Same values as `cell_value`.
        if i0 >= 0 && j0 >= 0 && (i0 as usize) + 1 < nx && (j0 as usize) + 1 < ny {
            let k = j0 as usize * nx + i0 as usize;
            let (lo, hi) = (&self.w[k..k + 2], &self.w[k + nx..k + nx + 2]);
            return bilinear([lo[0], lo[1], hi[0], hi[1]], f);
        }
        let c = [
            self.cell_value(&self.w, i0, j0, 0.0),
            self.cell_value(&self.w, i0 + 1, j0, 0.0),
            self.cell_value(&self.w, i0, j0 + 1, 0.0),
            self.cell_value(&self.w, i0 + 1, j0 + 1, 0.0),
        ];
        bilinear(c, f)
    }

    /// Patch corners as `exp(log W − scale)` with `scale` the largest corner log W.
    fn corners_scaled(&self, t: [f64; 2]) -> (f64, [f64; 4]) {
        let ([i0, j0], _) = self.patch(t);
        let ninf = f64::NEG_INFINITY;
        let l = [
            self.cell_value(self.log_w(), i0, j0, ninf),
            self.cell_value(self.log_w(), i0 + 1, j0, ninf),
            self.cell_value(self.log_w(), i0, j0 + 1, ninf),
            self.cell_value(self.log_w(), i0 + 1, j0 + 1, ninf),
        ];
        let scale = l.iter().copied().fold(ninf, f64::max);
        if scale == ninf {
            return (ninf, [0.0; 4]);
        }
        (scale, l.map(|x| (x - scale).exp()))
    }

    /// The interpolant of W divided by the largest patch corner, and its derivatives.
    fn interp_scaled(&self, t: [f64; 2]) -> (f64, f64, f64) {
        let (_, c) = self.corners_scaled(t);
        let (_, f) = self.patch(t);
        bilinear(c, f)
    }
}

/// Bilinear value and cell-unit derivatives from corners `[c00, c10, c01, c11]`.
#[inline]
fn bilinear(c: [f64; 4], f: [f64; 2]) -> (f64, f64, f64) {
    let [c00, c10, c01, c11] = c;
    let [fx, fy] = f;
    let v = (1.0 - fy) * ((1.0 - fx) * c00 + fx * c10) + fy * ((1.0 - fx) * c01 + fx * c11);
    let dx = (1.0 - fy) * (c10 - c00) + fy * (c11 - c01);
    let dy = (1.0 - fx) * (c01 - c00) + fx * (c11 - c10);
    (v, dx, dy)
}

#[cfg(test)]
mod tests;
