//! `hclbf robustness`: evaluate a formula on a CSV trace.

use std::path::PathBuf;

use anyhow::Context;
use hclbf::io::read_csv_trace;
use hclbf::stl::{Trace, parse, robustness, satisfied};

use std::io::Write;

use hclbf::io::{write_json_object, write_json_value_f64};
use hclbf::stl::Formula;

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
    // One buffer for the whole output (stdout alone flushes at every line): --all prints a
    // line or three numbers per sample.
    let mut out = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
    let period = trace.period();
    let written = if args.json {
        write_json(&mut out, period, &rho[..shown], &sat[..shown])
    } else {
        write_text(&mut out, &formula, period, &rho[..shown], &sat[..shown])
    };
    written
        .and_then(|()| out.flush())
        .context("cannot write the output")?;
    Ok(if sat[0] {
        Outcome::Ok
    } else {
        Outcome::Problem
    })
}

/// `formula: …`, then a line per sample shown.
fn write_text(
    out: &mut impl Write,
    formula: &Formula,
    period: f64,
    rho: &[f64],
    sat: &[bool],
) -> std::io::Result<()> {
    writeln!(out, "formula: {formula}")?;
    for (i, (&r, &s)) in rho.iter().zip(sat).enumerate() {
        let verdict = if s { "satisfied" } else { "violated" };
        writeln!(
            out,
            "t = {:<10} robustness = {:<24} {verdict}",
            i as f64 * period,
            r
        )?;
    }
    Ok(())
}

/// `{"robustness": [...], "satisfied": [...], "time": [...]}` and a line break: the document
/// serde_json made of the same values (members in its order, numbers in its notation, ±∞
/// as `json_f64` writes them), streamed rather than built as a `Value` tree.
fn write_json(out: &mut impl Write, period: f64, rho: &[f64], sat: &[bool]) -> std::io::Result<()> {
    let members = ["time", "robustness", "satisfied"];
    write_json_object(out, &members, |key, out| {
        out.write_all(b"[")?;
        for i in 0..rho.len() {
            if i > 0 {
                out.write_all(b",")?;
            }
            match key {
                "time" => write_json_value_f64(out, i as f64 * period)?,
                "robustness" => write_json_value_f64(out, rho[i])?,
                _ => out.write_all(if sat[i] { b"true" } else { b"false" })?,
            }
        }
        out.write_all(b"]")
    })?;
    out.write_all(b"\n")
}

#[cfg(test)]
mod tests {
    use super::*;
    use hclbf::io::json_f64;

    /// The streamed document is, byte for byte, the `json!` document printed before.
    #[test]
    fn streamed_json_is_the_serde_document() {
        let rho = [
            0.5,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e-310,
            -123.456e200,
        ];
        let sat = [true, false, true, false, true, false];
        for shown in [0, 1, rho.len()] {
            let period = 0.1;
            let mut ours = Vec::new();
            write_json(&mut ours, period, &rho[..shown], &sat[..shown]).unwrap();
            let doc = serde_json::json!({
                "time": (0..shown).map(|i| i as f64 * period).collect::<Vec<_>>(),
                "robustness": rho[..shown].iter().map(|&v| json_f64(v)).collect::<Vec<_>>(),
                "satisfied": &sat[..shown],
            });
            assert_eq!(String::from_utf8(ours).unwrap(), format!("{doc}\n"));
        }
    }
}
