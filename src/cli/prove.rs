//! `hclbf prove`: exhaustive proof (or refutation) of the filtered loop's safety for every
//! certified state and every nominal command.

use std::path::PathBuf;

use hclbf::filter::{FilterSettings, defaults};
use hclbf::io::{png_bytes, svg_document};
use hclbf::prove::{
    FilterKind, ProveSettings, Report, SolvedPhase, Verdict, check_switches, counterexample_json,
    max_dt, proof_overlay, prove_phases, report_json, solve_phases,
};
use hclbf::render::{PictureOptions, draw_field};
use serde_json::json;

use super::{Outcome, load_problem, write_file};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FilterArg {
    /// The paper's filter (no velocity bound, no sampled-data check).
    Paper,
    /// Barrier on {V ≤ c} with the sampled-data step.
    Barrier,
    /// CLF-CBF quadratic program with the sampled-data step.
    ClfCbf,
}

pub const PROVE_HELP: &str = "\
The scenario's [filter] table is not read yet: the filter settings come from these flags,
defaulting to the filter module's validated defaults.

Exit codes:
  0  proved: every phase and phase change
  1  counterexample, or unknown (boxes undecided at the depth limit)
  2  usage or input error (malformed file, invalid setting, level not below c*)";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// The filter to prove.
    #[arg(long, value_enum, default_value_t = FilterArg::Barrier)]
    filter: FilterArg,
    /// Control period Δt (s).
    #[arg(long, default_value_t = defaults::DT)]
    dt: f64,
    /// Clearance E (world units) the step must keep from unsafe squares.
    #[arg(long, default_value_t = 0.0)]
    margin: f64,
    /// The certified level c (must be ≤ c* − 1e-9 in every phase).
    #[arg(long, default_value_t = defaults::LEVEL)]
    level: f64,
    /// Bound of the nominal command per component (and the clf-cbf velocity bound).
    #[arg(long, default_value_t = defaults::U_MAX)]
    u_max: f64,
    /// Gain kα of the paper's decrease condition.
    #[arg(long, default_value_t = defaults::K_ALPHA)]
    k_alpha: f64,
    /// Gain α of the barrier condition.
    #[arg(long, default_value_t = defaults::ALPHA)]
    alpha: f64,
    /// Splits allowed below each initial (p, u) box.
    #[arg(long, default_value_t = hclbf::prove::MAX_DEPTH)]
    max_depth: u32,
    /// Never take the clearance from the sampled-data check's segment test (interval bounds
    /// only; more boxes may stay undecided).
    #[arg(long)]
    no_check_lemma: bool,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Bisect over Δt for the largest proved control period (starting at --dt).
    #[arg(long)]
    max_dt: bool,
    /// Bisection steps of --max-dt after bracketing.
    #[arg(long, default_value_t = 6)]
    bisect_steps: u32,
    /// Write the counterexample (if any) as JSON here.
    #[arg(long)]
    counterexample: Option<PathBuf>,
    /// Draw the undecided boxes / the counterexample on the field picture (.png or .svg).
    #[arg(long)]
    picture: Option<PathBuf>,
}

fn settings(a: &Args) -> anyhow::Result<ProveSettings> {
    let st = FilterSettings::builder()
        .dt(a.dt)
        .level(a.level)
        .u_max(a.u_max)
        .k_alpha(a.k_alpha)
        .alpha(a.alpha)
        .build()?;
    let kind = match a.filter {
        FilterArg::Paper => FilterKind::Paper,
        FilterArg::Barrier => FilterKind::Barrier,
        FilterArg::ClfCbf => FilterKind::ClfCbf,
    };
    let mut s = ProveSettings::new(kind, st);
    s.clearance = a.margin;
    s.max_depth = a.max_depth;
    s.use_check_lemma = !a.no_check_lemma;
    s.validate()?;
    Ok(s)
}

fn print_text(phases: &[SolvedPhase], r: &Report) {
    println!(
        "verdict: {} ({} filter, dt = {}, c = {}, E = {}, {:.2} s)",
        r.verdict.name(),
        r.settings.filter.name(),
        r.settings.settings.dt(),
        r.settings.settings.level(),
        r.settings.clearance,
        r.seconds
    );
    for pp in &r.phases {
        let ph = &phases[pp.phase];
        let st = &pp.proof.stats;
        println!(
            "  {}: c* = {:.6}; {} boxes, depth {}, {:.2} s; measure vacuous {:.3e}, enclosure {:.3e}, check {:.3e}, lemma {:.3e}, unknown {:.3e} ({} boxes)",
            ph.label(),
            pp.c_star,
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
                cx.out.command,
                cx.out.next,
                cx.violation
                    .describe(r.settings.settings.level(), r.settings.clearance)
            );
        }
        if let Some(b) = pp.proof.unknown.first() {
            println!(
                "    first undecided box: p in {:?}..{:?}, u in {:?}..{:?}",
                b.p.lo, b.p.hi, b.u.lo, b.u.hi
            );
        }
    }
    for sw in &r.switches {
        println!(
            "  phase change {} -> {} at t = {}: {:?}",
            phases[sw.from].label(),
            phases[sw.to].label(),
            sw.t,
            sw.verdict
        );
    }
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    let s = settings(&args)?;
    if let Some(p) = &args.picture {
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !matches!(ext, "png" | "svg") {
            anyhow::bail!(
                "--picture {}: the picture must end in .png or .svg",
                p.display()
            );
        }
    }
    let problem = load_problem(&args.scenario)?;
    let place = args.scenario.display().to_string();
    let phases = solve_phases(&problem)?;
    for ph in &phases {
        hclbf::prove::certified_level(&ph.field, &s.settings, &ph.label())?;
    }
    let switches = check_switches(&phases, &s);
    let report = prove_phases(&phases, &switches, &s)?;
    let best = if args.max_dt {
        let g = problem.grid.upper();
        let o = problem.grid.origin();
        let diag = (g[0] - o[0]).hypot(g[1] - o[1]);
        // Beyond four grid diagonals at full speed longer periods mean nothing new.
        let cap = 4.0 * diag / s.settings.u_max();
        Some(max_dt(&phases, &switches, &s, cap, args.bisect_steps)?)
    } else {
        None
    };
    if let Some(path) = &args.counterexample {
        let cx = report.phases.iter().find_map(|pp| {
            pp.proof
                .counterexample
                .as_ref()
                .map(|cx| counterexample_json(&place, &s, &phases[pp.phase], cx))
        });
        match cx {
            Some(v) => write_file(path, serde_json::to_string_pretty(&v)?.as_bytes())?,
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
            let canvas = draw_field(
                &phases[pp.phase].field,
                &proof_overlay(&pp.proof),
                &PictureOptions::default(),
            );
            let bytes = if path.extension().and_then(|e| e.to_str()) == Some("svg") {
                let caption = format!(
                    "{}: {} ({}), undecided boxes outlined, counterexample marked",
                    problem.scenario.name,
                    report.verdict.name(),
                    phases[pp.phase].label()
                );
                svg_document(&canvas, &caption).into_bytes()
            } else {
                png_bytes(&canvas)
            };
            write_file(path, &bytes)?;
        }
    }
    if args.json {
        let mut v = report_json(&place, &phases, &report);
        if let Some(b) = &best {
            v["max_dt"] = json!({
                "largest_proved": b.largest_proved,
                "smallest_unproved": b.smallest_unproved,
                "cap": b.dt_cap,
                "runs": b.runs.iter().map(|r| json!({"dt": r.dt, "verdict": r.verdict.name(), "seconds": r.seconds})).collect::<Vec<_>>(),
            });
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_text(&phases, &report);
        if let Some(b) = &best {
            for r in &b.runs {
                println!("  dt = {}: {} ({:.2} s)", r.dt, r.verdict.name(), r.seconds);
            }
            match b.largest_proved {
                Some(dt) => println!("largest proved dt: {dt}"),
                None => println!("largest proved dt: none of the tried periods was proved"),
            }
        }
    }
    Ok(if report.verdict == Verdict::Proved {
        Outcome::Ok
    } else {
        Outcome::Problem
    })
}
