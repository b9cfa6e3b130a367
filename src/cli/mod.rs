//! Command-line parsing and dispatch. Each subcommand lives in its own module and returns an
//! [`Outcome`]; errors (bad input, unreadable files) become exit code 2 in `main`.

mod robustness;

use clap::{Parser, Subcommand};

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
  2  usage or input error (malformed formula, unreadable or malformed file, unknown variable)";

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
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<Outcome> {
    match cli.command {
        Command::Robustness(args) => robustness::run(args),
    }
}

/// A robustness value for JSON: finite numbers as numbers, infinities as "inf"/"-inf".
pub fn json_number(v: f64) -> serde_json::Value {
    if v == f64::INFINITY {
        "inf".into()
    } else if v == f64::NEG_INFINITY {
        "-inf".into()
    } else {
        serde_json::Number::from_f64(v)
            .map(serde_json::Value::Number)
            .unwrap_or_else(|| "nan".into())
    }
}
