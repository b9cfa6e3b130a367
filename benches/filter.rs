//! Filter step benchmarks: one `filter` call including the field evaluation.
//! Targets: closed form (paper / barrier projection) ≤ 100 ns, clf-cbf QP (closed form since
//! issue 17; clarabel before, ≤ 30 µs) ≤ 2 µs; and the
//! closed loop's steps per second for each filter (scale: cbfpy ≥ 1 kHz, robosuite 20 Hz).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hclbf::filter::analytic::{AxisBox, QuadraticField};
use hclbf::filter::{
    BarrierField, BarrierFilter, ClfCbfFilter, FilterSettings, GridField, PaperFilter,
    SafetyFilter, project_halfspace,
};
use hclbf::grid::{CellKind, Grid, Mask};
use hclbf::io::read_scenario;
use hclbf::scenario::FilterKind;
use hclbf::sim::{Nominal, SimOptions, simulate};
use hclbf::solve::{LaplaceSolver, default_solver};
use hclbf::{Problem, SolvedScenario};

fn radial() -> QuadraticField {
    QuadraticField::radial(
        [0.0, 0.0],
        2.0,
        vec![AxisBox {
            lo: [1.5, -0.5],
            hi: [2.5, 0.5],
        }],
    )
}

fn bench_analytic(c: &mut Criterion) {
    let f = radial();
    let s = FilterSettings::builder()
        .level(0.9 * f.certified_level())
        .dt(0.01)
        .u_max(1.0)
        .build()
        .unwrap();
    // p on the way to the obstacle, nominal pushing into it: the projection is active.
    let p = [1.0, 0.1];
    let u = [1.0, 0.0];
    c.bench_function("halfspace/closed_form", |b| {
        b.iter(|| {
            project_halfspace(
                black_box(u.into()),
                black_box(hclbf::vector(0.5, 0.05)),
                black_box(-0.3),
            )
        })
    });
    let mut paper = PaperFilter::new(s);
    c.bench_function("analytic/paper/projected", |b| {
        b.iter(|| paper.filter(&f, black_box(p.into()), black_box(u.into()), 0.0))
    });
    let mut barrier = BarrierFilter::new(s, &f).unwrap();
    c.bench_function("analytic/barrier/projected", |b| {
        b.iter(|| barrier.filter(&f, black_box(p.into()), black_box(u.into()), 0.0))
    });
    let mut clf = ClfCbfFilter::new(s, &f).unwrap();
    c.bench_function("analytic/clf_cbf/qp", |b| {
        b.iter(|| clf.filter(&f, black_box(p.into()), black_box(u.into()), 0.0))
    });
    // The robot's speed bound (docs/FILTERS.md, "The robot"), below the projected
    // command's speed, so the saturation is active on every call.
    let sb = s.to_builder().speed(0.5).build().unwrap();
    let mut paper = PaperFilter::new(sb);
    c.bench_function("analytic/paper/projected+speed", |b| {
        b.iter(|| paper.filter(&f, black_box(p.into()), black_box(u.into()), 0.0))
    });
    let mut barrier = BarrierFilter::new(sb, &f).unwrap();
    c.bench_function("analytic/barrier/projected+speed", |b| {
        b.iter(|| barrier.filter(&f, black_box(p.into()), black_box(u.into()), 0.0))
    });
}

fn bench_grid(c: &mut Criterion) {
    let grid = Grid::new([0.0, 0.0], 1.0, [64, 64]).unwrap();
    let mut m = Mask::filled(grid, CellKind::Free);
    m.set_rect(20, 0, 24, 40, CellKind::Unsafe);
    m.set_rect(40, 24, 44, 64, CellKind::Unsafe);
    m.set_rect(56, 56, 60, 60, CellKind::Goal);
    let field = default_solver().solve(&m, None).unwrap().field;
    let gf = GridField::new(&field);
    let s = FilterSettings::builder()
        .level(0.98 * gf.certified_level())
        .dt(0.05)
        .u_max(2.0)
        .build()
        .unwrap();
    // Between the second wall and the goal, pushing toward the wall.
    let p = [50.3, 50.2];
    assert!(
        gf.value(p.into()) <= s.level(),
        "bench start must be certified-safe"
    );
    let u = [-3.0, 0.5];
    let mut paper = PaperFilter::new(s);
    c.bench_function("grid/paper", |b| {
        b.iter(|| paper.filter(&gf, black_box(p.into()), black_box(u.into()), 0.0))
    });
    let mut barrier = BarrierFilter::new(s, &gf).unwrap();
    c.bench_function("grid/barrier", |b| {
        b.iter(|| barrier.filter(&gf, black_box(p.into()), black_box(u.into()), 0.0))
    });
    let sb = s.to_builder().speed(1.0).build().unwrap();
    let mut barrier_speed = BarrierFilter::new(sb, &gf).unwrap();
    c.bench_function("grid/barrier+speed", |b| {
        b.iter(|| barrier_speed.filter(&gf, black_box(p.into()), black_box(u.into()), 0.0))
    });
    let mut clf = ClfCbfFilter::new(s, &gf).unwrap();
    c.bench_function("grid/clf_cbf", |b| {
        b.iter(|| clf.filter(&gf, black_box(p.into()), black_box(u.into()), 0.0))
    });
    c.bench_function("grid/value_gradient", |b| {
        b.iter(|| {
            (
                gf.value(black_box(p.into())),
                gf.gradient(black_box(p.into())),
            )
        })
    });
    c.bench_function("grid/value_and_gradient", |b| {
        b.iter(|| gf.value_and_gradient(black_box(p.into())))
    });
}

/// The whole `sim::simulate` loop on the tabletop scenario (80×80 cells, three obstacles),
/// goal policy, from the scenario's first start, a fixed 400 steps (no stop at the goal, so
/// every filter runs the same number of steps): policy, admittance, filter, successor, goal
/// and phase bookkeeping, and the independent trajectory check afterwards. The fields are
/// solved once outside the measurement. Throughput is reported in steps per second.
fn bench_closed_loop(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/tabletop.toml");
    let scenario = read_scenario(std::path::Path::new(path)).unwrap();
    let solved = SolvedScenario::solve(Problem::new(scenario, "tabletop").unwrap()).unwrap();
    let sc = &solved.problem().scenario;
    let start = sc.starts[0];
    const STEPS: usize = 400;
    let mut group = c.benchmark_group("closed_loop/tabletop");
    group.throughput(Throughput::Elements(STEPS as u64));
    for (name, filter) in [
        ("none", FilterKind::None),
        ("paper", FilterKind::Paper),
        ("barrier", FilterKind::Barrier),
        ("clf_cbf", FilterKind::ClfCbf),
    ] {
        let opts = SimOptions {
            filter,
            settings: sc.filter.settings,
            level: sc.filter.level,
            admittance: sc.policy.admittance,
            steps: STEPS,
            stop_at_goal: false,
        };
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut nominal = Nominal::from_config(&sc.policy).unwrap();
                let sim = simulate(&solved, &opts, &mut nominal, black_box(start)).unwrap();
                assert_eq!(sim.steps.len(), STEPS);
                sim
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_analytic, bench_grid, bench_closed_loop);
criterion_main!(benches);
