//! Prover benchmarks: the whole `prove` of a scenario (every phase and phase change,
//! fields solved beforehand). Target: each decided (proved or refuted) in ≤ 60 s on 2 cores.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hclbf::filter::FilterSettings;
use hclbf::prove::{
    FilterKind, ProveSettings, SolvedPhase, SwitchCheck, Verdict, check_switches, prove_phases,
    solve_phases,
};
use hclbf::{Problem, Scenario};

/// The tabletop scenario, its cell size replaced (0.01 → 80 × 80, 0.00625 → 128 × 128).
fn tabletop(cell: &str) -> (Vec<SolvedPhase>, Vec<SwitchCheck>, ProveSettings) {
    let text =
        std::fs::read_to_string("examples/tabletop.toml").expect("run from the package root");
    let text = text.replace("cell = 0.01", &format!("cell = {cell}"));
    let sc = Scenario::from_toml(&text, "tabletop").unwrap();
    let pr = Problem::new(sc, "tabletop").unwrap();
    let phases = solve_phases(&pr).unwrap();
    let s = ProveSettings::new(FilterKind::Barrier, FilterSettings::default());
    let sw = check_switches(&phases, &s).unwrap();
    (phases, sw, s)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("prove");
    g.sample_size(10);
    for (name, cell) in [("tabletop80", "0.01"), ("tabletop128", "0.00625")] {
        let (phases, sw, base) = tabletop(cell);
        for (kind, dt) in [
            (FilterKind::Barrier, 0.01),
            (FilterKind::ClfCbf, 0.01),
            (FilterKind::Paper, 0.2),
        ] {
            let st = FilterSettings::builder().dt(dt).build().unwrap();
            let s = ProveSettings {
                filter: kind,
                settings: st,
                ..base
            };
            let r = prove_phases(&phases, &sw, &s).unwrap();
            // Decided: proved or refuted, never unknown (the benchmark's claim).
            assert_ne!(r.verdict, Verdict::Unknown, "{name} {}", kind.name());
            g.bench_function(format!("{name}/{}/dt{dt}", kind.name()), |b| {
                b.iter(|| prove_phases(black_box(&phases), &sw, &s).unwrap().verdict)
            });
        }
        g.bench_function(format!("{name}/phase_changes"), |b| {
            b.iter(|| check_switches(black_box(&phases), &base).unwrap().len())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
