//! Laplace solvers for the masked boundary-value problem.
//!
//! Every solver solves for W = 1 − V (W = 1 on goals, 0 on unsafe cells and outside) on
//! the free cells that a path of free cells joins to a goal; free cells cut off from every
//! goal have the exact solution W = 0 and are reported in [`SolveStats::unreachable`].
//!
//! Pipeline (shared by all solvers, see `pipeline.rs`):
//! 1. the solver's linear solve to `‖b − A w‖₂ / ‖b‖₂ ≤ tolerance`;
//! 2. **log-space refinement** of every cell whose W came out below `deep_threshold`
//!    (where the absolute error of step 1 is no longer small *relative* to W): rounds of
//!    rescaled solves on the deep region, each with Dirichlet data `exp(log W − s)` taken
//!    from the resolved cells around it, `s` their largest log W. Rounds use the sparse
//!    direct solve (relative accuracy, resolves ~250 decades per round) while the deep
//!    region has at most `direct_limit` cells, else the solver itself (~|log10 threshold|
//!    decades per round). The stored log W then resolves W far below the `f64` range.
//!
//! ```
//! use hclbf_core::{CellKind, Grid, LaplaceSolver, Mask, point, stall_cells};
//! use hclbf_core::solve::default_solver;
//!
//! // A 2 m × 1 m workspace in 5 cm cells, a wall, and a goal in the far corner.
//! let grid = Grid::new([0.0, 0.0], 0.05, [40, 20]).unwrap();
//! let mut mask = Mask::filled(grid, CellKind::Free);
//! mask.set_rect(18, 0, 20, 15, CellKind::Unsafe);
//! mask.set_rect(36, 0, 40, 4, CellKind::Goal);
//! let sol = default_solver().solve(&mask, None).unwrap();
//! let f = &sol.field;
//! assert!(stall_cells(f).is_empty());
//! let p = point(0.3, 0.2);
//! let (v, g) = (f.value(p), f.gradient(p));
//! assert!(v > 0.0 && v < 1.0 && g[0].is_finite());
//! assert_eq!(f.value(point(5.0, 0.2)), 1.0); // outside the workspace
//! ```
//!
//! [`Multigrid`] is the default ([`default_solver`]); [`Sor`] and [`Direct`] are references.
//! [`LogRelax`] is the pure log-space relaxation (Wray et al. 2016): no linear solve at
//! all, ln W relaxed with log-sum-exp Gauss–Seidel sweeps; slow (O(path length) sweeps),
//! used as an independent reference for deep corridors.

mod alloc;
mod direct;
mod logrelax;
mod multigrid;
mod pipeline;
mod sor;
pub(crate) mod system;

pub use direct::Direct;
pub use logrelax::LogRelax;
pub use multigrid::Multigrid;
pub use sor::Sor;

use crate::field::Field;
use crate::grid::Mask;

/// A Laplace solver: mask in, solved field out.
pub trait LaplaceSolver {
    /// Solve the problem `mask`. `warm`, a field on the same grid (typically the previous
    /// phase's solution), seeds the iterative solvers.
    fn solve(&self, mask: &Mask, warm: Option<&Field>) -> Result<Solution, SolveError>;
}

/// The default solver: multigrid-preconditioned CG with log-space refinement.
pub fn default_solver() -> Multigrid {
    Multigrid::default()
}

/// A solved field and how it was obtained.
#[derive(Clone, Debug)]
pub struct Solution {
    /// The field.
    pub field: Field,
    /// Convergence record.
    pub stats: SolveStats,
}

/// Convergence record of a solve.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveStats {
    /// Which linear solver ran ("multigrid", "sor", "direct").
    pub solver: &'static str,
    /// Iterations of the linear solve (PCG iterations, SOR sweeps, 1 for direct).
    pub iterations: usize,
    /// ‖b − A w‖₂ / ‖b‖₂ of the linear solve.
    pub relative_residual: f64,
    /// ‖b − A w₀‖₂ / ‖b‖₂ of the start `w₀` the linear solve iterated from: 1 from zero
    /// (a cold solve, and always for the direct solve), less from a warm start. What a
    /// warm start saved is the decades between this and 1. The log-space relaxation
    /// reports its first largest log-space residual instead.
    pub initial_residual: f64,
    /// Log-space refinement rounds.
    pub deep_rounds: usize,
    /// Cells re-solved in log space.
    pub deep_cells: usize,
    /// Free cells with no free path to a goal (W = 0 exactly; no direction there).
    pub unreachable: Vec<usize>,
    /// Free cells joined to a goal whose W the pipeline could not resolve (stored as
    /// log W = −∞). Empty unless refinement is disabled or made no progress.
    pub unresolved: Vec<usize>,
}

/// Why a solve failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The mask has no goal cell: the field would be V = 1 everywhere. Add a goal.
    #[error("the mask has no goal cell, so V = 1 everywhere: add at least one goal cell")]
    NoGoal,
    /// The iterative solver hit its iteration cap: raise `max_iterations` or the tolerance.
    #[error(
        "{solver} did not reach the tolerance in {iterations} iterations (relative residual \
         {relative_residual:e}): raise max_iterations or the tolerance"
    )]
    NotConverged {
        /// The solver's name.
        solver: &'static str,
        /// Iterations run.
        iterations: usize,
        /// The relative residual reached.
        relative_residual: f64,
    },
    /// The warm-start field lives on a different grid: pass a field of the same grid.
    #[error("warm-start field is on a different grid than the mask: pass a field of the same grid")]
    WarmGridMismatch,
    /// The sparse factorisation failed (out of memory, or a bug: please report).
    #[error("sparse direct solve failed: {0}")]
    Direct(String),
}

/// Why solver settings were rejected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// The tolerance must lie in (0, 1).
    #[error("tolerance {0} must lie in (0, 1)")]
    Tolerance(f64),
    /// At least one iteration is needed.
    #[error("max_iterations must be at least 1")]
    MaxIterations,
    /// The deep threshold must lie in [0, 1); 0 disables log-space refinement.
    #[error("deep_threshold {0} must lie in [0, 1) (0 disables log-space refinement)")]
    DeepThreshold(f64),
}

/// Solver settings; build with [`SolveSettings::builder`]. All defaults live here.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveSettings {
    tolerance: f64,
    max_iterations: usize,
    deep_threshold: f64,
    direct_limit: usize,
}

impl SolveSettings {
    /// Default relative residual of the linear solve. Multigrid-PCG reaches it in ~15
    /// iterations at 1024², with a maximum absolute error in W of ~1e-13 (vs direct).
    pub const DEFAULT_TOLERANCE: f64 = 1e-12;
    /// Default iteration cap (PCG iterations or SOR sweeps).
    pub const DEFAULT_MAX_ITERATIONS: usize = 1_000_000;
    /// Default W below which a cell is re-solved in log space. With the default tolerance
    /// the linear solve's absolute error is ≲1e-13, so cells above this keep ≳5 digits.
    pub const DEFAULT_DEEP_THRESHOLD: f64 = 1e-8;
    /// Default largest deep region solved directly per refinement round.
    pub const DEFAULT_DIRECT_LIMIT: usize = 100_000;

    /// A builder starting from the defaults.
    pub fn builder() -> SolveSettingsBuilder {
        SolveSettingsBuilder(Self::default())
    }

    /// Relative residual `‖b − A w‖₂ / ‖b‖₂` the linear solve stops at.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Iteration cap.
    pub fn max_iterations(&self) -> usize {
        self.max_iterations
    }

    /// W below which cells are re-solved in log space (0: never).
    pub fn deep_threshold(&self) -> f64 {
        self.deep_threshold
    }

    /// Largest deep region handed to the sparse direct solve in one refinement round.
    pub fn direct_limit(&self) -> usize {
        self.direct_limit
    }
}

impl Default for SolveSettings {
    fn default() -> Self {
        Self {
            tolerance: Self::DEFAULT_TOLERANCE,
            max_iterations: Self::DEFAULT_MAX_ITERATIONS,
            deep_threshold: Self::DEFAULT_DEEP_THRESHOLD,
            direct_limit: Self::DEFAULT_DIRECT_LIMIT,
        }
    }
}

/// Builder of [`SolveSettings`]; `build` validates.
#[derive(Clone, Copy, Debug)]
pub struct SolveSettingsBuilder(SolveSettings);

impl SolveSettingsBuilder {
    /// Relative residual to stop at, in (0, 1).
    pub fn tolerance(mut self, t: f64) -> Self {
        self.0.tolerance = t;
        self
    }

    /// Iteration cap, ≥ 1.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.0.max_iterations = n;
        self
    }

    /// W below which cells are re-solved in log space, in [0, 1); 0 disables.
    pub fn deep_threshold(mut self, t: f64) -> Self {
        self.0.deep_threshold = t;
        self
    }

    /// Largest deep region solved directly per refinement round.
    pub fn direct_limit(mut self, n: usize) -> Self {
        self.0.direct_limit = n;
        self
    }

    /// The validated settings.
    pub fn build(self) -> Result<SolveSettings, SettingsError> {
        let s = self.0;
        if !(s.tolerance > 0.0 && s.tolerance < 1.0) {
            return Err(SettingsError::Tolerance(s.tolerance));
        }
        if s.max_iterations == 0 {
            return Err(SettingsError::MaxIterations);
        }
        if !(s.deep_threshold >= 0.0 && s.deep_threshold < 1.0) {
            return Err(SettingsError::DeepThreshold(s.deep_threshold));
        }
        Ok(s)
    }
}

#[cfg(test)]
mod tests;
