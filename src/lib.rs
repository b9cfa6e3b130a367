//! hclbf: from a Signal Temporal Logic specification to a Harmonic Control
//! Lyapunov–Barrier Function on a grid, a safety filter around any policy, and the
//! checks that prove or refute that the filtered loop is safe.
//!
//! This crate is the loop and its verification (scenarios, policies, the closed loop, the
//! checks, the prover, certification); the kernels it stands on live in `hclbf-core` and
//! are re-exported here under the same paths (`hclbf::stl`, `hclbf::filter`, …). It pulls
//! no learning framework and no command-line parser: it is the crate to add to a project
//! that gates its controller in CI. See `docs/ARCHITECTURE.md` for the layering.

#![deny(unsafe_code)]
#![warn(missing_docs)]

pub use hclbf_core::{compile, field, filter, geometry, grid, solve, stl};

pub mod certify;
pub mod check;
pub mod gate;
pub mod io;
pub mod judge;
pub mod policy;
pub mod problem;
pub mod prove;
pub mod render;
pub mod scenario;
pub mod sim;

pub use compile::{CompileError, CompiledSpec, PhaseKey, Schedule, compile_formula};
pub use field::{Field, FieldError, stall_cells};
pub use geometry::{DIM, Point, Vector, point, vector};
pub use grid::{CellKind, Grid, GridError, Mask, MaskError, unreachable_free_cells};
pub use problem::{PhaseField, Problem, ProblemError, SolvedPhase, SolvedScenario};
// Two verdicts, named apart at the root: the prover's (`proved`, `counterexample`,
// `unknown`) and the certification's (`certified`, `counterexample`, `inconclusive`).
pub use certify::Verdict as CertificationVerdict;
pub use prove::Verdict as ProofVerdict;
pub use prove::{FilterKind, ProveError, ProveSettings, prove_scenario};
pub use scenario::{Scenario, ScenarioError};
pub use solve::{
    Direct, LaplaceSolver, Multigrid, Solution, SolveError, SolveSettings, SolveStats, Sor,
};
pub use stl::{
    Audit, CmpOp, Diagnostic, EvalError, Formula, FragmentClass, ParseError, Span, SpanTree,
    TimeInterval, Trace, TraceError, audit, parse, parse_with_spans, robustness, satisfied,
};
