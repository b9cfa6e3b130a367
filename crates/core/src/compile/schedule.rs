//! The compiled result over time: phases with constant active sets, and the cell mask of
//! each phase.

use serde::Serialize;

use super::extract::{CompileError, CompiledSpec, ConstraintKind};
use crate::grid::{CellKind, Grid, Mask};

/// Which constraints are active and which goal is current: everything the mask depends on.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize)]
pub struct PhaseKey {
    /// `active[k]`: constraint `k` is in the field.
    pub active: Vec<bool>,
    /// Index of the current goal in [`CompiledSpec::goals`].
    pub goal: usize,
}

/// A stretch of time with a constant active set, for one current goal.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Phase {
    /// Start of the stretch (seconds).
    pub t0: f64,
    /// End of the stretch (seconds, may be ∞).
    pub t1: f64,
    /// What the mask depends on.
    pub key: PhaseKey,
}

/// A compiled specification with its timing.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Schedule {
    /// The regions.
    pub spec: CompiledSpec,
    /// Seconds a constraint is in the field before its interval opens.
    pub lookahead: f64,
    /// Metres by which every keep-out region grows and every keep-in region shrinks (a
    /// robot's footprint plus its tracking bound), rounded outward to whole cells by the
    /// mask: a cell is unsafe when it holds a point within this distance of a keep-out
    /// region, or one closer than it to a keep-in region's boundary. 0: the point robot.
    #[serde(skip_serializing_if = "is_zero")]
    pub clearance: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// Counts from building one mask, for the audit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct MaskStats {
    /// Cells inside the current goal's boxes.
    pub goal_cells_requested: usize,
    /// Of those, cells an active constraint made unsafe (unsafe overrules goal).
    pub goal_cells_overruled: usize,
}

impl Schedule {
    /// A schedule; `lookahead` in seconds, finite and non-negative; no clearance.
    pub fn new(spec: CompiledSpec, lookahead: f64) -> Schedule {
        Schedule {
            spec,
            lookahead,
            clearance: 0.0,
        }
    }

    /// The same schedule with keep-out regions grown (keep-in shrunk) by `clearance`
    /// metres (finite, ≥ 0).
    pub fn with_clearance(mut self, clearance: f64) -> Schedule {
        self.clearance = clearance;
        self
    }

    /// The time range during which constraint `k` is in the field: `[a - lookahead, b]`.
    pub fn window(&self, k: usize) -> [f64; 2] {
        let [a, b] = self.spec.constraints[k].interval;
        [(a - self.lookahead).max(0.0), b]
    }

    /// The phase key at time `t` with goal `goal` current (clamped to the last goal): a
    /// constraint is active inside its window, unless the goal that releases it (the
    /// right side of its `U`) is behind the current one.
    pub fn key_at(&self, t: f64, goal: usize) -> PhaseKey {
        let goal = goal.min(self.spec.goals.len() - 1);
        PhaseKey {
            active: self
                .in_windows(t)
                .into_iter()
                .zip(&self.spec.constraints)
                .map(|(on, c)| on && c.released_by.is_none_or(|g| goal <= g))
                .collect(),
            goal,
        }
    }

    /// Which constraints' windows contain `t` (whatever the goal).
    fn in_windows(&self, t: f64) -> Vec<bool> {
        (0..self.spec.constraints.len())
            .map(|k| {
                let [lo, hi] = self.window(k);
                lo <= t && t <= hi
            })
            .collect()
    }

    /// The distinct active sets over `[0, ∞)`, as maximal stretches, for goal `goal`.
    /// Window ends are closed, so a stretch may be a single instant (`t0 == t1`).
    /// Stretches are cut where any window opens or closes, even one the goal's released
    /// constraints ignore, so the stretches of any two goals coincide or are disjoint (a
    /// goal change is a change of goal over one stretch).
    pub fn phases(&self, goal: usize) -> Vec<Phase> {
        let mut cuts: Vec<f64> = vec![0.0];
        for k in 0..self.spec.constraints.len() {
            cuts.extend(self.window(k));
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        // Sample each cut and each open stretch between cuts; merge equal neighbours.
        let mut samples: Vec<(f64, f64, f64)> = Vec::new();
        for (n, &c) in cuts.iter().enumerate() {
            samples.push((c, c, c));
            let next = cuts.get(n + 1).copied().unwrap_or(f64::INFINITY);
            let mid = if next.is_finite() {
                0.5 * (c + next)
            } else {
                c + 1.0
            };
            samples.push((c, next, mid));
        }
        let mut phases: Vec<Phase> = Vec::new();
        let mut last_windows = Vec::new();
        for (t0, t1, probe) in samples {
            let key = self.key_at(probe, goal);
            let windows = self.in_windows(probe);
            match phases.last_mut() {
                Some(last) if last.key == key && last_windows == windows => last.t1 = t1,
                _ => phases.push(Phase { t0, t1, key }),
            }
            last_windows = windows;
        }
        phases
    }

    /// The cell mask of a phase on `grid`: goal cells of the current goal, unsafe cells of
    /// the active constraints (unsafe overrules goal). Everything outside the grid is unsafe
    /// by the grid's convention. Errors when no goal cell is left.
    pub fn mask(
        &self,
        grid: &Grid<2>,
        key: &PhaseKey,
        t: f64,
    ) -> Result<(Mask<2>, MaskStats), CompileError> {
        let (mask, stats) = self.mask_unchecked(grid, key);
        let goal = &self.spec.goals[key.goal];
        let side = grid.cell();
        if stats.goal_cells_requested == stats.goal_cells_overruled {
            let why = if goal.regions.iter().all(|r| r.is_empty()) {
                "the goal box is empty: no point satisfies its bounds (a lower bound above \
                 an upper one, as in `x >= 1 & x <= 0`); check the bounds"
                    .to_owned()
            } else if stats.goal_cells_requested == 0
                && !goal
                    .regions
                    .iter()
                    .any(|r| r.meets_square(grid.origin(), grid.upper(), 0.0))
            {
                let (lo, hi) = (grid.origin(), grid.upper());
                format!(
                    "the goal box lies outside the workspace [{}, {}] x [{}, {}]; move the goal \
                     box inside it or widen `workspace.x` / `workspace.y`",
                    lo[0], hi[0], lo[1], hi[1]
                )
            } else if stats.goal_cells_requested == 0 {
                let (lo, hi) = (grid.origin(), grid.upper());
                format!(
                    "no cell of side {side} lies entirely inside the goal box; use a finer \
                     `workspace.cell` or a larger box, inside the workspace [{}, {}] x [{}, {}]",
                    lo[0], hi[0], lo[1], hi[1]
                )
            } else if self.clearance > 0.0 {
                format!(
                    "all {} goal cells are overruled by active unsafe regions, grown by the robot's clearance of {} m (`robot.radius` + `robot.tracking`; unsafe overrules goal); make the robot's footprint or tracking bound smaller, or move the goal or the obstacle",
                    stats.goal_cells_requested, self.clearance
                )
            } else {
                format!(
                    "all {} goal cells are overruled by active unsafe regions (unsafe overrules goal); move the goal or the obstacle",
                    stats.goal_cells_requested
                )
            };
            return Err(CompileError::EmptyGoal {
                goal: goal.source.clone(),
                t,
                why,
            });
        }
        Ok((mask, stats))
    }

    /// Whether constraint `k` can appear over a point: a keep-out region whose interval
    /// opens after `t = 0`. While it is announced (in the field, its interval not yet
    /// open) the region is not yet forbidden, and a point inside it must leave.
    pub fn appears(&self, k: usize) -> bool {
        let c = &self.spec.constraints[k];
        c.kind == ConstraintKind::KeepOut && c.interval[0] > 0.0
    }

    /// The escape mask of a phase (docs/FILTERS.md, "Regions that appear"): the cells the
    /// phase makes unsafe only through keep-out regions that appear ([`Schedule::appears`])
    /// are free, every cell the phase leaves free (or goal) is a goal, everything else is
    /// unsafe. Its field leads a point engulfed by an appearing region out of it, around
    /// the regions that stay. `None` when no appearing region is in the phase.
    pub fn escape_mask(&self, grid: &Grid<2>, key: &PhaseKey) -> Option<Mask<2>> {
        let appearing: Vec<bool> = key
            .active
            .iter()
            .enumerate()
            .map(|(k, &on)| on && self.appears(k))
            .collect();
        if !appearing.iter().any(|&a| a) {
            return None;
        }
        let stay = PhaseKey {
            active: key
                .active
                .iter()
                .zip(&appearing)
                .map(|(&on, &a)| on && !a)
                .collect(),
            goal: key.goal,
        };
        let (phase, _) = self.mask_unchecked(grid, key);
        let (kept, _) = self.mask_unchecked(grid, &stay);
        let kinds = (0..grid.len())
            .map(|c| match (phase.kind(c), kept.kind(c)) {
                (CellKind::Unsafe, CellKind::Unsafe) => CellKind::Unsafe,
                (CellKind::Unsafe, _) => CellKind::Free,
                _ => CellKind::Goal,
            })
            .collect();
        Some(Mask::new(grid.clone(), kinds).expect("kinds has one entry per cell"))
    }

    /// The mask of a phase without the check that a goal cell is left (for the soundness
    /// suite, which checks the unsafe cells of every mask).
    ///
    /// Each region is rasterised onto the index rectangle of cells it can touch (its
    /// bounds, the clearance and one cell of rounding on every side), and only those cells
    /// are tested, with the same per-cell predicates as [`Schedule::mask_by_predicate`]
    /// (which tests every cell against every region): O(cells + covered cells) instead of
    /// O(cells × regions), the same cells bit for bit (tested).
    pub fn mask_unchecked(&self, grid: &Grid<2>, key: &PhaseKey) -> (Mask<2>, MaskStats) {
        let side = grid.cell();
        let n = grid.len();
        let goal = &self.spec.goals[key.goal];
        let mut is_goal = vec![false; n];
        let mut is_unsafe = vec![false; n];
        for r in &goal.regions {
            for idx in candidates(grid, r, 0.0) {
                let (lo, hi) = grid.cell_square(idx);
                if r.holds_square(lo, hi, side) {
                    is_goal[idx] = true;
                }
            }
        }
        let active = self
            .spec
            .constraints
            .iter()
            .zip(&key.active)
            .filter(|(_, on)| **on);
        for (c, _) in active {
            match c.kind {
                ConstraintKind::KeepOut => {
                    for idx in candidates(grid, &c.region, self.clearance) {
                        let (lo, hi) = grid.cell_square(idx);
                        if c.region.meets_square_within(lo, hi, side, self.clearance) {
                            is_unsafe[idx] = true;
                        }
                    }
                }
                ConstraintKind::KeepIn => {
                    // A cell outside the rectangle that can hold a grown cell is never
                    // contained: unsafe without a test.
                    let inside: Vec<usize> = candidates(grid, &c.region, 0.0).collect();
                    let mut contained = vec![false; n];
                    for &idx in &inside {
                        let (lo, hi) = grid.cell_square(idx);
                        contained[idx] =
                            c.region
                                .contains_square_within(lo, hi, side, self.clearance);
                    }
                    for (u, ok) in is_unsafe.iter_mut().zip(&contained) {
                        *u |= !ok;
                    }
                }
            }
        }
        let mut stats = MaskStats::default();
        let kinds = is_goal
            .iter()
            .zip(&is_unsafe)
            .map(|(&g, &u)| {
                stats.goal_cells_requested += usize::from(g);
                stats.goal_cells_overruled += usize::from(g && u);
                if u {
                    CellKind::Unsafe
                } else if g {
                    CellKind::Goal
                } else {
                    CellKind::Free
                }
            })
            .collect();
        let mask = Mask::new(grid.clone(), kinds).expect("kinds has one entry per cell");
        (mask, stats)
    }

    /// The mask of [`Schedule::mask_unchecked`] by testing every cell against every
    /// region: the reference the rasterised mask is tested against.
    pub fn mask_by_predicate(&self, grid: &Grid<2>, key: &PhaseKey) -> (Mask<2>, MaskStats) {
        let side = grid.cell();
        let goal = &self.spec.goals[key.goal];
        let mut kinds = vec![CellKind::Free; grid.len()];
        let mut stats = MaskStats::default();
        for (idx, kind) in kinds.iter_mut().enumerate() {
            let (lo, hi) = grid.cell_square(idx);
            if goal.regions.iter().any(|r| r.holds_square(lo, hi, side)) {
                *kind = CellKind::Goal;
                stats.goal_cells_requested += 1;
            }
            let unsafe_here = self
                .spec
                .constraints
                .iter()
                .zip(&key.active)
                .filter(|(_, on)| **on)
                .any(|(c, _)| match c.kind {
                    ConstraintKind::KeepOut => {
                        c.region.meets_square_within(lo, hi, side, self.clearance)
                    }
                    ConstraintKind::KeepIn => {
                        !c.region
                            .contains_square_within(lo, hi, side, self.clearance)
                    }
                });
            if unsafe_here {
                if *kind == CellKind::Goal {
                    stats.goal_cells_overruled += 1;
                }
                *kind = CellKind::Unsafe;
            }
        }
        let mask = Mask::new(grid.clone(), kinds).expect("kinds has one entry per cell");
        (mask, stats)
    }
}

/// The cells whose square can meet region `r` grown by `grow`: the index rectangle of its
/// bounds, one cell wider on each side than the rounding of `origin + i·cell` can move a
/// square (and the slack of the square tests), clamped to the grid. Unbounded sides reach
/// the grid's edge.
fn candidates(grid: &Grid<2>, r: &super::Region, grow: f64) -> impl Iterator<Item = usize> {
    let [nx, ny] = grid.shape();
    let (o, h) = (grid.origin(), grid.cell());
    let range = |k: usize, n: usize| -> Option<(usize, usize)> {
        let (a, b) = (r.axes[k].lo.value - grow, r.axes[k].hi.value + grow);
        if a.is_nan() || b.is_nan() || a > b {
            return None;
        }
        // Cell i spans [o + i h, o + (i + 1) h]; keep every i within one cell of [a, b].
        let lo = ((a - o[k]) / h).floor() - 1.0;
        let hi = ((b - o[k]) / h).floor() + 1.0;
        if hi < 0.0 || lo > (n - 1) as f64 {
            return None;
        }
        let lo = if lo <= 0.0 { 0 } else { lo as usize };
        let hi = if hi >= (n - 1) as f64 {
            n - 1
        } else {
            hi as usize
        };
        Some((lo, hi))
    };
    let rect = range(0, nx).zip(range(1, ny));
    rect.into_iter().flat_map(move |((i0, i1), (j0, j1))| {
        (j0..=j1).flat_map(move |j| (i0..=i1).map(move |i| j * nx + i))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compile::compile_formula;
    use crate::stl::parse;

    #[test]
    fn keep_out_marks_every_cell_touching_the_closed_box() {
        let f = parse("F[0,10](x >= 0.5 & y >= 0.5) & G[0,10] !(x <= 0 & y <= 0)").unwrap();
        let s = Schedule::new(compile_formula(&f).unwrap(), 0.0);
        let grid = Grid::new([-1.0, -1.0], 0.125, [16, 16]).unwrap();
        let (m, stats) = s.mask(&grid, &s.key_at(1.0, 0), 1.0).unwrap();
        // The box (-inf, 0] x (-inf, 0] touches the cells of column 8 and row 8 on its edges.
        assert_eq!(m.kind(grid.index([8, 4]).unwrap()), CellKind::Unsafe);
        assert_eq!(m.kind(grid.index([8, 8]).unwrap()), CellKind::Unsafe);
        assert_eq!(m.kind(grid.index([9, 4]).unwrap()), CellKind::Free);
        assert_eq!(m.kind(grid.index([9, 9]).unwrap()), CellKind::Free);
        assert_eq!(m.count(CellKind::Unsafe), 9 * 9);
        // The goal [0.5, inf) x [0.5, inf) holds whole cells 12..16 on each axis.
        assert_eq!(stats.goal_cells_requested, 16);
    }

    #[test]
    fn an_until_constraint_is_released_once_its_goal_is_behind() {
        // Goal 0: the until's goal (deadline 15, before 20); goal 1: the plain one.
        let f = parse("!(x > 0.4 & x < 0.6) U[0,15] (y > 0.5) & F[0,20] (y < -0.5)").unwrap();
        let s = Schedule::new(compile_formula(&f).unwrap(), 1.0);
        assert_eq!(s.spec.constraints[0].released_by, Some(0));
        assert_eq!(s.key_at(3.0, 0).active, [true]);
        assert_eq!(s.key_at(3.0, 1).active, [false]);
        assert_eq!(s.key_at(16.0, 0).active, [false]);
        // The stretches of both goals coincide (cut at 15 for goal 1 as well), so a goal
        // change is a change of goal over one stretch.
        let cuts = |g| s.phases(g).iter().map(|p| (p.t0, p.t1)).collect::<Vec<_>>();
        assert_eq!(cuts(0), cuts(1));
        assert_eq!(s.phases(1).len(), 2);
        assert!(s.phases(1).iter().all(|p| p.key.active == [false]));
    }

    /// A box as STL text: random strict or non-strict bounds, one side sometimes left open
    /// (a half-plane), sometimes a `!=` line through it.
    fn arb_box() -> impl proptest::strategy::Strategy<Value = String> {
        use proptest::prelude::*;
        (
            -1.2..1.2f64,
            -1.2..1.2f64,
            0.0..1.0f64,
            0.0..1.0f64,
            any::<[bool; 4]>(),
            0u8..6,
        )
            .prop_map(|(x, y, w, h, strict, shape)| {
                let op = |s: bool, ge: bool| match (s, ge) {
                    (true, true) => ">",
                    (false, true) => ">=",
                    (true, false) => "<",
                    (false, false) => "<=",
                };
                let mut atoms = vec![
                    format!("x {} {x}", op(strict[0], true)),
                    format!("y {} {y}", op(strict[1], true)),
                ];
                if shape != 0 {
                    atoms.push(format!("x {} {}", op(strict[2], false), x + w));
                }
                if shape != 1 {
                    atoms.push(format!("y {} {}", op(strict[3], false), y + h));
                }
                if shape == 5 {
                    atoms.push(format!("x != {}", x + w / 2.0));
                }
                format!("({})", atoms.join(" & "))
            })
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(1024))]

        /// The rasterised mask is the per-cell predicate's, bit for bit: kinds and counts,
        /// keep-out, keep-in and goals, with and without clearance.
        #[test]
        fn rasterised_mask_equals_the_predicate(
            goal in arb_box(),
            outs in proptest::collection::vec(arb_box(), 0..4),
            keep_in in proptest::option::of(arb_box()),
            clearance in proptest::prop_oneof![proptest::strategy::Just(0.0), 0.0..0.3f64],
            origin in (-1.5..-0.5f64, -1.5..-0.5f64),
            cell in 0.03..0.4f64,
            shape in (1usize..40, 1usize..40),
        ) {
            let mut text = format!("F[0,10]{goal}");
            for o in &outs {
                text += &format!(" & G[0,10] !{o}");
            }
            if let Some(k) = &keep_in {
                text += &format!(" & G[0,10] {k}");
            }
            let f = parse(&text).unwrap();
            let s = Schedule::new(compile_formula(&f).unwrap(), 0.0).with_clearance(clearance);
            let grid = Grid::new([origin.0, origin.1], cell, [shape.0, shape.1]).unwrap();
            let key = s.key_at(1.0, 0);
            let (a, sa) = s.mask_unchecked(&grid, &key);
            let (b, sb) = s.mask_by_predicate(&grid, &key);
            proptest::prop_assert_eq!(a.kinds(), b.kinds(), "{}", text);
            proptest::prop_assert_eq!(sa, sb);
        }
    }

    #[test]
    fn escape_mask_frees_the_appearing_region_and_aims_at_the_rest() {
        let f = parse(
            "F[0,30](x >= 0.5) & G[4,12] !(x >= -0.5 & x <= 0 & y >= -0.5 & y <= 0) & G[0,30] !(x <= -0.75)",
        )
        .unwrap();
        let s = Schedule::new(compile_formula(&f).unwrap(), 1.0);
        let grid = Grid::new([-1.0, -1.0], 0.125, [16, 16]).unwrap();
        assert!(s.appears(0) && !s.appears(1));
        assert!(
            s.escape_mask(&grid, &s.key_at(0.0, 0)).is_none(),
            "not yet in the field"
        );
        let key = s.key_at(3.5, 0);
        let e = s.escape_mask(&grid, &key).unwrap();
        let (phase, _) = s.mask(&grid, &key, 3.5).unwrap();
        for c in 0..grid.len() {
            let want = match phase.kind(c) {
                CellKind::Unsafe => {
                    // Unsafe through the static wall x <= -0.75 where it meets the (closed,
                    // slightly widened) cell; through the appearing box alone elsewhere.
                    let (lo, _) = grid.cell_square(c);
                    if lo[0] - 1e-9 <= -0.75 {
                        CellKind::Unsafe
                    } else {
                        CellKind::Free
                    }
                }
                _ => CellKind::Goal,
            };
            assert_eq!(e.kind(c), want, "cell {c}");
        }
        assert!(e.count(CellKind::Free) > 0);
    }

    #[test]
    fn phases_follow_lookahead_and_closed_windows() {
        let f = parse("F[0,30](x >= 0.5) & G[4,12] !(x <= 0 & y <= 0)").unwrap();
        let s = Schedule::new(compile_formula(&f).unwrap(), 1.0);
        let ph = s.phases(0);
        let spans: Vec<(f64, f64, bool)> =
            ph.iter().map(|p| (p.t0, p.t1, p.key.active[0])).collect();
        assert_eq!(
            spans,
            vec![
                (0.0, 3.0, false),
                (3.0, 12.0, true),
                (12.0, f64::INFINITY, false)
            ]
        );
        assert!(
            s.key_at(12.0, 0).active[0],
            "windows are closed at their end"
        );
        assert!(!s.key_at(12.0 + 1e-9, 0).active[0]);
    }
}
