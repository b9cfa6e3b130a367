//! hclbf: from a Signal Temporal Logic specification to a Harmonic Control
//! Lyapunov–Barrier Function on a grid, a safety filter around any policy, and the
//! checks that prove or refute that the filtered loop is safe.
//!
//! See `docs/ARCHITECTURE.md` for the pipeline and the code map.

pub mod io;
pub mod scenario;
pub mod stl;

pub use stl::{
    CmpOp, EvalError, Formula, Interval, ParseError, Span, SpanTree, Trace, TraceError, parse,
    parse_with_spans, robustness, satisfied,
};
