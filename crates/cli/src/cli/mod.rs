//! Command-line parsing and dispatch. Each subcommand lives in its own module and returns an
//! [`Outcome`]; errors (bad input, unreadable files) become exit code 2 in `main`.

mod audit;
mod certify;
mod gate;
mod plot;
mod prove;
mod replay;
mod robustness;
mod simulate;
mod solve;
mod train_policy;

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand};
use hclbf::filter::FilterKind;
use hclbf::policy::PolicyKind;

/// `--filter`: the names of the filter registry (`hclbf::filter::FilterKind`), each with its
/// summary in `--help`.
pub fn filter_kind_parser() -> impl TypedValueParser<Value = FilterKind> {
    PossibleValuesParser::new(FilterKind::ALL.iter().map(|k| {
        PossibleValue::new(k.name()).help(
            k.def()
                .map_or("no filter: the nominal command is applied unchanged", |d| {
                    d.summary()
                }),
        )
    }))
    .map(|s| {
        s.parse::<FilterKind>()
            .expect("clap passes only the registry's names")
    })
}

/// `--policy`: the policy kinds, each with its summary in `--help`.
pub fn policy_kind_parser() -> impl TypedValueParser<Value = PolicyKind> {
    PossibleValuesParser::new(
        PolicyKind::ALL
            .iter()
            .map(|k| PossibleValue::new(k.name()).help(k.summary())),
    )
    .map(|s| {
        s.parse::<PolicyKind>()
            .expect("clap passes only the policy kinds' names")
    })
}

/// A whole number in `[min, max]`, for the value parsers below: a negative or too large
/// value is refused with the range (the options that take one set
/// `allow_negative_numbers`, so `--seed -1` reaches this check instead of clap's
/// "unexpected argument").
fn whole_in(s: &str, min: u64, max: u64) -> Result<u64, String> {
    let t = s.trim();
    let range = if max == u64::MAX {
        format!("a whole number, {min} or more")
    } else {
        format!("a whole number from {min} to {max}")
    };
    match t.parse::<i128>() {
        Ok(n) if n < i128::from(min) => Err(format!("{t} is below {min}; give {range}")),
        Ok(n) if n > i128::from(max) => Err(format!("{t} is above {max}; give {range}")),
        Ok(n) => Ok(n as u64),
        Err(_) => Err(format!("`{t}` is not a whole number; give {range}")),
    }
}

/// A seed: any whole number from 0 to 2^64 − 1.
pub fn parse_seed(s: &str) -> Result<u64, String> {
    whole_in(s, 0, u64::MAX)
}

/// A count of at least one (`--steps`, `--max-runs`): zero would run nothing and report
/// success.
pub fn parse_positive(s: &str) -> Result<usize, String> {
    whole_in(s, 1, usize::MAX as u64).map(|n| n as usize)
}

/// A count or index of zero or more (`--goal`, `--bisect-steps`).
pub fn parse_index(s: &str) -> Result<usize, String> {
    whole_in(s, 0, usize::MAX as u64).map(|n| n as usize)
}

/// A whole number of zero or more that fits 32 bits (`prove --max-depth`,
/// `--bisect-steps`).
pub fn parse_u32(s: &str) -> Result<u32, String> {
    whole_in(s, 0, u64::from(u32::MAX)).map(|n| n as u32)
}

/// `audit --self-check --cases`: at least one case per property.
pub fn parse_u32_positive(s: &str) -> Result<u32, String> {
    whole_in(s, 1, u64::from(u32::MAX)).map(|n| n as u32)
}

/// `plot --size`: 16 to 8192 pixels.
pub fn parse_time_limit(s: &str) -> Result<std::time::Duration, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 && x <= MAX_TIME_LIMIT => {
            Ok(std::time::Duration::from_secs_f64(x))
        }
        _ => Err(format!(
            "expected a number of seconds above 0 and at most {MAX_TIME_LIMIT:e}, got `{}`",
            shorten(s.trim())
        )),
    }
}

/// Largest `--time-limit` (s): a year; a longer limit is no limit.
pub const MAX_TIME_LIMIT: f64 = 3.2e7;

/// The prover's counters, which [`ProverBar`] draws.
pub static PROVE_PROGRESS: hclbf::prove::ProveProgress = hclbf::prove::ProveProgress::new();

/// The prover's limits for a command: its deadline `limit` from now, and the counters a
/// [`ProverBar`] draws.
pub fn prover_limits(limit: Option<std::time::Duration>) -> hclbf::prove::Limits {
    hclbf::prove::Limits {
        deadline: limit.map(|d| std::time::Instant::now() + d),
        progress: Some(&PROVE_PROGRESS),
    }
}

/// A progress bar over [`PROVE_PROGRESS`] on a terminal (nothing elsewhere), redrawn by a
/// thread five times a second until dropped: a proof over millions of cells takes minutes.
pub struct ProverBar {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl ProverBar {
    /// Starts the bar when stderr is a terminal.
    pub fn start() -> ProverBar {
        use std::io::IsTerminal;
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let thread = std::io::stderr().is_terminal().then(|| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let bar = indicatif::ProgressBar::new(0);
                if let Ok(style) = indicatif::ProgressStyle::with_template(
                    "proving {msg} [{bar:30}] {pos}/{len} cells, {elapsed}",
                ) {
                    bar.set_style(style.progress_chars("=> "));
                }
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    let (stage, done, total) = PROVE_PROGRESS.snapshot();
                    bar.set_message(stage);
                    bar.set_length(total);
                    bar.set_position(done);
                    std::thread::sleep(std::time::Duration::from_millis(200));
                }
                bar.finish_and_clear();
            })
        });
        ProverBar { stop, thread }
    }
}

impl Drop for ProverBar {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

pub fn parse_picture_size(s: &str) -> Result<usize, String> {
    whole_in(s, 16, 8192).map(|n| n as usize)
}

/// The largest `--cases` of `certify`: each case is one closed-loop run per policy.
pub const MAX_CASES: usize = 10_000;

/// `certify --cases`: from 0 (the scenario's starts only) to [`MAX_CASES`].
pub fn parse_cases(s: &str) -> Result<usize, String> {
    whole_in(s, 0, MAX_CASES as u64).map(|n| n as usize)
}

/// A number in a message: as written when that is short (`0.05`, `30`), else in
/// scientific notation (`1e-300`, not 300 digits).
pub fn short(x: f64) -> String {
    hclbf::scenario::short_number(x)
}

/// The process exit status of a command that ran to the end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// 0: the check passed (formula inside the fragment, spec satisfied, certified).
    Ok = 0,
    /// 1: the check ran and found a problem (formula outside the fragment, spec violated,
    /// counterexample).
    Problem = 1,
    /// 2: usage or input error (malformed formula or file, unknown variable).
    InputError = 2,
}

const EXIT_CODES: &str = "\
Exit codes:
  0  ok: the check passed
  1  the check found a problem (formula outside the fragment, spec violated)
  2  usage or input error (malformed formula, unreadable or malformed file, unknown variable,
     a file over its size limit, a start outside the workspace or in an obstacle, an
     output place that cannot be written), before any work or write";

/// `certify`: the verdict decides.
const CERTIFY_EXIT_CODES: &str = "\
Exit codes:
  0  certified (inconclusive too with --allow-inconclusive)
  1  counterexample, or inconclusive
  2  usage or input error (unreadable or malformed scenario, formula outside the fragment,
     unknown key, a file over its size limit, a start outside the workspace or in an
     obstacle, an actor file that does not load, an output place that cannot be
     written), before any work or write";

/// `gate`: every scenario must be certified.
const GATE_EXIT_CODES: &str = "\
Exit codes:
  0  every scenario certified
  1  some scenario not certified: counterexample, inconclusive, or a scenario file that
     cannot be read or compiled (a JUnit error testcase)
  2  usage error (a folder that does not exist or holds no *.toml, an output place that
     cannot be written), before any work or write";

/// `simulate` and `replay` gate on safety: a goal not reached is reported, not an exit 1
/// (an adversarial policy never reaches it, and the STL robustness printed says whether
/// the whole specification held).
const LOOP_EXIT_CODES: &str = "\
Exit codes:
  0  safe: no unsafe entry (points and segments), no barrier break, every recorded
     command reproduced; a goal not reached is reported, not a failure
  1  an unsafe entry, a barrier break or a command not reproduced (replay: a
     counterexample that still violates)
  2  usage or input error (malformed, mismatched or damaged file, unknown variable, a
     file over its size limit, a start outside the workspace or in an obstacle)";

/// hclbf: STL specifications to harmonic control Lyapunov–barrier functions, safety filters,
/// and the checks that prove or refute that the filtered loop is safe.
#[derive(Debug, Parser)]
#[command(name = "hclbf", version, after_help = EXIT_CODES)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Quantitative robustness and Boolean satisfaction of an STL formula on a CSV trace.
    #[command(after_help = EXIT_CODES)]
    Robustness(robustness::Args),
    /// Run every check for a scenario and its filter; write a report folder.
    /// Verdict certified (0), counterexample or inconclusive (1; 0 for inconclusive with
    /// --allow-inconclusive).
    #[command(after_help = CERTIFY_EXIT_CODES)]
    Certify(certify::Args),
    /// Certify every scenario of some folders, in parallel: a line per scenario, a summary
    /// table, a report folder each, JUnit XML for CI. Exit 0 only when every one is
    /// certified.
    #[command(after_help = GATE_EXIT_CODES)]
    Gate(gate::Args),
    /// Classify a formula against the paper's fragment and our extended one; for a scenario,
    /// also compile it and check the field of every phase.
    #[command(after_help = EXIT_CODES)]
    Audit(audit::Args),
    /// Compile a scenario and solve its phases; write the field of one as JSON or NumPy.
    ///
    /// The field is the one the loop, the prover and `certify` use for that phase: every
    /// phase is solved once, in schedule order, each new one warm-started from the one before.
    #[command(after_help = EXIT_CODES)]
    Solve(solve::Args),
    /// Run the closed loop (policy, filter, schedule) from a start; check the trajectory.
    #[command(after_help = LOOP_EXIT_CODES)]
    Simulate(simulate::Args),
    /// Check a recorded trajectory against a scenario: unsafe entries, STL robustness,
    /// barrier condition per step.
    #[command(after_help = LOOP_EXIT_CODES)]
    Replay(replay::Args),
    /// Draw the field of one phase: heat map of V, descent arrows, goal and unsafe cells.
    #[command(after_help = EXIT_CODES)]
    Plot(plot::Args),
    /// Train the cube's force policy with SAC; write the actor and its learning curve.
    #[command(after_help = EXIT_CODES)]
    TrainPolicy(train_policy::Args),
    /// Prove for every certified state and every nominal command that the filtered step stays
    /// certified and clear of unsafe cells (or find a counterexample); `--max-dt` bisects for
    /// the largest proved control period.
    #[command(after_help = prove::PROVE_HELP)]
    Prove(prove::Args),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<Outcome> {
    match cli.command {
        Command::Robustness(args) => robustness::run(args),
        Command::Audit(args) => audit::run(args),
        Command::Certify(args) => certify::run(args),
        Command::Gate(args) => gate::run(args),
        Command::Solve(args) => solve::run(args),
        Command::Plot(args) => plot::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Replay(args) => replay::run(args),
        Command::TrainPolicy(args) => train_policy::run(args),
        Command::Prove(args) => prove::run(args),
    }
}

/// Reads a scenario file and takes it through parsing and compilation.
pub fn load_problem(path: &std::path::Path) -> anyhow::Result<hclbf::Problem> {
    let scenario = hclbf::io::read_scenario(path)?;
    Ok(hclbf::Problem::new(scenario, &path.display().to_string())?)
}

/// Reads a scenario file and solves every phase of it, once, for the robot model a
/// recorded file was made with (replays): the one solve a command makes.
pub fn load_solved_for(
    path: &std::path::Path,
    robot: hclbf::scenario::RobotModel,
) -> anyhow::Result<hclbf::SolvedScenario> {
    let place = path.display().to_string();
    let scenario = hclbf::io::read_scenario(path)?.with_robot(robot, &place)?;
    Ok(hclbf::SolvedScenario::solve(hclbf::Problem::new(
        scenario, &place,
    )?)?)
}

/// The error and its causes joined by `: `, each cause left out when the text so far
/// already says it (a library error that shows its source in its own message, as
/// `run: {0}` does, would otherwise print it twice).
pub fn error_text(err: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in err.chain() {
        let c = cause.to_string();
        if text.is_empty() {
            text = c;
        } else if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    text.lines().map(shorten).collect::<Vec<_>>().join("\n")
}

/// Longest line of an error message; a parse error quotes its source line, which may be
/// a megabyte of formula.
const ERROR_LINE: usize = 400;

/// `line` cut to its first and last [`ERROR_LINE`]/2 characters around a `[… n
/// characters …]` marker when it is longer than [`ERROR_LINE`].
fn shorten(line: &str) -> String {
    let n = line.chars().count();
    if n <= ERROR_LINE {
        return line.to_owned();
    }
    let half = ERROR_LINE / 2;
    let head: String = line.chars().take(half).collect();
    let tail: String = line.chars().skip(n - half).collect();
    format!("{head}[… {} characters …]{tail}", n - 2 * half)
}

/// Checks before any work that the file `path` given with `flag` can be written (see
/// `hclbf::io::check_writable_file`), so that a bad output path costs no solve and leaves
/// no other output behind.
pub fn check_out_file(path: &std::path::Path, flag: &str) -> anyhow::Result<()> {
    hclbf::io::check_writable_file(path)
        .map_err(|e| anyhow::anyhow!("{flag} {}: {e}", path.display()))
}

/// [`check_out_file`] for an output folder.
pub fn check_out_dir(dir: &std::path::Path, flag: &str) -> anyhow::Result<()> {
    hclbf::io::check_writable_dir(dir).map_err(|e| anyhow::anyhow!("{flag} {}: {e}", dir.display()))
}

/// Writes a file whole or not at all, with the path in the error.
pub fn write_file(path: &std::path::Path, bytes: &[u8]) -> anyhow::Result<()> {
    write_files(&[(path, bytes)])
}

/// Writes files that belong together: all whole, or (on a write error) none of them,
/// with the failing path in the error.
pub fn write_files(files: &[(&std::path::Path, &[u8])]) -> anyhow::Result<()> {
    hclbf::io::write_atomic_all(files).map_err(|(path, e)| {
        anyhow::Error::new(e).context(format!("cannot write {}", path.display()))
    })
}

/// Removes `path` if an earlier run wrote it (`hclbf::io::is_ours` with `key` =
/// `value`); whether it did.
pub fn remove_if_ours(path: &std::path::Path, key: &str, value: &str) -> anyhow::Result<bool> {
    hclbf::io::remove_if_ours(path, key, value).map_err(|(p, e)| {
        anyhow::Error::new(e).context(format!("cannot remove the stale {}", p.display()))
    })
}

/// `out`'s file name with its last extension replaced by `suffix`, beside it
/// (`f.npy`, `.log_w.npy` → `f.log_w.npy`; `run.v2.npy` → `run.v2.log_w.npy`).
pub fn beside(out: &std::path::Path, suffix: &str) -> std::path::PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    out.with_file_name(format!("{stem}{suffix}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("run: {0}")]
    struct Shows(#[source] std::io::Error);

    #[test]
    fn a_cause_already_shown_is_not_repeated() {
        let io = || std::io::Error::other("disk full");
        let e = anyhow::Error::new(Shows(io())).context("f.json: cannot replay");
        assert_eq!(error_text(&e), "f.json: cannot replay: run: disk full");
        // A cause the message does not show is still appended.
        let e = anyhow::Error::new(io()).context("cannot write f.json");
        assert_eq!(error_text(&e), "cannot write f.json: disk full");
    }

    #[test]
    fn long_lines_are_cut_in_the_middle() {
        let long = format!("start{}end", "x".repeat(10_000));
        let t = error_text(&anyhow::anyhow!("line 1\n{long}\nline 3"));
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!((lines[0], lines[2]), ("line 1", "line 3"));
        assert!(lines[1].starts_with("start") && lines[1].ends_with("end"));
        assert!(lines[1].contains("[… 9608 characters …]"), "{}", lines[1]);
        assert!(lines[1].chars().count() < 450);
    }
}
