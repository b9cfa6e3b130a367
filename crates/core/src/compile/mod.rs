//! Specification to cells: compile a fragment formula into timed regions, then each phase
//! of the schedule into a cell mask on the workspace grid.
//!
//! Soundness (checked by `properties/compile.rs`, stated in docs/COMPILE.md): a point that
//! violates an active `G` constraint lies in an unsafe cell, and every goal cell's closed
//! square satisfies its `F` box; a run that respects the phase automaton ([`Progress`])
//! satisfies the formula.

mod automaton;
mod extract;
mod region;
mod schedule;

pub use automaton::Progress;
pub use extract::{
    CompileError, CompiledSpec, Constraint, ConstraintKind, Goal, Patrol, Response, compile_formula,
};
pub use region::{AXES, AxisRange, End, Region, SQUARE_SLACK};
pub use schedule::{MaskStats, Phase, PhaseKey, Schedule};
