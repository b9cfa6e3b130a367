//! The discretised workspace: a regular grid of square (cubic) cells and the mask that
//! turns it into a boundary-value problem.
//!
//! Values live at cell centres. Cell `idx` of a 2-D grid with shape `(nx, ny)` is
//! `idx = j * nx + i` with `i` along x; in D dimensions the first axis varies fastest.
//! Everything outside the grid is unsafe (ghost cells with V = 1).

mod components;
pub mod generate;

pub use components::{goal_components, unreachable_free_cells};

use nalgebra::Point;
use serde::{Deserialize, Serialize};

/// Largest number of cells a [`Grid`] may hold (2^27 ≈ 134 M). The solvers keep several
/// `f64` vectors per cell, so this bounds memory at a few GB.
pub const MAX_CELLS: usize = 1 << 27;

/// What a cell is in the boundary-value problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CellKind {
    /// Laplace's equation holds here.
    Free,
    /// Dirichlet V = 0 (W = 1).
    Goal,
    /// Dirichlet V = 1 (W = 0). Unsafe overrules goal wherever both apply.
    Unsafe,
}

/// Why a grid could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GridError {
    /// An origin coordinate is NaN or infinite: give a finite lower corner.
    #[error("grid origin coordinate {axis} is {value}, not finite: give a finite lower corner")]
    NonFiniteOrigin {
        /// The axis.
        axis: usize,
        /// The coordinate given.
        value: f64,
    },
    /// The cell side must be finite and > 0.
    #[error("grid cell side is {cell}: it must be finite and > 0")]
    BadCell {
        /// The side given.
        cell: f64,
    },
    /// Every axis needs at least one cell.
    #[error("grid axis {axis} has 0 cells: every axis needs at least one")]
    EmptyAxis {
        /// The axis.
        axis: usize,
    },
    /// The product of the shape exceeds [`MAX_CELLS`]: use a coarser cell.
    #[error("grid has {cells} cells, more than MAX_CELLS = {max}: use a coarser cell")]
    TooManyCells {
        /// Cells the shape asks for.
        cells: u128,
        /// The limit.
        max: usize,
    },
    /// The upper corner `origin + shape * cell` is not finite along this axis.
    #[error("grid extent along axis {axis} overflows f64: shrink the cell or the shape")]
    ExtentOverflow {
        /// The axis.
        axis: usize,
    },
}

/// Geometry of a D-dimensional grid of cubic cells (D = 2 by default).
#[derive(Clone, Debug, PartialEq)]
pub struct Grid<const D: usize = 2> {
    origin: Point<f64, D>,
    cell: f64,
    shape: [usize; D],
    len: usize,
}

impl<const D: usize> Grid<D> {
    /// A grid whose lower corner is `origin`, with cells of side `cell` and `shape[k]`
    /// cells along axis `k`.
    pub fn new(
        origin: impl Into<Point<f64, D>>,
        cell: f64,
        shape: [usize; D],
    ) -> Result<Self, GridError> {
        let origin: Point<f64, D> = origin.into();
        for (axis, &value) in origin.iter().enumerate() {
            if !value.is_finite() {
                return Err(GridError::NonFiniteOrigin { axis, value });
            }
        }
        if !(cell.is_finite() && cell > 0.0) {
            return Err(GridError::BadCell { cell });
        }
        let mut cells: u128 = 1;
        for (axis, &n) in shape.iter().enumerate() {
            if n == 0 {
                return Err(GridError::EmptyAxis { axis });
            }
            cells = cells.saturating_mul(n as u128);
            if !(origin[axis] + n as f64 * cell).is_finite() {
                return Err(GridError::ExtentOverflow { axis });
            }
        }
        if cells > MAX_CELLS as u128 {
            return Err(GridError::TooManyCells {
                cells,
                max: MAX_CELLS,
            });
        }
        Ok(Self {
            origin,
            cell,
            shape,
            len: cells as usize,
        })
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: a grid has at least one cell.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// World coordinates of the lower corner.
    pub fn origin(&self) -> Point<f64, D> {
        self.origin
    }

    /// Side of a cell in world units.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Number of cells along each axis.
    pub fn shape(&self) -> [usize; D] {
        self.shape
    }

    /// World coordinates of the upper corner.
    pub fn upper(&self) -> Point<f64, D> {
        std::array::from_fn(|k| self.origin[k] + self.shape[k] as f64 * self.cell).into()
    }

    /// Linear index of the cell with integer coordinates `c`, or `None` outside.
    pub fn index(&self, c: [usize; D]) -> Option<usize> {
        let mut idx = 0;
        for k in (0..D).rev() {
            if c[k] >= self.shape[k] {
                return None;
            }
            idx = idx * self.shape[k] + c[k];
        }
        Some(idx)
    }

    /// Integer coordinates of cell `idx` (`idx < len()`; larger indices wrap per axis).
    pub fn coords(&self, idx: usize) -> [usize; D] {
        let mut rest = idx;
        std::array::from_fn(|k| {
            let c = rest % self.shape[k];
            rest /= self.shape[k];
            c
        })
    }

    /// Step in the linear index for a unit move along axis `k`.
    pub fn stride(&self, k: usize) -> usize {
        self.shape[..k].iter().product()
    }

    /// World coordinates of the centre of cell `idx`.
    pub fn center(&self, idx: usize) -> Point<f64, D> {
        let c = self.coords(idx);
        std::array::from_fn(|k| self.origin[k] + (c[k] as f64 + 0.5) * self.cell).into()
    }

    /// The cell containing world point `p` (cells are half-open `[lo, hi)`), or `None`
    /// outside the grid or when a coordinate is NaN.
    pub fn cell_of(&self, p: Point<f64, D>) -> Option<usize> {
        let mut c = [0usize; D];
        for k in 0..D {
            let t = (p[k] - self.origin[k]) / self.cell;
            // `!(t >= 0)` also rejects NaN.
            if !(t >= 0.0 && t < self.shape[k] as f64) {
                return None;
            }
            c[k] = (t.floor() as usize).min(self.shape[k] - 1);
        }
        self.index(c)
    }

    /// Lower and upper world corners of cell `idx`.
    pub fn cell_square(&self, idx: usize) -> (Point<f64, D>, Point<f64, D>) {
        let c = self.coords(idx);
        let lo: [f64; D] = std::array::from_fn(|k| self.origin[k] + c[k] as f64 * self.cell);
        let hi: [f64; D] = std::array::from_fn(|k| self.origin[k] + (c[k] + 1) as f64 * self.cell);
        (lo.into(), hi.into())
    }

    /// Face neighbours of `idx` inside the grid (at most 2·D; border cells have fewer,
    /// their missing neighbours are the unsafe ghost cells).
    pub fn neighbors(&self, idx: usize) -> impl Iterator<Item = usize> + '_ {
        let c = self.coords(idx);
        (0..D).flat_map(move |k| {
            let s = self.stride(k);
            let down = (c[k] > 0).then(|| idx - s);
            let up = (c[k] + 1 < self.shape[k]).then(|| idx + s);
            down.into_iter().chain(up)
        })
    }

    /// Number of face neighbours a cell has in an unbounded grid (2·D).
    pub const fn stencil_degree() -> usize {
        2 * D
    }
}

impl Grid<2> {
    /// Cells along x.
    pub fn nx(&self) -> usize {
        self.shape[0]
    }

    /// Cells along y.
    pub fn ny(&self) -> usize {
        self.shape[1]
    }

    /// Linear index of cell `(i, j)`, or `None` outside.
    pub fn index2(&self, i: usize, j: usize) -> Option<usize> {
        self.index([i, j])
    }
}

/// Why a mask could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MaskError {
    /// The kinds vector must have one entry per grid cell.
    #[error("mask has {got} cell kinds but the grid has {expected} cells: give one per cell")]
    LengthMismatch {
        /// Cells of the grid.
        expected: usize,
        /// Kinds given.
        got: usize,
    },
    /// A cell index passed to the mask is not a cell of the grid.
    #[error("cell index {idx} is outside the grid of {len} cells")]
    IndexOutOfRange {
        /// The index given.
        idx: usize,
        /// Cells of the grid.
        len: usize,
    },
}

/// A grid and the kind of each cell: the boundary-value problem the solvers solve.
#[derive(Clone, Debug, PartialEq)]
pub struct Mask<const D: usize = 2> {
    grid: Grid<D>,
    kinds: Vec<CellKind>,
}

impl<const D: usize> Mask<D> {
    /// A mask with one kind per cell of `grid` (index order as [`Grid::index`]).
    pub fn new(grid: Grid<D>, kinds: Vec<CellKind>) -> Result<Self, MaskError> {
        if kinds.len() != grid.len() {
            return Err(MaskError::LengthMismatch {
                expected: grid.len(),
                got: kinds.len(),
            });
        }
        Ok(Self { grid, kinds })
    }

    /// Every cell of `grid` of kind `kind`.
    pub fn filled(grid: Grid<D>, kind: CellKind) -> Self {
        let kinds = vec![kind; grid.len()];
        Self { grid, kinds }
    }

    /// The geometry.
    pub fn grid(&self) -> &Grid<D> {
        &self.grid
    }

    /// Kind per cell.
    pub fn kinds(&self) -> &[CellKind] {
        &self.kinds
    }

    /// Kind of cell `idx`, `Unsafe` for indices outside the grid (the ghost convention).
    pub fn kind(&self, idx: usize) -> CellKind {
        self.kinds.get(idx).copied().unwrap_or(CellKind::Unsafe)
    }

    /// Set the kind of cell `idx`.
    pub fn set(&mut self, idx: usize, kind: CellKind) -> Result<(), MaskError> {
        let len = self.kinds.len();
        match self.kinds.get_mut(idx) {
            Some(k) => {
                *k = kind;
                Ok(())
            }
            None => Err(MaskError::IndexOutOfRange { idx, len }),
        }
    }

    /// Number of cells of kind `kind`.
    pub fn count(&self, kind: CellKind) -> usize {
        self.kinds.iter().filter(|&&k| k == kind).count()
    }
}

impl Mask<2> {
    /// Set every cell `(i, j)` with `i0 <= i < i1`, `j0 <= j < j1` (clipped to the grid).
    pub fn set_rect(&mut self, i0: usize, j0: usize, i1: usize, j1: usize, kind: CellKind) {
        let (nx, ny) = (self.grid.nx(), self.grid.ny());
        for j in j0.min(ny)..j1.min(ny) {
            for i in i0.min(nx)..i1.min(nx) {
                self.kinds[j * nx + i] = kind;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_and_geometry_round_trip() {
        let g = Grid::new([-1.0, 2.0], 0.5, [4, 3]).unwrap();
        assert_eq!(g.len(), 12);
        assert_eq!(g.index([1, 2]), Some(9));
        assert_eq!(g.coords(9), [1, 2]);
        assert_eq!(g.center(9), crate::geometry::point(-0.25, 3.25));
        assert_eq!(g.cell_of(crate::geometry::point(-0.25, 3.25)), Some(9));
        assert_eq!(g.cell_of(crate::geometry::point(-1.0, 2.0)), Some(0));
        assert_eq!(
            g.cell_of(crate::geometry::point(1.0, 2.0)),
            None,
            "upper face is outside (half-open)"
        );
        assert_eq!(g.cell_of(crate::geometry::point(f64::NAN, 2.1)), None);
        assert_eq!(g.cell_of(crate::geometry::point(1e300, 2.1)), None);
        assert_eq!(
            g.cell_square(9),
            (
                nalgebra::Point::from([-0.5, 3.0]),
                nalgebra::Point::from([0.0, 3.5])
            )
        );
        let mut n: Vec<_> = g.neighbors(0).collect();
        n.sort();
        assert_eq!(n, vec![1, 4]);
        assert_eq!(g.neighbors(5).count(), 4);
    }

    #[test]
    fn three_dimensional_indexing() {
        let g = Grid::new([0.0; 3], 1.0, [2, 3, 4]).unwrap();
        assert_eq!(g.index([1, 2, 3]), Some(1 + 2 * 2 + 3 * 6));
        assert_eq!(g.coords(23), [1, 2, 3]);
        assert_eq!(g.neighbors(23).count(), 3);
    }

    #[test]
    fn bad_grids_are_rejected() {
        assert!(matches!(
            Grid::new([0.0, f64::NAN], 1.0, [2, 2]),
            Err(GridError::NonFiniteOrigin { axis: 1, .. })
        ));
        assert!(matches!(
            Grid::new([0.0, 0.0], -1.0, [2, 2]),
            Err(GridError::BadCell { .. })
        ));
        assert!(matches!(
            Grid::new([0.0, 0.0], 1.0, [0, 2]),
            Err(GridError::EmptyAxis { axis: 0 })
        ));
        assert!(matches!(
            Grid::new([0.0, 0.0], 1.0, [1 << 20, 1 << 20]),
            Err(GridError::TooManyCells { .. })
        ));
        assert!(matches!(
            Grid::new([0.0, 0.0], 1e308, [4, 4]),
            Err(GridError::ExtentOverflow { axis: 0 })
        ));
        let g = Grid::new([0.0, 0.0], 1.0, [2, 2]).unwrap();
        assert!(matches!(
            Mask::new(g, vec![CellKind::Free; 3]),
            Err(MaskError::LengthMismatch { .. })
        ));
    }

    #[test]
    fn cell_kind_serde_is_lowercase() {
        let s = serde_json::to_string(&CellKind::Unsafe).unwrap();
        assert_eq!(s, "\"unsafe\"");
        let k: CellKind = serde_json::from_str("\"goal\"").unwrap();
        assert_eq!(k, CellKind::Goal);
    }
}
