//! The certification gate: `cargo test --release` certifies every scenario in `examples/`
//! (and in the folder named by `HCLBF_GATE_DIR`, for a user's own scenarios) and fails,
//! naming the scenario and the command that writes its report, on any verdict but
//! `certified`. Scenarios meant to fail live in `examples/failing/` and must fail.
//! The gate calls the library, never the binary: it writes no report and no counterexample
//! file (the repository's `reports/` and `counterexamples/` stay as committed).

use std::path::{Path, PathBuf};

use hclbf::certify::{CertifyOptions, Verdict, certify};
use hclbf::check::audit_fields;
use hclbf::io::read_scenario;
use hclbf::prove::{ProveSettings, prove_scenario};
use hclbf::scenario::{PolicyConfig, PolicyKind};
use hclbf::sim::{Nominal, SimOptions, horizon, simulate, steps_for};
use hclbf::{PhaseKey, Problem, SolvedScenario};

const OPTS: CertifyOptions = CertifyOptions { cases: 8, seed: 0 };

fn scenarios(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("toml"))
        .collect();
    v.sort();
    v
}

fn verdict(path: &Path) -> Verdict {
    let scenario = read_scenario(path).unwrap_or_else(|e| panic!("{e}"));
    let problem =
        Problem::new(scenario, &path.display().to_string()).unwrap_or_else(|e| panic!("{e}"));
    let solved = SolvedScenario::solve(problem).unwrap_or_else(|e| panic!("{e}"));
    certify(&solved, &OPTS, &mut |_, _| {})
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .verdict
}

#[test]
fn shipped_scenarios_are_certified() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut failures = Vec::new();
    let paths = scenarios(&dir);
    assert!(paths.len() >= 5, "examples/ is missing scenarios");
    // A user adds their own scenarios with `HCLBF_GATE_DIR=folder cargo test --release`;
    // they get no exceptions.
    let user: Vec<PathBuf> = std::env::var("HCLBF_GATE_DIR")
        .map(|d| scenarios(Path::new(&d)))
        .unwrap_or_default();
    // No exceptions, for the shipped scenarios as for a user's: every one is certified.
    for path in paths.into_iter().chain(user) {
        let name = path.file_stem().unwrap().to_str().unwrap().to_owned();
        let v = verdict(&path);
        if v != Verdict::Certified {
            failures.push(format!(
                "{name}: {v:?}; see the report: cargo run --release -- certify {} (reports/{name}/report.md)",
                path.display()
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn scenarios_meant_to_fail_do_fail() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/failing");
    let paths = scenarios(&dir);
    assert!(!paths.is_empty());
    for path in paths {
        assert_eq!(
            verdict(&path),
            Verdict::Counterexample,
            "{}",
            path.display()
        );
    }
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
            &CertifyOptions { cases: 2, seed: 0 },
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
