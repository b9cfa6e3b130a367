//! The pipeline every solver shares: linear solve for W, then log-space refinement of
//! the cells where W is too small for the linear solve's absolute accuracy.

use super::alloc::{from_fn, zeroed};
use super::direct::direct_solve;
use super::system::{LinearSolve, Problem};
use super::{Solution, SolveError, SolveSettings, SolveStats};
use crate::field::Field;
use crate::grid::{CellKind, Mask, goal_components};

/// Smallest W (relative to the round's scale) a direct refinement round accepts. The
/// Dirichlet data dropped by underflow is < 1e-307 relative, so accepted cells keep
/// ≥ 50 digits of headroom over it.
const DIRECT_ACCEPT: f64 = 1e-250;

pub(crate) fn run<L: LinearSolve>(
    lin: &L,
    mask: &Mask,
    warm: Option<&Field>,
    settings: &SolveSettings,
) -> Result<Solution, SolveError> {
    if mask.count(CellKind::Goal) == 0 {
        return Err(SolveError::NoGoal);
    }
    if let Some(w) = warm
        && w.grid() != mask.grid()
    {
        return Err(SolveError::WarmGridMismatch);
    }
    let grid = mask.grid();
    let [nx, ny] = grid.shape();
    let kinds = mask.kinds();
    let reach = goal_components(mask);
    let free = from_fn(grid.len(), |c| kinds[c] == CellKind::Free && reach[c]);
    // b_c = number of goal face-neighbours of free cell c, gathered from the goals (few)
    // rather than tested at every cell.
    let mut b = zeroed(grid.len());
    for g in (0..grid.len()).filter(|&c| kinds[c] == CellKind::Goal) {
        for n in neighbors(nx, ny, g) {
            if free[n] {
                b[n] += 1.0;
            }
        }
    }
    let problem = Problem { nx, ny, free, b };
    let x0: Option<Vec<f64>> = warm.map(|f| {
        let w = f.w_values();
        (0..grid.len())
            .map(|c| if problem.free[c] { w[c] } else { 0.0 })
            .collect()
    });
    let out = lin.solve_linear(
        &problem,
        x0.as_deref(),
        settings.tolerance(),
        settings.max_iterations(),
        true,
    )?;

    let (iterations, relative_residual, initial_residual) =
        (out.iterations, out.relative_residual, out.initial_residual);
    // W in place over the linear solution: the boundary values, and free cells clamped
    // to [0, 1] (rounding can leave a hair outside).
    let mut w = out.x;
    for (c, x) in w.iter_mut().enumerate() {
        *x = match kinds[c] {
            CellKind::Goal => 1.0,
            _ if problem.free[c] && *x > 0.0 => x.min(1.0),
            _ => 0.0,
        };
    }
    let mut stats = SolveStats {
        solver: lin.name(),
        iterations,
        relative_residual,
        initial_residual,
        deep_rounds: 0,
        deep_cells: 0,
        unreachable: (0..grid.len())
            .filter(|&c| kinds[c] == CellKind::Free && !reach[c])
            .collect(),
        unresolved: Vec::new(),
    };
    let field = if settings.deep_threshold() > 0.0 {
        let mut log_w = from_fn(w.len(), |c| w[c].ln());
        // Refined (and unresolved) cells carry log W as their primary value.
        for c in refine(lin, &problem, &mut log_w, settings, &mut stats)? {
            w[c] = log_w[c].exp();
        }
        Field::with_log_w(mask, w, log_w)
    } else {
        stats.unresolved = (0..grid.len())
            .filter(|&c| problem.free[c] && w[c] == 0.0)
            .collect();
        Field::from_w(mask, w)
    };
    Ok(Solution { field, stats })
}

/// Re-solve, in rounds, every free cell whose log W is below `ln(deep_threshold)`;
/// returns those cells (whose log W changed).
fn refine<L: LinearSolve>(
    lin: &L,
    p: &Problem,
    log_w: &mut [f64],
    settings: &SolveSettings,
    stats: &mut SolveStats,
) -> Result<Vec<usize>, SolveError> {
    let (nx, ny) = (p.nx, p.ny);
    let cut = settings.deep_threshold().ln();
    let mut deep: Vec<bool> = (0..p.len()).map(|c| p.free[c] && log_w[c] < cut).collect();
    let touched: Vec<usize> = (0..p.len()).filter(|&c| deep[c]).collect();
    let mut remaining = touched.len();
    stats.deep_cells = remaining;
    while remaining > 0 {
        // Bounding box of the deep cells, so each round costs the size of what is left.
        let (mut i0, mut i1, mut j0, mut j1) = (nx, 0, ny, 0);
        for c in (0..p.len()).filter(|&c| deep[c]) {
            let (i, j) = (c % nx, c / nx);
            i0 = i0.min(i);
            i1 = i1.max(i + 1);
            j0 = j0.min(j);
            j1 = j1.max(j + 1);
        }
        let (sx, sy) = (i1 - i0, j1 - j0);
        let global = |si: usize, sj: usize| (j0 + sj) * nx + i0 + si;
        // Each 4-connected piece of the deep region gets its own scale: the largest log W
        // bordering it. Pieces are decoupled in the linear system, so one solve serves all,
        // and a pocket far below another is not flushed to zero by the other's scale.
        let (comp, scales) = deep_components(nx, ny, &deep, log_w);
        if scales.iter().all(|&s| s == f64::NEG_INFINITY) {
            break;
        }
        let mut sub = Problem {
            nx: sx,
            ny: sy,
            free: vec![false; sx * sy],
            b: vec![0.0; sx * sy],
        };
        for sj in 0..sy {
            for si in 0..sx {
                let c = global(si, sj);
                if deep[c] {
                    let k = sj * sx + si;
                    sub.free[k] = true;
                    sub.b[k] = neighbors(nx, ny, c)
                        .filter(|&n| !deep[n])
                        .map(|n| (log_w[n] - scales[comp[c]]).exp())
                        .sum();
                }
            }
        }
        let (x, accept) = if remaining <= settings.direct_limit() {
            (direct_solve(&sub)?.x, DIRECT_ACCEPT)
        } else {
            let out = lin.solve_linear(
                &sub,
                None,
                settings.tolerance(),
                settings.max_iterations(),
                false,
            )?;
            (out.x, settings.deep_threshold())
        };
        let mut progressed = 0;
        for sj in 0..sy {
            for si in 0..sx {
                let c = global(si, sj);
                let v = x[sj * sx + si];
                if deep[c] && v >= accept {
                    log_w[c] = scales[comp[c]] + v.min(1.0).ln();
                    deep[c] = false;
                    progressed += 1;
                }
            }
        }
        stats.deep_rounds += 1;
        remaining -= progressed;
        if progressed == 0 {
            break;
        }
    }
    stats.unresolved = (0..p.len()).filter(|&c| deep[c]).collect();
    for &c in &stats.unresolved {
        log_w[c] = f64::NEG_INFINITY;
    }
    Ok(touched)
}

/// Label the 4-connected pieces of `deep` and give each the largest log W of the
/// non-deep cells bordering it.
fn deep_components(nx: usize, ny: usize, deep: &[bool], log_w: &[f64]) -> (Vec<usize>, Vec<f64>) {
    let mut comp = vec![usize::MAX; deep.len()];
    let mut scales = Vec::new();
    let mut stack = Vec::new();
    for start in 0..deep.len() {
        if !deep[start] || comp[start] != usize::MAX {
            continue;
        }
        let id = scales.len();
        let mut scale = f64::NEG_INFINITY;
        comp[start] = id;
        stack.push(start);
        while let Some(c) = stack.pop() {
            for n in neighbors(nx, ny, c) {
                if !deep[n] {
                    scale = scale.max(log_w[n]);
                } else if comp[n] == usize::MAX {
                    comp[n] = id;
                    stack.push(n);
                }
            }
        }
        scales.push(scale);
    }
    (comp, scales)
}

fn neighbors(nx: usize, ny: usize, c: usize) -> impl Iterator<Item = usize> {
    let (i, j) = (c % nx, c / nx);
    [
        (i > 0).then(|| c - 1),
        (i + 1 < nx).then(|| c + 1),
        (j > 0).then(|| c - nx),
        (j + 1 < ny).then(|| c + nx),
    ]
    .into_iter()
    .flatten()
}
