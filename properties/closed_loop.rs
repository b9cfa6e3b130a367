//! Closed-loop safety over random scenarios (docs/FILTERS.md, "closed loop"): for the
//! `barrier` and `clf-cbf` filters, under any nominal policy (goal-seeking, adversarial,
//! random) and any control period, no sample point and no segment between consecutive
//! samples meets a square that is unsafe under the specification at that time — across
//! phase changes, obstacles appearing included.
//!
//! Assumptions checked here, not assumed away: the start is outside every square unsafe in
//! the filter's field at t = 0 (lookahead included); every region that appears has the
//! lookahead its escape needs (`hclbf::sim::lookaheads`, the audit's check: a scenario
//! without it is refused by `audit` and `certify`, so it is rejected here). A region that
//! appears in the field over the point is *not* excused: the loop must leave it before it
//! opens (docs/FILTERS.md, "Regions that appear"). For the ideal point (no robot model, the
//! legacy loop without escape) such cases are still rejected, and the regression
//! `counterexamples/appearing_on_start.json` shows the engulfment itself.
//!
//! Two oracles, both independent of the filters' geometry, and a case fails on either:
//! - the judge (`hclbf::judge`): the formula's own boxes read from the STL text, exact
//!   segment/box distances for the robot's clearance, no cells. It shares nothing with
//!   compilation, so a compile fault that field, filter and cell checker inherit alike
//!   (boxes rounded inward: found planted, issue 22) is still caught;
//! - the `TrajectoryChecker` (slab clipping against the specification's compiled cells),
//!   which is what `certify` judges by: stricter by up to a cell, so it also pins the
//!   cell-level margin the filters promise.
//!
//! `no_unsafe_entry_with_boxes_off_the_grid` puts box edges off the cell edges and lets the
//! clearance be 0, where only the judge sees the difference between a box and its cells.
//! A failure is shrunk by proptest and then written as a replayable counterexample file
//! under `counterexamples/`.

use hclbf::judge::Judge;
use hclbf::scenario::{FilterKind, PolicyKind, RobotModel, Scenario};
use hclbf::sim::{COUNTEREXAMPLE_FORMAT, Counterexample, Expectation, TrajectoryChecker};
use proptest::prelude::*;
use proptest::test_runner::{TestError, TestRunner};

use crate::common::config;

#[derive(Clone, Debug)]
struct Case {
    toml: String,
    filter: FilterKind,
    policy: PolicyKind,
    seed: u64,
    dt: f64,
    start: [f64; 2],
    steps: usize,
    robot: RobotModel,
}

fn arb_box(n: u32) -> impl Strategy<Value = (u32, u32, u32, u32)> {
    (0..n - 2, 0..n - 2, 1u32..6, 1u32..6)
        .prop_map(move |(i, j, w, h)| (i, j, (i + w).min(n), (j + h).min(n)))
}

/// How far (in cells) each edge of a box moves inward, off the cell edges: mostly not at
/// all, else by up to 0.45 of a cell (so a box one cell wide keeps a width).
/// The filters with a safety guarantee, for every suite.
fn arb_filter() -> impl Strategy<Value = FilterKind> {
    prop_oneof![Just(FilterKind::Barrier), Just(FilterKind::ClfCbf)]
}

/// Every nominal policy, the adversarial ones included, for every suite.
fn arb_policy() -> impl Strategy<Value = PolicyKind> {
    prop_oneof![
        Just(PolicyKind::Goal),
        Just(PolicyKind::Adversarial),
        Just(PolicyKind::AdversarialGradient),
        Just(PolicyKind::Random),
    ]
}

fn arb_shift() -> impl Strategy<Value = [f64; 4]> {
    let edge = || prop_oneof![2 => Just(0.0), 1 => 0.0..0.45f64];
    (edge(), edge(), edge(), edge()).prop_map(|(a, b, c, d)| [a, b, c, d])
}

fn arb_case() -> impl Strategy<Value = Case> {
    arb_case_with(Just([0.0; 4]).boxed(), false)
}

/// Cases of [`arb_case`] whose obstacle edges move off the cell edges by `shift`; with
/// `point_robot`, the clearance is 0 in half of them.
fn arb_case_with(shift: BoxedStrategy<[f64; 4]>, point_robot: bool) -> impl Strategy<Value = Case> {
    (16u32..=28).prop_flat_map(move |n| {
        (
            Just(n),
            arb_box(n),
            prop::collection::vec((arb_box(n), prop_oneof![3 => Just(None), 1 => (1u32..6, 2u32..8).prop_map(Some)], shift.clone()), 1..=3),
            arb_filter(),
            arb_policy(),
            any::<u64>(),
            prop_oneof![Just(0.05), Just(0.2), 0.01..0.3f64],
            (0.02..0.98f64, 0.02..0.98f64),
            prop_oneof![Just(0.05), Just(0.5), 0.01..2.0f64],
            (
                prop_oneof![Just(0.0), 0.0..0.05f64],
                prop_oneof![Just(0.1), 0.02..2.0f64],
                prop_oneof![Just(0.005), 0.0..0.02f64],
            ),
            if point_robot { any::<bool>().boxed() } else { Just(false).boxed() },
        )
            .prop_map(|(n, goal, obstacles, filter, policy, seed, dt, start, admittance, robot, point)| {
                let h = 1.0 / f64::from(n);
                let b = |(i0, j0, i1, j1): (u32, u32, u32, u32), s: [f64; 4]| {
                    format!(
                        "x >= {} & x <= {} & y >= {} & y <= {}",
                        (f64::from(i0) + s[0]) * h,
                        (f64::from(i1) - s[1]) * h,
                        (f64::from(j0) + s[2]) * h,
                        (f64::from(j1) - s[3]) * h
                    )
                };
                let mut formula = format!("F[0,20]({})", b(goal, [0.0; 4]));
                for (o, when, s) in &obstacles {
                    let (a, w) = when.unwrap_or((0, 20));
                    formula += &format!(" & G[{a},{}] !({})", a + w, b(*o, *s));
                }
                let robot = if point { (0.0, robot.1, 0.0) } else { robot };
                let toml = format!(
                    "name = \"random\"\n[workspace]\nx = [0.0, 1.0]\ny = [0.0, 1.0]\ncells = [{n}, {n}]\n[spec]\nlookahead = 1.0\nformula = \"{formula}\"\n[filter]\nu_max = 0.5\n[policy]\nf_max = 1.0\nadmittance = {admittance}\n[robot]\nradius = {}\nspeed = {}\ntracking = {}\n",
                    robot.0, robot.1, robot.2
                );
                Case {
                    toml,
                    filter,
                    policy,
                    seed,
                    dt,
                    start: [start.0, start.1],
                    steps: 80,
                    robot: RobotModel {
                        radius: robot.0,
                        speed: robot.1,
                        tracking: robot.2,
                    },
                }
            })
    })
}

/// A box that appears over the start: it enters the field 0.5 s after t = 0 and opens
/// `lookahead` later, with the start inside its footprint, so the loop must escape it
/// (found missing by hand: `clf-cbf`'s soft descent turned the escape toward the goal and
/// through the box, examples/appear_and_leave.toml from (-0.4, 0)).
fn arb_engulfing_case() -> impl Strategy<Value = Case> {
    (20u32..=28).prop_flat_map(|n| {
        (
            Just(n),
            arb_box(n),
            (n / 3..n / 2, n / 3..n / 2, 3u32..8, 3u32..8),
            (0.0..1.0f64, 0.0..1.0f64),
            1.5..4.0f64,
            arb_filter(),
            arb_policy(),
            any::<u64>(),
            prop_oneof![Just(0.05), 0.02..0.2f64],
            (0.0..0.03f64, 0.1..0.5f64, 0.0..0.01f64),
        )
            .prop_map(
                |(n, goal, (i, j, w, hgt), (fx, fy), lookahead, filter, policy, seed, dt, robot)| {
                    let h = 1.0 / f64::from(n);
                    let b = |(i0, j0, i1, j1): (u32, u32, u32, u32)| {
                        format!(
                            "x >= {} & x <= {} & y >= {} & y <= {}",
                            f64::from(i0) * h,
                            f64::from(i1) * h,
                            f64::from(j0) * h,
                            f64::from(j1) * h
                        )
                    };
                    let opens = 0.5 + lookahead;
                    let boxed = (i, j, i + w, j + hgt);
                    let formula = format!(
                        "F[0,30]({}) & G[{opens},{}] !({})",
                        b(goal),
                        opens + 3.0,
                        b(boxed)
                    );
                    let toml = format!(
                        "name = \"engulfing\"\n[workspace]\nx = [0.0, 1.0]\ny = [0.0, 1.0]\ncells = [{n}, {n}]\n[spec]\nlookahead = {lookahead}\nformula = \"{formula}\"\n[filter]\nu_max = 0.5\n[policy]\nf_max = 1.0\n[robot]\nradius = {}\nspeed = {}\ntracking = {}\n",
                        robot.0, robot.1, robot.2
                    );
                    let start = [
                        (f64::from(i) + fx * f64::from(w)) * h,
                        (f64::from(j) + fy * f64::from(hgt)) * h,
                    ];
                    Case {
                        toml,
                        filter,
                        policy,
                        seed,
                        dt,
                        start,
                        steps: ((opens + 2.0) / dt).ceil() as usize,
                        robot: RobotModel {
                            radius: robot.0,
                            speed: robot.1,
                            tracking: robot.2,
                        },
                    }
                },
            )
    })
}

fn counterexample(case: &Case, expect: Expectation, description: &str) -> Counterexample {
    Counterexample {
        format: COUNTEREXAMPLE_FORMAT.into(),
        description: description.into(),
        expect,
        scenario: case.toml.clone(),
        filter: case.filter,
        dt: case.dt,
        policy: case.policy,
        seed: case.seed,
        start: case.start,
        steps: case.steps,
        violation: None,
        stop_at_goal: true,
        actor: None,
        robot: Some(case.robot),
    }
}

/// `Ok(())` when safe or when an assumption does not hold (rejected); `Err` with the
/// violation otherwise.
fn check(case: &Case) -> Result<(), TestCaseError> {
    let scenario = match Scenario::from_toml(&case.toml, "case") {
        Ok(s) => s,
        Err(e) => return Err(TestCaseError::reject(e.to_string())),
    };
    let problem = match hclbf::Problem::new(scenario, "case") {
        Ok(p) => p,
        // A goal box overruled or holding no cell: not a safety question.
        Err(e) => return Err(TestCaseError::reject(e.to_string())),
    };
    // C1 is judged by what the filter sees: with the lookahead a region may already be in the
    // field at t = 0 (found by this suite: a start in the ring of cells touching a box that
    // the specification forbids only from t = 1; counterexamples/closed_loop-6b3712b169cc88dd.json).
    let mut field_checker = TrajectoryChecker::with_lookahead(&problem.schedule, &problem.grid);
    if field_checker.point_unsafe(0.0, case.start) {
        return Err(TestCaseError::reject(
            "start in an unsafe square of the field",
        ));
    }
    // The judge, for the body the cell checker judges (the reference's clearance).
    let judge = Judge::new(&problem.formula)
        .map_err(|e| TestCaseError::fail(format!("the judge cannot read the formula: {e}")))?
        .with_workspace(
            <[f64; 2]>::from(problem.grid.origin()),
            <[f64; 2]>::from(problem.grid.upper()),
        );
    let escape_on = case.robot != RobotModel::IDEAL_POINT;
    if escape_on {
        let solved = match hclbf::SolvedScenario::solve(problem) {
            Ok(s) => s,
            Err(e) => return Err(TestCaseError::reject(e.to_string())),
        };
        if hclbf::sim::lookaheads(&solved)
            .iter()
            .any(|l| l.has < l.needs)
        {
            return Err(TestCaseError::reject(
                "a region's lookahead is shorter than its escape needs (refused by the audit)",
            ));
        }
    }
    let cx = counterexample(case, Expectation::Violation, "");
    let sim = match cx.replay() {
        Ok(s) => s,
        // The automatic level needs c* > gap; a field with no room is not a safety case.
        Err(e) => return Err(TestCaseError::reject(e.to_string())),
    };
    let dt = case.dt;
    let mut points: Vec<[f64; 2]> = sim.steps.iter().map(|s| s.p).collect();
    points.push(sim.final_point);
    for (k, &q) in points.iter().enumerate().skip(1) {
        let (t0, t1) = ((k - 1) as f64 * dt, k as f64 * dt);
        if !escape_on && field_checker.point_unsafe(t1, q) && !field_checker.point_unsafe(t0, q) {
            return Err(TestCaseError::reject(
                "a region appeared in the field over the point",
            ));
        }
    }
    let times: Vec<f64> = (0..points.len()).map(|k| k as f64 * dt).collect();
    let judgement = judge.judge(&times, &points, case.robot.clearance());
    // Both verdicts in the failure, so that a shrunk case says which oracle saw it.
    let cells = match sim.violations.first() {
        None => "no entry".to_owned(),
        Some(v) => format!(
            "{} violations; first: step {} t = {:.3} {:?} {:?} -> {:?} (cell {:?})",
            sim.violations.len(),
            v.step,
            v.t,
            v.kind,
            v.p,
            v.q,
            v.cell
        ),
    };
    if !judgement.safe() || !sim.violations.is_empty() {
        return Err(TestCaseError::fail(format!(
            "the judge: {}; the cell checker: {cells}",
            judgement.describe(&judge)
        )));
    }
    Ok(())
}

#[test]
fn no_unsafe_entry_in_closed_loop() {
    run_suite(arb_case(), "counterexamples/proptest/closed_loop.txt", 48);
}

#[test]
fn no_unsafe_entry_with_boxes_off_the_grid() {
    run_suite(
        arb_case_with(arb_shift().boxed(), true),
        "counterexamples/proptest/closed_loop_off_grid.txt",
        32,
    );
}

#[test]
fn regions_that_appear_over_the_robot_are_left_before_they_open() {
    run_suite(
        arb_engulfing_case(),
        "counterexamples/proptest/closed_loop_engulfing.txt",
        32,
    );
}

fn run_suite(strategy: impl Strategy<Value = Case>, persisted: &'static str, cases: u32) {
    let mut cfg = config(persisted, cases);
    cfg.max_global_rejects = 10_000;
    let mut runner = TestRunner::new(cfg);
    match runner.run(&strategy, |case| check(&case)) {
        Ok(()) => {}
        Err(TestError::Fail(why, case)) => {
            let mut cx = counterexample(
                &case,
                Expectation::Violation,
                "closed-loop safety (properties/closed_loop.rs): found by proptest, shrunk; \
                 turn `expect` into \"safe\" once fixed and keep the file as a regression case",
            );
            cx.violation = cx.replay().ok().and_then(|s| s.violations.first().cloned());
            let path = format!(
                "counterexamples/closed_loop-{}.json",
                hclbf::io::text_hash(&format!("{case:?}"))
            );
            let body = serde_json::to_string_pretty(&cx).expect("serialisable");
            hclbf::io::write_atomic(std::path::Path::new(&path), body.as_bytes())
                .expect("write the counterexample");
            panic!("{why}\nminimal case: {case:?}\ncounterexample written to {path}");
        }
        Err(TestError::Abort(why)) => panic!("aborted: {why}"),
    }
}
