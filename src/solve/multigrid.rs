//! Geometric multigrid with Galerkin coarse operators, as a preconditioner for CG.
//!
//! Unknowns are cell centres; coarse point `(I, J)` sits on fine cell `(2I, 2J)`, and
//! prolongation P is bilinear (weights 1, ½, ¼) *restricted to free fine cells*, so the
//! mask is honoured on every level: `A_c = Pᵀ A P` (a symmetric 9-point stencil per coarse
//! point, stored as five arrays, see `level.rs`) is assembled from the masked operator,
//! never re-discretised. Coarse points whose support holds no free cell drop out.
//! Smoothing is red-black Gauss–Seidel on the fine level (red, black before; black, red
//! after) and lexicographic Gauss–Seidel on coarse levels (forward before, backward
//! after), so the V-cycle is a symmetric positive definite preconditioner and CG applies.
//!
//! Layout and cost. The fine operator is never stored: it is the 5-point stencil times
//! the free mask. All vectors are padded with a ring of ghost cells, so the kernels
//! (`kernels.rs`) are branch-free row loops. A CG iteration is two fused passes over the
//! fine arrays (`Fine::pass_a`, `Fine::pass_b`) around the coarse cycle, with the
//! Chronopoulos–Gear recurrences so both inner products come out of pass B; nothing is
//! allocated per iteration. Setup is a few passes over the mask: coarse rows whose fine
//! support is unobstructed get the level's standard stencil, only rows near obstacles,
//! goals and the border are gathered.
//!
//! 2-D only: the stencils, the red-black colouring, the bilinear transfer and the
//! padded row layout are written for `nx`×`ny`. A 3-D version needs a 7-point fine
//! stencil, 27-point coarse stencils (14 stored by symmetry) and trilinear transfer;
//! the structure (padded planes, standard-row fast path, fused passes) carries over.

mod kernels;
mod level;

use super::system::{LinearOutcome, LinearSolve, Problem};
use super::{LaplaceSolver, Solution, SolveError, SolveSettings};
use crate::field::Field;
use crate::grid::Mask;
use kernels::{Fine, Vectors};
use level::Level;
use std::sync::Mutex;

/// Multigrid-preconditioned conjugate gradients (the default solver). `iterations`
/// counts CG iterations, each one V(1,1)-cycle.
///
/// The solver keeps the multigrid hierarchy of its last full-grid solve. When the next
/// mask differs in few cells (a phase adds an obstacle), only the coarse stencils those
/// cells reach are re-assembled, and with a warm-start field CG starts from the previous
/// solution. Cloning a `Multigrid` copies the kept hierarchy.
#[derive(Default)]
pub struct Multigrid {
    /// Tolerance, iteration cap, log-space refinement.
    pub settings: SolveSettings,
    cache: Mutex<Option<Cache>>,
}

#[derive(Clone)]
struct Cache {
    nx: usize,
    ny: usize,
    free: Vec<bool>,
    h: Hierarchy,
}

impl Clone for Multigrid {
    fn clone(&self) -> Self {
        let cache = self.cache.lock().map(|c| c.clone()).unwrap_or(None);
        Self {
            settings: self.settings,
            cache: Mutex::new(cache),
        }
    }
}

impl std::fmt::Debug for Multigrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Multigrid")
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

impl Multigrid {
    /// Multigrid-PCG with the given settings.
    pub fn new(settings: SolveSettings) -> Self {
        Self {
            settings,
            cache: Mutex::new(None),
        }
    }

    /// Drop the kept hierarchy (the next solve assembles from scratch).
    pub fn clear_cache(&self) {
        if let Ok(mut c) = self.cache.lock() {
            *c = None;
        }
    }
}

impl LaplaceSolver for Multigrid {
    fn solve(&self, mask: &Mask, warm: Option<&Field>) -> Result<Solution, SolveError> {
        super::pipeline::run(self, mask, warm, &self.settings)
    }
}

/// Beyond this fraction of changed cells a full re-assembly is cheaper than an update.
const UPDATE_FRACTION: usize = 16;

impl LinearSolve for Multigrid {
    fn name(&self) -> &'static str {
        "multigrid"
    }

    fn solve_linear(
        &self,
        p: &Problem,
        x0: Option<&[f64]>,
        tol: f64,
        max_iterations: usize,
        top: bool,
    ) -> Result<LinearOutcome, SolveError> {
        if !top {
            return pcg(p, &mut Hierarchy::new(p), x0, tol, max_iterations);
        }
        // A poisoned lock only means an earlier solve panicked; rebuild in that case.
        let mut guard = self.cache.lock().unwrap_or_else(|e| e.into_inner());
        let reuse = match guard.as_mut() {
            Some(c) if c.nx == p.nx && c.ny == p.ny => {
                let changed: Vec<usize> =
                    (0..p.len()).filter(|&i| c.free[i] != p.free[i]).collect();
                if changed.len() <= p.len() / UPDATE_FRACTION {
                    c.h.update(p, &changed);
                    c.free.clone_from(&p.free);
                    true
                } else {
                    false
                }
            }
            _ => false,
        };
        if !reuse {
            *guard = Some(Cache {
                nx: p.nx,
                ny: p.ny,
                free: p.free.clone(),
                h: Hierarchy::new(p),
            });
        }
        let c = guard.as_mut().expect("cache filled above");
        pcg(p, &mut c.h, x0, tol, max_iterations)
    }
}

/// CG iterations without halving the residual after which the solve gives up (the
/// tolerance is below what rounding allows for this problem).
const STAGNATION: usize = 30;

/// Coarsest level: at most this many points per side.
const COARSEST: usize = 3;
/// Symmetric Gauss–Seidel sweep pairs on the coarsest level (≤ 9 unknowns).
const COARSEST_SWEEPS: usize = 8;

/// The kept multigrid hierarchy and every work array of the cycle (no allocation per
/// iteration).
#[derive(Clone)]
struct Hierarchy {
    levels: Vec<Level>,
    /// Three row buffers (residual rows for the restriction) and a coarse row buffer.
    bufs: [Vec<f64>; 4],
    crow: Vec<f64>,
}

impl Hierarchy {
    fn new(p: &Problem) -> Self {
        let levels = level::hierarchy(p.nx, p.ny, &p.free, COARSEST);
        let width = p.nx + 2;
        Self {
            levels,
            bufs: std::array::from_fn(|_| vec![0.0; width]),
            crow: vec![0.0; width],
        }
    }

    /// Re-assemble the coarse stencils that the fine cells `changed` (whose free flag
    /// flipped; `p` is the new problem) can reach, level by level.
    fn update(&mut self, p: &Problem, changed: &[usize]) {
        let nx = p.nx;
        let bx = changed.iter().fold(None::<level::BBox>, |acc, &c| {
            let (i, j) = (c % nx, c / nx);
            Some(match acc {
                None => (i, i, j, j),
                Some((i0, i1, j0, j1)) => (i0.min(i), i1.max(i), j0.min(j), j1.max(j)),
            })
        });
        if let Some(bx) = bx {
            level::update(&mut self.levels, p.nx, p.ny, &p.free, bx);
        }
    }

    /// One CG iteration's two passes around the coarse cycle: pass A (vector updates
    /// with `(α, β)`, then smoothing and restriction of the new residual), the coarse
    /// V-cycle, pass B (prolongation, smoothing, `w = A u`); returns `(‖r‖₂², r·u, w·u)`.
    /// `u = B r` for the symmetric V(1,1)-cycle B.
    fn iterate(&mut self, fine: &Fine, v: &mut Vectors, ab: (f64, f64)) -> (f64, f64, f64) {
        if self.levels.is_empty() {
            // Tiny grid: symmetric Gauss–Seidel on the fine operator is B.
            let rr = fine.pass_a(v, ab, None, &mut self.bufs);
            v.u.fill(0.0);
            fine.rb_sweeps(&v.r, &mut v.u, COARSEST_SWEEPS, &mut self.crow);
            let (ru, wu) = fine.pass_b(v, None, &mut self.crow, &mut self.bufs[3]);
            return (rr, ru, wu);
        }
        let rr = fine.pass_a(v, ab, Some(&mut self.levels[0]), &mut self.bufs);
        vcycle(&mut self.levels, &mut self.bufs, &mut self.crow);
        let (ru, wu) = fine.pass_b(v, Some(&self.levels[0]), &mut self.crow, &mut self.bufs[3]);
        (rr, ru, wu)
    }
}

/// V-cycle on `levels`: solves `A_0 x = r` on `levels[0]` approximately, from zero.
fn vcycle(levels: &mut [Level], bufs: &mut [Vec<f64>; 4], crow: &mut [f64]) {
    let (head, tail) = levels.split_at_mut(1);
    let l = &mut head[0];
    if tail.is_empty() {
        l.x.fill(0.0);
        for _ in 0..COARSEST_SWEEPS {
            {
                let [t, a, _, _] = &mut *bufs;
                l.gs_forward(false, t, a);
            }
            {
                let [t, a, _, _] = &mut *bufs;
                l.gs_backward(t, a);
            }
        }
        return;
    }
    {
        let [t, a, _, _] = &mut *bufs;
        l.gs_forward(true, t, a);
    }
    l.residual_restrict(&mut tail[0], bufs);
    vcycle(tail, bufs, crow);
    l.prolong_add(&tail[0], crow);
    let [t, a, _, _] = &mut *bufs;
    l.gs_backward(t, a);
}

/// A vector of the problem's layout copied into the padded one (ghost ring 0).
fn padded<T: Copy + Default>(nx: usize, ny: usize, v: &[T]) -> Vec<T> {
    let w = nx + 2;
    let mut out = vec![T::default(); w * (ny + 2)];
    for j in 0..ny {
        out[(j + 1) * w + 1..(j + 1) * w + 1 + nx].copy_from_slice(&v[j * nx..(j + 1) * nx]);
    }
    out
}

/// Restarts from the true residual when the recurrence claims convergence but the true
/// residual disagrees (rounding drift of the recurrences; never observed beyond one).
const RESTARTS: usize = 3;

/// Preconditioned CG in the Chronopoulos–Gear form (Chronopoulos & Gear 1989): the two
/// inner products of an iteration are taken together after the preconditioner, so the
/// iteration is pass A, coarse cycle, pass B. Recurrences: `p = u + βp`, `s = w + βs`
/// (= A p), `x += αp`, `r −= αs`, with `γ = r·u`, `δ = w·u`, `β = γ/γ_old`,
/// `α = γ / (δ − βγ/α_old)`.
fn pcg(
    p: &Problem,
    h: &mut Hierarchy,
    x0: Option<&[f64]>,
    tol: f64,
    max_iterations: usize,
) -> Result<LinearOutcome, SolveError> {
    let (nx, ny) = (p.nx, p.ny);
    let bn = p.b_norm();
    if bn == 0.0 {
        return Ok(LinearOutcome {
            x: vec![0.0; p.len()],
            iterations: 0,
            relative_residual: 0.0,
        });
    }
    let mask: Vec<f64> = padded(nx, ny, &p.free)
        .into_iter()
        .map(|f| if f { 1.0 } else { 0.0 })
        .collect();
    let fine = Fine {
        nx,
        ny,
        w: nx + 2,
        mask: &mask,
    };
    let b = padded(nx, ny, &p.b);
    let len = b.len();
    let mut v = Vectors {
        x: match x0 {
            Some(x0) => padded(nx, ny, x0),
            None => vec![0.0; len],
        },
        r: vec![0.0; len],
        u: vec![0.0; len],
        p: vec![0.0; len],
    };
    let mut row = vec![0.0; nx + 2];
    let mut it = 0;
    for _ in 0..=RESTARTS {
        let rr = fine.residual(&b, &v.x, &mut v.r, &mut row);
        let mut rel = rr.sqrt() / bn;
        if rel <= tol {
            break;
        }
        // Rounding floors the attainable residual; stop instead of iterating on at it.
        let (mut best, mut best_it) = (rel, it);
        v.p.fill(0.0);
        v.u.fill(0.0);
        // With α = β = 0 pass A leaves x, r, p alone and starts u = B r.
        let (_, mut gamma, mut delta) = h.iterate(&fine, &mut v, (0.0, 0.0));
        let (mut alpha, mut beta) = (0.0, 0.0);
        loop {
            if it >= max_iterations {
                return Err(SolveError::NotConverged {
                    solver: "multigrid",
                    iterations: it,
                    relative_residual: rel,
                });
            }
            let denom = if alpha == 0.0 {
                delta
            } else {
                delta - beta * gamma / alpha
            };
            // A zero or negative curvature means the residual is already at rounding.
            if !(denom > 0.0 && gamma > 0.0) {
                break;
            }
            alpha = gamma / denom;
            let (rr, g, d) = h.iterate(&fine, &mut v, (alpha, beta));
            it += 1;
            rel = rr.sqrt() / bn;
            if rel <= tol {
                break;
            }
            if rel < 0.5 * best {
                (best, best_it) = (rel, it);
            } else if it - best_it >= STAGNATION {
                return Err(SolveError::NotConverged {
                    solver: "multigrid",
                    iterations: it,
                    relative_residual: rel,
                });
            }
            beta = g / gamma;
            (gamma, delta) = (g, d);
        }
    }
    let w = nx + 2;
    let mut out = vec![0.0; p.len()];
    for j in 0..ny {
        out[j * nx..(j + 1) * nx].copy_from_slice(&v.x[(j + 1) * w + 1..(j + 1) * w + 1 + nx]);
    }
    // Report the true residual, by the problem's own (unpadded) code, not the recurrence.
    let mut res = vec![0.0; p.len()];
    let rel = p.residual(&out, &mut res) / bn;
    Ok(LinearOutcome {
        x: out,
        iterations: it,
        relative_residual: rel,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::generate::random_rectangles;

    fn problem(m: &Mask) -> Problem {
        let [nx, ny] = m.grid().shape();
        let free: Vec<bool> = m
            .kinds()
            .iter()
            .map(|&k| k == crate::grid::CellKind::Free)
            .collect();
        let b = vec![0.0; nx * ny];
        Problem { nx, ny, free, b }
    }

    #[test]
    fn local_update_matches_full_assembly() {
        let m0 = random_rectangles(77, 12, 9);
        let mut m1 = m0.clone();
        m1.set_rect(30, 40, 36, 43, crate::grid::CellKind::Unsafe);
        m1.set_rect(3, 3, 4, 4, crate::grid::CellKind::Free);
        let (p0, p1) = (problem(&m0), problem(&m1));
        let mut h = Hierarchy::new(&p0);
        let changed: Vec<usize> = (0..p0.len())
            .filter(|&i| p0.free[i] != p1.free[i])
            .collect();
        assert!(!changed.is_empty());
        h.update(&p1, &changed);
        let fresh = Hierarchy::new(&p1);
        assert_eq!(h.levels.len(), fresh.levels.len());
        for (a, b) in h.levels.iter().zip(&fresh.levels) {
            assert_eq!(a.m, b.m);
            for (va, vb) in [
                (&a.d, &b.d),
                (&a.e, &b.e),
                (&a.n, &b.n),
                (&a.ne, &b.ne),
                (&a.nw, &b.nw),
            ] {
                for (&x, &y) in va.iter().zip(vb.iter()) {
                    let (x, y) = (f64::from(x), f64::from(y));
                    assert!((x - y).abs() <= 1e-6 * y.abs().max(1.0), "{x} vs {y}");
                }
            }
        }
    }

    /// The fast path (standard rows) must agree with gathering every row.
    #[test]
    fn fast_assembly_matches_gathering_every_row() {
        for (n, k, seed) in [(77, 12, 9), (64, 5, 2), (130, 30, 4), (33, 0, 1)] {
            let m = random_rectangles(n, k, seed);
            let p = problem(&m);
            let fast = level::hierarchy(p.nx, p.ny, &p.free, COARSEST);
            let slow = level::hierarchy_with(p.nx, p.ny, &p.free, COARSEST, false);
            assert_eq!(fast.len(), slow.len());
            for (a, b) in fast.iter().zip(&slow) {
                assert_eq!(a.m, b.m);
                for (va, vb) in [
                    (&a.d, &b.d),
                    (&a.e, &b.e),
                    (&a.n, &b.n),
                    (&a.ne, &b.ne),
                    (&a.nw, &b.nw),
                ] {
                    for (&x, &y) in va.iter().zip(vb.iter()) {
                        let (x, y) = (f64::from(x), f64::from(y));
                        assert!(
                            (x - y).abs() <= 1e-6 * y.abs().max(1.0),
                            "n={n}: {x} vs {y}"
                        );
                    }
                }
            }
        }
    }
}
