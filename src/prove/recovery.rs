//! Progress outside the certified set (recovery), for `barrier` and `clf-cbf`.
//!
//! Claim, per phase (docs/PROVE.md, "Recovery: progress with a time bound"): for every
//! position `p` of a box this search proves (float `V̂(p) > c`, so the filter is in recovery
//! mode) and every nominal `u ∈ [−ū, ū]²` (`ū` = [`RecoverySettings::nominal`], default 0:
//! the nominal at rest), the filter takes its **full** step (the sampled-data step accepts it
//! without halving) and `V̂(p') ≤ V̂(p) − δ` with the box's decrease `δ > 0`. Boxes whose
//! value lies at or below `c + η` are *settled* (within `η` of the certified set already).
//! With `v*` the lowest value of any box left undecided, a start with `V̂₀ < v*` stays in
//! proved or settled boxes (`V̂` only falls), so it reaches `{V̂ ≤ c + η}` within
//! `Σᵢ (⌊η/δᵢ⌋ + 1)` steps over the bands `[c + η + iη, c + η + (i+1)η)` up to `V̂₀`, `δᵢ`
//! the smallest decrease proved in band `i`.
//!
//! Why a bound on the nominal: an adversarial nominal that runs along a convex level set can
//! make every accepted step lose exactly as much to the level set's curvature as the
//! barrier's half-space gains (a halving whose step ends on the level set), so no time bound
//! holds for every nominal; the decrease the half-space forces is `α (V − c) Δt`, the
//! curvature's loss `½ κ |∇V| ū² Δt²`, and the first wins near `c + η` only for small `ū`.
//!
//! Method: 2-D branch and bound over boxes of positions, started from the quarters of every
//! free cell. The command enters only through bounds that hold for the whole nominal box:
//! `aᵀũ ≤ α (c − V)` (the barrier's half-space; for `clf-cbf` the maximum of that row with
//! its solver tolerance and of the box descent `−u_max ‖a‖₁`), then the saturation factor
//! `σ ≥ speed / |ũ|`. The change of `V` along the step is bounded by the integral mean value
//! theorem as in the `paper` decrease bound (`search.rs`), here at every prefix of the step,
//! so that the real maximum of `V` on the segment is `V(p)` and the step's checks pass.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::enclose::{FieldBounds, Rect, TAU_EVAL, field_bounds, field_pieces, surely_inside};
use super::geometry::provably_clear;
use super::interval::Interval;
use super::point::make_filter;
use super::{FilterKind, ProveError, ProveSettings};
use crate::field::Field;
use crate::filter::{
    FilterStatus, GridField, Infeasibility, QP_BARRIER_TOL, RECOVERY_SLACK, SQUARE_INFLATION,
    SafetyFilter,
};
use crate::grid::CellKind;

/// Default `η`: the claim is entry into `{V̂ ≤ c + η}` (entry into `{V̂ ≤ c}` itself is only
/// asymptotic under the barrier's rule `∇Vᵀu ≤ α (c − V)`).
pub const RECOVERY_ETA: f64 = 1e-3;

/// Splits allowed below a quarter cell (2-D: 8 splits halve each side 4 times).
pub const RECOVERY_MAX_DEPTH: u32 = 8;

/// The collar's width in cells: undecided boxes within `h / RECOVERY_COLLAR_CELLS` of an
/// unsafe square do not lower [`RecoveryProof::v_star_off_collar`] (the hull clearance test
/// cannot prove a box that touches an unsafe square; boxes at the depth limit are `h/32`).
pub const RECOVERY_COLLAR_CELLS: f64 = 16.0;

/// Extra splits for boxes whose step may meet an unsafe square: at an obstacle's corner the
/// descent can point across the corner, and only boxes smaller than the distance at which
/// `V̂` exceeds `c + η` separate the points that matter from it.
pub const CLEARANCE_EXTRA_DEPTH: u32 = 6;

/// Boxes bounded per cell before the rest of it is left undecided.
const RECOVERY_BOXES_PER_CELL: u64 = 512;

/// At most this many bands of width `η` (so `η ≥ (1 − c)/MAX_BANDS`).
const MAX_BANDS: usize = 100_000;

/// Pieces of the step for the mean-value bound (powers of two, so `1/m` is exact). More
/// pieces (16, 32) proved 0.1 % more of the tabletop at three times the cost.
const T_PIECES: [usize; 1] = [4];

/// What the recovery claim is about.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecoverySettings {
    /// The claim is entry into `{V̂ ≤ c + η}`; in `(0, 1)`, and at least `(1 − c)/100 000`.
    pub eta: f64,
    /// The nominal commands covered: `[−nominal, nominal]²` (m/s, in `[0, u_max]`). 0 (the
    /// default) is the nominal at rest: the filter's own recovery.
    pub nominal: f64,
}

impl Default for RecoverySettings {
    fn default() -> Self {
        RecoverySettings {
            eta: RECOVERY_ETA,
            nominal: 0.0,
        }
    }
}

/// A point where the real filter made no progress at all: it held still (every halving of
/// the step rejected, or the half-space empty) from a position outside the certified set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stuck {
    /// The position (`V̂(p) > c + η`).
    pub p: [f64; 2],
    /// The nominal command.
    pub u: [f64; 2],
    /// `V̂(p)`.
    pub value: f64,
}

/// What the recovery search proved for one phase.
#[derive(Clone, Debug, PartialEq)]
pub struct RecoveryProof {
    /// The level `c`.
    pub level: f64,
    /// The settings.
    pub settings: RecoverySettings,
    /// The control period (s).
    pub dt: f64,
    /// Area of the free cells (world units²).
    pub free_area: f64,
    /// Area with `V̂ ≤ c + η` throughout (certified set and the `η` band above it).
    pub settled_area: f64,
    /// Area proved to decrease.
    pub proved_area: f64,
    /// Area left undecided (depth limit, budget or time).
    pub undecided_area: f64,
    /// Undecided boxes.
    pub undecided_boxes: u64,
    /// Per band `[c + η + iη, c + η + (i+1)η)`: the smallest proved decrease of `V̂` per step
    /// (∞ where no proved box reaches the band).
    pub band_decrease: Vec<f64>,
    /// Every start with `V̂ < v_star` is covered (the lowest value of an undecided box; above
    /// every free value when none is undecided).
    pub v_star: f64,
    /// Like `v_star`, leaving out the undecided boxes within `collar` of an unsafe square:
    /// a start with `V̂ < v_star_off_collar` reaches `{V̂ ≤ c + η}` within the steps of
    /// [`RecoveryProof::steps_from`] **or** comes within `collar` of an unsafe square first.
    pub v_star_off_collar: f64,
    /// The collar's width (m): `h / RECOVERY_COLLAR_CELLS`.
    pub collar: f64,
    /// The largest `V̂` the time bound is stated for: `min(v_star_off_collar, largest V̂
    /// over the proved boxes)`, at least `c + η`.
    pub v_top: f64,
    /// Control steps from `V̂ = v_top` to `{V̂ ≤ c + η}` (the worst covered start).
    pub steps: u64,
    /// The same in seconds (`steps · Δt`).
    pub time: f64,
    /// A point where the real filter held still, if a probe found one.
    pub stuck: Option<Stuck>,
    /// The undecided box that sets `v_star`.
    pub lowest_undecided: Option<Rect>,
    /// Boxes bounded.
    pub examined: u64,
    /// Whether the time limit left boxes undecided.
    pub timed_out: bool,
    /// Wall-clock seconds.
    pub seconds: f64,
}

impl RecoveryProof {
    /// The share of the free area the progress claim covers (settled or proved), in `[0, 1]`.
    pub fn covered(&self) -> f64 {
        if self.free_area > 0.0 {
            ((self.settled_area + self.proved_area) / self.free_area).min(1.0)
        } else {
            1.0
        }
    }

    /// Steps from a start with `V̂ = v0` to `{V̂ ≤ c + η}`: `None` when `v0 ≥ v*` (not
    /// covered), 0 when `v0 ≤ c + η`, else `Σ (⌊η/δᵢ⌋ + 1)` over the bands up to `v0`
    /// (saturating at `u64::MAX`).
    pub fn steps_from(&self, v0: f64) -> Option<u64> {
        (v0 < self.v_star).then(|| self.steps_below(v0))
    }

    /// Like [`RecoveryProof::steps_from`] for the claim with the collar exception: `None`
    /// when `v0 ≥ v_star_off_collar`.
    pub fn steps_from_off_collar(&self, v0: f64) -> Option<u64> {
        (v0 < self.v_star_off_collar).then(|| self.steps_below(v0))
    }

    /// [`RecoveryProof::steps_from`] without the coverage test.
    fn steps_below(&self, v0: f64) -> u64 {
        let eta = self.settings.eta;
        let floor = self.level + eta;
        if v0 <= floor {
            return 0;
        }
        let top = band_of(v0, floor, eta).min(self.band_decrease.len().saturating_sub(1));
        let mut k: u64 = 0;
        for &d in &self.band_decrease[..=top] {
            if d.is_infinite() {
                continue;
            }
            // Every step from a point of the band lowers V̂ by at least d: at most ⌊η/d⌋ + 1
            // steps start in it (one more for the rounding of the quotient).
            let q = (eta / d).floor() + 2.0;
            let q = if q.is_finite() && q < 1.8e19 {
                q as u64
            } else {
                u64::MAX
            };
            k = k.saturating_add(q);
        }
        k
    }

    /// One line in the user's words: what the claim covers and how long it takes.
    pub fn describe(&self) -> String {
        let share = |a: f64| 100.0 * a / self.free_area.max(f64::MIN_POSITIVE);
        let nominal = if self.settings.nominal == 0.0 {
            "with the nominal at rest".to_owned()
        } else {
            format!(
                "for every nominal up to {} m/s per axis",
                self.settings.nominal
            )
        };
        let mut line = format!(
            "recovery ({nominal}): {:.1} % of the free area covered ({:.1} % within η = {} of c, {:.1} % proved to decrease every step); ",
            100.0 * self.covered(),
            share(self.settled_area),
            self.settings.eta,
            share(self.proved_area),
        );
        if self.v_star_off_collar > self.v_star {
            line.push_str(&format!(
                "every start with V < {:.6} reaches V ≤ c + η within {} steps ({:.2} s) unless it comes within {:.2e} m of an unsafe square first (without that exception: every start with V < {:.6}, {} steps)",
                self.v_star_off_collar.min(1.0),
                self.steps,
                self.time,
                self.collar,
                self.v_star.min(1.0),
                self.steps_below(self.v_star),
            ));
        } else {
            line.push_str(&format!(
                "every start with V < {:.6} reaches V ≤ c + η within {} steps ({:.2} s)",
                self.v_star.min(1.0),
                self.steps,
                self.time,
            ));
        }
        if self.undecided_boxes > 0 {
            line.push_str(&format!(
                "; {} boxes undecided ({:.2e} m²){}",
                self.undecided_boxes,
                self.undecided_area,
                if self.timed_out {
                    ", some by the time limit"
                } else {
                    ""
                }
            ));
        }
        if let Some(b) = &self.lowest_undecided {
            line.push_str(&format!(
                "; the lowest undecided box: [{:.6}, {:.6}] × [{:.6}, {:.6}]",
                b.lo[0], b.hi[0], b.lo[1], b.hi[1]
            ));
        }
        if let Some(st) = &self.stuck {
            line.push_str(&format!(
                "; the filter holds still at ({:.6}, {:.6}), V = {:.6}, nominal ({}, {})",
                st.p[0], st.p[1], st.value, st.u[0], st.u[1]
            ));
        }
        line
    }
}

/// Band of `v` above `floor = c + η` (bands of width `η`).
fn band_of(v: f64, floor: f64, eta: f64) -> usize {
    let i = ((v - floor) / eta).floor();
    if i > 0.0 {
        (i as usize).min(MAX_BANDS)
    } else {
        0
    }
}

enum Outcome {
    /// `V̂ ≤ c + η` on the whole box.
    Settled,
    /// Every point's step lowers `V̂` by at least `delta`; `V̂` lies in `[v_lo, v_hi]`.
    Proved {
        delta: f64,
        v_lo: f64,
        v_hi: f64,
    },
    Undecided,
    /// Undecided where `V` is so flat that no sub-box can be proved: the largest decrease a
    /// step could make, `speed · ‖∇V‖ · Δt`, is below the rounding the bounds resolve
    /// (far corridors of a log-space field, where `W` underflows the gradient's bounds).
    Flat,
    /// Undecided because the step's hull may meet an unsafe square or leave the grid: such
    /// boxes (next to obstacle corners) may split [`CLEARANCE_EXTRA_DEPTH`] times more.
    NearUnsafe,
}

struct Ctx<'a> {
    field: &'a Field,
    s: &'a ProveSettings,
    c: f64,
    eta: f64,
    /// Bound of each nominal component.
    nominal: f64,
    /// Width of the collar around the unsafe squares (see [`RecoveryProof::collar`]).
    collar: f64,
    /// `8ε(n + 2 + 2|o|/h)`: the offsets' rounding, in patch units, times two coordinates
    /// and a factor two of room (see [`Ctx::tau`]).
    offset_error: f64,
    stop: &'a AtomicBool,
}

fn mag(x: Interval) -> f64 {
    x.lo.abs().max(x.hi.abs())
}

impl Ctx<'_> {
    /// Bound of `|V̂(x) − V(x)|` (float against real interpolant at the same point), and of
    /// the segment maximum's error, for points of a box whose gradient components are at
    /// most `g` in magnitude: the bilinear evaluation (`TAU_EVAL`) plus the offsets'
    /// rounding times the patch derivative `h g` (at most 1: `W ∈ [0, 1]`).
    fn tau(&self, g: f64) -> f64 {
        TAU_EVAL + self.offset_error * (self.field.grid().cell() * g).min(1.0)
    }

    /// Upper bound of `aᵀũ` (real) over the box's piece `fb`, for the command `ũ` before
    /// the speed bound, a bound of `|ũ|` and an enclosure of `ũ`; `None` where `ũ` cannot
    /// be bounded or the half-space's right-hand side is not negative.
    fn descent(&self, fb: &FieldBounds, u: [Interval; 2]) -> Option<(f64, f64, [Interval; 2])> {
        let st = &self.s.settings;
        let a = fb.gradient;
        let a_max = mag(a[0]).max(mag(a[1]));
        let u_mag = mag(u[0]).max(mag(u[1]));
        // Mirrors `alpha * (level - v)`.
        let b = (Interval::point(st.level()) - fb.value).scale(st.alpha());
        if !(b.is_finite() && a_max.is_finite()) || b.hi >= 0.0 {
            return None;
        }
        match self.s.filter {
            FilterKind::Barrier => {
                // Kept (`viol ≤ 0` in floats) or projected onto `aᵀx = b`; the gradient
                // must be bounded away from 0 (else the half-space may be empty: hold).
                let x = super::enclose::project_enclosure(u, a, b)?;
                let x_mag = mag(x[0]).hypot(mag(x[1])) * (1.0 + 4.0 * f64::EPSILON);
                // Residual of aᵀx − b in floats: a dozen roundings of terms at most
                // ‖a‖(‖u‖ + ‖x‖) + |b|.
                let rho = 64.0 * f64::EPSILON * (2.0 * a_max * (u_mag + x_mag) + mag(b));
                Some((b.hi + rho, x_mag, x))
            }
            FilterKind::ClfCbf => {
                // Every branch returns a point of [−m, m]²: `u` when it meets both rows
                // (`aᵀu ≤ b`), the clamped QP solution once its barrier row is verified
                // (`aᵀx ≤ b + tol · sc (1 + |b|/sc + m)`, `sc = max |aᵢ|`), or the box
                // descent `−m sign a` (`aᵀx = −m ‖a‖₁`).
                let m = st.u_max();
                let sc = a_max;
                let tol = QP_BARRIER_TOL * (sc + mag(b) + sc * m);
                let min_abs = |x: Interval| {
                    if x.lo <= 0.0 && x.hi >= 0.0 {
                        0.0
                    } else {
                        x.lo.abs().min(x.hi.abs())
                    }
                };
                let box_descent = -m * (min_abs(a[0]) + min_abs(a[1]));
                let rho = 64.0 * f64::EPSILON * (4.0 * a_max * m + mag(b));
                let a_up = (b.hi + tol).max(box_descent) + rho;
                // The command lies in [−m, m]² ∩ {aᵀx ≤ a_up}: on an axis whose gradient
                // component has a fixed sign, a_k x_k ≤ a_up + |a_j| m bounds x_k on one side.
                let mut x = [Interval::new(-m, m); 2];
                for k in 0..2 {
                    let j = 1 - k;
                    let n = Interval::point(a_up) + Interval::point(mag(a[j])) * Interval::point(m);
                    if a[k].lo > 0.0 {
                        let lim = (n / a[k]).hi;
                        x[k] = Interval::new(-m, lim.clamp(-m, m));
                    } else if a[k].hi < 0.0 {
                        let lim = (n / a[k]).lo;
                        x[k] = Interval::new(lim.clamp(-m, m), m);
                    }
                }
                let x_mag = mag(x[0]).hypot(mag(x[1])) * (1.0 + 4.0 * f64::EPSILON);
                Some((a_up, x_mag, x))
            }
            _ => None,
        }
    }

    /// Whether, for every `p ∈ P` outside the collar (every unsafe square grown by `e` on
    /// both axes) and every displacement `d ∈ D`, the segment `[p, p + d]` stays farther
    /// than `e` (on one axis) from every unsafe square, and `p + d` outside the collar.
    ///
    /// Per square `Q` near the hull: either the hull is separated from it by more than `e`,
    /// or the step moves away from it: `P` does not reach past `Q` on the far side along an
    /// axis `k` and `D` does not point back (then `x_k` only grows away from `Q` along the
    /// segment), and
    /// every point of `P` outside the collar is already farther than `e` from `Q` along
    /// `k` — because `P`'s range on the other axis lies within `Q`'s, or within that of the
    /// unsafe square of `P`'s own row (column) at `Q`'s column (row), or because the step
    /// moves away from `Q` along the other axis too (the L∞ distance cannot shrink).
    fn clear_of_unsafe(&self, idx: usize, p: &Rect, d: [Interval; 2], hull: &Rect, e: f64) -> bool {
        let field = self.field;
        let g = field.grid();
        let (i0, i1) = super::geometry::cell_range(field, hull.lo[0], hull.hi[0], e, 0);
        let (j0, j1) = super::geometry::cell_range(field, hull.lo[1], hull.hi[1], e, 1);
        if (i1 - i0 + 1).max(0) * (j1 - j0 + 1).max(0) > 1 << 10 {
            return false;
        }
        let nx = g.nx() as i64;
        let kinds = field.kinds();
        let unsafe_at = |i: i64, j: i64| {
            i >= 0
                && j >= 0
                && i < nx
                && j < g.ny() as i64
                && kinds[(j * nx + i) as usize] == CellKind::Unsafe
        };
        let own = g.coords(idx).map(|c| c as i64);
        let lo = [(hull.lo[0] - e).next_down(), (hull.lo[1] - e).next_down()];
        let hi = [(hull.hi[0] + e).next_up(), (hull.hi[1] + e).next_up()];
        // P not below Q's lower side along k and the step not pointing down (or the mirror
        // image): along the segment x_k only grows, so its distance above Q's upper side
        // can only grow. (Points of P inside Q's k-range are in the collar, see below.)
        let away = |q: &Rect, k: usize| {
            (p.lo[k] >= q.lo[k] && d[k].lo >= 0.0) || (p.hi[k] <= q.hi[k] && d[k].hi <= 0.0)
        };
        for j in j0..=j1 {
            for i in i0..=i1 {
                if !unsafe_at(i, j) {
                    continue;
                }
                let q = super::geometry::unsafe_square(field, i, j);
                if (0..2).any(|k| hi[k] < q.lo[k] || lo[k] > q.hi[k]) {
                    continue;
                }
                let ok = (0..2).any(|k| {
                    let o = 1 - k;
                    if !away(&q, k) {
                        return false;
                    }
                    let within = |r: &Rect| p.lo[o] >= r.lo[o] && p.hi[o] <= r.hi[o];
                    let face_square = if k == 0 { (i, own[1]) } else { (own[0], j) };
                    within(&q)
                        || (unsafe_at(face_square.0, face_square.1)
                            && within(&super::geometry::unsafe_square(
                                field,
                                face_square.0,
                                face_square.1,
                            )))
                        || away(&q, o)
                });
                if !ok {
                    return false;
                }
            }
        }
        true
    }

    fn bound(&self, idx: usize, p: &Rect) -> Outcome {
        let st = &self.s.settings;
        let Some(pieces) = field_pieces(self.field, p, true) else {
            return Outcome::Undecided;
        };
        if pieces.iter().all(|fb| fb.value.hi <= self.c + self.eta) {
            return Outcome::Settled;
        }
        if pieces.iter().any(super::enclose::is_outside_piece) {
            return Outcome::Undecided;
        }
        // The claim is about the box's points with V̂ > c + η (the others are settled):
        // each piece's value range is cut to that, which the half-space's right-hand side
        // `α (c − V̂)` then bounds by `−α η` at worst; pieces wholly below drop out. (The
        // gradient hull stays the whole piece's.)
        let floor = self.c + self.eta;
        let pieces: Vec<FieldBounds> = pieces
            .into_iter()
            .filter(|fb| fb.value.hi > floor)
            .map(|fb| FieldBounds {
                value: Interval::new(fb.value.lo.max(floor), fb.value.hi),
                gradient: fb.gradient,
            })
            .collect();
        // No split can prove a box where even the best step's decrease is below the bounds'
        // resolution (gradient bounds over a sub-box are never larger).
        let g_all = pieces
            .iter()
            .map(|fb| mag(fb.gradient[0]).max(mag(fb.gradient[1])))
            .fold(0.0_f64, f64::max);
        let reach_speed = st.speed().min(2.0 * st.u_max() + self.nominal);
        if 4.0 * g_all * reach_speed * st.dt() < RECOVERY_SLACK {
            return Outcome::Flat;
        }
        let m = self.nominal;
        let u = [Interval::new(-m, m); 2];
        let speed = st.speed();
        let dt = Interval::point(st.dt());
        let eps = f64::EPSILON;
        // Per piece: the first-order term (per unit Δt) after the speed bound, and the
        // displacement. `first ≤ σ_lo · A_up < 0` because `A_up < 0` and `σ ≥ σ_lo`.
        let (mut first, mut g_max) = (f64::NEG_INFINITY, 0.0_f64);
        let (mut v_lo, mut v_hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut cmd: Option<[Interval; 2]> = None;
        for fb in &pieces {
            let Some((a_up, xm, x)) = self.descent(fb, u) else {
                return Outcome::Undecided;
            };
            if a_up >= 0.0 {
                return Outcome::Undecided;
            }
            // `saturate` scales by `speed/|x|` lowered by 2e-14 (and a few ulps more at
            // extreme magnitudes): 1e-13 covers both.
            let sigma_lo = if xm <= speed {
                1.0
            } else {
                speed / xm * (1.0 - 1e-13)
            };
            first = first.max(sigma_lo * a_up * (1.0 - 4.0 * eps));
            let x = super::search::saturate_enclosure(x, speed);
            cmd = Some(cmd.map_or(x, |y| [y[0].hull(x[0]), y[1].hull(x[1])]));
            g_max = g_max.max(mag(fb.gradient[0])).max(mag(fb.gradient[1]));
            v_hi = v_hi.max(fb.value.hi);
            v_lo = v_lo.min(fb.value.lo);
        }
        let Some(cmd) = cmd else {
            return Outcome::Undecided;
        };
        let p_max =
            p.lo.iter()
                .chain(&p.hi)
                .fold(0.0_f64, |a, x| a.max(x.abs()));
        let d = [cmd[0] * dt, cmd[1] * dt];
        let d_mag = mag(d[0]).max(mag(d[1]));
        // The realised displacement fl(p + fl(cmd Δt)) − p is within 2 ulps of cmd Δt (and
        // the saturated command of σ x by an ulp per component).
        let slack = 4.0 * eps * (p_max + d_mag) + 2.0 * eps * d_mag;
        // Rounding is monotone, so a displacement of one sign is realised with that sign (or
        // as 0): the slack never moves an end across 0.
        // (The interval product `cmd · Δt` rounds a 0 end outward to ±5e-324; the float
        // product keeps its sign.)
        let widen = |x: Interval, c: Interval| {
            let x = Interval::new(
                if c.lo >= 0.0 { x.lo.max(0.0) } else { x.lo },
                if c.hi <= 0.0 { x.hi.min(0.0) } else { x.hi },
            );
            Interval::new(
                if x.lo >= 0.0 {
                    (x.lo - slack).max(0.0)
                } else {
                    x.lo - slack
                },
                if x.hi <= 0.0 {
                    (x.hi + slack).min(0.0)
                } else {
                    x.hi + slack
                },
            )
        };
        let dr = [widen(d[0], cmd[0]), widen(d[1], cmd[1])];
        // First-order term over the whole step: Δt · aᵀũ_σ plus the displacement rounding.
        let first = (Interval::point(first) * dt).hi + 2.0 * g_max * slack * 2.0;
        if first >= 0.0 {
            return Outcome::Undecided;
        }
        // The step's hull must stay inside the grid and clear of every unsafe square by
        // more than the segment test's inflation (its slab clipping rounds far below it).
        let pi = p.intervals();
        // Every realised successor: `p + d` rounded, which keeps the side of `p` that `d`
        // keeps (rounding is monotone), so a displacement that never points up (down) adds
        // nothing above (below) `P`.
        let reach = |k: usize| {
            let lo = if dr[k].lo >= 0.0 {
                p.lo[k]
            } else {
                (pi[k] + dr[k]).lo.min(p.lo[k])
            };
            let hi = if dr[k].hi <= 0.0 {
                p.hi[k]
            } else {
                (pi[k] + dr[k]).hi.max(p.hi[k])
            };
            (lo, hi)
        };
        let (rx, ry) = (reach(0), reach(1));
        let hull = Rect {
            lo: [rx.0, ry.0],
            hi: [rx.1, ry.1],
        };
        let e = 2.0 * SQUARE_INFLATION * self.field.grid().cell();
        if !(surely_inside(self.field, &hull) && self.clear_of_unsafe(idx, p, dr, &hull, e)) {
            return Outcome::NearUnsafe;
        }
        let tau = self.tau(g_max.max(
            field_bounds(self.field, &hull, true).map_or(f64::INFINITY, |fb| {
                mag(fb.gradient[0]).max(mag(fb.gradient[1]))
            }),
        ));
        // The real V on the segment is at most V(p) (the maximum is its start), so the
        // computed maximum is at most V̂(p) + 2τ: within the recovery ceiling's slack.
        if 2.0 * tau > RECOVERY_SLACK {
            return Outcome::Undecided;
        }
        for &pieces_m in &T_PIECES {
            let Some(prefix) = self.prefix_bounds(p, &hull, &pieces, dr, first, pieces_m) else {
                continue;
            };
            if prefix.iter().any(|&x| x > 0.0) {
                continue;
            }
            // V(p') ≤ V(p) − δ, hence V̂(p') ≤ V̂(p) − (δ − 2τ).
            let delta = -prefix[prefix.len() - 1] - 2.0 * tau;
            if delta <= 0.0 {
                continue;
            }
            return Outcome::Proved { delta, v_lo, v_hi };
        }
        Outcome::Undecided
    }

    /// Upper bounds of `V(p + t d) − V(p)` at `t = j/m`, `j = 1..=m`, for every `p` of the
    /// box and displacement `d ∈ dr`: `t · first + Σ_{k<j} (1/m) sup_k`, with `sup_k` the
    /// bound of `(∇V − a(p))ᵀd` over the piece `P + [k/m, (k+1)/m]·D` (gradient hull there
    /// minus the gradient hull over `P`). Between the knots the bound is linear, so its
    /// maximum over `[0, 1]` is at a knot (or 0 at `t = 0`). `hull` holds every segment.
    fn prefix_bounds(
        &self,
        p: &Rect,
        hull: &Rect,
        pieces: &[FieldBounds],
        dr: [Interval; 2],
        first: f64,
        m: usize,
    ) -> Option<Vec<f64>> {
        let pi = p.intervals();
        let inv = 1.0 / m as f64;
        let mut sum = Interval::point(0.0);
        let mut out = Vec::with_capacity(m);
        for k in 0..m {
            let t = Interval::new(k as f64 * inv, (k + 1) as f64 * inv);
            // Outward rounding of `t · dr` at `t = 0` can push the piece an ulp past `P`
            // (and past the grid's edge); every point of it lies in the hull.
            let piece = Rect::from_intervals([pi[0] + t * dr[0], pi[1] + t * dr[1]]);
            let piece = Rect {
                lo: [piece.lo[0].max(hull.lo[0]), piece.lo[1].max(hull.lo[1])],
                hi: [piece.hi[0].min(hull.hi[0]), piece.hi[1].min(hull.hi[1])],
            };
            let gk = field_bounds(self.field, &piece, true)?;
            let mut sup = Interval::point(0.0);
            for fb in pieces {
                let x = (gk.gradient[0] - fb.gradient[0]) * dr[0]
                    + (gk.gradient[1] - fb.gradient[1]) * dr[1];
                sup = sup.hull(x);
            }
            sum = sum + sup.scale(inv);
            let tj = Interval::point((k + 1) as f64 * inv);
            let bound = tj * Interval::point(first) + sum;
            if !bound.is_finite() {
                return None;
            }
            out.push(bound.hi);
        }
        Some(out)
    }
}

fn area(r: &Rect) -> f64 {
    (r.hi[0] - r.lo[0]) * (r.hi[1] - r.lo[1])
}

#[derive(Default)]
struct CellResult {
    settled: f64,
    proved: f64,
    undecided: f64,
    undecided_boxes: u64,
    /// Smallest decrease per band (∞: none).
    bands: Vec<f64>,
    v_hi: f64,
    v_star: f64,
    v_star_off_collar: f64,
    stuck: Option<Stuck>,
    lowest: Option<Rect>,
    examined: u64,
    late: bool,
}

/// The four quarters of cell `idx` (each inside one interpolation patch), clipped at the
/// grid's upper edges to the floats the field's inside test accepts: the claim is about
/// positions in the grid (no step the filter accepts leaves it).
fn inside_quarters(field: &Field, idx: usize) -> [Rect; 4] {
    let g = field.grid();
    let (lo, mut hi) = g.cell_square(idx);
    for (k, x) in hi.iter_mut().enumerate() {
        // The inside test on axis k alone (as in `surely_inside`).
        let fits = |x: f64| {
            let t =
                (Interval::point(x) - Interval::point(g.origin()[k])) / Interval::point(g.cell());
            t.hi < g.shape()[k] as f64
        };
        let mut guard = 0;
        while guard < 64 && !fits(*x) {
            *x = x.next_down();
            guard += 1;
        }
    }
    let c = g.center(idx);
    [
        Rect {
            lo: lo.into(),
            hi: c.into(),
        },
        Rect {
            lo: [c[0], lo[1]],
            hi: [hi[0], c[1]],
        },
        Rect {
            lo: [lo[0], c[1]],
            hi: [c[0], hi[1]],
        },
        Rect {
            lo: c.into(),
            hi: hi.into(),
        },
    ]
}

fn split(r: &Rect) -> [Rect; 2] {
    let k = usize::from(r.hi[1] - r.lo[1] > r.hi[0] - r.lo[0]);
    let mid = 0.5 * (r.lo[k] + r.hi[k]);
    let (mut a, mut b) = (*r, *r);
    a.hi[k] = mid;
    b.lo[k] = mid;
    [a, b]
}

/// Runs the real filter at the box's centre with the corners and the centre of the nominal
/// box: a position outside the `η` band where every nominal's step is rejected (the filter
/// holds still) is a point the claim cannot cover.
fn probe<'a>(
    ctx: &Ctx<'a>,
    filter: &mut (dyn SafetyFilter<GridField<'a>> + 'a),
    gf: &GridField<'a>,
    p: [f64; 2],
) -> Option<Stuck> {
    use crate::filter::BarrierField;
    let v = gf.value(p.into());
    // (A NaN value is not outside the band either.)
    if v.is_nan() || v <= ctx.c + ctx.eta {
        return None;
    }
    let m = ctx.nominal;
    let held = [[0.0, 0.0], [m, m], [-m, m], [m, -m], [-m, -m]]
        .into_iter()
        .map(|u| (u, filter.filter(gf, p.into(), u.into(), 0.0)))
        .find(|(_, out)| {
            matches!(
                out.status,
                FilterStatus::Infeasible {
                    reason: Infeasibility::StepRejected | Infeasibility::EmptyHalfspace,
                    ..
                }
            ) && out.next == p.into()
        });
    held.map(|(u, _)| Stuck { p, u, value: v })
}

fn search_cell<'a>(
    ctx: &Ctx<'a>,
    filter: &mut (dyn SafetyFilter<GridField<'a>> + 'a),
    gf: &GridField<'a>,
    idx: usize,
) -> CellResult {
    let mut r = CellResult {
        bands: Vec::new(),
        v_hi: f64::NEG_INFINITY,
        v_star: f64::INFINITY,
        v_star_off_collar: f64::INFINITY,
        ..CellResult::default()
    };
    let mut stack: Vec<(Rect, u32)> = inside_quarters(ctx.field, idx)
        .into_iter()
        .map(|q| (q, 0))
        .collect();
    let undecided = |r: &mut CellResult, b: &Rect| {
        r.undecided += area(b);
        r.undecided_boxes += 1;
        let lo = field_bounds(ctx.field, b, false).map_or(f64::NEG_INFINITY, |fb| fb.value.lo);
        let lo = lo.max(ctx.c + ctx.eta);
        if lo < r.v_star {
            r.v_star = lo;
            r.lowest = Some(*b);
        }
        if lo < r.v_star_off_collar && provably_clear(ctx.field, b, ctx.collar) {
            r.v_star_off_collar = lo;
        }
    };
    while let Some((b, depth)) = stack.pop() {
        if ctx.stop.load(Ordering::Relaxed) {
            undecided(&mut r, &b);
            continue;
        }
        let late = super::limits::late(&ctx.s.limits, r.examined);
        if late || r.examined >= RECOVERY_BOXES_PER_CELL {
            r.late |= late;
            undecided(&mut r, &b);
            for (b, _) in stack.drain(..) {
                undecided(&mut r, &b);
            }
            break;
        }
        r.examined += 1;
        match ctx.bound(idx, &b) {
            Outcome::Settled => r.settled += area(&b),
            Outcome::Proved { delta, v_lo, v_hi } => {
                r.proved += area(&b);
                r.v_hi = r.v_hi.max(v_hi);
                let floor = ctx.c + ctx.eta;
                let (i0, i1) = (band_of(v_lo, floor, ctx.eta), band_of(v_hi, floor, ctx.eta));
                if r.bands.len() <= i1 {
                    r.bands.resize(i1 + 1, f64::INFINITY);
                }
                for d in &mut r.bands[i0..=i1] {
                    *d = d.min(delta);
                }
            }
            Outcome::Flat => undecided(&mut r, &b),
            outcome @ (Outcome::Undecided | Outcome::NearUnsafe) => {
                let limit = RECOVERY_MAX_DEPTH
                    + if matches!(outcome, Outcome::NearUnsafe) {
                        CLEARANCE_EXTRA_DEPTH
                    } else {
                        0
                    };
                if depth < limit {
                    stack.extend(split(&b).map(|s| (s, depth + 1)));
                } else {
                    if r.stuck.is_none() {
                        r.stuck = probe(ctx, filter, gf, b.centre());
                    }
                    undecided(&mut r, &b);
                }
            }
        }
    }
    r
}

/// The recovery search for one field (one phase) at the settings' level and Δt.
/// `Ok(None)` for a filter without a recovery mode (`paper`).
pub fn prove_recovery(
    field: &Field,
    s: &ProveSettings,
    rs: &RecoverySettings,
) -> Result<Option<RecoveryProof>, ProveError> {
    if !matches!(s.filter, FilterKind::Barrier | FilterKind::ClfCbf) {
        return Ok(None);
    }
    rs.validate(s.settings.level(), s.settings.u_max())?;
    let start = Instant::now();
    let gf = GridField::new(field);
    make_filter(s.filter, s.settings, &gf)?;
    let g = field.grid();
    let reach = g.origin()[0]
        .abs()
        .max(g.origin()[1].abs())
        .max(g.upper()[0].abs())
        .max(g.upper()[1].abs());
    let n = g.nx().max(g.ny()) as f64;
    let stop = AtomicBool::new(false);
    let ctx = Ctx {
        field,
        s,
        c: s.settings.level(),
        eta: rs.eta,
        nominal: rs.nominal,
        collar: g.cell() / RECOVERY_COLLAR_CELLS,
        offset_error: 8.0 * f64::EPSILON * (n + 4.0 + 2.0 * reach / g.cell()),
        stop: &stop,
    };
    let free: Vec<usize> = (0..g.len())
        .filter(|&i| field.kinds()[i] == CellKind::Free)
        .collect();
    s.limits.cells(free.len());
    let parts: Vec<CellResult> = free
        .par_iter()
        .map_init(
            || make_filter(s.filter, s.settings, &gf).expect("built once above"),
            |filter, &idx| {
                let r = search_cell(&ctx, filter.as_mut(), &gf, idx);
                s.limits.step();
                r
            },
        )
        .collect();
    let cell_area = g.cell() * g.cell();
    let mut out = RecoveryProof {
        level: ctx.c,
        settings: *rs,
        dt: s.settings.dt(),
        free_area: free.len() as f64 * cell_area,
        settled_area: 0.0,
        proved_area: 0.0,
        undecided_area: 0.0,
        undecided_boxes: 0,
        band_decrease: Vec::new(),
        v_star: f64::INFINITY,
        v_star_off_collar: f64::INFINITY,
        collar: ctx.collar,
        v_top: ctx.c + rs.eta,
        steps: 0,
        time: 0.0,
        stuck: None,
        lowest_undecided: None,
        examined: 0,
        timed_out: false,
        seconds: 0.0,
    };
    let mut v_hi = f64::NEG_INFINITY;
    for r in parts {
        out.settled_area += r.settled;
        out.proved_area += r.proved;
        out.undecided_area += r.undecided;
        out.undecided_boxes += r.undecided_boxes;
        if out.band_decrease.len() < r.bands.len() {
            out.band_decrease.resize(r.bands.len(), f64::INFINITY);
        }
        for (d, x) in out.band_decrease.iter_mut().zip(&r.bands) {
            *d = d.min(*x);
        }
        out.v_star_off_collar = out.v_star_off_collar.min(r.v_star_off_collar);
        if r.v_star < out.v_star {
            out.v_star = r.v_star;
            out.lowest_undecided = r.lowest;
        }
        out.examined += r.examined;
        out.timed_out |= r.late;
        v_hi = v_hi.max(r.v_hi);
        if out.stuck.is_none() {
            out.stuck = r.stuck;
        }
    }
    if !out.v_star.is_finite() {
        // Nothing undecided: every free point is covered (V̂ ≤ 1 < v*).
        out.v_star = 1.0_f64.max(v_hi).next_up();
    }
    if !out.v_star_off_collar.is_finite() {
        out.v_star_off_collar = 1.0_f64.max(v_hi).next_up();
    }
    out.v_top = out.v_star_off_collar.min(v_hi).max(ctx.c + rs.eta);
    // The worst covered start has V̂ just below v_top (or at it, when v_top < v*).
    out.steps = out.steps_below(out.v_top);
    out.time = out.steps as f64 * out.dt;
    out.seconds = start.elapsed().as_secs_f64();
    Ok(Some(out))
}

impl RecoverySettings {
    /// `η` in `(0, 1)` and at least `(1 − c)/100 000`; `nominal` in `[0, u_max]`.
    pub fn validate(&self, level: f64, u_max: f64) -> Result<(), ProveError> {
        // Rounded up to 3 significant digits so the message prints a short number.
        let eta_lo = ((1.0 - level) / MAX_BANDS as f64).max(f64::MIN_POSITIVE);
        let eta_lo = format!("{eta_lo:.2e}")
            .parse::<f64>()
            .unwrap_or(eta_lo)
            .max(eta_lo);
        if !(self.eta.is_finite() && self.eta >= eta_lo && self.eta < 1.0) {
            return Err(ProveError::OutOfRange {
                name: "the recovery eta (--recovery-eta; at least (1 - c)/100000)",
                value: self.eta,
                lo: eta_lo,
                hi: 1.0,
            });
        }
        if !(self.nominal.is_finite() && (0.0..=u_max).contains(&self.nominal)) {
            return Err(ProveError::OutOfRange {
                name: "the recovery nominal (--recovery-nominal, m/s; at most u_max)",
                value: self.nominal,
                lo: 0.0,
                hi: u_max,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn proof(bands: Vec<f64>, v_star: f64) -> RecoveryProof {
        RecoveryProof {
            level: 0.9,
            settings: RecoverySettings::default(),
            dt: 0.05,
            free_area: 1.0,
            settled_area: 0.5,
            proved_area: 0.5,
            undecided_area: 0.0,
            undecided_boxes: 0,
            band_decrease: bands,
            v_star,
            v_star_off_collar: v_star,
            collar: 1e-4,
            v_top: 0.9,
            steps: 0,
            time: 0.0,
            stuck: None,
            lowest_undecided: None,
            examined: 0,
            timed_out: false,
            seconds: 0.0,
        }
    }

    #[test]
    fn steps_add_up_over_the_bands_by_hand() {
        // Bands of width 1e-3 above 0.901: decreases 1e-4, ∞ (no proved box), 5e-4.
        let p = proof(vec![1e-4, f64::INFINITY, 5e-4], 0.95);
        assert_eq!(p.steps_from(0.9005), Some(0));
        // Band 0 only: ⌊1e-3/1e-4⌋ + 2 = 12 (10 by the quotient, one for a start inside
        // the band, one for the quotient's rounding).
        assert_eq!(p.steps_from(0.9015), Some(12));
        // Bands 0..=2: 12 + 0 + (2 + 2).
        assert_eq!(p.steps_from(0.9035), Some(16));
        // Above the last band: the last band's count covers it (no box above).
        assert_eq!(p.steps_from(0.94), Some(16));
        // Not covered at or above v*.
        assert_eq!(p.steps_from(0.95), None);
        assert_eq!(p.steps_from(f64::NAN), None);
        // With the collar exception the claim reaches up to its own v* (here 0.96).
        let mut q = p.clone();
        q.v_star_off_collar = 0.96;
        assert_eq!(q.steps_from(0.955), None);
        assert_eq!(q.steps_from_off_collar(0.955), Some(16));
        assert_eq!(q.steps_from_off_collar(0.9015), Some(12));
        assert_eq!(q.steps_from_off_collar(0.96), None);
    }

    /// One unsafe cell at (4, 4) of a 10 × 10 grid of 0.1 cells (square [0.4, 0.5]²), and
    /// a box `P` in the cell to its right, hugging the shared side.
    fn clearance_case(d: [Interval; 2], p: Rect) -> bool {
        use crate::grid::{Grid, Mask};
        use crate::solve::{Direct, LaplaceSolver};
        let g = Grid::new([0.0, 0.0], 0.1, [10, 10]).unwrap();
        let mut m = Mask::filled(g, CellKind::Free);
        m.set_rect(0, 0, 1, 1, CellKind::Goal);
        m.set_rect(4, 4, 5, 5, CellKind::Unsafe);
        let field = Direct::default().solve(&m, None).unwrap().field;
        let s = ProveSettings::new(
            FilterKind::Barrier,
            crate::filter::FilterSettings::builder()
                .level(0.5)
                .build()
                .unwrap(),
        );
        let stop = AtomicBool::new(false);
        let ctx = Ctx {
            field: &field,
            s: &s,
            c: 0.5,
            eta: 1e-3,
            nominal: 0.0,
            collar: 0.1 / RECOVERY_COLLAR_CELLS,
            offset_error: 0.0,
            stop: &stop,
        };
        let pi = p.intervals();
        let hull = Rect::from_intervals([pi[0] + d[0], pi[1] + d[1]]).hull(&p);
        let idx = field
            .grid()
            .cell_of(crate::Point::from(p.centre()))
            .unwrap();
        ctx.clear_of_unsafe(idx, &p, d, &hull, 2e-10)
    }

    #[test]
    fn a_step_is_clear_of_a_wall_it_moves_away_from_and_not_of_one_it_moves_into() {
        let beside = Rect {
            lo: [0.5, 0.42],
            hi: [0.51, 0.45],
        };
        let i = Interval::new;
        // Away along x (any y inside the square's side): clear.
        assert!(clearance_case([i(0.0, 0.01), i(-0.01, 0.01)], beside));
        // Into the wall: not clear.
        assert!(!clearance_case([i(-0.01, 0.0), i(0.0, 0.0)], beside));
        // Sideways along the wall past its corner, with no move away: not clear (the hull
        // touches the square and nothing shows the segment keeps off it).
        assert!(!clearance_case([i(-1e-3, 1e-3), i(0.0, 0.1)], beside));
        // Diagonal beside the corner: away on both axes is clear, away on one axis only
        // (while the other approaches the square's range) is not.
        let corner = Rect {
            lo: [0.5, 0.5],
            hi: [0.51, 0.51],
        };
        assert!(clearance_case([i(0.0, 0.01), i(0.0, 0.01)], corner));
        assert!(!clearance_case([i(0.0, 0.01), i(-0.01, 0.0)], corner));
        // Far from the square: clear whatever the direction.
        let far = Rect {
            lo: [0.8, 0.8],
            hi: [0.81, 0.81],
        };
        assert!(clearance_case([i(-0.01, 0.01), i(-0.01, 0.01)], far));
    }

    #[test]
    fn band_of_clamps() {
        assert_eq!(band_of(0.5, 0.9, 1e-3), 0);
        assert_eq!(band_of(0.9025, 0.9, 1e-3), 2);
        assert_eq!(band_of(1e300, 0.0, 1e-3), MAX_BANDS);
    }

    #[test]
    fn settings_ranges() {
        assert!(RecoverySettings::default().validate(0.9, 0.1).is_ok());
        for (eta, nominal) in [
            (0.0, 0.0),
            (1.0, 0.0),
            (f64::NAN, 0.0),
            (1e-3, 0.2),
            (1e-3, -1.0),
            (1e-9, 0.0),
        ] {
            let rs = RecoverySettings { eta, nominal };
            assert!(rs.validate(0.9, 0.1).is_err(), "{eta} {nominal}");
        }
    }
}
