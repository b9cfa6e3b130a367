//! The discrete strict maximum principle, checked on the stored values.
//!
//! In exact arithmetic every free cell joined to a goal has a face neighbour with strictly
//! larger W. Where rounding breaks that, steepest descent on the grid can stall; these
//! functions find such cells and follow the descent.

use super::Field;
use crate::grid::{CellKind, goal_components};

/// Free cells joined to a goal that have no face neighbour with strictly larger stored
/// log W (ghost cells outside the grid count as −∞), in increasing index order. A goal
/// neighbour always counts as a way out (a free cell enclosed by goals has W = 1, equal to
/// them, yet one step reaches a goal).
pub fn stall_cells(field: &Field) -> Vec<usize> {
    let mask = field.mask();
    let reach = goal_components(&mask);
    let grid = field.grid();
    let lw = field.log_w();
    let kinds = field.kinds();
    (0..grid.len())
        .filter(|&c| kinds[c] == CellKind::Free && reach[c])
        .filter(|&c| {
            !grid
                .neighbors(c)
                .any(|n| lw[n] > lw[c] || kinds[n] == CellKind::Goal)
        })
        .collect()
}

/// Where steepest descent on the grid ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Descent {
    /// A goal cell was reached after `steps` moves.
    Goal {
        /// Moves made.
        steps: usize,
        /// The goal cell reached.
        at: usize,
    },
    /// No neighbour has strictly larger log W at cell `at` (which is not a goal).
    Stalled {
        /// Moves made.
        steps: usize,
        /// The cell where descent stopped.
        at: usize,
    },
}

/// Follow the face neighbour of largest stored log W from `start` (a goal neighbour if
/// there is one) until a goal or a cell without a strictly larger neighbour. Terminates
/// because log W strictly increases along the way.
pub fn descend(field: &Field, start: usize) -> Descent {
    let grid = field.grid();
    let lw = field.log_w();
    let mut at = start.min(grid.len() - 1);
    let mut steps = 0;
    loop {
        if field.kinds()[at] == CellKind::Goal {
            return Descent::Goal { steps, at };
        }
        // Goal neighbours first (see `stall_cells`), then the largest strictly larger one.
        let best = grid
            .neighbors(at)
            .find(|&n| field.kinds()[n] == CellKind::Goal)
            .or_else(|| {
                grid.neighbors(at)
                    .filter(|&n| lw[n] > lw[at])
                    .max_by(|&a, &b| lw[a].total_cmp(&lw[b]))
            });
        match best {
            Some(n) => {
                at = n;
                steps += 1;
            }
            None => return Descent::Stalled { steps, at },
        }
    }
}
