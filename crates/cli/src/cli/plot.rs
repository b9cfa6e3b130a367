//! `hclbf plot`: a picture of the field of one phase, as the solved scenario holds it (the
//! field the loop and the prover read for that phase).

use std::path::PathBuf;

use hclbf::SolvedScenario;
use hclbf::io::{phase_panel, phase_panels, png_bytes};
use hclbf::render::{Figure, PictureOptions, Shade, figure_png, figure_svg};

use super::solve::check_phase_args;
use super::{Outcome, load_problem, write_file};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ShadeArg {
    /// log W where V is flat (more than a quarter of the free cells above V = 0.99), else V.
    Auto,
    /// V from 0 (goal) to 1.
    Value,
    /// log W = log(1 − V), which still orders cells where V rounds to 1.
    LogW,
}

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Output picture: `.png` or `.svg` (a vector SVG: cells, lines and text as elements).
    #[arg(long)]
    out: PathBuf,
    /// Draw only the phase at this time (seconds); default: one panel per phase.
    #[arg(long, allow_negative_numbers = true)]
    at: Option<f64>,
    /// With --at: which goal is current (0 = the first by deadline).
    #[arg(long, default_value_t = 0, value_parser = super::parse_index, allow_negative_numbers = true)]
    goal: usize,
    /// Heat-map quantity (the picture states the choice).
    #[arg(long, value_enum, default_value_t = ShadeArg::Auto)]
    shade: ShadeArg,
    /// Longer side of a panel's plot area in pixels (one panel; several are smaller).
    #[arg(long, default_value_t = 800, value_parser = super::parse_picture_size, allow_negative_numbers = true)]
    size: usize,
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let ext = args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("png" | "svg")) {
        anyhow::bail!(
            "--out {}: the picture must end in .png or .svg",
            args.out.display()
        );
    }
    if !(16..=8192).contains(&args.size) {
        anyhow::bail!("--size {}: give 16 to 8192 pixels", args.size);
    }
    super::check_out_file(&args.out, "--out")?;
    let problem = load_problem(&args.scenario)?;
    if let Some(at) = args.at {
        check_phase_args(&problem, at, args.goal)?;
    } else if args.goal != 0 {
        anyhow::bail!(
            "--goal {}: give it with --at (without, every phase is drawn)",
            args.goal
        );
    }
    let solved = SolvedScenario::solve(problem)?;
    let problem = solved.problem();
    let mut panels = match args.at {
        None => phase_panels(&solved),
        Some(at) => {
            let ph = solved
                .phases()
                .find(|p| p.goal == args.goal && p.t0 <= at && at <= p.t1)
                .ok_or_else(|| {
                    anyhow::anyhow!(
                        "--at {at} --goal {}: no phase of the schedule is active then",
                        args.goal
                    )
                })?;
            vec![phase_panel(&solved, &ph)]
        }
    };
    // The starts are where runs begin: at t = 0, in the first phase.
    if let Some(first) = panels.first_mut()
        && args.at.is_none_or(|at| at == 0.0 && args.goal == 0)
    {
        first.starts = problem.scenario.starts.clone();
    }
    let figure = Figure {
        title: format!(
            "{}: the field of {}",
            problem.scenario.name,
            if panels.len() == 1 {
                "one phase".to_owned()
            } else {
                format!("each of {} phases", panels.len())
            }
        ),
        panels,
        series: Vec::new(),
    };
    let opts = PictureOptions {
        size: args.size,
        shade: match args.shade {
            ShadeArg::Auto => Shade::Auto,
            ShadeArg::Value => Shade::Value,
            ShadeArg::LogW => Shade::LogW,
        },
        ..PictureOptions::default()
    };
    let bytes = if ext.as_deref() == Some("svg") {
        figure_svg(&figure, &opts)?.0.into_bytes()
    } else {
        png_bytes(&figure_png(&figure, &opts)?.0)
    };
    write_file(&args.out, &bytes)?;
    println!("wrote {}", args.out.display());
    Ok(Outcome::Ok)
}
