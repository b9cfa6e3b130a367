//! The independent trajectory checker: does a sequence of positions (ours or a robot's)
//! enter an unsafe cell, by a sample point or by the segment between two samples, while
//! that cell is unsafe under the specification?
//!
//! This is the ground truth the filters are judged by, so it shares no geometry code with
//! them: unsafe cells come from the specification's own windows (no lookahead), and the
//! segment test is a slab clip written here.

use serde::{Deserialize, Serialize};

use crate::compile::{PhaseKey, Schedule};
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
    /// The unsafe cell met (`None`: outside the workspace).
    pub cell: Option<usize>,
}

/// Checks trajectories against the specification's unsafe cells over time.
#[derive(Debug)]
pub struct TrajectoryChecker {
    spec_schedule: Schedule,
    grid: Grid,
    masks: Vec<KeyMask>,
}

/// The unsafe cells of one key, with their squares listed once (in cell order) for
/// [`TrajectoryChecker::distance`], which is asked at every sample.
#[derive(Debug)]
struct KeyMask {
    key: PhaseKey,
    mask: Mask,
    unsafe_squares: Vec<([f64; 2], [f64; 2])>,
}

impl TrajectoryChecker {
    /// A checker for `schedule`'s constraints on `grid`. The lookahead is dropped: a cell is
    /// unsafe exactly while the specification forbids it.
    pub fn new(schedule: &Schedule, grid: &Grid) -> TrajectoryChecker {
        TrajectoryChecker {
            spec_schedule: Schedule::new(schedule.spec.clone(), 0.0),
            grid: grid.clone(),
            masks: Vec::new(),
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
        }
    }

    /// Whether `p` lies in a closed square that is unsafe at `t`, or outside the workspace.
    pub fn point_unsafe(&mut self, t: f64, p: [f64; 2]) -> bool {
        self.point_hit(t, p).is_some()
    }

    /// The unsafe cells at time `t` (goal-independent: goals do not change unsafe cells).
    fn mask_at(&mut self, t: f64) -> &Mask {
        &self.key_mask_at(t).mask
    }

    fn key_mask_at(&mut self, t: f64) -> &KeyMask {
        let key = self.spec_schedule.key_at(t, 0);
        if let Some(k) = self.masks.iter().position(|m| m.key == key) {
            return &self.masks[k];
        }
        let (mask, _) = self.spec_schedule.mask_unchecked(&self.grid, &key);
        let unsafe_squares = unsafe_squares(&mask).collect();
        self.masks.push(KeyMask {
            key,
            mask,
            unsafe_squares,
        });
        self.masks.last().expect("just pushed")
    }

    /// Distance from `p` to the nearest square that is unsafe at `t` (0 inside one; the
    /// workspace border counts as unsafe).
    pub fn distance(&mut self, t: f64, p: [f64; 2]) -> f64 {
        let m = self.key_mask_at(t);
        distance_to_squares(m.mask.grid(), m.unsafe_squares.iter().copied(), p)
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
                });
            }
            if k + 1 < points.len().min(times.len()) {
                let q = points[k + 1];
                let hit = self
                    .segment_hit(t, p, q)
                    .or_else(|| self.segment_hit(times[k + 1], p, q));
                if let Some(cell) = hit {
                    out.push(Violation {
                        step: k,
                        t,
                        kind: ViolationKind::SegmentMeetsUnsafe,
                        p,
                        q,
                        cell,
                    });
                }
            }
        }
        out
    }

    /// `Some(cell)` if `p` is in an unsafe cell's closed square at `t` (`Some(None)` outside
    /// the workspace or for a non-finite point).
    fn point_hit(&mut self, t: f64, p: [f64; 2]) -> Option<Option<usize>> {
        self.segment_hit(t, p, p)
    }

    fn segment_hit(&mut self, t: f64, p: [f64; 2], q: [f64; 2]) -> Option<Option<usize>> {
        let grid = self.grid.clone();
        let (lo, hi) = (grid.origin(), grid.upper());
        let inside = |a: [f64; 2]| (0..2).all(|k| a[k] >= lo[k] && a[k] <= hi[k]);
        if !(inside(p) && inside(q)) {
            return Some(None);
        }
        let mask = self.mask_at(t);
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
                if clip(p, q, a, b) {
                    return Some(Some(c));
                }
            }
        }
        None
    }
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
/// workspace border counts as unsafe). Brute force over the unsafe cells: for reports.
pub fn distance_to_unsafe(mask: &Mask, p: [f64; 2]) -> f64 {
    distance_to_squares(mask.grid(), unsafe_squares(mask), p)
}

/// The closed squares `(lo, hi)` of the unsafe cells of `mask`, in cell order.
fn unsafe_squares(mask: &Mask) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
    let g = mask.grid();
    mask.kinds()
        .iter()
        .enumerate()
        .filter(|(_, k)| **k == CellKind::Unsafe)
        .map(|(c, _)| g.cell_square(c))
}

/// Distance from `p` to the nearest of `squares` or to the border of `g`'s workspace.
fn distance_to_squares(
    g: &Grid,
    squares: impl Iterator<Item = ([f64; 2], [f64; 2])>,
    p: [f64; 2],
) -> f64 {
    let (lo, hi) = (g.origin(), g.upper());
    let mut d = (p[0] - lo[0])
        .min(hi[0] - p[0])
        .min(p[1] - lo[1])
        .min(hi[1] - p[1])
        .max(0.0);
    // A square whose larger per-axis gap already exceeds d (1 + 4ε) cannot lower d:
    // hypot(dx, dy) ≥ max(dx, dy) (1 − 2ε) for a hypot within 2 ulp (glibc's is within 1),
    // so skipping its hypot leaves the minimum bit for bit, and most squares are far.
    let slack = 1.0 + 4.0 * f64::EPSILON;
    for (a, b) in squares {
        let dx = (a[0] - p[0]).max(0.0).max(p[0] - b[0]);
        let dy = (a[1] - p[1]).max(0.0).max(p[1] - b[1]);
        if dx.max(dy) > d * slack {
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
