//! The V-cycle's kernels: streaming row passes over padded arrays, no edge tests, no
//! allocation. Fine level: the masked 5-point operator straight from the free mask
//! (matrix-free). Coarse levels: the stored symmetric 9-point stencils of [`Level`].
//!
//! Fusions (each is one pass over the fine arrays): red-black smoothing from zero;
//! residual and restriction; prolongation, correction, black-red smoothing and the dot
//! product `r·z` CG needs next; direction update, operator and curvature `d·A d`.

use super::level::{Coef, Level};
use super::real::Real;
use crate::solve::alloc::Buf;

/// The CG vectors, padded like [`Fine`]: iterate `x`, residual `r`, preconditioned
/// residual `u = B r` and direction `p`. `A p` and `A u` are recomputed on the fly from
/// the mask (cheaper than streaming two more vectors).
pub(super) struct Vectors<T> {
    pub x: Buf<T>,
    pub r: Buf<T>,
    pub u: Buf<T>,
    pub p: Buf<T>,
}

impl<T: Real> Vectors<T> {
    /// Vectors around the iterate `x` (the others zero, same length).
    pub fn new(x: Buf<T>) -> Self {
        let len = x.len();
        Self {
            x,
            r: Buf::zeroed(len),
            u: Buf::zeroed(len),
            p: Buf::zeroed(len),
        }
    }
}

/// How pass A moves the iterate and the residual after the direction update.
pub(super) enum Step<'a> {
    /// The CG recurrence with step `α`: `x += αp`, `r −= α A p`.
    Recurrence(f64),
    /// Residual replacement (van der Vorst & Ye 2000) with step `α`: the work-precision
    /// iterate `x`, a correction at scale `s` since the last replacement, is folded with
    /// `αp` into the `f64` iterate (padded), zeroed, and `r = s·(b − A x₆₄)` is computed
    /// from it in `f64` (`b` unpadded, `row` scratch of the row width), so the recurrence's
    /// rounding drift is discarded while CG keeps its direction.
    Replace {
        alpha: f64,
        b: &'a [f64],
        x: &'a mut [f64],
        s: f64,
        row: &'a mut [f64],
    },
}

/// The fine level in padded layout: `nx`×`ny` cells, width `w = nx + 2`, ghost ring
/// 0 in `mask`. Red cells are those with `i + j` even.
pub(super) struct Fine<'a> {
    pub nx: usize,
    pub ny: usize,
    pub w: usize,
    /// 1 on free cells, 0 elsewhere (a multiply vectorises; a select on bytes does not
    /// under SSE2). `f32` for both precisions: exact, and half the bytes of `f64`.
    pub mask: &'a [f32],
}

/// `a·b` with eight partial sums, so the loop vectorises (a single running sum is a
/// serial chain of additions). Callers take it a row at a time and add the rows in
/// `f64`, so an `f32` dot rounds over at most a row's length.
#[inline(always)]
pub(super) fn dot<T: Real>(a: &[T], b: &[T]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [T::ZERO; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (&x, &y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s.to_f64()
}

impl Fine<'_> {
    /// Start of padded row `j` (0-based interior row), at its first interior cell.
    #[inline(always)]
    fn base(&self, j: usize) -> usize {
        (j + 1) * self.w + 1
    }

    /// `(A x)` on one interior row into `out[0..nx]`, 0 off free cells.
    #[inline(always)]
    fn apply_row<T: Real>(&self, x: &[T], j: usize, out: &mut [T]) {
        let (nx, w, b) = (self.nx, self.w, self.base(j));
        let c = &x[b..b + nx];
        let l = &x[b - 1..b - 1 + nx];
        let r = &x[b + 1..b + 1 + nx];
        let s = &x[b - w..b - w + nx];
        let n = &x[b + w..b + w + nx];
        let f = &self.mask[b..b + nx];
        let out = &mut out[..nx];
        for i in 0..nx {
            out[i] = T::of(f[i]) * (T::of(4.0) * c[i] - l[i] - r[i] - s[i] - n[i]);
        }
    }

    /// `r = b − A x` (0 off free cells), returning ‖r‖₂².
    pub fn residual<T: Real>(&self, b: &[T], x: &[T], r: &mut [T], row: &mut [T]) -> f64 {
        let nx = self.nx;
        let mut ss = 0.0;
        for j in 0..self.ny {
            self.apply_row(x, j, row);
            let o = self.base(j);
            let (bb, rr) = (&b[o..o + nx], &mut r[o..o + nx]);
            for i in 0..nx {
                rr[i] = bb[i] - row[i];
            }
            ss += dot(rr, rr);
        }
        ss
    }

    /// One refinement step in a single pass: `x += c·e` (when `e = Some((e, c))`), then
    /// `out = s·(b − A x)` rounded to `f32` (0 off free cells), the residual itself in
    /// `f64`; returns the unscaled `‖b − A x‖₂²`. `b` is in the problem's (unpadded)
    /// layout. `s` is a power of two, so the scaling is exact and only the rounding to
    /// `f32` loses anything. The residual runs a row behind the update.
    pub fn correct_residual(
        &self,
        b: &[f64],
        x: &mut [f64],
        e: Option<(&[f32], f64)>,
        out: &mut [f32],
        s: f64,
        row: &mut [f64],
    ) -> f64 {
        let (nx, ny) = (self.nx, self.ny);
        let mut ss = 0.0;
        for j in 0..=ny {
            if let Some((e, c)) = e
                && j < ny
            {
                let o = self.base(j);
                for (xi, &ei) in x[o..o + nx].iter_mut().zip(&e[o..o + nx]) {
                    *xi += f64::from(ei) * c;
                }
            }
            if j == 0 {
                continue;
            }
            let k = j - 1;
            self.apply_row(x, k, row);
            let (bb, rr) = (&b[k * nx..(k + 1) * nx], &mut row[..nx]);
            let f = &self.mask[self.base(k)..self.base(k) + nx];
            for i in 0..nx {
                rr[i] = f64::from(f[i]) * (bb[i] - rr[i]);
            }
            ss += dot(rr, rr);
            let o = self.base(k);
            for (o, &r) in out[o..o + nx].iter_mut().zip(rr.iter()) {
                *o = (r * s) as f32;
            }
        }
        ss
    }

    /// `p = u + β p` on row `j`.
    #[inline(always)]
    fn direction_row<T: Real>(&self, v: &mut Vectors<T>, beta: T, j: usize) {
        let (nx, o) = (self.nx, self.base(j));
        let (u, p) = (&v.u[o..o + nx], &mut v.p[o..o + nx]);
        for i in 0..nx {
            p[i] = u[i] + beta * p[i];
        }
    }

    /// `x += α p`, `r −= α A p` on row `j` (`ap` scratch); returns the row's `‖r‖₂²`.
    #[inline(always)]
    fn step_row<T: Real>(&self, v: &mut Vectors<T>, alpha: T, j: usize, ap: &mut [T]) -> f64 {
        let (nx, o) = (self.nx, self.base(j));
        self.apply_row(&v.p, j, ap);
        let (p, ap) = (&v.p[o..o + nx], &ap[..nx]);
        let (x, r) = (&mut v.x[o..o + nx], &mut v.r[o..o + nx]);
        for i in 0..nx {
            x[i] += alpha * p[i];
            r[i] -= alpha * ap[i];
        }
        dot(r, r)
    }

    /// Residual replacement on row `j`, stage one: `x₆₄ += (x + α p)/s` (the correction
    /// held in `T` since the last replacement, and this step), then `x = 0`.
    #[inline(always)]
    fn fold_row<T: Real>(
        &self,
        v: &mut Vectors<T>,
        alpha: f64,
        j: usize,
        x64: &mut [f64],
        inv: f64,
    ) {
        let (nx, o) = (self.nx, self.base(j));
        let (p, x) = (&v.p[o..o + nx], &mut v.x[o..o + nx]);
        for ((xo, xi), &pi) in x64[o..o + nx].iter_mut().zip(x.iter_mut()).zip(p) {
            *xo += (xi.to_f64() + alpha * pi.to_f64()) * inv;
            *xi = T::ZERO;
        }
    }

    /// Residual replacement on row `j`, stage two: `r = s·(b − A x₆₄)` rounded to `T`,
    /// the residual itself in `f64` (`row`); returns its unscaled `‖·‖₂²`. `b` is in the
    /// problem's (unpadded) layout.
    #[inline(always)]
    fn true_residual_row<T: Real>(
        &self,
        r: &mut [T],
        j: usize,
        (b, x64, s): (&[f64], &[f64], f64),
        row: &mut [f64],
    ) -> f64 {
        let (nx, o) = (self.nx, self.base(j));
        self.apply_row(x64, j, row);
        let (bb, rr) = (&b[j * nx..(j + 1) * nx], &mut row[..nx]);
        let f = &self.mask[o..o + nx];
        for i in 0..nx {
            rr[i] = f64::from(f[i]) * (bb[i] - rr[i]);
        }
        for (o, &v) in r[o..o + nx].iter_mut().zip(rr.iter()) {
            *o = T::from_f64(v * s);
        }
        dot(rr, rr)
    }

    /// Pass A of a CG iteration, one sweep over the rows, each stage a row behind the
    /// previous one: `p = u + βp`; the step (see [`Step`]; A p is computed on the fly,
    /// never stored); then the first half of the V-cycle on the new residual: red-black
    /// smoothing from zero into `u`, and the residual `r − A u` restricted to `coarse.r`.
    /// Returns the new `‖r‖₂²` (at the scale of `r`; after a replacement, the true
    /// residual's, scaled exactly). Without a coarse level only the CG updates run.
    pub fn pass_a<T: Real>(
        &self,
        v: &mut Vectors<T>,
        beta: T,
        mut step: Step<'_>,
        mut coarse: Option<&mut Level<T>>,
        bufs: &mut [Vec<T>; 4],
    ) -> f64 {
        let (nx, ny) = (self.nx, self.ny);
        let mut rr = 0.0;
        let [dn, mid, up, ap] = bufs;
        for b in [&mut *dn, &mut *mid, &mut *up] {
            b[..nx + 2].fill(T::ZERO);
        }
        let lag = if coarse.is_some() { 4 } else { 2 };
        for j in 0..ny + lag - 1 {
            if j < ny {
                self.direction_row(v, beta, j);
                if let Step::Replace { alpha, x, s, .. } = &mut step {
                    self.fold_row(v, *alpha, j, x, 1.0 / *s);
                }
            }
            if (1..=ny).contains(&j) {
                rr += match &mut step {
                    Step::Recurrence(alpha) => self.step_row(v, T::from_f64(*alpha), j - 1, ap),
                    Step::Replace { b, x, s, row, .. } => {
                        *s * *s * self.true_residual_row(&mut v.r, j - 1, (b, x, *s), row)
                    }
                };
            }
            let Some(coarse) = coarse.as_deref_mut() else {
                continue;
            };
            if (2..=ny + 1).contains(&j) {
                self.presmooth_row(&v.r, &mut v.u, j - 2);
            }
            if (3..=ny + 2).contains(&j) {
                let k = j - 3;
                if k % 2 == 0 {
                    self.residual_row(&v.r, &v.u, k, &mut mid[1..=nx]);
                    if k + 1 == ny {
                        up[..nx + 2].fill(T::ZERO);
                        restrict_row(&dn[..nx + 2], &mid[..nx + 2], &up[..nx + 2], coarse, k / 2);
                    }
                } else {
                    self.residual_row(&v.r, &v.u, k, &mut up[1..=nx]);
                    restrict_row(&dn[..nx + 2], &mid[..nx + 2], &up[..nx + 2], coarse, k / 2);
                    std::mem::swap(dn, up);
                }
            }
        }
        rr
    }

    /// Pass B, one sweep over the rows: `u += P x_c` on free cells, black then red
    /// Gauss–Seidel (the adjoint of the presmoothing), and the dot products
    /// `(r·u, (A u)·u)` CG needs (A u on the fly), each stage a row behind the previous
    /// one. Without a coarse level only the dots are computed.
    pub fn pass_b<T: Real>(
        &self,
        v: &mut Vectors<T>,
        coarse: Option<&Level<T>>,
        crow: &mut [T],
        au: &mut [T],
    ) -> (f64, f64) {
        let (nx, ny) = (self.nx, self.ny);
        let (mut ru, mut uau) = (0.0, 0.0);
        let lag = if coarse.is_some() { 3 } else { 1 };
        for j in 0..ny + lag {
            if let Some(c) = coarse {
                if j < ny {
                    let o = self.base(j);
                    prolong_row(c, j, crow, &mut v.u[o..o + nx], &self.mask[o..o + nx]);
                }
                if (1..=ny).contains(&j) {
                    self.gs_row(&v.r, &mut v.u, j - 1, 1, au);
                }
                if (2..=ny + 1).contains(&j) {
                    self.gs_row(&v.r, &mut v.u, j - 2, 0, au);
                }
            }
            // Row j + 1 − lag of u is final; A u on the row before it needs rows up to it.
            if j + 1 >= lag && j + 1 - lag < ny {
                let o = self.base(j + 1 - lag);
                ru += dot(&v.r[o..o + nx], &v.u[o..o + nx]);
            }
            if j >= lag && j - lag < ny {
                let k = j - lag;
                let o = self.base(k);
                self.apply_row(&v.u, k, au);
                uau += dot(&au[..nx], &v.u[o..o + nx]);
            }
        }
        (ru, uau)
    }

    /// Red then black Gauss–Seidel from u = 0 on row `j`: red cells see only zero black
    /// neighbours, so u_red = r/4, and black cells read those straight from `r` (which
    /// is 0 off free cells, so only the centre needs the mask). Both values are computed
    /// for every cell and the colour picks one (vectorises).
    #[inline(always)]
    fn presmooth_row<T: Real>(&self, b: &[T], z: &mut [T], j: usize) {
        let (nx, w, o) = (self.nx, self.w, self.base(j));
        let v = |a: usize| &b[a..a + nx];
        let (bc, bl, br, bs, bn) = (v(o), v(o - 1), v(o + 1), v(o - w), v(o + w));
        let f = &self.mask[o..o + nx];
        let zz = &mut z[o..o + nx];
        let red_first = j % 2;
        for i in 0..nx {
            let q = T::of(0.25);
            let red = q * bc[i];
            let black = T::of(f[i]) * (q * (bc[i] + q * (bl[i] + br[i] + bs[i] + bn[i])));
            zz[i] = if i % 2 == red_first { red } else { black };
        }
    }

    /// Gauss–Seidel update of the cells of colour `color` (0 red) in row `j`: the update
    /// is computed for the whole row into `t` (no cell of this colour reads another),
    /// then blended in by colour (both loops vectorise).
    #[inline(always)]
    fn gs_row<T: Real>(&self, b: &[T], z: &mut [T], j: usize, color: usize, t: &mut [T]) {
        let (nx, w, o) = (self.nx, self.w, self.base(j));
        let t = &mut t[..nx];
        {
            let g = |a: usize| &z[a..a + nx];
            let (zl, zr, zs, zn) = (g(o - 1), g(o + 1), g(o - w), g(o + w));
            let bb = &b[o..o + nx];
            for i in 0..nx {
                t[i] = T::of(0.25) * (bb[i] + zl[i] + zr[i] + zs[i] + zn[i]);
            }
        }
        let f = &self.mask[o..o + nx];
        let zz = &mut z[o..o + nx];
        let parity = (j + color) % 2;
        for i in 0..nx {
            let v = T::of(f[i]) * t[i];
            zz[i] = if i % 2 == parity { v } else { zz[i] };
        }
    }

    /// Symmetric red-black Gauss–Seidel sweeps on the fine level (tiny grids only).
    pub fn rb_sweeps<T: Real>(&self, b: &[T], z: &mut [T], pairs: usize, t: &mut [T]) {
        for _ in 0..pairs {
            for color in [0, 1, 1, 0] {
                for j in 0..self.ny {
                    self.gs_row(b, z, j, color, t);
                }
            }
        }
    }

    #[inline(always)]
    fn residual_row<T: Real>(&self, b: &[T], z: &[T], j: usize, out: &mut [T]) {
        let (nx, o) = (self.nx, self.base(j));
        self.apply_row(z, j, out);
        let bb = &b[o..o + nx];
        let f = &self.mask[o..o + nx];
        let out = &mut out[..nx];
        for i in 0..nx {
            out[i] = T::of(f[i]) * (bb[i] - out[i]);
        }
    }
}

/// The first-order recurrence of a Gauss–Seidel row, `x_m = t_m − a_m x_{m−1}` with
/// `x_{−1} = 0`, along the row (`FWD`) or against it (`m` counted from the east end).
/// Taken two points at a time: `x_{m+1} = (t_{m+1} − a_{m+1} t_m) + a_{m+1} a_m x_{m−1}`,
/// whose bracket and product do not depend on the chain, so the serial dependency is one
/// multiply-add per *two* points (the recurrence, not the memory traffic, bounds the
/// coarse sweeps). Same values as the point-by-point recurrence up to rounding.
#[inline(always)]
fn chain<T: Real, const FWD: bool>(t: &[T], a: &[T], x: &mut [T]) {
    let n = x.len();
    let at = |m: usize| if FWD { m } else { n - 1 - m };
    let mut prev = T::ZERO;
    let mut m = 0;
    while m + 1 < n {
        let (i, j) = (at(m), at(m + 1));
        let c = t[j] - a[j] * t[i];
        let g = a[j] * a[i];
        x[i] = t[i] - a[i] * prev;
        prev = c + g * prev;
        x[j] = prev;
        m += 2;
    }
    if m < n {
        let i = at(m);
        x[i] = t[i] - a[i] * prev;
    }
}

/// Coarse row `jj` of `Pᵀ res` from three fine residual rows (padded, ghost ends 0):
/// column sums with weights ½, 1, ½, then the same along the row. 0 on inactive points.
#[inline(always)]
fn restrict_row<T: Real>(dn: &[T], mid: &[T], up: &[T], coarse: &mut Level<T>, jj: usize) {
    let (cx, o) = (coarse.nx, (jj + 1) * coarse.w + 1);
    let h = T::of(0.5);
    let col = |k: usize| h * (dn[k] + up[k]) + mid[k];
    let act = &coarse.m[o..o + cx];
    let r = &mut coarse.r[o..o + cx];
    for ii in 0..cx {
        // Fine point 2·ii sits at padded position 2·ii + 1.
        let k = 2 * ii + 1;
        r[ii] = T::of(act[ii]) * (col(k) + h * (col(k - 1) + col(k + 1)));
    }
}

/// Fine row `j` += (P x_c) on active points. `crow` is scratch of the coarse width.
#[inline(always)]
fn prolong_row<T: Real>(coarse: &Level<T>, j: usize, crow: &mut [T], fine: &mut [T], act: &[f32]) {
    let (cw, jj) = (coarse.w, j / 2);
    let a = &coarse.x[(jj + 1) * cw..(jj + 2) * cw];
    let h = T::of(0.5);
    let c: &[T] = if j.is_multiple_of(2) {
        a
    } else {
        let b = &coarse.x[(jj + 2) * cw..(jj + 3) * cw];
        for k in 0..cw {
            crow[k] = h * (a[k] + b[k]);
        }
        &crow[..cw]
    };
    let nx = fine.len();
    let pairs = nx / 2;
    for ii in 0..pairs {
        let (i, k) = (2 * ii, ii + 1);
        fine[i] += T::of(act[i]) * c[k];
        fine[i + 1] += T::of(act[i + 1]) * (h * (c[k] + c[k + 1]));
    }
    if nx % 2 == 1 {
        let i = nx - 1;
        fine[i] += T::of(act[i]) * c[pairs + 1];
    }
}

impl<T: Real> Level<T> {
    /// `Σ` of the six north and south stencil terms at row `j` into `t[0..nx]`:
    /// `t = r − (south + north)`, with `north` skipped when `north_zero`.
    #[inline(always)]
    fn rest(&self, j: usize, t: &mut [T], north_zero: bool) {
        let (nx, w) = (self.nx, self.w);
        let o = (j + 1) * w + 1;
        let x = &self.x;
        fn f(v: &[Coef], a: usize, nx: usize) -> &[Coef] {
            &v[a..a + nx]
        }
        let g = |a: usize| &x[a..a + nx];
        let (r, t) = (&self.r[o..o + nx], &mut t[..nx]);
        // South: links stored at the southern neighbours.
        let (ns, nes, nws) = (
            f(&self.n, o - w, nx),
            f(&self.ne, o - w - 1, nx),
            f(&self.nw, o - w + 1, nx),
        );
        let (xs, xsw, xse) = (g(o - w), g(o - w - 1), g(o - w + 1));
        for i in 0..nx {
            t[i] = r[i] - (T::of(ns[i]) * xs[i] + T::of(nes[i]) * xsw[i] + T::of(nws[i]) * xse[i]);
        }
        if !north_zero {
            let (nn, nen, nwn) = (f(&self.n, o, nx), f(&self.ne, o, nx), f(&self.nw, o, nx));
            let (xn, xne, xnw) = (g(o + w), g(o + w + 1), g(o + w - 1));
            for i in 0..nx {
                t[i] -= T::of(nn[i]) * xn[i] + T::of(nen[i]) * xne[i] + T::of(nwn[i]) * xnw[i];
            }
        }
    }

    /// Row `j` of a forward lexicographic Gauss–Seidel sweep; `from_zero`: x is taken as
    /// 0 on entry (north and east terms skipped, nothing read from the old x).
    #[inline(always)]
    fn forward_row(&mut self, j: usize, from_zero: bool, t: &mut [T], a: &mut [T]) {
        let (nx, w) = (self.nx, self.w);
        self.rest(j, t, from_zero);
        let o = (j + 1) * w + 1;
        if !from_zero {
            let (e, xe) = (&self.e[o..o + nx], &self.x[o + 1..o + 1 + nx]);
            for i in 0..nx {
                t[i] -= T::of(e[i]) * xe[i];
            }
        }
        // The chain through the west neighbour, x_i = c_i − a_i x_{i−1} with
        // c = t / d and a = e_{i−1} / d precomputed (vectorised).
        let ew = &self.e[o - 1..o - 1 + nx];
        let inv = &self.inv[o..o + nx];
        let a = &mut a[..nx];
        for i in 0..nx {
            t[i] *= inv[i];
            a[i] = T::of(ew[i]) * inv[i];
        }
        chain::<T, true>(&t[..nx], a, &mut self.x[o..o + nx]);
    }

    /// Row `j` of a backward sweep (the adjoint of the forward one).
    #[inline(always)]
    fn backward_row(&mut self, j: usize, t: &mut [T], a: &mut [T]) {
        let (nx, w) = (self.nx, self.w);
        self.rest(j, t, false);
        let o = (j + 1) * w + 1;
        let (ew, xw) = (&self.e[o - 1..o - 1 + nx], &self.x[o - 1..o - 1 + nx]);
        for i in 0..nx {
            t[i] -= T::of(ew[i]) * xw[i];
        }
        let e = &self.e[o..o + nx];
        let inv = &self.inv[o..o + nx];
        let a = &mut a[..nx];
        for i in 0..nx {
            t[i] *= inv[i];
            a[i] = T::of(e[i]) * inv[i];
        }
        chain::<T, false>(&t[..nx], a, &mut self.x[o..o + nx]);
    }

    /// Forward lexicographic Gauss–Seidel sweep; `from_zero` as in [`Self::forward_row`].
    pub fn gs_forward(&mut self, from_zero: bool, t: &mut [T], a: &mut [T]) {
        for j in 0..self.ny {
            self.forward_row(j, from_zero, t, a);
        }
    }

    /// Backward lexicographic Gauss–Seidel sweep (the adjoint of the forward one).
    pub fn gs_backward(&mut self, t: &mut [T], a: &mut [T]) {
        for j in (0..self.ny).rev() {
            self.backward_row(j, t, a);
        }
    }

    /// The last presmoothing sweep on this level fused with the restriction: forward
    /// Gauss–Seidel (from zero when `from_zero`), and `coarse.r = Pᵀ (r − A x)` a row
    /// behind it (the residual of row k needs rows k − 1 ..= k + 1 final). Same values as
    /// [`Self::gs_forward`] then a separate residual-and-restriction pass, with one stream
    /// over the level's arrays less.
    pub fn smooth_restrict(
        &mut self,
        coarse: &mut Level<T>,
        bufs: &mut [Vec<T>; 5],
        from_zero: bool,
    ) {
        let [t, a, dn, mid, up] = bufs;
        let (w, ny) = (self.w, self.ny);
        dn[..w].fill(T::ZERO);
        mid[..w].fill(T::ZERO);
        up[..w].fill(T::ZERO);
        for j in 0..=ny {
            if j < ny {
                self.forward_row(j, from_zero, t, a);
            }
            let Some(k) = j.checked_sub(1) else {
                continue;
            };
            if k % 2 == 0 {
                self.residual_row(k, &mut mid[..w]);
                if k + 1 == ny {
                    up[..w].fill(T::ZERO);
                    restrict_row(&dn[..w], &mid[..w], &up[..w], coarse, k / 2);
                }
            } else {
                self.residual_row(k, &mut up[..w]);
                restrict_row(&dn[..w], &mid[..w], &up[..w], coarse, k / 2);
                std::mem::swap(dn, up);
            }
        }
    }

    /// The second half in one sweep: `x += P coarse.x` and the backward sweep, each row
    /// corrected before the sweep reaches it and the row below it too (the sweep reads
    /// that one as its south neighbour). Same values as [`Self::prolong_add`] then
    /// [`Self::gs_backward`].
    pub fn prolong_smooth(&mut self, coarse: &Level<T>, crow: &mut [T], t: &mut [T], a: &mut [T]) {
        let (nx, w, ny) = (self.nx, self.w, self.ny);
        let mut correct = |l: &mut Self, j: usize| {
            let o = (j + 1) * w + 1;
            prolong_row(coarse, j, crow, &mut l.x[o..o + nx], &l.m[o..o + nx]);
        };
        for j in (0..ny).rev() {
            if j + 1 == ny {
                correct(self, j);
            }
            if j >= 1 {
                correct(self, j - 1);
            }
            self.backward_row(j, t, a);
        }
    }

    /// Residual `r − A x` of row `j` into `out[1..=nx]` (padded positions; ends left 0).
    #[inline(always)]
    fn residual_row(&self, j: usize, out: &mut [T]) {
        let nx = self.nx;
        let o = (j + 1) * self.w + 1;
        let t = &mut out[1..=nx];
        self.rest(j, t, false);
        let (d, e, ew) = (
            &self.d[o..o + nx],
            &self.e[o..o + nx],
            &self.e[o - 1..o - 1 + nx],
        );
        let (xc, xe, xw) = (
            &self.x[o..o + nx],
            &self.x[o + 1..o + 1 + nx],
            &self.x[o - 1..o - 1 + nx],
        );
        for i in 0..nx {
            t[i] -= T::of(d[i]) * xc[i] + T::of(e[i]) * xe[i] + T::of(ew[i]) * xw[i];
        }
    }

    /// `coarse.r = Pᵀ (r − A x)`, the residual a row at a time (the unfused reference for
    /// [`Self::smooth_restrict`]).
    #[cfg(test)]
    pub fn residual_restrict(&self, coarse: &mut Level<T>, bufs: &mut [Vec<T>; 4]) {
        let [dn, mid, up, _] = bufs;
        let w = self.w;
        dn[..w].fill(T::ZERO);
        mid[..w].fill(T::ZERO);
        up[..w].fill(T::ZERO);
        for jj in 0..coarse.ny {
            let j = 2 * jj;
            self.residual_row(j, &mut mid[..w]);
            if j + 1 < self.ny {
                self.residual_row(j + 1, &mut up[..w]);
            } else {
                up[..w].fill(T::ZERO);
            }
            restrict_row(&dn[..w], &mid[..w], &up[..w], coarse, jj);
            std::mem::swap(dn, up);
        }
    }

    /// `x += P coarse.x` on active points (the unfused reference for
    /// [`Self::prolong_smooth`]).
    #[cfg(test)]
    pub fn prolong_add(&mut self, coarse: &Level<T>, crow: &mut [T]) {
        let (nx, w) = (self.nx, self.w);
        for j in 0..self.ny {
            let o = (j + 1) * w + 1;
            prolong_row(coarse, j, crow, &mut self.x[o..o + nx], &self.m[o..o + nx]);
        }
    }
}
