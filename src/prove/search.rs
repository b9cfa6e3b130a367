//! Branch and bound over boxes of `(p, u)` for one field, parallel over cells.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::enclose::{
    FieldBounds, Rect, TAU_EVAL, field_bounds, field_pieces, project_enclosure, surely_inside,
};
use super::geometry::provably_clear;
use super::interval::Interval;
use super::point::{StepViolation, check_point, make_filter};
use super::{FilterKind, ProveError, ProveSettings};
use crate::field::Field;
use crate::filter::{FilterOutput, GridField, SafetyFilter};

/// Pieces of the step tried in the `paper` decrease bound (see `Ctx::paper_decreases`);
/// powers of two, so `1/m` is exact.
const T_PIECES: [usize; 3] = [1, 4, 32];

/// A box of positions and nominal commands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnknownBox {
    /// Positions.
    pub p: Rect,
    /// Nominal commands.
    pub u: Rect,
    /// Splits below the initial box.
    pub depth: u32,
}

/// Counters and measures of one search. Measures are in world area times the fraction of
/// the command box `[−u_max, u_max]²` (so they add up to the grid's area).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BoxStats {
    /// Boxes bounded.
    pub examined: u64,
    /// Deepest box bounded.
    pub max_depth: u32,
    /// Measure of boxes with no certified point (`V > c` throughout).
    pub vacuous: f64,
    /// Measure proved with every obligation bounded by interval arithmetic.
    pub proved_by_enclosure: f64,
    /// Measure proved with the successor's membership taken from the sampled-data check
    /// (`barrier`, `clf-cbf`; see `docs/PROVE.md`) and the clearance bounded.
    pub proved_by_check: f64,
    /// Measure proved by the sampled-data lemma (`barrier`, `clf-cbf`; every Δt at once,
    /// see [`super::lemma`] and `docs/PROVE.md`): the whole grid less what the collar
    /// search leaves undecided.
    pub proved_by_lemma: f64,
    /// Measure left undecided at the depth limit.
    pub unknown: f64,
}

impl BoxStats {
    fn add(&mut self, o: &BoxStats) {
        self.examined += o.examined;
        self.max_depth = self.max_depth.max(o.max_depth);
        self.vacuous += o.vacuous;
        self.proved_by_enclosure += o.proved_by_enclosure;
        self.proved_by_check += o.proved_by_check;
        self.proved_by_lemma += o.proved_by_lemma;
        self.unknown += o.unknown;
    }
}

/// A concrete violation found by the search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Found {
    /// Position (certified: `V(p) ≤ c`).
    pub p: [f64; 2],
    /// Nominal command.
    pub u: [f64; 2],
    /// The filter's output there.
    pub out: FilterOutput,
    /// How the claim fails.
    pub violation: StepViolation,
}

/// Result of [`prove_field`].
#[derive(Clone, Debug, Default)]
pub struct FieldProof {
    /// Counters and measures.
    pub stats: BoxStats,
    /// The first counterexample found (the search stops there).
    pub counterexample: Option<Found>,
    /// Undecided boxes (at most `keep_unknown` of them).
    pub unknown: Vec<UnknownBox>,
    /// How many boxes were undecided at the depth limit.
    pub unknown_count: u64,
    /// Whether the proof is the sampled-data lemma (boxes are then 2-D collar boxes, with
    /// the whole command box) rather than the 4-D box search.
    pub lemma: bool,
    /// Wall-clock seconds.
    pub seconds: f64,
}

enum Bound {
    Vacuous,
    Proved { by_check: bool },
    Undecided,
}

struct Ctx<'a> {
    field: &'a Field,
    s: &'a ProveSettings,
    c: f64,
    stop: &'a AtomicBool,
}

fn add_rect(p: &Rect, d: [Interval; 2]) -> Rect {
    let pi = p.intervals();
    Rect::from_intervals([pi[0] + d[0], pi[1] + d[1]])
}

fn with_zero(x: Interval) -> Interval {
    Interval::new(x.lo.min(0.0), x.hi.max(0.0))
}

impl Ctx<'_> {
    fn bound(&self, b: &UnknownBox) -> Bound {
        let Some(pieces) = field_pieces(self.field, &b.p, true) else {
            return Bound::Undecided;
        };
        if pieces.iter().all(|fb| fb.value.lo > self.c) {
            return Bound::Vacuous;
        }
        // The command is bounded per interpolation piece, then hulled.
        let mut cmd: Option<[Interval; 2]> = None;
        for fb in pieces.iter().filter(|fb| fb.value.lo <= self.c) {
            let Some(x) = self.command(b, fb) else {
                return Bound::Undecided;
            };
            cmd = Some(cmd.map_or(x, |y| [y[0].hull(x[0]), y[1].hull(x[1])]));
        }
        let Some(cmd) = cmd else {
            return Bound::Undecided;
        };
        let st = &self.s.settings;
        match self.s.filter {
            FilterKind::Paper => {
                // Mirrors `p + cmd * dt`.
                let next = add_rect(&b.p, [cmd[0].scale(st.dt()), cmd[1].scale(st.dt())]);
                let Some(nb) = field_bounds(self.field, &next, false) else {
                    return Bound::Undecided;
                };
                let member = nb.value.hi <= self.c || self.paper_decreases(b, &pieces, cmd, &next);
                if member && provably_clear(self.field, &b.p.hull(&next), self.s.clearance) {
                    Bound::Proved { by_check: false }
                } else {
                    Bound::Undecided
                }
            }
            // A sampled-data filter's successor passed the check (or holds).
            k if k.sampled_data() => self.halvings(&b.p, cmd),
            // `none` is rejected by `validate`; a filter with neither the check nor an
            // enclosure here is never proved by the box search.
            _ => Bound::Undecided,
        }
    }

    /// `V(p') ≤ V(p)` for every certified point of the box, by the integral mean value
    /// theorem on the (Lipschitz, piecewise bilinear) real interpolant:
    /// `V(p + d) − V(p) = a(p)ᵀd + ∫ (∇V(p + t d) − a(p))ᵀd dt`. The `paper` command meets
    /// `a(p)ᵀcmd ≤ −kα V(p)` (kept: by the test; projected: with equality, up to the
    /// rounding `rho`), so the first term is at most `Δt (−kα V_lo + rho)` plus the
    /// rounding of `p + cmd Δt`; the second is bounded by the gradient hull over the
    /// segments' box minus the gradient hull over `P`, times the displacement. Float and
    /// real `V` differ by at most `tau` at each end (evaluation plus the offsets' rounding).
    fn paper_decreases(
        &self,
        b: &UnknownBox,
        pieces: &[FieldBounds],
        cmd: [Interval; 2],
        next: &Rect,
    ) -> bool {
        let st = &self.s.settings;
        let hull = b.p.hull(next);
        if !surely_inside(self.field, &hull) {
            return false;
        }
        let certified: Vec<&FieldBounds> =
            pieces.iter().filter(|fb| fb.value.lo <= self.c).collect();
        let v_lo = certified
            .iter()
            .map(|fb| fb.value.lo)
            .fold(f64::INFINITY, f64::min);
        let mag = |x: Interval| x.lo.abs().max(x.hi.abs());
        let eps = f64::EPSILON;
        let d = [cmd[0].scale(st.dt()), cmd[1].scale(st.dt())];
        let (mut a_max, mut u_max) = (0.0_f64, 0.0_f64);
        for fb in &certified {
            a_max = a_max.max(mag(fb.gradient[0])).max(mag(fb.gradient[1]));
        }
        for x in b.u.intervals().iter().chain(&cmd) {
            u_max = u_max.max(mag(*x));
        }
        let p_max =
            b.p.lo
                .iter()
                .chain(&b.p.hi)
                .fold(0.0_f64, |m, x| m.max(x.abs()));
        let d_max = mag(d[0]).max(mag(d[1]));
        // Residual of aᵀcmd − b in floats: a dozen roundings of terms ≤ ‖a‖‖u‖ + |b|.
        let rho = 64.0 * eps * (2.0 * a_max * u_max + st.k_alpha() * 2.0);
        // The realised displacement fl(p + fl(cmd Δt)) − p is within 2 ulps of cmd Δt.
        let slack = 4.0 * eps * (p_max + d_max);
        let first = (Interval::point(-st.k_alpha()) * Interval::point(v_lo.max(0.0))
            + Interval::point(rho))
            * Interval::point(st.dt())
            + Interval::point(2.0 * a_max * slack);
        let dr = [
            Interval::new(d[0].lo - slack, d[0].hi + slack),
            Interval::new(d[1].lo - slack, d[1].hi + slack),
        ];
        // The integral is split into `m` equal pieces of t, piece k bounded by
        // (1/m) · sup over the box `P + [k/m, (k+1)/m]·D` of (∇V − a(p))ᵀd: the gradient
        // near the start of the step is compared with a(p) over a small box, so the bound
        // keeps the t-weighting of the true integral (one hull over the whole step is
        // about four times looser and fails near curved level sets). `m` runs through
        // `T_PIECES`, cheapest first.
        let pi = b.p.intervals();
        let second = |m: usize| -> Option<Interval> {
            let mut second = Interval::point(0.0);
            for k in 0..m {
                let t = Interval::new(k as f64 / m as f64, (k + 1) as f64 / m as f64);
                let piece = Rect::from_intervals([pi[0] + t * dr[0], pi[1] + t * dr[1]]);
                let gk = field_bounds(self.field, &piece, true)?;
                let mut sup = Interval::point(0.0);
                for fb in &certified {
                    let x = (gk.gradient[0] - fb.gradient[0]) * dr[0]
                        + (gk.gradient[1] - fb.gradient[1]) * dr[1];
                    sup = sup.hull(x);
                }
                // 1/m is a power of two: exact.
                second = second + sup.scale(1.0 / m as f64);
            }
            Some(second)
        };
        let n = self.field.grid().nx().max(self.field.grid().ny()) as f64;
        let tau = TAU_EVAL + 8.0 * eps * (n + 2.0);
        T_PIECES.iter().any(|&m| {
            second(m).is_some_and(|sec| (first + sec + Interval::point(2.0 * tau)).hi <= 0.0)
        })
    }

    /// Enclosure of the command before the sampled-data step, for positions of one piece.
    fn command(&self, b: &UnknownBox, fb: &FieldBounds) -> Option<[Interval; 2]> {
        self.unbounded_command(b, fb)
            .map(|x| saturate_enclosure(x, self.s.settings.speed()))
    }

    /// Enclosure of the command before the speed bound.
    fn unbounded_command(&self, b: &UnknownBox, fb: &FieldBounds) -> Option<[Interval; 2]> {
        let st = &self.s.settings;
        let u = b.u.intervals();
        let a = fb.gradient;
        match self.s.filter {
            // Mirrors `-k_alpha * v`.
            FilterKind::Paper => project_enclosure(u, a, fb.value.scale(-st.k_alpha())),
            // Mirrors `alpha * (level - v)`.
            FilterKind::Barrier => project_enclosure(
                u,
                a,
                (Interval::point(st.level()) - fb.value).scale(st.alpha()),
            )
            .or_else(|| Some(nonexpansive_box(&b.u))),
            FilterKind::ClfCbf => {
                let m = st.u_max();
                // The QP is skipped and `u` returned when it meets both constraints; every
                // other branch returns a point of the velocity box (clamped solution or
                // box descent).
                let dot = a[0] * u[0] + a[1] * u[1];
                let b_bar = (Interval::point(st.level()) - fb.value).scale(st.alpha());
                let b_lyap = fb.value.scale(-st.k_alpha());
                Some(if dot.hi <= b_bar.lo.min(b_lyap.lo) {
                    u
                } else {
                    [Interval::new(-m, m); 2]
                })
            }
            // No enclosure of this kind's command (`none`, or a filter registered without
            // one): its boxes stay undecided. Sampled-data kinds are proved by the lemma
            // (`prove_field`) without any enclosure of the command.
            _ => None,
        }
    }

    /// The sampled-data step applies `cont · 2⁻ᵏ` for the first `k ≤ K` whose step passes
    /// the check, else holds. Every returned successor passed `value(next) ≤ level` (for
    /// certified `p`), so membership is the check's; the clearance is bounded here: from
    /// some `k₀` on, all remaining steps (and holding) are provably clear, and each earlier
    /// `k` is either provably clear or provably rejected (`V(next) > c` for the whole box).
    fn halvings(&self, p: &Rect, cont: [Interval; 2]) -> Bound {
        let st = &self.s.settings;
        let e = self.s.clearance;
        let mut scale = 1.0_f64;
        for k in 0..=st.max_halvings() {
            // Mirrors `(cont · 2⁻ᵏ) · dt`; `scale` is exact.
            let dk = [
                cont[0].scale(scale).scale(st.dt()),
                cont[1].scale(scale).scale(st.dt()),
            ];
            // |float (c·2⁻ʲ)·dt| is non-increasing in j with a fixed sign, so all later
            // displacements and holding lie between 0 and this one.
            let rest = add_rect(p, [with_zero(dk[0]), with_zero(dk[1])]);
            if provably_clear(self.field, &rest, e) {
                let enclosed = k == 0
                    && field_bounds(self.field, &rest, false)
                        .is_some_and(|nb| nb.value.hi <= self.c);
                return Bound::Proved {
                    by_check: !enclosed,
                };
            }
            let next = add_rect(p, dk);
            let clear = provably_clear(self.field, &p.hull(&next), e);
            let rejected = !clear
                && field_bounds(self.field, &next, false).is_some_and(|nb| nb.value.lo > self.c);
            if !(clear || rejected) {
                return Bound::Undecided;
            }
            scale *= 0.5;
        }
        if provably_clear(self.field, p, e) {
            Bound::Proved { by_check: true }
        } else {
            Bound::Undecided
        }
    }
}

/// For certified `p` (float `V(p) ≤ c`) the barrier's right-hand side `α (c − V)` is
/// `≥ 0`, so the half-space holds 0 and the projection is no longer than `u`. The float
/// evaluation adds at most a few dozen ulps of `‖u‖` (each of the ~10 operations is off by
/// `2⁻⁵³` relative, and `k‖a‖ ≤ ‖u‖`); the factor `1 + 1e-12` covers that with room.
/// Used where the gradient may vanish and the closed form cannot be bounded.
fn nonexpansive_box(u: &Rect) -> [Interval; 2] {
    let mx = u.lo[0].abs().max(u.hi[0].abs());
    let my = u.lo[1].abs().max(u.hi[1].abs());
    let r = (mx.hypot(my) * (1.0 + 1e-12)).next_up();
    [Interval::new(-r, r); 2]
}

fn measure(b: &UnknownBox, u_max: f64) -> f64 {
    let area = (b.p.hi[0] - b.p.lo[0]) * (b.p.hi[1] - b.p.lo[1]);
    let side = 2.0 * u_max;
    area * ((b.u.hi[0] - b.u.lo[0]) / side) * ((b.u.hi[1] - b.u.lo[1]) / side)
}

/// Splits along the widest side, measured as displacement of the successor: positions as
/// they are, commands times Δt.
fn split(b: &UnknownBox, dt: f64) -> [UnknownBox; 2] {
    let w = [
        b.p.hi[0] - b.p.lo[0],
        b.p.hi[1] - b.p.lo[1],
        (b.u.hi[0] - b.u.lo[0]) * dt,
        (b.u.hi[1] - b.u.lo[1]) * dt,
    ];
    let mut k = 0;
    for i in 1..4 {
        if w[i] > w[k] {
            k = i;
        }
    }
    let (mut lo, mut hi) = (*b, *b);
    lo.depth += 1;
    hi.depth += 1;
    let (r_lo, r_hi, axis) = if k < 2 {
        (&mut lo.p, &mut hi.p, k)
    } else {
        (&mut lo.u, &mut hi.u, k - 2)
    };
    let mid = 0.5 * (r_lo.lo[axis] + r_lo.hi[axis]);
    r_lo.hi[axis] = mid;
    r_hi.lo[axis] = mid;
    [lo, hi]
}

/// The four quarters of cell `idx` (each inside one interpolation patch), the outer edges
/// of border cells pushed out by a relative 1e-12 so that points the float inside test
/// accepts just beyond the grid's edge are covered too.
pub(super) fn quarters(field: &Field, idx: usize) -> [Rect; 4] {
    let g = field.grid();
    let (lo, hi) = g.cell_square(idx);
    let [i, j] = g.coords(idx);
    let slack = 1e-12
        * (g.cell()
            + g.origin()[0].abs().max(g.origin()[1].abs())
            + g.upper()[0].abs().max(g.upper()[1].abs()));
    let mut lo = lo;
    let mut hi = hi;
    if i == 0 {
        lo[0] -= slack;
    }
    if j == 0 {
        lo[1] -= slack;
    }
    if i + 1 == g.nx() {
        hi[0] += slack;
    }
    if j + 1 == g.ny() {
        hi[1] += slack;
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

/// What one worker's search found: a cell of the box search, or the collar of one unsafe
/// square for the lemma.
pub(super) struct PartResult {
    pub(super) stats: BoxStats,
    pub(super) found: Option<Found>,
    unknown: Vec<UnknownBox>,
    unknown_count: u64,
}

impl PartResult {
    pub(super) fn new() -> PartResult {
        PartResult {
            stats: BoxStats::default(),
            found: None,
            unknown: Vec::new(),
            unknown_count: 0,
        }
    }

    /// Counts `b`, of measure `measure`, as undecided; keeps it while fewer than `keep` are.
    pub(super) fn undecided(&mut self, b: UnknownBox, measure: f64, keep: usize) {
        self.stats.unknown += measure;
        self.unknown_count += 1;
        if self.unknown.len() < keep {
            self.unknown.push(b);
        }
    }
}

/// The parts' proof, merged in order: `add` folds each part's counters into the total, the
/// first `keep` undecided boxes are kept, the first counterexample wins. No time is set.
pub(super) fn merge(
    parts: Vec<PartResult>,
    keep: usize,
    add: impl Fn(&mut BoxStats, &BoxStats),
) -> FieldProof {
    let mut proof = FieldProof::default();
    for r in parts {
        add(&mut proof.stats, &r.stats);
        proof.unknown_count += r.unknown_count;
        for b in r.unknown {
            if proof.unknown.len() < keep {
                proof.unknown.push(b);
            }
        }
        if proof.counterexample.is_none() {
            proof.counterexample = r.found;
        }
    }
    proof
}

fn corners(b: &UnknownBox) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
    (0..16).map(move |m| {
        let pick = |r: &Rect, bit0: usize, bit1: usize| {
            [
                if m & bit0 == 0 { r.lo[0] } else { r.hi[0] },
                if m & bit1 == 0 { r.lo[1] } else { r.hi[1] },
            ]
        };
        (pick(&b.p, 1, 2), pick(&b.u, 4, 8))
    })
}

/// Tries the box's 16 corners, each also pulled into the grid's half-open box: border
/// boxes reach a hair outside (where V = 1), while the largest commands of the paper filter
/// sit exactly at the grid's edge, where ∇V is smallest.
fn probe_corners(
    field: &Field,
    b: &UnknownBox,
    mut try_point: impl FnMut([f64; 2], [f64; 2]) -> Option<Found>,
) -> Option<Found> {
    let g = field.grid();
    let (o, up) = (g.origin(), g.upper());
    let inside = |x: [f64; 2]| {
        [
            x[0].clamp(o[0], up[0].next_down()),
            x[1].clamp(o[1], up[1].next_down()),
        ]
    };
    corners(b)
        .flat_map(|(p, u)| [(p, u), (inside(p), u)])
        .find_map(|(p, u)| try_point(p, u))
}

fn search_cell<'a>(
    ctx: &Ctx<'a>,
    filter: &mut (dyn SafetyFilter<GridField<'a>> + 'a),
    gf: &GridField<'a>,
    idx: usize,
) -> PartResult {
    let s = ctx.s;
    let m = s.settings.u_max();
    let mut r = PartResult::new();
    let u0 = Rect {
        lo: [-m, -m],
        hi: [m, m],
    };
    let mut stack: Vec<UnknownBox> = quarters(ctx.field, idx)
        .into_iter()
        .map(|p| UnknownBox { p, u: u0, depth: 0 })
        .collect();
    let try_point = |filter: &mut (dyn SafetyFilter<GridField<'a>> + 'a), p, u| {
        check_point(filter, gf, p, u, ctx.c, s.clearance).map(|(out, violation)| Found {
            p,
            u,
            out,
            violation,
        })
    };
    while let Some(b) = stack.pop() {
        if ctx.stop.load(Ordering::Relaxed) {
            break;
        }
        let late = super::limits::late(&s.limits, r.stats.examined);
        if late || r.stats.examined >= s.max_boxes_per_cell {
            // Budget or time spent: what is left is undecided (counted, measured, kept),
            // after its corners are tried when only the budget is spent (a violation there
            // is still a counterexample; past the deadline nothing more is tried).
            let left: Vec<UnknownBox> = std::iter::once(b).chain(stack.drain(..)).collect();
            if let Some(f) = left
                .iter()
                .filter(|_| !late)
                .find_map(|b| probe_corners(ctx.field, b, |p, u| try_point(filter, p, u)))
            {
                r.found = Some(f);
                ctx.stop.store(true, Ordering::Relaxed);
                break;
            }
            for b in left {
                r.undecided(b, measure(&b, m), s.keep_unknown);
            }
            break;
        }
        r.stats.examined += 1;
        r.stats.max_depth = r.stats.max_depth.max(b.depth);
        match ctx.bound(&b) {
            Bound::Vacuous => r.stats.vacuous += measure(&b, m),
            Bound::Proved { by_check: false } => r.stats.proved_by_enclosure += measure(&b, m),
            Bound::Proved { by_check: true } => r.stats.proved_by_check += measure(&b, m),
            Bound::Undecided => {
                if let Some(f) = try_point(filter, b.p.centre(), b.u.centre()) {
                    r.found = Some(f);
                    ctx.stop.store(true, Ordering::Relaxed);
                    break;
                }
                if b.depth < s.max_depth {
                    stack.extend(split(&b, s.settings.dt()));
                    continue;
                }
                if let Some(f) = probe_corners(ctx.field, &b, |p, u| try_point(filter, p, u)) {
                    r.found = Some(f);
                    ctx.stop.store(true, Ordering::Relaxed);
                    break;
                }
                r.undecided(b, measure(&b, m), s.keep_unknown);
            }
        }
    }
    r
}

/// Proves (or refutes) the claim on one field: for `barrier` / `clf-cbf` with
/// `use_check_lemma` by the sampled-data lemma ([`super::lemma::prove_by_lemma`], every Δt
/// at once), otherwise by the 4-D box search ([`box_search`]).
pub fn prove_field(field: &Field, s: &ProveSettings) -> Result<FieldProof, ProveError> {
    if s.use_check_lemma && s.filter.sampled_data() {
        super::lemma::prove_by_lemma(field, s)
    } else {
        box_search(field, s)
    }
}

/// The 4-D branch and bound over `(p, u)` boxes. Cells whose square has no certified point
/// are skipped after one bound; the rest are searched in parallel (rayon), one filter per
/// worker. Stops at the first counterexample.
pub fn box_search(field: &Field, s: &ProveSettings) -> Result<FieldProof, ProveError> {
    s.validate()?;
    let start = Instant::now();
    let gf = GridField::new(field);
    // Build once up front so that a filter that refuses the field is an error, not a panic
    // in a worker.
    make_filter(s.filter, s.settings, &gf)?;
    let stop = AtomicBool::new(false);
    s.limits.cells(field.grid().len());
    let ctx = Ctx {
        field,
        s,
        c: s.settings.level(),
        stop: &stop,
    };
    let results: Vec<PartResult> = (0..field.grid().len())
        .into_par_iter()
        .map_init(
            || {
                make_filter(s.filter, s.settings, &gf)
                    .expect("built once above with the same inputs")
            },
            |filter, idx| {
                let r = search_cell(&ctx, filter.as_mut(), &gf, idx);
                s.limits.step();
                r
            },
        )
        .collect();
    let mut proof = merge(results, s.keep_unknown, BoxStats::add);
    proof.seconds = start.elapsed().as_secs_f64();
    Ok(proof)
}

/// Encloses `filter::saturate` over a box of commands: the box itself when no point of it
/// exceeds the speed bound (`saturate` is then the identity); otherwise every saturated
/// command `u · s`, `s ∈ [0, 1]`, lies in the hull of the box and 0, and each of its
/// components is at most `speed` in magnitude.
pub(super) fn saturate_enclosure(x: [Interval; 2], speed: f64) -> [Interval; 2] {
    let mag = |i: Interval| i.lo.abs().max(i.hi.abs());
    // An upper bound of the largest norm over the box, rounded up.
    let norm = mag(x[0]).hypot(mag(x[1])) * (1.0 + 4.0 * f64::EPSILON);
    if norm <= speed {
        return x;
    }
    let zero = Interval::point(0.0);
    [
        x[0].hull(zero).clamp(-speed, speed),
        x[1].hull(zero).clamp(-speed, speed),
    ]
}
