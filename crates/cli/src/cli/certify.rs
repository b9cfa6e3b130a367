//! `hclbf certify`: every check for a scenario, a verdict, and a report folder.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;

use hclbf::certify::{
    CertifyOptions, Evidence, Verdict, certify, counterexample_file_name, counterexamples, gather,
};
use hclbf::io::{json_f64, png_bytes, text_hash};
use hclbf::render::{Overlay, PictureOptions, Shade, draw_field};
use serde_json::json;

use super::{
    Outcome, check_out_dir, is_ours, load_problem, remove_if_ours, remove_stale, write_file,
    write_files,
};
use hclbf::SolvedScenario;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Random starts in the certified set, in addition to the scenario's `[[start]]`s
    /// (0 to 10000).
    #[arg(long, default_value_t = 16, value_parser = super::parse_cases, allow_negative_numbers = true)]
    cases: usize,
    /// Seed of the random starts and of the random policy.
    #[arg(long, default_value_t = 0, value_parser = super::parse_seed, allow_negative_numbers = true)]
    seed: u64,
    /// Report folder (default `reports/<scenario name>/`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Exit 0 on an `inconclusive` verdict (default: 1).
    #[arg(long)]
    allow_inconclusive: bool,
    /// Folder for the replayable counterexample files (default `counterexamples/` of the
    /// current directory); each is also copied into the report folder.
    #[arg(long, value_name = "DIR")]
    counterexamples: Option<PathBuf>,
    /// Add a policy to the goal, random and adversarial ones: `learned` runs the learned
    /// actor (default: the scenario's `[policy]` if it is `learned`).
    #[arg(long, value_parser = ["learned"])]
    policy: Option<String>,
    /// The learned actor (`.safetensors` or `.onnx`, relative to the current directory;
    /// default: the scenario's `[policy] path`, else the shipped
    /// `policies/cube_sac.safetensors`). Implies `--policy learned`.
    #[arg(long, value_name = "FILE")]
    policy_path: Option<PathBuf>,
    /// Folder of recorded robot episodes to cite (default `tests/robosuite/episodes/` when it
    /// exists); only episodes of this scenario's name and file hash count.
    #[arg(long)]
    evidence: Option<PathBuf>,
}

/// The `[policy]` record of report.json; the learned keys only when the learned policy ran.
fn policy_json(cfg: &hclbf::scenario::PolicyConfig) -> serde_json::Value {
    let mut v = json!(cfg);
    if cfg.kind != hclbf::scenario::PolicyKind::Learned
        && let Some(m) = v.as_object_mut()
    {
        m.remove("learned");
    }
    v
}

/// The command that replays a counterexample file.
fn replay_command(path: &std::path::Path) -> String {
    format!("cargo run --release -- replay {}", path.display())
}

/// The `## Prover` section of `report.md`: verdict, method, boxes and time, the largest
/// proved Δt and how to reproduce.
fn prover_section(md: &mut String, p: &hclbf::certify::ProverSummary, scenario: &str) {
    let _ = writeln!(md, "## Prover\n");
    if let Some(why) = &p.reason {
        let _ = writeln!(md, "Not run: {why}.\n");
        return;
    }
    let _ = writeln!(
        md,
        "For every state of the certified set and every nominal command in [-u_max, u_max]²: \
         **{}** for `{}` at dt = {} s, level {} ({}), {} boxes, {:.2} s.\n",
        p.verdict, p.filter, p.dt, p.level, p.method, p.boxes, p.seconds
    );
    if p.method == "sampled-data-lemma" {
        let _ = writeln!(
            md,
            "The sampled-data step only moves to successors its exact check accepted (or holds), \
             so the claim is proved for every dt at once once no certified point lies within \
             the clearance of an unsafe square (docs/PROVE.md, the sampled-data lemma).\n"
        );
    }
    if p.unknown_boxes > 0 {
        let _ = writeln!(
            md,
            "- {} boxes undecided (measure {:.3e})",
            p.unknown_boxes, p.unknown_measure
        );
    }
    let _ = writeln!(
        md,
        "- {} phase change(s): {} with a point certified before and not after, {} undecided",
        p.phase_changes, p.phase_change_counterexamples, p.phase_change_unknown
    );
    if let Some(m) = &p.max_dt {
        let text = match (m.largest_proved, m.dt_independent) {
            (Some(x), true) => format!(
                "every dt in [{}, {x}] s (the lemma does not depend on dt)",
                hclbf::prove::DT_MIN
            ),
            (None, true) => "none (the lemma's verdict does not depend on dt)".to_owned(),
            (Some(x), false) => format!("{x} s"),
            (None, false) => "none of the tried periods".to_owned(),
        };
        let runs: Vec<String> = m
            .runs
            .iter()
            .map(|r| format!("{} s: {}", r.dt, r.verdict))
            .collect();
        let _ = writeln!(
            md,
            "- largest proved dt: {text}{} (runs: {})",
            if m.truncated {
                ", run budget reached"
            } else {
                ""
            },
            runs.join(", ")
        );
    }
    if let Some(v) = &p.counterexample {
        let _ = writeln!(
            md,
            "- counterexample in {}: p = {}, u = {}, next = {}: {}",
            v["phase"],
            v["p"],
            v["u"],
            v["next"],
            v["violation"].as_str().unwrap_or("")
        );
    }
    let _ = writeln!(
        md,
        "\nReproduce: `cargo run --release -- prove {scenario} --max-dt` (add `--json` for every figure).\n"
    );
}

/// A Markdown table: the header row, its rule, one row per item of `rows` (cells already
/// formatted).
fn md_table(md: &mut String, header: &[&str], rows: impl IntoIterator<Item = Vec<String>>) {
    let _ = writeln!(
        md,
        "| {} |\n|{}",
        header.join(" | "),
        " --- |".repeat(header.len())
    );
    for row in rows {
        let _ = writeln!(md, "| {} |", row.join(" | "));
    }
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
        md_table(
            md,
            &[
                "filter",
                "episodes",
                "unsafe episodes (entries)",
                "commands not reproduced",
                "satisfied",
                "min robustness",
                "max tracking error (m)",
                "min target clearance (m)",
                "min clearance (m)",
            ],
            ev.filters.iter().map(|f| {
                vec![
                    f.filter.to_string(),
                    f.episodes.to_string(),
                    format!("{} ({})", f.unsafe_episodes, f.unsafe_entries),
                    f.command_mismatches.to_string(),
                    f.satisfied.to_string(),
                    format!("{:.4}", f.min_robustness),
                    format!("{:.4}", f.max_tracking_error),
                    format!("{:.4}", f.min_target_clearance),
                    format!("{:.4}", f.min_clearance),
                ]
            }),
        );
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
    let mut problem = load_problem(&args.scenario)?;
    if args.policy.is_some() || args.policy_path.is_some() {
        super::simulate::use_learned(
            &mut problem.scenario.policy,
            args.policy_path.as_deref(),
            &args.scenario,
        )?;
    }
    let text = hclbf::io::read_scenario_text(&args.scenario)?;
    // Every place this command writes to or reads from is checked before any work and any
    // write: a bad `--out` must not cost a certification nor leave counterexample files.
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports").join(&problem.scenario.name));
    check_out_dir(
        &dir,
        if args.out.is_some() {
            "--out"
        } else {
            "the report folder"
        },
    )?;
    let cx_dir = args
        .counterexamples
        .clone()
        .unwrap_or_else(|| PathBuf::from("counterexamples"));
    check_out_dir(
        &cx_dir,
        if args.counterexamples.is_some() {
            "--counterexamples"
        } else {
            "the counterexample folder (--counterexamples)"
        },
    )?;
    // Robot evidence: the recorded episodes of this scenario, read up front (replayed
    // after the solve). A folder given must exist.
    if let Some(d) = &args.evidence
        && !d.is_dir()
    {
        anyhow::bail!(
            "--evidence {}: {}; give the folder of recorded episodes (`{DEFAULT_EVIDENCE}`)",
            d.display(),
            if d.exists() {
                "is a file, not a folder"
            } else {
                "no such folder"
            }
        );
    }
    let evidence_dir = args.evidence.clone().or_else(|| {
        let d = PathBuf::from(DEFAULT_EVIDENCE);
        d.is_dir().then_some(d)
    });
    let evidence_files = match &evidence_dir {
        Some(d) => Some((d, hclbf::io::read_trajectory_dir(d)?)),
        None => None,
    };
    // The one solve of this command: the field audit, the runs, the prover, the robot
    // evidence and the pictures all read these fields.
    let solved = SolvedScenario::solve(problem)?;
    let problem = solved.problem();
    let sc = &problem.scenario;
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
    let cert = certify(&solved, &opts, &mut |done, total| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    })?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }

    // Counterexamples: a replayable file for the first unsafe run of each policy, under
    // `--counterexamples` (default `counterexamples/`, where `cargo test --test
    // counterexamples` and `hclbf replay` find them), with a copy in the report folder.
    let origin = format!("`hclbf certify {}`", args.scenario.display());
    let mut cx_files = Vec::new();
    for cx in counterexamples(&cert, sc, &text, &origin) {
        let name = counterexample_file_name(&sc.name, &cx);
        let bytes = serde_json::to_string_pretty(&cx)?;
        let path = cx_dir.join(&name);
        write_file(&path, bytes.as_bytes())?;
        write_file(&dir.join("counterexamples").join(&name), bytes.as_bytes())?;
        cx_files.push((path, name, cx));
    }

    // The prover's counterexample (a certified state and a nominal command whose filtered
    // step violates the claim), replayable with `hclbf::prove::replay`.
    let mut prover_cx = None;
    if let Some(v) = &cert.prover.counterexample {
        // Name the scenario by the path it was read from, so `hclbf replay` finds it.
        let mut v = v.clone();
        v["scenario"] = json!(args.scenario.display().to_string());
        // Its hash, so a replay against another scenario is refused.
        v["scenario_hash"] = json!(text_hash(&text));
        let body = serde_json::to_string_pretty(&v)?;
        // Beside the report, not in its `counterexamples/` (which mirrors the replayable
        // closed-loop files of `--counterexamples`): it is one filter step, not a run.
        let path = dir.join("prover_counterexample.json");
        write_file(&path, body.as_bytes())?;
        prover_cx = Some(path);
    }

    // Pictures: the field of the first phase, and every trajectory with the violations marked.
    let first = &solved.fields()[0].field;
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
    let evidence = evidence_files
        .as_ref()
        .map(|(d, files)| gather(&solved, &text, &d.display().to_string(), files));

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
        "robot": sc.robot,
        "policy": policy_json(&sc.policy),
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
        "counterexamples": cx_files.iter().map(|(p, name, cx)| json!({
            "path": p.display().to_string(),
            "report_copy": format!("counterexamples/{name}"),
            "policy": cx.policy.name(),
            "start": cx.start,
            "seed": cx.seed,
            "violation": cx.violation,
            "replay": replay_command(p),
        })).collect::<Vec<_>>(),
        "prover": cert.prover,
        "prover_counterexample": prover_cx.as_ref().map(|p| p.display().to_string()),
        "evidence": evidence.as_ref().map(evidence_json),
    });

    let mut md = String::new();
    let _ = writeln!(md, "# Certification report: `{}`\n", sc.name);
    let _ = writeln!(md, "**Verdict: {verdict_word}**\n");
    let _ = writeln!(
        md,
        "Robot: {}. The certificate is about this body (docs/FILTERS.md, \"The robot\").\n",
        sc.robot.describe()
    );
    let _ = writeln!(
        md,
        "Scenario `{}` (hash `{}`), filter `{}`, {} random starts (seed {}).\n",
        args.scenario.display(),
        text_hash(&text),
        cert.filter.name(),
        args.cases,
        args.seed
    );
    if sc.policy.kind == hclbf::scenario::PolicyKind::Learned
        && let Some(a) = &sc.policy.learned.actor
    {
        let _ = writeln!(
            md,
            "Policies: goal, random, adversarial, adversarial-gradient and **learned**: the actor `{}` ({:?}, hash `{}`), admittance {} m/(N s).\n",
            a.source(),
            a.format(),
            a.hash(),
            sc.policy.alpha(hclbf::scenario::PolicyKind::Learned)
        );
    }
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
    let _ = writeln!(md, "## Checks\n");
    md_table(
        &mut md,
        &["check", "verdict", "figures"],
        cert.checks.iter().map(|c| {
            vec![
                c.name.to_string(),
                format!("{:?}", c.verdict),
                c.figures.join("; "),
            ]
        }),
    );
    let _ = writeln!(md, "\n## Field\n");
    for p in &cert.field.phases {
        let _ = writeln!(
            md,
            "- goal {}, {} cells; {} stall cells; solver {} iterations, relative residual {:.1e}",
            p.goal,
            super::audit::phase_cells(p),
            p.stall_cells.len(),
            p.iterations,
            p.relative_residual
        );
    }
    for f in &cert.field.findings {
        let _ = writeln!(md, "- {:?} [{}]: {}", f.severity, f.check, f.message);
    }
    let _ = writeln!(md, "\n![field](field.png)\n\n## Closed loop\n");
    md_table(
        &mut md,
        &[
            "start",
            "policy",
            "steps",
            "goal reached",
            "interventions",
            "infeasible",
            "min distance (m)",
            "unsafe entries",
        ],
        cert.runs.iter().map(|r| {
            let s = &r.sim.summary;
            vec![
                format!(
                    "({:.3}, {:.3}){}",
                    r.start[0],
                    r.start[1],
                    if r.scenario_start { "" } else { " (random)" }
                ),
                r.policy.to_string(),
                s.steps.to_string(),
                s.goal_reached.to_string(),
                s.interventions.to_string(),
                s.infeasible_steps.to_string(),
                format!("{:.4}", s.min_distance_to_unsafe),
                s.violations.to_string(),
            ]
        }),
    );
    let _ = writeln!(md, "\n![trajectories](trajectories.png)\n");
    prover_section(&mut md, &cert.prover, &args.scenario.display().to_string());
    let _ = writeln!(md, "## Counterexamples\n");
    if let Some(p) = &prover_cx {
        let _ = writeln!(
            md,
            "- the prover's counterexample (a certified state and a nominal command): `{}`; replay: `cargo run --release -- replay {}` (one filter step on its phase's field).",
            p.display(),
            p.display()
        );
    }
    if cx_files.is_empty() && prover_cx.is_none() {
        let _ = writeln!(md, "None.");
    } else if !cx_files.is_empty() {
        let _ = writeln!(
            md,
            "Each file is self-contained (the scenario inline, the filter, the policy, its seed, the start and the steps; a learned actor inline) and replays to the same violation.\n"
        );
    }
    for (p, name, cx) in &cx_files {
        let v = cx.violation.as_ref();
        let _ = writeln!(
            md,
            "- `{}` (copy: [`counterexamples/{name}`](counterexamples/{name})): {} policy from ({}, {}), first unsafe entry at step {} ({}). Replay: `{}`; `cargo test --release --test counterexamples` replays every file in the repository's `counterexamples/`.",
            p.display(),
            cx.policy.name(),
            cx.start[0],
            cx.start[1],
            v.map_or_else(|| "?".into(), |v| v.step.to_string()),
            v.map_or_else(String::new, |v| format!("{:?}", v.kind)),
            replay_command(p)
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

    // An earlier run's counterexamples in this folder would contradict this verdict: the
    // copies and the prover's file are removed unless this run wrote them (only files of
    // our formats; anything else in the folder is left alone).
    let copies: Vec<&str> = cx_files.iter().map(|(_, name, _)| name.as_str()).collect();
    let mut stale = remove_stale(&dir.join("counterexamples"), &copies, |p| {
        is_ours(p, "format", hclbf::sim::COUNTEREXAMPLE_FORMAT)
    })?;
    let pcx = dir.join("prover_counterexample.json");
    if prover_cx.is_none() && remove_if_ours(&pcx, "kind", "prove-counterexample")? {
        stale.push(pcx);
    }
    for p in &stale {
        eprintln!(
            "removed {} (an earlier run's, not this verdict's)",
            p.display()
        );
    }
    // One set: a report.md beside the pictures of an earlier run would mislead.
    let json_text = serde_json::to_string_pretty(&report_json)?;
    write_files(&[
        (&dir.join("field.png"), &field_png),
        (&dir.join("trajectories.png"), &traj_png),
        (&dir.join("report.json"), json_text.as_bytes()),
        (&dir.join("report.md"), md.as_bytes()),
    ])?;
    println!("verdict:   {verdict_word} ({})", sc.name);
    println!("robot:     {}", sc.robot.describe());
    for c in &cert.checks {
        println!(
            "  {:<20} {:<14} {}",
            c.name,
            format!("{:?}", c.verdict),
            c.figures.join("; ")
        );
    }
    for (p, _, _) in &cx_files {
        println!(
            "counterexample: {} (replay: {})",
            p.display(),
            replay_command(p)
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
