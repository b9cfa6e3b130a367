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
    let goals: Vec<usize> = (0..grid.len())
        .filter(|&c| kinds[c] == CellKind::Goal)
        .collect();
    if D == 2 {
        let [nx, ny] = [grid.shape()[0], grid.shape()[1]];
        scanline_fill(nx, ny, kinds, &goals, &mut reach);
    } else {
        flood(mask, goals, &mut reach);
    }
    reach
}

/// The generic fill: depth-first from `stack` (the goals) over face neighbours.
fn flood<const D: usize>(mask: &Mask<D>, mut stack: Vec<usize>, reach: &mut [bool]) {
    let (grid, kinds) = (mask.grid(), mask.kinds());
    for &c in &stack {
        reach[c] = true;
    }
    while let Some(c) = stack.pop() {
        for n in grid.neighbors(c) {
            if !reach[n] && kinds[n] == CellKind::Free {
                reach[n] = true;
                stack.push(n);
            }
        }
    }
}

/// The 2-D fill by spans: from each seed, the run of passable (goal or free) cells
/// along its row is marked at once, and one seed is pushed per run of unmarked passable
/// cells in the rows above and below it. Every cell is read a bounded number of times,
/// row by row (a cell-by-cell stack costs a push, a pop and four scattered tests per
/// cell). Paths through goal cells join nothing new: each goal is a seed.
fn scanline_fill(nx: usize, ny: usize, kinds: &[CellKind], goals: &[usize], reach: &mut [bool]) {
    let open = |reach: &[bool], n: usize| !reach[n] && kinds[n] != CellKind::Unsafe;
    // Seeds as (i, j): no division per span.
    let mut seeds: Vec<(u32, u32)> = goals
        .iter()
        .map(|&c| ((c % nx) as u32, (c / nx) as u32))
        .collect();
    while let Some((i, j)) = seeds.pop() {
        let (i, j) = (i as usize, j as usize);
        let row = j * nx;
        if !open(reach, row + i) {
            continue;
        }
        let (mut l, mut r) = (i, i);
        while l > 0 && open(reach, row + l - 1) {
            l -= 1;
        }
        while r + 1 < nx && open(reach, row + r + 1) {
            r += 1;
        }
        reach[row + l..=row + r].fill(true);
        for jn in [j.wrapping_sub(1), j + 1] {
            if jn >= ny {
                continue;
            }
            let base = jn * nx;
            let mut in_run = false;
            for k in l..=r {
                let o = open(reach, base + k);
                if o && !in_run {
                    seeds.push((k as u32, jn as u32));
                }
                in_run = o;
            }
        }
    }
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

    use proptest::prelude::*;

    fn kind_of(k: u8) -> CellKind {
        match k % 8 {
            0 => CellKind::Goal,
            1..=3 => CellKind::Unsafe,
            _ => CellKind::Free,
        }
    }

    proptest! {
        /// The 2-D span fill marks exactly the cells the generic depth-first fill does.
        #[test]
        fn scanline_fill_matches_the_generic_fill(
            (nx, ny, raw) in (1usize..24, 1usize..24)
                .prop_flat_map(|(nx, ny)| (Just(nx), Just(ny), prop::collection::vec(any::<u8>(), nx * ny)))
        ) {
            let kinds: Vec<CellKind> = raw.iter().map(|&k| kind_of(k)).collect();
            let m = Mask::new(Grid::new([0.0, 0.0], 1.0, [nx, ny]).unwrap(), kinds).unwrap();
            let mut reference = vec![false; nx * ny];
            let goals: Vec<usize> = (0..nx * ny).filter(|&c| m.kinds()[c] == CellKind::Goal).collect();
            flood(&m, goals, &mut reference);
            prop_assert_eq!(goal_components(&m), reference);
        }
    }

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
