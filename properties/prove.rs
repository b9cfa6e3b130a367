//! Prove suite: the prover's interval arithmetic against exact error terms, its field
//! enclosures against the field's own evaluations, and its verdicts against sampled
//! closed-loop trajectories on random small scenarios (never `proved` where a sampled step
//! violates the claim).

use hclbf::filter::{FilterSettings, GridField};
use hclbf::prove::enclose::{Rect, field_bounds};
use hclbf::prove::interval::Interval;
use hclbf::prove::{FilterKind, ProveSettings, make_filter, prove_field};
use hclbf::{CellKind, Direct, Field, Grid, LaplaceSolver, Mask};
use proptest::prelude::*;

use crate::common;

fn cfg(cases: u32) -> ProptestConfig {
    common::config("counterexamples/proptest/prove.txt", cases)
}

/// Whether the exact real `r + err` (with `err` the exact rounding error of `r`) is in `i`.
fn holds_exact(i: Interval, r: f64, err: f64) -> bool {
    let lo_ok = i.lo < r || (i.lo == r && err >= 0.0);
    let hi_ok = i.hi > r || (i.hi == r && err <= 0.0);
    lo_ok && hi_ok
}

/// Knuth's two-sum: the exact error of `a + b`.
fn two_sum_err(a: f64, b: f64) -> f64 {
    let s = a + b;
    let bb = s - a;
    (a - (s - bb)) + (b - bb)
}

fn interval_and_point() -> impl Strategy<Value = (Interval, f64)> {
    (-1e3..1e3f64, 0.0..1e2f64, 0.0..=1.0f64).prop_map(|(lo, w, t)| {
        let i = Interval::new(lo, lo + w);
        (i, (i.lo + t * (i.hi - i.lo)).clamp(i.lo, i.hi))
    })
}

proptest! {
    #![proptest_config(cfg(512))]

    /// Sums and products of points of the inputs, with their exact rounding errors
    /// (two-sum, fma), lie in the outward-rounded results.
    #[test]
    fn interval_ops_hold_exact_results((a, x) in interval_and_point(), (b, y) in interval_and_point()) {
        let s = x + y;
        prop_assert!(holds_exact(a + b, s, two_sum_err(x, y)));
        let d = x - y;
        prop_assert!(holds_exact(a - b, d, two_sum_err(x, -y)));
        let p = x * y;
        prop_assert!(holds_exact(a * b, p, x.mul_add(y, -p)));
        if !(b.lo <= 0.0 && b.hi >= 0.0) {
            let q = x / y;
            // q·y − x exactly (fma); the exact quotient is q − that / y, on the other side.
            let resid = q.mul_add(y, -x);
            let err_sign = if resid == 0.0 { 0.0 } else { -resid.signum() * y.signum() };
            prop_assert!(holds_exact(a / b, q, err_sign));
        }
    }
}

/// A small random scenario: grid n × n of 0.1 cells, a goal block, a thin wall (one cell
/// thick) with random position, length and orientation.
#[derive(Clone, Debug)]
struct Scene {
    n: usize,
    goal: (usize, usize),
    wall: (usize, usize, usize, bool),
}

fn scene() -> impl Strategy<Value = Scene> {
    (6usize..11).prop_flat_map(|n| {
        (
            Just(n),
            (0..n - 1, 0..n - 1),
            (0..n, 0..n, 1..n, any::<bool>()),
        )
            .prop_map(|(n, goal, wall)| Scene { n, goal, wall })
    })
}

fn field_of(s: &Scene) -> Option<Field> {
    let g = Grid::new([0.0, 0.0], 0.1, [s.n, s.n]).ok()?;
    let mut m = Mask::filled(g, CellKind::Free);
    let (i, j, len, vertical) = s.wall;
    if vertical {
        m.set_rect(i, j, i + 1, j + len, CellKind::Unsafe);
    } else {
        m.set_rect(i, j, i + len, j + 1, CellKind::Unsafe);
    }
    m.set_rect(
        s.goal.0,
        s.goal.1,
        s.goal.0 + 2,
        s.goal.1 + 2,
        CellKind::Goal,
    );
    if m.count(CellKind::Goal) == 0 {
        return None;
    }
    Direct::default().solve(&m, None).ok().map(|sol| sol.field)
}

proptest! {
    #![proptest_config(cfg(64))]

    /// Every `Field::value` / `Field::gradient` at points of a box lies in the box's
    /// enclosure (the reference is the field's own evaluation at each point).
    #[test]
    fn field_bounds_hold_point_values(sc in scene(), lo in [0.0..1.1f64, 0.0..1.1f64],
                                      w in [0.0..0.3f64, 0.0..0.3f64],
                                      ts in prop::collection::vec([0.0..=1.0f64, 0.0..=1.0f64], 16)) {
        let Some(f) = field_of(&sc) else { return Ok(()) };
        let r = Rect { lo, hi: [lo[0] + w[0], lo[1] + w[1]] };
        let b = field_bounds(&f, &r, true).unwrap();
        for t in ts {
            let p = [lo[0] + t[0] * w[0], lo[1] + t[1] * w[1]];
            let p = [p[0].clamp(r.lo[0], r.hi[0]), p[1].clamp(r.lo[1], r.hi[1])];
            prop_assert!(b.value.contains(f.value(p.into())), "{p:?}: {} not in {:?}", f.value(p.into()), b.value);
            let g = f.gradient(p.into());
            prop_assert!(b.gradient[0].contains(g[0]) && b.gradient[1].contains(g[1]),
                "{p:?}: {g:?} not in {:?}", b.gradient);
        }
    }
}

/// Dense-sampling reference of the clearance: the smallest distance from 2001 samples of
/// the segment to an unsafe cell's closed square (point-to-box distances only; shares no
/// code with the prover's or the filters' segment geometry).
fn sampled_distance_to_unsafe(f: &Field, a: [f64; 2], b: [f64; 2]) -> f64 {
    let g = f.grid();
    let squares: Vec<([f64; 2], [f64; 2])> = (0..g.len())
        .filter(|&idx| f.kinds()[idx] == CellKind::Unsafe)
        .map(|idx| {
            let (lo, hi) = g.cell_square(idx);
            (lo.into(), hi.into())
        })
        .collect();
    let mut m = f64::INFINITY;
    for k in 0..=2000 {
        let t = k as f64 / 2000.0;
        let q = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        for (lo, hi) in &squares {
            let dx = (lo[0] - q[0]).max(0.0).max(q[0] - hi[0]);
            let dy = (lo[1] - q[1]).max(0.0).max(q[1] - hi[1]);
            m = m.min(dx.hypot(dy));
        }
    }
    m
}

/// Whether some sample of the segment lies in an unsafe cell's closed square.
fn sampled_hits_unsafe(f: &Field, a: [f64; 2], b: [f64; 2]) -> bool {
    sampled_distance_to_unsafe(f, a, b) == 0.0
}

fn kind_of(k: u8) -> FilterKind {
    match k % 3 {
        0 => FilterKind::Paper,
        1 => FilterKind::Barrier,
        _ => FilterKind::ClfCbf,
    }
}

proptest! {
    #![proptest_config(cfg(64))]

    /// The prover never says `proved` where a sampled closed-loop step from a certified
    /// state violates the claim (successor with V > c, or a sample of the step within the
    /// clearance E of an unsafe square), for all three filters, the sampled-data lemma
    /// and the box search, with and without a clearance.
    #[test]
    fn prover_agrees_with_sampled_trajectories(
        sc in scene(),
        kind in 0u8..3,
        lemma in any::<bool>(),
        clearance in prop_oneof![Just(0.0), 0.01..0.15f64],
        dt in prop_oneof![0.02..0.1f64, 0.5..3.0f64],
        starts in prop::collection::vec([0.0..1.0f64, 0.0..1.0f64], 6),
        us in prop::collection::vec([-1.0..=1.0f64, -1.0..=1.0f64], 20),
    ) {
        let Some(f) = field_of(&sc) else { return Ok(()) };
        let gf = GridField::new(&f);
        let c_star = hclbf::filter::BarrierField::certified_level(&gf);
        let level = (c_star - 1e-6).min(0.9);
        let st = FilterSettings::builder().dt(dt).u_max(1.0).level(level).build().unwrap();
        let kind = kind_of(kind);
        let mut ps = ProveSettings::new(kind, st);
        ps.max_depth = 8;
        ps.max_boxes_per_cell = 200;
        ps.clearance = clearance;
        ps.use_check_lemma = lemma;
        let proof = prove_field(&f, &ps).unwrap();
        let proved = proof.counterexample.is_none() && proof.unknown_count == 0;
        let mut filter = make_filter(kind, st, &gf).unwrap();
        let mut violated = None;
        let side = 0.1 * sc.n as f64;
        'runs: for s in &starts {
            let mut p = [s[0] * side, s[1] * side];
            for u in &us {
                if f.value(p.into()) > level {
                    break;
                }
                let out = filter.filter(&gf, p.into(), hclbf::Vector::from(*u), 0.0);
                let next = out.next;
                let vn = f.value(next);
                let near = if clearance == 0.0 {
                    sampled_hits_unsafe(&f, p, next.into())
                } else {
                    sampled_distance_to_unsafe(&f, p, next.into()) <= clearance
                };
                if vn.is_nan() || vn > level || near {
                    violated = Some((p, *u));
                    break 'runs;
                }
                p = <[f64; 2]>::from(next);
            }
        }
        prop_assert!(!(violated.is_some() && proved),
            "sampled violation at {violated:?} but the prover says proved ({sc:?}, {kind:?}, lemma {lemma}, E {clearance}, dt {dt})");
        // Every counterexample the prover reports is one by the independent reference too.
        if let Some(cx) = proof.counterexample {
            let vn = f.value(cx.out.next);
            let d = sampled_distance_to_unsafe(&f, cx.p, cx.out.next.into());
            // Dense sampling can miss a corner graze by up to the sample spacing.
            let spacing = ((cx.out.next[0] - cx.p[0]).hypot(cx.out.next[1] - cx.p[1])) / 2000.0;
            prop_assert!(f.value(cx.p.into()) <= level);
            prop_assert!(vn.is_nan() || vn > level || d <= clearance + spacing + 1e-12,
                "prover counterexample {cx:?} is not one: V(next) = {vn}, distance {d}");
        }
    }

    /// The sampled suites' counterexample family — the paper filter at a long period
    /// crossing a thin wall or overshooting the certified set — is found by the prover
    /// too: wherever a grid of certified starts with the eight extreme commands shows a
    /// step that leaves the set by a clear margin (V > c + 1e-3) or passes through the
    /// wall's middle (a sample within the wall square shrunk by 20%), the prover reports a
    /// counterexample (not merely "not proved").
    #[test]
    fn prover_finds_the_sampled_counterexample_families(sc in scene(), dt in 0.5..3.0f64) {
        let Some(f) = field_of(&sc) else { return Ok(()) };
        let gf = GridField::new(&f);
        let level = (hclbf::filter::BarrierField::certified_level(&gf) - 1e-6).min(0.9);
        let st = FilterSettings::builder().dt(dt).u_max(1.0).level(level).build().unwrap();
        let mut filter = make_filter(FilterKind::Paper, st, &gf).unwrap();
        let g = f.grid();
        let deep: Vec<([f64; 2], [f64; 2])> = (0..g.len())
            .filter(|&i| f.kinds()[i] == CellKind::Unsafe)
            .map(|i| {
                let (lo, hi) = g.cell_square(i);
                let m = 0.2 * (hi[0] - lo[0]);
                ([lo[0] + m, lo[1] + m], [hi[0] - m, hi[1] - m])
            })
            .collect();
        let n = 4 * sc.n;
        let mut sampled = false;
        'search: for i in 0..n {
            for j in 0..n {
                let p = [(i as f64 + 0.5) * 0.1 * sc.n as f64 / n as f64,
                         (j as f64 + 0.5) * 0.1 * sc.n as f64 / n as f64];
                if f.value(p.into()) > level {
                    continue;
                }
                for u in [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0],
                          [1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0]] {
                    let next = filter.filter(&gf, p.into(), u.into(), 0.0).next;
                    let through = (0..=2000).any(|k| {
                        let t = k as f64 / 2000.0;
                        let q = [p[0] + t * (next[0] - p[0]), p[1] + t * (next[1] - p[1])];
                        deep.iter().any(|(lo, hi)| (lo[0]..=hi[0]).contains(&q[0])
                            && (lo[1]..=hi[1]).contains(&q[1]))
                    });
                    if f.value(next) > level + 1e-3 || through {
                        sampled = true;
                        break 'search;
                    }
                }
            }
        }
        if sampled {
            let mut ps = ProveSettings::new(FilterKind::Paper, st);
            ps.max_depth = 12;
            ps.max_boxes_per_cell = 500;
            let proof = prove_field(&f, &ps).unwrap();
            prop_assert!(proof.counterexample.is_some(),
                "sampling refutes paper at dt {dt} on {sc:?}, the prover found no counterexample ({} unknown)",
                proof.unknown_count);
        }
    }
}
