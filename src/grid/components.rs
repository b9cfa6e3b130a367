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
    if D == 2 {
        // Index arithmetic instead of the generic neighbour iterator, and the stack holds
        // (i, j) so no step divides by nx (a 64-bit division per cell cost more than the
        // rest of the fill).
        let [nx, ny] = [grid.shape()[0], grid.shape()[1]];
        let mut st: Vec<(u32, u32)> = stack
            .drain(..)
            .map(|c| ((c % nx) as u32, (c / nx) as u32))
            .collect();
        let mut visit = |i: usize, j: usize, st: &mut Vec<(u32, u32)>| {
            let n = j * nx + i;
            if !reach[n] && kinds[n] == CellKind::Free {
                reach[n] = true;
                st.push((i as u32, j as u32));
            }
        };
        while let Some((i, j)) = st.pop() {
            let (i, j) = (i as usize, j as usize);
            if i > 0 {
                visit(i - 1, j, &mut st);
            }
            if i + 1 < nx {
                visit(i + 1, j, &mut st);
            }
            if j > 0 {
                visit(i, j - 1, &mut st);
            }
            if j + 1 < ny {
                visit(i, j + 1, &mut st);
            }
        }
    } else {
        while let Some(c) = stack.pop() {
            for n in grid.neighbors(c) {
                if !reach[n] && kinds[n] == CellKind::Free {
                    reach[n] = true;
                    stack.push(n);
                }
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
