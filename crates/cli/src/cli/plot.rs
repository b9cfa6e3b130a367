//! `hclbf plot`: a picture of the field of one phase, as the solved scenario holds it (the
//! field the loop and the prover read for that phase).

use std::path::PathBuf;

use hclbf::SolvedScenario;
use hclbf::io::{png_bytes, svg_document};
use hclbf::render::{Overlay, PictureOptions, Shade, draw_field};

use super::solve::{check_phase_args, phase_at};
use super::{Outcome, load_problem, write_file};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ShadeArg {
    /// V from 0 (goal) to 1.
    Value,
    /// log W = log(1 − V), which still orders cells where V rounds to 1.
    LogW,
}

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Output picture: `.png` or `.svg`.
    #[arg(long)]
    out: PathBuf,
    /// The time (seconds) whose phase to draw.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    at: f64,
    /// Which goal is current (0 = the first by deadline).
    #[arg(long, default_value_t = 0, value_parser = super::parse_index, allow_negative_numbers = true)]
    goal: usize,
    /// Heat-map quantity.
    #[arg(long, value_enum, default_value_t = ShadeArg::Value)]
    shade: ShadeArg,
    /// Longest side of the picture in pixels.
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
    check_phase_args(&problem, args.at, args.goal)?;
    let solved = SolvedScenario::solve(problem)?;
    let problem = solved.problem();
    let phase = phase_at(&solved, args.at, args.goal)?;
    let overlay = Overlay {
        starts: problem.scenario.starts.clone(),
        ..Overlay::default()
    };
    let opts = PictureOptions {
        size: args.size,
        shade: match args.shade {
            ShadeArg::Value => Shade::Value,
            ShadeArg::LogW => Shade::LogW,
        },
        ..PictureOptions::default()
    };
    let canvas = draw_field(&phase.field, &overlay, &opts);
    let bytes = if ext.as_deref() == Some("svg") {
        let caption = format!(
            "{}: V at t = {} (goal {}), arrows along -grad V",
            problem.scenario.name, args.at, phase.key.goal
        );
        svg_document(&canvas, &caption).into_bytes()
    } else {
        png_bytes(&canvas)
    };
    write_file(&args.out, &bytes)?;
    println!("wrote {}", args.out.display());
    Ok(Outcome::Ok)
}
