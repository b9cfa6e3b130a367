//! The independent trajectory checker: does a sequence of positions (ours or a robot's)
//! enter an unsafe cell, by a sample point or by the segment between two samples, while
//! that cell is unsafe under the specification?
//!
//! This is the ground truth the filters are judged by, so it shares no geometry code with
//! them: unsafe cells come from the specification's own windows (no lookahead), and the
//! segment test is a slab clip written here.

use serde::{Deserialize, Serialize};

use crate::compile::{ConstraintKind, PhaseKey, Schedule};
use crate::grid::{CellKind, Grid, Mask};

/// What a trajectory did wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ViolationKind {
    /// A sample point lies in an unsafe cell's closed square (or outside the workspace).
    PointInUnsafe,
    /// The segment between two consecutive samples meets an unsafe cell's closed square
    /// (or leaves the workspace).
    SegmentMeetsUnsafe,
    /// The segment comes closer to an active keep-out box of the specification (or to the
    /// boundary of an active keep-in box) than the robot's clearance: the body, or an arm
    /// within the tracking bound of the commanded reference, would meet the region.
    BodyMeetsRegion,
}

impl ViolationKind {
    /// In words: `a sample point in an unsafe square`, `the step's segment meets an unsafe
    /// square`, `the body comes within its clearance of a region`.
    pub fn describe(self) -> &'static str {
        match self {
            ViolationKind::PointInUnsafe => "a sample point in an unsafe square",
            ViolationKind::SegmentMeetsUnsafe => "the step's segment meets an unsafe square",
            ViolationKind::BodyMeetsRegion => "the body comes within its clearance of a region",
        }
    }
}

/// One violation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Violation {
    /// Index of the sample (for a segment: of its first end).
    pub step: usize,
    /// Time of that sample.
    pub t: f64,
    /// Point or segment.
    pub kind: ViolationKind,
    /// The sample point (segment start).
    pub p: [f64; 2],
    /// The segment end (equal to `p` for a point violation).
    pub q: [f64; 2],
    /// The unsafe cell met (`None`: outside the workspace, or a body violation).
    pub cell: Option<usize>,
    /// For [`ViolationKind::BodyMeetsRegion`]: the constraint (index in the compiled
    /// specification) whose box the body meets.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<usize>,
    /// For [`ViolationKind::BodyMeetsRegion`]: the segment's distance to that box (to the
    /// outside of a keep-in box).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance: Option<f64>,
}

/// Checks trajectories against the specification's unsafe cells over time.
#[derive(Debug)]
pub struct TrajectoryChecker {
    spec_schedule: Schedule,
    grid: Grid,
    masks: Vec<KeyMask>,
    /// The robot's clearance (footprint plus tracking bound); 0: a point, no body check.
    body: f64,
    /// Per constraint, the time its goal released it (the left side of a `U` once the
    /// right side is reached); `None`: never released, active over its whole window.
    releases: Vec<Option<f64>>,
}

/// Tolerance of the body judge (m): a segment counts as meeting a region when its computed
/// distance is below the clearance by more than this, so that rounding in the distance
/// (a few ulps of coordinates of order 1) never flags a segment the filter kept exactly at
/// the clearance, and an intrusion of any physical size is still caught.
pub const BODY_TOLERANCE: f64 = 1e-9;

/// The unsafe cells of one key, with their rectangles ([`unsafe_rects`]) listed once for
/// [`TrajectoryChecker::distance`], which is asked at every sample.
#[derive(Debug)]
struct KeyMask {
    key: PhaseKey,
    mask: Mask,
    unsafe_rects: Vec<([f64; 2], [f64; 2])>,
}

impl TrajectoryChecker {
    /// A checker for `schedule`'s constraints on `grid`. The lookahead is dropped: a cell is
    /// unsafe exactly while the specification forbids it.
    pub fn new(schedule: &Schedule, grid: &Grid) -> TrajectoryChecker {
        TrajectoryChecker {
            spec_schedule: Schedule::new(schedule.spec.clone(), 0.0),
            grid: grid.clone(),
            masks: Vec::new(),
            body: 0.0,
            releases: vec![None; schedule.spec.constraints.len()],
        }
    }

    /// A checker of the cells the *filter* sees: the schedule's windows with their lookahead.
    /// Used to tell an entry from an engulfment (a region appearing in the field over the
    /// point).
    pub fn with_lookahead(schedule: &Schedule, grid: &Grid) -> TrajectoryChecker {
        TrajectoryChecker {
            spec_schedule: schedule.clone(),
            grid: grid.clone(),
            masks: Vec::new(),
            body: 0.0,
            releases: vec![None; schedule.spec.constraints.len()],
        }
    }

    /// Also judges the robot's body: every segment must keep more than `clearance` metres
    /// (the footprint radius plus the tracking bound) from every keep-out box active under
    /// the specification at its start or end time, and from the outside of every active
    /// keep-in box. The distances are exact Euclidean distances to the boxes of the
    /// formula's text (no cells, no lookahead), computed here, so this judge shares no code
    /// with compilation. `clearance = 0` (a point) adds nothing to the cell check.
    pub fn with_body(mut self, clearance: f64) -> TrajectoryChecker {
        self.body = clearance;
        self
    }

    /// Releases the constraints of each `φ U[a,b] ψ` at the time its goal ψ was reached
    /// (`reached[g]`, as the loop recorded it): a sample counts against such a constraint
    /// up to that time, a segment when it starts before it. Without it (and for goals not
    /// reached) the constraint is judged over its whole window, which is stronger than the
    /// formula: never an entry missed.
    pub fn with_goal_times(mut self, reached: &[Option<f64>]) -> TrajectoryChecker {
        for (r, c) in self
            .releases
            .iter_mut()
            .zip(&self.spec_schedule.spec.constraints)
        {
            *r = c
                .released_by
                .and_then(|g| reached.get(g).copied().flatten());
        }
        self
    }

    /// Whether constraint `k` is released for a sample at `t` (`segment`: for a segment
    /// that starts at `t`).
    fn released(&self, k: usize, t: f64, segment: bool) -> bool {
        self.releases[k].is_some_and(|r| if segment { r <= t } else { r < t })
    }

    /// Whether `p` lies in a closed square that is unsafe at `t`, or outside the workspace.
    pub fn point_unsafe(&mut self, t: f64, p: [f64; 2]) -> bool {
        self.point_hit(t, p).is_some()
    }

    /// The unsafe cells at time `t`, for a sample (`release = (t, false)`) or a segment
    /// starting at `release.0` (`(t₀, true)`): goal-independent but for the released
    /// constraints ([`TrajectoryChecker::with_goal_times`]).
    fn mask_at(&mut self, t: f64, release: (f64, bool)) -> &Mask {
        &self.key_mask_at(t, release).mask
    }

    fn key_mask_at(&mut self, t: f64, (rt, segment): (f64, bool)) -> &KeyMask {
        let mut key = self.spec_schedule.key_at(t, 0);
        for k in 0..key.active.len() {
            if self.released(k, rt, segment) {
                key.active[k] = false;
            }
        }
        if let Some(k) = self.masks.iter().position(|m| m.key == key) {
            return &self.masks[k];
        }
        let (mask, _) = self.spec_schedule.mask_unchecked(&self.grid, &key);
        let unsafe_rects = unsafe_rects(&mask);
        self.masks.push(KeyMask {
            key,
            mask,
            unsafe_rects,
        });
        self.masks.last().expect("just pushed")
    }

    /// Distance from `p` to the nearest square that is unsafe at `t` (0 inside one; the
    /// workspace border counts as unsafe).
    pub fn distance(&mut self, t: f64, p: [f64; 2]) -> f64 {
        let m = self.key_mask_at(t, (t, false));
        distance_to_squares(m.mask.grid(), m.unsafe_rects.iter().copied(), p)
    }

    /// All violations of the trajectory `(t_k, p_k)`. A segment `p_k → p_{k+1}` is checked
    /// against the cells unsafe at `t_k` and at `t_{k+1}` (an obstacle that appears during
    /// the step counts), a point `p_k` against the cells unsafe at `t_k`.
    pub fn check(&mut self, times: &[f64], points: &[[f64; 2]]) -> Vec<Violation> {
        let mut out = Vec::new();
        for k in 0..points.len().min(times.len()) {
            let (t, p) = (times[k], points[k]);
            if let Some(cell) = self.point_hit(t, p) {
                out.push(Violation {
                    step: k,
                    t,
                    kind: ViolationKind::PointInUnsafe,
                    p,
                    q: p,
                    cell,
                    region: None,
                    distance: None,
                });
            }
            if k + 1 < points.len().min(times.len()) {
                let q = points[k + 1];
                let hit = self
                    .segment_hit(t, p, q, (t, true))
                    .or_else(|| self.segment_hit(times[k + 1], p, q, (t, true)));
                if let Some(cell) = hit {
                    out.push(Violation {
                        step: k,
                        t,
                        kind: ViolationKind::SegmentMeetsUnsafe,
                        p,
                        q,
                        cell,
                        region: None,
                        distance: None,
                    });
                }
                if self.body > 0.0
                    && let Some((region, distance)) = self.body_hit(times[k], times[k + 1], p, q)
                {
                    out.push(Violation {
                        step: k,
                        t,
                        kind: ViolationKind::BodyMeetsRegion,
                        p,
                        q,
                        cell: None,
                        region: Some(region),
                        distance: Some(distance),
                    });
                }
            }
        }
        out
    }

    /// The body of a measured robot: the closed disc of `radius` around every sample and
    /// every segment between consecutive samples against the specification's own boxes
    /// (exact Euclidean distances, no cells), active at either end of the segment. An entry
    /// wherever the disc meets an active keep-out box (distance ≤ `radius`) or reaches
    /// outside an active keep-in box. This is the claim of the body theorem of
    /// docs/FILTERS.md ("The robot") about the arm; [`TrajectoryChecker::check`] judges the
    /// cells, which round every box outward by up to one cell.
    pub fn body_entries(&self, times: &[f64], points: &[[f64; 2]], radius: f64) -> Vec<Violation> {
        let n = points.len().min(times.len());
        let mut out = Vec::new();
        for k in 0..n {
            let (p, t0) = (points[k], times[k]);
            let (q, t1) = if k + 1 < n {
                (points[k + 1], times[k + 1])
            } else if n == 1 {
                (p, t0)
            } else {
                continue;
            };
            for (i, c) in self.spec_schedule.spec.constraints.iter().enumerate() {
                let [a, b] = c.interval;
                let active = |t: f64| a <= t && t <= b;
                if !(active(t0) || active(t1)) || self.released(i, t0, n > 1) {
                    continue;
                }
                let (lo, hi) = raw_box(&c.region);
                let inside = |x: [f64; 2]| (0..2).all(|j| lo[j] <= x[j] && x[j] <= hi[j]);
                let hit = match c.kind {
                    ConstraintKind::KeepOut => {
                        let d = segment_box_distance(p, q, lo, hi);
                        (d <= radius).then_some(d)
                    }
                    ConstraintKind::KeepIn => {
                        let d = inner_distance(p, lo, hi).min(inner_distance(q, lo, hi));
                        (!inside(p) || !inside(q) || d < radius).then_some(d)
                    }
                };
                if let Some(d) = hit {
                    out.push(Violation {
                        step: k,
                        t: t0,
                        kind: ViolationKind::BodyMeetsRegion,
                        p,
                        q,
                        cell: None,
                        region: Some(i),
                        distance: Some(d),
                    });
                    break;
                }
            }
        }
        out
    }

    /// The first constraint active at `t0` or `t1` whose box the segment `[p, q]` comes
    /// within the body clearance of, with the distance.
    fn body_hit(&self, t0: f64, t1: f64, p: [f64; 2], q: [f64; 2]) -> Option<(usize, f64)> {
        let limit = self.body - BODY_TOLERANCE;
        for (k, c) in self.spec_schedule.spec.constraints.iter().enumerate() {
            let [a, b] = c.interval;
            let active = |t: f64| a <= t && t <= b;
            if !(active(t0) || active(t1)) || self.released(k, t0, true) {
                continue;
            }
            let (lo, hi) = raw_box(&c.region);
            let d = match c.kind {
                ConstraintKind::KeepOut => segment_box_distance(p, q, lo, hi),
                // Inside a box the distance to its outside is concave along a segment, so
                // the ends are the closest points.
                ConstraintKind::KeepIn => inner_distance(p, lo, hi).min(inner_distance(q, lo, hi)),
            };
            if d < limit {
                return Some((k, d));
            }
        }
        None
    }

    /// `Some(cell)` if `p` is in an unsafe cell's closed square at `t` (`Some(None)` outside
    /// the workspace or for a non-finite point).
    fn point_hit(&mut self, t: f64, p: [f64; 2]) -> Option<Option<usize>> {
        self.segment_hit(t, p, p, (t, false))
    }

    fn segment_hit(
        &mut self,
        t: f64,
        p: [f64; 2],
        q: [f64; 2],
        release: (f64, bool),
    ) -> Option<Option<usize>> {
        let grid = self.grid.clone();
        let (lo, hi) = (grid.origin(), grid.upper());
        let inside = |a: [f64; 2]| (0..2).all(|k| a[k] >= lo[k] && a[k] <= hi[k]);
        if !(inside(p) && inside(q)) {
            return Some(None);
        }
        let mask = self.mask_at(t, release);
        let h = grid.cell();
        let [nx, ny] = grid.shape();
        // Candidate cells: the index box of the segment's bounding box, one cell wider.
        let idx = |v: f64, o: f64, n: usize| -> (usize, usize) {
            let f = ((v - o) / h).floor();
            let a = (f - 1.0).max(0.0) as usize;
            let b = ((f + 1.0).max(0.0) as usize).min(n - 1);
            (a.min(n - 1), b)
        };
        let (i0, _) = idx(p[0].min(q[0]), lo[0], nx);
        let (_, i1) = idx(p[0].max(q[0]), lo[0], nx);
        let (j0, _) = idx(p[1].min(q[1]), lo[1], ny);
        let (_, j1) = idx(p[1].max(q[1]), lo[1], ny);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let c = j * nx + i;
                if mask.kind(c) != CellKind::Unsafe {
                    continue;
                }
                let (a, b) = grid.cell_square(c);
                if clip(p, q, a.into(), b.into()) {
                    return Some(Some(c));
                }
            }
        }
        None
    }
}

/// The closed box of a region's axis ranges: open ends taken as closed and `!=` lines
/// ignored, a superset of the region, so the body judge errs toward a violation.
fn raw_box(r: &crate::compile::Region) -> ([f64; 2], [f64; 2]) {
    (
        [r.axes[0].lo.value, r.axes[1].lo.value],
        [r.axes[0].hi.value, r.axes[1].hi.value],
    )
}

/// Euclidean distance from `p` to the closed box `[lo, hi]` (bounds may be infinite).
fn point_box_distance(p: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    let dx = (lo[0] - p[0]).max(p[0] - hi[0]).max(0.0);
    let dy = (lo[1] - p[1]).max(p[1] - hi[1]).max(0.0);
    dx.hypot(dy)
}

/// Euclidean distance from the closed segment `[p, q]` to the closed box `[lo, hi]`: 0 when
/// they meet; otherwise the minimum is attained at an end of the segment or at a corner
/// of the box (both are convex polygons), so it is the least of the ends' distances to the
/// box and the finite corners' distances to the segment.
fn segment_box_distance(p: [f64; 2], q: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    if clip(p, q, lo, hi) {
        return 0.0;
    }
    let mut d = point_box_distance(p, lo, hi).min(point_box_distance(q, lo, hi));
    for c in [
        [lo[0], lo[1]],
        [hi[0], lo[1]],
        [lo[0], hi[1]],
        [hi[0], hi[1]],
    ] {
        if c[0].is_finite() && c[1].is_finite() {
            d = d.min(point_segment_distance(c, p, q));
        }
    }
    d
}

/// Euclidean distance from `c` to the closed segment `[p, q]`.
fn point_segment_distance(c: [f64; 2], p: [f64; 2], q: [f64; 2]) -> f64 {
    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((c[0] - p[0]) * dx + (c[1] - p[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (x, y) = (p[0] + t * dx, p[1] + t * dy);
    (c[0] - x).hypot(c[1] - y)
}

/// How far `p` is inside the box `[lo, hi]`: the distance to its outside (0 outside).
fn inner_distance(p: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    (p[0] - lo[0])
        .min(hi[0] - p[0])
        .min(p[1] - lo[1])
        .min(hi[1] - p[1])
        .max(0.0)
}

/// Whether the closed segment `[p, q]` meets the closed box `[lo, hi]` (Liang–Barsky).
fn clip(p: [f64; 2], q: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let d = q[k] - p[k];
        if d == 0.0 {
            if p[k] < lo[k] || p[k] > hi[k] {
                return false;
            }
            continue;
        }
        let (mut a, mut b) = ((lo[k] - p[k]) / d, (hi[k] - p[k]) / d);
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        t0 = t0.max(a);
        t1 = t1.min(b);
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Distance from `p` to the nearest unsafe cell square of `mask` (0 inside one; the
/// workspace border counts as unsafe). Over the rectangles of its unsafe cells ([`unsafe_rects`]), as the checker.
pub fn distance_to_unsafe(mask: &Mask, p: [f64; 2]) -> f64 {
    distance_to_squares(mask.grid(), unsafe_rects(mask).into_iter(), p)
}

/// The unsafe cells of `mask` as few closed rectangles `(lo, hi)`: the runs of unsafe cells
/// of each row, a run merged with the one below it when both span the same columns (a
/// keep-out box is one rectangle, not hundreds of squares).
///
/// The distance to a rectangle is the least distance to its squares, bit for bit: their
/// corners are the same floats (`cell_square` puts `origin + (i + 1) h` at both sides of a
/// shared edge), so the rectangle's per-axis gaps are the least of its squares' gaps, every
/// square of a row sharing the row's `dy` and every square of a column its `dx`, and a
/// correctly rounded `hypot` is non-decreasing in each argument (the property
/// `distance_equals_the_unpruned_minimum` checks it against every square).
fn unsafe_rects(mask: &Mask) -> Vec<([f64; 2], [f64; 2])> {
    let g = mask.grid();
    let (nx, ny) = (g.nx(), g.ny());
    let unsafe_at = |i: usize, j: usize| {
        g.index2(i, j)
            .is_some_and(|c| mask.kind(c) == CellKind::Unsafe)
    };
    // (first column, last column, index in `rects`) of the runs of the row below.
    let mut below: Vec<(usize, usize, usize)> = Vec::new();
    let mut rects: Vec<([f64; 2], [f64; 2])> = Vec::new();
    for j in 0..ny {
        let mut row = Vec::new();
        let mut i = 0;
        while i < nx {
            if !unsafe_at(i, j) {
                i += 1;
                continue;
            }
            let i0 = i;
            while i + 1 < nx && unsafe_at(i + 1, j) {
                i += 1;
            }
            let (lo, _) = g.cell_square(g.index2(i0, j).expect("inside"));
            let (_, hi) = g.cell_square(g.index2(i, j).expect("inside"));
            match below.iter().find(|&&(a, b, _)| (a, b) == (i0, i)) {
                Some(&(_, _, r)) => {
                    rects[r].1[1] = hi[1];
                    row.push((i0, i, r));
                }
                None => {
                    rects.push((lo.into(), hi.into()));
                    row.push((i0, i, rects.len() - 1));
                }
            }
            i += 1;
        }
        below = row;
    }
    rects
}

/// Distance from `p` to the nearest of `squares` or to the border of `g`'s workspace.
///
/// Two passes, so that `hypot` runs for the few squares that can be nearest: the first
/// finds `m`, the least larger per-axis gap `max(dx, dy)` of any square; the nearest square
/// is within `hypot ≤ √2 m (1 + ε)` (a correctly rounded-within-2-ulp `hypot`), so a square
/// whose gap exceeds `t = √2 m (1 + 8ε)` has `hypot ≥ gap (1 − 2ε) > t (1 − 2ε)`, above the
/// minimum: skipping it leaves the minimum bit for bit (the same floats, minimised in any
/// order).
fn distance_to_squares(
    g: &Grid,
    squares: impl Iterator<Item = ([f64; 2], [f64; 2])> + Clone,
    p: [f64; 2],
) -> f64 {
    let (lo, hi) = (g.origin(), g.upper());
    let border = (p[0] - lo[0])
        .min(hi[0] - p[0])
        .min(p[1] - lo[1])
        .min(hi[1] - p[1])
        .max(0.0);
    let gaps = |(a, b): ([f64; 2], [f64; 2])| {
        let dx = (a[0] - p[0]).max(0.0).max(p[0] - b[0]);
        let dy = (a[1] - p[1]).max(0.0).max(p[1] - b[1]);
        (dx, dy)
    };
    let m = squares
        .clone()
        .map(|sq| {
            let (dx, dy) = gaps(sq);
            dx.max(dy)
        })
        .fold(f64::INFINITY, f64::min);
    let slack = 1.0 + 4.0 * f64::EPSILON;
    let mut d = border;
    if m > d * slack {
        // No square can come nearer than the border.
        return d;
    }
    let t = std::f64::consts::SQRT_2 * m * (1.0 + 8.0 * f64::EPSILON);
    for sq in squares {
        let (dx, dy) = gaps(sq);
        if dx.max(dy) > t.min(d * slack) {
            continue;
        }
        d = d.min(dx.hypot(dy));
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The plain minimum over every unsafe cell and the border, no square skipped.
    fn brute_distance(mask: &Mask, p: [f64; 2]) -> f64 {
        let g = mask.grid();
        let (lo, hi) = (g.origin(), g.upper());
        let border = (p[0] - lo[0])
            .min(hi[0] - p[0])
            .min(p[1] - lo[1])
            .min(hi[1] - p[1])
            .max(0.0);
        (0..g.len())
            .filter(|&c| mask.kind(c) == CellKind::Unsafe)
            .map(|c| {
                let (a, b) = g.cell_square(c);
                let dx = (a[0] - p[0]).max(0.0).max(p[0] - b[0]);
                let dy = (a[1] - p[1]).max(0.0).max(p[1] - b[1]);
                dx.hypot(dy)
            })
            .fold(border, f64::min)
    }

    proptest! {
        /// Skipping the far squares' hypot changes no bit of the distance.
        #[test]
        fn distance_equals_the_unpruned_minimum(
            unsafe_cells in proptest::collection::vec(any::<bool>(), 48),
            p in (-1.0..9.0f64, -1.0..7.0f64),
            cell in prop_oneof![Just(1.0), 0.01..3.0f64],
        ) {
            let grid = Grid::new([0.5, -0.25], cell, [8, 6]).unwrap();
            let kinds = unsafe_cells
                .iter()
                .map(|&u| if u { CellKind::Unsafe } else { CellKind::Free })
                .collect();
            let mask = Mask::new(grid, kinds).unwrap();
            let p = [p.0, p.1];
            prop_assert_eq!(
                distance_to_unsafe(&mask, p).to_bits(),
                brute_distance(&mask, p).to_bits()
            );
        }
    }

    proptest! {
        /// Keep-out boxes (rectangles of unsafe cells, overlapping at will) on a grid of
        /// arbitrary origin and cell: the rectangles give the squares' minimum bit for bit.
        #[test]
        fn box_masks_give_the_squares_minimum(
            boxes in proptest::collection::vec((0usize..30, 0usize..20, 1usize..12, 1usize..9), 0..5),
            points in proptest::collection::vec((-0.1..1.1f64, -0.1..1.1f64), 1..20),
            origin in (-3.0..3.0f64, -3.0..3.0f64),
            cell in 0.001..0.7f64,
        ) {
            let grid = Grid::new([origin.0, origin.1], cell, [30, 20]).unwrap();
            let mut mask = Mask::filled(grid.clone(), CellKind::Free);
            for (i, j, w, h) in boxes {
                for jj in j..(j + h).min(20) {
                    for ii in i..(i + w).min(30) {
                        mask.set(grid.index2(ii, jj).unwrap(), CellKind::Unsafe).unwrap();
                    }
                }
            }
            let (lo, hi) = (grid.origin(), grid.upper());
            for (u, v) in points {
                let p = [lo[0] + u * (hi[0] - lo[0]), lo[1] + v * (hi[1] - lo[1])];
                prop_assert_eq!(
                    distance_to_unsafe(&mask, p).to_bits(),
                    brute_distance(&mask, p).to_bits(),
                    "p = {:?}", p
                );
            }
        }
    }

    /// The distance from a segment to a box, by dense sampling of the segment (each sample's
    /// distance to the box in closed form).
    fn sampled_distance(p: [f64; 2], q: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
        (0..=20_000)
            .map(|k| {
                let t = f64::from(k) / 20_000.0;
                point_box_distance([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])], lo, hi)
            })
            .fold(f64::INFINITY, f64::min)
    }

    proptest! {
        /// The closed-form segment–box distance is the sampled minimum (from above, within
        /// the sampling step) and never above it.
        #[test]
        fn segment_box_distance_matches_sampling(
            p in (-3.0..3.0f64, -3.0..3.0f64),
            q in (-3.0..3.0f64, -3.0..3.0f64),
            lo in (-1.0..1.0f64, -1.0..1.0f64),
            size in (0.01..1.0f64, 0.01..1.0f64),
            half_plane in any::<bool>(),
        ) {
            let (p, q) = ([p.0, p.1], [q.0, q.1]);
            let lo = [if half_plane { f64::NEG_INFINITY } else { lo.0 }, lo.1];
            let hi = [lo[0].max(-1.0) + size.0, lo[1] + size.1];
            let d = segment_box_distance(p, q, lo, hi);
            let s = sampled_distance(p, q, lo, hi);
            let step = (q[0] - p[0]).hypot(q[1] - p[1]) / 20_000.0;
            prop_assert!(d <= s + 1e-12, "closed form {d} above sampled {s}");
            prop_assert!(d >= s - step - 1e-12, "closed form {d} below sampled {s} by more than a step");
        }
    }

    #[test]
    fn body_judge_cases() {
        let (lo, hi) = ([0.0, 0.0], [1.0, 1.0]);
        // Passing the corner at distance sqrt(2)/2 · 0.2.
        let d = segment_box_distance([1.2, 1.0], [1.0, 1.2], lo, hi);
        assert!((d - 0.2 / 2f64.sqrt()).abs() < 1e-15, "{d}");
        // Along an edge at 0.05, touching, crossing.
        assert!((segment_box_distance([-0.05, -1.0], [-0.05, 2.0], lo, hi) - 0.05).abs() < 1e-15);
        assert_eq!(segment_box_distance([-1.0, 0.0], [0.0, 0.0], lo, hi), 0.0);
        assert_eq!(segment_box_distance([-1.0, 0.5], [2.0, 0.5], lo, hi), 0.0);
        // Keep-in: the ends decide.
        assert!((inner_distance([0.5, 0.9], lo, hi) - 0.1).abs() < 1e-15);
        assert_eq!(inner_distance([1.5, 0.5], lo, hi), 0.0);
    }

    /// A checker on the unit square in 8 × 8 cells of 1/8 (every corner exact in binary),
    /// with `obstacle` kept out over [0, 10].
    fn unit_checker(obstacle: &str) -> (TrajectoryChecker, Grid) {
        let formula =
            format!("F[0,10](x >= 0.875 & x <= 1 & y >= 0.875 & y <= 1) & G[0,10] !({obstacle})");
        let spec = crate::compile::compile_formula(&crate::stl::parse(&formula).unwrap()).unwrap();
        let grid = Grid::new([0.0, 0.0], 0.125, [8, 8]).unwrap();
        (
            TrajectoryChecker::new(&Schedule::new(spec, 0.0), &grid),
            grid,
        )
    }

    /// Kinds, steps and cells of the violations, for comparison with a hand-made list.
    fn found(v: &[Violation]) -> Vec<(usize, ViolationKind, Option<usize>)> {
        v.iter().map(|v| (v.step, v.kind, v.cell)).collect()
    }

    /// A box inside cell (4, 4), the square [0.5, 0.625]²: that cell alone is unsafe.
    const ONE_CELL: &str = "x >= 0.53 & x <= 0.6 & y >= 0.53 & y <= 0.6";
    /// Cell (4, 4): row 4 of 8, column 4.
    const CELL_44: usize = 4 * 8 + 4;

    #[test]
    fn a_hop_across_a_one_cell_wall_is_a_segment_entry() {
        // A wall inside column 4 ([0.5, 0.625] in x), samples in columns 3 and 5.
        let (mut c, grid) = unit_checker("x >= 0.53 & x <= 0.6 & y >= 0 & y <= 1");
        let (t, p) = ([0.0, 0.05], [[0.4375, 0.5625], [0.6875, 0.5625]]);
        let unsafe_cells = (0..grid.len())
            .filter(|&i| c.mask_at(0.0, (0.0, false)).kind(i) == CellKind::Unsafe)
            .count();
        assert_eq!(unsafe_cells, 8, "one column");
        assert_eq!(
            found(&c.check(&t, &p)),
            [(0, ViolationKind::SegmentMeetsUnsafe, Some(CELL_44))]
        );
    }

    #[test]
    fn grazing_a_corner_meets_the_square() {
        // Along x + y = 1.25 from cell (5, 4) to cell (4, 5): it touches the corner
        // (0.625, 0.625) of cell (4, 4) and nothing else of it.
        let (mut c, _) = unit_checker(ONE_CELL);
        let t = [0.0, 0.05];
        let v = c.check(&t, &[[0.6875, 0.5625], [0.5625, 0.6875]]);
        assert_eq!(
            found(&v),
            [(0, ViolationKind::SegmentMeetsUnsafe, Some(CELL_44))]
        );
        // 2⁻²⁰ further out, it passes beside the corner.
        let e = 2f64.powi(-20);
        let v = c.check(&t, &[[0.6875 + e, 0.5625], [0.5625 + e, 0.6875]]);
        assert!(v.is_empty(), "{v:?}");
    }

    #[test]
    fn a_segment_along_an_edge_meets_the_square() {
        // Along y = 0.625, the top edge of cell (4, 4), from x = 0.4375 to 0.6875: the ends
        // lie outside its square, the middle on its edge.
        let (mut c, _) = unit_checker(ONE_CELL);
        let v = c.check(&[0.0, 0.05], &[[0.4375, 0.625], [0.6875, 0.625]]);
        assert_eq!(
            found(&v),
            [(0, ViolationKind::SegmentMeetsUnsafe, Some(CELL_44))]
        );
        // The same, one ulp above the edge: clear.
        let y = 0.625f64.next_up();
        assert!(
            c.check(&[0.0, 0.05], &[[0.4375, y], [0.6875, y]])
                .is_empty()
        );
    }

    #[test]
    fn a_sample_on_the_boundary_is_in_the_square() {
        // To the left edge of cell (4, 4) and back: the sample on the edge, and both
        // segments that end or start there.
        let (mut c, _) = unit_checker(ONE_CELL);
        let t = [0.0, 0.05, 0.1];
        let p = [[0.4375, 0.5625], [0.5, 0.5625], [0.4375, 0.5625]];
        assert_eq!(
            found(&c.check(&t, &p)),
            [
                (0, ViolationKind::SegmentMeetsUnsafe, Some(CELL_44)),
                (1, ViolationKind::PointInUnsafe, Some(CELL_44)),
                (1, ViolationKind::SegmentMeetsUnsafe, Some(CELL_44)),
            ]
        );
        assert!(c.point_unsafe(0.0, [0.5, 0.5625]));
        assert!(!c.point_unsafe(0.0, [0.5f64.next_down(), 0.5625]));
        // The workspace's own boundary is inside it; a hair beyond is outside (no cell).
        assert!(!c.point_unsafe(0.0, [0.0, 0.25]));
        assert_eq!(
            found(&c.check(&[0.0], &[[-1e-12, 0.25]])),
            [(0, ViolationKind::PointInUnsafe, None)]
        );
    }

    #[test]
    fn clip_cases() {
        let (lo, hi) = ([0.0, 0.0], [1.0, 1.0]);
        assert!(clip([-1.0, 0.5], [2.0, 0.5], lo, hi));
        assert!(
            clip([-1.0, -1.0], [0.0, 0.0], lo, hi),
            "touching a corner counts"
        );
        assert!(
            !clip([-1.0, 0.0], [0.0, -1.0], lo, hi),
            "passing beside the corner"
        );
        assert!(clip([0.5, 0.5], [0.5, 0.5], lo, hi));
        assert!(!clip([1.5, 0.5], [1.5, 2.0], lo, hi));
        assert!(clip([1.0, 2.0], [1.0, -2.0], lo, hi), "along the edge");
    }
}
