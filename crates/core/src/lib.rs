//! hclbf-core: the kernels of hclbf. Signal Temporal Logic ([`stl`]), workspace grids
//! ([`grid`]), compilation of a formula into timed cell masks ([`compile`]), Laplace solvers
//! ([`solve`]), the solved harmonic field ([`field`]) and the safety filters around it
//! ([`filter`]).
//!
//! No I/O, no learning, no command line: this crate is what every other hclbf crate stands
//! on (docs/ARCHITECTURE.md, "Layering").

// The one exception, `solve/alloc.rs`, allows it for its mappings.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod compile;
pub mod field;
pub mod filter;
pub mod geometry;
pub mod grid;
pub mod solve;
pub mod stl;

pub use compile::{CompileError, CompiledSpec, PhaseKey, Schedule, compile_formula};
pub use field::{Field, FieldError, stall_cells};
pub use geometry::{DIM, Point, Vector, point, vector};
pub use grid::{CellKind, Grid, GridError, Mask, MaskError, unreachable_free_cells};
pub use solve::{
    Direct, LaplaceSolver, Multigrid, Solution, SolveError, SolveSettings, SolveStats, Sor,
};
pub use stl::{
    Audit, CmpOp, Diagnostic, EvalError, Formula, FragmentClass, ParseError, Span, SpanTree,
    TimeInterval, Trace, TraceError, audit, parse, parse_with_spans, robustness, satisfied,
};
