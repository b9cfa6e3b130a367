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

/// Multigrid-preconditioned conjugate gradients (the default solver). `iterations`
/// counts CG iterations, each one V(1,1)-cycle.
#[derive(Clone, Debug, Default)]
pub struct Multigrid {
    /// Tolerance, iteration cap, log-space refinement.
    pub settings: SolveSettings,
}

impl Multigrid {
    /// Multigrid-PCG with the given settings.
    pub fn new(settings: SolveSettings) -> Self {
        Self { settings }
    }
}

impl LaplaceSolver for Multigrid {
    fn solve(&self, mask: &Mask, warm: Option<&Field>) -> Result<Solution, SolveError> {
        super::pipeline::run(self, mask, warm, &self.settings)
    }
}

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
    ) -> Result<LinearOutcome, SolveError> {
        let mut h = Hierarchy::new(p);
        pcg(p, &mut h, x0, tol, max_iterations)
    }
}

/// Coarsest level: at most this many cells per side.
const COARSEST: usize = 3;
/// Symmetric Gauss–Seidel sweep pairs on the coarsest level (≤ 9 unknowns).
const COARSEST_SWEEPS: usize = 8;

/// A coarse level: 9-point stencil per point, offsets `k = (dy+1)·3 + (dx+1)`.
struct Level {
    nx: usize,
    ny: usize,
    st: Vec<[f64; 9]>,
    active: Vec<bool>,
    x: Vec<f64>,
    r: Vec<f64>,
    res: Vec<f64>,
}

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
    let n = cx * cy;
    Level {
        nx: cx,
        ny: cy,
        st,
        active,
        x: vec![0.0; n],
        r: vec![0.0; n],
        res: vec![0.0; n],
    }
}

impl Hierarchy {
    fn new(p: &Problem) -> Self {
        let (nx, ny) = (p.nx, p.ny);
        let mut levels: Vec<Level> = Vec::new();
        if nx > COARSEST || ny > COARSEST {
            let fine = |f: usize, k: usize| -> f64 {
                let (i, j) = (f % nx, f / nx);
                match k {
                    4 => 4.0,
                    1 if j > 0 => -1.0,
                    3 if i > 0 => -1.0,
                    5 if i + 1 < nx => -1.0,
                    7 if j + 1 < ny => -1.0,
                    _ => 0.0,
                }
            };
            levels.push(galerkin(nx, ny, &p.free, fine));
            loop {
                let last = levels.last().expect("one level pushed");
                if last.nx <= COARSEST && last.ny <= COARSEST {
                    break;
                }
                let next = galerkin(last.nx, last.ny, &last.active, |f, k| last.st[f][k]);
                levels.push(next);
            }
        }
        Self {
            levels,
            res0: vec![0.0; p.len()],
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
        rb_sweep(p, r, z, 0);
        rb_sweep(p, r, z, 1);
        // Residual, restricted to level 1.
        let res = &mut self.res0;
        p.apply(z, res);
        for c in 0..res.len() {
            res[c] = if p.free[c] { r[c] - res[c] } else { 0.0 };
        }
        restrict(nx, ny, res, &mut self.levels[0]);
        vcycle(&mut self.levels, 0);
        prolong_add(nx, ny, &self.levels[0].x, &p.free, z);
        rb_sweep(p, r, z, 1);
        rb_sweep(p, r, z, 0);
    }
}

/// One colour of red-black Gauss–Seidel on the fine masked 5-point operator.
fn rb_sweep(p: &Problem, b: &[f64], x: &mut [f64], color: usize) {
    let (nx, ny) = (p.nx, p.ny);
    for j in 0..ny {
        let row = j * nx;
        let start = (j + color) % 2;
        for i in (start..nx).step_by(2) {
            let c = row + i;
            if !p.free[c] {
                continue;
            }
            let mut s = b[c];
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
            x[c] = 0.25 * s;
        }
    }
}

/// `coarse.r = Pᵀ fine_res` (fine residual zero on inactive cells).
fn restrict(nx: usize, ny: usize, fine: &[f64], coarse: &mut Level) {
    let (cx, cy) = (coarse.nx, coarse.ny);
    for jj in 0..cy {
        for ii in 0..cx {
            let c = jj * cx + ii;
            if !coarse.active[c] {
                coarse.r[c] = 0.0;
                continue;
            }
            let (i, j) = (2 * ii, 2 * jj);
            let mut s = 0.0;
            for dj in -1isize..=1 {
                let fj = j as isize + dj;
                if fj < 0 || fj >= ny as isize {
                    continue;
                }
                let wy = if dj == 0 { 1.0 } else { 0.5 };
                let base = fj as usize * nx;
                for di in -1isize..=1 {
                    let fi = i as isize + di;
                    if fi < 0 || fi >= nx as isize {
                        continue;
                    }
                    let wx = if di == 0 { 1.0 } else { 0.5 };
                    s += wx * wy * fine[base + fi as usize];
                }
            }
            coarse.r[c] = s;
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

/// Lexicographic Gauss–Seidel on a 9-point level, forward or backward.
fn gs9(l: &mut Level, forward: bool) {
    let (nx, ny) = (l.nx, l.ny);
    let mut step = |i: usize, j: usize| {
        let c = j * nx + i;
        if !l.active[c] {
            return;
        }
        let s = &l.st[c];
        let mut acc = l.r[c];
        for dy in 0..3usize {
            let jj = j + dy;
            if jj == 0 || jj > ny {
                continue;
            }
            let base = (jj - 1) * nx;
            for dx in 0..3usize {
                let ii = i + dx;
                if (dx == 1 && dy == 1) || ii == 0 || ii > nx {
                    continue;
                }
                acc -= s[dy * 3 + dx] * l.x[base + ii - 1];
            }
        }
        l.x[c] = acc / s[4];
    };
    if forward {
        for j in 0..ny {
            for i in 0..nx {
                step(i, j);
            }
        }
    } else {
        for j in (0..ny).rev() {
            for i in (0..nx).rev() {
                step(i, j);
            }
        }
    }
}

/// `res = r − A x` on a 9-point level.
fn residual9(l: &mut Level) {
    let (nx, ny) = (l.nx, l.ny);
    for j in 0..ny {
        for i in 0..nx {
            let c = j * nx + i;
            if !l.active[c] {
                l.res[c] = 0.0;
                continue;
            }
            let s = &l.st[c];
            let mut acc = l.r[c];
            for dy in 0..3usize {
                let jj = j + dy;
                if jj == 0 || jj > ny {
                    continue;
                }
                let base = (jj - 1) * nx;
                for dx in 0..3usize {
                    let ii = i + dx;
                    if ii == 0 || ii > nx {
                        continue;
                    }
                    acc -= s[dy * 3 + dx] * l.x[base + ii - 1];
                }
            }
            l.res[c] = acc;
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
            p.apply(&d, &mut q);
            let dq = dot(&d, &q);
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
