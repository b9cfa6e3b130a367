//! Sparse direct solve (faer supernodal Cholesky) of the free-cell system: the reference.
//!
//! The matrix is a symmetric M-matrix, so its Cholesky factor has non-positive
//! off-diagonals and both triangular solves only ever add non-negative terms for a
//! non-negative right-hand side. That is why the direct solve keeps *relative* accuracy
//! in tiny W values, and why the log-space refinement uses it on deep regions.

use super::system::{LinearOutcome, LinearSolve, Problem};
use super::{LaplaceSolver, Solution, SolveError, SolveSettings};
use crate::field::Field;
use crate::grid::Mask;
use faer::Side;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};

/// Sparse Cholesky of the free-cell system (no iterations; `iterations` reports 1).
#[derive(Clone, Debug, Default)]
pub struct Direct {
    /// Log-space refinement settings (tolerance and iteration cap are unused).
    pub settings: SolveSettings,
}

impl Direct {
    /// A direct solver with the given settings.
    pub fn new(settings: SolveSettings) -> Self {
        Self { settings }
    }
}

impl LaplaceSolver for Direct {
    fn solve(&self, mask: &Mask, warm: Option<&Field>) -> Result<Solution, SolveError> {
        super::pipeline::run(self, mask, warm, &self.settings)
    }
}

impl LinearSolve for Direct {
    fn name(&self) -> &'static str {
        "direct"
    }

    fn solve_linear(
        &self,
        p: &Problem,
        _x0: Option<&[f64]>,
        _tol: f64,
        _max_iterations: usize,
        _top: bool,
    ) -> Result<LinearOutcome, SolveError> {
        direct_solve(p)
    }
}

pub(crate) fn direct_solve(p: &Problem) -> Result<LinearOutcome, SolveError> {
    let (nx, ny) = (p.nx, p.ny);
    let mut number = vec![usize::MAX; p.len()];
    let mut cells = Vec::new();
    for (c, &f) in p.free.iter().enumerate() {
        if f {
            number[c] = cells.len();
            cells.push(c);
        }
    }
    let n = cells.len();
    let mut x = vec![0.0; p.len()];
    if n == 0 {
        return Ok(LinearOutcome {
            x,
            iterations: 0,
            relative_residual: 0.0,
            initial_residual: 0.0,
        });
    }
    let mut trip = Vec::with_capacity(3 * n);
    for (k, &c) in cells.iter().enumerate() {
        trip.push(Triplet::new(k, k, 4.0));
        let (i, j) = (c % nx, c / nx);
        // Lower triangle only: neighbours with a larger unknown number.
        let up = [(i + 1 < nx).then(|| c + 1), (j + 1 < ny).then(|| c + nx)];
        for m in up.into_iter().flatten() {
            if p.free[m] {
                trip.push(Triplet::new(number[m], k, -1.0));
            }
        }
    }
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &trip)
        .map_err(|e| SolveError::Direct(format!("{e:?}")))?;
    let llt = a
        .sp_cholesky(Side::Lower)
        .map_err(|e| SolveError::Direct(format!("{e:?}")))?;
    let mut rhs = faer::Col::<f64>::from_fn(n, |k| p.b[cells[k]]);
    llt.solve_in_place(rhs.as_mat_mut());
    for (k, &c) in cells.iter().enumerate() {
        x[c] = rhs[k];
    }
    let bn = p.b_norm();
    let rel = if bn > 0.0 {
        p.residual_norm(&x) / bn
    } else {
        0.0
    };
    Ok(LinearOutcome {
        x,
        iterations: 1,
        relative_residual: rel,
        // The factorisation uses no start: it solves from zero.
        initial_residual: if bn > 0.0 { 1.0 } else { 0.0 },
    })
}
