//! Offline STL robustness throughput.
//!
//! Group `stl_1e6`: the three headline formulas over 10^6 samples (period 1 s).
//! Group `stl_window`: the G/F and U formulas with windows 10, 100, 1000 and 10000 samples,
//! to show that the time per sample does not grow with the window.
//!
//! The trace is the AR(1) walk of [`ar1_trace`], bit-for-bit the one that
//! `benches/rtamt_baseline.py` feeds RTAMT (same integer generator, same seed, same f64
//! operations), so `benches/compare_stl.sh` compares like with like.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use hclbf::stl::{self, Trace};

/// Seed of the benchmark trace; `benches/rtamt_baseline.py` uses the same one.
const SEED: u64 = 0x5EED;
/// Samples per benchmark trace.
const N: usize = 1_000_000;

/// `x[k+1] = 0.99 x[k] + 0.1 u[k]`, `u` uniform in [-1, 1) from SplitMix64: a slowly
/// wandering signal (stationary std ~0.4) that crosses the thresholds -0.5, 0 and 0.5
/// often, so neither the predicates nor the windows are trivially constant.
fn ar1_trace(n: usize) -> Trace {
    let mut state = SEED;
    let mut x = 0.0f64;
    let mut xs = Vec::with_capacity(n);
    for _ in 0..n {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        let u = (z >> 11) as f64 * (1.0 / (1u64 << 53) as f64) * 2.0 - 1.0;
        x = 0.99 * x + 0.1 * u;
        xs.push(x);
    }
    Trace::new(1.0, vec![("x".to_string(), xs)]).expect("finite AR(1) trace")
}

fn bench_formula(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: BenchmarkId,
    src: &str,
    trace: &Trace,
) {
    let f = stl::parse(src).unwrap_or_else(|e| panic!("benchmark formula `{src}`: {e}"));
    group.bench_function(id, |b| {
        b.iter(|| stl::robustness(black_box(&f), black_box(trace)).expect("evaluable"))
    });
}

/// The headline formulas; `benches/rtamt_baseline.py` and `benches/compare_stl.sh` use the
/// same names.
const HEADLINE: [(&str, &str); 3] = [
    ("and", "(x<0.5) and (x>-0.5)"),
    (
        "always_implies_eventually",
        "G[0,1000]((x>0.5) -> F[0,100](x<0.0))",
    ),
    ("until", "(x<0.5) U[0,1000] (x<0.0)"),
];

fn configure<'a>(
    c: &'a mut Criterion,
    name: &str,
) -> criterion::BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut group = c.benchmark_group(name);
    // One evaluation takes milliseconds and varies little: 10 samples over ~2 s each keep
    // the whole bench under two minutes on two cores.
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .throughput(Throughput::Elements(N as u64));
    group
}

fn headline(c: &mut Criterion) {
    let trace = ar1_trace(N);
    let mut group = configure(c, "stl_1e6");
    for (name, src) in HEADLINE {
        bench_formula(&mut group, BenchmarkId::from_parameter(name), src, &trace);
    }
    group.finish();
}

fn window_independence(c: &mut Criterion) {
    let trace = ar1_trace(N);
    let mut group = configure(c, "stl_window");
    for w in [10u32, 100, 1000, 10_000] {
        let gf = format!("G[0,{w}]((x>0.5) -> F[0,{}](x<0.0))", w / 10);
        bench_formula(&mut group, BenchmarkId::new("G_F", w), &gf, &trace);
        let u = format!("(x<0.5) U[0,{w}] (x<0.0)");
        bench_formula(&mut group, BenchmarkId::new("U", w), &u, &trace);
    }
    group.finish();
}

criterion_group!(benches, headline, window_independence);
criterion_main!(benches);
