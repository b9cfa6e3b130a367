//! The report of a certification (`report.md`, `report.json`, `field.png`,
//! `trajectories.png`) and its counterexample files, assembled in memory as one set: what
//! `hclbf certify` and `hclbf gate` write into a report folder. No I/O here: the files are
//! written by [`crate::gate::write_report`] (atomically, the report's four files as one set).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde_json::json;

use super::document::{
    CheckLine, CounterexampleLine, EvidenceRecord, FieldSummary, FilterEvidenceRecord, Pictures,
    ReportDocument, ReportSummary, RunLine, ScenarioRef,
};
use super::{
    Certification, CertifyOptions, Evidence, ProverSummary, Verdict, counterexample_file_name,
    counterexamples,
};
use crate::check::PhaseReport;
use crate::io::{FilterRecord, Float, PolicyRecord, png_bytes, text_hash};
use crate::io::{drawn_phases, phase_panel};
use crate::problem::SolvedScenario;
use crate::render::{
    Figure, PanelPath, PictureOptions, RenderError, Series, figure_png, policy_colour,
};
use crate::sim::Counterexample;

/// Where a report goes and what it says about how it was made.
#[derive(Clone, Copy, Debug)]
pub struct ReportContext<'a> {
    /// The scenario file, as the user named it (printed in the report and in the commands
    /// it shows).
    pub scenario_path: &'a Path,
    /// The scenario file's text (its hash names the scenario; stored inline in every
    /// counterexample file).
    pub scenario_text: &'a str,
    /// The options of the certification.
    pub options: CertifyOptions,
    /// The report folder.
    pub dir: &'a Path,
    /// The folder of the replayable counterexample files (each is also copied into the
    /// report folder's `counterexamples/`).
    pub counterexamples_dir: &'a Path,
    /// How the counterexamples were found, for their files' description (e.g. the
    /// command line, in backquotes).
    pub origin: &'a str,
    /// The recorded robot episodes of the scenario, when a folder of them was given.
    pub evidence: Option<&'a Evidence>,
}

/// One replayable counterexample file of a report.
#[derive(Clone, Debug)]
pub struct CounterexampleFile {
    /// Where it goes (in the counterexample folder).
    pub path: PathBuf,
    /// Its file name (also the name of its copy in the report's `counterexamples/`).
    pub name: String,
    /// Its text (`hclbf-counterexample/1`, pretty JSON).
    pub text: String,
    /// The counterexample.
    pub counterexample: Counterexample,
}

/// A report folder's content, in memory.
#[derive(Clone, Debug)]
pub struct Report {
    /// The report folder.
    pub dir: PathBuf,
    /// The closed-loop counterexample files (one per policy with an unsafe run).
    pub counterexamples: Vec<CounterexampleFile>,
    /// The prover's counterexample (`<dir>/prover_counterexample.json`) and its text.
    pub prover_counterexample: Option<(PathBuf, String)>,
    /// `report.json` as a value.
    pub json: serde_json::Value,
    /// `report.json` as types.
    pub document: ReportDocument,
    /// `report.json` as written.
    pub json_text: String,
    /// `report.md`.
    pub markdown: String,
    /// `field.png`: the field of every phase, a panel each.
    pub field_png: Vec<u8>,
    /// `trajectories.png`: every run over the phases it lived in, coloured by policy,
    /// unsafe entries marked.
    pub trajectories_png: Vec<u8>,
}

impl Report {
    /// The four files of the report proper, written as one set: `(path, bytes)`.
    pub fn set(&self) -> [(PathBuf, &[u8]); 4] {
        [
            (self.dir.join("field.png"), &self.field_png),
            (self.dir.join("trajectories.png"), &self.trajectories_png),
            (self.dir.join("report.json"), self.json_text.as_bytes()),
            (self.dir.join("report.md"), self.markdown.as_bytes()),
        ]
    }
}

/// Why a report could not be assembled.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A picture of the report could not be drawn (a bug, not an input error).
    #[error("the pictures of the report of {scenario} could not be drawn: {source}")]
    Picture {
        /// The scenario file.
        scenario: String,
        /// What the renderer said.
        #[source]
        source: RenderError,
    },
    /// A value of the report did not serialise to JSON (a bug, not an input error).
    #[error("the report of {scenario} does not serialise to JSON: {source}")]
    Json {
        /// The scenario file.
        scenario: String,
        /// What serde said.
        #[source]
        source: serde_json::Error,
    },
}

/// The word of a verdict, as the report and the command line print it.
pub fn verdict_word(v: Verdict) -> &'static str {
    match v {
        Verdict::Certified => "certified",
        Verdict::Inconclusive => "inconclusive",
        Verdict::Counterexample => "counterexample",
    }
}

/// A phase's window and cell counts, as `hclbf audit` and the certification report print
/// them: `t in [t0, t1]: F free, G goal (O overruled), U unsafe`.
pub fn phase_cells(p: &PhaseReport) -> String {
    format!(
        "t in [{}, {}]: {} free, {} goal ({} overruled), {} unsafe",
        p.t0, p.t1, p.free_cells, p.goal_cells, p.goal_cells_overruled, p.unsafe_cells
    )
}

/// The `[policy]` record of report.json; the learned keys only when the learned policy ran.
fn policy_record(cfg: &crate::scenario::PolicyConfig) -> PolicyRecord {
    let mut r = PolicyRecord::new(cfg);
    if cfg.kind != crate::scenario::PolicyKind::Learned {
        r.learned = None;
    }
    r
}

/// The command that replays a counterexample file.
pub fn replay_command(path: &Path) -> String {
    format!("hclbf replay {}", path.display())
}

/// The `## Prover` section of `report.md`: verdict, method, boxes and time, the largest
/// proved Δt and how to reproduce.
fn prover_section(md: &mut String, p: &ProverSummary, scenario: &str) {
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
                crate::prove::DT_MIN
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
            // As the JSON of the file writes them (`[x,y]`, the phase's record).
            json!(v.phase),
            json!(v.p),
            json!(v.u),
            json!(v.next),
            v.violation
        );
    }
    let _ = writeln!(
        md,
        "\nReproduce: `hclbf prove {scenario} --max-dt` (add `--json` for every figure).\n"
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

fn evidence_record(ev: &Evidence) -> EvidenceRecord {
    EvidenceRecord {
        dir: ev.dir.clone(),
        episodes: ev.episodes(),
        other_versions: ev.other_versions,
        rejected: ev.rejected.clone(),
        filters: ev
            .filters
            .iter()
            .map(|f| FilterEvidenceRecord {
                filter: f.filter.clone(),
                episodes: f.episodes,
                unsafe_episodes: f.unsafe_episodes,
                unsafe_entries: f.unsafe_entries,
                command_mismatches: f.command_mismatches,
                satisfied: f.satisfied,
                min_robustness: Float(f.min_robustness),
                max_tracking_error: f.max_tracking_error,
                min_target_clearance: Float(f.min_target_clearance),
                min_clearance: Float(f.min_clearance),
            })
            .collect(),
    }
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

/// The one-screen summary of a report, `report.json`'s `summary` (docs/REPORT.md): the
/// verdict, what was certified, every check with its first figure, the runs, the
/// counterexamples, the pictures and how to regenerate. `report.md` opens with the same,
/// rendered by [`summary_md`].
fn summary_json(
    cert: &Certification,
    scenario: &str,
    name: &str,
    counterexamples: &[CounterexampleFile],
    prover_cx: Option<&Path>,
    regenerate: &str,
) -> ReportSummary {
    let starts = {
        let mut s: Vec<[u64; 2]> = cert
            .runs
            .iter()
            .map(|r| [r.start[0].to_bits(), r.start[1].to_bits()])
            .collect();
        s.sort_unstable();
        s.dedup();
        s.len()
    };
    let mut policies: Vec<&str> = Vec::new();
    for r in &cert.runs {
        if !policies.contains(&r.policy.as_str()) {
            policies.push(&r.policy);
        }
    }
    ReportSummary {
        verdict: cert.verdict,
        scenario: name.to_owned(),
        path: scenario.to_owned(),
        filter: cert.filter.name().to_owned(),
        runs: cert.runs.len(),
        starts,
        policies: policies.iter().map(|p| (*p).to_owned()).collect(),
        runs_with_unsafe_entry: cert
            .runs
            .iter()
            .filter(|r| !r.sim.violations.is_empty())
            .count(),
        checks: cert
            .checks
            .iter()
            .map(|c| CheckLine {
                name: c.name.to_owned(),
                verdict: c.verdict,
                headline: headline(&c.figures),
            })
            .collect(),
        counterexamples: counterexamples.len(),
        replay: counterexamples.first().map(|f| replay_command(&f.path)),
        prover_counterexample: prover_cx.map(replay_command),
        pictures: Pictures {
            field: "field.png".to_owned(),
            trajectories: "trajectories.png".to_owned(),
        },
        regenerate: regenerate.to_owned(),
    }
}

/// A check's figures in one line: the first, and the next ones while the line stays
/// within 120 characters (the figure that carries the verdict is often the second).
fn headline(figures: &[String]) -> String {
    let mut line = String::new();
    for f in figures {
        if line.is_empty() {
            line = f.clone();
        } else if line.chars().count() + 2 + f.chars().count() <= 120 {
            line = format!("{line}; {f}");
        } else {
            break;
        }
    }
    line
}

/// The summary at the top of `report.md`: the same values as [`summary_json`].
fn summary_md(md: &mut String, s: &ReportSummary) {
    let _ = writeln!(
        md,
        "**Verdict: {}** for `{}` with the filter `{}`: {} ({} x {}: {}), {} with an unsafe entry.\n",
        verdict_word(s.verdict),
        s.path,
        s.filter,
        super::plural(s.runs, "run", "runs"),
        super::plural(s.starts, "start", "starts"),
        super::plural(s.policies.len(), "policy", "policies"),
        s.policies.join(", "),
        s.runs_with_unsafe_entry,
    );
    md_table(
        md,
        &["check", "verdict", "in short"],
        s.checks.iter().map(|c| {
            vec![
                c.name.clone(),
                verdict_word(c.verdict).to_owned(),
                c.headline.clone(),
            ]
        }),
    );
    let _ = writeln!(
        md,
        "\n- Pictures: [the field of each phase](field.png), [every run over its phases](trajectories.png)."
    );
    match s.counterexamples {
        0 => {
            let _ = writeln!(md, "- Closed-loop counterexamples: none.");
        }
        n => {
            let _ = writeln!(
                md,
                "- Closed-loop counterexamples: {n} (below, \"Counterexamples\"); the first replays with `{}`.",
                s.replay.as_deref().unwrap_or("")
            );
        }
    }
    if let Some(p) = &s.prover_counterexample {
        let _ = writeln!(md, "- The prover's counterexample replays with `{p}`.");
    }
    let _ = writeln!(md, "- Regenerate: `{}`.\n", s.regenerate);
}

/// Side of one panel's plot area in the report's pictures (several panels are smaller).
const REPORT_PICTURE_SIZE: usize = 640;

/// `field.png` and `trajectories.png`: one panel per phase ([`drawn_phases`]); in the
/// second, each run's stretch in that phase (the steps whose goal and time are the
/// phase's), coloured by policy, starts and ends marked, every unsafe entry crossed.
fn pictures(
    solved: &SolvedScenario,
    cert: &Certification,
) -> Result<(Vec<u8>, Vec<u8>), RenderError> {
    let sc = &solved.problem().scenario;
    let opts = PictureOptions {
        size: REPORT_PICTURE_SIZE,
        ..PictureOptions::default()
    };
    let phases = drawn_phases(solved);
    let mut panels: Vec<_> = phases.iter().map(|ph| phase_panel(solved, ph)).collect();
    if let Some(first) = panels.first_mut() {
        first.starts = sc.starts.clone();
    }
    let field = Figure {
        title: format!("{}: the field of each phase", sc.name),
        panels: panels.clone(),
        series: Vec::new(),
    };
    let field_png = png_bytes(&figure_png(&field, &opts)?.0);

    // One series per policy, in the order the runs first use it.
    let mut names: Vec<&str> = Vec::new();
    for r in &cert.runs {
        if !names.contains(&r.policy.as_str()) {
            names.push(&r.policy);
        }
    }
    let series = names
        .iter()
        .map(|&n| {
            let runs = cert.runs.iter().filter(|r| r.policy == n).count();
            Series {
                name: format!("{n} policy ({})", super::plural(runs, "run", "runs")),
                colour: policy_colour(n),
            }
        })
        .collect();
    for panel in &mut panels {
        panel.starts.clear();
    }
    let dt = sc.filter.settings.dt();
    for r in &cert.runs {
        let series = names.iter().position(|&n| n == r.policy).unwrap_or(0);
        // (t, goal, p) at every step and at the final point, one period after the last step.
        let mut samples: Vec<(f64, usize, [f64; 2])> =
            r.sim.steps.iter().map(|s| (s.t, s.goal, s.p)).collect();
        let last = r.sim.steps.last().map_or((0.0, 0), |s| (s.t + dt, s.goal));
        samples.push((last.0, last.1, r.sim.final_point));
        let n = samples.len();
        for (k, (ph, panel)) in phases.iter().zip(&mut panels).enumerate() {
            let inside =
                |&(t, g, _): &(f64, usize, [f64; 2])| g == ph.goal && ph.t0 <= t && t <= ph.t1;
            let Some(first) = samples.iter().position(inside) else {
                continue;
            };
            let end = samples[first..]
                .iter()
                .position(|s| !inside(s))
                .map_or(n, |k| first + k);
            panel.paths.push(PanelPath {
                series,
                points: samples[first..end].iter().map(|s| s.2).collect(),
                start_marker: first == 0,
                end_marker: end == n,
            });
            // Each entry once: in the first phase holding its step (phases share their
            // end instants).
            for v in &r.sim.violations {
                let at = samples[v.step.min(n - 1)];
                let home = phases
                    .iter()
                    .position(|q| at.1 == q.goal && q.t0 <= at.0 && at.0 <= q.t1);
                if home == Some(k) {
                    panel.marks.push(v.p);
                }
            }
        }
    }
    // A phase no run moved in (a last phase after the horizon, where every run only ends)
    // shows nothing the others do not: left out of this picture.
    // Without any run (no start at all), the first phase alone.
    let moved = |p: &crate::render::Panel<'_>| {
        !p.marks.is_empty() || p.paths.iter().any(|q| q.points.len() >= 2)
    };
    let panels: Vec<_> = if panels.iter().any(moved) {
        panels.into_iter().filter(moved).collect()
    } else {
        panels.into_iter().take(1).collect()
    };
    let runs = Figure {
        title: format!(
            "{}: {} of the certification over the phases they lived in",
            sc.name,
            super::plural(cert.runs.len(), "run", "runs")
        ),
        panels,
        series,
    };
    let trajectories_png = png_bytes(&figure_png(&runs, &opts)?.0);
    Ok((field_png, trajectories_png))
}

/// Assembles the report of `cert`, a certification of `solved`: the counterexample files
/// (named by their content, under `ctx.counterexamples_dir`), the prover's counterexample,
/// `report.json`, `report.md` and the two pictures. Nothing is written.
pub fn report(
    solved: &SolvedScenario,
    cert: &Certification,
    ctx: &ReportContext<'_>,
) -> Result<Report, ReportError> {
    let sc = &solved.problem().scenario;
    let scenario_display = ctx.scenario_path.display().to_string();
    let json_err = |source| ReportError::Json {
        scenario: scenario_display.clone(),
        source,
    };
    let dir = ctx.dir;
    let cx_files = counterexample_files(solved, cert, ctx).map_err(json_err)?;
    let prover_cx = prover_counterexample(cert, &scenario_display, dir).map_err(json_err)?;
    let prover_path = prover_cx.as_ref().map(|(p, _)| p.as_path());

    // Pictures: the field of every phase, and every run over the phases it lived in.
    let picture_err = |source| ReportError::Picture {
        scenario: scenario_display.clone(),
        source,
    };
    let (field_png, trajectories_png) = pictures(solved, cert).map_err(picture_err)?;

    let regenerate = format!(
        "hclbf certify {} --cases {} --seed {}",
        scenario_display, ctx.options.cases, ctx.options.seed
    );
    let summary = summary_json(
        cert,
        &scenario_display,
        &sc.name,
        &cx_files,
        prover_path,
        &regenerate,
    );
    let document = report_document(solved, cert, ctx, summary, &cx_files, prover_path);
    // Through a `Value`: its map sorts the keys, as report.json has always been written.
    let report_json = json!(document);
    let mut md = String::new();
    let _ = writeln!(md, "# Certification report: `{}`\n", sc.name);
    summary_md(&mut md, &document.summary);
    scenario_md(&mut md, solved, cert, ctx);
    checks_md(&mut md, cert);
    let _ = writeln!(md, "\n![trajectories](trajectories.png)\n");
    prover_section(&mut md, &cert.prover, &scenario_display);
    counterexamples_md(&mut md, &cx_files, prover_path, dir);
    if let Some(ev) = ctx.evidence {
        evidence_md(&mut md, ev, cert.filter.name());
    }
    let _ = writeln!(md, "\nRegenerate: `{regenerate}`");
    let json_text = serde_json::to_string_pretty(&report_json).map_err(json_err)?;
    Ok(Report {
        dir: dir.to_path_buf(),
        counterexamples: cx_files,
        prover_counterexample: prover_cx,
        json: report_json,
        document,
        json_text,
        markdown: md,
        field_png,
        trajectories_png,
    })
}

/// Counterexamples: a replayable file for the first unsafe run of each policy (written to
/// the counterexample folder, with a copy in the report folder).
fn counterexample_files(
    solved: &SolvedScenario,
    cert: &Certification,
    ctx: &ReportContext<'_>,
) -> Result<Vec<CounterexampleFile>, serde_json::Error> {
    let sc = &solved.problem().scenario;
    let mut cx_files = Vec::new();
    for cx in counterexamples(cert, sc, ctx.scenario_text, ctx.origin) {
        let name = counterexample_file_name(&sc.name, &cx);
        let body = serde_json::to_string_pretty(&cx)?;
        cx_files.push(CounterexampleFile {
            path: ctx.counterexamples_dir.join(&name),
            name,
            text: body,
            counterexample: cx,
        });
    }
    Ok(cx_files)
}

/// The prover's counterexample (a certified state and a nominal command whose filtered step
/// violates the claim), replayable with `hclbf::prove::replay`: its path and text.
fn prover_counterexample(
    cert: &Certification,
    scenario_display: &str,
    dir: &Path,
) -> Result<Option<(PathBuf, String)>, serde_json::Error> {
    let Some(v) = &cert.prover.counterexample else {
        return Ok(None);
    };
    // Name the scenario by the path it was read from, so `hclbf replay` finds it.
    let mut v = v.clone();
    v.scenario = scenario_display.to_owned();
    // Through a `Value`: the file's keys sorted, as it was always written.
    let body = serde_json::to_string_pretty(&json!(v))?;
    // Beside the report, not in its `counterexamples/` (which mirrors the replayable
    // closed-loop files): it is one filter step, not a run.
    Ok(Some((dir.join("prover_counterexample.json"), body)))
}

/// `report.json` (docs/REPORT.md documents every key).
fn report_document(
    solved: &SolvedScenario,
    cert: &Certification,
    ctx: &ReportContext<'_>,
    summary: ReportSummary,
    cx_files: &[CounterexampleFile],
    prover_cx: Option<&Path>,
) -> ReportDocument {
    let problem = solved.problem();
    let sc = &problem.scenario;
    ReportDocument {
        summary,
        verdict: cert.verdict,
        scenario: ScenarioRef {
            name: sc.name.clone(),
            path: ctx.scenario_path.display().to_string(),
            hash: text_hash(ctx.scenario_text),
        },
        formula: problem.formula.to_string(),
        fragment: problem.audit.class,
        filter: FilterRecord::new(cert.filter, &sc.filter.settings, sc.filter.level),
        robot: sc.robot,
        policy: policy_record(&sc.policy),
        cases: ctx.options.cases,
        seed: ctx.options.seed,
        checks: cert.checks.clone(),
        field: FieldSummary {
            phases: cert.field.phases.len(),
            stall_cells: cert.field.stall_cells,
            unreachable_free_cells: cert.field.unreachable_free_cells,
            findings: cert.field.findings.clone(),
        },
        runs: cert
            .runs
            .iter()
            .map(|r| RunLine {
                start: r.start,
                scenario_start: r.scenario_start,
                policy: r.policy.clone(),
                seed: r.seed,
                summary: r.sim.summary.clone(),
            })
            .collect(),
        counterexamples: cx_files
            .iter()
            .map(|f| CounterexampleLine {
                path: f.path.display().to_string(),
                report_copy: format!("counterexamples/{}", f.name),
                policy: f.counterexample.policy.name().to_owned(),
                start: f.counterexample.start,
                seed: f.counterexample.seed,
                violation: f.counterexample.violation.clone(),
                replay: replay_command(&f.path),
            })
            .collect(),
        prover: cert.prover.clone(),
        prover_counterexample: prover_cx.map(|p| p.display().to_string()),
        evidence: ctx.evidence.map(evidence_record),
    }
}

/// The `## Scenario` and `## Specification` sections of `report.md`.
fn scenario_md(
    md: &mut String,
    solved: &SolvedScenario,
    cert: &Certification,
    ctx: &ReportContext<'_>,
) {
    let problem = solved.problem();
    let sc = &problem.scenario;
    let _ = writeln!(md, "## Scenario\n");
    let _ = writeln!(
        md,
        "Robot: {}. The certificate is about this body (docs/FILTERS.md, \"The robot\").\n",
        sc.robot.describe()
    );
    let _ = writeln!(
        md,
        "Scenario `{}` (hash `{}`), filter `{}`, {} random starts (seed {}).\n",
        ctx.scenario_path.display(),
        text_hash(ctx.scenario_text),
        cert.filter.name(),
        ctx.options.cases,
        ctx.options.seed
    );
    if sc.policy.kind == crate::scenario::PolicyKind::Learned
        && let Some(a) = &sc.policy.learned.actor
    {
        let _ = writeln!(
            md,
            "Policies: goal, random, adversarial, adversarial-gradient and **learned**: the actor `{}` ({:?}, hash `{}`), admittance {} m/(N s).\n",
            a.source(),
            a.format(),
            a.hash(),
            sc.policy.alpha(crate::scenario::PolicyKind::Learned)
        );
    }
    let _ = writeln!(md, "## Specification\n\n```\n{}\n```\n", problem.formula);
    let _ = writeln!(
        md,
        "Fragment: `{}`. Workspace {} x {} cells of {} m from ({}, {}).\n",
        problem.audit.class.name(),
        problem.grid.shape()[0],
        problem.grid.shape()[1],
        problem.grid.cell(),
        problem.grid.origin()[0],
        problem.grid.origin()[1]
    );
}

/// The `## Checks`, `## Field` and `## Closed loop` sections of `report.md`.
fn checks_md(md: &mut String, cert: &Certification) {
    let _ = writeln!(md, "## Checks\n");
    md_table(
        md,
        &["check", "verdict", "figures"],
        cert.checks.iter().map(|c| {
            vec![
                c.name.to_string(),
                self::verdict_word(c.verdict).to_owned(),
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
            phase_cells(p),
            p.stall_cells.len(),
            p.iterations,
            p.relative_residual
        );
    }
    for f in &cert.field.findings {
        let _ = writeln!(md, "- {} [{}]: {}", f.severity.name(), f.check, f.message);
    }
    let _ = writeln!(md, "\n![field](field.png)\n\n## Closed loop\n");
    md_table(
        md,
        &[
            "start",
            "policy",
            "steps",
            "goal reached",
            "interventions",
            "infeasible",
            "min distance (m)",
            "unsafe entries",
            "STL robustness",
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
                r.judgement
                    .robustness
                    .map_or_else(|| "not computed".to_owned(), super::robustness_text),
            ]
        }),
    );
}

/// The `## Counterexamples` section of `report.md`.
fn counterexamples_md(
    md: &mut String,
    cx_files: &[CounterexampleFile],
    prover_cx: Option<&Path>,
    dir: &Path,
) {
    let _ = writeln!(md, "## Counterexamples\n");
    if let Some(p) = prover_cx {
        let _ = writeln!(
            md,
            "- the prover's counterexample (a certified state and a nominal command): `{}`; replay: `hclbf replay {}` (one filter step on its phase's field).",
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
    for f in cx_files {
        let (p, name, cx) = (&f.path, &f.name, &f.counterexample);
        let v = cx.violation.as_ref();
        // The file itself when it is in this folder, else where it is and the copy here.
        let place = if *p == dir.join("counterexamples").join(name) {
            format!("[`counterexamples/{name}`](counterexamples/{name})")
        } else {
            format!(
                "`{}` (copy: [`counterexamples/{name}`](counterexamples/{name}))",
                p.display()
            )
        };
        let _ = writeln!(
            md,
            "- {place}: {} policy from ({}, {}), first unsafe entry at step {} ({}). Replay: `{}`; `cargo test --release --test counterexamples` replays every file in the repository's `counterexamples/`.",
            cx.policy.name(),
            cx.start[0],
            cx.start[1],
            v.map_or_else(|| "?".into(), |v| v.step.to_string()),
            v.map_or_else(String::new, |v| v.kind.describe().to_owned()),
            replay_command(p)
        );
    }
}
