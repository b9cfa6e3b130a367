//! Compilation soundness (docs/COMPILE.md): a point that violates an active `G` constraint
//! lies in an unsafe cell, every goal cell satisfies its `F` box, and a run that respects
//! the phase automaton (sequences, until) satisfies the formula.
//!
//! The strategies and the checks live in the library (`hclbf::check::soundness`) so that
//! `hclbf audit --self-check` runs exactly this property from the binary. Formulas are drawn
//! from the whole AST and kept when the audit accepts them, so a construct the audit starts
//! to accept is covered here without new test code. The reference is the STL Boolean
//! semantics on a one-sample trace, not the compiler's regions.

use hclbf::check::soundness::{
    arb_accepted, arb_goal_case, arb_run_case, arb_violation_case, check_compiles,
    check_goal_cells, check_runs, check_violations,
};
use proptest::prelude::*;

use crate::common::config;

proptest! {
    #![proptest_config({
        let mut c = config("counterexamples/proptest/compile.txt", 256);
        c.max_global_rejects = 100_000;
        c.max_local_rejects = 1_000_000;
        c
    })]

    /// Whatever the audit accepts, the compiler compiles (or rejects only for lack of a
    /// goal cell, which depends on the grid, not the formula).
    #[test]
    fn audit_accepted_formulas_compile(f in arb_accepted()) {
        check_compiles(&f).map_err(TestCaseError::fail)?;
    }

    /// Claim 1: violations of active `G` bodies lie in unsafe cells.
    #[test]
    fn violations_lie_in_unsafe_cells(case in arb_violation_case()) {
        check_violations(&case).map_err(|e| TestCaseError::fail(format!("{case}: {e}")))?;
    }

    /// Claim 2: every goal cell's square (shrunk by the slack) satisfies its `F` body.
    #[test]
    fn goal_cells_satisfy_their_box(case in arb_goal_case()) {
        check_goal_cells(&case).map_err(|e| TestCaseError::fail(format!("{case}: {e}")))?;
    }

    /// Claim 4: a run that respects the phase automaton (cells, goal windows, releases)
    /// satisfies the formula as written, by the STL Boolean semantics.
    #[test]
    fn automaton_runs_satisfy_the_formula(case in arb_run_case()) {
        check_runs(&case).map_err(|e| TestCaseError::fail(format!("{case}: {e}")))?;
    }
}
