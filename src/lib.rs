//! hclbf: from a Signal Temporal Logic specification to a Harmonic Control
//! Lyapunov–Barrier Function on a grid, a safety filter around any policy, and the
//! checks that prove or refute that the filtered loop is safe.
//!
//! See `docs/ARCHITECTURE.md` for the pipeline and the code map.

// The one exception, `solve/alloc.rs`, allows it for its mappings.
#![deny(unsafe_code)]

pub mod certify;
pub mod check;
pub mod compile;
pub mod field;
pub mod filter;
pub mod grid;
pub mod io;
pub mod learn;
pub mod policy;
pub mod problem;
pub mod prove;
pub mod render;
pub mod scenario;
pub mod sim;
pub mod solve;
pub mod stl;

pub use compile::{CompileError, CompiledSpec, PhaseKey, Schedule, compile_formula};
pub use field::{Field, FieldError, stall_cells};
pub use grid::{CellKind, Grid, GridError, Mask, MaskError, unreachable_free_cells};
pub use problem::{FieldCache, PhaseField, Problem, ProblemError};
pub use prove::{FilterKind, ProveError, ProveSettings, Verdict, prove_problem};
pub use scenario::{Scenario, ScenarioError};
pub use solve::{
    Direct, LaplaceSolver, Multigrid, Solution, SolveError, SolveSettings, SolveStats, Sor,
};
pub use stl::{
    Audit, CmpOp, Diagnostic, EvalError, Formula, FragmentClass, Interval, ParseError, Span,
    SpanTree, Trace, TraceError, audit, parse, parse_with_spans, robustness, satisfied,
};
