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
    /// A schedule; `lookahead` in seconds, finite and non-negative.
    pub fn new(spec: CompiledSpec, lookahead: f64) -> Schedule {
        Schedule { spec, lookahead }
    }

    /// The time range during which constraint `k` is in the field: `[a - lookahead, b]`.
    pub fn window(&self, k: usize) -> [f64; 2] {
        let [a, b] = self.spec.constraints[k].interval;
        [(a - self.lookahead).max(0.0), b]
    }

    /// The phase key at time `t` with goal `goal` current (clamped to the last goal).
    pub fn key_at(&self, t: f64, goal: usize) -> PhaseKey {
        PhaseKey {
            active: (0..self.spec.constraints.len())
                .map(|k| {
                    let [lo, hi] = self.window(k);
                    lo <= t && t <= hi
                })
                .collect(),
            goal: goal.min(self.spec.goals.len() - 1),
        }
    }

    /// The distinct active sets over `[0, ∞)`, as maximal stretches, for goal `goal`.
    /// Window ends are closed, so a stretch may be a single instant (`t0 == t1`).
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
        for (t0, t1, probe) in samples {
            let key = self.key_at(probe, goal);
            match phases.last_mut() {
                Some(last) if last.key == key => last.t1 = t1,
                _ => phases.push(Phase { t0, t1, key }),
            }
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
                    ConstraintKind::KeepOut => c.region.meets_square(lo, hi, side),
                    ConstraintKind::KeepIn => !c.region.contains_square(lo, hi, side),
                });
            if unsafe_here {
                if *kind == CellKind::Goal {
                    stats.goal_cells_overruled += 1;
                }
                *kind = CellKind::Unsafe;
            }
        }
        if stats.goal_cells_requested == stats.goal_cells_overruled {
            let why = if stats.goal_cells_requested == 0 {
                format!(
                    "no cell of side {side} lies entirely inside the goal box; use a finer `workspace.cell` or a larger box"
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
        let mask = Mask::new(grid.clone(), kinds).expect("kinds has one entry per cell");
        Ok((mask, stats))
    }
}
