#!/usr/bin/env python3
"""SciPy / PyAMG baseline for benches/laplace.rs, on exactly the same grids.

Run `cargo bench --bench laplace` first: it writes target/laplace-grids/<name>.txt
(first line "nx ny", then ny rows of nx characters: '.' free, 'G' goal, '#' unsafe;
row j is y index j). Then:

    python3 -m venv .venv-bench && .venv-bench/bin/pip install -r benches/requirements-bench.txt
    .venv-bench/bin/python benches/laplace_baseline.py

The system is the one the Rust solvers solve: unknown W = 1 - V on free cells,
4 W_c - sum(free neighbours W_n) = number of goal neighbours (ghosts and unsafe are 0).
Reported per grid and method: wall time and process CPU time (best of `REPEATS`, setup +
solve; the machine is shared, and CPU time does not count the time other processes hold
the core), iterations,
relative residual, cells with V >= 1 in float64 (W <= 1.1e-16 stored as V = 1 - W),
cells with W <= 0, and stall cells (free cells reachable from a goal with no
4-neighbour of strictly larger W).
"""

import os
import sys
import time

# One thread, like the Rust side (set before NumPy loads its BLAS).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
import pyamg
import scipy.sparse as sp
import scipy.sparse.csgraph as csg
import scipy.sparse.linalg as spla

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "target", "laplace-grids")
REPEATS = 3
TOL = 1e-8
# SuperLU on more unknowns than this takes minutes and many GB: skipped, and said so.
SPSOLVE_MAX = 1100 * 1100


def load(name):
    with open(os.path.join(ROOT, name + ".txt")) as f:
        nx, ny = map(int, f.readline().split())
        rows = [f.readline().rstrip("\n") for _ in range(ny)]
    g = np.array([list(r) for r in rows])
    assert g.shape == (ny, nx)
    return g  # g[j, i]


def system(g):
    ny, nx = g.shape
    free = (g == ".").ravel()
    goal = (g == "G").ravel()
    idx = np.arange(nx * ny).reshape(ny, nx)
    pairs = [(idx[:, :-1].ravel(), idx[:, 1:].ravel()), (idx[:-1, :].ravel(), idx[1:, :].ravel())]
    adj = []
    for a, b in pairs:
        adj.append((a, b))
        adj.append((b, a))
    src = np.concatenate([a for a, _ in adj])
    dst = np.concatenate([b for _, b in adj])
    # Reachability of free cells from goals through free cells.
    keep = (free[src] | goal[src]) & (free[dst] | goal[dst])
    graph = sp.coo_matrix((np.ones(keep.sum()), (src[keep], dst[keep])), shape=(nx * ny,) * 2).tocsr()
    ncomp, labels = csg.connected_components(graph, directed=False)
    goal_labels = np.unique(labels[goal])
    reach = free & np.isin(labels, goal_labels)
    number = -np.ones(nx * ny, dtype=np.int64)
    cells = np.flatnonzero(reach)
    number[cells] = np.arange(len(cells))
    m = (reach[src]) & (reach[dst])
    rows = np.concatenate([number[cells], number[src[m]]])
    cols = np.concatenate([number[cells], number[dst[m]]])
    vals = np.concatenate([np.full(len(cells), 4.0), -np.ones(m.sum())])
    a = sp.csr_matrix((vals, (rows, cols)), shape=(len(cells),) * 2)
    gb = reach[dst] & goal[src]
    b = np.bincount(number[dst[gb]], minlength=len(cells)).astype(float)
    return a, b, cells, reach, goal, (src, dst)


def stalls(w_full, reach, adj):
    src, dst = adj
    best = np.full(len(w_full), -np.inf)
    np.maximum.at(best, dst, w_full[src])
    return int(np.sum(reach & ~(best > w_full)))


def report(name, method, t, it, a, b, x, cells, reach, goal, adj, cpu=float("nan")):
    res = np.linalg.norm(b - a @ x) / np.linalg.norm(b)
    w = np.zeros(len(reach))
    w[goal] = 1.0
    w[cells] = x
    v = 1.0 - x
    print(
        f"{name:10s} {method:10s} time={t * 1e3:10.1f} ms  cpu={cpu * 1e3:10.1f} ms  "
        f"it={it:4d}  rel_res={res:.1e}  "
        f"V>=1: {int(np.sum(v >= 1.0)):8d}  W<=0: {int(np.sum(x <= 0)):8d}  "
        f"stall={stalls(w, reach, adj):8d}  cells={len(reach)}",
        flush=True,
    )


def main(names):
    for name in names:
        try:
            g = load(name)
        except FileNotFoundError:
            print(f"{name}: no grid file (run cargo bench --bench laplace first)")
            continue
        a, b, cells, reach, goal, adj = system(g)
        if len(cells) <= SPSOLVE_MAX:
            best, best_cpu = np.inf, np.inf
            for _ in range(REPEATS):
                t0, c0 = time.perf_counter(), time.process_time()
                x = spla.spsolve(a.tocsc(), b)
                best = min(best, time.perf_counter() - t0)
                best_cpu = min(best_cpu, time.process_time() - c0)
            report(name, "spsolve", best, 1, a, b, x, cells, reach, goal, adj, best_cpu)
        else:
            print(f"{name:10s} spsolve    skipped ({len(cells)} unknowns > {SPSOLVE_MAX})")
        best, best_cpu, its = np.inf, np.inf, 0
        for _ in range(REPEATS):
            t0, c0 = time.perf_counter(), time.process_time()
            ml = pyamg.ruge_stuben_solver(a)
            residuals = []
            x = ml.solve(b, tol=TOL, accel="cg", residuals=residuals)
            el = time.perf_counter() - t0
            best_cpu = min(best_cpu, time.process_time() - c0)
            if el < best:
                best, its = el, len(residuals) - 1
        report(name, "pyamg-rs", best, its, a, b, x, cells, reach, goal, adj, best_cpu)


if __name__ == "__main__":
    main(sys.argv[1:] or ["rect64", "rect256", "rect1024", "rect2048", "maze257"])
