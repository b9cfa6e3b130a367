//! `hclbf robustness`: evaluate a formula on a CSV trace.

use std::path::PathBuf;

use anyhow::Context;
use hclbf::io::read_csv_trace;
use hclbf::stl::{Trace, parse, robustness, satisfied};

use hclbf::io::json_f64;

use super::Outcome;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The STL formula, e.g. "G[0,5](x >= 0.2)".
    #[arg(long)]
    formula: String,
    /// CSV file: a header row, a `time` column (uniformly sampled) or --period, then one
    /// column per signal variable.
    #[arg(long)]
    trace: PathBuf,
    /// Sample period in seconds, for traces without a `time` column.
    #[arg(long, allow_negative_numbers = true)]
    period: Option<f64>,
    /// Print every time index, not only t = 0.
    #[arg(long)]
    all: bool,
    /// Machine-readable output: {"time": [...], "robustness": [...], "satisfied": [...]}
    /// (infinities as the strings "inf"/"-inf").
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let formula = parse(&args.formula).map_err(|e| anyhow::anyhow!("in --formula: {e}"))?;
    let csv = read_csv_trace(&args.trace, args.period)?;
    let trace = Trace::new(csv.period, csv.columns)
        .with_context(|| format!("in {}", args.trace.display()))?;
    let rho = robustness(&formula, &trace).with_context(|| format!("evaluating `{formula}`"))?;
    let sat = satisfied(&formula, &trace).with_context(|| format!("evaluating `{formula}`"))?;
    let shown = if args.all { rho.len() } else { 1 };
    if args.json {
        let out = serde_json::json!({
            "time": (0..shown).map(|i| i as f64 * trace.period()).collect::<Vec<_>>(),
            "robustness": rho[..shown].iter().map(|&v| json_f64(v)).collect::<Vec<_>>(),
            "satisfied": &sat[..shown],
        });
        println!("{out}");
    } else {
        println!("formula: {formula}");
        for i in 0..shown {
            let verdict = if sat[i] { "satisfied" } else { "violated" };
            println!(
                "t = {:<10} robustness = {:<24} {verdict}",
                i as f64 * trace.period(),
                rho[i]
            );
        }
    }
    Ok(if sat[0] {
        Outcome::Ok
    } else {
        Outcome::Problem
    })
}
