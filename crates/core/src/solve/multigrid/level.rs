//! Coarse levels: the Galerkin operator `A_c = Pᵀ A P` as a symmetric 9-point stencil
//! stored by arrays (struct of arrays), and its assembly.
//!
//! Every level array is *padded*: a ring of ghost points (all coefficients and values 0)
//! surrounds the `nx`×`ny` points, so point `(i, j)` sits at `(j + 1)·w + i + 1` with
//! `w = nx + 2` and the kernels need no edge tests. Only the diagonal and the four
//! "forward" links of each point are stored (east, north, north-east, north-west); the
//! other four are the forward links of the neighbours, so the stored operator is exactly
//! symmetric (what CG needs) and a sweep streams five coefficient arrays, not nine.
//!
//! Assembly. Prolongation P is bilinear (weights 1, ½, ¼) restricted to the active fine
//! points, coarse point `(I, J)` sitting on fine point `(2I, 2J)`. A coarse row depends on
//! the fine stencils of the 3×3 fine points around `(2I, 2J)`. Where those are all
//! *standard* — the stencil every unobstructed interior point of that level has — the
//! coarse row is the standard stencil of the coarse level, computed once per level; only
//! rows near obstacles, goals and the border are gathered point by point. That keeps the
//! setup at a few passes over the fine mask.

use super::real::Real;
use crate::solve::alloc::Buf;

/// Storage type of coarse stencil coefficients (assembled in `f64`; `f32` halves the
/// traffic of the coarse sweeps, and the stored operator is what the cycle uses, so the
/// preconditioner stays one fixed symmetric operator).
pub(super) type Coef = f32;

/// Index in a padded array of width `w` of point `(i, j)`, both possibly −1.
#[inline(always)]
pub(super) fn pad(w: usize, i: isize, j: isize) -> usize {
    ((j + 1) as usize) * w + (i + 1) as usize
}

/// One coarse level; `T` is the precision of its work vectors (the stencil is
/// [`Coef`] for both).
#[derive(Clone)]
pub(super) struct Level<T> {
    pub nx: usize,
    pub ny: usize,
    /// Padded width `nx + 2`.
    pub w: usize,
    /// Diagonal and forward links (east, north, north-east, north-west), padded.
    pub d: Buf<Coef>,
    pub e: Buf<Coef>,
    pub n: Buf<Coef>,
    pub ne: Buf<Coef>,
    pub nw: Buf<Coef>,
    /// 1 / diagonal on active points, 0 on inactive and ghost points: a multiply, not a
    /// divide, in the Gauss–Seidel recurrence, and it keeps inactive points at 0.
    pub inv: Buf<T>,
    /// 1 on active points (diagonal > 0), 0 elsewhere, padded.
    pub m: Buf<f32>,
    /// Correction and right-hand side, padded.
    pub x: Buf<T>,
    pub r: Buf<T>,
}

/// A 9-point row, offsets `k = (dy + 1)·3 + (dx + 1)`.
pub(super) type Row = [f64; 9];

/// Offsets of stencil slot `k`.
#[inline(always)]
pub(super) fn offset(k: usize) -> (isize, isize) {
    (k as isize % 3 - 1, k as isize / 3 - 1)
}

/// Row `(ii, jj)` of `Pᵀ A P`, gathered. `link(fi, fj, k)` is the fine operator's
/// coefficient from fine point `(fi, fj)` to its neighbour in slot `k` (0 outside the
/// grid or for inactive points; slot 4 is the diagonal, > 0 exactly on active points).
/// The fine grid has `nfx`×`nfy` points, the coarse one `ncx`×`ncy`.
#[inline]
pub(super) fn rap_row(
    link: &impl Fn(isize, isize, usize) -> f64,
    (nfx, nfy): (isize, isize),
    (ncx, ncy): (isize, isize),
    (ii, jj): (isize, isize),
) -> Row {
    let mut row = [0.0; 9];
    // Parents of fine coordinate g (coarse index, weight); weight 0 = absent.
    let parents = |g: isize, nc: isize| -> [(isize, f64); 2] {
        if g % 2 == 0 {
            [(g / 2, 1.0), (0, 0.0)]
        } else if g / 2 + 1 < nc {
            [(g / 2, 0.5), (g / 2 + 1, 0.5)]
        } else {
            [(g / 2, 0.5), (0, 0.0)]
        }
    };
    for dj in -1..=1isize {
        let fj = 2 * jj + dj;
        if fj < 0 || fj >= nfy {
            continue;
        }
        for di in -1..=1isize {
            let fi = 2 * ii + di;
            if fi < 0 || fi >= nfx || link(fi, fj, 4) == 0.0 {
                continue;
            }
            let wf = if di == 0 { 1.0 } else { 0.5 } * if dj == 0 { 1.0 } else { 0.5 };
            for k in 0..9 {
                let a = link(fi, fj, k);
                if a == 0.0 {
                    continue;
                }
                let (dx, dy) = offset(k);
                let (gi, gj) = (fi + dx, fj + dy);
                for (py, wy) in parents(gj, ncy) {
                    if wy == 0.0 {
                        continue;
                    }
                    for (px, wx) in parents(gi, ncx) {
                        if wx == 0.0 {
                            continue;
                        }
                        let slot = ((py - jj + 1) * 3 + (px - ii + 1)) as usize;
                        row[slot] += wf * a * wx * wy;
                    }
                }
            }
        }
    }
    row
}

/// The fine masked 5-point operator (level 0) as a `link` function (the reference for
/// [`fine_rap_row`]).
#[cfg(test)]
pub(super) fn fine_link(
    nx: usize,
    ny: usize,
    free: &[bool],
) -> impl Fn(isize, isize, usize) -> f64 + '_ {
    let (nxi, nyi) = (nx as isize, ny as isize);
    let inside = move |i: isize, j: isize| i >= 0 && j >= 0 && i < nxi && j < nyi;
    move |i, j, k| {
        if !inside(i, j) || !free[j as usize * nx + i as usize] {
            return 0.0;
        }
        match k {
            4 => 4.0,
            1 | 3 | 5 | 7 => {
                let (dx, dy) = offset(k);
                let (gi, gj) = (i + dx, j + dy);
                if inside(gi, gj) && free[gj as usize * nx + gi as usize] {
                    -1.0
                } else {
                    0.0
                }
            }
            _ => 0.0,
        }
    }
}

/// Row `(ii, jj)` of `Pᵀ A P` for the fine masked 5-point operator: [`rap_row`] with
/// [`fine_link`]'s values, read from the 5×5 window of free flags the row depends on
/// (looked up once here rather than, edge tests and all, at each of the ~90 link
/// evaluations). Same values in the same order of summation, so the same bits.
pub(super) fn fine_rap_row(nx: usize, ny: usize, free: &[bool], (ii, jj): (isize, isize)) -> Row {
    let (ci, cj) = (2 * ii, 2 * jj);
    let (nxi, nyi) = (nx as isize, ny as isize);
    let mut win = [[false; 5]; 5];
    let mut fill = |lo: usize, hi: usize, ring: bool| {
        let mut any = false;
        for (b, row) in win.iter_mut().enumerate().take(hi + 1).skip(lo) {
            let fj = cj + b as isize - 2;
            if fj < 0 || fj >= nyi {
                continue;
            }
            for (a, f) in row.iter_mut().enumerate().take(hi + 1).skip(lo) {
                let fi = ci + a as isize - 2;
                if ring && (1..=3).contains(&a) && (1..=3).contains(&b) {
                    continue;
                }
                *f = fi >= 0 && fi < nxi && free[fj as usize * nx + fi as usize];
                any |= *f;
            }
        }
        any
    };
    // No free point among the 3×3 the row sums over: an inactive (zero) row, the common
    // case inside obstacles, decided without the outer ring.
    if !fill(1, 3, false) {
        return [0.0; 9];
    }
    fill(0, 4, true);
    let at = |i: isize, j: isize| win[(j - cj + 2) as usize][(i - ci + 2) as usize];
    let link = |i: isize, j: isize, k: usize| {
        if !at(i, j) {
            return 0.0;
        }
        match k {
            4 => 4.0,
            1 | 3 | 5 | 7 => {
                let (dx, dy) = offset(k);
                if at(i + dx, j + dy) { -1.0 } else { 0.0 }
            }
            _ => 0.0,
        }
    };
    let nc = (nx.div_ceil(2) as isize, ny.div_ceil(2) as isize);
    rap_row(&link, (nxi, nyi), nc, (ii, jj))
}

/// A row as stored: diagonal and forward links (east, north, north-east, north-west),
/// 1 / diagonal, and whether the point is active.
#[derive(Clone, Copy)]
struct Packed<T> {
    c: [Coef; 5],
    inv: T,
    act: bool,
}

impl<T: Real> Packed<T> {
    /// A row with a non-positive diagonal (no active fine support) packs as inactive zeros.
    fn of(r: &Row) -> Self {
        let act = r[4] > 0.0;
        let r = if act { *r } else { [0.0; 9] };
        let c = [r[4], r[5], r[7], r[8], r[6]].map(|v| v as Coef);
        let inv = if act {
            T::from_f64(1.0 / f64::from(c[0]))
        } else {
            T::ZERO
        };
        Self { c, inv, act }
    }
}

impl<T: Real> Level<T> {
    /// An all-zero level of `nx`×`ny` points.
    fn zeros(nx: usize, ny: usize) -> Self {
        let w = nx + 2;
        let len = w * (ny + 2);
        Self {
            nx,
            ny,
            w,
            d: Buf::zeroed(len),
            e: Buf::zeroed(len),
            n: Buf::zeroed(len),
            ne: Buf::zeroed(len),
            nw: Buf::zeroed(len),
            inv: Buf::zeroed(len),
            m: Buf::zeroed(len),
            x: Buf::zeroed(len),
            r: Buf::zeroed(len),
        }
    }

    /// The level's operator as a `link` function.
    pub fn link(&self) -> impl Fn(isize, isize, usize) -> f64 + '_ {
        move |i, j, k| {
            let p = pad(self.w, i, j);
            if self.d[p] == 0.0 {
                return 0.0;
            }
            let w = self.w;
            f64::from(match k {
                4 => self.d[p],
                5 => self.e[p],
                3 => self.e[p - 1],
                7 => self.n[p],
                1 => self.n[p - w],
                8 => self.ne[p],
                0 => self.ne[p - w - 1],
                6 => self.nw[p],
                _ => self.nw[p - w + 1],
            })
        }
    }

    /// Store the packed row `r` at padded position `p`.
    #[inline]
    fn put(&mut self, p: usize, r: &Packed<T>) {
        [self.d[p], self.e[p], self.n[p], self.ne[p], self.nw[p]] = r.c;
        self.m[p] = if r.act { 1.0 } else { 0.0 };
        self.inv[p] = r.inv;
    }

    /// Store row `r` at point `(i, j)`; returns whether anything changed.
    fn set_row(&mut self, i: usize, j: usize, r: &Row) -> bool {
        let p = pad(self.w, i as isize, j as isize);
        let new = Packed::of(r);
        let old = [self.d[p], self.e[p], self.n[p], self.ne[p], self.nw[p]];
        self.put(p, &new);
        new.c != old
    }

    /// The standard row of this level as stored, if point `(i, j)` were standard.
    fn stored(r: &Row) -> Row {
        r.map(|v| f64::from(v as Coef))
    }
}

/// Standard points of a level: unobstructed interior points whose stencil is the level's
/// standard stencil, with a margin of one point to the border. `None` when the standard
/// stencil has a zero link (then "standard" would not imply active neighbours and the
/// fast path is off for the next level).
struct Standard {
    flags: Vec<bool>,
    row: Row,
}

/// Rows `(i, j)` of the coarse level whose 3×3 fine support is all standard.
fn coarse_standard(
    fine: &Standard,
    (nfx, nfy): (usize, usize),
    (ncx, ncy): (usize, usize),
) -> Vec<bool> {
    let mut out = vec![false; ncx * ncy];
    if fine.row.contains(&0.0) && fine.row != five_point_row() {
        return out;
    }
    // Horizontal "all of three" then vertical, on the fine grid at even points.
    let mut h = vec![false; ncx * nfy];
    for fj in 0..nfy {
        let f = &fine.flags[fj * nfx..(fj + 1) * nfx];
        for ii in 1..ncx.saturating_sub(1) {
            let fi = 2 * ii;
            h[fj * ncx + ii] = fi + 1 < nfx && f[fi - 1] && f[fi] && f[fi + 1];
        }
    }
    for jj in 1..ncy.saturating_sub(1) {
        let fj = 2 * jj;
        if fj + 1 >= nfy {
            continue;
        }
        for ii in 1..ncx.saturating_sub(1) {
            out[jj * ncx + ii] =
                h[(fj - 1) * ncx + ii] && h[fj * ncx + ii] && h[(fj + 1) * ncx + ii];
        }
    }
    out
}

fn five_point_row() -> Row {
    [0.0, -1.0, 0.0, -1.0, 4.0, -1.0, 0.0, -1.0, 0.0]
}

/// The standard coarse row from a standard fine row (an unbounded grid of it).
fn standard_rap(fine: &Row) -> Row {
    let big = 1 << 20;
    rap_row(&|_, _, k| fine[k], (big, big), (big, big), (8, 8))
}

/// Assemble `Pᵀ A P`, row `(ii, jj)` gathered by `gather`, with the fast path over the
/// coarse rows flagged in `std_rows` (whose value is `std_row`), on a coarse grid of
/// `cx`×`cy` points.
fn assemble<T: Real>(
    gather: impl Fn((isize, isize)) -> Row,
    (cx, cy): (usize, usize),
    std_rows: &[bool],
    std_row: &Row,
) -> Level<T> {
    let mut l = Level::zeros(cx, cy);
    let std = Packed::<T>::of(std_row);
    for jj in 0..cy {
        for ii in 0..cx {
            let p = pad(l.w, ii as isize, jj as isize);
            if std_rows[jj * cx + ii] {
                l.put(p, &std);
            } else {
                l.put(p, &Packed::of(&gather((ii as isize, jj as isize))));
            }
        }
    }
    l
}

/// All coarse levels for the fine masked 5-point operator, down to at most `coarsest`
/// points per side.
pub(super) fn hierarchy<T: Real>(
    nx: usize,
    ny: usize,
    free: &[bool],
    coarsest: usize,
) -> Vec<Level<T>> {
    hierarchy_with(nx, ny, free, coarsest, true)
}

/// [`hierarchy`], with the standard-row fast path on or off (off: every row gathered).
pub(super) fn hierarchy_with<T: Real>(
    nx: usize,
    ny: usize,
    free: &[bool],
    coarsest: usize,
    fast: bool,
) -> Vec<Level<T>> {
    let mut levels: Vec<Level<T>> = Vec::new();
    if nx <= coarsest && ny <= coarsest {
        return levels;
    }
    // Level 0: free, one cell from the border, all four neighbours free.
    let mut flags = vec![false; nx * ny];
    for j in 1..ny.saturating_sub(1) {
        for i in 1..nx - 1 {
            let c = j * nx + i;
            flags[c] = free[c] && free[c - 1] && free[c + 1] && free[c - nx] && free[c + nx];
        }
    }
    let mut std = Standard {
        flags,
        row: five_point_row(),
    };
    let (mut fx, mut fy) = (nx, ny);
    loop {
        let (cx, cy) = (fx.div_ceil(2), fy.div_ceil(2));
        let rows = if fast {
            coarse_standard(&std, (fx, fy), (cx, cy))
        } else {
            vec![false; cx * cy]
        };
        let srow = Level::<T>::stored(&standard_rap(&std.row));
        let nf = (fx as isize, fy as isize);
        let nc = (cx as isize, cy as isize);
        let next = match levels.last() {
            None => assemble(|c| fine_rap_row(nx, ny, free, c), (cx, cy), &rows, &srow),
            Some(l) => assemble(|c| rap_row(&l.link(), nf, nc, c), (cx, cy), &rows, &srow),
        };
        levels.push(next);
        if cx <= coarsest && cy <= coarsest {
            return levels;
        }
        // Standard points of the new level: fast-path rows with a one-point margin.
        let mut flags = vec![false; cx * cy];
        for jj in 1..cy.saturating_sub(1) {
            for ii in 1..cx - 1 {
                flags[jj * cx + ii] = rows[jj * cx + ii];
            }
        }
        std = Standard { flags, row: srow };
        (fx, fy) = (cx, cy);
    }
}

/// Inclusive bounding box `(i0, i1, j0, j1)`.
pub(super) type BBox = (usize, usize, usize, usize);

/// Re-gather the rows of `coarse` that fine changes inside `bx` can reach (coarse row I
/// depends on fine points within distance 2 of 2I). Returns the bounding box of the rows
/// that actually changed.
fn reassemble<T: Real>(
    gather: impl Fn((isize, isize)) -> Row,
    coarse: &mut Level<T>,
    bx: BBox,
) -> Option<BBox> {
    let (cx, cy) = (coarse.nx, coarse.ny);
    let (i0, i1, j0, j1) = bx;
    let lo = |f: usize| f.saturating_sub(2).div_ceil(2);
    let hi = |f: usize, n: usize| ((f + 2) / 2).min(n - 1);
    let mut out: Option<BBox> = None;
    for jj in lo(j0)..=hi(j1, cy) {
        for ii in lo(i0)..=hi(i1, cx) {
            let r = gather((ii as isize, jj as isize));
            if coarse.set_row(ii, jj, &r) {
                out = Some(match out {
                    None => (ii, ii, jj, jj),
                    Some((a, b, c, d)) => (a.min(ii), b.max(ii), c.min(jj), d.max(jj)),
                });
            }
        }
    }
    out
}

/// Re-assemble, level by level, the coarse rows that the fine cells in `bx` (whose free
/// flag flipped; `free` is the new mask) can reach.
pub(super) fn update<T: Real>(
    levels: &mut [Level<T>],
    nx: usize,
    ny: usize,
    free: &[bool],
    mut bx: BBox,
) {
    for l in 0..levels.len() {
        let (head, tail) = levels.split_at_mut(l);
        let coarse = &mut tail[0];
        let nc = (coarse.nx as isize, coarse.ny as isize);
        let next = match head.last() {
            None => reassemble(|c| fine_rap_row(nx, ny, free, c), coarse, bx),
            Some(f) => {
                let nf = (f.nx as isize, f.ny as isize);
                reassemble(|c| rap_row(&f.link(), nf, nc, c), coarse, bx)
            }
        };
        match next {
            Some(b) => bx = b,
            None => return,
        }
    }
}
