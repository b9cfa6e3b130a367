//! The level line {V = c} of a field, by marching squares on the cell centres.
//!
//! `Field::value` is bilinear between cell centres, so along each edge between two centres
//! it is linear and the crossing found by linear interpolation is the interpolant's own;
//! inside a square the bilinear level curve is drawn as a chord between its two crossings
//! (a picture, not a proof). A saddle square is resolved by the interpolant's value at its
//! centre (the mean of its corners). The line stops at the outermost cell centres.

use crate::field::Field;

/// Segments of `{V = c}` in world coordinates.
pub(crate) fn level_segments(field: &Field, c: f64) -> Vec<((f64, f64), (f64, f64))> {
    let grid = field.grid();
    let [nx, ny] = grid.shape();
    let v = field.values();
    let mut out = Vec::new();
    if nx < 2 || ny < 2 || !c.is_finite() {
        return out;
    }
    let centre = |i: usize, j: usize| grid.center(j * nx + i);
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            // Corners counter-clockwise from bottom left.
            let idx = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let val = idx.map(|(a, b)| v[b * nx + a]);
            let pos = idx.map(|(a, b)| centre(a, b));
            let inside = val.map(|x| x <= c);
            let case = inside
                .iter()
                .enumerate()
                .fold(0u8, |m, (k, &b)| m | (u8::from(b) << k));
            // Edge e joins corner e and corner e + 1 (mod 4): bottom, right, top, left.
            let cross = |e: usize| {
                let (a, b) = (e, (e + 1) % 4);
                let d = val[b] - val[a];
                let t = if d != 0.0 {
                    ((c - val[a]) / d).clamp(0.0, 1.0)
                } else {
                    0.5
                };
                (
                    pos[a][0] + t * (pos[b][0] - pos[a][0]),
                    pos[a][1] + t * (pos[b][1] - pos[a][1]),
                )
            };
            let centre_inside = val.iter().sum::<f64>() / 4.0 <= c;
            let pairs: &[(usize, usize)] = match case {
                1 | 14 => &[(3, 0)],
                2 | 13 => &[(0, 1)],
                3 | 12 => &[(3, 1)],
                4 | 11 => &[(1, 2)],
                6 | 9 => &[(0, 2)],
                7 | 8 => &[(3, 2)],
                // Saddles: corners 0 and 2 inside.
                5 if centre_inside => &[(0, 1), (2, 3)],
                5 => &[(3, 0), (1, 2)],
                // Corners 1 and 3 inside.
                10 if centre_inside => &[(3, 0), (1, 2)],
                10 => &[(0, 1), (2, 3)],
                _ => &[],
            };
            for &(a, b) in pairs {
                out.push((cross(a), cross(b)));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{CellKind, Grid, Mask};
    use crate::solve::{LaplaceSolver, Multigrid};

    /// Every segment end lies where the bilinear interpolant equals c (checked through
    /// `Field::value`, the interpolant the filters read), up to the rounding of V near 1.
    #[test]
    fn segment_ends_lie_on_the_level_set() {
        let grid = Grid::new([0.0, 0.0], 0.1, [12, 12]).unwrap();
        let kinds: Vec<CellKind> = (0..grid.len())
            .map(|i| {
                let [x, y]: [f64; 2] = grid.center(i).into();
                if x < 0.2 && y < 0.2 {
                    CellKind::Goal
                } else if (0.6..0.8).contains(&x) && (0.3..0.9).contains(&y) {
                    CellKind::Unsafe
                } else {
                    CellKind::Free
                }
            })
            .collect();
        let mask = Mask::new(grid, kinds).unwrap();
        let field = Multigrid::default().solve(&mask, None).unwrap().field;
        let c = 0.6;
        let segs = level_segments(&field, c);
        // The line around the goal corner crosses a handful of squares on this coarse grid.
        assert!(segs.len() >= 3, "{} segments", segs.len());
        for (a, b) in segs {
            for p in [a, b] {
                // 1e-12: V is linear along the edge the crossing lies on, so the only error
                // is the interpolation's rounding.
                assert!(
                    (field.value(crate::point(p.0, p.1)) - c).abs() < 1e-12,
                    "{p:?}"
                );
            }
        }
    }
}
