//! Analytic and cross-solver checks of the solvers.

use super::*;
use crate::field::stall_cells;
use crate::grid::{CellKind, Grid, Mask, generate};

/// Stated accuracy of the stored log W (= relative accuracy of W): cells resolved by the
/// linear solve have W ≥ 1e-6 and absolute error ≲ 1e-11 at the default tolerance.
const LOG_TOL: f64 = 1e-5;

/// ln sinh(y) for y > 0 without overflow.
fn ln_sinh(y: f64) -> f64 {
    y + (-(-2.0 * y).exp()).ln_1p() - std::f64::consts::LN_2
}

/// A 1×L strip (ghost walls on both long sides) with the goal at cell 0: the discrete
/// solution is W_i = sinh((L−i)κ)/sinh(Lκ) with cosh κ = 2, the ghost at i = L.
fn strip(len: usize) -> Mask {
    let g = Grid::new([0.0, 0.0], 1.0, [len, 1]).unwrap();
    let mut m = Mask::filled(g, CellKind::Free);
    m.set(0, CellKind::Goal).unwrap();
    m
}

fn strip_exact(len: usize, i: usize) -> f64 {
    let k = 2f64.acosh();
    ln_sinh((len - i) as f64 * k) - ln_sinh(len as f64 * k)
}

#[test]
fn strip_matches_analytic_solution_in_log_space() {
    // W reaches e^-1300 here, far below the f64 range: only log W can hold it.
    let len = 1000;
    let m = strip(len);
    for solver in [
        &Multigrid::default() as &dyn LaplaceSolver,
        &Direct::default(),
        &Sor::default(),
    ] {
        let s = solver.solve(&m, None).unwrap();
        let lw = s.field.log_w();
        for (i, &l) in lw.iter().enumerate().skip(1) {
            let e = strip_exact(len, i);
            // Relative accuracy of W, i.e. absolute accuracy of ln W.
            assert!(
                (l - e).abs() <= LOG_TOL,
                "{}: cell {i}: {} vs {e}",
                s.stats.solver,
                l
            );
        }
        assert!(stall_cells(&s.field).is_empty());
        assert!(s.stats.unresolved.is_empty());
    }
}

#[test]
fn channel_with_goal_column_is_mirror_symmetric_and_monotone() {
    // No cell-centred problem with unsafe ghosts has an exactly linear solution (the side
    // walls always absorb), so the 1-D-like checks are: symmetry about the channel axis,
    // strict decrease of W away from the goal column, and agreement with the direct solve.
    let (nx, ny) = (40, 9);
    let g = Grid::new([0.0, 0.0], 0.25, [nx, ny]).unwrap();
    let mut m = Mask::filled(g, CellKind::Free);
    m.set_rect(0, 0, 1, ny, CellKind::Goal);
    let s = Multigrid::default().solve(&m, None).unwrap();
    let d = Direct::default().solve(&m, None).unwrap();
    let (lw, ld) = (s.field.log_w(), d.field.log_w());
    for j in 0..ny {
        for i in 1..nx {
            let c = j * nx + i;
            let mirror = (ny - 1 - j) * nx + i;
            assert!((ld[c] - ld[mirror]).abs() <= 1e-12, "symmetry at {i},{j}");
            assert!(
                (lw[c] - ld[c]).abs() <= LOG_TOL,
                "default vs direct at {i},{j}"
            );
            if i + 1 < nx {
                assert!(lw[c] > lw[c + 1], "monotone in x at {i},{j}");
            }
        }
    }
}

#[test]
fn strip_satisfies_the_discrete_equation_to_rounding() {
    let len = 50;
    let s = Direct::default().solve(&strip(len), None).unwrap();
    let w = s.field.w_values();
    for i in 1..len - 1 {
        let lhs = 4.0 * w[i];
        let rhs = w[i - 1] + w[i + 1];
        assert!((lhs - rhs).abs() <= 1e-13 * lhs, "cell {i}");
    }
}

#[test]
fn symmetric_problem_has_symmetric_solution() {
    let n = 33;
    let g = Grid::new([0.0, 0.0], 1.0, [n, n]).unwrap();
    let mut m = Mask::filled(g, CellKind::Free);
    m.set(16 * n + 16, CellKind::Goal).unwrap();
    m.set_rect(5, 5, 10, 10, CellKind::Unsafe);
    m.set_rect(23, 5, 28, 10, CellKind::Unsafe);
    m.set_rect(5, 23, 10, 28, CellKind::Unsafe);
    m.set_rect(23, 23, 28, 28, CellKind::Unsafe);
    let s = Multigrid::default().solve(&m, None).unwrap();
    let lw = s.field.log_w();
    for j in 0..n {
        for i in 0..n {
            let a = lw[j * n + i];
            for b in [
                lw[j * n + (n - 1 - i)],
                lw[i * n + j],
                lw[(n - 1 - j) * n + i],
            ] {
                assert!(a == b || (a - b).abs() <= LOG_TOL, "({i},{j}): {a} vs {b}");
            }
        }
    }
}

#[test]
fn solvers_agree_on_random_rectangles() {
    let m = generate::random_rectangles(96, 20, 3);
    let d = Direct::default().solve(&m, None).unwrap();
    let mg = Multigrid::default().solve(&m, None).unwrap();
    let sor = Sor::default().solve(&m, None).unwrap();
    for (c, &l) in d.field.log_w().iter().enumerate() {
        for other in [&mg, &sor] {
            let o = other.field.log_w()[c];
            assert!(
                l == o || (l - o).abs() <= LOG_TOL,
                "{}: cell {c}: {l} vs {o}",
                other.stats.solver
            );
        }
    }
    assert!(mg.stats.relative_residual <= SolveSettings::DEFAULT_TOLERANCE);
}

#[test]
fn warm_start_reuses_the_previous_field() {
    let mut m = generate::random_rectangles(128, 20, 5);
    let cold = Multigrid::default().solve(&m, None).unwrap();
    let free = m
        .kinds()
        .iter()
        .rposition(|&k| k == CellKind::Free)
        .unwrap();
    m.set(free, CellKind::Unsafe).unwrap();
    let warm = Multigrid::default().solve(&m, Some(&cold.field)).unwrap();
    let again = Multigrid::default().solve(&m, None).unwrap();
    assert!(warm.stats.iterations <= again.stats.iterations);
    for (a, b) in warm.field.log_w().iter().zip(again.field.log_w()) {
        assert!(a == b || (a - b).abs() <= LOG_TOL);
    }
}

/// ‖b − A w₀‖₂ / ‖b‖₂ of the start a warm solve takes from `old`, by a direct loop
/// over the 5-point stencil (the reference for `initial_residual`).
fn start_residual(m: &Mask, old: &crate::field::Field) -> f64 {
    let [nx, ny] = m.grid().shape();
    let (kinds, reach, w) = (m.kinds(), crate::grid::goal_components(m), old.w_values());
    let free = |i: usize, j: usize| kinds[j * nx + i] == CellKind::Free && reach[j * nx + i];
    let (mut rr, mut bb) = (0.0f64, 0.0f64);
    for j in 0..ny {
        for i in 0..nx {
            if !free(i, j) {
                continue;
            }
            let (mut b, mut aw) = (0.0, 4.0 * w[j * nx + i]);
            let nbs = [
                (i > 0).then(|| (i - 1, j)),
                (i + 1 < nx).then(|| (i + 1, j)),
                (j > 0).then(|| (i, j - 1)),
                (j + 1 < ny).then(|| (i, j + 1)),
            ];
            for (a, c) in nbs.into_iter().flatten() {
                if kinds[c * nx + a] == CellKind::Goal {
                    b += 1.0;
                } else if free(a, c) {
                    aw -= w[c * nx + a];
                }
            }
            rr += (b - aw) * (b - aw);
            bb += b * b;
        }
    }
    (rr / bb).sqrt()
}

#[test]
fn initial_residual_is_that_of_the_start() {
    let mut m = generate::random_rectangles(96, 12, 11);
    let linear = SolveSettings::builder()
        .deep_threshold(0.0)
        .build()
        .unwrap();
    let cold = Multigrid::new(linear).solve(&m, None).unwrap();
    for s in [
        &cold,
        &Sor::default().solve(&m, None).unwrap(),
        &Direct::default().solve(&m, None).unwrap(),
    ] {
        // From zero the residual is b itself.
        assert!(
            (s.stats.initial_residual - 1.0).abs() <= 1e-12,
            "{:?}",
            s.stats
        );
    }
    // The first free cell turns unsafe: the old field is a good but inexact start.
    let free = m.kinds().iter().position(|&k| k == CellKind::Free).unwrap();
    m.set(free, CellKind::Unsafe).unwrap();
    let expect = start_residual(&m, &cold.field);
    assert!(expect > 1e-9 && expect < 1e-1, "{expect}");
    for s in [
        Multigrid::new(linear).solve(&m, Some(&cold.field)).unwrap(),
        Sor::default().solve(&m, Some(&cold.field)).unwrap(),
    ] {
        let got = s.stats.initial_residual;
        // Two summation orders of the same norm: rounding only.
        assert!(
            (got - expect).abs() <= 1e-9 * expect,
            "{}: {got} vs {expect}",
            s.stats.solver
        );
    }
}

#[test]
fn errors_are_reported() {
    let g = Grid::new([0.0, 0.0], 1.0, [4, 4]).unwrap();
    let m = Mask::filled(g, CellKind::Free);
    assert_eq!(
        Multigrid::default().solve(&m, None).unwrap_err(),
        SolveError::NoGoal
    );
    assert!(SolveSettings::builder().tolerance(0.0).build().is_err());
    assert!(
        SolveSettings::builder()
            .deep_threshold(1.0)
            .build()
            .is_err()
    );
    assert!(SolveSettings::builder().max_iterations(0).build().is_err());
    let tiny = SolveSettings::builder().max_iterations(1).build().unwrap();
    let m = generate::random_rectangles(64, 5, 1);
    assert!(matches!(
        Sor::new(tiny).solve(&m, None),
        Err(SolveError::NotConverged { .. })
    ));
}

#[test]
fn log_relaxation_agrees_with_the_default_on_a_deep_maze() {
    // W falls to ~e^-400 along this maze: only log-space methods represent it; the two
    // share no code beyond the mask.
    let m = generate::serpentine_maze(41, 2);
    let reference = LogRelax::default().solve(&m, None).unwrap();
    let s = Multigrid::default().solve(&m, None).unwrap();
    let (a, b) = (s.field.log_w(), reference.field.log_w());
    assert!(
        b.iter()
            .copied()
            .filter(|l| l.is_finite())
            .fold(0.0, f64::min)
            < -300.0
    );
    for c in 0..a.len() {
        assert!(
            a[c] == b[c] || (a[c] - b[c]).abs() <= LOG_TOL,
            "cell {c}: {} vs {}",
            a[c],
            b[c]
        );
    }
    assert!(stall_cells(&reference.field).is_empty());
}

#[test]
fn log_relaxation_matches_the_strip() {
    let len = 300;
    let s = LogRelax::default().solve(&strip(len), None).unwrap();
    for (i, &l) in s.field.log_w().iter().enumerate().skip(1) {
        assert!((l - strip_exact(len, i)).abs() <= LOG_TOL, "cell {i}");
    }
}

#[test]
fn free_cell_enclosed_by_goals_is_not_a_stall() {
    // W = 1 exactly there: no neighbour is strictly larger, yet a goal is one step away.
    let g = Grid::new([0.0, 0.0], 1.0, [5, 5]).unwrap();
    let mut m = Mask::filled(g, CellKind::Free);
    for c in [7, 11, 13, 17] {
        m.set(c, CellKind::Goal).unwrap();
    }
    for solver in [
        &Multigrid::default() as &dyn LaplaceSolver,
        &Direct::default(),
        &LogRelax::default(),
    ] {
        let s = solver.solve(&m, None).unwrap();
        assert!((s.field.log_w()[12]).abs() <= 1e-12, "{}", s.stats.solver);
        assert!(stall_cells(&s.field).is_empty(), "{}", s.stats.solver);
        assert!(matches!(
            crate::field::descend(&s.field, 12),
            crate::field::Descent::Goal { steps: 1, .. }
        ));
    }
}
