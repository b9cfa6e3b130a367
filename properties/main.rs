//! Property suites: one test target, one module per suite (keeps link time down).
//!
//! Every suite builds its `ProptestConfig` with [`common::config`], so that
//! - shrunk failures are persisted under `counterexamples/proptest/<suite>.txt` (committed,
//!   and replayed first on every run);
//! - `PROPTEST_CASES=N` raises (or lowers) every suite's case count for a deep run.

mod barrier;
mod closed_loop;
mod common;
mod compile;
mod dmp;
mod goal_reaching;
mod learn;
mod projection;
mod prove;
mod robot;
mod stl;
