//! Points and vectors of the workspace, on nalgebra.
//!
//! Positions are [`Point`]s, velocities, commands and gradients [`Vector`]s, both of
//! dimension [`DIM`]; the grid is generic over its dimension and takes
//! `nalgebra::Point<f64, D>`. Kernels index components (`p[0]`, `p[1]`) and write their
//! arithmetic component by component where the order of the floating-point operations is
//! part of a guarantee (the filters' sampled-data check, the prover's enclosures): an
//! nalgebra operation is used only where it computes the same.

/// The workspace's dimension.
pub const DIM: usize = 2;

/// A position in the workspace (m).
pub type Point = nalgebra::Point<f64, DIM>;

/// A velocity, command or gradient in the workspace.
pub type Vector = nalgebra::SVector<f64, DIM>;

/// The point `(x, y)`.
pub const fn point(x: f64, y: f64) -> Point {
    Point::new(x, y)
}

/// The vector `(x, y)`.
pub const fn vector(x: f64, y: f64) -> Vector {
    Vector::new(x, y)
}
