//! `hclbf train-policy`: SAC on the virtual cube; writes the actor (safetensors) and the
//! learning curve (CSV and PNG) beside it.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use hclbf::io::png_bytes;
use hclbf::policy::{ActorSpec, LearnedPolicy};
use hclbf_train::curve::{curve_csv, curve_from_csv, curve_picture};
use hclbf_train::{TrainConfig, train};

use super::{Outcome, beside, write_files};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Environment steps (each followed by one gradient step after the warm-up).
    #[arg(long, default_value_t = TrainConfig::default().steps, value_parser = super::parse_positive, allow_negative_numbers = true)]
    steps: usize,
    /// Seed of every random stream (same seed, same weights).
    #[arg(long, default_value_t = TrainConfig::default().seed, value_parser = super::parse_seed, allow_negative_numbers = true)]
    seed: u64,
    /// Actor file to write (`.safetensors`); the curve goes to `<stem>_curve.csv` and
    /// `<stem>_curve.png` beside it.
    #[arg(long)]
    out: PathBuf,
    /// Draw `<stem>_curve.png` again from `<stem>_curve.csv` beside `--out`, without
    /// training (the actor and the CSV are left as they are).
    #[arg(long)]
    redraw: bool,
}

/// The picture's size in pixels.
const CURVE_PICTURE: (usize, usize) = (640, 400);

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    if args.out.extension().and_then(|e| e.to_str()) != Some("safetensors") {
        anyhow::bail!(
            "--out {}: the actor file must end in .safetensors",
            args.out.display()
        );
    }
    if args.redraw {
        return redraw(&args.out);
    }
    super::check_out_file(&args.out, "--out")?;
    let warmup = TrainConfig::default().warmup.min(args.steps / 4);
    let cfg = TrainConfig {
        steps: args.steps,
        seed: args.seed,
        warmup,
        eval_every: TrainConfig::default().eval_every.min(args.steps.max(1)),
        ..TrainConfig::default()
    };
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(cfg.steps as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} steps, eta {eta} {msg}",
            )?
            .progress_chars("=> "),
        );
        Some(b)
    } else {
        None
    };
    let start = Instant::now();
    let out = train(&cfg, &mut |step, point| {
        if let Some(b) = &bar {
            if let Some(p) = point {
                b.set_message(format!(
                    "eval success {:.0}%, return {:.1}",
                    100.0 * p.eval_success,
                    p.eval_return
                ));
            }
            if step % 100 == 0 || step == cfg.steps {
                b.set_position(step as u64);
            }
        }
    })?;
    if let Some(b) = bar {
        b.finish();
    }
    let secs = start.elapsed().as_secs_f64();
    let spec = ActorSpec {
        f_max: cfg.cube.f_max,
        pos_scale: hclbf::policy::POS_SCALE,
        vel_scale: hclbf::policy::VEL_SCALE,
        alpha: cfg.cube.alpha,
    };
    let mut meta = LearnedPolicy::metadata(&spec);
    meta.insert("seed".into(), cfg.seed.to_string());
    meta.insert("steps".into(), cfg.steps.to_string());
    let csv = beside(&args.out, "_curve.csv");
    let png = beside(&args.out, "_curve.png");
    write_files(&[
        (&args.out, &out.actor.to_safetensors(meta)?),
        (&csv, curve_csv(&out.curve).as_bytes()),
        (
            &png,
            &png_bytes(&curve_picture(
                &out.curve,
                CURVE_PICTURE.0,
                CURVE_PICTURE.1,
            )?),
        ),
    ])?;
    let last = out.curve.last();
    println!(
        "trained {} steps (seed {}) in {secs:.1} s; final evaluation: success {:.0}% on {} tasks",
        cfg.steps,
        cfg.seed,
        100.0 * last.map_or(f64::NAN, |p| p.eval_success),
        cfg.eval_episodes
    );
    println!(
        "wrote {}, {}, {}",
        args.out.display(),
        csv.display(),
        png.display()
    );
    Ok(Outcome::Ok)
}

/// `--redraw`: the picture again from the CSV a training run wrote.
fn redraw(out: &std::path::Path) -> anyhow::Result<Outcome> {
    let csv = beside(out, "_curve.csv");
    let png = beside(out, "_curve.png");
    super::check_out_file(&png, "--out")?;
    // A curve CSV is a small trace: the trace limit bounds the read.
    let text = hclbf::io::read_text_limited(&csv, hclbf::io::MAX_TRACE_BYTES, "learning curve")
        .map_err(|e| {
            anyhow::anyhow!(
                "--redraw reads {}: {e} (train first: the CSV is written beside --out)",
                csv.display()
            )
        })?;
    let curve = curve_from_csv(&text).map_err(|e| anyhow::anyhow!("{}: {e}", csv.display()))?;
    let picture = curve_picture(&curve, CURVE_PICTURE.0, CURVE_PICTURE.1)?;
    write_files(&[(&png, &png_bytes(&picture))])?;
    println!(
        "drew {} from {} ({} evaluations)",
        png.display(),
        csv.display(),
        curve.len()
    );
    Ok(Outcome::Ok)
}
