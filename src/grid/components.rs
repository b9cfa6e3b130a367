//! Which free cells can reach a goal through free cells (4-connectivity).
//!
//! A free component that touches no goal has the exact solution W = 0 (V = 1): the field
//! gives no direction there, so it is reported rather than solved.

use super::{CellKind, Mask};

/// For each cell: `true` when it is a goal, or a free cell joined to a goal cell by a
/// path of free cells through faces.
pub fn goal_components<const D: usize>(mask: &Mask<D>) -> Vec<bool> {
    let grid = mask.grid();
    let kinds = mask.kinds();
    let mut reach = vec![false; grid.len()];
    let mut stack: Vec<usize> = Vec::new();
    for (idx, &k) in kinds.iter().enumerate() {
        if k == CellKind::Goal {
            reach[idx] = true;
            stack.push(idx);
        }
    }
    let mut visit = |n: usize, stack: &mut Vec<usize>| {
        if !reach[n] && kinds[n] == CellKind::Free {
            reach[n] = true;
            stack.push(n);
        }
    };
    if D == 2 {
        // Index arithmetic instead of the generic neighbour iterator (no divisions per
        // step in the common case).
        let [nx, ny] = [grid.shape()[0], grid.shape()[1]];
        while let Some(c) = stack.pop() {
            let (i, j) = (c % nx, c / nx);
            if i > 0 {
                visit(c - 1, &mut stack);
            }
            if i + 1 < nx {
                visit(c + 1, &mut stack);
            }
            if j > 0 {
                visit(c - nx, &mut stack);
            }
            if j + 1 < ny {
                visit(c + nx, &mut stack);
            }
        }
    } else {
        while let Some(c) = stack.pop() {
            for n in grid.neighbors(c) {
                visit(n, &mut stack);
            }
        }
    }
    reach
}

/// Free cells that no path of free cells joins to a goal, in increasing index order.
pub fn unreachable_free_cells<const D: usize>(mask: &Mask<D>) -> Vec<usize> {
    let reach = goal_components(mask);
    mask.kinds()
        .iter()
        .enumerate()
        .filter(|&(i, &k)| k == CellKind::Free && !reach[i])
        .map(|(i, _)| i)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    #[test]
    fn walled_off_pocket_is_unreachable() {
        // 5x1 strip: goal | free | unsafe | free | free
        let g = Grid::new([0.0, 0.0], 1.0, [5, 1]).unwrap();
        use CellKind::*;
        let m = Mask::new(g, vec![Goal, Free, Unsafe, Free, Free]).unwrap();
        assert_eq!(unreachable_free_cells(&m), vec![3, 4]);
        assert_eq!(goal_components(&m), vec![true, true, false, false, false]);
    }
}
