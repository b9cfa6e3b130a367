//! Discrete maximum principle suite for the Laplace solvers and the stored field.
//!
//! Random workspaces (size, unsafe boxes, goals, optional serpentine corridors) are solved
//! by the default solver and checked against independent references:
//! - bounds: 0 ≤ V ≤ 1, goals exactly 0, unsafe exactly 1;
//! - the 5-point equation at every reachable free cell, evaluated here from the stored
//!   log W, to a relative residual of `REL_RESIDUAL`;
//! - the strict principle on the stored values, checked by a naive neighbour scan, and
//!   steepest descent from every reachable free cell reaching a goal;
//! - free components without a goal, found by a naive fixed-point flood fill;
//! - agreement with the pure sparse direct solve (no log-space refinement) on every cell
//!   the direct solve represents in `f64` (W > 1e-290), and with the pure log-space
//!   relaxation (`LogRelax`) on every cell, to `LOG_TOL` in ln W.

use crate::common;
use hclbf::field::{Descent, Field, descend};
use hclbf::grid::generate::serpentine_maze;
use hclbf::solve::{Direct, LaplaceSolver, LogRelax, Multigrid, SolveSettings};
use hclbf::{CellKind, Grid, Mask, stall_cells, unreachable_free_cells};
use proptest::prelude::*;

/// Relative residual of the stencil equation per cell. Cells resolved by the linear solve
/// have W ≥ 1e-8 with absolute error ≲ 1e-13, so their residuals are ≲ 1e-5; deep cells
/// are solved directly (relative accuracy ~1e-13) against that data.
const REL_RESIDUAL: f64 = 1e-4;
/// Agreement of ln W with the direct solve (relative agreement of W).
const LOG_TOL: f64 = 1e-4;

#[derive(Clone, Debug)]
struct Workspace {
    nx: usize,
    ny: usize,
    rects: Vec<(usize, usize, usize, usize)>,
    goals: Vec<(usize, usize)>,
    /// Serpentine corridor width, if any.
    corridor: Option<usize>,
}

fn workspace() -> impl Strategy<Value = Workspace> {
    (4usize..=48, 4usize..=48).prop_flat_map(|(nx, ny)| {
        let rect = (0..nx, 0..ny, 1..=nx.div_ceil(3), 1..=ny.div_ceil(3));
        (
            Just(nx),
            Just(ny),
            prop::collection::vec(rect, 0..6),
            prop::collection::vec((0..nx, 0..ny), 1..4),
            prop::option::weighted(0.3, 1usize..=3),
        )
            .prop_map(|(nx, ny, rects, goals, corridor)| Workspace {
                nx,
                ny,
                rects,
                goals,
                corridor,
            })
    })
}

fn build(ws: &Workspace) -> Mask {
    let g = Grid::new([-1.0, 0.5], 0.1, [ws.nx, ws.ny]).unwrap();
    let mut m = Mask::filled(g, CellKind::Free);
    if let Some(c) = ws.corridor {
        let period = c + 1;
        for j in (c..ws.ny).step_by(period) {
            let (g0, g1) = if (j / period) % 2 == 0 {
                (ws.nx.saturating_sub(c), ws.nx)
            } else {
                (0, c)
            };
            m.set_rect(0, j, g0, j + 1, CellKind::Unsafe);
            m.set_rect(g1, j, ws.nx, j + 1, CellKind::Unsafe);
        }
    }
    for &(i, j, w, h) in &ws.rects {
        m.set_rect(i, j, i + w, j + h, CellKind::Unsafe);
    }
    // Goals last, so every case has at least one.
    for &(i, j) in &ws.goals {
        m.set_rect(i, j, i + 1, j + 1, CellKind::Goal);
    }
    m
}

/// Neighbours inside the grid (the missing ones are unsafe ghosts).
fn nbrs(nx: usize, ny: usize, c: usize) -> Vec<usize> {
    let (i, j) = (c % nx, c / nx);
    let mut v = Vec::new();
    if i > 0 {
        v.push(c - 1);
    }
    if i + 1 < nx {
        v.push(c + 1);
    }
    if j > 0 {
        v.push(c - nx);
    }
    if j + 1 < ny {
        v.push(c + nx);
    }
    v
}

/// Reachability by a fixed point (independent of the library's depth-first search).
fn naive_reachable(m: &Mask) -> Vec<bool> {
    let [nx, ny] = m.grid().shape();
    let k = m.kinds();
    let mut r: Vec<bool> = k.iter().map(|&k| k == CellKind::Goal).collect();
    loop {
        let mut changed = false;
        for c in 0..k.len() {
            if k[c] == CellKind::Free && !r[c] && nbrs(nx, ny, c).iter().any(|&n| r[n]) {
                r[c] = true;
                changed = true;
            }
        }
        if !changed {
            return r;
        }
    }
}

proptest! {
    #![proptest_config(common::config("counterexamples/proptest/dmp.txt", 64))]

    #[test]
    fn maximum_principle_holds(ws in workspace()) {
        let m = build(&ws);
        let [nx, ny] = m.grid().shape();
        let k = m.kinds();
        let sol = Multigrid::default().solve(&m, None).unwrap();
        let f = &sol.field;
        let (v, lw) = (f.values(), f.log_w());
        let reach = naive_reachable(&m);

        // Bounds and exact boundary values.
        for c in 0..k.len() {
            prop_assert!((0.0..=1.0).contains(&v[c]), "V out of [0,1] at {c}: {}", v[c]);
            match k[c] {
                CellKind::Goal => prop_assert!(v[c] == 0.0 && lw[c] == 0.0),
                CellKind::Unsafe => prop_assert!(v[c] == 1.0 && lw[c] == f64::NEG_INFINITY),
                CellKind::Free => {}
            }
        }

        // Unreachable free cells: naive flood fill, the library's list, and W = 0 there.
        let naive: Vec<usize> = (0..k.len())
            .filter(|&c| k[c] == CellKind::Free && !reach[c])
            .collect();
        prop_assert_eq!(&unreachable_free_cells(&m), &naive);
        prop_assert_eq!(&sol.stats.unreachable, &naive);
        for &c in &naive {
            prop_assert!(lw[c] == f64::NEG_INFINITY);
        }
        prop_assert!(sol.stats.unresolved.is_empty());

        let mut stalls = Vec::new();
        for c in (0..k.len()).filter(|&c| k[c] == CellKind::Free && reach[c]) {
            prop_assert!(lw[c].is_finite() && lw[c] < 0.0, "reachable cell {c} has ln W {}", lw[c]);
            // Stencil equation, scaled by W_c so that it is relative: 4 = Σ W_n / W_c.
            let s: f64 = nbrs(nx, ny, c).iter().map(|&n| (lw[n] - lw[c]).exp()).sum();
            let rel = (4.0 - s).abs() / 4.0;
            prop_assert!(rel <= REL_RESIDUAL, "relative residual {rel:e} at cell {c}");
            // Strict principle on the stored values.
            if !nbrs(nx, ny, c).iter().any(|&n| lw[n] > lw[c] || k[n] == CellKind::Goal) {
                stalls.push(c);
            }
            match descend(f, c) {
                Descent::Goal { at, .. } => prop_assert_eq!(k[at], CellKind::Goal),
                Descent::Stalled { at, .. } => prop_assert!(false, "descent from {c} stalls at {at}"),
            }
        }
        prop_assert!(stalls.is_empty(), "stall cells {:?}", stalls);
        prop_assert_eq!(stall_cells(f), stalls);

        // Agreement with the pure log-space relaxation everywhere, including cells far
        // below the f64 range (it shares no solver code with the default).
        let lr = LogRelax::default().solve(&m, None).unwrap();
        for (c, (&a, &b)) in lw.iter().zip(lr.field.log_w()).enumerate() {
            prop_assert!(a == b || (a - b).abs() <= LOG_TOL, "cell {c}: ln W {a} vs log-relax {b}");
        }

        // Agreement with the plain direct solve where it is representable.
        let plain = SolveSettings::builder().deep_threshold(0.0).build().unwrap();
        let d = Direct::new(plain).solve(&m, None).unwrap();
        for c in (0..k.len()).filter(|&c| k[c] == CellKind::Free && reach[c]) {
            let w = d.field.w_values()[c];
            if w > 1e-290 {
                let e = (lw[c] - w.ln()).abs();
                prop_assert!(e <= LOG_TOL, "cell {c}: ln W {} vs direct {}", lw[c], w.ln());
            }
        }
    }
}

/// Relative stencil residual of every reachable free cell, from the stored log W.
fn max_rel_residual(f: &Field, reach: &[bool]) -> f64 {
    let [nx, ny] = f.grid().shape();
    let (k, lw) = (f.kinds(), f.log_w());
    (0..k.len())
        .filter(|&c| k[c] == CellKind::Free && reach[c])
        .map(|c| {
            let s: f64 = nbrs(nx, ny, c).iter().map(|&n| (lw[n] - lw[c]).exp()).sum();
            (4.0 - s).abs() / 4.0
        })
        .fold(0.0, f64::max)
}

/// The 257² serpentine maze with 3-cell corridors: W spans thousands of decades (it
/// underflows `f64` in most cells), yet the stored field has no stall cell, descent from
/// every free cell reaches the goal, and the stencil holds to `REL_RESIDUAL` everywhere.
#[test]
fn serpentine_maze_has_no_stall_cells() {
    let m = serpentine_maze(257, 3);
    let sol = Multigrid::default().solve(&m, None).unwrap();
    let f = &sol.field;
    let reach = naive_reachable(&m);
    let k = m.kinds();
    let underflow = f
        .w_values()
        .iter()
        .zip(k)
        .filter(|&(&w, &k)| k == CellKind::Free && w == 0.0)
        .count();
    assert!(
        underflow > k.len() / 2,
        "the maze should be deep: only {underflow} cells underflow"
    );
    assert!(stall_cells(f).is_empty());
    // Follow steepest descent (largest neighbour log W, written out here) from every cell,
    // memoising cells already known to reach the goal so the walk costs O(cells).
    let [nx, ny] = m.grid().shape();
    let lw = f.log_w();
    let mut ok: Vec<bool> = k.iter().map(|&k| k == CellKind::Goal).collect();
    for start in (0..k.len()).filter(|&c| k[c] == CellKind::Free) {
        assert!(reach[start]);
        let mut path = vec![];
        let mut at = start;
        while !ok[at] {
            path.push(at);
            let next = nbrs(nx, ny, at)
                .into_iter()
                .filter(|&n| lw[n] > lw[at] || k[n] == CellKind::Goal)
                .max_by(|&a, &b| lw[a].total_cmp(&lw[b]));
            at = next.unwrap_or_else(|| panic!("descent from {start} stalls at {at}"));
        }
        for c in path {
            ok[c] = true;
        }
    }
    let deepest = (0..k.len())
        .filter(|&c| k[c] == CellKind::Free)
        .min_by(|&a, &b| lw[a].total_cmp(&lw[b]))
        .unwrap();
    assert!(matches!(descend(f, deepest), Descent::Goal { .. }));
    let r = max_rel_residual(f, &reach);
    assert!(r <= REL_RESIDUAL, "max relative residual {r:e}");
}
