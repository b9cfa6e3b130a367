//! `hclbf replay`: check a recorded trajectory (ours or a robot's) against a scenario, or
//! replay a counterexample file (`hclbf-counterexample/1`, self-contained).

use std::path::PathBuf;

use anyhow::Context;

use hclbf::CellKind;
use hclbf::filter::{BarrierField, GridField};
use hclbf::io::{PROVE_COUNTEREXAMPLE_KIND, ProveCounterexampleFile, json_f64, read_trajectory};
use hclbf::scenario::loop_defaults;
use hclbf::sim::{
    COMMAND_TOLERANCE, COUNTEREXAMPLE_FORMAT, Counterexample, Expectation, Strictness, replay,
};
use serde_json::json;

use super::{Outcome, load_solved_for};

/// One unsafe entry in words.
fn describe_violation(v: &hclbf::sim::Violation) -> String {
    use hclbf::sim::ViolationKind;
    let what = match v.kind {
        ViolationKind::PointInUnsafe => "sample in an unsafe cell",
        ViolationKind::SegmentMeetsUnsafe => "segment meets an unsafe cell",
        ViolationKind::BodyMeetsRegion => "body meets a region",
    };
    let cell = match (v.cell, v.distance) {
        (Some(c), _) => format!(", cell {c}"),
        (None, Some(d)) => format!(", {d:.4} m from the region"),
        (None, None) => String::new(),
    };
    format!(
        "step {} t = {:.3}: {what} ({:.4}, {:.4}) -> ({:.4}, {:.4}){cell}",
        v.step, v.t, v.p[0], v.p[1], v.q[0], v.q[1]
    )
}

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

/// Re-runs a counterexample file and compares with what it recorded. Exit 1 when the run
/// enters an unsafe square (the problem is there), 0 when it is safe.
fn replay_counterexample(args: &Args, text: &str) -> anyhow::Result<Outcome> {
    let path = args.trajectory.display();
    let cx: Counterexample = serde_json::from_str(text)
        .with_context(|| format!("{path}: not a valid {COUNTEREXAMPLE_FORMAT} file"))?;
    // The scenario is inline: `--scenario` would be ignored, so it is accepted only when it
    // is that scenario.
    if let Some(s) = &args.scenario {
        let given = hclbf::io::text_hash(&hclbf::io::read_scenario_text(s)?);
        let inline = hclbf::io::text_hash(&cx.scenario);
        if given != inline {
            anyhow::bail!(
                "{path}: the counterexample carries its scenario inline (hash {inline}), and --scenario {} is another one (hash {given}); drop --scenario",
                s.display()
            );
        }
    }
    let sim = cx
        .replay()
        .with_context(|| format!("{path}: cannot replay"))?;
    // The judge on the run, for the body its cell checker judged (the clearance).
    let (judge, judgement) = {
        let sc = hclbf::Scenario::from_toml(&cx.scenario, "counterexample")
            .with_context(|| format!("{path}: inline scenario"))?;
        let robot = cx.robot.unwrap_or(hclbf::scenario::RobotModel::IDEAL_POINT);
        let formula = hclbf::parse(&sc.spec.formula)
            .map_err(|e| anyhow::anyhow!("{path}: inline scenario: {e}"))?;
        let judge = hclbf::judge::Judge::new(&formula)
            .with_context(|| format!("{path}: inline scenario"))?
            .with_workspace(sc.workspace.origin, sc.workspace.upper());
        let times: Vec<f64> = (0..=sim.steps.len()).map(|k| k as f64 * cx.dt).collect();
        let mut points: Vec<[f64; 2]> = sim.steps.iter().map(|s| s.p).collect();
        points.push(sim.final_point);
        let judgement = judge.judge(&times, &points, robot.clearance());
        (judge, judgement)
    };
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
            "judge": judgement,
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
            println!("  {}", describe_violation(v));
        }
        println!("judge:      {}", judgement.describe(&judge));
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

/// Re-runs a counterexample of `hclbf prove` (`"kind": "prove-counterexample"`): one filter
/// step at its `p` with nominal `u` on its phase's field, with the recorded settings. Exit 1
/// when the violation is reproduced, 0 when the step is now safe.
fn replay_prove_counterexample(args: &Args, text: &str) -> anyhow::Result<Outcome> {
    let path = args.trajectory.display();
    let cx: ProveCounterexampleFile = serde_json::from_str(text)
        .with_context(|| format!("{path}: not a counterexample of `hclbf prove`"))?;
    let st = &cx.settings;
    let filter = st.filter;
    let settings = st
        .filter_settings(cx.level_used)
        .with_context(|| format!("{path}: invalid filter settings"))?;
    let clearance = st.clearance;
    let (p, u) = (cx.p, cx.u);
    let (goal, index) = (cx.phase.goal, cx.phase.index);
    let scenario = match &args.scenario {
        Some(s) => s.clone(),
        None => PathBuf::from(&cx.scenario),
    };
    // The scenario the file was made with (its hash; files written before it was recorded
    // have none): a replay on another scenario would judge another field.
    if let Some(recorded) = &cx.scenario_hash {
        let now = hclbf::io::text_hash(&hclbf::io::read_scenario_text(&scenario)?);
        if now != *recorded {
            anyhow::bail!(
                "{path}: made with a scenario of hash {recorded}, but {} has hash {now} (another scenario, or the file changed since); replay with the scenario it was made with",
                scenario.display()
            );
        }
    }
    // The prover's robot model (a file written before robot models: the ideal point).
    let robot = cx.robot.unwrap_or(hclbf::scenario::RobotModel::IDEAL_POINT);
    let solved = load_solved_for(&scenario, robot)?;
    let ph = solved
        .phases()
        .find(|ph| ph.goal == goal && ph.index == index)
        .with_context(|| {
            format!(
                "{path}: {} has no phase {index} of goal {goal}",
                scenario.display()
            )
        })?;
    let found = hclbf::prove::replay(ph.field(), filter, settings, clearance, p, u)?;
    let recorded = cx.violation.as_str();
    let now = found
        .as_ref()
        .map(|(_, viol)| viol.describe(settings.level(), clearance));
    if args.json {
        let out = json!({
            "counterexample": path.to_string(),
            "scenario": scenario.display().to_string(),
            "phase": ph.label(),
            "p": p, "u": u,
            "command": found.as_ref().map(|(o, _)| <[f64; 2]>::from(o.command)),
            "next": found.as_ref().map(|(o, _)| <[f64; 2]>::from(o.next).map(json_f64)),
            "violation": now,
            "recorded_violation": recorded,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "prover counterexample: {path}\n  {} filter, dt = {} s, c = {}, E = {}, {} of {}",
            filter.name(),
            settings.dt(),
            settings.level(),
            clearance,
            ph.label(),
            scenario.display()
        );
        println!("  p = {p:?}, u = {u:?}");
        match &found {
            Some((o, _)) => println!(
                "  reproduced: command {:?}, next {:?}: {}\n  recorded:   {}",
                <[f64; 2]>::from(o.command),
                <[f64; 2]>::from(o.next),
                now.as_deref().unwrap_or(""),
                recorded
            ),
            None => println!("  the step is now safe (recorded: {})", recorded),
        }
    }
    Ok(if found.is_some() {
        Outcome::Problem
    } else {
        Outcome::Ok
    })
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let raw = hclbf::io::read_text_limited(
        &args.trajectory,
        hclbf::io::MAX_TRAJECTORY_BYTES,
        "trajectory, episode or counterexample",
    )
    .with_context(|| format!("cannot read {}", args.trajectory.display()))?;
    // The tags that tell the files apart (parsed once): a closed-loop counterexample has
    // `format`, a prover counterexample `kind`; anything else is read as a trajectory.
    let (format, kind) = {
        let doc = serde_json::from_str::<serde_json::Value>(&raw).ok();
        let tag = |key: &str| Some(doc.as_ref()?.get(key)?.as_str()?.to_owned());
        (tag("format"), tag("kind"))
    };
    if format.as_deref() == Some(COUNTEREXAMPLE_FORMAT) {
        return replay_counterexample(&args, &raw);
    }
    if kind.as_deref() == Some(PROVE_COUNTEREXAMPLE_KIND) {
        return replay_prove_counterexample(&args, &raw);
    }
    let Some(scenario) = &args.scenario else {
        anyhow::bail!(
            "{}: a trajectory is checked against a scenario; pass --scenario FILE",
            args.trajectory.display()
        );
    };
    replay_trajectory(&args, scenario)
}

/// Replays a trajectory file against `scenario`: the library's episode checks, the judge,
/// and the barrier condition per step.
fn replay_trajectory(args: &Args, scenario: &std::path::Path) -> anyhow::Result<Outcome> {
    let traj = read_trajectory(&args.trajectory)?;
    // The run is replayed with the robot model it was made with (a file written before
    // robot models existed: the ideal point).
    let robot = traj
        .robot
        .unwrap_or(hclbf::scenario::RobotModel::IDEAL_POINT);
    let solved = load_solved_for(scenario, robot)?;
    let problem = solved.problem();
    let text = hclbf::io::read_scenario_text(scenario)?;
    // Unsafe entries, STL robustness, and (where the file records them) the filter and the
    // loop recomputed and the tracking error: a wrong scenario hash or malformed settings
    // are input errors. A robot episode (it names its recorder) is held to what the
    // recorder writes, as `certify --evidence` does: a step missing its command or a
    // dropped sample is a corrupted file, not a step to skip.
    let strictness = if traj.recorder.is_null() {
        Strictness::Trajectory
    } else {
        Strictness::Episode
    };
    let report = replay(
        &solved,
        &text,
        &traj,
        &args.trajectory.display().to_string(),
        strictness,
    )?;
    let times: Vec<f64> = traj.steps.iter().map(|s| s.t).collect();
    let points: Vec<[f64; 2]> = traj.steps.iter().map(|s| s.p).collect();
    // The positions the filter ran on: the reference of a reference-loop episode (R1 of
    // docs/FILTERS.md), else the recorded positions.
    let refs: Vec<[f64; 2]> = traj.steps.iter().map(|s| s.q.unwrap_or(s.p)).collect();
    let dt = (times[times.len() - 1] - times[0]) / (times.len() - 1) as f64;
    // Beside the checker, the judge: the formula's boxes alone, by exact distances, for the
    // body the replay's checker judges on the recorded positions (the footprint radius).
    let judge = hclbf::judge::Judge::new(&problem.formula)?.with_workspace(
        <[f64; 2]>::from(problem.grid.origin()),
        <[f64; 2]>::from(problem.grid.upper()),
    );
    let judgement = judge.judge(&times, &points, robot.radius);

    let (barrier_breaks, inside_steps) = barrier_steps(&solved, &times, &refs);
    let ok = report.ok() && barrier_breaks.is_empty();
    let replayed = Replayed {
        report,
        judge: &judge,
        judgement,
        barrier_breaks,
        inside_steps,
        dt,
        ok,
    };
    if args.json {
        let out = replay_json(args, problem, &replayed);
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print_replay(args, problem, &replayed);
    }
    Ok(if ok { Outcome::Ok } else { Outcome::Problem })
}

/// What the replay of a trajectory found, for its JSON and its text.
struct Replayed<'a> {
    report: hclbf::sim::EpisodeReport,
    judge: &'a hclbf::judge::Judge,
    judgement: hclbf::judge::Judgement,
    barrier_breaks: Vec<serde_json::Value>,
    inside_steps: usize,
    dt: f64,
    ok: bool,
}

/// Barrier condition per step: with c = c* − gap of the phase's field, a step that starts
/// in {V <= c} must end in it. The steps that left it, and how many started inside.
fn barrier_steps(
    solved: &hclbf::SolvedScenario,
    times: &[f64],
    refs: &[[f64; 2]],
) -> (Vec<serde_json::Value>, usize) {
    let problem = solved.problem();
    let grid_fields: Vec<GridField> = solved
        .fields()
        .iter()
        .map(|f| GridField::new(&f.field))
        .collect();
    let spec = &problem.schedule.spec;
    let mut progress =
        hclbf::compile::Progress::new(spec).with_trigger_margin(problem.scenario.robot.tracking);
    let mut barrier_breaks = Vec::new();
    let mut inside_steps = 0usize;
    for k in 0..refs.len() - 1 {
        let key = problem.schedule.key_at(times[k], progress.goal());
        let Some(idx) = solved.index(&key) else {
            continue;
        };
        let gf = &grid_fields[idx];
        let c = gf.certified_level() - loop_defaults::AUTO_LEVEL_GAP;
        let (v0, v1) = (gf.value(refs[k].into()), gf.value(refs[k + 1].into()));
        if v0 <= c {
            inside_steps += 1;
            if v1 > c {
                barrier_breaks
                    .push(json!({"step": k, "t": times[k], "v": v0, "v_next": v1, "level": c}));
            }
        }
        let f = &solved.fields()[idx].field;
        let in_goal = f.kind_at(refs[k + 1].into()) == CellKind::Goal;
        progress.observe(spec, times[k + 1], refs[k + 1].into(), in_goal);
    }
    (barrier_breaks, inside_steps)
}

/// The `--json` document of a trajectory's replay.
fn replay_json(args: &Args, problem: &hclbf::Problem, r: &Replayed<'_>) -> serde_json::Value {
    let Replayed {
        report,
        judgement,
        barrier_breaks,
        inside_steps,
        ok,
        ..
    } = r;
    let (violations, points) = (&report.violations, report.samples);
    json!({
        "trajectory": args.trajectory.display().to_string(),
        "scenario": problem.scenario.name,
        "samples": points,
        "unsafe_entries": violations,
        "cell_entries": report.cell_entries,
        "judge": judgement,
        "engulfed_at": report.engulfed_at,
        "start_certified": report.start_certified,
        "min_clearance": json_f64(report.min_clearance),
        "robustness": report.robustness.map(json_f64),
        "satisfied": report.satisfied,
        "barrier_steps_checked": inside_steps,
        "barrier_breaks": barrier_breaks,
        "commands": report.commands,
        "closed_loop": report.closed_loop,
        "tracking": report.tracking.as_ref().map(|t| json!({
            "steps": t.steps,
            "max_error": t.max_error,
            "mean_error": t.mean_error,
            "min_target_clearance": json_f64(t.min_target_clearance),
            "min_margin": json_f64(t.min_margin),
            "max_error_within_bound": t.max_error_within_bound,
            "min_margin_within_bound": json_f64(t.min_margin_within_bound),
        })),
        "robot": report.robot.as_ref().map(|r| json!({
            "model": r.model,
            "judged": r.judged,
            "reference_loop": r.reference_loop,
            "max_speed": r.max_speed,
            "speed_excesses": r.speed_excesses,
            "first_speed_excess": r.first_speed_excess,
            "max_tracking_samples": r.max_tracking_samples,
            "max_tracking_substeps": r.max_tracking_substeps,
            "tracking_excesses": r.tracking_excesses,
            "first_tracking_excess": r.first_tracking_excess,
            "reference_breaks": r.reference_breaks,
            "reference_entries": r.reference_violations,
            "problems": r.problems(),
        })),
        "ok": ok,
    })
}

/// The text lines of a trajectory's replay.
fn print_replay(args: &Args, problem: &hclbf::Problem, r: &Replayed<'_>) {
    let Replayed {
        report,
        judge,
        judgement,
        barrier_breaks,
        inside_steps,
        dt,
        ..
    } = r;
    let violations = &report.violations;
    println!(
        "trajectory: {} ({} samples, dt {:.4} s) against {}",
        args.trajectory.display(),
        report.samples,
        dt,
        problem.scenario.name
    );
    let reference_loop = report.robot.as_ref().is_some_and(|r| r.reference_loop);
    if reference_loop {
        println!(
            "unsafe:     {} entries of the arm's body into an active region (points and segments, exact distances); {} samples and segments in cells rounded outward from the regions (reported: the arm may be `tracking` from its reference)",
            violations.len(),
            report.cell_entries
        );
    } else {
        println!(
            "unsafe:     {} entries (points and segments)",
            violations.len()
        );
    }
    if let Some(k) = report.engulfed_at {
        println!(
            "            a region appeared in the field over the point at sample {k} (assumption C3 of docs/FILTERS.md broken)"
        );
    }
    for v in violations.iter().take(5) {
        println!("  {}", describe_violation(v));
    }
    println!("judge:      {}", judgement.describe(judge));
    match (report.robustness, report.satisfied) {
        (Some(r), Some(s)) => println!(
            "stl:        robustness {r:.6} at t = 0 ({})",
            if s { "satisfied" } else { "violated" }
        ),
        _ => println!("stl:        not computed (the samples are not uniformly spaced)"),
    }
    println!(
        "clearance:  {:.4} m from the nearest unsafe cell (smallest over the samples)",
        report.min_clearance
    );
    if let Some(c) = &report.commands {
        println!(
            "filter:     recomputed on {} steps, max difference {:.3e} m/s, {} above {COMMAND_TOLERANCE:e}{}",
            c.steps,
            c.max_error,
            c.mismatches,
            c.first_mismatch
                .map_or(String::new(), |k| format!(" (first at step {k})"))
        );
    }
    if let Some(l) = &report.closed_loop {
        let nominal = if l.policy_checked {
            format!(
                "nominal recomputed, max difference {:.3e} m/s",
                l.max_nominal_error
            )
        } else {
            "external policy: the recorded nominals are the loop's input (the policy is not checked)".to_string()
        };
        println!(
            "loop:       {nominal}; {} successors differ from the recorded targets; {} phase and {} goal mismatches; goals {}",
            l.next_mismatches,
            l.phase_mismatches,
            l.goal_mismatches,
            if l.goal_reached {
                "reached"
            } else {
                "not reached"
            }
        );
    }
    if let Some(t) = &report.tracking {
        println!(
            "tracking:   |p(k+1) - target(k)| max {:.4} m, mean {:.4} m; targets at least {:.4} m from unsafe cells; margin {:.4} m (steps with |u| <= u_max: error {:.4} m, margin {:.4} m)",
            t.max_error,
            t.mean_error,
            t.min_target_clearance,
            t.min_margin,
            t.max_error_within_bound,
            t.min_margin_within_bound
        );
    }
    println!(
        "barrier:    {} of {} steps starting in {{V <= c}} left it",
        barrier_breaks.len(),
        inside_steps
    );
    if let Some(r) = &report.robot {
        println!(
            "robot:      {}{}",
            r.model.describe(),
            if r.judged {
                ""
            } else {
                " (unfiltered run: reported, not judged)"
            }
        );
        println!(
            "            speed max {:.6} m/s ({} steps above the bound); arm to reference max {:.6} m at the samples{} ({} above the tracking bound); {}; reference: {} entries within the clearance",
            r.max_speed,
            r.speed_excesses,
            r.max_tracking_samples,
            r.max_tracking_substeps
                .map_or(String::new(), |d| format!(", {d:.6} m over the sub-steps")),
            r.tracking_excesses,
            if r.reference_loop {
                format!("reference loop, {} breaks", r.reference_breaks)
            } else {
                "the filter ran on the recorded positions".to_string()
            },
            r.reference_violations.len()
        );
        for p in r.problems() {
            println!("  FAIL {p}");
        }
    }
}
