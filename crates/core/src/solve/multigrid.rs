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
mod real;

use super::alloc::{Buf, zeroed};
use super::system::{LinearOutcome, LinearSolve, Problem};
use super::{LaplaceSolver, Solution, SolveError, SolveSettings};
use crate::field::Field;
use crate::grid::Mask;
use kernels::{Fine, Step, Vectors};
use level::Level;
use real::Real;
use std::sync::Mutex;

/// Multigrid-preconditioned conjugate gradients (the default solver). `iterations`
/// counts CG iterations, each one V(1,1)-cycle.
///
/// Top-level solves run the cycle and CG in `f32` inside an `f64` refinement loop
/// ([`mixed`]); the log-space refinement rounds run them in `f64` ([`plain`]).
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
    h: Hierarchy<f32>,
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
            return plain(p, x0, tol, max_iterations);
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
        mixed(p, &mut c.h, x0, tol, max_iterations)
    }
}

/// CG iterations without halving the residual after which the solve gives up (the
/// tolerance is below what rounding allows for this problem).
const STAGNATION: usize = 30;

/// Gauss–Seidel sweeps before and after the coarse correction on level 1, and on the
/// levels below it. Lexicographic Gauss–Seidel smooths the 9-point Galerkin stencils
/// less than red-black does the fine 5-point one, and a second sweep on levels ≥ 2 (a
/// sixteenth of the fine points and less) took 1e-8 from 10 to 8 iterations at 1024²
/// and from 11 to 9 at 2048² on the benchmark workspace, and the totals over six random
/// workspaces from 54 to 48 (512²), 59 to 49 (1024²) and 64 to 53 (2048²); a second
/// sweep on level 1 too saved at most one more iteration in six solves, at a quarter of
/// the fine points' cost per sweep.
const LEVEL1_SWEEPS: usize = 1;
const DEEP_SWEEPS: usize = 2;

/// Coarsest level: at most this many points per side.
const COARSEST: usize = 3;
/// Symmetric Gauss–Seidel sweep pairs on the coarsest level (≤ 9 unknowns).
const COARSEST_SWEEPS: usize = 8;

/// The kept multigrid hierarchy and every work array of the cycle (no allocation per
/// iteration), work vectors in precision `T`.
#[derive(Clone)]
struct Hierarchy<T> {
    levels: Vec<Level<T>>,
    /// Row buffers of the fine passes (three residual rows for the restriction, one
    /// operator row), of the coarse sweeps (two for the Gauss–Seidel recurrence, three
    /// residual rows) and a coarse row for the prolongation.
    bufs: [Vec<T>; 4],
    cbufs: [Vec<T>; 5],
    crow: Vec<T>,
}

impl<T: Real> Hierarchy<T> {
    fn new(p: &Problem) -> Self {
        let levels = level::hierarchy(p.nx, p.ny, &p.free, COARSEST);
        let width = p.nx + 2;
        Self {
            levels,
            bufs: std::array::from_fn(|_| vec![T::ZERO; width]),
            cbufs: std::array::from_fn(|_| vec![T::ZERO; width]),
            crow: vec![T::ZERO; width],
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

    /// The first half of a CG iteration: pass A (direction update with `β`, the step,
    /// then smoothing and restriction of the new residual); returns the new `‖r‖₂²`. The
    /// caller checks convergence before paying for [`Self::finish`].
    fn advance(&mut self, fine: &Fine, v: &mut Vectors<T>, beta: f64, step: Step) -> f64 {
        let coarse = self.levels.first_mut();
        fine.pass_a(v, T::from_f64(beta), step, coarse, &mut self.bufs)
    }

    /// The second half: the coarse V-cycle and pass B (prolongation, smoothing,
    /// `w = A u`); returns `(r·u, w·u)` for `u = B r`, B the symmetric V(1,1)-cycle.
    fn finish(&mut self, fine: &Fine, v: &mut Vectors<T>) -> (f64, f64) {
        if self.levels.is_empty() {
            // Tiny grid: symmetric Gauss–Seidel on the fine operator is B.
            v.u.fill(T::ZERO);
            fine.rb_sweeps(&v.r, &mut v.u, COARSEST_SWEEPS, &mut self.crow);
            return fine.pass_b(v, None, &mut self.crow, &mut self.bufs[3]);
        }
        vcycle(
            &mut self.levels,
            &mut self.cbufs,
            &mut self.crow,
            LEVEL1_SWEEPS,
        );
        fine.pass_b(v, Some(&self.levels[0]), &mut self.crow, &mut self.bufs[3])
    }
}

/// V-cycle on `levels`: solves `A_0 x = r` on `levels[0]` approximately, from zero,
/// with `sweeps` forward Gauss–Seidel sweeps before the coarse correction and as many
/// backward ones after it (the adjoint, so the cycle stays symmetric).
fn vcycle<T: Real>(levels: &mut [Level<T>], bufs: &mut [Vec<T>; 5], crow: &mut [T], sweeps: usize) {
    let (head, tail) = levels.split_at_mut(1);
    let l = &mut head[0];
    if tail.is_empty() {
        l.x.fill(T::ZERO);
        let [t, a, ..] = bufs;
        for _ in 0..COARSEST_SWEEPS {
            l.gs_forward(false, t, a);
            l.gs_backward(t, a);
        }
        return;
    }
    {
        let [t, a, ..] = bufs;
        for s in 0..sweeps - 1 {
            l.gs_forward(s == 0, t, a);
        }
    }
    l.smooth_restrict(&mut tail[0], bufs, sweeps == 1);
    vcycle(tail, bufs, crow, DEEP_SWEEPS);
    let [t, a, ..] = bufs;
    l.prolong_smooth(&tail[0], crow, t, a);
    for _ in 1..sweeps {
        l.gs_backward(t, a);
    }
}

/// A vector of the problem's layout copied into the padded one (ghost ring 0).
fn padded<T: Copy + bytemuck::Zeroable>(nx: usize, ny: usize, v: &[T]) -> Buf<T> {
    let w = nx + 2;
    let mut out = Buf::zeroed(w * (ny + 2));
    for j in 0..ny {
        out[(j + 1) * w + 1..(j + 1) * w + 1 + nx].copy_from_slice(&v[j * nx..(j + 1) * nx]);
    }
    out
}

/// The padded free mask as `f32` 0/1.
fn padded_mask(p: &Problem) -> Buf<f32> {
    let w = p.nx + 2;
    let mut out = Buf::zeroed(w * (p.ny + 2));
    for j in 0..p.ny {
        let row = &mut out[(j + 1) * w + 1..(j + 1) * w + 1 + p.nx];
        for (o, &f) in row.iter_mut().zip(&p.free[j * p.nx..(j + 1) * p.nx]) {
            *o = if f { 1.0 } else { 0.0 };
        }
    }
    out
}

/// The interior of a padded vector, in the problem's layout.
fn unpadded(nx: usize, ny: usize, v: &[f64]) -> Vec<f64> {
    let w = nx + 2;
    let mut out: Vec<f64> = zeroed(nx * ny);
    for (j, row) in out.chunks_exact_mut(nx).enumerate() {
        let o = (j + 1) * w + 1;
        row.copy_from_slice(&v[o..o + nx]);
    }
    out
}

/// Slack between two summation orders of the same residual norm (the kernels' row-wise
/// partial sums and the problem's sequential sum): n·ε relative, far below this.
const NORM_SLACK: f64 = 1e-9;

/// The outcome with the true residual, by the problem's own (unpadded) code, not a
/// recurrence; an error when that misses the tolerance (CG can stop at the rounding
/// floor of a tolerance set below it, and that must not pass as converged). `initial`
/// is the start's relative residual.
fn outcome(
    p: &Problem,
    x: &[f64],
    iterations: usize,
    (bn, initial): (f64, f64),
    tol: f64,
) -> Result<LinearOutcome, SolveError> {
    let x = unpadded(p.nx, p.ny, x);
    let relative_residual = p.residual_norm(&x) / bn;
    if relative_residual.is_nan() || relative_residual > tol * (1.0 + NORM_SLACK) {
        return Err(SolveError::NotConverged {
            solver: "multigrid",
            iterations,
            relative_residual,
        });
    }
    Ok(LinearOutcome {
        x,
        iterations,
        relative_residual,
        initial_residual: initial,
    })
}

/// The `f64` solve: PCG with an `f64` cycle from `x0`.
fn plain(
    p: &Problem,
    x0: Option<&[f64]>,
    tol: f64,
    max_iterations: usize,
) -> Result<LinearOutcome, SolveError> {
    let Some((bn, mask, x)) = start(p, x0) else {
        return Ok(zero_outcome(p));
    };
    f64_pcg(p, &fine_of(p, &mask), x, (bn, None), tol, max_iterations, 0)
}

/// What every top-level PCG starts from: `‖b‖₂`, the padded free mask and the padded
/// iterate (`x0`, or zero); `None` when `b = 0` (the solution is 0).
fn start(p: &Problem, x0: Option<&[f64]>) -> Option<(f64, Buf<f32>, Buf<f64>)> {
    let bn = p.b_norm();
    if bn == 0.0 {
        return None;
    }
    let mask = padded_mask(p);
    let x = match x0 {
        Some(x0) => padded(p.nx, p.ny, x0),
        None => Buf::zeroed(mask.len()),
    };
    Some((bn, mask, x))
}

/// PCG with an `f64` cycle from the padded iterate `x`, after `done` iterations spent
/// elsewhere (they count towards the cap and the report) from a start of relative
/// residual `initial` (`None`: `x` is the start).
fn f64_pcg(
    p: &Problem,
    fine: &Fine,
    x: Buf<f64>,
    (bn, initial): (f64, Option<f64>),
    tol: f64,
    max_iterations: usize,
    done: usize,
) -> Result<LinearOutcome, SolveError> {
    let b = padded(p.nx, p.ny, &p.b);
    let mut v = Vectors::new(x);
    let mut h = Hierarchy::<f64>::new(p);
    let left = max_iterations.saturating_sub(done);
    let (it, first) = pcg(fine, &mut h, &b, &mut v, bn, tol, left)?;
    outcome(p, &v.x, done + it, (bn, initial.unwrap_or(first)), tol)
}

fn zero_outcome(p: &Problem) -> LinearOutcome {
    LinearOutcome {
        x: vec![0.0; p.len()],
        iterations: 0,
        relative_residual: 0.0,
        initial_residual: 0.0,
    }
}

fn fine_of<'a>(p: &Problem, mask: &'a [f32]) -> Fine<'a> {
    Fine {
        nx: p.nx,
        ny: p.ny,
        w: p.nx + 2,
        mask,
    }
}

/// Reduction of the `f32` recurrence residual after which it is replaced by the true
/// one. The recurrence drifts from the true residual by the rounding of the `f32`
/// operator applications, about 1e-7 of the residual at the last replacement, so after
/// a gain of 1e-3 the drift is at most ~1e-4 of the residual CG steers by. Measured on
/// six random 40-rectangle workspaces each at 512², 1024² and 2048²: 1e-2 to 1e-4 need
/// the same iterations within one, 1e-5 up to five more at 2048² (the recurrence then
/// steers by rounding), and a replacement costs about a tenth of a cycle.
const ROUND_REDUCTION: f64 = 1e-3;
/// Margin on the final replacement's target: the true residual is somewhat above the
/// `f32` recurrence's.
const ROUND_MARGIN: f64 = 0.5;
/// Replacements after which the `f32` loop hands over to the `f64` solve (1e-8 from zero
/// takes three, 1e-12 four).
const MAX_ROUNDS: usize = 12;

/// Mixed precision: `x` and the residual `b − A x` in `f64`, CG's vectors, the cycle
/// and the recurrences in `f32` (half the bytes of the `f64` V-cycle, which is what the
/// passes are bound by). The `f32` iterate holds the correction since the last
/// *residual replacement*: when the recurrence has gained [`ROUND_REDUCTION`] (or is
/// predicted to meet the tolerance this iteration), that iteration's pass A folds the
/// correction into the `f64` iterate and recomputes the residual from it in `f64`
/// ([`Step::Replace`]). CG keeps its direction across the replacement, so nothing of
/// the Krylov space is lost (a restarted refinement loop pays a cycle and a slower
/// start per round). The residual is scaled once by a power of two (exact) so that it
/// starts near unit norm in `f32`. The solve ends only on a replaced (true) residual.
/// When a replacement fails to halve the true residual, CG breaks down, or the `f32`
/// recurrence stagnates, the `f64` solve takes over from the current iterate, so the
/// result never depends on `f32` reaching the tolerance.
fn mixed(
    p: &Problem,
    h: &mut Hierarchy<f32>,
    x0: Option<&[f64]>,
    tol: f64,
    max_iterations: usize,
) -> Result<LinearOutcome, SolveError> {
    let Some((bn, mask, mut x)) = start(p, x0) else {
        return Ok(zero_outcome(p));
    };
    let fine = fine_of(p, &mask);
    let mut v = Vectors::new(Buf::zeroed(mask.len()));
    let mut row = vec![0.0; p.nx + 2];
    // 2^k with ‖b‖₂·2^k ≈ 1.
    let s = (-bn.max(f64::MIN_POSITIVE).log2().round()).exp2();
    let sbn = s * bn;
    // The scaled residual goes straight into `v.r`.
    let rr = fine.correct_residual(&p.b, &mut x, None, &mut v.r, s, &mut row);
    let mut rel = rr.sqrt() / bn;
    let start = (bn, rel);
    if rel <= tol {
        return outcome(p, &x, 0, start, tol);
    }
    if !rel.is_finite() {
        return f64_pcg(p, &fine, x, (bn, None), tol, max_iterations, 0);
    }
    // The true residual at the last replacement, and the replacements so far.
    let (mut anchor, mut rounds) = (rel, 0);
    // Reduction of the last iteration (1 until one is seen), to predict the next.
    let mut ratio = 1.0f64;
    let (mut best, mut best_it) = (rel, 0);
    let mut it = 0;
    // Pass A with α = β = 0 leaves x, r, p alone and starts u = B r.
    h.advance(&fine, &mut v, 0.0, Step::Recurrence(0.0));
    let (mut gamma, mut delta) = h.finish(&fine, &mut v);
    let (mut alpha, mut beta) = (0.0f64, 0.0f64);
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
        // A zero or negative curvature: `f32` rounding dominates; `f64` takes over from
        // the iterate with the correction folded in.
        if !(denom > 0.0 && gamma > 0.0) {
            fine.correct_residual(&p.b, &mut x, Some((&v.x, 1.0 / s)), &mut v.r, s, &mut row);
            return f64_pcg(p, &fine, x, (bn, Some(start.1)), tol, max_iterations, it);
        }
        alpha = gamma / denom;
        let target = (ROUND_MARGIN * tol).max(ROUND_REDUCTION * anchor);
        let replace = rel * ratio <= target || it - best_it >= STAGNATION;
        let step = if replace {
            Step::Replace {
                alpha,
                b: &p.b,
                x: &mut x,
                s,
                row: &mut row,
            }
        } else {
            Step::Recurrence(alpha)
        };
        let rr = h.advance(&fine, &mut v, beta, step);
        it += 1;
        let mut new = rr.sqrt() / sbn;
        let mut replaced = replace;
        if !replace && new <= tol {
            // The recurrence met the tolerance sooner than predicted: replace now, in a
            // pass of its own (a fraction of an iteration), so that the solve can end
            // here instead of one iteration later.
            let rr =
                fine.correct_residual(&p.b, &mut x, Some((&v.x, 1.0 / s)), &mut v.r, s, &mut row);
            v.x.fill(0.0);
            new = rr.sqrt() / bn;
            replaced = true;
        }
        ratio = (new / rel).min(1.0);
        rel = new;
        if replaced {
            if rel <= tol {
                break;
            }
            rounds += 1;
            if rounds == MAX_ROUNDS || !rel.is_finite() || rel > 0.5 * anchor {
                return f64_pcg(p, &fine, x, (bn, Some(start.1)), tol, max_iterations, it);
            }
            anchor = rel;
            (best, best_it) = (rel, it);
        }
        if rel < 0.5 * best {
            (best, best_it) = (rel, it);
        }
        let (g, d) = h.finish(&fine, &mut v);
        beta = g / gamma;
        (gamma, delta) = (g, d);
    }
    outcome(p, &x, it, start, tol)
}

/// Restarts from the true residual when the recurrence claims convergence but the true
/// residual disagrees (rounding drift of the recurrences; never observed beyond one).
const RESTARTS: usize = 3;

/// Preconditioned CG in the Chronopoulos–Gear form (Chronopoulos & Gear 1989): the two
/// inner products of an iteration are taken together after the preconditioner, so the
/// iteration is pass A, coarse cycle, pass B. Recurrences: `p = u + βp`, `s = w + βs`
/// (= A p), `x += αp`, `r −= αs`, with `γ = r·u`, `δ = w·u`, `β = γ/γ_old`,
/// `α = γ / (δ − βγ/α_old)`.
///
/// Solves `A x = b` from `v.x` to `‖b − A x‖₂ ≤ tol·bn`, restarting from the true
/// residual when the recurrence claims convergence but the true residual disagrees;
/// returns the iterations taken and the start's relative residual.
#[allow(clippy::too_many_arguments)]
fn pcg<T: Real>(
    fine: &Fine,
    h: &mut Hierarchy<T>,
    b: &[T],
    v: &mut Vectors<T>,
    bn: f64,
    tol: f64,
    max_iterations: usize,
) -> Result<(usize, f64), SolveError> {
    let mut row = vec![T::ZERO; fine.nx + 2];
    let mut it = 0;
    let mut first = None;
    let give_up = |it: usize, rel: f64| {
        Err(SolveError::NotConverged {
            solver: "multigrid",
            iterations: it,
            relative_residual: rel,
        })
    };
    for _ in 0..=RESTARTS {
        let mut rel = fine.residual(b, &v.x, &mut v.r, &mut row).sqrt() / bn;
        first.get_or_insert(rel);
        if rel <= tol {
            break;
        }
        // Rounding floors the attainable residual; stop instead of iterating on at it.
        let (mut best, mut best_it) = (rel, it);
        v.p.fill(T::ZERO);
        v.u.fill(T::ZERO);
        // With α = β = 0 pass A leaves x, r, p alone and starts u = B r.
        h.advance(fine, v, 0.0, Step::Recurrence(0.0));
        let (mut gamma, mut delta) = h.finish(fine, v);
        let (mut alpha, mut beta) = (0.0f64, 0.0f64);
        loop {
            if it >= max_iterations {
                return give_up(it, rel);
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
            let rr = h.advance(fine, v, beta, Step::Recurrence(alpha));
            it += 1;
            rel = rr.sqrt() / bn;
            // Converged: the cycle and pass B would only prepare a step never taken.
            if rel <= tol {
                break;
            }
            if rel < 0.5 * best {
                (best, best_it) = (rel, it);
            } else if it - best_it >= STAGNATION {
                return give_up(it, rel);
            }
            let (g, d) = h.finish(fine, v);
            beta = g / gamma;
            (gamma, delta) = (g, d);
        }
    }
    Ok((it, first.unwrap_or(0.0)))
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

    /// A problem with the pipeline's right-hand side (b = number of goal neighbours).
    fn goal_problem(m: &Mask) -> Problem {
        let mut p = problem(m);
        let (nx, ny) = (p.nx, p.ny);
        for c in 0..p.len() {
            if m.kinds()[c] != crate::grid::CellKind::Goal {
                continue;
            }
            let (i, j) = (c % nx, c / nx);
            for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                let (a, b) = (i as i64 + di, j as i64 + dj);
                if a >= 0 && b >= 0 && (a as usize) < nx && (b as usize) < ny {
                    let n = b as usize * nx + a as usize;
                    if p.free[n] {
                        p.b[n] += 1.0;
                    }
                }
            }
        }
        p
    }

    /// The mixed-precision solve reaches the tolerance in the `f64` residual (recomputed
    /// here, independently of the solver's report) and agrees with the all-`f64` solve
    /// to what both tolerances allow.
    #[test]
    fn mixed_precision_matches_the_f64_solve() {
        for (n, k, seed) in [(97, 14, 3), (160, 30, 8), (64, 0, 1)] {
            let m = random_rectangles(n, k, seed);
            let p = goal_problem(&m);
            let bn = p.b_norm();
            for tol in [1e-8, 1e-12] {
                let mut h = Hierarchy::<f32>::new(&p);
                let a = mixed(&p, &mut h, None, tol, 200).unwrap();
                let b = plain(&p, None, tol, 200).unwrap();
                for o in [&a, &b] {
                    let true_rel = p.residual_norm(&o.x) / bn;
                    assert!(true_rel <= tol, "n={n} tol={tol}: residual {true_rel}");
                    assert!((o.relative_residual - true_rel).abs() <= 1e-3 * true_rel);
                }
                // ‖x_a − x_b‖ ≤ ‖A⁻¹‖ (‖r_a‖ + ‖r_b‖), and ‖A⁻¹‖ ≤ 1/λ_min < n² for
                // the masked 5-point operator on an n×n grid (λ_min ≥ 2π²/(n+1)² / … ≥ 1/n²).
                let bound = (n * n) as f64 * 2.0 * tol * bn;
                let d =
                    a.x.iter()
                        .zip(&b.x)
                        .map(|(x, y)| (x - y) * (x - y))
                        .sum::<f64>()
                        .sqrt();
                assert!(d <= bound, "n={n} tol={tol}: ‖Δx‖ {d} > {bound}");
            }
        }
    }

    /// Asked for more than `f64` rounding allows, the mixed solve either gets there or
    /// says it did not: it never returns a result above the tolerance as converged.
    #[test]
    fn mixed_precision_never_claims_an_unreached_tolerance() {
        let m = random_rectangles(120, 20, 5);
        let p = goal_problem(&m);
        let bn = p.b_norm();
        let mut h = Hierarchy::<f32>::new(&p);
        match mixed(&p, &mut h, None, 1e-17, 300) {
            Ok(o) => assert!(p.residual_norm(&o.x) / bn <= 1e-17),
            Err(SolveError::NotConverged { .. }) => {}
            Err(e) => panic!("unexpected error {e}"),
        }
    }

    #[test]
    fn local_update_matches_full_assembly() {
        let m0 = random_rectangles(77, 12, 9);
        let mut m1 = m0.clone();
        m1.set_rect(30, 40, 36, 43, crate::grid::CellKind::Unsafe);
        m1.set_rect(3, 3, 4, 4, crate::grid::CellKind::Free);
        let (p0, p1) = (problem(&m0), problem(&m1));
        let mut h = Hierarchy::<f64>::new(&p0);
        let changed: Vec<usize> = (0..p0.len())
            .filter(|&i| p0.free[i] != p1.free[i])
            .collect();
        assert!(!changed.is_empty());
        h.update(&p1, &changed);
        let fresh = Hierarchy::<f64>::new(&p1);
        assert_same_stencils(&h.levels, &fresh.levels, "update");
    }

    /// Same levels, same active points, and every stored coefficient equal to the `f32`
    /// storage precision (1e-6 relative, or absolute below 1).
    fn assert_same_stencils<T>(a: &[Level<T>], b: &[Level<T>], what: &str) {
        assert_eq!(a.len(), b.len(), "{what}: level count");
        for (a, b) in a.iter().zip(b) {
            assert_eq!(a.m, b.m, "{what}: active points");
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
                        "{what}: {x} vs {y}"
                    );
                }
            }
        }
    }

    /// The fused coarse sweeps compute exactly (bit for bit) what the separate sweeps do.
    #[test]
    fn fused_coarse_sweeps_equal_the_separate_ones() {
        let m = random_rectangles(150, 25, 7);
        let p = problem(&m);
        let mut lv = level::hierarchy::<f32>(p.nx, p.ny, &p.free, COARSEST);
        assert!(lv.len() >= 3);
        // Some right-hand side on level 0 and a correction on level 1.
        for (i, r) in lv[0].r.iter_mut().enumerate() {
            *r = ((i * 7919) % 113) as f32 / 113.0 - 0.5;
        }
        for (i, x) in lv[1].x.iter_mut().enumerate() {
            *x = ((i * 104729) % 97) as f32 / 97.0 - 0.5;
        }
        let w = p.nx + 2;
        let mut b4: [Vec<f32>; 4] = std::array::from_fn(|_| vec![0.0; w]);
        let mut b5: [Vec<f32>; 5] = std::array::from_fn(|_| vec![0.0; w]);
        let mut crow = vec![0.0f32; w];
        let (mut l0a, mut l1a) = (lv[0].clone(), lv[1].clone());
        {
            let [t, a, ..] = &mut b4;
            l0a.gs_forward(true, t, a);
        }
        l0a.residual_restrict(&mut l1a, &mut b4);
        let (head, tail) = lv.split_at_mut(1);
        head[0].smooth_restrict(&mut tail[0], &mut b5, true);
        assert!(head[0].x == l0a.x && tail[0].r == l1a.r);
        // The fused sweep from a non-zero start (a second presmoothing sweep).
        let (mut l0c, mut l1c) = (head[0].clone(), tail[0].clone());
        {
            let [t, a, ..] = &mut b4;
            l0c.gs_forward(false, t, a);
        }
        l0c.residual_restrict(&mut l1c, &mut b4);
        let (mut l0d, mut l1d) = (head[0].clone(), tail[0].clone());
        l0d.smooth_restrict(&mut l1d, &mut b5, false);
        assert!(l0d.x == l0c.x && l1d.r == l1c.r);
        assert!(
            l0d.x != head[0].x,
            "the second sweep changed nothing: the check is void"
        );
        // Second half, from the same state.
        let mut l0b = head[0].clone();
        l0b.prolong_add(&tail[0], &mut crow);
        {
            let [t, a, ..] = &mut b4;
            l0b.gs_backward(t, a);
        }
        let [t, a, ..] = &mut b5;
        head[0].prolong_smooth(&tail[0], &mut crow, t, a);
        assert!(head[0].x == l0b.x);
    }

    /// The windowed fine gather gives the generic gather's rows, bit for bit.
    #[test]
    fn windowed_fine_rows_equal_the_generic_gather() {
        for (n, k, seed) in [(77, 12, 9), (64, 5, 2), (33, 0, 1), (31, 6, 3)] {
            let m = random_rectangles(n, k, seed);
            let p = problem(&m);
            let link = level::fine_link(p.nx, p.ny, &p.free);
            let c = n.div_ceil(2) as isize;
            let (nf, nc) = ((n as isize, n as isize), (c, c));
            for jj in 0..c {
                for ii in 0..c {
                    assert_eq!(
                        level::fine_rap_row(p.nx, p.ny, &p.free, (ii, jj)),
                        level::rap_row(&link, nf, nc, (ii, jj)),
                        "n={n} row ({ii}, {jj})"
                    );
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
            let fast = level::hierarchy::<f32>(p.nx, p.ny, &p.free, COARSEST);
            let slow = level::hierarchy_with::<f32>(p.nx, p.ny, &p.free, COARSEST, false);
            assert_same_stencils(&fast, &slow, &format!("n={n}"));
        }
    }
}
