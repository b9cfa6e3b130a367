//! `hclbf gate DIR…`: every scenario of some folders certified in parallel, one line per
//! scenario as it finishes, a summary table, a report folder per scenario and JUnit XML.

use std::path::PathBuf;

use hclbf::gate::{GateOptions, JunitMeta, junit_xml, run as gate_run};

use super::{Outcome, check_out_file, write_file};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folders of scenario files: every `*.toml` in each (not in subfolders) is certified.
    #[arg(required = true, value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// Where the report folders go: `<DIR>/<scenario name>/`, its counterexample files in
    /// its `counterexamples/`.
    #[arg(long, default_value = "reports", value_name = "DIR")]
    out: PathBuf,
    /// Also write JUnit XML: one testsuite per scenario, one testcase per check (failures
    /// with the verdict, the figures and the replay command; a scenario that cannot be
    /// read is an error testcase).
    #[arg(long, value_name = "FILE")]
    junit: Option<PathBuf>,
    /// Random starts per scenario in the certified set, on top of its `[[start]]`s
    /// (0 to 10000).
    #[arg(long, default_value_t = 16, value_parser = super::parse_cases, allow_negative_numbers = true)]
    cases: usize,
    /// Seed of the random starts and of the random policy.
    #[arg(long, default_value_t = 0, value_parser = super::parse_seed, allow_negative_numbers = true)]
    seed: u64,
    /// Time limit of each scenario's prover check, counted from its start: past it the
    /// scenario is `inconclusive` (the gate fails). Default: no limit.
    #[arg(long, value_name = "SECONDS", value_parser = super::parse_time_limit, allow_negative_numbers = true)]
    time_limit: Option<std::time::Duration>,
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    // Checked before any work: the folders (in `gate::run`), the report folder (there
    // too) and the JUnit file (here), so a typo costs no certification.
    if let Some(j) = &args.junit {
        check_out_file(j, "--junit")?;
    }
    let opts = GateOptions {
        cases: args.cases,
        seed: args.seed,
        out: Some(args.out.clone()),
        prover_time_limit: args.time_limit,
    };
    let report = gate_run(&args.dirs, &opts, &|r| println!("{}", r.line()))?;
    println!();
    println!("{}", report.summary_table());
    for r in report.failures() {
        println!("\n{}:", r.name);
        for s in r.next_steps() {
            println!("  {s}");
        }
    }
    if let Some(j) = &args.junit {
        write_file(j, junit_xml(&report, &JunitMeta::now()).as_bytes())?;
        println!("junit:     {}", j.display());
    }
    Ok(if report.passed() {
        Outcome::Ok
    } else {
        Outcome::Problem
    })
}
