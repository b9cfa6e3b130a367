//! Deterministic workspace generators for benchmarks, baselines and examples.
//!
//! Property suites draw their own workspaces from proptest strategies; these generators
//! exist so that the Rust benchmarks and the SciPy baseline see exactly the same grids.

use super::{CellKind, Grid, Mask};

/// SplitMix64: tiny, seedable, and identical in every language we compare against.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator started from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform integer in `0..n` (`n > 0`; the modulo bias is irrelevant here).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
}

/// An `n`×`n` unit-cell grid with `rects` random unsafe rectangles (sides 1..=n/8) and a
/// single goal cell at the first random free position drawn after them.
pub fn random_rectangles(n: usize, rects: usize, seed: u64) -> Mask {
    let grid = Grid::new([0.0, 0.0], 1.0, [n, n]).expect("n >= 1 and n^2 <= MAX_CELLS");
    let mut mask = Mask::filled(grid, CellKind::Free);
    let mut rng = SplitMix64::new(seed);
    let side = (n / 8).max(1);
    for _ in 0..rects {
        let w = 1 + rng.below(side);
        let h = 1 + rng.below(side);
        let i0 = rng.below(n);
        let j0 = rng.below(n);
        mask.set_rect(i0, j0, i0 + w, j0 + h, CellKind::Unsafe);
    }
    loop {
        let idx = rng.below(n * n);
        if mask.kinds()[idx] == CellKind::Free {
            mask.set(idx, CellKind::Goal).expect("idx < n*n");
            return mask;
        }
    }
}

/// An `n`×`n` serpentine maze: horizontal corridors `corridor` cells wide separated by
/// one-cell walls, each wall open over `corridor` cells at alternating ends, and a goal
/// plug across the left end of the bottom corridor. The path from the goal to the far end
/// is about n²/(corridor+1) cells long, so W decays by hundreds of decades along it.
pub fn serpentine_maze(n: usize, corridor: usize) -> Mask {
    let grid = Grid::new([0.0, 0.0], 1.0, [n, n]).expect("n >= 1 and n^2 <= MAX_CELLS");
    let mut mask = Mask::filled(grid, CellKind::Free);
    let c = corridor.max(1);
    let period = c + 1;
    for j in 0..n {
        if j % period == c {
            let wall = j / period;
            let (g0, g1) = if wall.is_multiple_of(2) {
                (n.saturating_sub(c), n)
            } else {
                (0, c)
            };
            for i in 0..n {
                if !(g0..g1).contains(&i) {
                    mask.set_rect(i, j, i + 1, j + 1, CellKind::Unsafe);
                }
            }
        }
    }
    mask.set_rect(0, 0, 1, c, CellKind::Goal);
    mask
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::unreachable_free_cells;

    #[test]
    fn generators_are_deterministic_and_sane() {
        let a = random_rectangles(64, 40, 7);
        let b = random_rectangles(64, 40, 7);
        assert_eq!(a, b);
        assert_eq!(a.count(CellKind::Goal), 1);
        let m = serpentine_maze(33, 3);
        assert_eq!(m.count(CellKind::Goal), 3);
        assert!(
            unreachable_free_cells(&m).is_empty(),
            "every corridor is joined"
        );
    }
}
