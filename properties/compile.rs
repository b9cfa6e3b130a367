//! Compilation soundness (docs/COMPILE.md): a point that violates an active `G` constraint
//! lies in an unsafe cell, and every goal cell satisfies its `F` box.
//!
//! Formulas are drawn from the whole AST — conjunctions of bounded `G`/`F` over arbitrary
//! Boolean combinations of atoms — and kept when the audit accepts them, so a construct the
//! audit starts to accept is covered here without new test code. The reference is the STL
//! Boolean semantics (`stl::satisfied` on a one-sample trace), not the compiler's regions.

use hclbf::compile::{CompileError, SQUARE_SLACK, Schedule, compile_formula};
use hclbf::grid::{CellKind, Grid};
use hclbf::stl::strategy::arb_op;
use hclbf::stl::{Formula, FragmentClass, Interval, Trace, audit, satisfied};
use proptest::prelude::*;

use crate::common::config;

/// A constant: on the lattice of cell edges and centres (where rounding bites) or anywhere.
fn arb_const() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => (-8i32..=8).prop_map(|k| f64::from(k) * 0.125),
        1 => (-10i32..=10).prop_map(|k| f64::from(k) * 0.1),
        1 => -1.2..1.2f64,
    ]
}

fn arb_atom() -> impl Strategy<Value = Formula> {
    (prop_oneof![Just("x"), Just("y")], arb_op(), arb_const()).prop_map(|(v, op, c)| {
        Formula::Pred {
            var: v.to_string(),
            op,
            c,
        }
    })
}

fn and_all(items: Vec<Formula>) -> Formula {
    items
        .into_iter()
        .reduce(|a, b| Formula::And(Box::new(a), Box::new(b)))
        .expect("non-empty")
}

/// Any Boolean combination of atoms (no temporal operators), depth ≤ 3, with the shapes
/// the fragments name (conjunctions, their negations and disjunctions) drawn often enough
/// that accepted formulas exercise every construct.
fn arb_body() -> impl Strategy<Value = Formula> {
    let lit = prop_oneof![
        3 => arb_atom(),
        1 => arb_atom().prop_map(|a| Formula::Not(Box::new(a))),
    ];
    let conj = proptest::collection::vec(lit, 1..=4).prop_map(and_all);
    prop_oneof![
        2 => conj.clone(),
        2 => conj.clone().prop_map(|c| Formula::Not(Box::new(c))),
        1 => proptest::collection::vec(conj, 2..=3).prop_map(|cs| {
            cs.into_iter()
                .reduce(|a, b| Formula::Or(Box::new(a), Box::new(b)))
                .expect("non-empty")
        }),
        2 => arb_any_body(),
    ]
}

fn arb_any_body() -> impl Strategy<Value = Formula> {
    arb_atom().prop_recursive(3, 12, 3, |inner| {
        prop_oneof![
            inner.clone().prop_map(|a| Formula::Not(Box::new(a))),
            (inner.clone(), inner.clone())
                .prop_map(|(a, b)| Formula::And(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Formula::Or(Box::new(a), Box::new(b))),
            (inner.clone(), inner).prop_map(|(a, b)| Formula::Implies(Box::new(a), Box::new(b))),
        ]
    })
}

fn arb_interval() -> impl Strategy<Value = Interval> {
    (0u32..=4, 1u32..=8).prop_map(|(a, w)| Interval::bounded(f64::from(a), f64::from(a + w)))
}

/// One goal conjunct first (a specification without one is rejected by design), then up
/// to three more `G`/`F` conjuncts.
fn arb_spec() -> impl Strategy<Value = Formula> {
    let conjunct =
        (prop::bool::weighted(0.75), arb_interval(), arb_body()).prop_map(|(g, iv, b)| {
            if g {
                Formula::Always(iv, Box::new(b))
            } else {
                Formula::Eventually(iv, Box::new(b))
            }
        });
    let goal =
        (arb_interval(), arb_body()).prop_map(|(iv, b)| Formula::Eventually(iv, Box::new(b)));
    (goal, proptest::collection::vec(conjunct, 1..=3)).prop_map(|(g, rest)| {
        rest.into_iter()
            .fold(g, |acc, c| Formula::And(Box::new(acc), Box::new(c)))
    })
}

fn accepted() -> impl Strategy<Value = Formula> {
    arb_spec().prop_filter("outside the fragments", |f| {
        audit(f, None).class != FragmentClass::Outside
    })
}

fn arb_grid() -> impl Strategy<Value = Grid> {
    (
        prop_oneof![Just(-1.0), Just(-0.75), -1.1..-0.4f64],
        prop_oneof![Just(-1.0), Just(-0.5), -1.1..-0.4f64],
        prop_oneof![Just(0.125), Just(0.1), Just(0.25), 0.05..0.3f64],
        4usize..=24,
        4usize..=24,
    )
        .prop_map(|(ox, oy, h, nx, ny)| Grid::new([ox, oy], h, [nx, ny]).expect("valid grid"))
}

/// A point: anywhere in the grid, on a cell edge, on a lattice point, or on (or one ulp
/// beside) a constant of the formula.
fn arb_point() -> impl Strategy<Value = (u8, f64, f64, i32, i32)> {
    (0u8..5, 0.0..1.0f64, 0.0..1.0f64, -8i32..=8, -8i32..=8)
}

fn constants(f: &Formula, axis: &str, out: &mut Vec<f64>) {
    match f {
        Formula::Pred { var, c, .. } if var == axis => out.push(*c),
        Formula::Pred { .. } | Formula::True | Formula::False => {}
        Formula::Not(a) | Formula::Always(_, a) | Formula::Eventually(_, a) => {
            constants(a, axis, out)
        }
        Formula::And(a, b)
        | Formula::Or(a, b)
        | Formula::Implies(a, b)
        | Formula::Until(_, a, b) => {
            constants(a, axis, out);
            constants(b, axis, out);
        }
    }
}

fn point_in(grid: &Grid, f: &Formula, sel: (u8, f64, f64, i32, i32)) -> [f64; 2] {
    let (mode, u, v, a, b) = sel;
    if mode >= 3 {
        let pick = |axis: &str, u: f64, nudge: i32| -> Option<f64> {
            let mut cs = Vec::new();
            constants(f, axis, &mut cs);
            let c = *cs.get((u * cs.len() as f64) as usize)?;
            Some(match nudge.rem_euclid(3) {
                0 => c,
                1 => c.next_up(),
                _ => c.next_down(),
            })
        };
        let o = grid.origin();
        let up = grid.upper();
        let x = pick("x", u, a).unwrap_or(o[0] + u * (up[0] - o[0]));
        let y = if mode == 3 {
            o[1] + v * (up[1] - o[1])
        } else {
            pick("y", v, b).unwrap_or(o[1] + v * (up[1] - o[1]))
        };
        return [x, y];
    }
    let o = grid.origin();
    let up = grid.upper();
    let [nx, ny] = grid.shape();
    match mode {
        0 => [o[0] + u * (up[0] - o[0]), o[1] + v * (up[1] - o[1])],
        1 => [
            o[0] + ((u * nx as f64).floor()) * grid.cell(),
            o[1] + ((v * ny as f64).floor()) * grid.cell(),
        ],
        _ => [f64::from(a) * 0.125, f64::from(b) * 0.125],
    }
}

fn holds(body: &Formula, p: [f64; 2]) -> bool {
    let trace = Trace::new(
        1.0,
        vec![("x".into(), vec![p[0]]), ("y".into(), vec![p[1]])],
    )
    .expect("finite one-sample trace");
    satisfied(body, &trace).expect("body over x and y")[0]
}

fn conjuncts(f: &Formula, out: &mut Vec<Formula>) {
    match f {
        Formula::And(a, b) => {
            conjuncts(a, out);
            conjuncts(b, out);
        }
        other => out.push(other.clone()),
    }
}

/// Every cell whose closed square (as the grid computes it) contains `p`.
fn cells_containing(grid: &Grid, p: [f64; 2]) -> Vec<usize> {
    (0..grid.len())
        .filter(|&i| {
            let (lo, hi) = grid.cell_square(i);
            (0..2).all(|k| lo[k] <= p[k] && p[k] <= hi[k])
        })
        .collect()
}

proptest! {
    #![proptest_config({
        let mut c = config("counterexamples/proptest/compile.txt", 256);
        c.max_global_rejects = 100_000;
        c.max_local_rejects = 1_000_000;
        c
    })]

    /// Whatever the audit accepts, the compiler compiles (or rejects only for lack of a
    /// goal cell, which depends on the grid, not the formula).
    #[test]
    fn audit_accepted_formulas_compile(f in accepted()) {
        match compile_formula(&f) {
            Ok(_) => {}
            Err(e) => prop_assert!(false, "audit accepts `{}` but compile says: {}", f, e),
        }
    }

    /// Claim 1: violations of active `G` bodies lie in unsafe cells.
    #[test]
    fn violations_lie_in_unsafe_cells(
        f in accepted(),
        grid in arb_grid(),
        sels in proptest::collection::vec(arb_point(), 1..48),
        t in prop_oneof![0.0..10.0f64, (0u32..=10).prop_map(f64::from)],
        goal in 0usize..3,
    ) {
        let spec = compile_formula(&f).expect("accepted formulas compile");
        let schedule = Schedule::new(spec, 0.5);
        let key = schedule.key_at(t, goal);
        // The claim holds for the cells whether or not a goal cell survives.
        let (mask, _) = schedule.mask_unchecked(&grid, &key);
        let mut parts = Vec::new();
        conjuncts(&f, &mut parts);
        for sel in sels {
            let p = point_in(&grid, &f, sel);
            if grid.cell_of(p).is_none() {
                continue; // outside: unsafe by the border convention
            }
            for c in &parts {
                let Formula::Always(iv, body) = c else { continue };
                let hi = iv.hi.expect("accepted intervals are bounded");
                if !(iv.lo <= t && t <= hi) || holds(body, p) {
                    continue;
                }
                for idx in cells_containing(&grid, p) {
                    prop_assert_eq!(
                        mask.kind(idx), CellKind::Unsafe,
                        "p = {:?} violates `{}` at t = {} but cell {} is {:?}", p, c, t, idx, mask.kind(idx)
                    );
                }
            }
        }
    }

    /// Claim 2: every goal cell's square (shrunk by the slack) satisfies its `F` body.
    #[test]
    fn goal_cells_satisfy_their_box(
        f in accepted(),
        grid in arb_grid(),
        t in 0.0..16.0f64,
        goal in 0usize..3,
        probes in proptest::collection::vec((0.0..1.0f64, 0.0..1.0f64), 4),
    ) {
        let spec = compile_formula(&f).expect("accepted formulas compile");
        let schedule = Schedule::new(spec, 0.5);
        let key = schedule.key_at(t, goal);
        let body = hclbf::stl::parse(&schedule.spec.goals[key.goal].source)
            .expect("printed formulas parse");
        let Formula::Eventually(_, body) = body else {
            return Err(TestCaseError::fail("goal source is an eventually"));
        };
        let mask = match schedule.mask(&grid, &key, t) {
            Ok((m, _)) => m,
            Err(CompileError::EmptyGoal { .. }) => return Ok(()),
            Err(e) => return Err(TestCaseError::fail(e.to_string())),
        };
        let e = 2.0 * SQUARE_SLACK * grid.cell();
        for idx in (0..grid.len()).filter(|&i| mask.kind(i) == CellKind::Goal) {
            let (lo, hi) = grid.cell_square(idx);
            let (lo, hi) = ([lo[0] + e, lo[1] + e], [hi[0] - e, hi[1] - e]);
            let corners = [lo, hi, [lo[0], hi[1]], [hi[0], lo[1]]];
            let inner = probes.iter().map(|&(u, v)| [lo[0] + u * (hi[0] - lo[0]), lo[1] + v * (hi[1] - lo[1])]);
            for p in corners.into_iter().chain(inner) {
                prop_assert!(holds(&body, p), "goal cell {} point {:?} violates `{}`", idx, p, body);
            }
        }
    }
}
