//! Laplace solver benchmarks: default (multigrid-PCG), SOR and direct on seeded random
//! rectangle workspaces, a warm re-solve after one added obstacle, and the serpentine
//! maze. Besides criterion's timings, each case prints one `STATS` line (iterations,
//! residual, refined cells, stall cells) and the grids are written to
//! `target/laplace-grids/` for `benches/laplace_baseline.py`.

use criterion::{BatchSize, BenchmarkId, Criterion, criterion_group, criterion_main};
use hclbf::grid::generate::{random_rectangles, serpentine_maze};
use hclbf::solve::{Direct, LaplaceSolver, Multigrid, SolveSettings, Sor};
use hclbf::{CellKind, Mask, stall_cells};
use std::hint::black_box;
use std::time::Duration;

const SIZES: [usize; 4] = [64, 256, 1024, 2048];
const SEED: u64 = 42;
/// SOR needs O(n) sweeps: beyond this side a solve takes more than ~30 s.
const SOR_MAX: usize = 256;
/// Sparse Cholesky beyond this side takes more than ~30 s for criterion's samples.
const DIRECT_MAX: usize = 1024;

fn write_grid(name: &str, m: &Mask) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/laplace-grids");
    std::fs::create_dir_all(&dir).expect("create target/laplace-grids");
    let [nx, ny] = m.grid().shape();
    let mut s = format!("{nx} {ny}\n");
    for j in 0..ny {
        for i in 0..nx {
            s.push(match m.kinds()[j * nx + i] {
                CellKind::Free => '.',
                CellKind::Goal => 'G',
                CellKind::Unsafe => '#',
            });
        }
        s.push('\n');
    }
    std::fs::write(dir.join(format!("{name}.txt")), s).expect("write grid");
}

fn report(case: &str, solver: &dyn LaplaceSolver, m: &Mask) {
    let s = solver.solve(m, None).expect("bench problems are solvable");
    eprintln!(
        "STATS {case}: solver={} iterations={} rel_residual={:.2e} deep_cells={} deep_rounds={} \
         unresolved={} stall_cells={}",
        s.stats.solver,
        s.stats.iterations,
        s.stats.relative_residual,
        s.stats.deep_cells,
        s.stats.deep_rounds,
        s.stats.unresolved.len(),
        stall_cells(&s.field).len()
    );
}

fn linear(tol: f64) -> SolveSettings {
    SolveSettings::builder()
        .tolerance(tol)
        .deep_threshold(0.0)
        .build()
        .expect("valid settings")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("laplace");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for n in SIZES {
        let m = random_rectangles(n, 40, SEED);
        write_grid(&format!("rect{n}"), &m);
        // A fresh solver per iteration: the kept hierarchy must not make cold solves warm.
        report(
            &format!("mg_linear_1e-8/{n}"),
            &Multigrid::new(linear(1e-8)),
            &m,
        );
        g.bench_with_input(BenchmarkId::new("mg_linear_1e-8", n), &m, |b, m| {
            b.iter(|| black_box(Multigrid::new(linear(1e-8)).solve(m, None).unwrap()))
        });
        report(&format!("default/{n}"), &Multigrid::default(), &m);
        g.bench_with_input(BenchmarkId::new("default", n), &m, |b, m| {
            b.iter(|| black_box(Multigrid::default().solve(m, None).unwrap()))
        });
        if n <= SOR_MAX {
            let sor = Sor::new(linear(1e-8));
            report(&format!("sor_1e-8/{n}"), &sor, &m);
            g.bench_with_input(BenchmarkId::new("sor_1e-8", n), &m, |b, m| {
                b.iter(|| black_box(sor.solve(m, None).unwrap()))
            });
        }
        if n <= DIRECT_MAX {
            let d = Direct::new(linear(1e-8));
            report(&format!("direct/{n}"), &d, &m);
            g.bench_with_input(BenchmarkId::new("direct", n), &m, |b, m| {
                b.iter(|| black_box(d.solve(m, None).unwrap()))
            });
        }
    }

    // Warm re-solve after one added obstacle, against a cold solve of the same mask. The
    // warm solver is a clone of one that solved the old mask (its kept hierarchy is then
    // updated locally), and CG starts from the old field.
    let n = 1024;
    let m0 = random_rectangles(n, 40, SEED);
    let primed = Multigrid::new(linear(1e-8));
    let before = primed.solve(&m0, None).unwrap().field;
    let mut m1 = m0.clone();
    m1.set_rect(n / 2, n / 3, n / 2 + 8, n / 3 + 8, CellKind::Unsafe);
    let w = primed.clone().solve(&m1, Some(&before)).unwrap();
    eprintln!(
        "STATS warm/{n}: iterations={} rel_residual={:.2e}",
        w.stats.iterations, w.stats.relative_residual
    );
    g.bench_function(BenchmarkId::new("mg_linear_warm_obstacle", n), |b| {
        b.iter_batched(
            || primed.clone(),
            |s| black_box(s.solve(&m1, Some(&before)).unwrap()),
            BatchSize::LargeInput,
        )
    });
    g.bench_function(BenchmarkId::new("mg_linear_cold_obstacle", n), |b| {
        b.iter(|| black_box(Multigrid::new(linear(1e-8)).solve(&m1, None).unwrap()))
    });

    let maze = serpentine_maze(257, 3);
    write_grid("maze257", &maze);
    report("default_maze/257", &Multigrid::default(), &maze);
    g.bench_function(BenchmarkId::new("default_maze", 257), |b| {
        b.iter(|| black_box(Multigrid::default().solve(&maze, None).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
