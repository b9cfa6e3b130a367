//! Goal reaching (docs/FILTERS.md, "Goal reaching"): for the `paper` and `clf-cbf` filters,
//! random workspaces (`hclbf::grid::generate::random_rectangles`), the goal policy, starts in
//! free cells joined to the goal.
//!
//! **The bound asserted.** Let `v_g` be the minimum of the interpolated V over the closed
//! squares of all non-goal cells, so `V(p) < v_g` puts `p` in a goal square. The paper's rule
//! `∇Vᵀu ≤ −kα V` gives, for the continuous flow, `V(t) ≤ V₀ e^{−kα t}`, so the goal is entered
//! before `ln(V₀ / v_g) / kα`. The loop is sampled; the suite asserts half that rate plus two
//! periods (one to register the entry):
//!
//! ```text
//! T = 2 ln(V₀ / v_g) / kα + 2 Δt
//! ```
//!
//! For `clf-cbf` the same rule is the soft constraint; the suite sets `ρ = 1e6`, so that the
//! slack is negligible wherever the decrease is feasible under the velocity bound, and the
//! hard barrier is implied by the decrease inside `{V ≤ c}`.
//!
//! **A run that misses the bound** is classified, and each class is checked independently
//! (plain evaluations of V, central finite differences for ∇V, dense sampling of segments,
//! point-in-square tests on the mask), so that a genuine limitation of the rule is told apart
//! from a bug:
//! - `PaperUnsafe` (paper only): the run met an unsafe square, *and* every step obeyed the
//!   paper's rule (the rule, not the implementation, sent it there);
//! - `PaperLongStep` (paper only): a step longer than half a cell (`|u| Δt > h/2`: the rule is a
//!   continuous-time condition, and on such a step its linearisation spans other patches), and
//!   every step obeyed the rule;
//! - `Saddle`: the run stalls at a non-goal point where the finite-difference gradient
//!   vanishes (`|∇V| h ≤ 1e-6 V`): no direction decreases V;
//! - `InfeasibleBound` (clf-cbf): at a visited point the decrease cannot be met within the
//!   velocity box, `u_max ‖∇V‖₁ < kα V` (finite differences, 1e-3 relative margin);
//! - `BarrierIncompatible` (clf-cbf): a step outside the certified set reported the hard barrier
//!   and the box incompatible;
//! - `Halved` (clf-cbf): the sampled-data step halved a command, and the unhalved step really
//!   rose above the ceiling or met an unsafe square (dense sampling).
//!
//! An unclassified miss, a clf-cbf unsafe entry, or a classification that the independent
//! check refutes, fails the suite: proptest shrinks it and it is written as a
//! `hclbf-counterexample/1` file under `counterexamples/` (with a `goal_reaching` record that
//! `tests/counterexamples.rs` replays).

use std::collections::VecDeque;

use hclbf::grid::CellKind;
use hclbf::grid::generate::random_rectangles;
use hclbf::scenario::{FilterKind, PolicyKind, RobotModel, Scenario};
use hclbf::sim::{COUNTEREXAMPLE_FORMAT, Counterexample, Expectation, Simulation};
use hclbf::{Field, SolvedScenario};
use proptest::prelude::*;
use proptest::test_runner::{TestError, TestRunner};

use crate::common::config;

/// ρ of the clf-cbf QP in this suite (see the module docs).
const RHO: f64 = 1e6;
/// Velocity bound of the clf-cbf QP.
const U_MAX: f64 = 1.0;

#[derive(Clone, Debug)]
struct Case {
    n: usize,
    rects: usize,
    seed: u64,
    filter: FilterKind,
    k_alpha: f64,
    dt: f64,
    start_cell: prop::sample::Index,
    offset: [f64; 2],
}

fn arb_case() -> impl Strategy<Value = Case> {
    (
        12usize..=20,
        0usize..=40,
        any::<u64>(),
        prop_oneof![Just(FilterKind::Paper), Just(FilterKind::ClfCbf)],
        0.3..1.0f64,
        prop_oneof![Just(0.01), 0.005..0.02f64],
        any::<prop::sample::Index>(),
        [0.2..0.8f64, 0.2..0.8f64],
    )
        .prop_map(
            |(n, rects, seed, filter, k_alpha, dt, start_cell, offset)| Case {
                n,
                rects,
                seed,
                filter,
                k_alpha,
                dt,
                start_cell,
                offset,
            },
        )
}

/// The scenario: the generator's mask on the unit square (cell `1/n`), every unsafe run of a
/// row as a keep-out box inset by a quarter cell (so it claims exactly its cells), the goal
/// cell as the goal box.
fn scenario_toml(case: &Case, k_alpha: f64) -> String {
    let mask = random_rectangles(case.n, case.rects, case.seed);
    let n = case.n;
    let h = 1.0 / n as f64;
    let kinds = mask.kinds();
    let boxed = |i0: usize, i1: usize, j: usize, inset: f64| {
        format!(
            "x >= {} & x <= {} & y >= {} & y <= {}",
            (i0 as f64 + inset) * h,
            (i1 as f64 - inset) * h,
            (j as f64 + inset) * h,
            (j as f64 + 1.0 - inset) * h
        )
    };
    let goal = kinds
        .iter()
        .position(|k| *k == CellKind::Goal)
        .expect("one goal");
    let (gi, gj) = (goal % n, goal / n);
    let mut formula = format!("F[0,100000]({})", boxed(gi, gi + 1, gj, 0.0));
    for j in 0..n {
        let mut i = 0;
        while i < n {
            if kinds[j * n + i] == CellKind::Unsafe {
                let i0 = i;
                while i < n && kinds[j * n + i] == CellKind::Unsafe {
                    i += 1;
                }
                formula += &format!(" & G[0,100000] !({})", boxed(i0, i, j, 0.25));
            } else {
                i += 1;
            }
        }
    }
    format!(
        "name = \"goal-reaching\"\n[workspace]\nx = [0.0, 1.0]\ny = [0.0, 1.0]\ncells = [{n}, {n}]\n\
         [spec]\nformula = \"{formula}\"\n\
         [filter]\nk_alpha = {k_alpha}\nu_max = {U_MAX}\nrho = {RHO}\n\
         [policy]\nk = 1.0\nd = 0.2\nf_max = 1.0\nadmittance = 1.0\n"
    )
}

/// Free cells joined to a goal cell through free cells (4-neighbourhood), by breadth-first
/// search on the mask: the independent reference for "connected to the goal".
fn connected_free_cells(kinds: &[CellKind], n: usize) -> Vec<usize> {
    let mut seen = vec![false; kinds.len()];
    let mut queue: VecDeque<usize> = (0..kinds.len())
        .filter(|&c| kinds[c] == CellKind::Goal)
        .collect();
    for &c in &queue {
        seen[c] = true;
    }
    while let Some(c) = queue.pop_front() {
        let (i, j) = (c % n, c / n);
        let nbrs = [
            (i > 0).then(|| c - 1),
            (i + 1 < n).then(|| c + 1),
            (j > 0).then(|| c - n),
            (j + 1 < n).then(|| c + n),
        ];
        for m in nbrs.into_iter().flatten() {
            if !seen[m] && kinds[m] != CellKind::Unsafe {
                seen[m] = true;
                queue.push_back(m);
            }
        }
    }
    (0..kinds.len())
        .filter(|&c| seen[c] && kinds[c] == CellKind::Free)
        .collect()
}

/// `v_g`: the minimum of V over the closed squares of the non-goal cells (the bilinear
/// interpolant's minimum over each quarter of a square is at a quarter corner; points on the
/// grid's upper edges are nudged inside, where V is defined, by 1e-9 h), less 1e-9.
fn goal_level(field: &Field) -> f64 {
    let g = field.grid();
    let h = g.cell();
    let up = g.upper();
    let mut m: f64 = 1.0;
    for (idx, k) in field.kinds().iter().enumerate() {
        if *k == CellKind::Goal {
            continue;
        }
        let (lo, _) = g.cell_square(idx);
        for dj in [0.0, 0.5, 1.0] {
            for di in [0.0, 0.5, 1.0] {
                let q = [
                    (lo[0] + di * h).min(up[0] - 1e-9 * h),
                    (lo[1] + dj * h).min(up[1] - 1e-9 * h),
                ];
                m = m.min(field.value(q.into()));
            }
        }
    }
    m - 1e-9
}

/// Central finite differences of V (step `1e-4 h`): along an axis the bilinear interpolant is
/// linear inside a patch, so this is exact to rounding away from the patch lines.
fn fd_gradient(field: &Field, p: [f64; 2]) -> [f64; 2] {
    let d = 1e-4 * field.grid().cell();
    [
        (field.value(hclbf::Point::from([p[0] + d, p[1]]))
            - field.value(hclbf::Point::from([p[0] - d, p[1]])))
            / (2.0 * d),
        (field.value(hclbf::Point::from([p[0], p[1] + d]))
            - field.value(hclbf::Point::from([p[0], p[1] - d])))
            / (2.0 * d),
    ]
}

/// Whether `q` lies in the closed square of an unsafe cell, or outside the grid box.
fn in_unsafe(field: &Field, q: [f64; 2]) -> bool {
    let g = field.grid();
    let (o, up, h) = (g.origin(), g.upper(), g.cell());
    if !(q[0] >= o[0] && q[0] <= up[0] && q[1] >= o[1] && q[1] <= up[1]) {
        return true;
    }
    let [nx, ny] = g.shape();
    let fi = ((q[0] - o[0]) / h).floor() as i64;
    let fj = ((q[1] - o[1]) / h).floor() as i64;
    for j in fj - 1..=fj + 1 {
        for i in fi - 1..=fi + 1 {
            if i < 0 || j < 0 || i >= nx as i64 || j >= ny as i64 {
                continue;
            }
            let idx = j as usize * nx + i as usize;
            if field.kinds()[idx] != CellKind::Unsafe {
                continue;
            }
            let (lo, hi) = g.cell_square(idx);
            if q[0] >= lo[0] && q[0] <= hi[0] && q[1] >= lo[1] && q[1] <= hi[1] {
                return true;
            }
        }
    }
    false
}

/// Why a run missed the bound (see the module docs).
#[derive(Clone, Debug, PartialEq)]
enum Miss {
    PaperUnsafe,
    PaperLongStep { step: usize },
    Saddle { at: [f64; 2] },
    InfeasibleBound { step: usize },
    BarrierIncompatible { step: usize },
    Halved { step: usize },
}

/// A classification is only accepted when its independent check holds; `Err` is a failure
/// of the suite (a bug, or an unexplained miss).
fn classify(
    field: &Field,
    (filter, k_alpha, dt): (FilterKind, f64, f64),
    sim: &Simulation,
    level: f64,
) -> Result<Miss, String> {
    let h = field.grid().cell();
    let steps = &sim.steps;
    let point = |k: usize| steps.get(k).map_or(sim.final_point, |s| s.p);
    // The last 20 samples moved less than 1e-9 h in all.
    let stalled = steps.len() > 20 && {
        let a = point(steps.len() - 20);
        let b = sim.final_point;
        (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-9 * h
    };
    let saddle_at = |q: [f64; 2]| {
        let g = fd_gradient(field, q);
        let v = field.value(q.into());
        v > 0.0 && g[0].hypot(g[1]) * h <= 1e-6 * v
    };
    match filter {
        FilterKind::Paper => {
            // Every step obeys the rule, judged by plain evaluations of V and ∇V.
            for (k, s) in steps.iter().enumerate() {
                let (v, g) = (field.value(s.p.into()), field.gradient(s.p.into()));
                let lhs = g[0] * s.u[0] + g[1] * s.u[1];
                let tol = 1e-9 * (g[0].hypot(g[1]) * s.u[0].hypot(s.u[1]) + k_alpha * v);
                let held = s.u == [0.0, 0.0] && g == hclbf::vector(0.0, 0.0);
                if !(lhs <= -k_alpha * v + tol || held) {
                    return Err(format!(
                        "paper step {k} breaks its own rule: ∇V·u = {lhs:e} > −kα V = {:e}",
                        -k_alpha * v
                    ));
                }
            }
            if !sim.violations.is_empty() {
                return Ok(Miss::PaperUnsafe);
            }
            if stalled && saddle_at(sim.final_point) {
                return Ok(Miss::Saddle {
                    at: sim.final_point,
                });
            }
            if let Some(k) = steps
                .iter()
                .position(|s| s.u[0].hypot(s.u[1]) * dt > 0.5 * h)
            {
                return Ok(Miss::PaperLongStep { step: k });
            }
            Err("paper missed the bound with short steps, safely, and not at a saddle".into())
        }
        FilterKind::ClfCbf => {
            if let Some(v) = sim.violations.first() {
                return Err(format!("clf-cbf entered an unsafe square: {v:?}"));
            }
            if stalled && saddle_at(sim.final_point) {
                return Ok(Miss::Saddle {
                    at: sim.final_point,
                });
            }
            for k in 0..=steps.len() {
                let q = point(k);
                let g = fd_gradient(field, q);
                let v = field.value(q.into());
                if U_MAX * (g[0].abs() + g[1].abs()) < (1.0 - 1e-3) * k_alpha * v {
                    return Ok(Miss::InfeasibleBound { step: k });
                }
            }
            for (k, s) in steps.iter().enumerate() {
                if s.status.contains("BarrierBoundIncompatible") {
                    if field.value(s.p.into()) > level {
                        return Ok(Miss::BarrierIncompatible { step: k });
                    }
                    return Err(format!(
                        "step {k}: barrier reported incompatible inside the certified set"
                    ));
                }
            }
            for (k, s) in steps.iter().enumerate() {
                if s.halvings == 0 && !s.status.contains("StepRejected") {
                    continue;
                }
                // The command before the last halving (for a rejected step the loop only
                // records 0; then the first halving of the QP output is unknown: take the
                // nominal, which the QP never lengthens beyond the box).
                let full = if s.halvings > 0 {
                    [s.u[0] * 2.0, s.u[1] * 2.0]
                } else {
                    [
                        s.u_nominal[0].clamp(-U_MAX, U_MAX),
                        s.u_nominal[1].clamp(-U_MAX, U_MAX),
                    ]
                };
                let v0 = field.value(s.p.into());
                let ceiling = if v0 <= level { level } else { v0 + 1e-12 };
                let q = [s.p[0] + full[0] * dt, s.p[1] + full[1] * dt];
                let bad = (0..=2000).any(|i| {
                    let t = i as f64 / 2000.0;
                    let x = [s.p[0] + t * (q[0] - s.p[0]), s.p[1] + t * (q[1] - s.p[1])];
                    field.value(x.into()) > ceiling - 1e-9 || in_unsafe(field, x)
                });
                if bad {
                    return Ok(Miss::Halved { step: k });
                }
                return Err(format!(
                    "step {k}: the sampled-data step halved a command whose step is fine on \
                     dense samples"
                ));
            }
            Err("clf-cbf missed the bound with a feasible decrease all the way".into())
        }
        other => Err(format!("filter {other:?} is not in this suite")),
    }
}

/// A prepared case: the counterexample to replay (scenario inline) and what the bound is.
struct Prepared {
    cx: Counterexample,
    field: Field,
    level: f64,
    bound: f64,
}

fn prepare(case: &Case) -> Result<Prepared, TestCaseError> {
    let toml = scenario_toml(case, case.k_alpha);
    // The goal-reaching bound is about the paper's rule and the QP, not a robot: the ideal
    // point (no speed bound, no clearance), which the counterexample records too.
    let scenario = Scenario::from_toml(&toml, "case")
        .and_then(|s| s.with_robot(RobotModel::IDEAL_POINT, "case"))
        .map_err(|e| TestCaseError::fail(format!("generated scenario rejected: {e}")))?;
    let problem =
        hclbf::Problem::new(scenario, "case").map_err(|e| TestCaseError::reject(e.to_string()))?;
    let solved =
        SolvedScenario::solve(problem).map_err(|e| TestCaseError::reject(e.to_string()))?;
    let field = Field::clone(&solved.field_at(0.0, 0).expect("phase at t = 0").field);
    let starts = connected_free_cells(field.kinds(), case.n);
    if starts.is_empty() {
        return Err(TestCaseError::reject("no free cell is joined to the goal"));
    }
    let cell = starts[case.start_cell.index(starts.len())];
    let (lo, _) = field.grid().cell_square(cell);
    let h = field.grid().cell();
    let start = [lo[0] + case.offset[0] * h, lo[1] + case.offset[1] * h];
    let v_g = goal_level(&field);
    let v0 = field.value(start.into());
    if !(v_g > 0.0 && v0 >= v_g) {
        return Err(TestCaseError::fail(format!(
            "goal level {v_g} / start value {v0}: V < v_g must mean a goal square"
        )));
    }
    let bound = 2.0 * (v0 / v_g).ln() / case.k_alpha + 2.0 * case.dt;
    let c_star =
        hclbf::filter::BarrierField::certified_level(&hclbf::filter::GridField::new(&field));
    let cx = Counterexample {
        format: COUNTEREXAMPLE_FORMAT.into(),
        description: String::new(),
        expect: Expectation::Safe,
        scenario: toml,
        filter: case.filter,
        dt: case.dt,
        policy: PolicyKind::Goal,
        seed: 0,
        start,
        steps: (bound / case.dt).ceil() as usize,
        violation: None,
        stop_at_goal: true,
        actor: None,
        robot: Some(RobotModel::IDEAL_POINT),
    };
    Ok(Prepared {
        cx,
        field,
        level: c_star - hclbf::scenario::loop_defaults::AUTO_LEVEL_GAP,
        bound,
    })
}

/// The name of a classification (its variant), as recorded in counterexample files.
fn class_name(m: &Miss) -> String {
    format!("{m:?}")
        .split([' ', '{'])
        .next()
        .unwrap_or("")
        .to_string()
}

/// With `HCLBF_RECORD_MISSES` set, a classified miss is written as a counterexample file
/// (`counterexamples/goal_miss-<hash>.json`) to be committed as a documented case.
fn record_miss(case: &Case, prep: &Prepared, sim: &Simulation, miss: &Miss) {
    if std::env::var_os("HCLBF_RECORD_MISSES").is_none() {
        return;
    }
    let description = format!(
        "goal reaching (properties/goal_reaching.rs): the goal is missed within the bound \
         T = {:.3} s, classified {miss:?} (a genuine limitation, checked independently)",
        prep.bound
    );
    write_miss(
        case,
        prep.cx.clone(),
        description,
        Some(sim),
        &class_name(miss),
        "goal_miss",
    );
}

/// Writes `cx` with `description`, the first violation of `sim` (expected, if any) and the
/// goal-reaching record as `counterexamples/<prefix>-<hash of the case>.json`; returns the
/// path.
fn write_miss(
    case: &Case,
    mut cx: Counterexample,
    description: String,
    sim: Option<&Simulation>,
    classification: &str,
    prefix: &str,
) -> String {
    cx.description = description;
    cx.violation = sim.and_then(|s| s.violations.first().cloned());
    if cx.violation.is_some() {
        cx.expect = Expectation::Violation;
    }
    let mut body = serde_json::to_value(&cx).expect("serialisable");
    body["goal_reaching"] = serde_json::json!({
        "reached": false,
        "k_alpha": case.k_alpha,
        "classification": classification,
    });
    let path = format!(
        "counterexamples/{prefix}-{}.json",
        hclbf::io::text_hash(&format!("{case:?}"))
    );
    let text = serde_json::to_string_pretty(&body).expect("serialisable");
    hclbf::io::write_atomic(std::path::Path::new(&path), text.as_bytes()).expect("write");
    path
}

/// `Ok(None)`: reached within the bound; `Ok(Some(miss))`: a verified classification.
fn check(case: &Case) -> Result<Option<Miss>, TestCaseError> {
    let prep = prepare(case)?;
    let sim = prep
        .cx
        .replay()
        .map_err(|e| TestCaseError::reject(e.to_string()))?;
    if sim.summary.goal_reached && sim.violations.is_empty() {
        let t = sim.summary.goals_reached[0].expect("reached");
        // The run is ⌈T/Δt⌉ steps, so an entry is registered by T + Δt at the latest.
        prop_assert!(
            t <= prep.bound + case.dt,
            "reached at {t} > bound {}",
            prep.bound
        );
        return Ok(None);
    }
    match classify(
        &prep.field,
        (case.filter, case.k_alpha, case.dt),
        &sim,
        prep.level,
    ) {
        Ok(miss) => {
            record_miss(case, &prep, &sim, &miss);
            Ok(Some(miss))
        }
        Err(why) => Err(TestCaseError::fail(format!(
            "goal not reached within T = {:.3} s from {:?} (V₀ = {}): {why}; final point {:?}",
            prep.bound,
            prep.cx.start,
            prep.field.value(prep.cx.start.into()),
            sim.final_point
        ))),
    }
}

#[test]
fn goal_reached_within_the_lyapunov_bound_or_classified() {
    let mut cfg = config("counterexamples/proptest/goal_reaching.txt", 48);
    cfg.max_global_rejects = 10_000;
    let mut runner = TestRunner::new(cfg);
    let tally = std::cell::RefCell::new(std::collections::BTreeMap::<String, usize>::new());
    let result = runner.run(&arb_case(), |case| {
        let miss = check(&case)?;
        let name = match &miss {
            None => format!("{:?} reached", case.filter),
            Some(m) => format!("{:?} {}", case.filter, class_name(m)),
        };
        *tally.borrow_mut().entry(name).or_default() += 1;
        Ok(())
    });
    eprintln!("goal reaching: {:?}", tally.borrow());
    match result {
        Ok(()) => {}
        Err(TestError::Fail(why, case)) => {
            let mut path = String::from("(not written: case could not be prepared)");
            if let Ok(prep) = prepare(&case) {
                let sim = prep.cx.replay().ok();
                path = write_miss(
                    &case,
                    prep.cx,
                    format!(
                        "goal reaching (properties/goal_reaching.rs): found by proptest, shrunk: {why}"
                    ),
                    sim.as_ref(),
                    "unclassified",
                    "goal_reaching",
                );
            }
            panic!("{why}\nminimal case: {case:?}\ncounterexample written to {path}");
        }
        Err(TestError::Abort(why)) => panic!("aborted: {why}"),
    }
}

/// Every committed goal-reaching miss (`counterexamples/goal_*.json` with a `goal_reaching`
/// record) still misses the goal, and is still classified as recorded, with the class's
/// independent check holding. An `unclassified` record fails here until it is explained.
#[test]
fn committed_goal_misses_keep_their_classification() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/counterexamples");
    let mut seen = 0;
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("json"))
        .collect();
    paths.sort();
    for path in paths {
        let text = std::fs::read_to_string(&path).unwrap();
        let raw: serde_json::Value = serde_json::from_str(&text).unwrap();
        let Some(rec) = raw.get("goal_reaching") else {
            continue;
        };
        let cx: Counterexample = serde_json::from_str(&text).unwrap();
        let name = path.display();
        let k_alpha = rec["k_alpha"].as_f64().expect("k_alpha recorded");
        let want = rec["classification"]
            .as_str()
            .expect("classification recorded");
        let problem =
            hclbf::Problem::new(Scenario::from_toml(&cx.scenario, "cx").unwrap(), "cx").unwrap();
        let solved = SolvedScenario::solve(problem).unwrap();
        let field = &solved.field_at(0.0, 0).unwrap().field;
        let level =
            hclbf::filter::BarrierField::certified_level(&hclbf::filter::GridField::new(field))
                - hclbf::scenario::loop_defaults::AUTO_LEVEL_GAP;
        let start_cell = field
            .grid()
            .cell_of(cx.start.into())
            .expect("start in the grid");
        assert!(
            connected_free_cells(field.kinds(), field.grid().nx()).contains(&start_cell),
            "{name}: the start is not joined to the goal"
        );
        let sim = cx.replay().unwrap();
        assert!(!sim.summary.goal_reached, "{name}: now reaches the goal");
        let miss = classify(field, (cx.filter, k_alpha, cx.dt), &sim, level)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(class_name(&miss), want, "{name}: {miss:?}");
        seen += 1;
    }
    assert!(seen >= 1, "the documented goal-reaching misses are missing");
}
