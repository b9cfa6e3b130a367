//! Soundness of `hclbf::prove` on hand-made cases whose answer is known analytically.

use hclbf::filter::FilterSettings;
use hclbf::prove::{
    FilterKind, Limits, ProveError, ProveSettings, SwitchVerdict, check_switch, prove_field, replay,
};
use hclbf::{
    CellKind, Direct, Field, Grid, LaplaceSolver, Mask, Problem, Scenario, SolvedScenario,
};

fn solve(mask: &Mask) -> Field {
    Direct::default().solve(mask, None).unwrap().field
}

/// A 12 × 12 grid of 0.1 cells, goal block in the middle, no unsafe cells.
fn open_field() -> Field {
    let g = Grid::new([0.0, 0.0], 0.1, [12, 12]).unwrap();
    let mut m = Mask::filled(g, CellKind::Free);
    m.set_rect(5, 5, 7, 7, CellKind::Goal);
    solve(&m)
}

/// The mask of [`wall_field`]: a 16 × 6 grid, goal on the right, a one-cell wall at column
/// 8 with a gap in the top row.
fn wall_mask() -> Mask {
    let g = Grid::new([0.0, 0.0], 0.1, [16, 6]).unwrap();
    let mut m = Mask::filled(g, CellKind::Free);
    m.set_rect(14, 0, 16, 6, CellKind::Goal);
    m.set_rect(8, 0, 9, 5, CellKind::Unsafe);
    m
}

fn wall_field() -> Field {
    solve(&wall_mask())
}

/// The wall as a scenario (the prover's Δt search runs on a solved scenario): its one
/// phase has exactly the cells of [`wall_mask`] (checked here).
fn wall_scenario() -> SolvedScenario {
    let text = r#"
name = "wall"
[workspace]
x = [0.0, 1.6]
y = [0.0, 0.6]
cell = 0.1
[spec]
formula = "F[0,10](x >= 1.4) & G[0,10] !(x >= 0.81 & x <= 0.89 & y <= 0.49)"
"#;
    let sc = Scenario::from_toml(text, "wall").unwrap();
    let solved = SolvedScenario::solve(Problem::new(sc, "wall").unwrap()).unwrap();
    let first = &solved.fields()[0].field;
    assert_eq!(
        first.kinds(),
        wall_mask().kinds(),
        "the wall scenario's cells"
    );
    solved
}

fn settings(kind: FilterKind, dt: f64, level: f64) -> ProveSettings {
    let st = FilterSettings::builder()
        .dt(dt)
        .u_max(1.0)
        .level(level)
        .build()
        .unwrap();
    let mut s = ProveSettings::new(kind, st);
    s.max_depth = 12;
    s
}

#[test]
fn no_unsafe_cells_barrier_is_proved_for_any_period() {
    // With no unsafe square the clearance holds trivially, and every step the barrier
    // filter takes has passed `V(next) ≤ c` (or holds the position): proved at any Δt, by
    // the sampled-data lemma and by the box search alike.
    let f = open_field();
    for dt in [0.01, 0.3, 5.0] {
        let r = prove_field(&f, &settings(FilterKind::Barrier, dt, 0.9)).unwrap();
        assert!(r.lemma && r.counterexample.is_none() && r.unknown_count == 0);
        assert!(
            (r.stats.proved_by_lemma - 1.44).abs() < 1e-9,
            "{:?}",
            r.stats
        );
        let mut s = settings(FilterKind::Barrier, dt, 0.9);
        s.use_check_lemma = false;
        let r = prove_field(&f, &s).unwrap();
        assert!(!r.lemma);
        assert!(
            r.counterexample.is_none(),
            "dt {dt}: {:?}",
            r.counterexample
        );
        assert_eq!(r.unknown_count, 0, "dt {dt}");
        assert!(r.stats.proved_by_enclosure + r.stats.proved_by_check > 0.0);
    }
}

#[test]
fn lemma_clearance_follows_the_distance_of_the_certified_set_to_the_wall() {
    // wall_field: goal cells x ≥ 1.4 (V = 0, always certified), wall x ∈ [0.8, 0.9]. The
    // goal lies 0.5 from the wall, so a clearance E = 0.6 fails at a goal point for every
    // Δt and both sampled-data filters; with a level of 1e-3 the certified set hugs the
    // goal (V grows by far more than 1e-3 within one cell of it: checked below), so it is
    // farther than 0.5 − 0.1 = 0.4 from the wall and E = 0.3 is proved.
    let f = wall_field();
    for kind in [FilterKind::Barrier, FilterKind::ClfCbf] {
        let mut s = settings(kind, 0.05, 1e-3);
        s.clearance = 0.6;
        let r = prove_field(&f, &s).unwrap();
        let cx = r
            .counterexample
            .expect("a goal point is within 0.6 of the wall");
        assert!(
            f.value(cx.p.into()) <= 1e-3 && cx.p[0] - 0.9 <= 0.6 + 1e-12,
            "{cx:?}"
        );
        let again = replay(&f, kind, s.settings, 0.6, cx.p, cx.u).unwrap();
        assert!(again.is_some(), "the counterexample replays");
        s.clearance = 0.3;
        let r = prove_field(&f, &s).unwrap();
        assert!(
            r.counterexample.is_none() && r.unknown_count == 0,
            "{kind:?}: {:?} {}",
            r.counterexample,
            r.unknown_count
        );
    }
    // The premise "V > 1e-3 one cell left of the goal" (x = 1.3) on every row.
    for j in 0..6 {
        assert!(f.value(hclbf::point(1.3, 0.05 + 0.1 * j as f64)) > 1e-3);
    }
}

#[test]
fn the_lemma_does_not_depend_on_the_period() {
    use hclbf::prove::{DT_MAX, max_dt};
    let wall = wall_scenario();
    let f = &wall.fields()[0].field;
    let level =
        hclbf::filter::BarrierField::certified_level(&hclbf::filter::GridField::new(f)) - 1e-6;
    let s = settings(FilterKind::Barrier, 0.05, level);
    let m = max_dt(&wall, &[], &s, 10.0, 4, 50).unwrap();
    assert!(m.dt_independent);
    assert_eq!(m.largest_proved, Some(DT_MAX));
    assert!(
        m.runs
            .iter()
            .all(|r| r.verdict == hclbf::ProofVerdict::Proved)
    );
    // The paper filter is bracketed and bisected instead: at Δt = 3 it crosses the wall.
    let s = settings(FilterKind::Paper, 3.0, level);
    let m = max_dt(&wall, &[], &s, 3.0, 2, 50).unwrap();
    assert!(!m.dt_independent);
    assert_eq!(m.runs[0].verdict, hclbf::ProofVerdict::Counterexample);
    if let (Some(lo), Some(hi)) = (m.largest_proved, m.smallest_unproved) {
        assert!(lo < hi && hi <= 3.0);
    }
}

#[test]
fn filter_none_is_an_input_error() {
    let f = open_field();
    let err = prove_field(&f, &settings(FilterKind::None, 0.05, 0.9)).unwrap_err();
    assert!(matches!(err, ProveError::NoFilter), "{err}");
    assert!(err.to_string().contains("none"));
}

#[test]
fn paper_with_a_step_longer_than_the_grid_is_refuted_and_replays() {
    // u_max · Δt = 10 ≫ the grid's diagonal (1.7): any nonzero command leaves the grid,
    // where V = 1 > c.
    let f = open_field();
    let s = settings(FilterKind::Paper, 10.0, 0.9);
    let r = prove_field(&f, &s).unwrap();
    let cx = r.counterexample.expect("a counterexample must exist");
    let (out, _) = replay(&f, FilterKind::Paper, s.settings, 0.0, cx.p, cx.u)
        .unwrap()
        .expect("the counterexample replays");
    assert_eq!(out.next, cx.out.next);
    assert!(f.value(out.next) > 0.9 || f.grid().cell_of(out.next).is_none());
}

#[test]
fn paper_crosses_a_thin_wall_at_a_long_period() {
    let f = wall_field();
    let c_star = hclbf::filter::GridField::new(&f);
    let level = hclbf::filter::BarrierField::certified_level(&c_star) - 1e-6;
    // Δt = 3: a step of u_max · Δt = 3 crosses the 0.1 wide wall from either side.
    let s = settings(FilterKind::Paper, 3.0, level);
    let r = prove_field(&f, &s).unwrap();
    assert!(r.counterexample.is_some());
    // The barrier filter at the same period is never refuted (its sampled-data step).
    let s = settings(FilterKind::Barrier, 3.0, level);
    let r = prove_field(&f, &s).unwrap();
    assert!(r.counterexample.is_none(), "{:?}", r.counterexample);
}

#[test]
fn empty_certified_set_is_vacuously_proved() {
    let f = open_field();
    let r = prove_field(&f, &settings(FilterKind::Paper, 0.01, -0.5)).unwrap();
    assert!(r.counterexample.is_none() && r.unknown_count == 0);
    assert_eq!(r.stats.proved_by_enclosure + r.stats.proved_by_check, 0.0);
    // The whole grid (area 1.44) is vacuous; the border slack adds a relative 1e-12.
    assert!((r.stats.vacuous - 1.44).abs() < 1e-9, "{}", r.stats.vacuous);
}

#[test]
fn level_above_the_certified_level_is_an_error() {
    let f = wall_field();
    let err = prove_field(&f, &settings(FilterKind::Barrier, 0.01, 0.999_999_999_9)).unwrap_err();
    assert!(matches!(err, ProveError::Filter { .. }), "{err}");
}

#[test]
fn removing_an_obstacle_grows_the_certified_set_and_adding_one_shrinks_it() {
    // Maximum principle: with fewer W = 0 cells, W is larger everywhere, so {V ≤ c} grows.
    let g = Grid::new([0.0, 0.0], 0.1, [12, 12]).unwrap();
    let mut with = Mask::filled(g.clone(), CellKind::Free);
    with.set_rect(5, 5, 7, 7, CellKind::Goal);
    with.set_rect(8, 4, 9, 8, CellKind::Unsafe);
    let mut without = Mask::filled(g, CellKind::Free);
    without.set_rect(5, 5, 7, 7, CellKind::Goal);
    let (a, b) = (solve(&with), solve(&without));
    let removing = check_switch(&a, &b, 0.9, 0.9, 40, &Limits::default());
    assert!(
        matches!(removing, SwitchVerdict::Proved { .. }),
        "{removing:?}"
    );
    let adding = check_switch(&b, &a, 0.9, 0.9, 40, &Limits::default());
    match adding {
        SwitchVerdict::Counterexample { p, v_from, v_to } => {
            assert!(v_from <= 0.9 && v_to > 0.9);
            assert_eq!((b.value(p.into()), a.value(p.into())), (v_from, v_to));
        }
        v => panic!("expected a counterexample, got {v:?}"),
    }
}

#[test]
fn sampling_finds_the_thin_wall_crossing_too() {
    // The sampled side of the agreement: one step of the paper filter from a grid of starts
    // with the eight extreme commands, checked by dense point sampling of the step against
    // the wall's squares (an independent reference), finds a certified start whose step
    // enters or leaves the certified set or meets the wall.
    use hclbf::filter::{BarrierField, GridField, PaperFilter, SafetyFilter};
    let f = wall_field();
    let gf = GridField::new(&f);
    let level = gf.certified_level() - 1e-6;
    let st = FilterSettings::builder()
        .dt(3.0)
        .level(level)
        .build()
        .unwrap();
    let mut paper = PaperFilter::new(st);
    let mut found = false;
    for i in 0..32 {
        for j in 0..12 {
            let p = [0.025 + 0.05 * i as f64, 0.025 + 0.05 * j as f64];
            if f.value(p.into()) > level {
                continue;
            }
            for u in [
                [1.0, 0.0],
                [-1.0, 0.0],
                [0.0, 1.0],
                [0.0, -1.0],
                [1.0, 1.0],
                [-1.0, -1.0],
                [1.0, -1.0],
                [-1.0, 1.0],
            ] {
                let next = SafetyFilter::<GridField>::filter(
                    &mut paper,
                    &gf,
                    hclbf::Point::from(p),
                    hclbf::Vector::from(u),
                    0.0,
                )
                .next;
                let hits_wall = (0..=1000).any(|k| {
                    let t = k as f64 / 1000.0;
                    let q = [p[0] + t * (next[0] - p[0]), p[1] + t * (next[1] - p[1])];
                    (0.8..=0.9).contains(&q[0]) && (0.0..=0.5).contains(&q[1])
                });
                found |= hits_wall || f.value(next) > level;
            }
        }
    }
    assert!(found);
}

/// A prover counterexample written by the library names the scenario by the hash of the
/// text it was read from (what `hclbf replay` compares), whoever writes the file.
#[test]
fn library_counterexamples_carry_the_scenario_hash() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/failing/paper_thin_wall.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let scenario = hclbf::io::read_scenario(std::path::Path::new(path)).unwrap();
    // The hash by its definition (FNV-1a, 64 bit), not by the library's function.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    assert_eq!(scenario.source_hash, format!("{h:016x}"));
    let solved = SolvedScenario::solve(Problem::new(scenario, path).unwrap()).unwrap();
    let cfg = &solved.problem().scenario.filter;
    let mut s = ProveSettings::new(cfg.kind, cfg.settings);
    s.level = cfg.level;
    let report = hclbf::prove::prove_scenario(&solved, &s).unwrap();
    let v = hclbf::prove::report_json(path, &solved, &report);
    let cxs: Vec<&serde_json::Value> = v["phases"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|p| p.get("counterexample").filter(|c| !c.is_null()))
        .collect();
    assert!(!cxs.is_empty(), "paper_thin_wall is refuted: {v}");
    for cx in cxs {
        assert_eq!(cx["kind"], "prove-counterexample");
        assert_eq!(cx["scenario_hash"], format!("{h:016x}"), "{cx}");
    }
}

/// A deadline stops every search where it is and leaves the rest undecided: never a proof,
/// never a counterexample that was not found. The undecided measure is then the whole
/// (p, u) space of the grid: 1.44 m² of positions (the measure of a box is its position
/// area times the share of the command square it covers).
#[test]
fn a_passed_deadline_leaves_everything_undecided_and_says_so() {
    let f = open_field();
    let progress: &'static hclbf::prove::ProveProgress =
        Box::leak(Box::new(hclbf::prove::ProveProgress::new()));
    let mut s = settings(FilterKind::Barrier, 0.3, 0.9);
    s.use_check_lemma = false;
    s.limits = Limits {
        deadline: Some(std::time::Instant::now()),
        progress: Some(progress),
    };
    let r = prove_field(&f, &s).unwrap();
    assert!(r.counterexample.is_none());
    assert_eq!(r.stats.examined, 0, "no box is bounded after the deadline");
    assert!(
        (r.stats.unknown - 1.44).abs() < 1e-9,
        "undecided measure {} of 1.44",
        r.stats.unknown
    );
    // Every cell was visited (and counted) even so.
    let (_, done, total) = progress.snapshot();
    assert_eq!(
        (done, total),
        (f.grid().len() as u64, f.grid().len() as u64)
    );
    // The same without a deadline: proved (no_unsafe_cells_barrier_is_proved_for_any_period).
    s.limits = Limits::default();
    let r = prove_field(&f, &s).unwrap();
    assert_eq!(r.unknown_count, 0);

    // A whole scenario: `unknown`, and the report says the time limit did it.
    let solved = wall_scenario();
    let mut s = settings(FilterKind::Paper, 0.05, 0.9);
    s.use_check_lemma = false;
    s.limits.deadline = Some(std::time::Instant::now());
    let r = hclbf::prove::prove_scenario(&solved, &s).unwrap();
    assert_eq!(r.verdict, hclbf::prove::Verdict::Unknown, "{:?}", r.verdict);
    assert!(r.timed_out);
    assert!(r.phases.iter().all(|pp| pp.proof.counterexample.is_none()));
    assert!(
        r.switches
            .iter()
            .all(|sw| !matches!(sw.verdict, SwitchVerdict::Counterexample { .. }))
    );
}

/// Euclidean distance from `p` to the nearest of `squares` (brute force; independent of the
/// prover's geometry).
fn distance_to_squares(squares: &[([f64; 2], [f64; 2])], p: [f64; 2]) -> f64 {
    squares
        .iter()
        .map(|&(lo, hi)| {
            let dx = (lo[0] - p[0]).max(p[0] - hi[0]).max(0.0);
            let dy = (lo[1] - p[1]).max(p[1] - hi[1]).max(0.0);
            dx.hypot(dy)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The recovery claim against the real filter: from every start the proof covers, the
/// barrier filter with the nominal at rest reaches `V̂ ≤ c + η` within the proved number of
/// steps (or first comes within the collar, for the claim with that exception), taking the
/// full step with `V̂` falling at every step above `c + η`.
#[test]
fn recovery_time_bound_holds_for_the_real_filter() {
    use hclbf::filter::{BarrierField, GridField};
    use hclbf::prove::{RecoverySettings, make_filter, prove_recovery};
    let tabletop = {
        let sc = hclbf::io::read_scenario(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/examples/tabletop.toml"
        )))
        .unwrap();
        let solved = SolvedScenario::solve(Problem::new(sc, "tabletop").unwrap()).unwrap();
        (*solved.fields()[0].field).clone()
    };
    // (name, field, level, speed, every how many cells a start is taken)
    for (name, f, level, speed, every) in [
        ("open", open_field(), 0.5, 0.5, 1),
        ("tabletop", tabletop, 0.9, 0.1, 3),
    ] {
        let mut s = settings(FilterKind::Barrier, 0.05, level);
        s.settings = s.settings.to_builder().speed(speed).build().unwrap();
        let squares: Vec<_> = (0..f.grid().len())
            .filter(|&i| f.kinds()[i] == CellKind::Unsafe)
            .map(|i| {
                let (lo, hi) = f.grid().cell_square(i);
                (lo.into(), hi.into())
            })
            .collect();
        let rs = RecoverySettings::default();
        let rec = prove_recovery(&f, &s, &rs)
            .unwrap()
            .expect("barrier has a recovery mode");
        assert!(rec.covered() > 0.9, "{name}: {}", rec.describe());
        let gf = GridField::new(&f);
        let mut filter = make_filter(s.filter, s.settings, &gf).unwrap();
        let (mut bounded, mut with_collar) = (0, 0);
        let g = f.grid();
        for idx in (0..g.len()).filter(|&i| f.kinds()[i] == CellKind::Free && i % every == 0) {
            let (lo, hi) = g.cell_square(idx);
            // Inside the cell and hugging its sides (next to a wall the step must move away).
            for (fx, fy) in [
                (0.5, 0.5),
                (0.2, 0.3),
                (0.8, 0.7),
                (0.001, 0.5),
                (0.999, 0.5),
                (0.5, 0.001),
                (0.5, 0.999),
                (0.001, 0.999),
            ] {
                let mut p = [lo[0] + fx * (hi[0] - lo[0]), lo[1] + fy * (hi[1] - lo[1])];
                let v0 = gf.value(p.into());
                let floor = s.settings.level() + rs.eta;
                let (strict, k) = match (rec.steps_from(v0), rec.steps_from_off_collar(v0)) {
                    (Some(k), _) => (true, k),
                    (None, Some(k)) => (false, k),
                    (None, None) => continue,
                };
                if v0 <= floor {
                    continue;
                }
                if strict {
                    bounded += 1;
                } else {
                    with_collar += 1;
                }
                let mut v = v0;
                let mut steps = 0u64;
                while v > floor {
                    if !strict && distance_to_squares(&squares, p) <= rec.collar {
                        break;
                    }
                    assert!(
                        steps < k,
                        "{name}: start {:?} (V {v0}) still at V {v} after the proved {k} steps",
                        lo
                    );
                    let out = filter.filter(&gf, p.into(), hclbf::vector(0.0, 0.0), 0.0);
                    let vn = gf.value(out.next);
                    assert!(
                        out.halvings == 0 && out.next != hclbf::Point::from(p) && vn < v,
                        "{name}: from {p:?} (V {v}) the step was not a full descent: {out:?}, V next {vn}"
                    );
                    p = <[f64; 2]>::from(out.next);
                    v = vn;
                    steps += 1;
                }
            }
        }
        // The strict claim (no collar exception) covers most starts on both fields.
        assert!(
            bounded > 100,
            "{name}: only {bounded} (+ {with_collar} with the collar exception) starts covered: {}",
            rec.describe()
        );
    }
}

/// Why the recovery claim is stated for the nominal at rest (docs/PROVE.md, "Why a bounded
/// nominal"): a greedy adversary that, at every step, picks among 192 nominals in the
/// command box the one whose filtered successor has the highest V holds the tabletop's
/// barrier filter outside `{V ≤ c + η}`: it steers onto a line through cell centres (a
/// kink of the interpolant) where every step is halved some twenty times and V falls by
/// less than 1e-9 per step — no time bound worth the name holds for every nominal.
#[test]
fn an_adversarial_nominal_stalls_recovery() {
    use hclbf::filter::{BarrierField, GridField};
    use hclbf::prove::make_filter;
    let sc = hclbf::io::read_scenario(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/tabletop.toml"
    )))
    .unwrap();
    let solved = SolvedScenario::solve(Problem::new(sc, "tabletop").unwrap()).unwrap();
    let f = &solved.fields()[0].field;
    let gf = GridField::new(f);
    let c = gf.certified_level() - 1e-6;
    let st = FilterSettings::builder()
        .dt(0.05)
        .u_max(0.1)
        .speed(0.1)
        .level(c)
        .build()
        .unwrap();
    let mut filter = make_filter(FilterKind::Barrier, st, &gf).unwrap();
    let nominals: Vec<[f64; 2]> = (0..48)
        .flat_map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 48.0;
            [0.1, 0.05, 0.025, 0.0125].map(|m| [m * a.cos(), m * a.sin()])
        })
        .collect();
    let mut p = [0.35, -0.1];
    let mut values = Vec::new();
    for _ in 0..3000 {
        let (v, next) = nominals
            .iter()
            .map(|&u| {
                let out = filter.filter(&gf, p.into(), u.into(), 0.0);
                (gf.value(out.next), out.next.into())
            })
            .fold((f64::NEG_INFINITY, p), |a, b| if b.0 > a.0 { b } else { a });
        p = next;
        values.push(v);
    }
    let eta = hclbf::prove::RECOVERY_ETA;
    let last = values[values.len() - 1];
    assert!(last > c + eta, "the adversary let V reach {last} ≤ c + η");
    // Over the last 1000 steps (50 s) V fell by less than 1e-6: at that rate c + η is
    // years away.
    let fall = values[values.len() - 1001] - last;
    assert!(
        (0.0..1e-6).contains(&fall),
        "V fell by {fall} over the last 1000 steps"
    );
}
