//! The certification gate: `cargo test --release` certifies every scenario in `examples/`
//! (and in the folder named by `HCLBF_GATE_DIR`, for a user's own scenarios) and fails,
//! naming the scenario and the command that writes its report, on any verdict but
//! `certified`. Scenarios meant to fail live in `examples/failing/` and must fail.
//! The gate is the library call a user's own `tests/` make (`hclbf::gate`), never the
//! binary: it writes no report and no counterexample file (the repository's `reports/` and `counterexamples/` stay as committed).

use std::path::{Path, PathBuf};

use hclbf::certify::{CertifyOptions, Verdict, certify};
use hclbf::check::audit_fields;
use hclbf::gate::GateOptions;
use hclbf::io::read_scenario;
use hclbf::prove::{ProveSettings, prove_scenario};
use hclbf::scenario::{PolicyConfig, PolicyKind};
use hclbf::sim::{Nominal, SimOptions, horizon, simulate, steps_for};
use hclbf::{PhaseKey, Problem, SolvedScenario};

/// The gate's folders: `examples/`, and a user's own with `HCLBF_GATE_DIR=folder`.
fn gate_dirs() -> Vec<PathBuf> {
    let mut dirs = vec![Path::new(env!("CARGO_MANIFEST_DIR")).join("examples")];
    if let Ok(d) = std::env::var("HCLBF_GATE_DIR") {
        dirs.push(PathBuf::from(d));
    }
    dirs
}

#[test]
fn shipped_scenarios_are_certified() {
    // The library gate, as a user's `tests/` calls it (`hclbf::gate`): every scenario in
    // parallel, no files written. No exceptions, for the shipped scenarios as for a
    // user's: every one is certified.
    let report = hclbf::gate::run(&gate_dirs(), &GateOptions::default(), &|_| {})
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(report.results.len() >= 6, "examples/ is missing scenarios");
    assert!(report.passed(), "{}", hclbf::gate::failure_text(&report));
}

#[test]
fn scenarios_meant_to_fail_do_fail() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/failing");
    let report = hclbf::gate::run(&[&dir], &GateOptions::default(), &|_| {})
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(report.results.len() >= 2);
    for r in &report.results {
        assert_eq!(r.verdict(), Some(Verdict::Counterexample), "{}", r.line());
    }
    // The panicking form a user's test calls fails on one (the quicker), naming the
    // scenario, its failing check with the figures, and the command that writes its report.
    let one = tempfile::tempdir().unwrap();
    std::fs::copy(
        dir.join("appear_too_late.toml"),
        one.path().join("late.toml"),
    )
    .unwrap();
    let panic = std::panic::catch_unwind(|| hclbf::gate::assert_certified(one.path()))
        .expect_err("assert_certified must fail on appear_too_late");
    let message = panic.downcast_ref::<String>().cloned().unwrap_or_default();
    assert!(
        message.contains("counterexample appear_too_late ("),
        "{message}"
    );
    assert!(
        message.contains("closed-loop-safety (counterexample): "),
        "{message}"
    );
    assert!(message.contains("certify: hclbf certify "), "{message}");
    assert!(message.contains("the gate fails"), "{message}");
}

#[test]
fn a_gate_over_nothing_is_refused() {
    // A folder without scenarios would pass vacuously: it is an error.
    let empty = tempfile::tempdir().unwrap();
    let e = hclbf::gate::run(&[empty.path()], &GateOptions::default(), &|_| {}).unwrap_err();
    assert!(
        matches!(e, hclbf::gate::GateError::NoScenarios { .. }),
        "{e}"
    );
    let e = hclbf::gate::run(
        &[empty.path().join("nope")],
        &GateOptions::default(),
        &|_| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("no such folder"), "{e}");
}

/// The distinct phase keys of a schedule and its phase count, from the schedule itself.
fn keys_and_phases(problem: &Problem) -> (usize, usize) {
    let mut keys: Vec<PhaseKey> = Vec::new();
    let mut phases = 0;
    for goal in 0..problem.schedule.spec.goals.len() {
        for ph in problem.schedule.phases(goal) {
            phases += 1;
            if !keys.contains(&ph.key) {
                keys.push(ph.key);
            }
        }
    }
    (keys.len(), phases)
}

#[test]
fn each_distinct_phase_is_solved_once_and_no_check_solves_again() {
    // moving_obstacle: one goal, phases A B A C (a key recurs); several_goals: two goals.
    for (name, goals, recurs) in [("moving_obstacle", 1, true), ("several_goals", 2, false)] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("examples/{name}.toml"));
        let problem = Problem::new(read_scenario(&path).unwrap(), name).unwrap();
        let (keys, phases) = keys_and_phases(&problem);
        assert_eq!(problem.schedule.spec.goals.len(), goals, "{name}");
        assert_eq!(
            phases > keys,
            recurs,
            "{name}: {phases} phases, {keys} keys"
        );
        let before = SolvedScenario::solves_on_this_thread();
        let solved = SolvedScenario::solve(problem).unwrap();
        assert_eq!(solved.solves(), keys, "{name}");
        assert_eq!(solved.fields().len(), keys, "{name}");
        assert_eq!(solved.phases().len(), phases, "{name}");
        let after = SolvedScenario::solves_on_this_thread();
        assert_eq!(after - before, keys, "{name}");
        // Every solve of this thread counts, whatever SolvedScenario it builds: a command
        // that solved a phase again (a cold audit, the prover's own cache) fails here.
        let solved_nothing = |what: &str| {
            assert_eq!(
                SolvedScenario::solves_on_this_thread(),
                after,
                "{name}: {what} solved a phase outside the SolvedScenario it was given"
            );
        };
        let cert = certify(
            &solved,
            &CertifyOptions {
                cases: 2,
                ..CertifyOptions::default()
            },
            &mut |_, _| {},
        )
        .unwrap();
        solved_nothing("certify");
        assert_eq!(
            cert.field.phases.len(),
            phases,
            "{name}: audit of every phase"
        );
        assert_ne!(
            cert.prover.verdict, "not-run",
            "{name}: {:?}",
            cert.prover.reason
        );
        let audit = audit_fields(&solved);
        solved_nothing("audit");
        assert_eq!(audit, cert.field, "{name}: the same fields, the same audit");
        let sc = &solved.problem().scenario;
        let mut s = ProveSettings::new(sc.filter.kind, sc.filter.settings);
        s.level = sc.filter.level;
        prove_scenario(&solved, &s).unwrap();
        solved_nothing("prove");
        // The first run of certify: the first start, the goal policy.
        let cfg = PolicyConfig {
            kind: PolicyKind::Goal,
            ..sc.policy.clone()
        };
        let opts = SimOptions {
            filter: sc.filter.kind,
            settings: sc.filter.settings,
            level: sc.filter.level,
            admittance: cfg.alpha(PolicyKind::Goal),
            steps: steps_for(horizon(solved.problem()), sc.filter.settings.dt()).unwrap(),
            stop_at_goal: true,
        };
        let mut nominal = Nominal::from_config(&cfg).unwrap();
        let sim = simulate(&solved, &opts, &mut nominal, sc.starts[0]).unwrap();
        solved_nothing("simulate");
        assert_eq!(
            sim, cert.runs[0].sim,
            "{name}: the first certify run, again"
        );
    }
}
