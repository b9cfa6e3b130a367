//! Geometric multigrid with Galerkin coarse operators, as a preconditioner for CG.
//!
//! Unknowns are cell centres; coarse point `(I, J)` sits on fine cell `(2I, 2J)`, and
//! prolongation P is bilinear (weights 1, ½, ¼) *restricted to free fine cells*, so the
//! mask is honoured on every level: `A_c = Pᵀ A P` (a 9-point stencil per coarse point)
//! is assembled from the masked operator, never re-discretised. Coarse points whose
//! support holds no free cell drop out. Smoothing is red-black Gauss–Seidel on the fine
//! level (red, black before; black, red after) and lexicographic Gauss–Seidel on coarse
//! levels (forward before, backward after), so the V-cycle is a symmetric positive
//! definite preconditioner and CG applies. Setup and each iteration cost O(cells).

use super::system::{LinearOutcome, LinearSolve, Problem};
use super::{LaplaceSolver, Solution, SolveError, SolveSettings};
use crate::field::Field;
use crate::grid::Mask;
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

/// Storage type of coarse stencil coefficients.
type Coef = f32;

/// Coarsest level: at most this many cells per side.
const COARSEST: usize = 3;
/// Symmetric Gauss–Seidel sweep pairs on the coarsest level (≤ 9 unknowns).
const COARSEST_SWEEPS: usize = 8;

/// A coarse level: 9-point stencil per point, offsets `k = (dy+1)·3 + (dx+1)`.
#[derive(Clone)]
struct Level {
    nx: usize,
    ny: usize,
    st: Vec<[Coef; 9]>,
    active: Vec<bool>,
    /// 1 / diagonal on active points (0 elsewhere): a multiply, not a divide, in the
    /// latency-bound Gauss–Seidel chain.
    inv_diag: Vec<f64>,
    x: Vec<f64>,
    r: Vec<f64>,
    res: Vec<f64>,
}

#[derive(Clone)]
struct Hierarchy {
    levels: Vec<Level>,
    res0: Vec<f64>,
}

/// Coarse parents of fine coordinate `i` with their weights (second slot unused when
/// `i` is even or the right parent is past the coarse grid).
#[derive(Clone, Copy)]
struct Parents {
    idx: [usize; 2],
    w: [f64; 2],
    n: usize,
}

fn parents(n_fine: usize) -> Vec<Parents> {
    let n_coarse = n_fine.div_ceil(2);
    (0..n_fine)
        .map(|i| {
            if i.is_multiple_of(2) {
                Parents {
                    idx: [i / 2, 0],
                    w: [1.0, 0.0],
                    n: 1,
                }
            } else if i.div_ceil(2) < n_coarse {
                Parents {
                    idx: [i / 2, i / 2 + 1],
                    w: [0.5, 0.5],
                    n: 2,
                }
            } else {
                Parents {
                    idx: [i / 2, 0],
                    w: [0.5, 0.0],
                    n: 1,
                }
            }
        })
        .collect()
}

/// `Pᵀ A P` for a fine operator given by `coef(f, k)` on active fine cells.
fn galerkin(nx: usize, ny: usize, active: &[bool], coef: impl Fn(usize, usize) -> f64) -> Level {
    let (cx, cy) = (nx.div_ceil(2), ny.div_ceil(2));
    let px = parents(nx);
    let py = parents(ny);
    let mut st = vec![[0.0; 9]; cx * cy];
    for j in 0..ny {
        for i in 0..nx {
            let f = j * nx + i;
            if !active[f] {
                continue;
            }
            let (pfx, pfy) = (px[i], py[j]);
            for k in 0..9 {
                let (dx, dy) = (k as isize % 3 - 1, k as isize / 3 - 1);
                let (gi, gj) = (i as isize + dx, j as isize + dy);
                if gi < 0 || gj < 0 || gi >= nx as isize || gj >= ny as isize {
                    continue;
                }
                let (gi, gj) = (gi as usize, gj as usize);
                let g = gj * nx + gi;
                if !active[g] {
                    continue;
                }
                let a = coef(f, k);
                if a == 0.0 {
                    continue;
                }
                let (pgx, pgy) = (px[gi], py[gj]);
                for fy in 0..pfy.n {
                    for fx in 0..pfx.n {
                        let (ii, jj) = (pfx.idx[fx], pfy.idx[fy]);
                        let wf = pfx.w[fx] * pfy.w[fy] * a;
                        let row = &mut st[jj * cx + ii];
                        for gy in 0..pgy.n {
                            let ky = pgy.idx[gy] + 1 - jj;
                            for gx in 0..pgx.n {
                                let kx = pgx.idx[gx] + 1 - ii;
                                row[ky * 3 + kx] += wf * pgx.w[gx] * pgy.w[gy];
                            }
                        }
                    }
                }
            }
        }
    }
    let active: Vec<bool> = st.iter().map(|s| s[4] > 0.0).collect();
    for (s, &a) in st.iter_mut().zip(&active) {
        if !a {
            *s = [0.0; 9];
        }
    }
    // Assembled in f64, stored in `Coef` (halves the traffic of the coarse sweeps).
    let st: Vec<[Coef; 9]> = st.iter().map(|s| s.map(|v| v as Coef)).collect();
    let n = cx * cy;
    let inv_diag = st
        .iter()
        .zip(&active)
        .map(|(s, &a)| if a { 1.0 / f64::from(s[4]) } else { 0.0 })
        .collect();
    Level {
        nx: cx,
        ny: cy,
        st,
        active,
        inv_diag,
        x: vec![0.0; n],
        r: vec![0.0; n],
        res: vec![0.0; n],
    }
}

/// Inclusive bounding box `(i0, i1, j0, j1)` of some cells.
fn bbox(cells: impl Iterator<Item = (usize, usize)>) -> Option<(usize, usize, usize, usize)> {
    cells.fold(None, |acc, (i, j)| match acc {
        None => Some((i, i, j, j)),
        Some((i0, i1, j0, j1)) => Some((i0.min(i), i1.max(i), j0.min(j), j1.max(j))),
    })
}

/// The fine masked 5-point operator as a 9-point stencil (neighbour activity is checked
/// by the caller).
#[inline]
fn five_point(nx: usize, ny: usize, f: usize, k: usize) -> f64 {
    let (i, j) = (f % nx, f / nx);
    match k {
        4 => 4.0,
        1 if j > 0 => -1.0,
        3 if i > 0 => -1.0,
        5 if i + 1 < nx => -1.0,
        7 if j + 1 < ny => -1.0,
        _ => 0.0,
    }
}

/// Recompute the coarse rows that fine changes inside box `bx` (fine coordinates) reach:
/// coarse point I depends on fine cells within distance 2 of 2I. Returns the bounding box
/// of the coarse points whose stencil or activity actually changed.
fn reassemble(
    nx: usize,
    ny: usize,
    active: &[bool],
    coef: impl Fn(usize, usize) -> f64,
    coarse: &mut Level,
    bx: (usize, usize, usize, usize),
) -> Option<(usize, usize, usize, usize)> {
    let (cx, cy) = (coarse.nx, coarse.ny);
    let (i0, i1, j0, j1) = bx;
    let lo = |f: usize| f.saturating_sub(1) / 2;
    let hi = |f: usize, n: usize| ((f + 2) / 2).min(n - 1);
    let mut changed = Vec::new();
    for jj in lo(j0)..=hi(j1, cy) {
        for ii in lo(i0)..=hi(i1, cx) {
            let row = rap_row(nx, ny, active, &coef, cx, cy, ii, jj);
            let c = jj * cx + ii;
            let act = row[4] > 0.0;
            let row = if act { row } else { [0.0; 9] }.map(|v| v as Coef);
            if row != coarse.st[c] || act != coarse.active[c] {
                coarse.st[c] = row;
                coarse.active[c] = act;
                coarse.inv_diag[c] = if act { 1.0 / f64::from(row[4]) } else { 0.0 };
                changed.push((ii, jj));
            }
        }
    }
    bbox(changed.into_iter())
}

/// Row `(ii, jj)` of `Pᵀ A P`, gathered (the full assembly scatters instead).
#[allow(clippy::too_many_arguments)]
fn rap_row(
    nx: usize,
    ny: usize,
    active: &[bool],
    coef: &impl Fn(usize, usize) -> f64,
    cx: usize,
    cy: usize,
    ii: usize,
    jj: usize,
) -> [f64; 9] {
    let mut row = [0.0; 9];
    for dj in -1isize..=1 {
        let fj = 2 * jj as isize + dj;
        if fj < 0 || fj >= ny as isize {
            continue;
        }
        for di in -1isize..=1 {
            let fi = 2 * ii as isize + di;
            if fi < 0 || fi >= nx as isize {
                continue;
            }
            let f = fj as usize * nx + fi as usize;
            if !active[f] {
                continue;
            }
            let wf = if di == 0 { 1.0 } else { 0.5 } * if dj == 0 { 1.0 } else { 0.5 };
            for k in 0..9 {
                let (gi, gj) = (fi + k as isize % 3 - 1, fj + k as isize / 3 - 1);
                if gi < 0 || gj < 0 || gi >= nx as isize || gj >= ny as isize {
                    continue;
                }
                let (gi, gj) = (gi as usize, gj as usize);
                if !active[gj * nx + gi] {
                    continue;
                }
                let a = coef(f, k);
                if a == 0.0 {
                    continue;
                }
                let (x0, wx0, x1, wx1) = split(gi, cx);
                let (y0, wy0, y1, wy1) = split(gj, cy);
                for (ky, wy) in [(y0, wy0), (y1, wy1)] {
                    if wy == 0.0 {
                        continue;
                    }
                    for (kx, wx) in [(x0, wx0), (x1, wx1)] {
                        if wx == 0.0 {
                            continue;
                        }
                        let k = (ky + 1 - jj) * 3 + (kx + 1 - ii);
                        row[k] += wf * a * wx * wy;
                    }
                }
            }
        }
    }
    row
}

impl Hierarchy {
    fn new(p: &Problem) -> Self {
        let (nx, ny) = (p.nx, p.ny);
        let mut levels: Vec<Level> = Vec::new();
        if nx > COARSEST || ny > COARSEST {
            levels.push(galerkin(nx, ny, &p.free, |f, k| five_point(nx, ny, f, k)));
            loop {
                let last = levels.last().expect("one level pushed");
                if last.nx <= COARSEST && last.ny <= COARSEST {
                    break;
                }
                let next = galerkin(last.nx, last.ny, &last.active, |f, k| {
                    f64::from(last.st[f][k])
                });
                levels.push(next);
            }
        }
        Self {
            levels,
            res0: vec![0.0; p.len()],
        }
    }

    /// Re-assemble the coarse stencils that the fine cells `changed` (whose free flag
    /// flipped; `p` is the new problem) can reach, level by level.
    fn update(&mut self, p: &Problem, changed: &[usize]) {
        let (nx, ny) = (p.nx, p.ny);
        let Some(mut bx) = bbox(changed.iter().map(|&c| (c % nx, c / nx))) else {
            return;
        };
        let fine5 = |f: usize, k: usize| five_point(nx, ny, f, k);
        for l in 0..self.levels.len() {
            let (head, tail) = self.levels.split_at_mut(l);
            let coarse = &mut tail[0];
            let next = if l == 0 {
                reassemble(nx, ny, &p.free, fine5, coarse, bx)
            } else {
                let f = &head[l - 1];
                reassemble(
                    f.nx,
                    f.ny,
                    &f.active,
                    |c, k| f64::from(f.st[c][k]),
                    coarse,
                    bx,
                )
            };
            match next {
                Some(b) => bx = b,
                None => return,
            }
        }
    }

    /// `z = B r`, one V(1,1)-cycle from zero.
    fn apply(&mut self, p: &Problem, r: &[f64], z: &mut [f64]) {
        let (nx, ny) = (p.nx, p.ny);
        z.fill(0.0);
        if self.levels.is_empty() {
            // Tiny grid: symmetric Gauss–Seidel on the fine operator is enough.
            for _ in 0..COARSEST_SWEEPS {
                rb_sweep(p, r, z, 0);
                rb_sweep(p, r, z, 1);
                rb_sweep(p, r, z, 1);
                rb_sweep(p, r, z, 0);
            }
            return;
        }
        presmooth(p, r, z);
        // Residual, restricted to level 1.
        let res = &mut self.res0;
        p.residual_of(r, z, res);
        restrict(nx, ny, res, &mut self.levels[0]);
        vcycle(&mut self.levels, 0);
        prolong_add(nx, ny, &self.levels[0].x, &p.free, z);
        postsmooth(p, r, z);
    }
}

/// Rows `j−1`, `j` (mutable) and `j+1` of `x`, with an all-zero row standing in for the
/// ghost rows outside the grid.
fn rows<'a>(
    x: &'a mut [f64],
    nx: usize,
    ny: usize,
    j: usize,
    zeros: &'a [f64],
) -> (&'a [f64], &'a mut [f64], &'a [f64]) {
    let (before, rest) = x.split_at_mut(j * nx);
    let (row, after) = rest.split_at_mut(nx);
    let dn: &[f64] = if j > 0 {
        &before[(j - 1) * nx..]
    } else {
        zeros
    };
    let up: &[f64] = if j + 1 < ny { &after[..nx] } else { zeros };
    (dn, row, up)
}

/// Red then black Gauss–Seidel from x = 0, in one pass: red cells (i + j even) see only
/// zero black neighbours, so x_red = b/4, and black cells read those straight from `b`.
fn presmooth(p: &Problem, b: &[f64], x: &mut [f64]) {
    let (nx, ny) = (p.nx, p.ny);
    let red = |c: usize| if p.free[c] { 0.25 * b[c] } else { 0.0 };
    for j in 0..ny {
        let row = j * nx;
        for i in 0..nx {
            let c = row + i;
            x[c] = if !p.free[c] {
                0.0
            } else if (i + j) % 2 == 0 {
                0.25 * b[c]
            } else {
                let mut s = b[c];
                if i > 0 {
                    s += red(c - 1);
                }
                if i + 1 < nx {
                    s += red(c + 1);
                }
                if j > 0 {
                    s += red(c - nx);
                }
                if j + 1 < ny {
                    s += red(c + nx);
                }
                0.25 * s
            };
        }
    }
}

/// Black then red Gauss–Seidel (the adjoint of [`presmooth`]), pipelined in one pass:
/// red row j−1 is updated right after black row j, when all its black neighbours are new.
fn postsmooth(p: &Problem, b: &[f64], x: &mut [f64]) {
    let (nx, ny) = (p.nx, p.ny);
    let zeros = vec![0.0; nx];
    for j in 0..=ny {
        if j < ny {
            rb_row(p, b, x, j, 1, &zeros);
        }
        if j >= 1 {
            rb_row(p, b, x, j - 1, 0, &zeros);
        }
    }
}

/// Gauss–Seidel update of the cells of colour `color` in row `j`.
#[inline(always)]
fn rb_row(p: &Problem, b: &[f64], x: &mut [f64], j: usize, color: usize, zeros: &[f64]) {
    let (nx, ny) = (p.nx, p.ny);
    let (dn, row, up) = rows(x, nx, ny, j, zeros);
    let (brow, frow) = (&b[j * nx..(j + 1) * nx], &p.free[j * nx..(j + 1) * nx]);
    let mut i = (j + color) % 2;
    while i < nx {
        let left = if i > 0 { row[i - 1] } else { 0.0 };
        let right = if i + 1 < nx { row[i + 1] } else { 0.0 };
        let v = 0.25 * (brow[i] + left + right + dn[i] + up[i]);
        row[i] = if frow[i] { v } else { 0.0 };
        i += 2;
    }
}

/// One colour of red-black Gauss–Seidel on the fine masked 5-point operator.
fn rb_sweep(p: &Problem, b: &[f64], x: &mut [f64], color: usize) {
    let zeros = vec![0.0; p.nx];
    for j in 0..p.ny {
        rb_row(p, b, x, j, color, &zeros);
    }
}

/// `coarse.r = Pᵀ fine_res` (fine residual zero on inactive cells).
fn restrict(nx: usize, ny: usize, fine: &[f64], coarse: &mut Level) {
    let (cx, cy) = (coarse.nx, coarse.ny);
    let zeros = vec![0.0; nx];
    for jj in 0..cy {
        let j = 2 * jj;
        let mid = &fine[j * nx..(j + 1) * nx];
        let dn: &[f64] = if j > 0 {
            &fine[(j - 1) * nx..j * nx]
        } else {
            &zeros
        };
        let up: &[f64] = if j + 1 < ny {
            &fine[(j + 1) * nx..(j + 2) * nx]
        } else {
            &zeros
        };
        let rrow = &mut coarse.r[jj * cx..(jj + 1) * cx];
        let arow = &coarse.active[jj * cx..(jj + 1) * cx];
        for ii in 0..cx {
            let i = 2 * ii;
            // Column sums with weights ½, 1, ½ over the three fine rows.
            let col = |k: usize| 0.5 * (dn[k] + up[k]) + mid[k];
            let mut s = col(i);
            if i > 0 {
                s += 0.5 * col(i - 1);
            }
            if i + 1 < nx {
                s += 0.5 * col(i + 1);
            }
            rrow[ii] = if arow[ii] { s } else { 0.0 };
        }
    }
}

/// `fine += P coarse` on active fine cells.
fn prolong_add(nx: usize, ny: usize, coarse: &[f64], active: &[bool], fine: &mut [f64]) {
    let cx = nx.div_ceil(2);
    let cy = ny.div_ceil(2);
    for j in 0..ny {
        let (j0, wy0, j1, wy1) = split(j, cy);
        for i in 0..nx {
            let f = j * nx + i;
            if !active[f] {
                continue;
            }
            let (i0, wx0, i1, wx1) = split(i, cx);
            let mut s = wx0 * wy0 * coarse[j0 * cx + i0];
            if wx1 > 0.0 {
                s += wx1 * wy0 * coarse[j0 * cx + i1];
            }
            if wy1 > 0.0 {
                s += wx0 * wy1 * coarse[j1 * cx + i0];
                if wx1 > 0.0 {
                    s += wx1 * wy1 * coarse[j1 * cx + i1];
                }
            }
            fine[f] += s;
        }
    }
}

/// Parents of fine coordinate `i` as (left, weight, right, weight); weight 0 = absent.
#[inline]
fn split(i: usize, n_coarse: usize) -> (usize, f64, usize, f64) {
    if i.is_multiple_of(2) {
        (i / 2, 1.0, 0, 0.0)
    } else if i / 2 + 1 < n_coarse {
        (i / 2, 0.5, i / 2 + 1, 0.5)
    } else {
        (i / 2, 0.5, 0, 0.0)
    }
}

/// `Σ_k st[k]·x[neighbour k]` over the 9-point stencil at column `i`, rows given.
#[inline(always)]
fn stencil_sum(s: &[Coef; 9], dn: &[f64], row: &[f64], up: &[f64], i: usize, nx: usize) -> f64 {
    let c = |k: usize| f64::from(s[k]);
    let mut acc = c(1) * dn[i] + c(7) * up[i];
    if i > 0 {
        acc += c(0) * dn[i - 1] + c(3) * row[i - 1] + c(6) * up[i - 1];
    }
    if i + 1 < nx {
        acc += c(2) * dn[i + 1] + c(5) * row[i + 1] + c(8) * up[i + 1];
    }
    acc
}

/// Lexicographic Gauss–Seidel on a 9-point level, forward or backward.
fn gs9(l: &mut Level, forward: bool) {
    let (nx, ny) = (l.nx, l.ny);
    let zeros = vec![0.0; nx];
    let mut row_pass = |j: usize| {
        let (dn, row, up) = rows(&mut l.x, nx, ny, j, &zeros);
        let st = &l.st[j * nx..(j + 1) * nx];
        let r = &l.r[j * nx..(j + 1) * nx];
        let act = &l.active[j * nx..(j + 1) * nx];
        let inv = &l.inv_diag[j * nx..(j + 1) * nx];
        let mut one = |i: usize| {
            if act[i] {
                let s = &st[i];
                row[i] = (r[i] - stencil_sum(s, dn, row, up, i, nx)) * inv[i];
            }
        };
        if forward {
            (0..nx).for_each(&mut one);
        } else {
            (0..nx).rev().for_each(&mut one);
        }
    };
    if forward {
        (0..ny).for_each(&mut row_pass);
    } else {
        (0..ny).rev().for_each(&mut row_pass);
    }
}

/// `res = r − A x` on a 9-point level.
fn residual9(l: &mut Level) {
    let (nx, ny) = (l.nx, l.ny);
    let zeros = vec![0.0; nx];
    for j in 0..ny {
        let row = &l.x[j * nx..(j + 1) * nx];
        let dn: &[f64] = if j > 0 {
            &l.x[(j - 1) * nx..j * nx]
        } else {
            &zeros
        };
        let up: &[f64] = if j + 1 < ny {
            &l.x[(j + 1) * nx..(j + 2) * nx]
        } else {
            &zeros
        };
        for i in 0..nx {
            let c = j * nx + i;
            let s = &l.st[c];
            let v = l.r[c] - f64::from(s[4]) * row[i] - stencil_sum(s, dn, row, up, i, nx);
            l.res[c] = if l.active[c] { v } else { 0.0 };
        }
    }
}

/// V-cycle on `levels[k..]`: solves `A_k x = r` approximately, starting from zero.
fn vcycle(levels: &mut [Level], k: usize) {
    let (head, tail) = levels.split_at_mut(k + 1);
    let l = &mut head[k];
    l.x.fill(0.0);
    if tail.is_empty() {
        for _ in 0..COARSEST_SWEEPS {
            gs9(l, true);
            gs9(l, false);
        }
        return;
    }
    gs9(l, true);
    residual9(l);
    restrict(l.nx, l.ny, &l.res, &mut tail[0]);
    vcycle(tail, 0);
    prolong_add(l.nx, l.ny, &tail[0].x, &l.active, &mut l.x);
    gs9(l, false);
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn pcg(
    p: &Problem,
    h: &mut Hierarchy,
    x0: Option<&[f64]>,
    tol: f64,
    max_iterations: usize,
) -> Result<LinearOutcome, SolveError> {
    let n = p.len();
    let mut x = x0.map_or_else(|| vec![0.0; n], <[f64]>::to_vec);
    let bn = p.b_norm();
    if bn == 0.0 {
        return Ok(LinearOutcome {
            x: vec![0.0; n],
            iterations: 0,
            relative_residual: 0.0,
        });
    }
    let mut r = vec![0.0; n];
    let mut rel = p.residual(&x, &mut r) / bn;
    let mut z = vec![0.0; n];
    let mut q = vec![0.0; n];
    let mut it = 0;
    // Rounding floors the attainable residual; stop instead of iterating on at it.
    let (mut best, mut best_it) = (rel, 0);
    if rel > tol {
        h.apply(p, &r, &mut z);
        let mut d = z.clone();
        let mut rz = dot(&r, &z);
        loop {
            if it >= max_iterations {
                return Err(SolveError::NotConverged {
                    solver: "multigrid",
                    iterations: it,
                    relative_residual: rel,
                });
            }
            let dq = p.apply_dot(&d, &mut q);
            // A zero or negative curvature means the residual is already at rounding.
            if dq.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                break;
            }
            let alpha = rz / dq;
            let mut rr = 0.0;
            for c in 0..n {
                x[c] += alpha * d[c];
                r[c] -= alpha * q[c];
                rr += r[c] * r[c];
            }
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
            h.apply(p, &r, &mut z);
            let rz_new = dot(&r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            for c in 0..n {
                d[c] = z[c] + beta * d[c];
            }
        }
    }
    // Report the true residual, not the recurrence.
    let rel = p.residual(&x, &mut r) / bn;
    Ok(LinearOutcome {
        x,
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
            assert_eq!(a.active, b.active);
            for (sa, sb) in a.st.iter().zip(&b.st) {
                for k in 0..9 {
                    let (a, b) = (f64::from(sa[k]), f64::from(sb[k]));
                    assert!((a - b).abs() <= 1e-6 * b.abs().max(1.0), "{a} vs {b}");
                }
            }
        }
    }
}
