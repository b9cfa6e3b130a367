//! The scenario-level closed loop: policy → admittance → filter → `p ← p + ũΔt`, with the
//! compiled schedule's phases switched by time and by goals reached, and every trajectory
//! checked afterwards by the independent [`TrajectoryChecker`].

mod check;
mod counterexample;

pub use check::{TrajectoryChecker, Violation, ViolationKind, distance_to_unsafe};
pub use counterexample::{COUNTEREXAMPLE_FORMAT, Counterexample, CounterexampleError, Expectation};

use serde::Serialize;

use crate::compile::PhaseKey;
use crate::filter::{
    BarrierField, BarrierFilter, ClfCbfFilter, FilterError, FilterOutput, FilterSettings,
    FilterStatus, GridField, PaperFilter, SafetyFilter,
};
use crate::grid::CellKind;
use crate::policy::{
    Admittance, AlongGradient, GoalPolicy, Policy, PolicyError, RandomPolicy, TowardNearestUnsafe,
    unsafe_centres,
};
use crate::problem::{PhaseField, Problem, ProblemError};
use crate::scenario::{FilterKind, Level, PolicyConfig, PolicyKind, loop_defaults};

/// Why a simulation could not run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A phase's field could not be solved.
    #[error(transparent)]
    Problem(Box<ProblemError>),
    /// A filter could not be built for a phase (e.g. its level is not below `c*`).
    #[error("phase {phase} (goal {goal}): {error}")]
    Filter {
        /// Index of the phase.
        phase: usize,
        /// Its goal.
        goal: usize,
        /// The filter's error.
        error: FilterError,
    },
    /// A policy parameter is invalid.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// The start point is not a finite point.
    #[error("start ({0}, {1}) is not a finite point")]
    BadStart(f64, f64),
}

impl From<ProblemError> for SimError {
    fn from(e: ProblemError) -> Self {
        SimError::Problem(Box::new(e))
    }
}

/// Every phase of a problem, solved once.
#[derive(Debug)]
pub struct SolvedPhases {
    /// The phases' fields, one per distinct key.
    pub fields: Vec<PhaseField>,
}

impl SolvedPhases {
    /// Solves every phase of every goal (warm-started in order).
    pub fn solve(problem: &Problem) -> Result<SolvedPhases, ProblemError> {
        let mut fields: Vec<PhaseField> = Vec::new();
        for goal in 0..problem.schedule.spec.goals.len() {
            for phase in problem.schedule.phases(goal) {
                if fields.iter().any(|f| f.key == phase.key) {
                    continue;
                }
                let warm = fields.last().map(|f| &f.field);
                let solved = problem.solve(&phase.key, phase.t0, warm)?;
                fields.push(solved);
            }
        }
        Ok(SolvedPhases { fields })
    }

    /// Index of the field of `key`.
    pub fn index(&self, key: &PhaseKey) -> Option<usize> {
        self.fields.iter().position(|f| f.key == *key)
    }
}

/// Where the nominal command comes from.
pub enum Nominal {
    /// Any policy (goal, random, learned, ...).
    Policy(Box<dyn Policy>),
    /// Full force toward the nearest unsafe cell of the current phase.
    Adversarial {
        /// Force bound.
        f_max: f64,
    },
    /// Full force along ∇V of the current phase.
    AdversarialGradient {
        /// Force bound.
        f_max: f64,
    },
}

impl Nominal {
    /// The nominal source a `[policy]` section describes.
    pub fn from_config(cfg: &PolicyConfig) -> Result<Nominal, PolicyError> {
        Ok(match cfg.kind {
            PolicyKind::Goal => Nominal::Policy(Box::new(
                GoalPolicy::new(cfg.k, cfg.d)?.with_saturation(cfg.f_max)?,
            )),
            PolicyKind::Random => {
                Nominal::Policy(Box::new(RandomPolicy::new(cfg.f_max, cfg.seed)?))
            }
            PolicyKind::Adversarial => Nominal::Adversarial { f_max: cfg.f_max },
            PolicyKind::AdversarialGradient => Nominal::AdversarialGradient { f_max: cfg.f_max },
            PolicyKind::Learned => match &cfg.learned.actor {
                Some(actor) => Nominal::Policy(actor.policy()),
                None => {
                    return Err(PolicyError::ActorNotLoaded(
                        cfg.learned
                            .path
                            .as_ref()
                            .map_or_else(String::new, |p| p.display().to_string()),
                    ));
                }
            },
        })
    }

    /// The name for reports.
    pub fn name(&self) -> String {
        match self {
            Nominal::Policy(p) => p.name().to_string(),
            Nominal::Adversarial { .. } => "adversarial".into(),
            Nominal::AdversarialGradient { .. } => "adversarial-gradient".into(),
        }
    }
}

/// The time by which the specification is decided: the latest interval end.
pub fn horizon(problem: &Problem) -> f64 {
    let spec = &problem.schedule.spec;
    spec.goals
        .iter()
        .map(|g| g.interval[1])
        .chain(spec.constraints.iter().map(|c| c.interval[1]))
        .fold(0.0, f64::max)
}

/// Loop settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimOptions {
    /// Which filter.
    pub filter: FilterKind,
    /// Gains, period, bound.
    pub settings: FilterSettings,
    /// Barrier level.
    pub level: Level,
    /// Admittance of `u = α F`.
    pub admittance: f64,
    /// Number of control steps.
    pub steps: usize,
    /// Stop as soon as every goal is reached.
    pub stop_at_goal: bool,
}

/// One control step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimStep {
    /// Time at the start of the step.
    pub t: f64,
    /// Position at the start of the step.
    pub p: [f64; 2],
    /// Nominal velocity `α F`.
    pub u_nominal: [f64; 2],
    /// Applied velocity.
    pub u: [f64; 2],
    /// V(p) in the current phase's field.
    pub v: f64,
    /// Whether the filter changed the command.
    pub intervened: bool,
    /// Filter status (`accepted`, `projected`, `infeasible: <reason> -> <fallback>`).
    pub status: String,
    /// Current goal index.
    pub goal: usize,
    /// Index of the phase's field in [`SolvedPhases::fields`].
    pub phase: usize,
    /// Halvings of the sampled-data step.
    pub halvings: u32,
}

/// Summary of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimSummary {
    /// Time each goal was reached (`None`: not reached).
    pub goals_reached: Vec<Option<f64>>,
    /// Whether every goal was reached within its interval.
    pub goal_reached: bool,
    /// Steps run.
    pub steps: usize,
    /// Steps where the filter changed the command.
    pub interventions: usize,
    /// Steps with an infeasible status.
    pub infeasible_steps: usize,
    /// Steps whose nominal was NaN or infinite.
    pub nonfinite_nominal: usize,
    /// Smallest distance from a sample point to a square unsafe at its time.
    pub min_distance_to_unsafe: f64,
    /// Unsafe entries found by the independent checker.
    pub violations: usize,
}

/// A finished run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Simulation {
    /// The steps.
    pub steps: Vec<SimStep>,
    /// Position after the last step.
    pub final_point: [f64; 2],
    /// The checker's findings.
    pub violations: Vec<Violation>,
    /// Summary.
    pub summary: SimSummary,
}

fn status_text(out: &FilterOutput) -> String {
    match out.status {
        FilterStatus::Accepted => "accepted".into(),
        FilterStatus::Projected => "projected".into(),
        FilterStatus::Infeasible { reason, fallback } => {
            format!("infeasible: {reason:?} -> {fallback:?}")
        }
    }
}

/// The points the policy may steer to: for each box of the current goal (a disjunction has
/// several), the centroid of the phase's goal cells inside it. The policy is given the one
/// nearest to the current position.
fn goal_points(pf: &PhaseField, regions: &[crate::compile::Region]) -> Vec<[f64; 2]> {
    let g = pf.field.grid();
    let mut out = Vec::new();
    for r in regions {
        let (mut s, mut n) = ([0.0, 0.0], 0.0);
        for (i, k) in pf.field.kinds().iter().enumerate() {
            let c = g.center(i);
            if *k == CellKind::Goal && r.contains(c) {
                s[0] += c[0];
                s[1] += c[1];
                n += 1.0;
            }
        }
        if n > 0.0 {
            out.push([s[0] / n, s[1] / n]);
        }
    }
    out
}

fn nearest_point(points: &[[f64; 2]], p: [f64; 2]) -> [f64; 2] {
    let d2 = |q: &[f64; 2]| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
    points
        .iter()
        .copied()
        .min_by(|a, b| d2(a).total_cmp(&d2(b)))
        .unwrap_or(p)
}

fn build_filter<'f>(
    kind: FilterKind,
    settings: FilterSettings,
    level: Level,
    field: &GridField<'f>,
) -> Result<Option<Box<dyn SafetyFilter<GridField<'f>> + 'f>>, FilterError> {
    let with_level = |s: FilterSettings| -> Result<FilterSettings, FilterError> {
        let c = match level {
            Level::Fixed(c) => c,
            Level::Auto => field.certified_level() - loop_defaults::AUTO_LEVEL_GAP,
        };
        s.to_builder().level(c).build()
    };
    Ok(match kind {
        FilterKind::None => None,
        FilterKind::Paper => Some(Box::new(PaperFilter::new(settings))),
        FilterKind::Barrier => Some(Box::new(BarrierFilter::new(with_level(settings)?, field)?)),
        FilterKind::ClfCbf => Some(Box::new(ClfCbfFilter::new(with_level(settings)?, field)?)),
    })
}

/// Runs the closed loop from `start`.
pub fn simulate(
    problem: &Problem,
    phases: &SolvedPhases,
    opts: &SimOptions,
    nominal: &mut Nominal,
    start: [f64; 2],
) -> Result<Simulation, SimError> {
    if !(start[0].is_finite() && start[1].is_finite()) {
        return Err(SimError::BadStart(start[0], start[1]));
    }
    let admittance = Admittance::new(opts.admittance)?;
    let grid_fields: Vec<GridField> = phases
        .fields
        .iter()
        .map(|f| GridField::new(&f.field))
        .collect();
    let mut filters: Vec<Option<Option<Box<dyn SafetyFilter<GridField> + '_>>>> =
        (0..grid_fields.len()).map(|_| None).collect();
    let mut nearest: Vec<Option<Option<TowardNearestUnsafe>>> =
        (0..grid_fields.len()).map(|_| None).collect();
    let spec = &problem.schedule.spec;
    let dt = opts.settings.dt();
    let mut goals_reached: Vec<Option<f64>> = vec![None; spec.goals.len()];
    let mut goal = 0usize;
    let (mut p, mut v) = (start, [0.0, 0.0]);
    let mut steps = Vec::with_capacity(opts.steps);
    let mut key = problem.schedule.key_at(0.0, goal);
    for k in 0..opts.steps {
        let t = k as f64 * dt;
        let idx = phases
            .index(&key)
            .expect("SolvedPhases holds every key the schedule produces");
        let gf = &grid_fields[idx];
        let pf = &phases.fields[idx];
        let targets = goal_points(pf, &spec.goals[key.goal].regions);
        let target = nearest_point(&targets, p);
        let u_nominal = match nominal {
            Nominal::Policy(pol) => admittance.nominal(pol.as_mut(), p, v, t, target),
            Nominal::Adversarial { f_max } => {
                let adv = nearest[idx].get_or_insert_with(|| {
                    TowardNearestUnsafe::new(unsafe_centres(&pf.field), *f_max).ok()
                });
                match adv {
                    Some(a) => admittance.nominal(a, p, v, t, target),
                    None => [0.0, 0.0],
                }
            }
            Nominal::AdversarialGradient { f_max } => {
                let mut a = AlongGradient::new(gf, *f_max)?;
                admittance.nominal(&mut a, p, v, t, target)
            }
        };
        if filters[idx].is_none() {
            let f = build_filter(opts.filter, opts.settings, opts.level, gf).map_err(|error| {
                SimError::Filter {
                    phase: idx,
                    goal: key.goal,
                    error,
                }
            })?;
            filters[idx] = Some(f);
        }
        let (u, next, intervened, status, halvings) =
            match filters[idx].as_mut().expect("built above") {
                Some(f) => {
                    let out = f.filter(gf, p, u_nominal, t);
                    (
                        out.command,
                        out.next,
                        out.intervened,
                        status_text(&out),
                        out.halvings,
                    )
                }
                None => {
                    let u = u_nominal;
                    let next = [p[0] + u[0] * dt, p[1] + u[1] * dt];
                    (u, next, false, "unfiltered".to_string(), 0)
                }
            };
        steps.push(SimStep {
            t,
            p,
            u_nominal,
            u,
            v: gf.value(p),
            intervened,
            status,
            goal,
            phase: idx,
            halvings,
        });
        p = next;
        v = u;
        let t1 = (k + 1) as f64 * dt;
        // A goal counts when the point is in one of its cells within its interval.
        let [a, b] = spec.goals[goal].interval;
        if goals_reached[goal].is_none()
            && pf.field.kind_at(p) == CellKind::Goal
            && a <= t1
            && t1 <= b
        {
            goals_reached[goal] = Some(t1);
            if goal + 1 < spec.goals.len() {
                goal += 1;
            }
        } else if goals_reached[goal].is_none() && t1 > b && goal + 1 < spec.goals.len() {
            // The deadline passed: the goal is missed (reported), the next one takes over.
            goal += 1;
        }
        key = problem.schedule.key_at(t1, goal);
        if opts.stop_at_goal && goals_reached.iter().all(Option::is_some) {
            break;
        }
    }
    let times: Vec<f64> = (0..=steps.len()).map(|k| k as f64 * dt).collect();
    let mut points: Vec<[f64; 2]> = steps.iter().map(|s| s.p).collect();
    points.push(p);
    let mut checker = TrajectoryChecker::new(&problem.schedule, &problem.grid);
    let violations = checker.check(&times, &points);
    let min_distance_to_unsafe = times
        .iter()
        .zip(&points)
        .map(|(&t, &q)| checker.distance(t, q))
        .fold(f64::INFINITY, f64::min);
    let summary = SimSummary {
        goal_reached: goals_reached.iter().all(Option::is_some),
        goals_reached,
        steps: steps.len(),
        interventions: steps.iter().filter(|s| s.intervened).count(),
        infeasible_steps: steps
            .iter()
            .filter(|s| s.status.starts_with("infeasible"))
            .count(),
        nonfinite_nominal: steps
            .iter()
            .filter(|s| !(s.u_nominal[0].is_finite() && s.u_nominal[1].is_finite()))
            .count(),
        min_distance_to_unsafe,
        violations: violations.len(),
    };
    Ok(Simulation {
        steps,
        final_point: p,
        violations,
        summary,
    })
}
