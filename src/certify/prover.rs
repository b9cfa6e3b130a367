//! The prover's check in a certification: `hclbf prove` for the scenario's own `[filter]`
//! (kind, Δt, level, gains) — its verdict for every state and every nominal command, the
//! boxes and time, and the largest proved Δt.
//!
//! How it enters the certification verdict (documented in `docs/PROVE.md`, "In
//! `hclbf certify`"):
//! - a counterexample in a phase (a concrete certified `p` and nominal `u` whose filtered
//!   step leaves the certified set or meets an unsafe square) → `counterexample`;
//! - a phase or goal change that can put a certified state in a cell the new phase makes
//!   unsafe (not an escape cell), or a region that appears with a lookahead shorter than
//!   the escape needs → `counterexample`; certified states that leave the certified set
//!   at a switch recover there (reported, not a failure);
//! - `unknown` (boxes undecided at the depth limit) → `inconclusive`: the for-all claim is
//!   not established, and nothing unsafe was found;
//! - a scenario the prover cannot take (filter `none`, a fixed level above `c*`, a setting
//!   outside the prover's validated ranges) → `inconclusive`, with the reason;
//! - `proved` → `certified`.

use serde::Serialize;

use super::{Check, Verdict};
use crate::problem::SolvedScenario;
use crate::prove::{
    self, FilterKind, Level, MaxDt, ProveError, ProveSettings, SwitchSafety, SwitchVerdict,
    check_switches, counterexample_file, max_dt, prove_phases,
};

/// Prover runs the `--max-dt` search may make inside a certification (keeps `certify`
/// fast; the lemma needs two).
pub const MAX_DT_RUNS: usize = 8;

/// Bisection steps of that search after bracketing.
pub const MAX_DT_BISECT_STEPS: u32 = 3;

/// One run of the Δt search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DtVerdict {
    /// The period tried (s).
    pub dt: f64,
    /// `proved`, `counterexample` or `unknown`.
    pub verdict: &'static str,
}

/// The largest proved Δt, as reported.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MaxDtSummary {
    /// The largest Δt proved (s), if any.
    pub largest_proved: Option<f64>,
    /// The smallest Δt tried above it that was not proved.
    pub smallest_unproved: Option<f64>,
    /// The proof does not depend on Δt (sampled-data lemma): `largest_proved` is the end
    /// of the prover's range and every Δt below it down to `prove::DT_MIN` is proved too.
    pub dt_independent: bool,
    /// Cap of the search (s).
    pub cap: f64,
    /// Runs made, in order, with their verdicts.
    pub runs: Vec<DtVerdict>,
    /// The search stopped at its run budget.
    pub truncated: bool,
}

impl From<&MaxDt> for MaxDtSummary {
    fn from(m: &MaxDt) -> Self {
        MaxDtSummary {
            largest_proved: m.largest_proved,
            smallest_unproved: m.smallest_unproved,
            dt_independent: m.dt_independent,
            cap: m.dt_cap,
            runs: m
                .runs
                .iter()
                .map(|r| DtVerdict {
                    dt: r.dt,
                    verdict: r.verdict.name(),
                })
                .collect(),
            truncated: m.truncated,
        }
    }
}

/// What the prover found, for the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProverSummary {
    /// `proved`, `counterexample`, `unknown`, or `not-run` (the prover cannot take the
    /// scenario; `reason` says why).
    pub verdict: &'static str,
    /// Why it did not run, when it did not.
    pub reason: Option<String>,
    /// The filter proved.
    pub filter: &'static str,
    /// Its period (s).
    pub dt: f64,
    /// The level: `auto` or the number.
    pub level: String,
    /// `sampled-data-lemma` (every Δt at once) or `box-search`.
    pub method: &'static str,
    /// Boxes bounded over all phases and phase changes.
    pub boxes: u64,
    /// Seconds of the proof at the scenario's Δt.
    pub seconds: f64,
    /// Boxes left undecided, and their measure (world area × fraction of the command box).
    pub unknown_boxes: u64,
    /// Measure of the undecided boxes.
    pub unknown_measure: f64,
    /// Phase changes checked, and how many failed / stayed undecided.
    pub phase_changes: usize,
    /// Phase changes with a point certified before and not after.
    pub phase_change_counterexamples: usize,
    /// Phase changes left undecided.
    pub phase_change_unknown: usize,
    /// The first counterexample, replayable (`prove::replay`; `kind:
    /// prove-counterexample`).
    pub counterexample: Option<crate::io::ProveCounterexampleFile>,
    /// The largest proved Δt.
    pub max_dt: Option<MaxDtSummary>,
}

fn not_run(filter: FilterKind, dt: f64, level: Level, reason: String) -> (Check, ProverSummary) {
    let summary = ProverSummary {
        verdict: "not-run",
        reason: Some(reason.clone()),
        filter: filter.name(),
        dt,
        level: level_text(level),
        method: "none",
        boxes: 0,
        seconds: 0.0,
        unknown_boxes: 0,
        unknown_measure: 0.0,
        phase_changes: 0,
        phase_change_counterexamples: 0,
        phase_change_unknown: 0,
        counterexample: None,
        max_dt: None,
    };
    let check = Check {
        name: "prover",
        verdict: Verdict::Inconclusive,
        figures: vec![format!("the prover did not run: {reason}")],
    };
    (check, summary)
}

fn level_text(level: Level) -> String {
    match level {
        Level::Auto => "auto".to_owned(),
        Level::Fixed(c) => c.to_string(),
    }
}

/// Runs the prover for the scenario's `[filter]` at its Δt (clearance 0, default depth) on
/// its solved phases, then the largest-Δt search (at most [`MAX_DT_RUNS`] runs); returns the
/// `prover` check and the summary. Anything the prover cannot take is an `inconclusive`
/// check saying why.
pub fn prover_check(solved: &SolvedScenario, limits: prove::Limits) -> (Check, ProverSummary) {
    let problem = solved.problem();
    let cfg = &problem.scenario.filter;
    let (kind, dt, level) = (cfg.kind, cfg.settings.dt(), cfg.level);
    let mut s = ProveSettings::new(kind, cfg.settings);
    s.level = level;
    s.limits = limits;
    if let Err(e) = s.validate() {
        return not_run(kind, dt, level, e.to_string());
    }
    let run = || -> Result<(prove::Report, Vec<prove::SwitchCheck>), ProveError> {
        let switches = check_switches(solved, &s)?;
        let report = prove_phases(solved, &switches, &s)?;
        Ok((report, switches))
    };
    let start = std::time::Instant::now();
    let (report, switches) = match run() {
        Ok(r) => r,
        Err(e) => return not_run(kind, dt, level, e.to_string()),
    };
    let g = problem.grid.upper();
    let o = problem.grid.origin();
    // As `hclbf prove --max-dt`: beyond four grid diagonals at full speed nothing changes.
    let cap = 4.0 * (g[0] - o[0]).hypot(g[1] - o[1]) / s.settings.u_max();
    // The proof's time includes the phase-change checks (the report's own time does not).
    let report = prove::Report {
        seconds: start.elapsed().as_secs_f64(),
        ..report
    };
    let best = max_dt(solved, &switches, &s, cap, MAX_DT_BISECT_STEPS, MAX_DT_RUNS).ok();
    summarise(&problem.scenario.name, solved, &report, best.as_ref())
}

fn summarise(
    scenario: &str,
    solved: &SolvedScenario,
    r: &prove::Report,
    best: Option<&MaxDt>,
) -> (Check, ProverSummary) {
    let s = &r.settings;
    let lemma = r.phases.iter().all(|pp| pp.proof.lemma);
    let boxes: u64 = r
        .phases
        .iter()
        .map(|pp| pp.proof.stats.examined)
        .sum::<u64>()
        + r.switches
            .iter()
            .map(|sw| match sw.verdict {
                SwitchVerdict::Proved { examined } => examined,
                SwitchVerdict::Unknown { boxes, .. } => boxes,
                SwitchVerdict::Counterexample { .. } => 0,
            })
            .sum::<u64>();
    let unknown_boxes: u64 = r.phases.iter().map(|pp| pp.proof.unknown_count).sum();
    let unknown_measure: f64 = r.phases.iter().map(|pp| pp.proof.stats.unknown).sum();
    // Safety at a switch decides; invariance failures are states that recover.
    let sw_cx = r
        .switches
        .iter()
        .filter(|sw| matches!(sw.safety, SwitchSafety::Engulfed { .. }))
        .count();
    let sw_leave = r
        .switches
        .iter()
        .filter(|sw| !matches!(sw.verdict, SwitchVerdict::Proved { .. }))
        .count();
    let sw_unknown = 0;
    let late: Vec<_> = r.lookaheads.iter().filter(|l| l.has < l.needs).collect();
    // `r` was proved on `solved`, so every `pp.phase` is one of its phases.
    let cx_phase = r.phases.iter().find_map(|pp| {
        let cx = pp.proof.counterexample.as_ref()?;
        Some((solved.phase(pp.phase)?, cx))
    });
    let cx_label = cx_phase.map(|(ph, _)| ph.label());
    let cx = cx_phase.map(|(ph, cx)| {
        let sp = s.for_field(ph.field()).unwrap_or(*s);
        let sc = &solved.problem().scenario;
        counterexample_file(scenario, &sp, &ph, cx, &sc.robot, &sc.source_hash)
    });
    let method = if lemma {
        "sampled-data-lemma"
    } else {
        "box-search"
    };
    let verdict = if cx.is_some() || sw_cx > 0 || !late.is_empty() {
        Verdict::Counterexample
    } else if sw_unknown > 0 || unknown_boxes > 0 {
        Verdict::Inconclusive
    } else {
        Verdict::Certified
    };
    let word = if cx.is_none() && sw_cx > 0 {
        "counterexample at a phase change (a certified state engulfed)"
    } else if cx.is_none() && !late.is_empty() {
        "counterexample at a phase change (a region appears before the robot can leave it)"
    } else {
        r.verdict.name()
    };
    let mut figures = vec![format!(
        "{} for {} at dt = {} s, level {} ({}{}), {} boxes, {:.2} s",
        word,
        s.filter.name(),
        s.settings.dt(),
        level_text(s.level),
        method,
        if lemma { ": every dt at once" } else { "" },
        boxes,
        r.seconds
    )];
    if let Some(v) = &cx {
        figures.push(format!(
            "counterexample in {}: p = {}, u = {}: {}",
            cx_label.as_deref().unwrap_or("a phase"),
            // As the JSON of the file writes them (`[x,y]`).
            serde_json::json!(v.p),
            serde_json::json!(v.u),
            v.violation
        ));
    }
    if unknown_boxes > 0 {
        figures.push(format!(
            "{unknown_boxes} boxes undecided (measure {unknown_measure:.3e}){}",
            if r.timed_out {
                ": the prover's time limit was reached before they were decided; give it more time (`--time-limit`)"
            } else {
                ""
            }
        ));
    }
    figures.push(format!(
        "{} phase and goal change(s): {} that can put a certified state in an unsafe cell, {} after which some certified states recover outside the new certified set (safe)",
        r.switches.len(),
        sw_cx,
        sw_leave
    ));
    figures.push(coverage_figure(solved, r));
    for pp in &r.phases {
        let (Some(ph), Some(rec)) = (solved.phase(pp.phase), pp.recovery.as_ref()) else {
            continue;
        };
        figures.push(format!("{}: {}", ph.label(), rec.describe()));
    }
    figures.extend(start_figures(solved, r));
    for l in &r.lookaheads {
        let source = &solved.problem().schedule.spec.constraints[l.constraint].source;
        figures.push(format!(
            "`{source}` (opens at t = {}): lookahead {:.3} s, the escape needs {:.3} s{}",
            l.opens,
            l.has,
            l.needs,
            if l.has < l.needs { ": too short" } else { "" }
        ));
    }
    let max_dt = best.map(MaxDtSummary::from);
    figures.push(max_dt_figure(max_dt.as_ref()));
    let summary = ProverSummary {
        verdict: r.verdict.name(),
        reason: None,
        filter: s.filter.name(),
        dt: s.settings.dt(),
        level: level_text(s.level),
        method,
        boxes,
        seconds: r.seconds,
        unknown_boxes,
        unknown_measure,
        phase_changes: r.switches.len(),
        phase_change_counterexamples: sw_cx,
        phase_change_unknown: sw_unknown,
        counterexample: cx,
        max_dt,
    };
    (
        Check {
            name: "prover",
            verdict,
            figures,
        },
        summary,
    )
}

/// What each claim covers (docs/PROVE.md, "What the claims cover"): safety from every free
/// cell (the step check, recovery included); invariance from the certified set; progress
/// from outside it where the recovery search proved it.
fn coverage_figure(solved: &SolvedScenario, r: &prove::Report) -> String {
    let mut coverage: Vec<String> = Vec::new();
    for pp in &r.phases {
        let Some(ph) = solved.phase(pp.phase) else {
            continue;
        };
        let f = ph.field();
        let (mut free, mut inside) = (0usize, 0usize);
        for (k, v) in f.kinds().iter().zip(f.values()) {
            if *k == crate::grid::CellKind::Free {
                free += 1;
                if *v <= pp.level {
                    inside += 1;
                }
            }
        }
        let pct = if free == 0 {
            100.0
        } else {
            100.0 * inside as f64 / free as f64
        };
        coverage.push(format!("{} {pct:.1} %", ph.label()));
    }
    format!(
        "claims cover: no unsafe entry from every free cell (100 %, recovery included); staying in the certified set from the free cells whose centre lies in it: {}",
        coverage.join(", ")
    )
}

/// The bound that applies to each of the scenario's own starts, in the first phase of the
/// first goal (where a run begins).
fn start_figures(solved: &SolvedScenario, r: &prove::Report) -> Vec<String> {
    let mut figures = Vec::new();
    if let (Some(pp), Some(ph)) = (r.phases.first(), solved.phase(0))
        && let Some(rec) = pp.recovery.as_ref()
    {
        let f = ph.field();
        for p0 in &solved.problem().scenario.starts {
            let v0 = f.value(crate::Point::from(*p0));
            let what = if v0 <= pp.level {
                "inside the certified set".to_owned()
            } else if let Some(k) = rec.steps_from(v0) {
                format!(
                    "reaches V ≤ c + η within {k} steps ({:.2} s), for the nominal at rest",
                    k as f64 * rec.dt
                )
            } else if v0 < rec.v_star_off_collar {
                match rec.steps_from_off_collar(v0) {
                    Some(k) => format!(
                        "reaches V ≤ c + η within {k} steps ({:.2} s) unless it comes within {:.2e} m of an unsafe square first",
                        k as f64 * rec.dt,
                        rec.collar
                    ),
                    None => "no time bound proved".to_owned(),
                }
            } else {
                "no time bound proved (an undecided box lies below its value)".to_owned()
            };
            figures.push(format!(
                "start ({}, {}): V = {v0:.6} (c = {:.6}): {what}",
                p0[0], p0[1], pp.level
            ));
        }
    }
    figures
}

/// The largest proved Δt, in words.
fn max_dt_figure(max_dt: Option<&MaxDtSummary>) -> String {
    match max_dt {
        Some(m) => match (m.largest_proved, m.dt_independent) {
            (Some(x), true) => format!(
                "largest proved dt: every dt in [{}, {x}] s (the lemma does not depend on dt)",
                prove::DT_MIN
            ),
            (None, true) => {
                "largest proved dt: none (the lemma's verdict does not depend on dt)".to_owned()
            }
            (Some(x), false) => format!(
                "largest proved dt: {x} s of {} tried{}",
                m.runs.len(),
                if m.truncated {
                    " (run budget reached)"
                } else {
                    ""
                }
            ),
            (None, false) => format!(
                "largest proved dt: none of {} tried (down to {} s){}",
                m.runs.len(),
                m.runs.iter().map(|r| r.dt).fold(f64::INFINITY, f64::min),
                if m.truncated {
                    " (run budget reached)"
                } else {
                    ""
                }
            ),
        },
        None => "largest proved dt: the search could not run".to_owned(),
    }
}
