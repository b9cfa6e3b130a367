//! Prover benchmarks: the whole `prove` of a scenario (every phase and phase change,
//! fields solved beforehand), and the `--max-dt` search. Target: each decided (proved or
//! refuted) in ≤ 60 s on 2 cores.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hclbf::filter::FilterSettings;
use hclbf::prove::{
    FilterKind, Level, ProveSettings, SwitchCheck, Verdict, check_switches, max_dt, prove_phases,
};
use hclbf::{Problem, Scenario, SolvedScenario};

/// The tabletop scenario, its cell size replaced (0.01 → 80 × 80, 0.00625 → 128 × 128).
fn tabletop(cell: &str) -> (SolvedScenario, Vec<SwitchCheck>, ProveSettings) {
    let text =
        std::fs::read_to_string("examples/tabletop.toml").expect("run from the package root");
    let text = text.replace("cell = 0.01", &format!("cell = {cell}"));
    let sc = Scenario::from_toml(&text, "tabletop").unwrap();
    let solved = SolvedScenario::solve(Problem::new(sc, "tabletop").unwrap()).unwrap();
    let s = ProveSettings::new(
        FilterKind::Barrier,
        FilterSettings::builder()
            .dt(0.01)
            .u_max(1.0)
            .build()
            .unwrap(),
    );
    let sw = check_switches(&solved, &s).unwrap();
    (solved, sw, s)
}

/// `hclbf prove --max-dt` with the scenario's own `[filter]` (level auto, u_max 0.1,
/// dt 0.05) for `kind`, as `hclbf certify` runs it (at most `runs` prover runs).
fn scenario_settings(pr: &Problem, kind: FilterKind) -> ProveSettings {
    let cfg = &pr.scenario.filter;
    let mut s = ProveSettings::new(kind, cfg.settings);
    s.level = cfg.level;
    s
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("prove");
    g.sample_size(10);
    for (name, cell) in [("tabletop80", "0.01"), ("tabletop128", "0.00625")] {
        let (solved, sw, base) = tabletop(cell);
        let pr = solved.problem();
        // Default settings (level 0.9, u_max 1): barrier / clf-cbf by the lemma, the box
        // search for comparison (80 × 80 only), paper by the box search.
        let mut cases = vec![
            (FilterKind::Barrier, 0.01, true),
            (FilterKind::ClfCbf, 0.01, true),
            (FilterKind::Paper, 0.2, true),
        ];
        if name == "tabletop80" {
            cases.push((FilterKind::Barrier, 0.01, false));
            cases.push((FilterKind::Paper, 0.01, true));
        }
        for (kind, dt, lemma) in cases {
            let st = FilterSettings::builder().dt(dt).u_max(1.0).build().unwrap();
            let s = ProveSettings {
                filter: kind,
                settings: st,
                level: Level::Fixed(st.level()),
                use_check_lemma: lemma,
                ..base
            };
            let r = prove_phases(&solved, &sw, &s).unwrap();
            // Decided: proved or refuted, never unknown (the benchmark's claim).
            assert_ne!(r.verdict, Verdict::Unknown, "{name} {}", kind.name());
            let method = if lemma || kind == FilterKind::Paper {
                ""
            } else {
                "/box-search"
            };
            g.bench_function(format!("{name}/{}/dt{dt}{method}", kind.name()), |b| {
                b.iter(|| prove_phases(black_box(&solved), &sw, &s).unwrap().verdict)
            });
        }
        g.bench_function(format!("{name}/phase_changes"), |b| {
            b.iter(|| check_switches(black_box(&solved), &base).unwrap().len())
        });
        // --max-dt with the scenario's own [filter]: barrier / clf-cbf are dt-independent
        // (two runs); paper is bracketed (a counterexample at 0.05, then halvings) with the
        // certify budget of 8 runs (80 × 80 only: about 1 s a run).
        let cap = 4.0 * 0.8f64.hypot(0.8) / pr.scenario.filter.settings.u_max();
        let kinds: &[FilterKind] = if name == "tabletop80" {
            &[FilterKind::Barrier, FilterKind::ClfCbf, FilterKind::Paper]
        } else {
            &[FilterKind::Barrier, FilterKind::ClfCbf]
        };
        for &kind in kinds {
            let s = scenario_settings(pr, kind);
            let sw = check_switches(&solved, &s).unwrap();
            let m = max_dt(&solved, &sw, &s, cap, 3, 8).unwrap();
            if kind != FilterKind::Paper {
                assert!(m.dt_independent && m.largest_proved.is_some(), "{m:?}");
            }
            g.bench_function(format!("{name}/max_dt/{}", kind.name()), |b| {
                b.iter(|| {
                    max_dt(black_box(&solved), &sw, &s, cap, 3, 8)
                        .unwrap()
                        .largest_proved
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
