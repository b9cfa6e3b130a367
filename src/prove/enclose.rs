//! Sound enclosures, over an axis-aligned box of positions, of what the field's own float
//! code returns there (`Field::value`, `Field::gradient`), and of the filters' commands.
//!
//! # Field
//! For a point `p` the field computes `T = (p − o)/h` (inside test `0 ≤ T < n`), the local
//! coordinate `t = T − 0.5`, a patch `i₀ = clamp(⌊t⌋, −1, n−1)` and offsets
//! `f = clamp(t − i₀, 0, 1)`, then evaluates the bilinear interpolant of the patch's W
//! corners at `f`. Each float step is monotone in `p`, so over a box of positions the float
//! `T` lies in the interval evaluation of `(P − o)/h` over the box (see [`super::interval`]);
//! the patches that can be chosen are the integers `⌊t.lo⌋ ..= ⌊t.hi⌋` (clamped), and in
//! patch `i` the offsets lie in `(t ∩ [i, i+1]) − i`. The *real* bilinear interpolant over
//! a box of offsets takes its extremes at the box corners (it is linear in each offset), and
//! its real derivative `∂/∂fx` is linear in `fy` alone (and vice versa). The float
//! evaluation of the interpolant at a float offset differs from the real one by at most
//! [`TAU_EVAL`] (about a dozen operations on numbers in `[0, 1]`, each off by at most
//! `2⁻⁵³`, i.e. ≤ 1.4e-15; the constant leaves a factor 7). Outside the grid the field
//! returns `V = 1`, `∇V = 0`, which is added to the hull whenever the box may leave the
//! grid.

use super::interval::Interval;
use crate::field::Field;

/// Bound of `|float bilinear − real bilinear|` at the same float offsets (see module doc).
pub const TAU_EVAL: f64 = 1e-14;

/// Boxes spanning more interpolation patches than this get the trivial bound.
const MAX_PATCHES: i64 = 1024;

/// A closed axis-aligned box of positions (world units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Lower corner.
    pub lo: [f64; 2],
    /// Upper corner.
    pub hi: [f64; 2],
}

impl Rect {
    /// The box as a pair of intervals.
    pub fn intervals(&self) -> [Interval; 2] {
        [
            Interval::new(self.lo[0], self.hi[0]),
            Interval::new(self.lo[1], self.hi[1]),
        ]
    }

    /// The box of a pair of intervals.
    pub fn from_intervals(x: [Interval; 2]) -> Rect {
        Rect {
            lo: [x[0].lo, x[1].lo],
            hi: [x[0].hi, x[1].hi],
        }
    }

    /// The smallest box holding both.
    pub fn hull(&self, o: &Rect) -> Rect {
        Rect {
            lo: [self.lo[0].min(o.lo[0]), self.lo[1].min(o.lo[1])],
            hi: [self.hi[0].max(o.hi[0]), self.hi[1].max(o.hi[1])],
        }
    }

    /// The centre.
    pub fn centre(&self) -> [f64; 2] {
        [
            0.5 * (self.lo[0] + self.hi[0]),
            0.5 * (self.lo[1] + self.hi[1]),
        ]
    }
}

/// Enclosure of the field's float output over a box of positions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldBounds {
    /// Every `Field::value(p)` for `p` in the box.
    pub value: Interval,
    /// Every `Field::gradient(p)` component for `p` in the box.
    pub gradient: [Interval; 2],
}

fn widen(x: Interval, tau: f64) -> Interval {
    Interval::new((x.lo - tau).next_down(), (x.hi + tau).next_up())
}

fn w_at(field: &Field, i: i64, j: i64) -> f64 {
    let g = field.grid();
    let (nx, ny) = (g.nx() as i64, g.ny() as i64);
    if i < 0 || j < 0 || i >= nx || j >= ny {
        0.0
    } else {
        field.w_values()[(j * nx + i) as usize]
    }
}

/// Real bilinear `[c00, c10, c01, c11]` at the point `(x, y)`, enclosed.
fn bilinear_at(c: [f64; 4], x: f64, y: f64) -> Interval {
    let one = Interval::point(1.0);
    let (x, y) = (Interval::point(x), Interval::point(y));
    let [c00, c10, c01, c11] = c.map(Interval::point);
    (one - y) * ((one - x) * c00 + x * c10) + y * ((one - x) * c01 + x * c11)
}

/// Sound enclosures of `Field::value` and `Field::gradient` over every float point of
/// `rect`, one per interpolation patch the float code may pick there (value and gradient
/// at a point always come from the same patch, so a filter's inputs are bounded per piece;
/// hulling gradients across a kink would lose that pairing). Points that may lie outside
/// the grid give a piece with `V = 1`, `∇V = 0`. `None` when `rect` is not finite.
pub fn field_pieces(field: &Field, rect: &Rect, with_gradient: bool) -> Option<Vec<FieldBounds>> {
    if !(rect.lo.iter().chain(&rect.hi).all(|x| x.is_finite())) {
        return None;
    }
    let g = field.grid();
    let o = g.origin();
    let h = Interval::point(g.cell());
    let shape = g.shape();
    let outside = FieldBounds {
        value: Interval::point(1.0),
        gradient: [Interval::point(0.0); 2],
    };
    let mut pieces = Vec::new();
    let r = rect.intervals();
    let mut inside: [Interval; 2] = [Interval::ENTIRE; 2];
    let mut may_leave = false;
    for k in 0..2 {
        let t = (r[k] - Interval::point(o[k])) / h;
        let n = shape[k] as f64;
        if !(t.lo >= 0.0 && t.hi < n) {
            may_leave = true;
        }
        match t.meet(Interval::new(0.0, n)) {
            Some(x) => inside[k] = x - Interval::point(0.5),
            None => return Some(vec![outside]),
        }
    }
    if may_leave {
        pieces.push(outside);
    }
    let range = |t: Interval, n: usize| {
        let a = (t.lo.floor() as i64).clamp(-1, n as i64 - 1);
        let b = (t.hi.floor() as i64).clamp(-1, n as i64 - 1);
        a..=b
    };
    let (ri, rj) = (range(inside[0], shape[0]), range(inside[1], shape[1]));
    let count = (ri.end() - ri.start() + 1).max(0) * (rj.end() - rj.start() + 1).max(0);
    if count > MAX_PATCHES {
        // Too large to bound patch by patch: every float V is in [0, 1] up to the
        // evaluation error, and the gradient is left unbounded (sound, never tight).
        return Some(vec![FieldBounds {
            value: Interval::new(-TAU_EVAL, 1.0 + TAU_EVAL),
            gradient: [Interval::ENTIRE; 2],
        }]);
    }
    let one = Interval::point(1.0);
    for j in range(inside[1], shape[1]) {
        let Some(ty) = inside[1].meet(Interval::new(j as f64, (j + 1) as f64)) else {
            continue;
        };
        let fy = (ty - Interval::point(j as f64)).clamp(0.0, 1.0);
        for i in range(inside[0], shape[0]) {
            let Some(tx) = inside[0].meet(Interval::new(i as f64, (i + 1) as f64)) else {
                continue;
            };
            let fx = (tx - Interval::point(i as f64)).clamp(0.0, 1.0);
            let c = [
                w_at(field, i, j),
                w_at(field, i + 1, j),
                w_at(field, i, j + 1),
                w_at(field, i + 1, j + 1),
            ];
            let mut w = bilinear_at(c, fx.lo, fy.lo);
            for (x, y) in [(fx.hi, fy.lo), (fx.lo, fy.hi), (fx.hi, fy.hi)] {
                w = w.hull(bilinear_at(c, x, y));
            }
            let value = one - widen(w, TAU_EVAL);
            let gradient = if with_gradient {
                let [c00, c10, c01, c11] = c.map(Interval::point);
                let dx_at = |y: f64| {
                    let y = Interval::point(y);
                    (one - y) * (c10 - c00) + y * (c11 - c01)
                };
                let dy_at = |x: f64| {
                    let x = Interval::point(x);
                    (one - x) * (c01 - c00) + x * (c11 - c10)
                };
                // Equal corner pairs make the float derivative exactly 0 (a sum of zero
                // products); keeping that exact lets the filters' `a = 0` branch be seen.
                let dx = if c[1] == c[0] && c[3] == c[2] {
                    Interval::point(0.0)
                } else {
                    widen(dx_at(fy.lo).hull(dx_at(fy.hi)), TAU_EVAL)
                };
                let dy = if c[2] == c[0] && c[3] == c[1] {
                    Interval::point(0.0)
                } else {
                    widen(dy_at(fx.lo).hull(dy_at(fx.hi)), TAU_EVAL)
                };
                [-dx / h, -dy / h]
            } else {
                [Interval::point(0.0); 2]
            };
            pieces.push(FieldBounds { value, gradient });
        }
    }
    (!pieces.is_empty()).then_some(pieces)
}

/// Whether `fb` is the piece [`field_pieces`] adds for points outside the grid (`V = 1`
/// exactly, `∇V = 0`; pieces inside are widened by [`TAU_EVAL`], so never a point).
pub fn is_outside_piece(fb: &FieldBounds) -> bool {
    fb.value == Interval::point(1.0)
}

/// The hull of [`field_pieces`]: every `Field::value` (and gradient component) over `rect`.
pub fn field_bounds(field: &Field, rect: &Rect, with_gradient: bool) -> Option<FieldBounds> {
    let pieces = field_pieces(field, rect, with_gradient)?;
    let mut it = pieces.into_iter();
    let first = it.next()?;
    Some(it.fold(first, |a, b| FieldBounds {
        value: a.value.hull(b.value),
        gradient: [
            a.gradient[0].hull(b.gradient[0]),
            a.gradient[1].hull(b.gradient[1]),
        ],
    }))
}

/// Whether every float point of `rect` passes the field's inside test (`0 ≤ (p − o)/h < n`
/// on both axes), so no point of it evaluates as "outside" (`V = 1`).
pub fn surely_inside(field: &Field, rect: &Rect) -> bool {
    let g = field.grid();
    let r = rect.intervals();
    (0..2).all(|k| {
        let t = (r[k] - Interval::point(g.origin()[k])) / Interval::point(g.cell());
        t.lo >= 0.0 && t.hi < g.shape()[k] as f64
    })
}

/// `a · a` for every `a` in `x`, enclosed (tighter than `x * x`, which ignores that both
/// factors are the same number).
fn sqr(x: Interval) -> Interval {
    let (a, b) = (x.lo.abs(), x.hi.abs());
    let lo = if x.lo <= 0.0 && x.hi >= 0.0 {
        0.0
    } else {
        (a.min(b) * a.min(b)).next_down().max(0.0)
    };
    Interval::new(lo, (a.max(b) * a.max(b)).next_up())
}

/// Largest gradient magnitude for which the unscaled interval evaluation is known to
/// mirror `project_halfspace`'s power-of-two scaled float evaluation (scaling by a power
/// of two commutes with rounding while no intermediate overflows).
const MAX_GRADIENT: f64 = 1e150;

/// Enclosure of `project_halfspace(u, a, b)`'s command for every `u ∈ U`, `a ∈ A`,
/// `b ∈ B`, when the half-space is never empty there; `None` when it cannot be bounded
/// (a gradient that may vanish while the constraint binds, or huge values).
///
/// The filter computes `viol = a₀u₀ + a₁u₁ − b` on `(a, b)/s` with `s` a power of two;
/// it keeps `u` when `viol ≤ 0`, else returns `u − viol/‖a‖² · a`. Dividing by `s` is
/// exact, so the interval evaluation of the same tree on the unscaled data encloses the
/// float result. The kept and projected branches are covered at once: `k ∈ [0, viol⁺/‖a‖²]`
/// and `k = 0` gives `u`.
pub fn project_enclosure(u: [Interval; 2], a: [Interval; 2], b: Interval) -> Option<[Interval; 2]> {
    if !(a[0].is_finite() && a[1].is_finite() && b.is_finite()) {
        return None;
    }
    if [a[0].lo, a[0].hi, a[1].lo, a[1].hi]
        .iter()
        .any(|x| x.abs() > MAX_GRADIENT)
    {
        return None;
    }
    if a.iter().all(|x| x.lo == 0.0 && x.hi == 0.0) {
        // `a = 0`: `u` is kept when `b ≥ 0`; otherwise the half-space is empty and the
        // filters hold the position (command 0).
        let zero = Interval::point(0.0);
        return Some(if b.lo >= 0.0 {
            u
        } else {
            [u[0].hull(zero), u[1].hull(zero)]
        });
    }
    let viol = a[0] * u[0] + a[1] * u[1] - b;
    if viol.hi <= 0.0 {
        return Some(u);
    }
    let n2 = sqr(a[0]) + sqr(a[1]);
    if n2.lo <= 0.0 {
        return None;
    }
    let k = Interval::new(viol.lo.max(0.0), viol.hi) / n2;
    let out = [u[0] - k * a[0], u[1] - k * a[1]];
    (out[0].is_finite() && out[1].is_finite()).then_some(out)
}
