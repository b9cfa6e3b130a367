//! Laplace solver benchmarks: default (multigrid-PCG), SOR and direct on seeded random
//! rectangle workspaces, a warm re-solve after one added obstacle, and the serpentine
//! maze. Besides criterion's timings, each case prints one `STATS` line (iterations,
//! residual, refined cells, stall cells) and the grids are written to
//! `target/laplace-grids/` for `benches/laplace_baseline.py`.

use criterion::{BatchSize, BenchmarkId, Criterion, criterion_group, criterion_main};
use hclbf::grid::generate::{random_rectangles, serpentine_maze};
use hclbf::solve::{Direct, LaplaceSolver, Multigrid, SolveSettings, SolveStats, Sor};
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

/// CPU time of this thread in ms. The machine is shared: wall-clock (criterion) counts
/// the time other processes hold the core, thread CPU time does not.
fn cpu_ms() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; the clock id is a constant.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 * 1e3 + t.tv_nsec as f64 * 1e-6
}

/// Repetitions behind each `STATS` CPU figure.
const CPU_REPS: usize = 10;

/// (median, minimum) thread CPU time (ms) of `reps` runs of `f`. The minimum is the run
/// least disturbed by other processes' cache and memory traffic (CPU time excludes their
/// time on the core, not their contention), so it is the best estimate of the cost on an
/// idle machine; the median shows the spread.
fn median_cpu(reps: usize, mut f: impl FnMut()) -> (f64, f64) {
    let t: Vec<f64> = (0..reps)
        .map(|_| {
            let c = cpu_ms();
            f();
            cpu_ms() - c
        })
        .collect();
    med_min(t)
}

fn med_min(mut t: Vec<f64>) -> (f64, f64) {
    t.sort_by(f64::total_cmp);
    (t[t.len() / 2], t[0])
}

/// `make` builds a fresh solver (so kept hierarchies never make a cold solve warm).
fn report<S: LaplaceSolver>(case: &str, make: impl Fn() -> S, m: &Mask) {
    let s = make().solve(m, None).expect("bench problems are solvable");
    // Independent check of the linear residual: the 5-point stencil straight from the
    // mask and the stored field, not the solver's own residual code.
    let (cpu, cpu_min) = median_cpu(CPU_REPS, || {
        black_box(make().solve(m, None).unwrap());
    });
    eprintln!(
        "STATS {case}: solver={} iterations={} rel_residual={:.2e} check_residual={:.2e} \
         cpu_ms={cpu:.1} cpu_min_ms={cpu_min:.1} deep_cells={} deep_rounds={} unresolved={} \
         stall_cells={}",
        s.stats.solver,
        s.stats.iterations,
        s.stats.relative_residual,
        check_residual(m, &s.field),
        s.stats.deep_cells,
        s.stats.deep_rounds,
        s.stats.unresolved.len(),
        stall_cells(&s.field).len()
    );
}

/// ‖b − A w‖₂ / ‖b‖₂ of the stored W on the free cells joined to a goal, computed here
/// from the mask alone (goal W = 1, unsafe, unreachable and outside W = 0).
fn check_residual(m: &Mask, f: &hclbf::Field) -> f64 {
    let [nx, ny] = m.grid().shape();
    let k = m.kinds();
    let w = f.w_values();
    let reach = hclbf::grid::goal_components(m);
    let (mut rr, mut bb) = (0.0, 0.0);
    for j in 0..ny {
        for i in 0..nx {
            let c = j * nx + i;
            if k[c] != CellKind::Free || !reach[c] {
                continue;
            }
            let (mut b, mut s) = (0.0, 4.0 * w[c]);
            for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                let (a, bj) = (i as i64 + di, j as i64 + dj);
                if a < 0 || bj < 0 || a >= nx as i64 || bj >= ny as i64 {
                    continue;
                }
                let n = bj as usize * nx + a as usize;
                match k[n] {
                    CellKind::Goal => b += 1.0,
                    CellKind::Free if reach[n] => s -= w[n],
                    _ => {}
                }
            }
            rr += (b - s) * (b - s);
            bb += b * b;
        }
    }
    (rr / bb).sqrt()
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
            || Multigrid::new(linear(1e-8)),
            &m,
        );
        g.bench_with_input(BenchmarkId::new("mg_linear_1e-8", n), &m, |b, m| {
            b.iter(|| black_box(Multigrid::new(linear(1e-8)).solve(m, None).unwrap()))
        });
        report(&format!("default/{n}"), Multigrid::default, &m);
        g.bench_with_input(BenchmarkId::new("default", n), &m, |b, m| {
            b.iter(|| black_box(Multigrid::default().solve(m, None).unwrap()))
        });
        if n <= SOR_MAX {
            let sor = Sor::new(linear(1e-8));
            report(&format!("sor_1e-8/{n}"), || sor.clone(), &m);
            g.bench_with_input(BenchmarkId::new("sor_1e-8", n), &m, |b, m| {
                b.iter(|| black_box(sor.solve(m, None).unwrap()))
            });
        }
        if n <= DIRECT_MAX {
            let d = Direct::new(linear(1e-8));
            report(&format!("direct/{n}"), || d.clone(), &m);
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
    // The clone (copying the kept hierarchy) is setup of the benchmark, not of the solve.
    let warm_cpu: Vec<f64> = (0..CPU_REPS)
        .map(|_| {
            let s = primed.clone();
            let c = cpu_ms();
            black_box(s.solve(&m1, Some(&before)).unwrap());
            cpu_ms() - c
        })
        .collect();
    let (warm_cpu, warm_min) = med_min(warm_cpu);
    let (cold_cpu, cold_min) = median_cpu(CPU_REPS, || {
        black_box(Multigrid::new(linear(1e-8)).solve(&m1, None).unwrap());
    });
    // What the warm start buys is the decades its start already has: the iterations
    // gain decades at the cold solve's rate.
    let c = Multigrid::new(linear(1e-8)).solve(&m1, None).unwrap();
    let decades = |s: &SolveStats| (s.initial_residual / s.relative_residual).log10();
    eprintln!(
        "STATS warm/{n}: iterations={} initial_residual={:.2e} rel_residual={:.2e} \
         check_residual={:.2e} decades_per_iteration={:.2} cold_iterations={} \
         cold_decades_per_iteration={:.2} cpu_ms={warm_cpu:.1} cpu_min_ms={warm_min:.1} \
         cold_cpu_ms={cold_cpu:.1} cold_cpu_min_ms={cold_min:.1}",
        w.stats.iterations,
        w.stats.initial_residual,
        w.stats.relative_residual,
        check_residual(&m1, &w.field),
        decades(&w.stats) / w.stats.iterations as f64,
        c.stats.iterations,
        decades(&c.stats) / c.stats.iterations as f64,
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
    report("default_maze/257", Multigrid::default, &maze);
    g.bench_function(BenchmarkId::new("default_maze", 257), |b| {
        b.iter(|| black_box(Multigrid::default().solve(&maze, None).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
