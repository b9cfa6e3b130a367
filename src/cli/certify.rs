//! `hclbf certify`: every check for a scenario, a verdict, and a report folder.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;

use hclbf::certify::{CertifyOptions, Evidence, Verdict, certify, gather};
use hclbf::io::{json_f64, png_bytes, text_hash};
use hclbf::render::{Overlay, PictureOptions, Shade, draw_field};
use hclbf::sim::{COUNTEREXAMPLE_FORMAT, Counterexample, Expectation, SolvedPhases};
use serde_json::json;

use super::{Outcome, load_problem, write_file};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Random starts in the certified set, in addition to the scenario's `[[start]]`s.
    #[arg(long, default_value_t = 16)]
    cases: usize,
    /// Seed of the random starts and of the random policy.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Report folder (default `reports/<scenario name>/`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Exit 0 on an `inconclusive` verdict (default: 1).
    #[arg(long)]
    allow_inconclusive: bool,
    /// Folder of recorded robot episodes to cite (default `tests/robosuite/episodes/` when it
    /// exists); only episodes of this scenario's name and file hash count.
    #[arg(long)]
    evidence: Option<PathBuf>,
}

/// Where the robosuite recorder commits its episodes (docs/ROBOSUITE.md).
const DEFAULT_EVIDENCE: &str = "tests/robosuite/episodes";

fn evidence_json(ev: &Evidence) -> serde_json::Value {
    json!({
        "dir": ev.dir,
        "episodes": ev.episodes(),
        "other_versions": ev.other_versions,
        "rejected": ev.rejected,
        "filters": ev.filters.iter().map(|f| json!({
            "filter": f.filter,
            "episodes": f.episodes,
            "unsafe_episodes": f.unsafe_episodes,
            "unsafe_entries": f.unsafe_entries,
            "command_mismatches": f.command_mismatches,
            "satisfied": f.satisfied,
            "min_robustness": json_f64(f.min_robustness),
            "max_tracking_error": f.max_tracking_error,
            "min_target_clearance": json_f64(f.min_target_clearance),
            "min_clearance": json_f64(f.min_clearance),
        })).collect::<Vec<_>>(),
    })
}

fn evidence_md(md: &mut String, ev: &Evidence, filter: &str) {
    let _ = writeln!(md, "\n## Robot evidence\n");
    let _ = writeln!(
        md,
        "{} recorded episodes of this scenario (same file hash) in `{}`, replayed by the Rust checker and filter (`hclbf replay`, docs/ROBOSUITE.md).{}\n",
        ev.episodes(),
        ev.dir,
        if ev.other_versions > 0 {
            format!(
                " {} episodes of another version of the file were ignored.",
                ev.other_versions
            )
        } else {
            String::new()
        }
    );
    if !ev.filters.is_empty() {
        let _ = writeln!(
            md,
            "| filter | episodes | unsafe episodes (entries) | commands not reproduced | satisfied | min robustness | max tracking error (m) | min target clearance (m) | min clearance (m) |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
        );
        for f in &ev.filters {
            let _ = writeln!(
                md,
                "| {} | {} | {} ({}) | {} | {} | {:.4} | {:.4} | {:.4} | {:.4} |",
                f.filter,
                f.episodes,
                f.unsafe_episodes,
                f.unsafe_entries,
                f.command_mismatches,
                f.satisfied,
                f.min_robustness,
                f.max_tracking_error,
                f.min_target_clearance,
                f.min_clearance
            );
        }
    }
    match ev.of(filter) {
        None => {
            let _ = writeln!(
                md,
                "\nNo episode was recorded with the certified filter `{filter}`."
            );
        }
        Some(f) if ev.failures_of(filter) > 0 => {
            let _ = writeln!(
                md,
                "\n**Warning:** with the certified filter `{filter}`, {} of {} episodes met an unsafe cell and {} recorded commands were not reproduced (a region appearing over the arm, assumption C3, counts here too: see `hclbf replay`).",
                f.unsafe_episodes, f.episodes, f.command_mismatches
            );
        }
        Some(f) => {
            let _ = writeln!(
                md,
                "\nWith the certified filter `{filter}`: {} episodes, none met an unsafe cell, every recorded command reproduced.",
                f.episodes
            );
        }
    }
    for r in &ev.rejected {
        let _ = writeln!(md, "- rejected: {r}");
    }
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let problem = load_problem(&args.scenario)?;
    let text = std::fs::read_to_string(&args.scenario)?;
    let sc = &problem.scenario;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports").join(&sc.name));
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(0);
        b.set_style(
            indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs")
                .expect("valid template"),
        );
        b.set_message(format!("certifying {}", sc.name));
        b
    });
    let opts = CertifyOptions {
        cases: args.cases,
        seed: args.seed,
    };
    let cert = certify(&problem, &opts, &mut |done, total| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    })?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }

    // Counterexamples: a replayable file for the first unsafe run of each policy, in the
    // report folder (copy one into `counterexamples/` to make it a replayed regression case).
    let mut cx_paths = Vec::new();
    let mut seen_policies: Vec<&str> = Vec::new();
    for run in cert
        .runs
        .iter()
        .filter(|r| !r.sim.violations.is_empty() && r.engulfed_at.is_none())
    {
        if seen_policies.contains(&run.policy.as_str()) {
            continue;
        }
        seen_policies.push(&run.policy);
        let cx = Counterexample {
            format: COUNTEREXAMPLE_FORMAT.into(),
            description: format!(
                "found by `hclbf certify {}`: {} policy from ({}, {})",
                args.scenario.display(),
                run.policy,
                run.start[0],
                run.start[1]
            ),
            expect: Expectation::Violation,
            scenario: text.clone(),
            filter: cert.filter,
            dt: sc.filter.settings.dt(),
            policy: match run.policy.as_str() {
                "random" => hclbf::scenario::PolicyKind::Random,
                "adversarial" => hclbf::scenario::PolicyKind::Adversarial,
                "adversarial-gradient" => hclbf::scenario::PolicyKind::AdversarialGradient,
                _ => hclbf::scenario::PolicyKind::Goal,
            },
            seed: run.seed,
            start: run.start,
            steps: run.sim.summary.steps,
            violation: run.sim.violations.first().cloned(),
        };
        let path = dir.join("counterexamples").join(format!(
            "{}-{}.json",
            sc.name,
            text_hash(&serde_json::to_string(&cx)?)
        ));
        write_file(&path, serde_json::to_string_pretty(&cx)?.as_bytes())?;
        cx_paths.push(path);
    }

    // Pictures: the field of the first phase, and every trajectory with the violations marked.
    let phases = SolvedPhases::solve(&problem)?;
    let first = &phases.fields[0].field;
    let opts = PictureOptions {
        size: 640,
        shade: Shade::LogW,
        ..PictureOptions::default()
    };
    let field_png = png_bytes(&draw_field(
        first,
        &Overlay {
            starts: sc.starts.clone(),
            ..Overlay::default()
        },
        &opts,
    ));
    let traj = Overlay {
        paths: cert
            .runs
            .iter()
            .map(|r| {
                let mut pts: Vec<[f64; 2]> = r.sim.steps.iter().map(|s| s.p).collect();
                pts.push(r.sim.final_point);
                pts
            })
            .collect(),
        marks: cert
            .runs
            .iter()
            .flat_map(|r| r.sim.violations.iter().map(|v| v.p))
            .collect(),
        starts: cert.runs.iter().map(|r| r.start).collect(),
    };
    let traj_png = png_bytes(&draw_field(first, &traj, &opts));

    // Robot evidence: the recorded episodes of this scenario, replayed.
    let evidence_dir = args.evidence.clone().or_else(|| {
        let d = PathBuf::from(DEFAULT_EVIDENCE);
        d.is_dir().then_some(d)
    });
    let evidence = match &evidence_dir {
        Some(d) => {
            let files = hclbf::io::read_trajectory_dir(d)?;
            Some(gather(
                &problem,
                &text,
                &phases,
                &d.display().to_string(),
                &files,
            ))
        }
        None => None,
    };

    let verdict_word = match cert.verdict {
        Verdict::Certified => "certified",
        Verdict::Inconclusive => "inconclusive",
        Verdict::Counterexample => "counterexample",
    };
    let report_json = json!({
        "verdict": cert.verdict,
        "scenario": { "name": sc.name, "path": args.scenario.display().to_string(), "hash": text_hash(&text) },
        "formula": problem.formula.to_string(),
        "fragment": problem.audit.class,
        "filter": super::simulate::filter_json(cert.filter, &sc.filter.settings, sc.filter.level),
        "policy": sc.policy,
        "cases": args.cases,
        "seed": args.seed,
        "checks": cert.checks,
        "field": {
            "phases": cert.field.phases.len(),
            "stall_cells": cert.field.stall_cells,
            "unreachable_free_cells": cert.field.unreachable_free_cells,
            "findings": cert.field.findings,
        },
        "runs": cert.runs.iter().map(|r| json!({
            "start": r.start, "scenario_start": r.scenario_start, "policy": r.policy,
            "seed": r.seed, "summary": r.sim.summary,
        })).collect::<Vec<_>>(),
        "counterexamples": cx_paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "evidence": evidence.as_ref().map(evidence_json),
    });

    let mut md = String::new();
    let _ = writeln!(md, "# Certification report: `{}`\n", sc.name);
    let _ = writeln!(md, "**Verdict: {verdict_word}**\n");
    let _ = writeln!(
        md,
        "Scenario `{}` (hash `{}`), filter `{}`, {} random starts (seed {}).\n",
        args.scenario.display(),
        text_hash(&text),
        cert.filter.name(),
        args.cases,
        args.seed
    );
    let _ = writeln!(md, "## Specification\n\n```\n{}\n```\n", problem.formula);
    let _ = writeln!(
        md,
        "Fragment: `{:?}`. Workspace {} x {} cells of {} m from ({}, {}).\n",
        problem.audit.class,
        problem.grid.shape()[0],
        problem.grid.shape()[1],
        problem.grid.cell(),
        problem.grid.origin()[0],
        problem.grid.origin()[1]
    );
    let _ = writeln!(
        md,
        "## Checks\n\n| check | verdict | figures |\n| --- | --- | --- |"
    );
    for c in &cert.checks {
        let _ = writeln!(
            md,
            "| {} | {:?} | {} |",
            c.name,
            c.verdict,
            c.figures.join("; ")
        );
    }
    let _ = writeln!(md, "\n## Field\n");
    for p in &cert.field.phases {
        let _ = writeln!(
            md,
            "- goal {}, t in [{}, {}]: {} free, {} goal ({} overruled), {} unsafe cells; {} stall cells; solver {} iterations, relative residual {:.1e}",
            p.goal,
            p.t0,
            p.t1,
            p.free_cells,
            p.goal_cells,
            p.goal_cells_overruled,
            p.unsafe_cells,
            p.stall_cells.len(),
            p.iterations,
            p.relative_residual
        );
    }
    for f in &cert.field.findings {
        let _ = writeln!(md, "- {:?} [{}]: {}", f.severity, f.check, f.message);
    }
    let _ = writeln!(md, "\n![field](field.png)\n\n## Closed loop\n");
    let _ = writeln!(
        md,
        "| start | policy | steps | goal reached | interventions | infeasible | min distance (m) | unsafe entries |\n| --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for r in &cert.runs {
        let s = &r.sim.summary;
        let _ = writeln!(
            md,
            "| ({:.3}, {:.3}){} | {} | {} | {} | {} | {} | {:.4} | {} |",
            r.start[0],
            r.start[1],
            if r.scenario_start { "" } else { " (random)" },
            r.policy,
            s.steps,
            s.goal_reached,
            s.interventions,
            s.infeasible_steps,
            s.min_distance_to_unsafe,
            s.violations
        );
    }
    let _ = writeln!(md, "\n![trajectories](trajectories.png)\n");
    let _ = writeln!(md, "## Counterexamples\n");
    if cx_paths.is_empty() {
        let _ = writeln!(md, "None.");
    }
    for p in &cx_paths {
        let _ = writeln!(
            md,
            "- `{}`: copy it into `counterexamples/` and `cargo test --release --test counterexamples` replays it; or `hclbf simulate` with its start, filter and policy",
            p.display()
        );
    }
    if let Some(ev) = &evidence {
        evidence_md(&mut md, ev, cert.filter.name());
    }
    let _ = writeln!(
        md,
        "\nRegenerate: `cargo run --release -- certify {} --cases {} --seed {}`",
        args.scenario.display(),
        args.cases,
        args.seed
    );

    write_file(&dir.join("field.png"), &field_png)?;
    write_file(&dir.join("trajectories.png"), &traj_png)?;
    write_file(
        &dir.join("report.json"),
        serde_json::to_string_pretty(&report_json)?.as_bytes(),
    )?;
    write_file(&dir.join("report.md"), md.as_bytes())?;
    println!("verdict:   {verdict_word} ({})", sc.name);
    for c in &cert.checks {
        println!(
            "  {:<20} {:<14} {}",
            c.name,
            format!("{:?}", c.verdict),
            c.figures.join("; ")
        );
    }
    if let Some(ev) = &evidence {
        println!(
            "evidence:  {} robot episodes in {}; with `{}`: {} episodes, {} with an unsafe entry, {} commands not reproduced",
            ev.episodes(),
            ev.dir,
            cert.filter.name(),
            ev.of(cert.filter.name()).map_or(0, |f| f.episodes),
            ev.of(cert.filter.name()).map_or(0, |f| f.unsafe_episodes),
            ev.of(cert.filter.name())
                .map_or(0, |f| f.command_mismatches)
        );
    }
    println!("report:    {}", dir.join("report.md").display());
    Ok(match cert.verdict {
        Verdict::Certified => Outcome::Ok,
        Verdict::Inconclusive if args.allow_inconclusive => Outcome::Ok,
        _ => Outcome::Problem,
    })
}
