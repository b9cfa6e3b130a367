//! Replay of the recorded robosuite episodes (`tests/robosuite/episodes/`, see
//! `docs/ROBOSUITE.md`), without Python. Every episode records its robot model and runs on
//! the reference loop (R1 of docs/FILTERS.md, "The robot"). In every episode filtered by
//! `barrier` or `clf-cbf`: no sample and no segment of the arm's body in an active unsafe
//! region, the commanded speed within the model's bound at every step, the arm within the
//! model's tracking bound of its reference at every sample and every physics sub-step, the
//! reference clear of every region by the clearance, and `hclbf replay` passing; scenarios
//! with a region that appears have at least 4 starts inside or within 3 cm of it per group.
//! The unfiltered runs do meet unsafe cells (so the check is not vacuous); the Rust filter
//! and loop recomputed on the recorded inputs reproduce every recorded command, `paper`
//! included.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use hclbf::io::{TrajectoryError, TrajectoryFile, TrajectoryStep, parse_trajectory, text_hash};
use hclbf::scenario::RobotModel;
use hclbf::scenario::{FilterKind, PolicyConfig, PolicyKind};
use hclbf::sim::{
    COMMAND_TOLERANCE, ClosedLoop, EpisodeReport, Nominal, ReplayError, SimOptions, Strictness,
    replay,
};
use hclbf::{Problem, SolvedScenario};

/// The committed episodes; `HCLBF_EPISODES=DIR` replays another folder (e.g. a fresh
/// recording before it is committed).
const EPISODES: &str = "tests/robosuite/episodes";
/// What the issue asks for: at least 24 episodes over at least 3 scenarios.
const MIN_EPISODES: usize = 24;
const MIN_SCENARIOS: usize = 3;

struct Loaded {
    solved: SolvedScenario,
    text: String,
}

/// The scenario at `path`, solved for the robot model `robot` (the committed episodes were
/// recorded before robot models existed: `RobotModel::IDEAL_POINT`, as `hclbf replay` uses
/// for a file that records none).
fn load_for(path: &Path, robot: RobotModel) -> Loaded {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let place = path.display().to_string();
    let scenario = hclbf::Scenario::from_toml(&text, &place)
        .unwrap()
        .with_robot(robot, &place)
        .unwrap();
    let solved = SolvedScenario::solve(Problem::new(scenario, &place).unwrap()).unwrap();
    Loaded { solved, text }
}

/// The scenario at `path` for the synthetic episodes of these tests (the ideal point, the
/// model of the committed episodes they are compared with).
fn load(path: &Path) -> Loaded {
    load_for(path, RobotModel::IDEAL_POINT)
}

/// The scenario an episode was recorded with: its `scenario_path` (relative to the
/// repository), else `examples/<scenario>.toml`.
fn scenario_path(file: &TrajectoryFile) -> PathBuf {
    match &file.scenario_path {
        Some(p) => PathBuf::from(p),
        None => PathBuf::from(format!("examples/{}.toml", file.scenario)),
    }
}

/// How close (m) a start must be to a region that appears for the episode to test the
/// escape: inside its box or within 3 cm of it (issue 17).
const NEAR_APPEARING: f64 = 0.03;
/// Starts near an appearing region each (scenario, filter, policy) group of a scenario with
/// one must have.
const MIN_NEAR_APPEARING: usize = 4;

/// Euclidean distance from `p` to the box of `r` (0 inside).
fn box_distance(r: &hclbf::compile::Region, p: [f64; 2]) -> f64 {
    let d = |axis: usize| {
        let (lo, hi) = (r.axes[axis].lo.value, r.axes[axis].hi.value);
        (lo - p[axis]).max(p[axis] - hi).max(0.0)
    };
    d(0).hypot(d(1))
}

/// Whether `start` is inside, or within [`NEAR_APPEARING`] of, a keep-out region that
/// becomes active after t = 0.
fn near_appearing(sc: &Loaded, start: [f64; 2]) -> Option<bool> {
    let spec = &sc.solved.problem().schedule.spec;
    let appearing: Vec<_> = spec
        .constraints
        .iter()
        .filter(|c| c.kind == hclbf::compile::ConstraintKind::KeepOut && c.interval[0] > 0.0)
        .collect();
    (!appearing.is_empty()).then(|| {
        appearing
            .iter()
            .any(|c| box_distance(&c.region, start) <= NEAR_APPEARING)
    })
}

#[test]
fn recorded_episodes_replay_as_evidence() {
    let dir = PathBuf::from(std::env::var("HCLBF_EPISODES").unwrap_or_else(|_| EPISODES.into()));
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e}: the robosuite episodes are not recorded yet (docs/ROBOSUITE.md)",
                dir.display()
            )
        })
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    let mut scenarios: BTreeMap<(PathBuf, String), Loaded> = BTreeMap::new();
    // (scenario, filter, policy) -> (name, report, start near an appearing region)
    type Group = Vec<(String, EpisodeReport, Option<bool>)>;
    let mut by_group: BTreeMap<(String, String, String), Group> = BTreeMap::new();
    let mut failures: Vec<String> = Vec::new();
    for path in &paths {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).unwrap();
        let file = parse_trajectory(&text, &name).unwrap_or_else(|e| panic!("{e}"));
        let sp = scenario_path(&file);
        // Every episode records the robot model it ran with (issue 17): the replay holds
        // the arm to it.
        let Some(robot) = file.robot else {
            failures.push(format!("{name}: records no `robot` model"));
            continue;
        };
        let sc = scenarios
            .entry((sp.clone(), format!("{robot:?}")))
            .or_insert_with(|| load_for(&sp, robot));
        let report = replay(&sc.solved, &sc.text, &file, &name, Strictness::Episode)
            .unwrap_or_else(|e| panic!("{e}"));
        let policy = file
            .policy
            .as_ref()
            .and_then(|p| p.kind)
            .map_or("-", |k| k.name())
            .to_string();
        let start = file.steps[0].q.unwrap_or(file.steps[0].p);
        let near = near_appearing(sc, start);
        by_group
            .entry((file.scenario.clone(), report.filter.clone(), policy))
            .or_default()
            .push((name, report, near));
    }
    let total: usize = by_group.values().map(Vec::len).sum();
    let names: std::collections::BTreeSet<&String> = by_group.keys().map(|(s, _, _)| s).collect();
    println!("{total} episodes over {} scenarios", names.len());
    assert!(
        total >= MIN_EPISODES,
        "{total} episodes in {}, the evidence needs at least {MIN_EPISODES}",
        dir.display()
    );
    assert!(
        names.len() >= MIN_SCENARIOS,
        "episodes of {names:?}, the evidence needs at least {MIN_SCENARIOS} scenarios"
    );
    // Every scenario with goal and learned policies, `barrier`, `clf-cbf` and unfiltered.
    for scenario in &names {
        for policy in ["goal", "learned"] {
            for f in ["barrier", "clf-cbf", "none"] {
                let key = (scenario.to_string(), f.to_string(), policy.to_string());
                if !by_group.contains_key(&key) {
                    failures.push(format!(
                        "no {scenario} episode of the {policy} policy with filter `{f}`"
                    ));
                }
            }
        }
    }

    // Every episode is judged and printed before anything is asserted, so one run shows the
    // whole evidence.
    let mut unfiltered_violations: BTreeMap<String, usize> = BTreeMap::new();
    let mut paper_violations = 0usize;
    let mut table = Vec::new();
    for ((scenario, filter, policy), reports) in &by_group {
        let judged = filter == "barrier" || filter == "clf-cbf";
        let mut rho = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut speed, mut track, mut dev) = (0.0f64, 0.0f64, 0.0f64);
        let mut clear = f64::INFINITY;
        let (mut entries, mut unsafe_runs, mut outside, mut near, mut ref_entries, mut cells) =
            (0, 0, 0, 0, 0, 0);
        let mut with_appearing = false;
        for (name, r, near_start) in reports {
            let robustness = r.robustness.unwrap_or(f64::NAN);
            let c = r.commands.as_ref();
            let l = r.closed_loop.as_ref();
            let rc = r
                .robot
                .as_ref()
                .expect("every episode records its robot model");
            println!(
                "  {name}: rho {robustness:+.5} ({}), {} unsafe entries, min clearance {:.4}, start {}{}, commands max err {:.1e}, nominal max err {:.1e}, speed max {:.4}, arm to reference max {:.5} (samples) {:.5} (sub-steps)",
                if r.satisfied == Some(true) {
                    "sat"
                } else {
                    "viol"
                },
                r.violations.len(),
                r.min_clearance,
                match r.start_certified {
                    Some(true) => "in {V<=c}",
                    Some(false) => "outside {V<=c}",
                    None => "-",
                },
                if *near_start == Some(true) {
                    ", near an appearing region"
                } else {
                    ""
                },
                c.map_or(f64::NAN, |c| c.max_error),
                l.map_or(f64::NAN, |l| l.max_nominal_error),
                rc.max_speed,
                rc.max_tracking_samples,
                rc.max_tracking_substeps.unwrap_or(f64::NAN),
            );
            match c {
                None => failures.push(format!("{name}: no recorded commands")),
                Some(c) if c.mismatches > 0 => failures.push(format!(
                    "{name}: the Rust filter recomputed on step {:?} differs from the recorded command by more than {COMMAND_TOLERANCE} m/s (max {:e} m/s)",
                    c.first_mismatch, c.max_error
                )),
                Some(_) => {}
            }
            // The whole loop step (policy on the recorded velocity, admittance, phase and goal
            // bookkeeping) recomputed on the recorded reference reproduces the recording.
            match l {
                Some(l)
                    if l.max_nominal_error <= COMMAND_TOLERANCE
                        && l.phase_mismatches == 0
                        && l.goal_mismatches == 0
                        && l.next_mismatches == 0
                        && l.policy_checked => {}
                Some(l) => failures.push(format!(
                    "{name}: the closed loop recomputed differs: nominal by {:e}, {} phase, {} goal and {} successor mismatches (policy checked: {})",
                    l.max_nominal_error,
                    l.phase_mismatches,
                    l.goal_mismatches,
                    l.next_mismatches,
                    l.policy_checked
                )),
                None => failures.push(format!("{name}: no filter/policy settings")),
            }
            if r.robustness.is_none() {
                failures.push(format!("{name}: not uniformly sampled"));
            }
            // The recorder runs the reference loop (R1) and measures between samples.
            if !rc.reference_loop {
                failures.push(format!(
                    "{name}: not recorded on the reference loop (no `q`)"
                ));
            }
            if rc.max_tracking_substeps.is_none() {
                failures.push(format!(
                    "{name}: no sub-step deviation recorded (`deviation`)"
                ));
            }
            if judged {
                // The arm's body: no sample and no segment in an active unsafe region; the
                // robot model held (speed, tracking at every sample and sub-step, the
                // reference chain, the reference clear by the clearance).
                if let Some(v) = r.violations.first() {
                    failures.push(format!(
                        "{name}: the arm meets an unsafe region: {} entries, the first at step {} (t = {:.3} s)",
                        r.violations.len(),
                        v.step,
                        v.t
                    ));
                }
                for p in rc.problems() {
                    failures.push(format!("{name}: {p}"));
                }
                if !r.ok() {
                    failures.push(format!("{name}: `hclbf replay` would exit 1"));
                }
            } else if filter == "none" {
                *unfiltered_violations.entry(policy.clone()).or_default() += r.violations.len();
            } else {
                // The paper's rule has no sampled-data check (docs/FILTERS.md, kept as
                // published to show where it fails): its entries are evidence about the
                // rule, reproduced command for command above, not a claim this test can
                // hold it to. Its speed is bounded like every filter's.
                paper_violations += r.violations.len();
                if let Some(e) = &rc.first_speed_excess {
                    failures.push(format!(
                        "{name}: step {}: paper's command {} m/s above the speed bound {} m/s",
                        e.step, e.value, e.bound
                    ));
                }
            }
            speed = speed.max(rc.max_speed);
            track = track.max(rc.max_tracking_samples);
            dev = dev.max(rc.max_tracking_substeps.unwrap_or(0.0));
            if let Some(t) = &r.tracking {
                clear = clear.min(t.min_target_clearance);
            }
            rho = (rho.0.min(robustness), rho.1.max(robustness));
            entries += r.violations.len();
            ref_entries += rc.reference_violations.len();
            cells += r.cell_entries;
            unsafe_runs += usize::from(!r.violations.is_empty());
            outside += usize::from(r.start_certified == Some(false));
            near += usize::from(*near_start == Some(true));
            with_appearing |= near_start.is_some();
        }
        // Regions that appear are escaped on the arm from starts inside or near them.
        if judged && with_appearing && near < MIN_NEAR_APPEARING {
            failures.push(format!(
                "{scenario} {filter} {policy}: {near} episodes start inside or within {NEAR_APPEARING} m of a region that appears, the evidence needs {MIN_NEAR_APPEARING}"
            ));
        }
        table.push(format!(
            "{scenario:<16} {filter:<8} {policy:<8} {:>4} {unsafe_runs:>6} {entries:>7} {cells:>7} {ref_entries:>7} {outside:>7} {near:>5} {:>9.4} {:>9.4} {speed:>9.4} {track:>9.5} {dev:>9.5} {clear:>9.4}",
            reports.len(),
            rho.0,
            rho.1
        ));
    }
    println!(
        "\n{:<16} {:<8} {:<8} {:>4} {:>6} {:>7} {:>7} {:>7} {:>7} {:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "scenario",
        "filter",
        "policy",
        "runs",
        "unsafe",
        "entries",
        "cells",
        "ref ent",
        "outside",
        "near",
        "rho min",
        "rho max",
        "speed",
        "track",
        "deviation",
        "clear min"
    );
    for row in &table {
        println!("{row}");
    }
    println!(
        "(scenario units, m and m/s; entries: of the measured arm's body (radius) into an active region, exact distances; cells: samples and segments of the arm in the specification's unsafe cells, which round boxes outward by up to a cell (reported); ref ent: of the reference within the clearance; outside: runs starting outside the certified set; near: starts inside or within {NEAR_APPEARING} m of a region that appears; speed: max |u|; track: max |p - q| at the samples; deviation: max |arm - reference path| over the physics sub-steps; clear: min distance of a target to an unsafe cell)"
    );
    println!("{paper_violations} unsafe entries in `paper` episodes (no sampled-data guarantee)");
    println!("unfiltered runs, unsafe entries per policy: {unfiltered_violations:?}");
    for policy in ["goal", "learned"] {
        if unfiltered_violations.get(policy).copied().unwrap_or(0) == 0 {
            failures.push(format!(
                "no unfiltered {policy}-policy episode meets an unsafe cell: its filtered runs would prove nothing"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_robot_model_too_optimistic_for_the_arm_fails_the_replay() {
    // The first committed clf-cbf episode, replayed as if its arm had been promised to stay
    // within 1 mm of its reference: the replay names the step and the numbers.
    let dir = PathBuf::from(std::env::var("HCLBF_EPISODES").unwrap_or_else(|_| EPISODES.into()));
    let path = dir.join("tabletop-clf-cbf-goal-0.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut file = parse_trajectory(&text, "e.json").unwrap();
    let honest = file.robot.expect("records its robot model");
    let optimistic = RobotModel {
        tracking: 0.001,
        ..honest
    };
    file.robot = Some(optimistic);
    let sc = load_for(&scenario_path(&file), optimistic);
    let r = replay(&sc.solved, &sc.text, &file, "e.json", Strictness::Episode).unwrap();
    let rc = r.robot.as_ref().unwrap();
    let e = rc
        .first_tracking_excess
        .as_ref()
        .expect("the arm strays more than 1 mm");
    assert!(e.value > 0.001 && e.bound == 0.001, "{e:?}");
    let problems = rc.problems();
    assert!(
        problems.iter().any(
            |p| p.contains(&format!("step {}", e.step)) && p.contains("tracking bound 0.001 m")
        ),
        "{problems:?}"
    );
    assert!(!r.ok());
    // A speed bound below what was commanded fails the same way.
    let slow = RobotModel {
        speed: 0.05,
        ..honest
    };
    file.robot = Some(slow);
    let sc = load_for(&scenario_path(&file), slow);
    let r = replay(&sc.solved, &sc.text, &file, "e.json", Strictness::Episode).unwrap();
    let rc = r.robot.as_ref().unwrap();
    assert!(rc.first_speed_excess.is_some() && !r.ok());
    // And a file that records one model, replayed against a scenario solved for another, is
    // refused rather than judged by the wrong model.
    file.robot = Some(honest);
    let e = replay(&sc.solved, &sc.text, &file, "e.json", Strictness::Episode).unwrap_err();
    assert!(matches!(e, ReplayError::Settings { .. }), "{e}");
}

/// A perfect robot: the closed loop of the scenario with the measured position equal to the
/// target, written as an episode the way the recorder writes one.
fn synthetic_episode(sc: &Loaded, kind: FilterKind, start: [f64; 2], steps: usize) -> String {
    synthetic_episode_with(sc, kind, start, steps, &sc.solved.problem().scenario.policy)
}

/// [`synthetic_episode`] driven by the policy `pcfg` (recorded as the file's `policy`).
fn synthetic_episode_with(
    sc: &Loaded,
    kind: FilterKind,
    start: [f64; 2],
    steps: usize,
    pcfg: &PolicyConfig,
) -> String {
    let s = &sc.solved.problem().scenario;
    let opts = SimOptions {
        filter: kind,
        settings: s.filter.settings,
        level: s.filter.level,
        admittance: pcfg.alpha(pcfg.kind),
        steps,
        stop_at_goal: false,
    };
    let nominal = Nominal::from_config(pcfg).unwrap();
    let mut lp = ClosedLoop::new(&sc.solved, &opts, nominal).unwrap();
    let dt = s.filter.settings.dt();
    let mut p = start;
    let mut out = Vec::new();
    for k in 0..steps {
        let t = k as f64 * dt;
        let st = lp.step(p, lp.last_command(), t).unwrap();
        out.push(TrajectoryStep {
            u_nominal: Some(st.step.u_nominal),
            u: Some(st.step.u),
            v: Some(st.step.v),
            intervened: Some(st.step.intervened),
            status: Some(st.step.status.clone()),
            target: Some(st.next),
            z: Some(0.9),
            phase: Some(st.step.phase),
            goal: Some(st.step.goal),
            ..TrajectoryStep::at(t, p)
        });
        p = st.next;
    }
    out.push(TrajectoryStep::at(steps as f64 * dt, p));
    let level = match s.filter.level {
        hclbf::scenario::Level::Auto => serde_json::json!("auto"),
        hclbf::scenario::Level::Fixed(c) => serde_json::json!(c),
    };
    let st = &s.filter.settings;
    let file = serde_json::json!({
        "format": "hclbf-trajectory/1",
        "scenario": s.name,
        "scenario_hash": text_hash(&sc.text),
        "scenario_path": "examples/tabletop.toml",
        "filter": {"kind": kind.name(), "k_alpha": st.k_alpha(), "alpha": st.alpha(),
                   "dt": dt, "u_max": st.u_max(), "rho": st.rho(), "level": level},
        "policy": pcfg,
        "dt": dt,
        "recorder": {"tool": "synthetic"},
        "steps": out,
    });
    serde_json::to_string(&file).unwrap()
}

#[test]
fn corrupted_or_mismatched_episodes_are_named_errors() {
    let sc = load(Path::new("examples/tabletop.toml"));
    let text = synthetic_episode(&sc, FilterKind::Barrier, [-0.30, -0.30], 60);
    let ok = parse_trajectory(&text, "ok.json").unwrap();
    let r = replay(&sc.solved, &sc.text, &ok, "ok.json", Strictness::Episode).unwrap();
    let c = r.commands.as_ref().unwrap();
    assert_eq!((c.steps, c.mismatches), (60, 0));
    assert_eq!(c.max_error, 0.0, "same machine, same code: bit-identical");
    let l = r.closed_loop.as_ref().unwrap();
    assert_eq!((l.phase_mismatches, l.goal_mismatches), (0, 0));
    assert_eq!(l.max_nominal_error, 0.0);
    assert_eq!(r.tracking.as_ref().unwrap().max_error, 0.0);

    // A command changed by 1e-6: the recomputation finds it.
    let mut tampered = ok.clone();
    tampered.steps[7].u.as_mut().unwrap()[0] += 1e-6;
    let r = replay(
        &sc.solved,
        &sc.text,
        &tampered,
        "t.json",
        Strictness::Episode,
    )
    .unwrap();
    let c = r.commands.unwrap();
    assert_eq!((c.mismatches, c.first_mismatch), (1, Some(7)));
    assert!(!r.violations.is_empty() || c.mismatches > 0);

    // Wrong hash.
    let wrong = text.replace(&text_hash(&sc.text), "0123456789abcdef");
    let f = parse_trajectory(&wrong, "h.json").unwrap();
    let e = replay(&sc.solved, &sc.text, &f, "h.json", Strictness::Episode).unwrap_err();
    assert!(matches!(e, ReplayError::ScenarioHash { .. }), "{e}");
    assert!(e.to_string().contains("h.json"), "{e}");

    // Missing field: the first `"u":` of step 0 removed.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["steps"][3].as_object_mut().unwrap().remove("u_nominal");
    let f = parse_trajectory(&v.to_string(), "m.json").unwrap();
    let e = replay(&sc.solved, &sc.text, &f, "m.json", Strictness::Episode).unwrap_err();
    assert!(
        matches!(
            e,
            ReplayError::Missing {
                key: "u_nominal",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("step 3"), "{e}");
    // ... which a plain trajectory check tolerates.
    assert!(replay(&sc.solved, &sc.text, &f, "m.json", Strictness::Trajectory).is_ok());

    // NaN (Python's json writes the bare token NaN, which is not JSON).
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["steps"][5]["u"] = serde_json::json!(["NaN_MARK", 0.0]);
    let nan = v.to_string().replace("\"NaN_MARK\"", "NaN");
    let e = parse_trajectory(&nan, "n.json").unwrap_err();
    assert!(matches!(e, TrajectoryError::Parse { .. }), "{e}");
    // A huge number that overflows to infinity is refused too.
    let inf = v.to_string().replace("\"NaN_MARK\"", "1e999");
    assert!(parse_trajectory(&inf, "i.json").is_err());

    // Another scenario's episode.
    let other = text.replace("\"scenario\":\"tabletop\"", "\"scenario\":\"maze\"");
    let f = parse_trajectory(&other, "o.json").unwrap();
    let e = replay(&sc.solved, &sc.text, &f, "o.json", Strictness::Episode).unwrap_err();
    assert!(matches!(e, ReplayError::ScenarioName { .. }), "{e}");

    // A dropped sample breaks the uniform grid STL needs.
    let mut dropped = ok.clone();
    dropped.steps.remove(10);
    let e = replay(
        &sc.solved,
        &sc.text,
        &dropped,
        "d.json",
        Strictness::Episode,
    )
    .unwrap_err();
    assert!(matches!(e, ReplayError::Spacing { step: 10, .. }), "{e}");

    // A phase the scenario does not have.
    let mut bad = ok.clone();
    bad.steps[2].phase = Some(99);
    let e = replay(&sc.solved, &sc.text, &bad, "p.json", Strictness::Episode).unwrap_err();
    assert!(matches!(e, ReplayError::Phase { phase: 99, .. }), "{e}");
}

#[test]
fn unfiltered_synthetic_episode_shows_the_entry_the_filter_prevents() {
    // The blind goal policy from this start drives through an obstacle (as `hclbf simulate
    // --filter none` shows); the barrier filter from the same start does not.
    let sc = load(Path::new("examples/tabletop.toml"));
    let steps = 400;
    let none = synthetic_episode(&sc, FilterKind::None, [-0.30, -0.30], steps);
    let f = parse_trajectory(&none, "none.json").unwrap();
    let r = replay(&sc.solved, &sc.text, &f, "none.json", Strictness::Episode).unwrap();
    assert!(
        !r.violations.is_empty(),
        "the blind policy meets the obstacle"
    );
    let rho = r.robustness.unwrap();
    assert!(rho < 0.0, "and violates the formula: {rho}");
    let barrier = synthetic_episode(&sc, FilterKind::Barrier, [-0.30, -0.30], steps);
    let f = parse_trajectory(&barrier, "b.json").unwrap();
    let r = replay(&sc.solved, &sc.text, &f, "b.json", Strictness::Episode).unwrap();
    assert!(r.violations.is_empty(), "{:?}", r.violations.first());
    assert!(r.ok());
}

#[test]
fn certify_evidence_counts_this_scenarios_episodes() {
    let sc = load(Path::new("examples/tabletop.toml"));
    let ok = synthetic_episode(&sc, FilterKind::Barrier, [-0.30, -0.30], 400);
    let unsafe_run = synthetic_episode(&sc, FilterKind::None, [-0.30, -0.30], 400);
    let other_version = ok.replace(&text_hash(&sc.text), "0123456789abcdef");
    let parse = |t: &str, n: &str| {
        (
            n.to_string(),
            parse_trajectory(t, n).map_err(|e| e.to_string()),
        )
    };
    let files = vec![
        parse(&ok, "tabletop-barrier-goal-0.json"),
        parse(&unsafe_run, "tabletop-none-goal-0.json"),
        parse(&other_version, "tabletop-barrier-goal-1.json"),
        parse(
            "{\"format\": \"hclbf-trajectory/1\"",
            "tabletop-paper-goal-0.json",
        ),
        parse(
            "{\"format\": \"hclbf-trajectory/1\"",
            "maze-paper-goal-0.json",
        ),
    ];
    let ev = hclbf::certify::gather(&sc.solved, &sc.text, "d", &files);
    assert_eq!(ev.episodes(), 2);
    assert_eq!(ev.other_versions, 1);
    assert_eq!(
        ev.rejected.len(),
        1,
        "only this scenario's corrupted file is cited"
    );
    assert!(ev.rejected[0].contains("tabletop-paper-goal-0.json"));
    let b = ev.of("barrier").unwrap();
    assert_eq!(
        (b.episodes, b.unsafe_episodes, b.command_mismatches),
        (1, 0, 0)
    );
    assert_eq!(ev.failures_of("barrier"), 0);
    let n = ev.of("none").unwrap();
    assert_eq!((n.episodes, n.unsafe_episodes), (1, 1));
    assert!(n.unsafe_entries > 0);
    assert_eq!(ev.failures_of("none"), 1);
}

#[test]
fn learned_policy_episodes_replay_with_the_actor_they_name() {
    let sc = load(Path::new("examples/tabletop.toml"));
    let mut pcfg = sc.solved.problem().scenario.policy.clone();
    pcfg.kind = PolicyKind::Learned;
    pcfg.learned.actor = Some(hclbf::policy::Actor::shipped());
    let text = synthetic_episode_with(&sc, FilterKind::Barrier, [-0.30, -0.30], 40, &pcfg);
    let run = |text: &str, name: &str| {
        let f = parse_trajectory(text, name).unwrap();
        replay(&sc.solved, &sc.text, &f, name, Strictness::Episode)
    };
    let r = run(&text, "l.json").unwrap();
    assert_eq!(r.commands.as_ref().unwrap().mismatches, 0);
    let l = r.closed_loop.as_ref().unwrap();
    assert_eq!(l.max_nominal_error, 0.0, "the same actor at the same alpha");
    assert_eq!((l.phase_mismatches, l.goal_mismatches), (0, 0));

    // The actor is matched by the hash of its bytes: another network is refused, not
    // replayed with the shipped one.
    let hash = hclbf::policy::Actor::shipped().hash();
    assert!(text.contains(&hash));
    let e = run(&text.replace(&hash, "00000000deadbeef"), "x.json").unwrap_err();
    assert!(matches!(e, ReplayError::Settings { .. }), "{e}");
    assert!(e.to_string().contains("00000000deadbeef"), "{e}");

    // A recorded admittance other than the one the steps were made with shows up as a
    // nominal mismatch (the learned alpha is read, not assumed).
    let other = text.replace(
        "\"admittance\":null",
        &format!("\"admittance\":{}", 2.0 * pcfg.alpha(PolicyKind::Learned)),
    );
    assert_ne!(other, text);
    let r = run(&other, "a.json").unwrap();
    assert!(r.closed_loop.unwrap().max_nominal_error > 1e-3);
}
