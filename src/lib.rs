//! hclbf: from a Signal Temporal Logic specification to a Harmonic Control
//! Lyapunov–Barrier Function on a grid, a safety filter around any policy, and the
//! checks that prove or refute that the filtered loop is safe.
//!
//! See `docs/ARCHITECTURE.md` for the pipeline and the code map.

pub mod filter;
pub mod policy;
pub mod stl;

pub use stl::{CmpOp, Formula, Interval, Span, SpanTree};
pub mod field;
pub mod grid;
pub mod solve;

pub use field::{Field, FieldError, stall_cells};
pub use grid::{CellKind, Grid, GridError, Mask, MaskError, unreachable_free_cells};
pub use solve::{
    Direct, LaplaceSolver, Multigrid, Solution, SolveError, SolveSettings, SolveStats, Sor,
};
