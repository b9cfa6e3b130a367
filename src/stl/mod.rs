//! Signal Temporal Logic: syntax, semantics and the fragment audit.
//!
//! Invariant: this module does no I/O. Traces come in as in-memory columns.

pub mod ast;

pub use ast::{CmpOp, Formula, Interval, Span, SpanTree};
