//! `hclbf prove`: exhaustive proof (or refutation) of the filtered loop's safety for every
//! certified state and every nominal command.

use std::path::PathBuf;

use hclbf::SolvedScenario;
use hclbf::io::png_bytes;
use hclbf::prove::{
    FilterKind, Level, MaxDt, ProveSettings, Report, Verdict, check_switches, counterexample_json,
    max_dt, proof_overlay, prove_phases, report_json,
};
use hclbf::render::{PictureOptions, figure_png, figure_svg, overlay_figure};
use hclbf::scenario::{FilterConfig, is_fixed_level};
use serde_json::json;

use super::{Outcome, load_problem, remove_if_ours, write_file};

pub const PROVE_HELP: &str = "\
Settings: the scenario's [filter] table (kind, dt, level incl. \"auto\", u_max, k_alpha,
alpha, rho; absent keys take the scenario defaults), each overridden by its flag
(rho has none).
barrier and clf-cbf are proved by the sampled-data lemma (every dt at once, see
docs/PROVE.md); --no-check-lemma runs the box search at the given dt instead.

Exit codes:
  0  proved: every phase and phase change
  1  counterexample, or unknown (boxes undecided at the depth limit)
  2  usage or input error (malformed file, invalid setting, filter none, level not below c*)";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// The filter to prove [default: the scenario's [filter] kind].
    #[arg(long, value_parser = super::filter_kind_parser())]
    filter: Option<FilterKind>,
    /// Control period Δt (s) [default: the scenario's].
    #[arg(long, allow_negative_numbers = true)]
    dt: Option<f64>,
    /// Clearance E (world units) the step must keep from unsafe squares.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    margin: f64,
    /// The certified level c, a number (≤ c* − 1e-9 in every phase) or `auto`
    /// (c* − 1e-6 per phase) [default: the scenario's].
    #[arg(long, allow_hyphen_values = true)]
    level: Option<String>,
    /// Bound of the nominal command per component (and the clf-cbf velocity bound)
    /// [default: the scenario's].
    #[arg(long, allow_negative_numbers = true)]
    u_max: Option<f64>,
    /// Gain kα of the paper's decrease condition [default: the scenario's].
    #[arg(long, allow_negative_numbers = true)]
    k_alpha: Option<f64>,
    /// Gain α of the barrier condition [default: the scenario's].
    #[arg(long, allow_negative_numbers = true)]
    alpha: Option<f64>,
    /// Splits allowed below each initial (p, u) box.
    #[arg(long, default_value_t = hclbf::prove::MAX_DEPTH, value_parser = super::parse_u32, allow_negative_numbers = true)]
    max_depth: u32,
    /// barrier/clf-cbf: do not use the sampled-data lemma; run the box search at this Δt
    /// (interval bounds of the clearance; much slower at long periods).
    #[arg(long)]
    no_check_lemma: bool,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// The largest proved control period: Δt-independent for the lemma, else bracketing
    /// (doubling or halving from --dt) then bisection.
    #[arg(long)]
    max_dt: bool,
    /// Bisection steps of --max-dt after bracketing.
    #[arg(long, default_value_t = 6, value_parser = super::parse_u32, allow_negative_numbers = true)]
    bisect_steps: u32,
    /// Prover runs --max-dt may make in all (bracketing and bisection), at least 1.
    #[arg(long, default_value_t = 40, value_parser = super::parse_positive, allow_negative_numbers = true)]
    max_runs: usize,
    /// Write the counterexample (if any) as JSON here.
    #[arg(long)]
    counterexample: Option<PathBuf>,
    /// Draw the undecided boxes / the counterexample on the field picture (.png or .svg).
    #[arg(long)]
    picture: Option<PathBuf>,
    /// Stop proving after this many seconds (counted from the end of the solve): what is
    /// left is undecided and the verdict `unknown` (exit 1). Default: no limit; the
    /// per-cell box budgets bound the work per cell, not per grid.
    #[arg(long, value_name = "SECONDS", value_parser = super::parse_time_limit, allow_negative_numbers = true)]
    time_limit: Option<std::time::Duration>,
    /// barrier/clf-cbf: the recovery claim's η (progress from outside the certified set into
    /// V ≤ c + η, with a time bound; docs/PROVE.md, "Recovery").
    #[arg(long, value_name = "ETA", default_value_t = hclbf::prove::RECOVERY_ETA, allow_negative_numbers = true)]
    recovery_eta: f64,
    /// barrier/clf-cbf: the recovery claim covers every nominal in [-U, U]² (m/s); 0, the
    /// default, is the nominal at rest (no time bound holds for every nominal).
    #[arg(
        long,
        value_name = "U",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    recovery_nominal: f64,
    /// Skip the recovery search (safety and invariance only).
    #[arg(long)]
    no_recovery: bool,
}

fn parse_level(text: &str) -> anyhow::Result<Level> {
    if text.trim() == "auto" {
        return Ok(Level::Auto);
    }
    text.trim()
        .parse::<f64>()
        .ok()
        .filter(|&c| is_fixed_level(c))
        .map(Level::Fixed)
        .ok_or_else(|| {
            anyhow::anyhow!(
                "--level {}: expected a number in (0, 1), at least {:e}, or `auto` (at or below 0 \
                 the certified set {{V <= c}} is empty or the goal alone, and a proof about it \
                 vacuous; below {:e} the proof's work grows without bound)",
                super::shorten(text.trim()),
                hclbf::scenario::MIN_LEVEL,
                hclbf::scenario::MIN_LEVEL
            )
        })
}

/// The scenario's `[filter]`, each key overridden by its flag when given.
fn settings(a: &Args, cfg: &FilterConfig) -> anyhow::Result<ProveSettings> {
    let kind = a.filter.unwrap_or(cfg.kind);
    let level = match &a.level {
        Some(t) => parse_level(t)?,
        None => cfg.level,
    };
    let mut b = cfg.settings.to_builder();
    if let Some(x) = a.dt {
        b = b.dt(x);
    }
    if let Some(x) = a.u_max {
        b = b.u_max(x);
    }
    if let Some(x) = a.k_alpha {
        b = b.k_alpha(x);
    }
    if let Some(x) = a.alpha {
        b = b.alpha(x);
    }
    if let Level::Fixed(c) = level {
        b = b.level(c);
    }
    let mut s = ProveSettings::new(kind, b.build()?);
    s.level = level;
    s.clearance = a.margin;
    s.max_depth = a.max_depth;
    s.use_check_lemma = !a.no_check_lemma;
    s.recovery = (!a.no_recovery).then_some(hclbf::prove::RecoverySettings {
        eta: a.recovery_eta,
        nominal: a.recovery_nominal,
    });
    s.validate()?;
    Ok(s)
}

fn level_text(s: &ProveSettings) -> String {
    match s.level {
        Level::Auto => "auto (c* - 1e-6 per phase)".to_owned(),
        Level::Fixed(c) => super::short(c),
    }
}

/// Lines of the `--max-dt` result, saying exactly what was proved.
pub fn max_dt_lines(b: &MaxDt) -> Vec<String> {
    let mut out: Vec<String> = b
        .runs
        .iter()
        .map(|r| format!("  dt = {}: {} ({:.2} s)", r.dt, r.verdict.name(), r.seconds))
        .collect();
    out.push(match (b.largest_proved, b.dt_independent) {
        (Some(dt), true) => format!(
            "largest proved dt: every dt in [{}, {dt}] s (the prover's range): the sampled-data lemma does not depend on dt",
            hclbf::prove::DT_MIN
        ),
        (None, true) => "largest proved dt: none — the lemma's verdict does not depend on dt".to_owned(),
        (Some(dt), false) => format!(
            "largest proved dt: {dt} s (of the tried periods; first unproved above it: {})",
            b.smallest_unproved
                .map_or(format!("none up to the cap {} s", b.dt_cap), |x| format!("{x} s"))
        ),
        (None, false) => "largest proved dt: none of the tried periods was proved".to_owned(),
    });
    if b.truncated {
        out.push("  (the search stopped at its run budget, --max-runs)".to_owned());
    }
    out
}

fn print_text(solved: &SolvedScenario, r: &Report) {
    let phases: Vec<_> = solved.phases().collect();
    println!(
        "verdict: {} ({} filter, dt = {}, c = {}, E = {}, {:.2} s)",
        r.verdict.name(),
        r.settings.filter.name(),
        r.settings.settings.dt(),
        level_text(&r.settings),
        r.settings.clearance,
        r.seconds
    );
    if r.timed_out {
        println!(
            "  the time limit (--time-limit) was reached: the undecided boxes below were left by it, not by the depth limit; give more time to decide them"
        );
    }
    for pp in &r.phases {
        let ph = &phases[pp.phase];
        let st = &pp.proof.stats;
        println!(
            "  {}: c* = {:.6}, c = {:.9}; {}: {} boxes, depth {}, {:.2} s; measure vacuous {:.3e}, enclosure {:.3e}, check {:.3e}, lemma {:.3e}, unknown {:.3e} ({} boxes)",
            ph.label(),
            pp.c_star,
            pp.level,
            if pp.proof.lemma {
                "sampled-data lemma (every dt)"
            } else {
                "box search"
            },
            st.examined,
            st.max_depth,
            pp.proof.seconds,
            st.vacuous,
            st.proved_by_enclosure,
            st.proved_by_check,
            st.proved_by_lemma,
            st.unknown,
            pp.proof.unknown_count
        );
        if let Some(cx) = &pp.proof.counterexample {
            println!(
                "    counterexample: p = {:?}, u = {:?} → command {:?}, next {:?}: {}",
                cx.p,
                cx.u,
                <[f64; 2]>::from(cx.out.command),
                <[f64; 2]>::from(cx.out.next),
                cx.violation.describe(pp.level, r.settings.clearance)
            );
        }
        if let Some(rec) = &pp.recovery {
            println!("    {}", rec.describe());
        }
        if let Some(b) = pp.proof.unknown.first() {
            println!(
                "    first undecided box: p in {:?}..{:?}, u in {:?}..{:?}",
                b.p.lo, b.p.hi, b.u.lo, b.u.hi
            );
        }
    }
    for sw in &r.switches {
        let when = match sw.cause {
            hclbf::prove::SwitchCause::Time => format!(
                "phase change {} -> {} at t = {}",
                phases[sw.from].label(),
                phases[sw.to].label(),
                sw.t
            ),
            hclbf::prove::SwitchCause::Goal => format!(
                "goal change {} -> {} (the goal reached at any time of the stretch)",
                phases[sw.from].label(),
                phases[sw.to].label()
            ),
        };
        println!(
            "  {when}: {}; {}",
            switch_safety_text(&sw.safety),
            switch_invariance_text(&sw.verdict),
        );
    }
    let schedule = &solved.problem().schedule;
    for l in &r.lookaheads {
        println!(
            "  region `{}` (opens at t = {}): lookahead {:.3} s, the escape needs {:.3} s{}",
            schedule.spec.constraints[l.constraint].source,
            l.opens,
            l.has,
            l.needs,
            if l.has < l.needs {
                ": TOO SHORT, a state it covers can still be inside when it opens (raise `spec.lookahead`)"
            } else {
                ""
            }
        );
    }
}

/// The safety claim of a switch, in words.
pub fn switch_safety_text(s: &hclbf::prove::SwitchSafety) -> String {
    match *s {
        hclbf::prove::SwitchSafety::Safe {
            new_unsafe,
            escaped,
        } => format!(
            "safe ({new_unsafe} cells become unsafe, {escaped} of them of appearing regions, escaped)"
        ),
        hclbf::prove::SwitchSafety::Engulfed { p, v_from, .. } => format!(
            "UNSAFE: the certified point ({:.4}, {:.4}) (V = {v_from:.6} before) is in a cell the new phase makes unsafe, with no escape",
            p[0], p[1]
        ),
    }
}

/// The invariance claim of a switch, in words.
pub fn switch_invariance_text(v: &hclbf::prove::SwitchVerdict) -> String {
    match *v {
        hclbf::prove::SwitchVerdict::Proved { examined } => {
            format!("the certified set stays certified ({examined} boxes)")
        }
        hclbf::prove::SwitchVerdict::Counterexample { p, v_from, v_to } => format!(
            "certified points leave the certified set, e.g. ({:.4}, {:.4}): V {v_from:.6} before, {v_to:.6} after (they recover; safe)",
            p[0], p[1]
        ),
        hclbf::prove::SwitchVerdict::Unknown { boxes, .. } => {
            format!("invariance undecided in {boxes} boxes")
        }
    }
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    if let Some(p) = &args.picture {
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !matches!(ext, "png" | "svg") {
            anyhow::bail!(
                "--picture {}: the picture must end in .png or .svg",
                p.display()
            );
        }
    }
    for (path, flag) in [
        (&args.counterexample, "--counterexample"),
        (&args.picture, "--picture"),
    ] {
        if let Some(p) = path {
            super::check_out_file(p, flag)?;
        }
    }
    let problem = load_problem(&args.scenario)?;
    let s = settings(&args, &problem.scenario.filter)?;
    let place = args.scenario.display().to_string();
    let solved = SolvedScenario::solve(problem)?;
    let problem = solved.problem();
    let phases: Vec<_> = solved.phases().collect();
    for ph in &phases {
        let sp = s.for_field(ph.field())?;
        hclbf::prove::certified_level(ph.field(), &sp.settings, &ph.label())?;
    }
    // The deadline and the progress bar start with the proof.
    let s = ProveSettings {
        limits: super::prover_limits(args.time_limit),
        ..s
    };
    let bar = super::ProverBar::start();
    let switches = check_switches(&solved, &s)?;
    let report = prove_phases(&solved, &switches, &s)?;
    let best = if args.max_dt {
        let g = problem.grid.upper();
        let o = problem.grid.origin();
        let diag = (g[0] - o[0]).hypot(g[1] - o[1]);
        // Beyond four grid diagonals at full speed longer periods mean nothing new.
        let cap = 4.0 * diag / s.settings.u_max();
        Some(max_dt(
            &solved,
            &switches,
            &s,
            cap,
            args.bisect_steps,
            args.max_runs,
        )?)
    } else {
        None
    };
    drop(bar);
    if let Some(path) = &args.counterexample {
        let cx = report.phases.iter().find_map(|pp| {
            pp.proof.counterexample.as_ref().map(|cx| {
                let sp = s.for_field(phases[pp.phase].field()).unwrap_or(s);
                counterexample_json(
                    &place,
                    &sp,
                    &phases[pp.phase],
                    cx,
                    &solved.problem().scenario.robot,
                    &solved.problem().scenario.source_hash,
                )
            })
        });
        match cx {
            Some(v) => write_file(path, serde_json::to_string_pretty(&v)?.as_bytes())?,
            // An earlier run's counterexample there would contradict this verdict.
            None if remove_if_ours(path, "kind", hclbf::io::PROVE_COUNTEREXAMPLE_KIND)? => {
                eprintln!(
                    "no counterexample: {} not written (an earlier run's file there was removed)",
                    path.display()
                );
            }
            None => eprintln!("no counterexample: {} not written", path.display()),
        }
    }
    if let Some(path) = &args.picture {
        // The phase with a counterexample or undecided boxes, else the first.
        let pp = report
            .phases
            .iter()
            .find(|pp| pp.proof.counterexample.is_some() || pp.proof.unknown_count > 0)
            .or(report.phases.first());
        if let Some(pp) = pp {
            let title = format!(
                "{}: {} ({}), undecided boxes outlined, counterexample marked",
                problem.scenario.name,
                report.verdict.name(),
                phases[pp.phase].label()
            );
            let figure = overlay_figure(
                phases[pp.phase].field(),
                &proof_overlay(&pp.proof),
                &title,
                "undecided box or counterexample step",
            );
            let opts = PictureOptions::default();
            let bytes = if path.extension().and_then(|e| e.to_str()) == Some("svg") {
                figure_svg(&figure, &opts)?.0.into_bytes()
            } else {
                png_bytes(&figure_png(&figure, &opts)?.0)
            };
            write_file(path, &bytes)?;
        }
    }
    if args.json {
        let mut v = report_json(&place, &solved, &report);
        if let Some(b) = &best {
            v["max_dt"] = json!({
                "largest_proved": b.largest_proved,
                "smallest_unproved": b.smallest_unproved,
                "cap": b.dt_cap,
                "dt_independent": b.dt_independent,
                "truncated": b.truncated,
                "runs": b.runs.iter().map(|r| json!({"dt": r.dt, "verdict": r.verdict.name(), "seconds": r.seconds})).collect::<Vec<_>>(),
            });
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_text(&solved, &report);
        if let Some(b) = &best {
            for line in max_dt_lines(b) {
                println!("{line}");
            }
        }
    }
    Ok(if report.verdict == Verdict::Proved {
        Outcome::Ok
    } else {
        Outcome::Problem
    })
}
