//! The certification gate: every scenario file (`*.toml`) of some folders certified (in
//! parallel), one result per scenario, report folders written on request, and JUnit XML
//! for CI systems. `hclbf gate DIR…` is this module with a command line; a user's own
//! `tests/` call [`assert_certified`] (or [`run`] for the results without a panic):
//!
//! ```no_run
//! // tests/gate.rs of a user's crate
//! #[test]
//! fn every_scenario_is_certified() {
//!     hclbf::gate::assert_certified("scenarios/");
//! }
//! ```
//!
//! A scenario that cannot be read or compiled is an error result (a JUnit `error`), not a
//! failure of the whole gate; a folder that does not exist, holds no scenario, or an
//! output place that cannot be written is a [`GateError`], found before any work.

mod junit;

pub use junit::{JunitMeta, junit_xml};

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;

use crate::certify::{
    Certification, CertifyOptions, Report, ReportContext, Verdict, certify, report,
    report::replay_command, verdict_word,
};
use crate::io::{
    check_writable_dir, read_scenario, read_scenario_text, remove_if_ours, remove_stale,
    write_atomic_all,
};
use crate::problem::{Problem, SolvedScenario};

/// Settings of a gate run.
#[derive(Clone, Debug, PartialEq)]
pub struct GateOptions {
    /// Random starts per scenario, on top of its `[[start]]`s.
    pub cases: usize,
    /// Seed of the random starts and of the random policy.
    pub seed: u64,
    /// Where the report folders go (`<out>/<scenario name>/`, the counterexample files in
    /// its `counterexamples/`); `None` writes nothing.
    pub out: Option<PathBuf>,
    /// Time limit of each scenario's prover check, counted from its start (`None`: no
    /// limit); past it the undecided boxes make the check `inconclusive`.
    pub prover_time_limit: Option<std::time::Duration>,
}

impl Default for GateOptions {
    /// 8 random starts, seed 0, no files written, no time limit.
    fn default() -> Self {
        GateOptions {
            cases: 8,
            seed: 0,
            out: None,
            prover_time_limit: None,
        }
    }
}

/// Why the gate could not run (found before any scenario is certified, or while writing
/// a report).
#[derive(Debug, thiserror::Error)]
pub enum GateError {
    /// A folder given to the gate does not exist, or is a file.
    #[error("{}: {reason}; give a folder of scenario files (`*.toml`)", dir.display())]
    NotAFolder {
        /// The path given.
        dir: PathBuf,
        /// `no such folder` or `is a file, not a folder`.
        reason: &'static str,
    },
    /// A folder could not be listed.
    #[error("{}: cannot list the folder: {source}", dir.display())]
    ReadDir {
        /// The folder.
        dir: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// A folder holds no scenario file: a gate over it would pass with nothing checked.
    #[error(
        "{}: no scenario file (`*.toml`) in the folder; a gate that checks nothing would pass, so give a folder with at least one scenario",
        dir.display()
    )]
    NoScenarios {
        /// The folder.
        dir: PathBuf,
    },
    /// No folder was given.
    #[error("no folder given; name at least one folder of scenario files")]
    NoFolders,
    /// The output folder cannot be written.
    #[error("{}: {source}", dir.display())]
    Out {
        /// The folder.
        dir: PathBuf,
        /// What the probe found.
        #[source]
        source: std::io::Error,
    },
    /// A file of a report could not be written (the report's set is left as it was).
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// An earlier run's counterexample file could not be removed.
    #[error("cannot remove the stale {}: {source}", path.display())]
    Remove {
        /// The file.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
}

/// What came out of one scenario.
#[derive(Debug)]
pub enum Outcome {
    /// It was certified, with this verdict and report.
    Checked {
        /// The certification (verdict, checks, runs, prover).
        certification: Box<Certification>,
        /// The report (written under [`GateOptions::out`] when given).
        report: Box<Report>,
    },
    /// It could not be certified: the file does not read, parse or compile, or the
    /// certification could not run. The message names the file and the fix.
    Error {
        /// The error, in words.
        message: String,
    },
}

/// One scenario's result.
#[derive(Debug)]
pub struct ScenarioResult {
    /// The scenario file.
    pub path: PathBuf,
    /// The scenario's `name` (the file name without `.toml` when it does not load).
    pub name: String,
    /// Wall-clock seconds of its load, solve, certification and report.
    pub seconds: f64,
    /// The result.
    pub outcome: Outcome,
}

impl ScenarioResult {
    /// The verdict, when the scenario was certified at all.
    pub fn verdict(&self) -> Option<Verdict> {
        match &self.outcome {
            Outcome::Checked { certification, .. } => Some(certification.verdict),
            Outcome::Error { .. } => None,
        }
    }

    /// Whether it passes the gate: `certified`, nothing less.
    pub fn passed(&self) -> bool {
        self.verdict() == Some(Verdict::Certified)
    }

    /// `certified`, `inconclusive`, `counterexample` or `error`.
    pub fn word(&self) -> &'static str {
        self.verdict().map_or("error", verdict_word)
    }

    /// One line: the verdict, the name, the file, the failing checks (or the error), the
    /// time.
    pub fn line(&self) -> String {
        let what = match &self.outcome {
            Outcome::Checked { certification, .. } => {
                let failing: Vec<String> = certification
                    .checks
                    .iter()
                    .filter(|c| c.verdict != Verdict::Certified)
                    .map(|c| format!("{} {}", c.name, verdict_word(c.verdict)))
                    .collect();
                if failing.is_empty() {
                    "every check passed".to_owned()
                } else {
                    failing.join(", ")
                }
            }
            Outcome::Error { message } => first_line(message).to_owned(),
        };
        format!(
            "{:<14} {} ({}, {:.1} s): {what}",
            self.word(),
            self.name,
            self.path.display(),
            self.seconds
        )
    }

    /// What to do about a scenario that did not pass: its report, the commands that replay
    /// its counterexamples, the command that writes its report.
    pub fn next_steps(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Outcome::Checked { report, .. } = &self.outcome {
            out.push(format!(
                "report: {}",
                report.dir.join("report.md").display()
            ));
            for f in &report.counterexamples {
                out.push(format!("replay: {}", replay_command(&f.path)));
            }
            if let Some((p, _)) = &report.prover_counterexample {
                out.push(format!("replay: {}", replay_command(p)));
            }
        }
        out.push(format!(
            "certify: hclbf certify {} (writes reports/{}/report.md)",
            self.path.display(),
            self.name
        ));
        out
    }
}

fn first_line(s: &str) -> &str {
    s.lines().next().unwrap_or("")
}

/// The results of a gate run, in the order of the folders given and, in each, of the
/// file names.
#[derive(Debug)]
pub struct GateReport {
    /// One per scenario file.
    pub results: Vec<ScenarioResult>,
}

impl GateReport {
    /// Whether every scenario is certified (the gate passes).
    pub fn passed(&self) -> bool {
        self.results.iter().all(ScenarioResult::passed)
    }

    /// The scenarios that did not pass.
    pub fn failures(&self) -> impl Iterator<Item = &ScenarioResult> {
        self.results.iter().filter(|r| !r.passed())
    }

    /// A count per verdict: certified, inconclusive, counterexample, error.
    pub fn counts(&self) -> [usize; 4] {
        let mut n = [0; 4];
        for r in &self.results {
            n[match r.verdict() {
                Some(Verdict::Certified) => 0,
                Some(Verdict::Inconclusive) => 1,
                Some(Verdict::Counterexample) => 2,
                None => 3,
            }] += 1;
        }
        n
    }

    /// The summary table (Markdown-style, one row per scenario) and a totals line.
    pub fn summary_table(&self) -> String {
        let mut rows = vec![[
            "scenario".to_owned(),
            "verdict".to_owned(),
            "checks not passed".to_owned(),
            "report".to_owned(),
        ]];
        for r in &self.results {
            let (checks, report) = match &r.outcome {
                Outcome::Checked {
                    certification,
                    report,
                } => (
                    certification
                        .checks
                        .iter()
                        .filter(|c| c.verdict != Verdict::Certified)
                        .map(|c| c.name)
                        .collect::<Vec<_>>()
                        .join(", "),
                    report.dir.join("report.md").display().to_string(),
                ),
                Outcome::Error { .. } => ("(not certified: input error)".to_owned(), "-".into()),
            };
            rows.push([r.name.clone(), r.word().to_owned(), checks, report]);
        }
        let mut width = [0; 4];
        for row in &rows {
            for (w, c) in width.iter_mut().zip(row) {
                *w = (*w).max(c.chars().count());
            }
        }
        let fmt = |row: &[String; 4]| {
            let cells: Vec<String> = row
                .iter()
                .zip(width)
                .map(|(c, w)| format!("{c:<w$}"))
                .collect();
            format!("| {} |", cells.join(" | "))
        };
        let mut out = fmt(&rows[0]) + "\n";
        let rule: Vec<String> = width.iter().map(|&w| "-".repeat(w)).collect();
        out += &format!("| {} |\n", rule.join(" | "));
        for row in &rows[1..] {
            out += &(fmt(row) + "\n");
        }
        let [c, i, x, e] = self.counts();
        out += &format!(
            "{} scenario{}: {c} certified, {i} inconclusive, {x} counterexample, {e} error; the gate {}",
            self.results.len(),
            if self.results.len() == 1 { "" } else { "s" },
            if self.passed() { "passes" } else { "fails" }
        );
        out
    }
}

/// The scenario files of `dirs`: every `*.toml` of each folder (not its subfolders), by
/// file name. Each folder must exist and hold at least one.
pub fn scenario_files(dirs: &[impl AsRef<Path>]) -> Result<Vec<PathBuf>, GateError> {
    if dirs.is_empty() {
        return Err(GateError::NoFolders);
    }
    let mut all = Vec::new();
    for dir in dirs {
        let dir = dir.as_ref();
        if !dir.is_dir() {
            return Err(GateError::NotAFolder {
                dir: dir.to_path_buf(),
                reason: if dir.exists() {
                    "is a file, not a folder"
                } else {
                    "no such folder"
                },
            });
        }
        let entries = std::fs::read_dir(dir).map_err(|source| GateError::ReadDir {
            dir: dir.to_path_buf(),
            source,
        })?;
        let mut files: Vec<PathBuf> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "toml"))
            .collect();
        if files.is_empty() {
            return Err(GateError::NoScenarios {
                dir: dir.to_path_buf(),
            });
        }
        files.sort();
        all.extend(files);
    }
    Ok(all)
}

/// A scenario read and compiled, or why not.
struct Loaded {
    path: PathBuf,
    name: String,
    started: Instant,
    problem: Result<(Problem, String), String>,
}

fn load(path: &Path) -> Loaded {
    let started = Instant::now();
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let problem = (|| {
        let scenario = read_scenario(path).map_err(|e| e.to_string())?;
        let text = read_scenario_text(path).map_err(|e| e.to_string())?;
        let problem =
            Problem::new(scenario, &path.display().to_string()).map_err(|e| e.to_string())?;
        Ok((problem, text))
    })();
    let name = problem
        .as_ref()
        .map_or(stem, |(p, _)| p.scenario.name.clone());
    Loaded {
        path: path.to_path_buf(),
        name,
        started,
        problem,
    }
}

/// Certifies one loaded scenario and assembles its report (written by the caller).
fn check_one(loaded: Loaded, opts: &GateOptions) -> ScenarioResult {
    let Loaded {
        path,
        name,
        started,
        problem,
    } = loaded;
    let outcome = (|| {
        let (problem, text) = problem?;
        let solved = SolvedScenario::solve(problem).map_err(|e| e.to_string())?;
        let copts = CertifyOptions {
            cases: opts.cases,
            seed: opts.seed,
            prover_time_limit: opts.prover_time_limit,
            prover_progress: None,
        };
        let cert = certify(&solved, &copts, &mut |_, _| {})
            .map_err(|e| format!("{}: cannot certify: {e}", path.display()))?;
        let dir = opts
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("reports"))
            .join(&name);
        let cx_dir = dir.join("counterexamples");
        let ctx = ReportContext {
            scenario_path: &path,
            scenario_text: &text,
            options: copts,
            dir: &dir,
            counterexamples_dir: &cx_dir,
            origin: &format!("`hclbf gate` on {}", path.display()),
            evidence: None,
        };
        let report = report(&solved, &cert, &ctx).map_err(|e| e.to_string())?;
        Ok::<_, String>(Outcome::Checked {
            certification: Box::new(cert),
            report: Box::new(report),
        })
    })()
    .unwrap_or_else(|message| Outcome::Error { message });
    ScenarioResult {
        path,
        name,
        seconds: started.elapsed().as_secs_f64(),
        outcome,
    }
}

/// Writes a report folder: each counterexample file (in its folder, and a copy in the
/// report's `counterexamples/`), the prover's counterexample, then — after removing an
/// earlier run's counterexample files this verdict does not have — `field.png`,
/// `trajectories.png`, `report.json` and `report.md` as one set (all whole, or on a write
/// error none replaced). Returns the stale files removed.
pub fn write_report(report: &Report) -> Result<Vec<PathBuf>, GateError> {
    let write = |files: &[(&Path, &[u8])]| {
        write_atomic_all(files).map_err(|(path, source)| GateError::Write {
            path: path.to_path_buf(),
            source,
        })
    };
    let copies = report.dir.join("counterexamples");
    for f in &report.counterexamples {
        write(&[(&f.path, f.text.as_bytes())])?;
        let copy = copies.join(&f.name);
        if copy != f.path {
            write(&[(&copy, f.text.as_bytes())])?;
        }
    }
    if let Some((p, body)) = &report.prover_counterexample {
        write(&[(p, body.as_bytes())])?;
    }
    let removed = |(path, source)| GateError::Remove { path, source };
    // An earlier run's counterexamples in this folder would contradict this verdict: the
    // copies and the prover's file are removed unless this run wrote them (only files of
    // our formats; anything else in the folder is left alone).
    let keep: Vec<&str> = report
        .counterexamples
        .iter()
        .map(|f| f.name.as_str())
        .collect();
    let mut stale = remove_stale(&copies, &keep, |p| {
        crate::io::is_ours(p, "format", crate::sim::COUNTEREXAMPLE_FORMAT)
    })
    .map_err(removed)?;
    let pcx = report.dir.join("prover_counterexample.json");
    if report.prover_counterexample.is_none()
        && remove_if_ours(&pcx, "kind", crate::io::PROVE_COUNTEREXAMPLE_KIND).map_err(removed)?
    {
        stale.push(pcx);
    }
    let set = report.set();
    let files: Vec<(&Path, &[u8])> = set.iter().map(|(p, b)| (p.as_path(), *b)).collect();
    write(&files)?;
    Ok(stale)
}

/// Certifies every scenario of `dirs` (see [`scenario_files`]) in parallel and, with
/// [`GateOptions::out`], writes each one's report folder; `on_done` is called as each
/// scenario finishes (from the worker threads). Folders and the output folder are checked
/// before any work. Two scenarios with the same `name` would share a report folder: the
/// later one is an error result.
pub fn run(
    dirs: &[impl AsRef<Path>],
    opts: &GateOptions,
    on_done: &(dyn Fn(&ScenarioResult) + Sync),
) -> Result<GateReport, GateError> {
    let files = scenario_files(dirs)?;
    if let Some(out) = &opts.out {
        check_writable_dir(out).map_err(|source| GateError::Out {
            dir: out.clone(),
            source,
        })?;
    }
    let mut loaded: Vec<Loaded> = files.iter().map(|p| load(p)).collect();
    for k in 0..loaded.len() {
        if loaded[k].problem.is_err() {
            continue;
        }
        if let Some(first) = loaded[..k]
            .iter()
            .find(|l| l.problem.is_ok() && l.name == loaded[k].name)
        {
            let message = format!(
                "{}: scenario name `{}` is also the name of {}; the two would share the report folder `{}/`, so give each scenario its own `name`",
                loaded[k].path.display(),
                loaded[k].name,
                first.path.display(),
                loaded[k].name
            );
            loaded[k].problem = Err(message);
        }
    }
    let results: Vec<Result<ScenarioResult, GateError>> = loaded
        .into_par_iter()
        .map(|l| {
            let r = check_one(l, opts);
            if opts.out.is_some()
                && let Outcome::Checked { report, .. } = &r.outcome
            {
                write_report(report)?;
            }
            on_done(&r);
            Ok(r)
        })
        .collect();
    Ok(GateReport {
        results: results.into_iter().collect::<Result<_, _>>()?,
    })
}

/// Certifies every scenario in `dir` (8 random starts each, seed 0, no files written)
/// and panics unless each is `certified`, naming every scenario that is not with its
/// failing checks and the command that writes its report. For a user's `tests/`.
pub fn assert_certified(dir: impl AsRef<Path>) {
    let dir = dir.as_ref();
    let report = match run(&[dir], &GateOptions::default(), &|_| {}) {
        Ok(r) => r,
        Err(e) => panic!("hclbf gate: {e}"),
    };
    if !report.passed() {
        panic!("{}", failure_text(&report));
    }
}

/// What a failed gate says: each scenario that did not pass, its checks that did not and
/// their figures (or its error), what to do next, and the summary table.
pub fn failure_text(report: &GateReport) -> String {
    let mut out = String::from("hclbf gate: not every scenario is certified\n");
    for r in report.failures() {
        out += &format!("\n{}\n", r.line());
        match &r.outcome {
            Outcome::Checked { certification, .. } => {
                for c in certification
                    .checks
                    .iter()
                    .filter(|c| c.verdict != Verdict::Certified)
                {
                    out += &format!(
                        "  {} ({}): {}\n",
                        c.name,
                        verdict_word(c.verdict),
                        c.figures.join("; ")
                    );
                }
            }
            Outcome::Error { message } => {
                for l in message.lines() {
                    out += &format!("  {l}\n");
                }
            }
        }
        for s in r.next_steps() {
            out += &format!("  {s}\n");
        }
    }
    out += "\n";
    out += &report.summary_table();
    out
}
