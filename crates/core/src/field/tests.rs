//! Interpolation checks against hand-computed values and brute force.

use super::*;
use crate::grid::{CellKind, Grid, Mask};

/// 3×2 grid (cell 0.5, origin (1, −1)) with hand-picked W per cell.
fn small() -> Field {
    let g = Grid::new([1.0, -1.0], 0.5, [3, 2]).unwrap();
    use CellKind::*;
    let m = Mask::new(g, vec![Goal, Free, Free, Free, Free, Unsafe]).unwrap();
    let w: [f64; 6] = [1.0, 0.5, 0.25, 0.4, 0.2, 0.0];
    Field::from_log_w(&m, w.iter().map(|x| x.ln()).collect()).unwrap()
}

#[test]
fn value_at_centres_and_midpoints() {
    let f = small();
    // Centre of cell (1, 0) is (1.75, -0.75): V = 1 - 0.5.
    assert!((f.value(crate::geometry::point(1.75, -0.75)) - 0.5).abs() < 1e-15);
    // Midway between centres of (0,0) and (1,0), and (0,1),(1,1): mean of four W.
    let w = (1.0 + 0.5 + 0.4 + 0.2) / 4.0;
    assert!((f.value(crate::geometry::point(1.5, -0.5)) - (1.0 - w)).abs() < 1e-15);
    // Gradient there: dW/dx = ((0.5-1) + (0.2-0.4))/2 per cell, cell = 0.5.
    let g = f.gradient(crate::geometry::point(1.5, -0.5));
    assert!((g[0] - 0.35 / 0.5).abs() < 1e-14, "{g:?}");
    assert!((g[1] - ((1.0 - 0.4) + (0.5 - 0.2)) / 2.0 / 0.5).abs() < 1e-14);
}

#[test]
fn outside_nan_and_huge_inputs_are_safe() {
    let f = small();
    for p in [
        [0.0, 0.0],
        [2.5, -0.5],
        [1.0, 0.0],
        [f64::NAN, -0.5],
        [1.2, f64::NAN],
        [f64::INFINITY, 0.0],
        [f64::NEG_INFINITY, -0.5],
        [1e300, -1e300],
    ] {
        assert_eq!(f.value(p.into()), 1.0, "{p:?}");
        assert_eq!(f.gradient(p.into()), crate::geometry::vector(0.0, 0.0));
        assert_eq!(f.direction(p.into()), crate::geometry::vector(0.0, 0.0));
        assert_eq!(f.kind_at(p.into()), CellKind::Unsafe);
    }
    // Lower corner and borders are inside and finite (ghost W = 0 beyond them).
    for p in [
        [1.0, -1.0],
        [1.0, -0.5],
        [2.4999999, -0.0000001],
        [1.75, -1.0],
    ] {
        let v = f.value(p.into());
        let g = f.gradient(p.into());
        assert!(v.is_finite() && (0.0..=1.0).contains(&v), "{p:?}");
        assert!(g[0].is_finite() && g[1].is_finite());
    }
    assert_eq!(f.kind_at(crate::geometry::point(1.1, -0.9)), CellKind::Goal);
}

#[test]
fn min_on_cell_matches_dense_sampling() {
    let f = small();
    for idx in 0..6 {
        let (lo, hi) = f.grid().cell_square(idx);
        let exact = f.min_on_cell(idx);
        let mut sampled = f64::INFINITY;
        for a in 0..=40 {
            for b in 0..=40 {
                // Stay inside the half-open square so `value` does not hit the outside rule.
                let x = lo[0] + (hi[0] - lo[0]) * (a as f64 / 40.0) * (1.0 - 1e-12);
                let y = lo[1] + (hi[1] - lo[1]) * (b as f64 / 40.0) * (1.0 - 1e-12);
                sampled = sampled.min(f.value(crate::geometry::point(x, y)));
            }
        }
        assert!(exact <= sampled + 1e-12, "cell {idx}: {exact} > {sampled}");
        assert!(sampled - exact <= 1e-9, "cell {idx}: min not attained");
    }
    assert_eq!(f.min_on_cell(99), 1.0);
}

#[test]
fn direction_survives_underflow() {
    // W = e^-2000 and e^-2001 in neighbouring cells: W itself is 0 in f64.
    let g = Grid::new([0.0, 0.0], 1.0, [3, 1]).unwrap();
    use CellKind::*;
    let m = Mask::new(g, vec![Free, Free, Goal]).unwrap();
    let f = Field::from_log_w(&m, vec![-2001.0, -2000.0, 0.0]).unwrap();
    assert_eq!(
        f.gradient(crate::geometry::point(0.6, 0.5)),
        crate::geometry::vector(0.0, 0.0),
        "W underflows"
    );
    let d = f.direction(crate::geometry::point(0.6, 0.5));
    // The same patch shifted into the f64 range gives the reference direction.
    let g = Field::from_log_w(&m, vec![-11.0, -10.0, 0.0]).unwrap();
    let r = g.gradient(crate::geometry::point(0.6, 0.5));
    let n = r[0].hypot(r[1]);
    assert!(d[0] > 0.0, "points towards the goal: {d:?}");
    assert!((d[0] + r[0] / n).abs() < 1e-12 && (d[1] + r[1] / n).abs() < 1e-12);
    assert!((f.log_w_at(crate::geometry::point(1.5, 0.5)) - -2000.0).abs() < 1e-9);
}

#[test]
fn invalid_log_w_is_rejected() {
    let g = Grid::new([0.0, 0.0], 1.0, [2, 1]).unwrap();
    use CellKind::*;
    let m = Mask::new(g, vec![Goal, Free]).unwrap();
    assert!(Field::from_log_w(&m, vec![0.0, f64::NAN]).is_err());
    assert!(Field::from_log_w(&m, vec![0.0, 0.5]).is_err());
    assert!(Field::from_log_w(&m, vec![-1.0, -0.5]).is_err());
    assert!(Field::from_log_w(&m, vec![0.0]).is_err());
}

#[test]
fn gradient_is_the_derivative_of_value_on_a_solved_field() {
    use crate::solve::{LaplaceSolver, Multigrid};
    let m = crate::grid::generate::random_rectangles(24, 6, 11);
    let f = Multigrid::default().solve(&m, None).unwrap().field;
    let h = 1e-6;
    let mut checked = 0;
    // A lattice of points offset from the centre lines (where the interpolant has kinks).
    for a in 0..97 {
        for b in 0..89 {
            let p = [0.013 + a as f64 * 0.2473, 0.029 + b as f64 * 0.2671];
            let local = [p[0] - 0.5, p[1] - 0.5];
            let near_kink = |t: f64| (t - t.round()).abs() < 2.0 * h;
            if p[0] + h >= 24.0 || p[1] + h >= 24.0 || p[0] < h || p[1] < h {
                continue;
            }
            if near_kink(local[0]) || near_kink(local[1]) {
                continue;
            }
            let g = f.gradient(p.into());
            let dx = (f.value(crate::geometry::Point::from([p[0] + h, p[1]]))
                - f.value(crate::geometry::Point::from([p[0] - h, p[1]])))
                / (2.0 * h);
            let dy = (f.value(crate::geometry::Point::from([p[0], p[1] + h]))
                - f.value(crate::geometry::Point::from([p[0], p[1] - h])))
                / (2.0 * h);
            // Bilinear: exact in x and y separately, so only rounding (~1e-16/h) remains.
            assert!(
                (g[0] - dx).abs() <= 1e-8 && (g[1] - dy).abs() <= 1e-8,
                "{p:?}: {g:?} vs {dx},{dy}"
            );
            let v = f.value(p.into());
            assert!((0.0..=1.0).contains(&v));
            checked += 1;
        }
    }
    assert!(checked > 5000);
}

#[test]
fn min_on_cell_bounds_a_solved_field_from_below() {
    use crate::solve::{LaplaceSolver, Multigrid};
    let m = crate::grid::generate::random_rectangles(16, 4, 2);
    let f = Multigrid::default().solve(&m, None).unwrap().field;
    for idx in 0..f.grid().len() {
        let (lo, hi) = f.grid().cell_square(idx);
        let mut sampled = f64::INFINITY;
        for a in 0..=16 {
            for b in 0..=16 {
                let x = lo[0] + (hi[0] - lo[0]) * (a as f64 / 16.0) * (1.0 - 1e-12);
                let y = lo[1] + (hi[1] - lo[1]) * (b as f64 / 16.0) * (1.0 - 1e-12);
                sampled = sampled.min(f.value(crate::geometry::point(x, y)));
            }
        }
        let exact = f.min_on_cell(idx);
        assert!(
            exact <= sampled + 1e-12 && sampled - exact <= 1e-9,
            "cell {idx}"
        );
    }
}
