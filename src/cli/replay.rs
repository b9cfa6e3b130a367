//! `hclbf replay`: check a recorded trajectory (ours or a robot's) against a scenario, or
//! replay a counterexample file (`hclbf-counterexample/1`, self-contained).

use std::path::PathBuf;

use anyhow::Context;
use hclbf::CellKind;
use hclbf::filter::{BarrierField, GridField};
use hclbf::io::{json_f64, read_trajectory, text_hash};
use hclbf::scenario::loop_defaults;
use hclbf::sim::{
    COUNTEREXAMPLE_FORMAT, Counterexample, Expectation, SolvedPhases, TrajectoryChecker,
};
use hclbf::stl::{Trace, robustness, satisfied};
use serde_json::json;

use super::{Outcome, load_problem};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The trajectory file (`hclbf-trajectory/1` JSON), or a counterexample file
    /// (`hclbf-counterexample/1`, as `hclbf certify` writes them), which is re-run.
    trajectory: PathBuf,
    /// The scenario a trajectory is checked against (a counterexample carries its own).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

/// Relative tolerance for the samples of a recorded trajectory to count as uniformly spaced
/// (robot clocks jitter by far less than this; a dropped sample does not).
const UNIFORM: f64 = 1e-6;

/// Re-runs a counterexample file and compares with what it recorded. Exit 1 when the run
/// enters an unsafe square (the problem is there), 0 when it is safe.
fn replay_counterexample(args: &Args, text: &str) -> anyhow::Result<Outcome> {
    let path = args.trajectory.display();
    let cx: Counterexample = serde_json::from_str(text)
        .with_context(|| format!("{path}: not a valid {COUNTEREXAMPLE_FORMAT} file"))?;
    let sim = cx
        .replay()
        .with_context(|| format!("{path}: cannot replay"))?;
    let first = sim.violations.first();
    let recorded = cx.violation.as_ref().map(|v| (v.step, v.kind));
    let same = first.map(|v| (v.step, v.kind)) == recorded;
    let expected = match cx.expect {
        Expectation::Violation => !sim.violations.is_empty(),
        Expectation::Safe => sim.violations.is_empty(),
    };
    if args.json {
        let out = json!({
            "counterexample": path.to_string(),
            "description": cx.description,
            "expect": cx.expect,
            "steps": sim.summary.steps,
            "unsafe_entries": sim.violations,
            "recorded_violation": cx.violation,
            "as_recorded": same,
            "as_expected": expected,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("counterexample: {path}\n  {}", cx.description);
        println!(
            "run:        {} filter, {} policy (seed {}) from ({}, {}), {} steps of {} s",
            cx.filter.name(),
            cx.policy.name(),
            cx.seed,
            cx.start[0],
            cx.start[1],
            sim.summary.steps,
            cx.dt
        );
        println!(
            "unsafe:     {} entries (points and segments)",
            sim.violations.len()
        );
        for v in sim.violations.iter().take(5) {
            println!(
                "  step {} t = {:.3}: {:?} ({:.4}, {:.4}) -> ({:.4}, {:.4}), cell {:?}",
                v.step, v.t, v.kind, v.p[0], v.p[1], v.q[0], v.q[1], v.cell
            );
        }
        println!(
            "recorded:   {} ({})",
            if same {
                "the same first violation as recorded"
            } else {
                "DIFFERS from the recorded first violation"
            },
            match (cx.expect, expected) {
                (Expectation::Violation, true) => "expected failure reproduced",
                (Expectation::Violation, false) => "expected a violation, the run is now safe",
                (Expectation::Safe, true) => "regression case stays safe",
                (Expectation::Safe, false) => "regression case violates again",
            }
        );
    }
    Ok(if sim.violations.is_empty() {
        Outcome::Ok
    } else {
        Outcome::Problem
    })
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let raw = std::fs::read_to_string(&args.trajectory)
        .with_context(|| format!("cannot read {}", args.trajectory.display()))?;
    let format = serde_json::from_str::<serde_json::Value>(&raw)
        .ok()
        .and_then(|v| v.get("format").and_then(|f| f.as_str()).map(str::to_owned));
    if format.as_deref() == Some(COUNTEREXAMPLE_FORMAT) {
        return replay_counterexample(&args, &raw);
    }
    let Some(scenario) = &args.scenario else {
        anyhow::bail!(
            "{}: a trajectory is checked against a scenario; pass --scenario FILE",
            args.trajectory.display()
        );
    };
    let traj = read_trajectory(&args.trajectory)?;
    let problem = load_problem(scenario)?;
    let text = std::fs::read_to_string(scenario)?;
    let hash_note = match &traj.scenario_hash {
        Some(h) if *h != text_hash(&text) => Some(format!(
            "the trajectory was recorded with a different version of the scenario (hash {h}, now {})",
            text_hash(&text)
        )),
        _ => None,
    };
    let times: Vec<f64> = traj.steps.iter().map(|s| s.t).collect();
    let points: Vec<[f64; 2]> = traj.steps.iter().map(|s| s.p).collect();
    let mut checker = TrajectoryChecker::new(&problem.schedule, &problem.grid);
    let violations = checker.check(&times, &points);

    // STL robustness of the formula on the trajectory, which must be uniformly sampled.
    let dt = (times[times.len() - 1] - times[0]) / (times.len() - 1) as f64;
    let uniform = times
        .windows(2)
        .all(|w| ((w[1] - w[0]) - dt).abs() <= UNIFORM * dt);
    let stl = if uniform {
        let trace = Trace::new(
            dt,
            vec![
                ("x".into(), points.iter().map(|p| p[0]).collect()),
                ("y".into(), points.iter().map(|p| p[1]).collect()),
            ],
        )
        .context("building the trace")?;
        let rho = robustness(&problem.formula, &trace);
        let sat = satisfied(&problem.formula, &trace);
        match (rho, sat) {
            (Ok(r), Ok(s)) => Some((r[0], s[0])),
            (Err(e), _) | (_, Err(e)) => {
                eprintln!("note: STL robustness not computed: {e}");
                None
            }
        }
    } else {
        None
    };

    // Barrier condition per step: with c = c* − gap of the phase's field, a step that starts
    // in {V <= c} must end in it.
    let phases = SolvedPhases::solve(&problem)?;
    let grid_fields: Vec<GridField> = phases
        .fields
        .iter()
        .map(|f| GridField::new(&f.field))
        .collect();
    let spec = &problem.schedule.spec;
    let mut goal = 0usize;
    let mut barrier_breaks = Vec::new();
    let mut inside_steps = 0usize;
    for k in 0..points.len() - 1 {
        let key = problem.schedule.key_at(times[k], goal);
        let Some(idx) = phases.index(&key) else {
            continue;
        };
        let gf = &grid_fields[idx];
        let c = gf.certified_level() - loop_defaults::AUTO_LEVEL_GAP;
        let (v0, v1) = (gf.value(points[k]), gf.value(points[k + 1]));
        if v0 <= c {
            inside_steps += 1;
            if v1 > c {
                barrier_breaks
                    .push(json!({"step": k, "t": times[k], "v": v0, "v_next": v1, "level": c}));
            }
        }
        let [a, b] = spec.goals[goal].interval;
        let f = &phases.fields[idx].field;
        if f.kind_at(points[k + 1]) == CellKind::Goal
            && a <= times[k + 1]
            && times[k + 1] <= b
            && goal + 1 < spec.goals.len()
        {
            goal += 1;
        }
    }
    let ok = violations.is_empty() && barrier_breaks.is_empty();
    if args.json {
        let out = json!({
            "trajectory": args.trajectory.display().to_string(),
            "scenario": problem.scenario.name,
            "samples": points.len(),
            "unsafe_entries": violations,
            "robustness": stl.map(|(r, _)| json_f64(r)),
            "satisfied": stl.map(|(_, s)| s),
            "barrier_steps_checked": inside_steps,
            "barrier_breaks": barrier_breaks,
            "notes": hash_note,
            "ok": ok,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "trajectory: {} ({} samples, dt {:.4} s) against {}",
            args.trajectory.display(),
            points.len(),
            dt,
            problem.scenario.name
        );
        if let Some(n) = &hash_note {
            println!("note:       {n}");
        }
        println!(
            "unsafe:     {} entries (points and segments)",
            violations.len()
        );
        for v in violations.iter().take(5) {
            println!(
                "  step {} t = {:.3}: {:?} ({:.4}, {:.4}) -> ({:.4}, {:.4}), cell {:?}",
                v.step, v.t, v.kind, v.p[0], v.p[1], v.q[0], v.q[1], v.cell
            );
        }
        match stl {
            Some((r, s)) => println!(
                "stl:        robustness {r:.6} at t = 0 ({})",
                if s { "satisfied" } else { "violated" }
            ),
            None => println!("stl:        not computed (the samples are not uniformly spaced)"),
        }
        println!(
            "barrier:    {} of {} steps starting in {{V <= c}} left it",
            barrier_breaks.len(),
            inside_steps
        );
    }
    Ok(if ok { Outcome::Ok } else { Outcome::Problem })
}
