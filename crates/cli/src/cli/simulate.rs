//! `hclbf simulate`: one closed-loop run of a scenario.

use std::path::PathBuf;

use hclbf::Problem;
use hclbf::SolvedScenario;
use hclbf::filter::FilterSettings;
use hclbf::io::{
    FilterRecord, PolicyRecord, TRAJECTORY_FORMAT, TrajectoryFile, TrajectoryStep, text_hash,
};
use hclbf::scenario::{FilterKind, PolicyKind};
use hclbf::sim::{Nominal, SimOptions, Simulation, horizon, simulate, steps_for};
use serde_json::json;

use super::{Outcome, load_problem, write_file};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// The filter (default: the scenario's `[filter] kind`, else `barrier`).
    #[arg(long, value_parser = super::filter_kind_parser())]
    filter: Option<FilterKind>,
    /// The nominal policy (default: the scenario's `[policy] kind`, else `goal`).
    #[arg(long, value_parser = super::policy_kind_parser())]
    policy: Option<PolicyKind>,
    /// The learned actor (`.safetensors` or `.onnx`, relative to the current directory;
    /// default: the scenario's `[policy] path`, else the shipped
    /// `policies/cube_sac.safetensors`). Implies `--policy learned`.
    #[arg(long, value_name = "FILE")]
    policy_path: Option<PathBuf>,
    /// Start point `X,Y` (default: the scenario's first `[[start]]`).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    start: Option<[f64; 2]>,
    /// Number of control steps, at least 1 (default: the specification's horizon / dt).
    #[arg(long, value_parser = super::parse_positive, allow_negative_numbers = true)]
    steps: Option<usize>,
    /// Control period in seconds (default: the scenario's `[filter] dt`).
    #[arg(long, allow_negative_numbers = true)]
    dt: Option<f64>,
    /// Seed of the random policy (default: the scenario's `[policy] seed`).
    #[arg(long, value_parser = super::parse_seed, allow_negative_numbers = true)]
    seed: Option<u64>,
    /// Keep running after every goal is reached.
    #[arg(long)]
    no_stop: bool,
    /// Write the trajectory here (`hclbf-trajectory/1` JSON, written whole or not at all).
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn parse_point(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [x, y] = parts[..] else {
        return Err(format!("`{s}`: give the point as X,Y"));
    };
    let num = |t: &str| {
        t.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("`{t}` is not a finite number"))
    };
    Ok([num(x)?, num(y)?])
}

/// Switches `cfg` to the learned policy and loads its actor: `cli_path` (relative to the
/// current directory) if given, else the scenario's `[policy] path` (relative to the
/// scenario file), else the shipped actor.
pub fn use_learned(
    cfg: &mut hclbf::scenario::PolicyConfig,
    cli_path: Option<&std::path::Path>,
    scenario: &std::path::Path,
) -> anyhow::Result<()> {
    cfg.kind = PolicyKind::Learned;
    let base = match cli_path {
        Some(p) => {
            if hclbf::policy::ActorFormat::from_name(&p.display().to_string()).is_none() {
                anyhow::bail!(
                    "--policy-path {}: give an hclbf actor (`.safetensors`) or an ONNX actor (`.onnx`)",
                    p.display()
                );
            }
            cfg.learned.path = Some(p.to_path_buf());
            cfg.learned.actor = None;
            std::path::PathBuf::new()
        }
        None => scenario
            .parent()
            .map(std::path::Path::to_path_buf)
            .unwrap_or_default(),
    };
    hclbf::io::attach_actor(cfg, &base)?;
    Ok(())
}

/// The filter settings of the scenario with `dt` replaced.
pub fn with_dt(s: &FilterSettings, dt: f64) -> anyhow::Result<FilterSettings> {
    s.to_builder()
        .dt(dt)
        .build()
        .map_err(|e| anyhow::anyhow!("--dt {dt}: {e}"))
}

/// A simulation as a trajectory file.
pub fn trajectory_file(
    problem: &Problem,
    scenario_text: &str,
    filter: FilterRecord,
    policy: PolicyRecord,
    sim: &Simulation,
    dt: f64,
) -> TrajectoryFile {
    let mut steps: Vec<TrajectoryStep> = sim
        .steps
        .iter()
        .map(|s| TrajectoryStep {
            t: s.t,
            p: s.p,
            u_nominal: Some(s.u_nominal),
            u: Some(s.u),
            v: Some(s.v),
            intervened: Some(s.intervened),
            status: Some(s.status.clone()),
            phase: Some(s.phase),
            goal: Some(s.goal),
            ..TrajectoryStep::at(s.t, s.p)
        })
        .collect();
    steps.push(TrajectoryStep::at(
        sim.steps.len() as f64 * dt,
        sim.final_point,
    ));
    TrajectoryFile {
        format: TRAJECTORY_FORMAT.into(),
        scenario: problem.scenario.name.clone(),
        scenario_hash: Some(text_hash(scenario_text)),
        scenario_path: None,
        dt: Some(dt),
        recorder: serde_json::Value::Null,
        filter: Some(filter),
        policy: Some(policy),
        robot: Some(problem.scenario.robot),
        steps,
        summary: json!({ "summary": sim.summary, "violations": sim.violations }),
    }
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    if let Some(out) = &args.out {
        super::check_out_file(out, "--out")?;
    }
    let problem = load_problem(&args.scenario)?;
    let text = hclbf::io::read_scenario_text(&args.scenario)?;
    let sc = &problem.scenario;
    let kind = args.filter.unwrap_or(sc.filter.kind);
    let dt = args.dt.unwrap_or(sc.filter.settings.dt());
    let settings = with_dt(&sc.filter.settings, dt)?;
    let mut pcfg = sc.policy.clone();
    if let (Some(p), Some(path)) = (args.policy, &args.policy_path)
        && p != PolicyKind::Learned
    {
        anyhow::bail!(
            "--policy-path {} is the learned policy's actor, but --policy is `{p}`; drop one",
            path.display()
        );
    }
    if let Some(p) = args.policy {
        pcfg.kind = p;
    }
    if pcfg.kind == PolicyKind::Learned || args.policy_path.is_some() {
        use_learned(&mut pcfg, args.policy_path.as_deref(), &args.scenario)?;
    }
    if let Some(seed) = args.seed {
        pcfg.seed = seed;
    }
    let start = match (args.start, sc.starts.first()) {
        (Some(s), _) => {
            problem.check_start(s, "--start")?;
            s
        }
        (None, Some(s)) => *s,
        (None, None) => anyhow::bail!(
            "{}: the scenario has no [[start]]; pass --start X,Y",
            args.scenario.display()
        ),
    };
    let steps = match args.steps {
        Some(n) => n,
        None => {
            let h = horizon(&problem);
            steps_for(h, dt).map_err(|e| {
                anyhow::anyhow!(
                    "{}: dt = {} s over the specification's horizon of {} s: {e}",
                    args.scenario.display(),
                    super::short(dt),
                    super::short(h)
                )
            })?
        }
    };
    // Solved after the arguments are checked, so a usage error costs no solve.
    let solved = SolvedScenario::solve(problem)?;
    let problem = solved.problem();
    let sc = &problem.scenario;
    let opts = SimOptions {
        filter: kind,
        settings,
        level: sc.filter.level,
        admittance: pcfg.alpha(pcfg.kind),
        steps,
        stop_at_goal: !args.no_stop,
    };
    let mut nominal = Nominal::from_config(&pcfg)?;
    let sim = simulate(&solved, &opts, &mut nominal, start)?;
    let s = &sim.summary;
    println!(
        "scenario:  {} from ({}, {}), filter {}, policy {}, dt {} s",
        sc.name,
        start[0],
        start[1],
        kind.name(),
        nominal.name(),
        dt
    );
    let reached: Vec<String> = s
        .goals_reached
        .iter()
        .enumerate()
        .map(|(k, r)| match r {
            Some(t) => format!("goal {k} at t = {t:.2} s"),
            None => format!("goal {k} not reached"),
        })
        .collect();
    println!("steps:     {} ({})", s.steps, reached.join(", "));
    println!(
        "filter:    {} interventions, {} infeasible steps, {} non-finite nominal commands",
        s.interventions, s.infeasible_steps, s.nonfinite_nominal
    );
    println!(
        "safety:    {} unsafe entries (points and segments); min distance to unsafe {:.4} m",
        s.violations, s.min_distance_to_unsafe
    );
    // Beside the cell checker, the judge: the formula's boxes alone, for the same body (the
    // reference's clearance), by exact distances.
    let judge = hclbf::judge::Judge::new(&problem.formula)?.with_workspace(
        <[f64; 2]>::from(problem.grid.origin()),
        <[f64; 2]>::from(problem.grid.upper()),
    );
    let times: Vec<f64> = (0..=sim.steps.len()).map(|k| k as f64 * dt).collect();
    let mut points: Vec<[f64; 2]> = sim.steps.iter().map(|s| s.p).collect();
    points.push(sim.final_point);
    let judgement = judge.judge(&times, &points, sc.robot.clearance());
    println!("judge:     {}", judgement.describe(&judge));
    for v in sim.violations.iter().take(5) {
        println!(
            "  step {} t = {:.3}: {} from ({:.4}, {:.4}) to ({:.4}, {:.4}), {}",
            v.step,
            v.t,
            v.kind.describe(),
            v.p[0],
            v.p[1],
            v.q[0],
            v.q[1],
            cell_text(&problem.grid, v)
        );
    }
    if let Some(out) = &args.out {
        let file = trajectory_file(
            problem,
            &text,
            FilterRecord::new(kind, &settings, sc.filter.level),
            PolicyRecord::new(&pcfg),
            &sim,
            dt,
        );
        write_file(out, serde_json::to_string(&file)?.as_bytes())?;
        println!("wrote:     {}", out.display());
    }
    Ok(if sim.violations.is_empty() {
        Outcome::Ok
    } else {
        Outcome::Problem
    })
}

/// Where a violation happened, in world coordinates: `cell [x0, x1] x [y0, y1] m`,
/// `outside the workspace`, or for the body the region's constraint and distance.
pub fn cell_text(grid: &hclbf::Grid, v: &hclbf::sim::Violation) -> String {
    if v.kind == hclbf::sim::ViolationKind::BodyMeetsRegion {
        return match (v.region, v.distance) {
            (Some(r), Some(d)) => format!("{d:.4} m from the box of constraint {r}"),
            _ => "within the body's clearance of a region".to_owned(),
        };
    }
    match v.cell {
        Some(c) if c < grid.len() => {
            let (lo, hi) = grid.cell_square(c);
            format!(
                "cell [{:.3}, {:.3}] x [{:.3}, {:.3}] m",
                lo[0], hi[0], lo[1], hi[1]
            )
        }
        _ => "outside the workspace".to_owned(),
    }
}
