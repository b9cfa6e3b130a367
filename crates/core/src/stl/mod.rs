//! Signal Temporal Logic: syntax, semantics and the fragment audit.
//!
//! Invariant: this module does no I/O. Traces come in as in-memory columns.
//! The syntax, semantics and fragment are specified in `docs/STL.md`.

pub mod ast;
pub mod audit;
pub mod eval;
pub mod parse;
mod print;
mod query;
pub mod strategy;
pub mod trace;
mod window;

pub use ast::{CmpOp, Formula, Span, SpanTree, TimeInterval};
pub use audit::{Audit, Diagnostic, FragmentClass, audit, normalized};
pub use eval::{EvalError, robustness, satisfied};
pub use parse::{ParseError, parse, parse_with_spans};
pub use trace::{Trace, TraceError};
