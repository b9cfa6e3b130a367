//! Red-black successive over-relaxation: the paper's relaxation, kept as a reference.

use super::system::{LinearOutcome, LinearSolve, Problem};
use super::{LaplaceSolver, Solution, SolveError, SolveSettings};
use crate::field::Field;
use crate::grid::Mask;

/// Red-black SOR with the optimal ω of the unobstructed rectangle,
/// ω = 2 / (1 + √(1 − ρ²)), ρ = (cos(π/(nx+1)) + cos(π/(ny+1)))/2 (obstacles only lower
/// the Jacobi radius, so this ω stays convergent). Stops when ‖b − Ax‖₂/‖b‖₂ ≤ tolerance,
/// checked every 10 sweeps; `iterations` counts sweeps.
#[derive(Clone, Debug, Default)]
pub struct Sor {
    /// Tolerance, iteration cap, log-space refinement.
    pub settings: SolveSettings,
}

impl Sor {
    /// SOR with the given settings.
    pub fn new(settings: SolveSettings) -> Self {
        Self { settings }
    }
}

impl LaplaceSolver for Sor {
    fn solve(&self, mask: &Mask, warm: Option<&Field>) -> Result<Solution, SolveError> {
        super::pipeline::run(self, mask, warm, &self.settings)
    }
}

fn omega(nx: usize, ny: usize) -> f64 {
    let pi = std::f64::consts::PI;
    let rho = 0.5 * ((pi / (nx as f64 + 1.0)).cos() + (pi / (ny as f64 + 1.0)).cos());
    2.0 / (1.0 + (1.0 - rho * rho).max(0.0).sqrt())
}

impl LinearSolve for Sor {
    fn name(&self) -> &'static str {
        "sor"
    }

    fn solve_linear(
        &self,
        p: &Problem,
        x0: Option<&[f64]>,
        tol: f64,
        max_iterations: usize,
        _top: bool,
    ) -> Result<LinearOutcome, SolveError> {
        let (nx, ny) = (p.nx, p.ny);
        let mut x = x0.map_or_else(|| vec![0.0; p.len()], <[f64]>::to_vec);
        let w = omega(nx, ny);
        let bn = p.b_norm();
        if bn == 0.0 {
            return Ok(LinearOutcome {
                x: vec![0.0; p.len()],
                iterations: 0,
                relative_residual: 0.0,
                initial_residual: 0.0,
            });
        }
        let mut r = vec![0.0; p.len()];
        let mut rel = p.residual(&x, &mut r) / bn;
        let initial_residual = rel;
        let mut it = 0;
        while rel > tol {
            if it >= max_iterations {
                return Err(SolveError::NotConverged {
                    solver: "sor",
                    iterations: it,
                    relative_residual: rel,
                });
            }
            for color in 0..2 {
                for j in 0..ny {
                    let row = j * nx;
                    let start = (j + color) % 2;
                    for i in (start..nx).step_by(2) {
                        let c = row + i;
                        if !p.free[c] {
                            continue;
                        }
                        let mut s = p.b[c];
                        if i > 0 {
                            s += x[c - 1];
                        }
                        if i + 1 < nx {
                            s += x[c + 1];
                        }
                        if j > 0 {
                            s += x[c - nx];
                        }
                        if j + 1 < ny {
                            s += x[c + nx];
                        }
                        x[c] += w * (0.25 * s - x[c]);
                    }
                }
            }
            it += 1;
            if it % 10 == 0 || it >= max_iterations {
                rel = p.residual(&x, &mut r) / bn;
            }
        }
        Ok(LinearOutcome {
            x,
            iterations: it,
            relative_residual: rel,
            initial_residual,
        })
    }
}
