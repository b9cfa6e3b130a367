//! Log-space relaxation (after Wray et al., "Log-Space Harmonic Function Path Planning",
//! IROS 2016): Gauss–Seidel on ln W with log-sum-exp updates,
//! `ln W_c ← ln Σ_n W_n − ln 4`, evaluated as `m + ln Σ_n exp(ln W_n − m)` with `m` the
//! largest neighbour, so nothing underflows however small W gets.
//!
//! Each sweep is one Gauss–Seidel sweep on W in exact arithmetic, so it converges for
//! every mask; sweeps cycle through the four lexicographic orders (as in fast sweeping) so
//! that information travels the length of a corridor in one sweep whichever way it runs.
//! It needs O(path length) sweeps: a reference for small problems and mazes, not a fast
//! solver. Cold starts use a geodesic estimate, ln W ≈ −acosh(2)·(grid distance to a
//! goal), the exact decay rate of a one-cell corridor.

use super::{LaplaceSolver, Solution, SolveError, SolveStats};
use crate::field::Field;
use crate::grid::{CellKind, Mask, goal_components};
use std::collections::VecDeque;

/// Log-space Gauss–Seidel; stops when the relative stencil residual
/// `max_c |4 − Σ_n exp(ln W_n − ln W_c)| / 4` is ≤ `tolerance`.
#[derive(Clone, Debug)]
pub struct LogRelax {
    /// Largest relative residual accepted.
    pub tolerance: f64,
    /// Sweep cap.
    pub max_sweeps: usize,
}

impl Default for LogRelax {
    fn default() -> Self {
        Self {
            tolerance: 1e-12,
            max_sweeps: 1_000_000,
        }
    }
}

impl LaplaceSolver for LogRelax {
    fn solve(&self, mask: &Mask, warm: Option<&Field>) -> Result<Solution, SolveError> {
        if mask.count(CellKind::Goal) == 0 {
            return Err(SolveError::NoGoal);
        }
        if let Some(w) = warm
            && w.grid() != mask.grid()
        {
            return Err(SolveError::WarmGridMismatch);
        }
        let [nx, ny] = mask.grid().shape();
        let kinds = mask.kinds();
        let reach = goal_components(mask);
        let free: Vec<bool> = (0..kinds.len())
            .map(|c| kinds[c] == CellKind::Free && reach[c])
            .collect();
        let mut lw = initial(nx, ny, kinds, &free, warm);
        let ln4 = 4f64.ln();
        let mut sweeps = 0;
        let mut res = max_residual(nx, ny, &free, &lw);
        let initial_residual = res;
        while res > self.tolerance {
            if sweeps >= self.max_sweeps {
                return Err(SolveError::NotConverged {
                    solver: "logrelax",
                    iterations: sweeps,
                    relative_residual: res,
                });
            }
            let (rev_i, rev_j) = (sweeps % 2 == 1, (sweeps / 2) % 2 == 1);
            for jj in 0..ny {
                let j = if rev_j { ny - 1 - jj } else { jj };
                for ii in 0..nx {
                    let i = if rev_i { nx - 1 - ii } else { ii };
                    let c = j * nx + i;
                    if free[c] {
                        lw[c] = lse(nx, ny, &lw, c) - ln4;
                    }
                }
            }
            sweeps += 1;
            res = max_residual(nx, ny, &free, &lw);
        }
        let stats = SolveStats {
            solver: "logrelax",
            iterations: sweeps,
            relative_residual: res,
            initial_residual,
            deep_rounds: 0,
            deep_cells: 0,
            unreachable: (0..kinds.len())
                .filter(|&c| kinds[c] == CellKind::Free && !reach[c])
                .collect(),
            unresolved: Vec::new(),
        };
        Ok(Solution {
            field: Field::from_parts(mask, lw),
            stats,
        })
    }
}

/// `ln Σ_n W_n` over the in-grid neighbours of `c` (ghosts contribute 0).
fn lse(nx: usize, ny: usize, lw: &[f64], c: usize) -> f64 {
    let (i, j) = (c % nx, c / nx);
    let n = [
        if i > 0 { lw[c - 1] } else { f64::NEG_INFINITY },
        if i + 1 < nx {
            lw[c + 1]
        } else {
            f64::NEG_INFINITY
        },
        if j > 0 { lw[c - nx] } else { f64::NEG_INFINITY },
        if j + 1 < ny {
            lw[c + nx]
        } else {
            f64::NEG_INFINITY
        },
    ];
    let m = n.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + n.iter().map(|&l| (l - m).exp()).sum::<f64>().ln()
}

fn max_residual(nx: usize, ny: usize, free: &[bool], lw: &[f64]) -> f64 {
    let ln4 = 4f64.ln();
    (0..free.len())
        .filter(|&c| free[c])
        .map(|c| {
            let d = lse(nx, ny, lw, c) - ln4 - lw[c];
            // |4 − Σ W_n / W_c| / 4 = |e^d − 1|; NaN-free since lw[c] is finite.
            if d.is_finite() {
                d.exp_m1().abs()
            } else {
                f64::INFINITY
            }
        })
        .fold(0.0, f64::max)
}

fn initial(
    nx: usize,
    ny: usize,
    kinds: &[CellKind],
    free: &[bool],
    warm: Option<&Field>,
) -> Vec<f64> {
    let mut lw: Vec<f64> = kinds
        .iter()
        .map(|&k| {
            if k == CellKind::Goal {
                0.0
            } else {
                f64::NEG_INFINITY
            }
        })
        .collect();
    let warm_lw = warm.map(Field::log_w);
    // Breadth-first grid distance from the goals through free cells.
    let decay = 2f64.acosh();
    let mut q: VecDeque<usize> = (0..kinds.len())
        .filter(|&c| kinds[c] == CellKind::Goal)
        .collect();
    let mut dist = vec![usize::MAX; kinds.len()];
    for &c in &q {
        dist[c] = 0;
    }
    while let Some(c) = q.pop_front() {
        let (i, j) = (c % nx, c / nx);
        let nb = [
            (i > 0).then(|| c - 1),
            (i + 1 < nx).then(|| c + 1),
            (j > 0).then(|| c - nx),
            (j + 1 < ny).then(|| c + nx),
        ];
        for n in nb.into_iter().flatten() {
            if free[n] && dist[n] == usize::MAX {
                dist[n] = dist[c] + 1;
                q.push_back(n);
            }
        }
    }
    for c in 0..kinds.len() {
        if free[c] {
            lw[c] = match warm_lw.map(|w| w[c]) {
                Some(l) if l.is_finite() && l < 0.0 => l,
                _ => -decay * dist[c] as f64,
            };
        }
    }
    lw
}
