//! Barrier suite: the exact segment computations and the sampled-data step of the
//! `barrier` and `clf-cbf` filters on analytic fields, against dense sampling of the
//! segment (an independent reference: plain point evaluations and point-in-box tests).

use hclbf::filter::analytic::{AxisBox, QuadraticField};
use hclbf::filter::segment::{bilinear, bilinear_segment_max, segment_meets_box};
use hclbf::filter::{
    BarrierField, BarrierFilter, ClfCbfFilter, FilterSettings, FilterStatus, PaperFilter,
    SafetyFilter,
};
use proptest::prelude::*;

use crate::common;

fn cfg(cases: u32) -> ProptestConfig {
    common::config("counterexamples/proptest/barrier.txt", cases)
}

const SAMPLES: usize = 4000;

fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}

fn samples(a: [f64; 2], b: [f64; 2]) -> impl Iterator<Item = [f64; 2]> {
    (0..=SAMPLES).map(move |k| lerp(a, b, k as f64 / SAMPLES as f64))
}

fn in_box(p: [f64; 2], r: &AxisBox) -> bool {
    (r.lo[0]..=r.hi[0]).contains(&p[0]) && (r.lo[1]..=r.hi[1]).contains(&p[1])
}

fn vec2(r: f64) -> impl Strategy<Value = [f64; 2]> {
    [-r..r, -r..r]
}

fn rect() -> impl Strategy<Value = AxisBox> {
    (vec2(3.0), 0.05..1.5f64, 0.05..1.5f64).prop_map(|(lo, w, h)| AxisBox {
        lo,
        hi: [lo[0] + w, lo[1] + h],
    })
}

/// A general quadratic (convex, concave or saddle) with 1–3 unsafe boxes.
fn quadratic_field() -> impl Strategy<Value = QuadraticField> {
    (
        0.0..0.5f64,
        vec2(1.0),
        [-2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64],
        prop::collection::vec(rect(), 1..4),
    )
        .prop_map(|(v0, g, h, boxes)| {
            QuadraticField::new(v0, g, [[h[0], h[1]], [h[1], h[2]]], boxes)
        })
}

/// A field, a start point and a level `c` with `V(p) ≤ c ≤ c* − 1e-6`.
fn scenario() -> impl Strategy<Value = (QuadraticField, [f64; 2], f64)> {
    (quadratic_field(), vec2(3.0), 0.0..1.0f64).prop_filter_map(
        "start must be certified-safe",
        |(f, p, frac)| {
            let top = f.certified_level() - 1e-6;
            let v = f.value(p.into());
            (v < top).then(|| {
                let c = v + frac * (top - v);
                (f, p, c)
            })
        },
    )
}

/// Check the step `p → next` by dense sampling: V ≤ c + tol at every sample, and no
/// sample in an unsafe box. `tol` covers the sampling-free part only (rounding of the
/// evaluation, 1e-12): samples are points of the segment, so the true max is ≥ them.
fn dense_check(f: &QuadraticField, p: [f64; 2], next: [f64; 2], c: f64) -> Result<(), String> {
    for q in samples(p, next) {
        let v = f.value(q.into());
        if v > c + 1e-12 {
            return Err(format!(
                "V({q:?}) = {v} > c = {c} on the step {p:?} → {next:?}"
            ));
        }
        if let Some(r) = f.unsafe_boxes().iter().find(|r| in_box(q, r)) {
            return Err(format!(
                "step {p:?} → {next:?} enters unsafe box {r:?} at {q:?}"
            ));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(cfg(1024))]

    /// QuadraticField::segment_max is never below a sample, and at most |A|/N² above the
    /// densest sample (the quadratic's deviation between samples N apart in t).
    #[test]
    fn quadratic_segment_max_matches_dense(f in quadratic_field(), a in vec2(3.0), b in vec2(3.0)) {
        let m = f.segment_max(a.into(), b.into());
        let dense = samples(a, b).map(|q| f.value(q.into())).fold(f64::NEG_INFINITY, f64::max);
        let d = [b[0] - a[0], b[1] - a[1]];
        // |A| ≤ ½ ‖H‖_F ‖d‖², ‖H‖_F ≤ 4 for entries in [−2, 2].
        let curv = 2.0 * (d[0] * d[0] + d[1] * d[1]);
        prop_assert!(m >= dense - 1e-12, "{m} < {dense}");
        prop_assert!(m <= dense + curv / (SAMPLES * SAMPLES) as f64 + 1e-12, "{m} ≫ {dense}");
    }

    /// bilinear_segment_max on one cell: same two-sided bound against dense sampling.
    #[test]
    fn bilinear_segment_max_matches_dense(f in [0.0..1.0f64, 0.0..1.0, 0.0..1.0, 0.0..1.0],
                                          s0 in [0.0..1.0f64, 0.0..1.0], s1 in [0.0..1.0f64, 0.0..1.0]) {
        let m = bilinear_segment_max(f, s0, s1);
        let dense = samples(s0, s1).map(|q| bilinear(f, q)).fold(f64::NEG_INFINITY, f64::max);
        // |A| = |f00 − f10 − f01 + f11| |dx dy| ≤ 2.
        prop_assert!(m >= dense - 1e-14);
        prop_assert!(m <= dense + 2.0 / (SAMPLES * SAMPLES) as f64 + 1e-14);
    }

    /// segment_meets_box: a dense sample in the box implies `true`; `true` implies a dense
    /// sample within (segment length / N) of the box.
    #[test]
    fn box_test_matches_dense(a in vec2(4.0), b in vec2(4.0), r in rect()) {
        let hit = segment_meets_box(a, b, r.lo, r.hi);
        if samples(a, b).any(|q| in_box(q, &r)) {
            prop_assert!(hit);
        }
        if hit {
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let e = len / SAMPLES as f64 + 1e-12;
            let fat = AxisBox { lo: [r.lo[0] - e, r.lo[1] - e], hi: [r.hi[0] + e, r.hi[1] + e] };
            prop_assert!(samples(a, b).any(|q| in_box(q, &fat)));
        }
    }

    /// One barrier-filter step from a certified-safe start, with an aggressive nominal and a
    /// long control period: the successor has V ≤ c and the whole segment (dense samples)
    /// has V ≤ c and meets no unsafe box.
    #[test]
    fn barrier_step_is_safe((f, p, c) in scenario(), u in vec2(50.0), dt in 0.01..0.5f64) {
        let s = FilterSettings::builder().level(c).dt(dt).build().unwrap();
        let mut filt = BarrierFilter::new(s, &f).unwrap();
        let out = filt.filter(&f, p.into(), u.into(), 0.0);
        prop_assert!(f.value(out.next) <= c, "V(next) = {} > {c}", f.value(out.next));
        prop_assert_eq!(out.next, hclbf::point(p[0] + out.command[0] * dt, p[1] + out.command[1] * dt));
        dense_check(&f, p, out.next.into(), c).map_err(TestCaseError::fail)?;
    }

    /// The same for clf-cbf.
    #[test]
    fn clf_cbf_step_is_safe((f, p, c) in scenario(), u in vec2(50.0), dt in 0.01..0.5f64,
                            u_max in 0.5..20.0f64) {
        let s = FilterSettings::builder().level(c).dt(dt).u_max(u_max).build().unwrap();
        let mut filt = ClfCbfFilter::new(s, &f).unwrap();
        let out = filt.filter(&f, p.into(), u.into(), 0.0);
        prop_assert!(out.command[0].abs() <= u_max && out.command[1].abs() <= u_max);
        prop_assert!(f.value(out.next) <= c);
        dense_check(&f, p, out.next.into(), c).map_err(TestCaseError::fail)?;
    }

    /// Recovery mode: from a start outside the certified set (c < V(p) < c*), a step of
    /// either sampled-data filter never raises V above V(p) along the segment and meets
    /// no unsafe box (dense samples).
    #[test]
    fn recovery_step_does_not_raise_v((f, p, c) in scenario(), drop in 0.01..1.0f64,
                                      u in vec2(50.0), dt in 0.01..0.5f64) {
        let v = f.value(p.into());
        let level = c.min(v) - drop;
        prop_assume!(v > level);
        let s = FilterSettings::builder().level(level).dt(dt).u_max(20.0).build().unwrap();
        let mut barrier = BarrierFilter::new(s, &f).unwrap();
        let mut clf = ClfCbfFilter::new(s, &f).unwrap();
        for out in [barrier.filter(&f, p.into(), u.into(), 0.0), clf.filter(&f, p.into(), u.into(), 0.0)] {
            dense_check(&f, p, out.next.into(), v).map_err(TestCaseError::fail)?;
        }
    }

    /// Closed loop, 40 steps, adversarial nominal (a large multiple of ∇V, the worst
    /// direction for the barrier) plus a random bias: every iterate and every segment stays
    /// in {V ≤ c} and out of the unsafe boxes.
    #[test]
    fn barrier_closed_loop_stays_safe((f, p0, c) in scenario(), gain in 1.0..100.0f64,
                                      bias in vec2(5.0), dt in 0.01..0.2f64) {
        let s = FilterSettings::builder().level(c).dt(dt).build().unwrap();
        let mut filt = BarrierFilter::new(s, &f).unwrap();
        let mut p = p0;
        for _ in 0..40 {
            let g = f.gradient(p.into());
            let u = [gain * g[0] + bias[0], gain * g[1] + bias[1]];
            let out = filt.filter(&f, p.into(), u.into(), 0.0);
            dense_check(&f, p, out.next.into(), c).map_err(TestCaseError::fail)?;
            p = <[f64; 2]>::from(out.next);
        }
    }

    /// Away from the boundary the policy is left alone: if the continuous condition holds
    /// (evaluated directly) and dense sampling shows the whole step below c − δ and no
    /// sample within δ' of a box, the command is the nominal, bit-exact.
    #[test]
    fn barrier_leaves_policy_alone((f, p, c) in scenario(), u in vec2(2.0)) {
        let dt = 0.01;
        let s = FilterSettings::builder().level(c).dt(dt).build().unwrap();
        let mut filt = BarrierFilter::new(s, &f).unwrap();
        let g = f.gradient(p.into());
        let cont_ok = g[0] * u[0] + g[1] * u[1] <= s.alpha() * (c - f.value(p.into()));
        let next = [p[0] + u[0] * dt, p[1] + u[1] * dt];
        let d2 = (u[0] * dt).powi(2) + (u[1] * dt).powi(2);
        let delta = 2.0 * d2 / (SAMPLES * SAMPLES) as f64 + 1e-12;
        let e = d2.sqrt() / SAMPLES as f64 + 1e-9;
        let clear = samples(p, next).all(|q| {
            f.value(q.into()) <= c - delta
                && f.unsafe_boxes().iter().all(|r| {
                    !in_box(q, &AxisBox { lo: [r.lo[0] - e, r.lo[1] - e], hi: [r.hi[0] + e, r.hi[1] + e] })
                })
        });
        let out = filt.filter(&f, p.into(), u.into(), 0.0);
        if cont_ok && clear {
            prop_assert_eq!(out.command, hclbf::Vector::from(u));
            prop_assert_eq!(out.status, FilterStatus::Accepted);
            prop_assert!(!out.intervened);
        }
    }
}

/// A dome `V = 1 − k‖p‖²` with an unsafe box on its top, a certified-safe start on the
/// slope and a nominal that jumps across the dome to the mirror point (same V, so an
/// endpoint-only check would accept it): the segment check must shrink the step.
fn ridge_scenario() -> impl Strategy<Value = (QuadraticField, [f64; 2], f64, [f64; 2])> {
    (
        0.1..0.5f64,
        0.5..2.0f64,
        0.05..1.0f64,
        0.0..std::f64::consts::TAU,
        0.0..1.0f64,
        0.8..1.2f64,
    )
        .prop_map(|(w, k, lam, th, frac, over)| {
            let b = AxisBox {
                lo: [-w, -w],
                hi: [w, w],
            };
            let f =
                QuadraticField::new(1.0, [0.0, 0.0], [[-2.0 * k, 0.0], [0.0, -2.0 * k]], vec![b]);
            let r = std::f64::consts::SQRT_2 * w * (1.0 + lam);
            let p = [r * th.cos(), r * th.sin()];
            let top = f.certified_level() - 1e-6;
            let c = f.value(p.into()) + frac * (top - f.value(p.into()));
            // Displacement −2p·over, over a unit control period.
            let u = [-2.0 * p[0] * over, -2.0 * p[1] * over];
            (f, p, c, u)
        })
}

proptest! {
    #![proptest_config(cfg(1024))]

    /// Both sampled-data filters refuse to jump over an unsafe dome top.
    #[test]
    fn step_over_a_ridge_is_shrunk((f, p, c, u) in ridge_scenario()) {
        // A huge α makes the continuous condition slack (V < c), so that only the
        // sampled-data check stands between the nominal and the dome top.
        let s = FilterSettings::builder().level(c).dt(1.0).u_max(100.0).alpha(1e9).build().unwrap();
        let mut barrier = BarrierFilter::new(s, &f).unwrap();
        let mut clf = ClfCbfFilter::new(s, &f).unwrap();
        for out in [barrier.filter(&f, p.into(), u.into(), 0.0), clf.filter(&f, p.into(), u.into(), 0.0)] {
            prop_assert!(f.value(out.next) <= c);
            dense_check(&f, p, out.next.into(), c).map_err(TestCaseError::fail)?;
        }
    }
}

/// The paper's filter has no sampled-data check: with a long control period, the
/// projected command overshoots the goal into an obstacle behind it. The barrier filter
/// on the same state stays safe. (V = ‖p‖², unsafe box [−2, −1] × [−0.5, 0.5].)
#[test]
fn paper_filter_overshoots_where_barrier_does_not() {
    let unsafe_box = AxisBox {
        lo: [-2.0, -0.5],
        hi: [-1.0, 0.5],
    };
    let f = QuadraticField::radial([0.0, 0.0], 1.0, vec![unsafe_box]);
    assert_eq!(f.certified_level(), 1.0);
    let s = FilterSettings::builder()
        .dt(6.0)
        .level(0.9)
        .build()
        .unwrap();
    let p = [0.5, 0.0];
    // Nominal zero: V = 0.25, ∇V = (1, 0), the paper projects 0 to (−0.25, 0).
    let mut paper = PaperFilter::new(s);
    let out = paper.filter(&f, p.into(), hclbf::vector(0.0, 0.0), 0.0);
    assert_eq!(out.command, hclbf::vector(-0.25, 0.0));
    assert_eq!(out.next, hclbf::point(-1.0, 0.0));
    assert!(in_box(out.next.into(), &unsafe_box));
    let mut barrier = BarrierFilter::new(s, &f).unwrap();
    let out = barrier.filter(&f, p.into(), hclbf::vector(-0.25, 0.0), 0.0);
    assert!(
        !in_box(out.next.into(), &unsafe_box) && f.value(out.next) <= 0.9,
        "{out:?}"
    );
    assert_eq!(out.halvings, 1);
}

// ---- The grid field (bilinear interpolant of cell-centre values) ----------------------

use hclbf::Field;
use hclbf::filter::GridField;
use hclbf::grid::{CellKind, Grid, Mask};

/// A random grid field: shape 3..10 per axis, random cell size and origin, ~25 % unsafe
/// cells, one goal, random W on free cells (the filters need no harmonicity, only the
/// bilinear interpolant, so random W exercises more shapes).
fn grid_field() -> impl Strategy<Value = Field> {
    (3usize..10, 3usize..10, 0.1..2.0f64, vec2(5.0)).prop_flat_map(|(nx, ny, h, o)| {
        let n = nx * ny;
        (prop::collection::vec((0.0..1.0f64, 1e-3..1.0f64), n), 0..n).prop_map(
            move |(cells, goal)| {
                let grid = Grid::new(o, h, [nx, ny]).unwrap();
                let mut kinds = Vec::with_capacity(n);
                let mut log_w = Vec::with_capacity(n);
                for (idx, (u, w)) in cells.iter().enumerate() {
                    let (k, l) = if idx == goal {
                        (CellKind::Goal, 0.0)
                    } else if *u < 0.25 {
                        (CellKind::Unsafe, f64::NEG_INFINITY)
                    } else {
                        (CellKind::Free, w.ln())
                    };
                    kinds.push(k);
                    log_w.push(l);
                }
                Field::from_log_w(&Mask::new(grid, kinds).unwrap(), log_w).unwrap()
            },
        )
    })
}

/// A point of the grid box at fractional position `f ∈ [0, 1)²`.
fn at(field: &Field, f: [f64; 2]) -> [f64; 2] {
    let g = field.grid();
    let (o, u) = (g.origin(), g.upper());
    [o[0] + f[0] * (u[0] - o[0]), o[1] + f[1] * (u[1] - o[1])]
}

fn frac2() -> impl Strategy<Value = [f64; 2]> {
    [0.0..0.999_999f64, 0.0..0.999_999f64]
}

/// Distance from `q` to the closed square `[lo, hi]` (∞-norm).
fn dist_to_square(q: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    let dx = (lo[0] - q[0]).max(q[0] - hi[0]).max(0.0);
    let dy = (lo[1] - q[1]).max(q[1] - hi[1]).max(0.0);
    dx.max(dy)
}

/// Dense check of a step on a grid field, with the field's own `value` and `kind_at`.
fn grid_dense_check(f: &Field, p: [f64; 2], next: [f64; 2], c: f64) -> Result<(), String> {
    for q in samples(p, next) {
        let v = f.value(q.into());
        if v > c + 1e-12 {
            return Err(format!(
                "V({q:?}) = {v} > c = {c} on the step {p:?} → {next:?}"
            ));
        }
        if f.kind_at(q.into()) == CellKind::Unsafe {
            return Err(format!(
                "step {p:?} → {next:?} enters an unsafe cell at {q:?}"
            ));
        }
    }
    Ok(())
}

/// A grid field, a start with `V(p) < c* − 1e-6`, and a level between them.
fn grid_scenario() -> impl Strategy<Value = (Field, [f64; 2], f64)> {
    (grid_field(), frac2(), 0.0..1.0f64).prop_filter_map(
        "start must be certified-safe",
        |(f, fp, frac)| {
            let p = at(&f, fp);
            let top = GridField::new(&f).certified_level() - 1e-6;
            let v = f.value(p.into());
            (v < top).then(|| {
                let c = v + frac * (top - v);
                (f, p, c)
            })
        },
    )
}

proptest! {
    #![proptest_config(cfg(256))]

    /// GridField::segment_max vs the field's own point evaluations along the segment:
    /// never below a sample; above the densest sample by at most L/N + C/N², where along
    /// the segment V is piecewise quadratic in t with slope L ≤ √2·len/h (W ∈ [0, 1]) and
    /// curvature C ≤ (len/h)², with kinks at patch borders (so a missed peak costs up to
    /// L/(2N)); exactly 1 if an end is outside.
    #[test]
    fn grid_segment_max_matches_dense(f in grid_field(), fa in frac2(), fb in frac2(),
                                      outside in prop::bool::weighted(0.1)) {
        let gf = GridField::new(&f);
        let a = at(&f, fa);
        let mut b = at(&f, fb);
        if outside {
            b[0] = f.grid().upper()[0] + 0.1;
        }
        let m = gf.segment_max(a.into(), b.into());
        let dense = samples(a, b).map(|q| f.value(q.into())).fold(f64::NEG_INFINITY, f64::max);
        if outside {
            prop_assert_eq!(m, 1.0);
        } else {
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let r = len / f.grid().cell();
            let n = SAMPLES as f64;
            prop_assert!(m >= dense - 1e-12, "{m} < {dense}");
            prop_assert!(m <= dense + 1.5 * r / n + r * r / (n * n) + 1e-12, "{m} ≫ {dense}");
        }
    }

    /// GridField::segment_meets_unsafe vs dense sampling with the field's `kind_at`: a
    /// sample in an unsafe cell (or outside) implies `true`; `true` implies a sample within
    /// len/N + 2e-9 h of an unsafe square.
    #[test]
    fn grid_unsafe_test_matches_dense(f in grid_field(), fa in frac2(), fb in frac2()) {
        let gf = GridField::new(&f);
        let (a, b) = (at(&f, fa), at(&f, fb));
        let hit = gf.segment_meets_unsafe(a.into(), b.into());
        if samples(a, b).any(|q| f.kind_at(q.into()) == CellKind::Unsafe) {
            prop_assert!(hit);
        }
        if hit {
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let e = len / SAMPLES as f64 + 2e-9 * f.grid().cell() + 1e-12;
            let squares: Vec<_> = (0..f.grid().len())
                .filter(|&i| f.kinds()[i] == CellKind::Unsafe)
                .map(|i| f.grid().cell_square(i))
                .collect();
            prop_assert!(samples(a, b).any(|q| squares.iter().any(|(lo, hi)| dist_to_square(q, <[f64; 2]>::from(*lo), <[f64; 2]>::from(*hi)) <= e)));
        }
    }

    /// c* is a lower bound of V on every unsafe square (dense 41×41 samples per square).
    #[test]
    fn grid_certified_level_bounds_unsafe_squares(f in grid_field()) {
        let c = GridField::new(&f).certified_level();
        prop_assert!(c <= 1.0);
        for i in (0..f.grid().len()).filter(|&i| f.kinds()[i] == CellKind::Unsafe) {
            let (lo, hi) = f.grid().cell_square(i);
            for a in 0..=40 {
                for b in 0..=40 {
                    let q = [lo[0] + (hi[0] - lo[0]) * a as f64 / 40.0, lo[1] + (hi[1] - lo[1]) * b as f64 / 40.0];
                    prop_assert!(f.value(q.into()) >= c - 1e-12);
                }
            }
        }
    }

    /// Barrier and clf-cbf steps on the grid field: successor in {V ≤ c}, dense samples of
    /// the segment in {V ≤ c} and in no unsafe cell.
    #[test]
    fn grid_filter_steps_are_safe((f, p, c) in grid_scenario(), u in vec2(20.0), dt in 0.01..1.0f64) {
        let gf = GridField::new(&f);
        let s = FilterSettings::builder().level(c).dt(dt).u_max(10.0).build().unwrap();
        let mut barrier = BarrierFilter::new(s, &gf).unwrap();
        let mut clf = ClfCbfFilter::new(s, &gf).unwrap();
        for out in [barrier.filter(&gf, p.into(), u.into(), 0.0), clf.filter(&gf, p.into(), u.into(), 0.0)] {
            prop_assert!(f.value(out.next) <= c);
            grid_dense_check(&f, p, out.next.into(), c).map_err(TestCaseError::fail)?;
        }
    }

    /// Closed loop on the grid field, 30 steps of an adversarial nominal (large multiple of
    /// ∇V plus a bias), barrier filter: every segment stays safe.
    #[test]
    fn grid_closed_loop_stays_safe((f, p0, c) in grid_scenario(), gain in 1.0..50.0f64,
                                   bias in vec2(5.0), dt in 0.05..0.5f64) {
        let gf = GridField::new(&f);
        let s = FilterSettings::builder().level(c).dt(dt).build().unwrap();
        let mut filt = BarrierFilter::new(s, &gf).unwrap();
        let mut p = p0;
        for _ in 0..30 {
            let g = gf.gradient(p.into());
            let u = [gain * g[0] + bias[0], gain * g[1] + bias[1]];
            let out = filt.filter(&gf, p.into(), u.into(), 0.0);
            grid_dense_check(&f, p, out.next.into(), c).map_err(TestCaseError::fail)?;
            p = <[f64; 2]>::from(out.next);
        }
    }
}
