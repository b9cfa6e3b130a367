//! `hclbf certify`: every check for a scenario, a verdict, and a report folder.

use std::io::IsTerminal;
use std::path::PathBuf;

use hclbf::certify::report::replay_command;
use hclbf::certify::{
    CertifyOptions, ReportContext, Verdict, certify, gather, report, verdict_word,
};

use super::{Outcome, check_out_dir, load_problem};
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
    /// Time limit of the prover check, counted from its start: past it the undecided
    /// boxes make the check (and the verdict) `inconclusive`. Default: no limit.
    #[arg(long, value_name = "SECONDS", value_parser = super::parse_time_limit, allow_negative_numbers = true)]
    time_limit: Option<std::time::Duration>,
    /// Folder for the replayable counterexample files (default: `counterexamples/` of the
    /// report folder, so that a certification leaves nothing outside it); given, each file
    /// is also copied into the report folder's `counterexamples/`.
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

/// Where the robosuite recorder commits its episodes (docs/ROBOSUITE.md).
const DEFAULT_EVIDENCE: &str = "tests/robosuite/episodes";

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
    let (dir, cx_dir) = output_dirs(&args, &problem.scenario.name)?;
    let evidence_files = evidence_files(&args)?;
    // The one solve of this command: the field audit, the runs, the prover, the robot
    // evidence and the pictures all read these fields.
    let solved = SolvedScenario::solve(problem)?;
    let opts = CertifyOptions {
        cases: args.cases,
        seed: args.seed,
        prover_time_limit: args.time_limit,
        prover_progress: Some(&super::PROVE_PROGRESS),
    };
    let cert = certify_with_progress(&solved, &opts)?;

    // Robot evidence: the recorded episodes of this scenario, replayed.
    let evidence = evidence_files
        .as_ref()
        .map(|(d, files)| gather(&solved, &text, &d.display().to_string(), files));
    // The report in memory (the counterexample files go to `--counterexamples`, default
    // the report folder's `counterexamples/`: a failing example certified from the
    // repository root adds no file to the repository's own `counterexamples/`, which
    // `cargo test --test counterexamples` replays; give `--counterexamples
    // counterexamples` to add one there), then written: the files of the report as one
    // set.
    let origin = format!("`hclbf certify {}`", args.scenario.display());
    let rep = report(
        &solved,
        &cert,
        &ReportContext {
            scenario_path: &args.scenario,
            scenario_text: &text,
            options: opts,
            dir: &dir,
            counterexamples_dir: &cx_dir,
            origin: &origin,
            evidence: evidence.as_ref(),
        },
    )?;
    let stale = hclbf::gate::write_report(&rep)?;
    for p in &stale {
        eprintln!(
            "removed {} (an earlier run's, not this verdict's)",
            p.display()
        );
    }
    print_summary(&solved, &cert, &rep, evidence.as_ref(), &dir);
    Ok(match cert.verdict {
        Verdict::Certified => Outcome::Ok,
        Verdict::Inconclusive if args.allow_inconclusive => Outcome::Ok,
        _ => Outcome::Problem,
    })
}

/// The report folder and the counterexample folder, checked before any work and any
/// write: a bad `--out` must not cost a certification nor leave counterexample files.
fn output_dirs(args: &Args, scenario: &str) -> anyhow::Result<(PathBuf, PathBuf)> {
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports").join(scenario));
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
        .unwrap_or_else(|| dir.join("counterexamples"));
    check_out_dir(
        &cx_dir,
        if args.counterexamples.is_some() {
            "--counterexamples"
        } else {
            "the counterexample folder (--counterexamples)"
        },
    )?;
    Ok((dir, cx_dir))
}

/// The evidence folder and its files, each read or the reason it could not be.
type EvidenceFiles = (
    PathBuf,
    Vec<(String, Result<hclbf::io::TrajectoryFile, String>)>,
);

/// The recorded robot episodes of this scenario (`--evidence`, else the default folder
/// when it exists), read up front and replayed after the solve. A folder given must exist.
fn evidence_files(args: &Args) -> anyhow::Result<Option<EvidenceFiles>> {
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
    Ok(match evidence_dir {
        Some(d) => {
            let files = hclbf::io::read_trajectory_dir(&d)?;
            Some((d, files))
        }
        None => None,
    })
}

/// [`certify`] with a progress bar for the runs, then the prover's, on a terminal.
fn certify_with_progress(
    solved: &SolvedScenario,
    opts: &CertifyOptions,
) -> anyhow::Result<hclbf::certify::Certification> {
    let sc = &solved.problem().scenario;
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(0);
        b.set_style(
            indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs")
                .expect("valid template"),
        );
        b.set_message(format!("certifying {}", sc.name));
        b
    });
    let mut prover_bar = None;
    let cert = certify(solved, opts, &mut |done, total| {
        if let Some(b) = &bar {
            b.set_length(total as u64);
            b.set_position(done as u64);
            if done == total {
                // The runs are done; the prover's own bar takes over.
                b.finish_and_clear();
                prover_bar.get_or_insert_with(super::ProverBar::start);
            }
        }
    });
    drop(prover_bar);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    Ok(cert?)
}

/// The verdict, each check's figures, the counterexample files and the evidence, one line
/// each.
fn print_summary(
    solved: &SolvedScenario,
    cert: &hclbf::certify::Certification,
    rep: &hclbf::certify::Report,
    evidence: Option<&hclbf::certify::Evidence>,
    dir: &std::path::Path,
) {
    let sc = &solved.problem().scenario;
    let verdict_word = verdict_word(cert.verdict);
    println!("verdict:   {verdict_word} ({})", sc.name);
    println!("robot:     {}", sc.robot.describe());
    for c in &cert.checks {
        println!(
            "  {:<20} {:<14} {}",
            c.name,
            hclbf::certify::verdict_word(c.verdict),
            c.figures.join("; ")
        );
    }
    for f in &rep.counterexamples {
        println!(
            "counterexample: {} (replay: {})",
            f.path.display(),
            replay_command(&f.path)
        );
    }
    if let Some(ev) = evidence {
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
}
