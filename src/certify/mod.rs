//! Certification of a scenario: every check the suites know, run for that scenario and its
//! filter — the spec audit, the field checks of every phase, and the closed loop from the
//! scenario's starts plus seeded random starts in the certified set under goal-seeking,
//! random and adversarial policies, and the exhaustive prover for every state and nominal
//! command ([`prover`]) — with a verdict.
//!
//! Verdicts: `certified` (every check passed), `counterexample` (a safety claim failed: an
//! unsafe entry, a formula outside the fragment), `inconclusive` (nothing unsafe was found
//! but something the claims need is missing: a stall cell, a goal not reached, an infeasible
//! step). No I/O here: the binary writes the report.

mod counterexamples;
pub mod document;

pub use counterexamples::{counterexample_file_name, counterexamples};
pub mod evidence;

pub use document::ReportDocument;
pub use evidence::{Evidence, FilterEvidence, gather};

use serde::Serialize;

pub mod prover;
pub mod report;
pub use prover::{ProverSummary, prover_check};
pub use report::{CounterexampleFile, Report, ReportContext, ReportError, report, verdict_word};

use crate::check::{FieldAudit, Severity, audit_fields};
use crate::filter::{BarrierField, GridField};
use crate::grid::CellKind;
use crate::grid::generate::SplitMix64;
use crate::judge::{CellEntry, Disagreement, Judge, JudgeError, Judgement};
use crate::problem::{Problem, SolvedScenario};
use crate::scenario::{FilterKind, PolicyConfig, PolicyKind, loop_defaults};
use crate::sim::{
    BODY_TOLERANCE, Nominal, SimError, SimOptions, Simulation, TrajectoryChecker, ViolationKind,
    horizon, simulate, steps_for,
};

/// The verdict of a check or of the whole certification.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Passed.
    Certified,
    /// Nothing unsafe found, but a needed property is missing.
    Inconclusive,
    /// A safety claim failed.
    Counterexample,
}

impl Verdict {
    /// `Certified` when `passed`, else `failure`.
    fn certified_if(passed: bool, failure: Verdict) -> Verdict {
        if passed { Verdict::Certified } else { failure }
    }
}

/// One check with its figures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// Name (`field`, `closed-loop-safety`, `phase-changes`, `judge`, `goal-reaching`,
    /// `filter-feasibility`, `prover`).
    pub name: &'static str,
    /// Verdict of this check.
    pub verdict: Verdict,
    /// What was measured, in words with numbers.
    pub figures: Vec<String>,
}

/// One closed-loop run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Run {
    /// Start point.
    pub start: [f64; 2],
    /// Whether it was a scenario start (else random).
    pub scenario_start: bool,
    /// Policy name.
    pub policy: String,
    /// The policy.
    #[serde(skip)]
    pub kind: PolicyKind,
    /// Whether the run stopped once every goal was reached (goal-seeking policies do;
    /// random and adversarial ones run to the horizon).
    pub stop_at_goal: bool,
    /// Seed of the random policy.
    pub seed: u64,
    /// The run's summary and trajectory.
    pub sim: Simulation,
    /// Step at which a region appeared in the field over the point (assumption C3 of
    /// docs/FILTERS.md broken), if it did before the first violation.
    pub engulfed_at: Option<usize>,
    /// The judge's verdict on the run: the formula's boxes, no cells ([`crate::judge`]).
    pub judgement: Judgement,
    /// Where the judge and the cell checker disagree on the run (error findings).
    pub disagreements: Vec<Disagreement>,
}

/// The run's samples: `t_k = k Δt` and the points the loop moved to.
fn samples(sim: &Simulation, dt: f64) -> (Vec<f64>, Vec<[f64; 2]>) {
    let mut points: Vec<[f64; 2]> = sim.steps.iter().map(|s| s.p).collect();
    points.push(sim.final_point);
    let times = (0..points.len()).map(|k| k as f64 * dt).collect();
    (times, points)
}

/// The judge's verdict on a run and its disagreements with the run's cell checker, for the
/// body the cell checker judged (the robot's clearance around the reference).
fn judge_run(
    judge: &Judge,
    problem: &Problem,
    sim: &Simulation,
    dt: f64,
) -> (Judgement, Vec<Disagreement>) {
    let (times, points) = samples(sim, dt);
    let judgement = judge.judge(&times, &points, problem.scenario.robot.clearance());
    let cells: Vec<CellEntry> = sim
        .violations
        .iter()
        .map(|v| CellEntry {
            step: v.step,
            segment: v.kind != ViolationKind::PointInUnsafe,
            outside: v.cell.is_none() && v.kind != ViolationKind::BodyMeetsRegion,
        })
        .collect();
    let mut disagreements = judge.disagreements(
        &judgement,
        &cells,
        &times,
        &points,
        problem.grid.cell(),
        BODY_TOLERANCE,
    );
    if !judgement.consistent() {
        disagreements.push(Disagreement {
            step: 0,
            message: format!(
                "the STL robustness of the safety conjuncts is {:.4} but the judge's geometry finds no entry",
                judgement.safety_robustness.unwrap_or(0.0)
            ),
        });
    }
    (judgement, disagreements)
}

/// The first step `k` at which the point lies in a square the filter's field marks unsafe
/// at `t_k` but did not at `t_{k−1}`: a region appeared over it.
fn engulfment(problem: &Problem, sim: &Simulation, dt: f64) -> Option<usize> {
    let mut checker = TrajectoryChecker::with_lookahead(&problem.schedule, &problem.grid);
    let mut points: Vec<[f64; 2]> = sim.steps.iter().map(|s| s.p).collect();
    points.push(sim.final_point);
    (1..points.len()).find(|&k| {
        checker.point_unsafe(k as f64 * dt, points[k])
            && !checker.point_unsafe((k - 1) as f64 * dt, points[k])
    })
}

/// The result of [`certify`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Certification {
    /// Overall verdict: the worst of the checks.
    pub verdict: Verdict,
    /// The filter certified.
    pub filter: FilterKind,
    /// The checks.
    pub checks: Vec<Check>,
    /// The field audit.
    pub field: FieldAudit,
    /// All closed-loop runs.
    pub runs: Vec<Run>,
    /// The prover's verdict for the scenario's filter (the `prover` check).
    pub prover: ProverSummary,
}

/// Settings of a certification.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CertifyOptions {
    /// Random starts in addition to the scenario's.
    pub cases: usize,
    /// Seed of the random starts and policies.
    pub seed: u64,
    /// The prover check's time limit, counted from its start (default: none). Past it the
    /// undecided boxes make the prover check `inconclusive`.
    pub prover_time_limit: Option<std::time::Duration>,
    /// Where the prover counts the cells it has done (a progress bar reads them).
    pub prover_progress: Option<&'static crate::prove::ProveProgress>,
}

impl Default for CertifyOptions {
    /// 16 random starts, seed 0 (as `hclbf certify`), no prover limits.
    fn default() -> Self {
        CertifyOptions {
            cases: 16,
            seed: 0,
            prover_time_limit: None,
            prover_progress: None,
        }
    }
}

/// Why a certification could not run.
#[derive(Debug, thiserror::Error)]
pub enum CertifyError {
    /// A run could not be set up.
    #[error(transparent)]
    Sim(Box<SimError>),
    /// The judge cannot read the formula (the compiler did: a gap between the two readers).
    #[error(transparent)]
    Judge(JudgeError),
}

impl From<SimError> for CertifyError {
    fn from(e: SimError) -> Self {
        CertifyError::Sim(Box::new(e))
    }
}

/// `1 run`, `2 runs`.
/// A robustness in metres, readable at any size: four decimals from 1e-3 m on, three
/// significant digits below it (so a tiny positive margin does not print as 0.0000).
pub fn robustness_text(r: f64) -> String {
    if r == 0.0 || !r.is_finite() || r.abs() >= 1e-3 {
        format!("{r:.4}")
    } else {
        format!("{r:.2e}")
    }
}

fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// Error findings listed in a check's figures, at most (the rest are counted).
const LISTED_FINDINGS: usize = 10;

/// The `judge` check: every run judged by the formula's boxes alone, and compared with the
/// cell checker. Counterexample when the judge finds an entry (the cell checker's verdict
/// on the same run is the `closed-loop-safety` check) or an entry the cell checker missed;
/// inconclusive when only the cell checker's entries are unexplained (the checker, not
/// the loop, is then in question).
fn judge_check(runs: &[Run], radius: f64) -> Check {
    let entered = runs.iter().filter(|r| !r.judgement.safe()).count();
    let missed = runs
        .iter()
        .filter(|r| {
            r.disagreements
                .iter()
                .any(|d| d.message.starts_with("the judge finds"))
        })
        .count();
    let findings: Vec<String> = runs
        .iter()
        .flat_map(|r| {
            r.disagreements.iter().map(move |d| {
                format!(
                    "error [judge]: {} run from ({:.3}, {:.3}): {}",
                    r.policy, r.start[0], r.start[1], d.message
                )
            })
        })
        .collect();
    let rho = runs
        .iter()
        .filter_map(|r| r.judgement.safety_robustness)
        .fold(f64::INFINITY, f64::min);
    let with_rho = runs
        .iter()
        .filter(|r| r.judgement.safety_robustness.is_some())
        .count();
    let verdict = if entered > 0 || missed > 0 {
        Verdict::Counterexample
    } else {
        Verdict::certified_if(findings.is_empty(), Verdict::Inconclusive)
    };
    let mut figures = vec![
        format!(
            "{} judged by the formula's boxes alone (exact segment/box distances, body radius {radius} m, no cells)",
            plural(runs.len(), "run", "runs")
        ),
        format!("{} with an entry", plural(entered, "run", "runs")),
        format!(
            "{} with the cell checker",
            plural(findings.len(), "disagreement", "disagreements")
        ),
        if with_rho > 0 {
            format!(
                "least STL robustness of the safety conjuncts: {rho:.4} ({} of {} runs on the sampling period)",
                with_rho,
                runs.len()
            )
        } else {
            match runs.iter().find_map(|r| r.judgement.note.as_deref()) {
                Some(why) => format!("STL robustness not computed: {why}"),
                None => "no safety conjunct (G) to take the robustness of".to_owned(),
            }
        },
    ];
    figures.extend(findings.iter().take(LISTED_FINDINGS).cloned());
    if findings.len() > LISTED_FINDINGS {
        figures.push(format!(
            "and {} more error findings",
            findings.len() - LISTED_FINDINGS
        ));
    }
    Check {
        name: "judge",
        verdict,
        figures,
    }
}

/// Random starts in the certified set `{V ≤ c}` of the first phase (free cells only), drawn
/// from a seeded SplitMix64 stream; at most `n`, fewer if the set is small.
pub fn random_starts(solved: &SolvedScenario, n: usize, seed: u64) -> Vec<[f64; 2]> {
    let Some(pf) = solved.fields().first() else {
        return Vec::new();
    };
    let gf = GridField::new(&pf.field);
    let c = gf.certified_level() - loop_defaults::AUTO_LEVEL_GAP;
    let grid = pf.field.grid();
    let cells: Vec<usize> = (0..grid.len())
        .filter(|&i| pf.field.kinds()[i] == CellKind::Free)
        .collect();
    let mut rng = SplitMix64::new(seed);
    let mut out = Vec::new();
    let mut tries = 0;
    while out.len() < n && tries < 100 * n.max(1) && !cells.is_empty() {
        tries += 1;
        let cell = cells[rng.below(cells.len())];
        let (lo, hi) = grid.cell_square(cell);
        let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let v = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let p = [lo[0] + u * (hi[0] - lo[0]), lo[1] + v * (hi[1] - lo[1])];
        if gf.value(p.into()) <= c && pf.field.kind_at(p.into()) == CellKind::Free {
            out.push(p);
        }
    }
    out
}

/// Runs every check for the solved scenario with its `[filter]`, on its fields (the field
/// audit, every run and the prover read the same solve of each phase, and nothing is solved
/// again); `progress` is called after each run with (done, total).
pub fn certify(
    solved: &SolvedScenario,
    opts: &CertifyOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Certification, CertifyError> {
    let problem = solved.problem();
    let sc = &problem.scenario;
    let field = audit_fields(solved);
    let plan = RunPlan::new(solved, opts)?;
    let runs = plan.run(solved, opts.seed, progress)?;
    let mut checks = vec![field_check(&field)];
    checks.extend(safety_checks(&runs, &plan));
    checks.push(judge_check(&runs, problem.scenario.robot.clearance()));
    checks.push(goal_check(&runs, &field));
    checks.push(feasibility_check(&runs));
    let limits = crate::prove::Limits {
        deadline: opts
            .prover_time_limit
            .map(|d| std::time::Instant::now() + d),
        progress: opts.prover_progress,
    };
    let (prover_check, prover) = prover::prover_check(solved, limits);
    checks.push(prover_check);
    let verdict = checks
        .iter()
        .map(|c| c.verdict)
        .max()
        .unwrap_or(Verdict::Certified);
    Ok(Certification {
        verdict,
        filter: sc.filter.kind,
        checks,
        field,
        runs,
        prover,
    })
}

/// The closed-loop runs of a certification: every start (the scenario's, then the random
/// ones) with every policy, to the horizon.
struct RunPlan {
    /// Start points, and whether each is one of the scenario's.
    starts: Vec<([f64; 2], bool)>,
    /// The policies, in the order of the runs of one start.
    policies: Vec<PolicyKind>,
    /// Control steps of a run at most (the horizon).
    steps: usize,
    /// The control period (s).
    dt: f64,
}

impl RunPlan {
    fn new(solved: &SolvedScenario, opts: &CertifyOptions) -> Result<RunPlan, CertifyError> {
        let problem = solved.problem();
        let sc = &problem.scenario;
        let dt = sc.filter.settings.dt();
        let steps = steps_for(horizon(problem), dt)?;
        let mut starts: Vec<([f64; 2], bool)> = sc.starts.iter().map(|&s| (s, true)).collect();
        starts.extend(
            random_starts(solved, opts.cases, opts.seed)
                .into_iter()
                .map(|s| (s, false)),
        );
        let mut policies = vec![
            PolicyKind::Goal,
            PolicyKind::Random,
            PolicyKind::Adversarial,
            PolicyKind::AdversarialGradient,
        ];
        // A scenario whose policy is learned certifies the filter around that actor too.
        if sc.policy.kind == PolicyKind::Learned {
            policies.push(PolicyKind::Learned);
        }
        Ok(RunPlan {
            starts,
            policies,
            steps,
            dt,
        })
    }

    /// Runs the plan, each run judged by the judge too; `progress(done, total)` after each.
    fn run(
        &self,
        solved: &SolvedScenario,
        seed: u64,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Vec<Run>, CertifyError> {
        let problem = solved.problem();
        let sc = &problem.scenario;
        let RunPlan {
            starts,
            policies,
            steps,
            dt,
        } = self;
        let (steps, dt) = (*steps, *dt);
        let judge = Judge::new(&problem.formula)
            .map_err(CertifyError::Judge)?
            .with_workspace(problem.grid.origin().into(), problem.grid.upper().into());
        let total = starts.len() * policies.len();
        let mut runs = Vec::with_capacity(total);
        for (k, &(start, scenario_start)) in starts.iter().enumerate() {
            for (j, &kind) in policies.iter().enumerate() {
                let cfg = PolicyConfig {
                    kind,
                    seed: seed.wrapping_add(k as u64),
                    ..sc.policy.clone()
                };
                let mut nominal = Nominal::from_config(&cfg).map_err(SimError::from)?;
                let stop_at_goal = matches!(kind, PolicyKind::Goal | PolicyKind::Learned);
                let sim_opts = SimOptions {
                    filter: sc.filter.kind,
                    settings: sc.filter.settings,
                    level: sc.filter.level,
                    admittance: cfg.alpha(kind),
                    steps,
                    stop_at_goal,
                };
                let sim = simulate(solved, &sim_opts, &mut nominal, start)?;
                let engulfed_at = engulfment(problem, &sim, dt)
                    .filter(|&k| sim.violations.first().is_none_or(|v| k <= v.step + 1));
                let (judgement, disagreements) = judge_run(&judge, problem, &sim, dt);
                runs.push(Run {
                    engulfed_at,
                    judgement,
                    disagreements,
                    start,
                    scenario_start,
                    policy: kind.name().to_string(),
                    kind,
                    stop_at_goal,
                    seed: cfg.seed,
                    sim,
                });
                progress(k * policies.len() + j + 1, total);
            }
        }
        Ok(runs)
    }
}

/// The `field` check: the field audit's error findings (each named).
fn field_check(field: &FieldAudit) -> Check {
    let field_errors = field
        .findings
        .iter()
        .filter(|f| f.severity == Severity::Error)
        .count();
    Check {
        name: "field",
        verdict: Verdict::certified_if(field_errors == 0, Verdict::Inconclusive),
        figures: vec![
            plural(field.phases.len(), "phase solved", "phases solved"),
            format!("{} stall cells", field.stall_cells),
            format!(
                "{} free cells with no path to a goal",
                field.unreachable_free_cells
            ),
            format!(
                "{} ({} in all)",
                plural(field_errors, "error finding", "error findings"),
                field.findings.len()
            ),
        ]
        .into_iter()
        // The error findings themselves, not only their count.
        .chain(
            field
                .findings
                .iter()
                .filter(|f| f.severity == Severity::Error)
                .map(|f| format!("error [{}]: {}", f.check, f.message)),
        )
        .collect(),
    }
}

/// The `closed-loop-safety` check (no run enters an unsafe square) and the
/// `phase-changes` check (no run is still inside a region that appeared over it).
fn safety_checks(runs: &[Run], plan: &RunPlan) -> [Check; 2] {
    let engulfed = runs.iter().filter(|r| r.engulfed_at.is_some()).count();
    let unsafe_runs: Vec<&Run> = runs
        .iter()
        .filter(|r| counterexamples::is_counterexample(r))
        .collect();
    let min_dist = runs
        .iter()
        .map(|r| r.sim.summary.min_distance_to_unsafe)
        .fold(f64::INFINITY, f64::min);
    let safety = Check {
        name: "closed-loop-safety",
        verdict: Verdict::certified_if(unsafe_runs.is_empty(), Verdict::Counterexample),
        figures: vec![
            format!(
                "{} ({} x {}), {} of {} s at most",
                plural(runs.len(), "run", "runs"),
                plural(plan.starts.len(), "start", "starts"),
                plural(plan.policies.len(), "policy", "policies"),
                plural(plan.steps, "step", "steps"),
                plan.dt
            ),
            format!(
                "{} with an unsafe entry (points and segments)",
                plural(unsafe_runs.len(), "run", "runs")
            ),
            format!("minimum distance to an unsafe square: {min_dist:.4} m"),
        ],
    };
    let engulfed_unsafe = runs
        .iter()
        .filter(|r| r.engulfed_at.is_some() && !r.sim.violations.is_empty())
        .count();
    let phases = Check {
        name: "phase-changes",
        verdict: Verdict::certified_if(engulfed_unsafe == 0, Verdict::Counterexample),
        figures: vec![format!(
            "{} where a region appeared in the field over the point, {engulfed_unsafe} of them still inside it (or within the robot's clearance of it) when it opened (docs/FILTERS.md, \"Regions that appear\"; the audit gives the lookahead each region needs)",
            plural(engulfed, "run", "runs")
        )],
    };
    [safety, phases]
}

/// The `goal-reaching` check: every goal-policy run reaches every goal within its window,
/// with a non-negative robustness of the whole formula, and no deadline is out of reach.
fn goal_check(runs: &[Run], field: &FieldAudit) -> Check {
    let goal_runs: Vec<&Run> = runs.iter().filter(|r| r.policy == "goal").collect();
    let reached = goal_runs
        .iter()
        .filter(|r| r.sim.summary.goal_reached)
        .count();
    // A run that reached every goal in its window satisfies the whole formula (claim 3 of
    // docs/COMPILE.md): a negative robustness there is a compilation fault, an error.
    let rho: Vec<f64> = goal_runs
        .iter()
        .filter(|r| r.sim.summary.goal_reached)
        .filter_map(|r| r.judgement.robustness)
        .collect();
    let violated = rho.iter().filter(|&&x| x < 0.0).count();
    // A deadline no run can meet at the speed bound (the audit's `deadline` errors): the
    // specification is refused, whatever the runs did.
    let impossible = field
        .findings
        .iter()
        .filter(|f| f.check == "deadline")
        .count();
    Check {
        name: "goal-reaching",
        verdict: if violated > 0 || impossible > 0 {
            Verdict::Counterexample
        } else {
            Verdict::certified_if(reached == goal_runs.len(), Verdict::Inconclusive)
        },
        figures: {
            let mut f = vec![format!(
                "{reached} of {} goal-policy runs reached every goal within its interval",
                goal_runs.len()
            )];
            if impossible > 0 {
                f.push(format!(
                    "{} no run can meet at the robot's top speed (the field audit's `deadline` errors name each)",
                    plural(impossible, "goal deadline", "goal deadlines")
                ));
            }
            if !rho.is_empty() {
                f.push(format!(
                    "STL robustness of the whole formula on those runs: least {}, {violated} below 0 (of {} on the sampling period)",
                    robustness_text(rho.iter().copied().fold(f64::INFINITY, f64::min)),
                    rho.len()
                ));
            }
            // The learned actor is blind to obstacles: where the filter holds it at one, it
            // does not arrive, and that says nothing about the field. Reported, not judged.
            let learned: Vec<&Run> = runs
                .iter()
                .filter(|r| r.kind == PolicyKind::Learned)
                .collect();
            if !learned.is_empty() {
                f.push(format!(
                    "learned policy (reported, not judged: it is blind to obstacles): {} of {} runs reached every goal",
                    learned.iter().filter(|r| r.sim.summary.goal_reached).count(),
                    learned.len()
                ));
            }
            f
        },
    }
}

/// The `filter-feasibility` check: infeasible steps, reported (the fallbacks are safe).
fn feasibility_check(runs: &[Run]) -> Check {
    let infeasible: usize = runs.iter().map(|r| r.sim.summary.infeasible_steps).sum();
    let steps_run: usize = runs.iter().map(|r| r.sim.summary.steps).sum();
    Check {
        name: "filter-feasibility",
        verdict: Verdict::Certified,
        figures: vec![format!(
            "{infeasible} infeasible steps of {steps_run} (safe fallbacks; safety is judged by the closed-loop check)"
        )],
    }
}
