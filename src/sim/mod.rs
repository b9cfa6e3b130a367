//! The scenario-level closed loop: policy → admittance → filter → `p ← p + ũΔt`, with the
//! compiled schedule's phases switched by time and by goals reached, and every trajectory
//! checked afterwards by the independent [`TrajectoryChecker`].

mod check;
mod counterexample;
mod escape;
mod field_loop;
mod replay;

pub use check::{BODY_TOLERANCE, TrajectoryChecker, Violation, ViolationKind, distance_to_unsafe};
pub use counterexample::{COUNTEREXAMPLE_FORMAT, Counterexample, CounterexampleError, Expectation};
pub use escape::{Lookahead, MAX_ESCAPE_STEPS, lookaheads};
pub use field_loop::{FieldLoopStep, run_field_loop};
pub use replay::{
    COMMAND_TOLERANCE, CommandCheck, EpisodeReport, Excess, LoopCheck, ReplayError, RobotCheck,
    Strictness, Tracking, UNIFORM_SPACING, command_matches, replay,
};

use std::borrow::BorrowMut;

use serde::Serialize;

use crate::compile::{PhaseKey, Progress};
use crate::filter::{
    BarrierField, FilterError, FilterOutput, FilterSettings, FilterStatus, GridField,
};
use crate::grid::CellKind;
use crate::policy::{
    Admittance, AlongGradient, GoalPolicy, Policy, PolicyError, RandomPolicy, TowardNearestUnsafe,
    unsafe_centres,
};
use crate::problem::{PhaseField, Problem, SolvedScenario};
use crate::scenario::{FilterKind, Level, PolicyConfig, PolicyKind};

/// Why a simulation could not run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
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
    #[error(
        "the policy is `external`: its nominal command comes from your loop at every step \
         (`ClosedLoop::step_external`, the Python bindings' `step(p, t, nominal=u)`); \
         nothing here can run it, so `hclbf simulate` and `hclbf certify` need another \
         `[policy] kind` (goal, adversarial, adversarial-gradient, random, learned)"
    )]
    /// The loop was asked for the policy's nominal, but the policy is external.
    ExternalNominal,
    /// The run would take more than [`MAX_STEPS`] control steps (a horizon far beyond
    /// the period, or a step count asked for): use a larger `dt` or fewer steps.
    #[error(
        "the run would take {} control steps, more than the limit of {MAX_STEPS}: \
         use a larger dt (`[filter] dt`, `--dt`), a shorter specification horizon, or \
         fewer `--steps`",
        steps_text(*steps)
    )]
    TooManySteps {
        /// The steps asked for (`horizon / dt` rounded up, or the given count).
        steps: f64,
    },
}

/// A step count in a message: `1.2e7`, or "more than 1e308" when the ratio overflowed
/// (`dt = 5e-324`), never `inf`.
fn steps_text(steps: f64) -> String {
    if steps.is_finite() {
        crate::scenario::short_number(steps)
    } else {
        "more than 1e308 (the horizon over dt overflows)".to_owned()
    }
}

/// Most control steps one run may take: 10⁶ steps hold ~110 MB of records and run in
/// seconds; a 120 s task at a 1 kHz control rate is 1.2·10⁵.
pub const MAX_STEPS: usize = 1_000_000;

/// Control steps that cover `horizon` seconds at period `dt` (at least one), or
/// [`SimError::TooManySteps`] beyond [`MAX_STEPS`] (also for a non-finite ratio).
pub fn steps_for(horizon: f64, dt: f64) -> Result<usize, SimError> {
    let steps = (horizon / dt).ceil();
    if steps.is_nan() || steps > MAX_STEPS as f64 {
        return Err(SimError::TooManySteps { steps });
    }
    Ok(steps.max(1.0) as usize)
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
    /// The caller's own policy: the nominal is given at every step
    /// ([`ClosedLoop::step_external`]); [`ClosedLoop::step`] refuses it.
    External,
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
            PolicyKind::External => Nominal::External,
        })
    }

    /// The name for reports.
    pub fn name(&self) -> String {
        match self {
            Nominal::Policy(p) => p.name().to_string(),
            Nominal::Adversarial { .. } => "adversarial".into(),
            Nominal::AdversarialGradient { .. } => "adversarial-gradient".into(),
            Nominal::External => "external".into(),
        }
    }
}

/// The time each goal was reached along a recorded run `(t_k, p_k)` (the positions the
/// filter ran on), advanced as the closed loop advances it: the sample `p_{k+1}` is judged
/// against the goal cells of the field of the phase of `t_k` for the current goal. For a
/// replay's checker ([`TrajectoryChecker::with_goal_times`]: an until's constraints are
/// released at their goal).
pub fn goal_times(solved: &SolvedScenario, times: &[f64], points: &[[f64; 2]]) -> Vec<Option<f64>> {
    let problem = solved.problem();
    let spec = &problem.schedule.spec;
    let mut progress = Progress::new(spec).with_trigger_margin(problem.scenario.robot.tracking);
    for k in 0..times.len().min(points.len()).saturating_sub(1) {
        let key = problem.schedule.key_at(times[k], progress.goal());
        let Some(idx) = solved.index(&key) else {
            break;
        };
        let in_goal = solved.fields()[idx].field.kind_at(points[k + 1].into()) == CellKind::Goal;
        progress.observe(spec, times[k + 1], points[k + 1].into(), in_goal);
    }
    progress.reached().to_vec()
}

/// The time by which the specification is decided: the latest interval end.
pub fn horizon(problem: &Problem) -> f64 {
    problem.schedule.spec.horizon()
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

impl SimOptions {
    /// Settings for a [`ClosedLoop`] driven one step at a time by its caller (a replay, a
    /// robot, the Python bindings): no step count, no stop at the goal, which only
    /// [`simulate`] reads.
    pub fn stepper(
        filter: FilterKind,
        settings: FilterSettings,
        level: Level,
        admittance: f64,
    ) -> SimOptions {
        SimOptions {
            filter,
            settings,
            level,
            admittance,
            steps: 0,
            stop_at_goal: false,
        }
    }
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
    /// Index of the phase's field in [`SolvedScenario::fields`].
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

/// The escape command before the filter: `speed` straight toward the nearest of `exits`
/// (0 at an exit or with none).
pub(crate) fn straight_escape(exits: &[[f64; 2]], p: [f64; 2], speed: f64) -> [f64; 2] {
    let d = nearest_point(exits, p);
    let (dx, dy) = (d[0] - p[0], d[1] - p[1]);
    let n = dx.hypot(dy);
    if n > 0.0 && n.is_finite() {
        [speed * (dx / n), speed * (dy / n)]
    } else {
        [0.0, 0.0]
    }
}

/// A filter for any [`GridField`], whatever the lifetime of the field it reads (the
/// filters keep no reference to the field, so the closed loop can cache them per phase).
type LoopFilter = crate::filter::LoopFilter;

/// The filter of `kind` for `field` (`None` unfiltered); a filter that uses a barrier level
/// gets `level` for this field (automatic: `c*` of this phase minus the gap).
fn build_filter(
    kind: FilterKind,
    settings: FilterSettings,
    level: Level,
    field: &GridField<'_>,
) -> Result<Option<LoopFilter>, FilterError> {
    let settings = if kind.uses_level() {
        settings
            .to_builder()
            .level(level.for_certified_level(field.certified_level()))
            .build()?
    } else {
        settings
    };
    kind.build(settings, field)
}

/// The filter's answer for one `(p, u)`, as the loop records it.
#[derive(Clone, Debug, PartialEq)]
pub struct Filtered {
    /// The velocity to apply.
    pub command: [f64; 2],
    /// The successor the filter checked (`p + u Δt` when unfiltered).
    pub next: [f64; 2],
    /// Whether the filter changed the command.
    pub intervened: bool,
    /// Status text (`accepted`, `projected`, `infeasible: ...`, `unfiltered`).
    pub status: String,
    /// Halvings of the sampled-data step.
    pub halvings: u32,
    /// The command exceeded the robot's speed bound and was scaled onto it.
    pub saturated: bool,
}

/// What one step of the [`ClosedLoop`] decided.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopStep {
    /// The record of the step (time, position, nominal and applied velocity, V, status,
    /// goal, phase).
    pub step: SimStep,
    /// The successor the filter checked (`p + u Δt` when unfiltered): where to go next.
    pub next: [f64; 2],
    /// The point the policy steered to (the nearest goal point of the current goal).
    pub target: [f64; 2],
    /// The command exceeded the robot's speed bound and was scaled onto it.
    pub saturated: bool,
}

/// The closed loop one control step at a time: phase switching by time and by goals
/// reached, policy → admittance → filter. [`simulate`] is this loop integrated on the
/// filter's checked successor; a robot (or the Python bindings) feeds it measured positions
/// instead.
///
/// Goal bookkeeping happens when a position is *observed*: [`ClosedLoop::step`] first
/// observes its `p` at `t` (unless [`ClosedLoop::observe`] already did at that time), using
/// the field of the phase of the previous step, exactly as `simulate` checks the successor
/// of each step.
pub struct ClosedLoop<'a, N: BorrowMut<Nominal>> {
    problem: &'a Problem,
    solved: &'a SolvedScenario,
    opts: SimOptions,
    nominal: N,
    admittance: Admittance,
    grid_fields: Vec<GridField<'a>>,
    filters: Vec<Option<Option<LoopFilter>>>,
    /// Per phase, the escape field of its appearing regions and the filter on it.
    escape_fields: Vec<Option<GridField<'a>>>,
    escape_filters: Vec<Option<Option<LoopFilter>>>,
    escape_on: bool,
    nearest: Vec<Option<Option<TowardNearestUnsafe>>>,
    /// The goal points of each phase (its field and its goal's boxes fix them), computed
    /// when the loop first enters the phase: a pass over every cell, too slow per step.
    targets: Vec<Option<Vec<[f64; 2]>>>,
    /// The phase automaton's state: the current goal, the goals reached.
    progress: Progress,
    key: PhaseKey,
    /// `solved.index(&key)`, kept with it: the key changes only at a cut of the schedule or
    /// a goal change, and looking it up is not free at every step.
    idx: usize,
    /// The phase of the last step whose successor has not been observed yet.
    pending: Option<usize>,
    /// Time of the last observation.
    observed_at: Option<f64>,
    last_command: [f64; 2],
}

impl<'a, N: BorrowMut<Nominal>> ClosedLoop<'a, N> {
    /// A loop at its first goal and the phase of `t = 0`.
    pub fn new(
        solved: &'a SolvedScenario,
        opts: &SimOptions,
        nominal: N,
    ) -> Result<Self, SimError> {
        let problem = solved.problem();
        let admittance = Admittance::new(opts.admittance)?;
        let grid_fields: Vec<GridField> = solved
            .fields()
            .iter()
            .map(|f| GridField::new(&f.field))
            .collect();
        let n = grid_fields.len();
        let escape_fields = (0..n)
            .map(|i| solved.escape_field(i).map(GridField::new))
            .collect();
        let first_key = problem.schedule.key_at(0.0, 0);
        Ok(ClosedLoop {
            problem,
            solved,
            opts: *opts,
            nominal,
            admittance,
            grid_fields,
            filters: (0..n).map(|_| None).collect(),
            escape_fields,
            escape_filters: (0..n).map(|_| None).collect(),
            // The ideal point is the loop of files recorded before robot models and the
            // escape existed; their replays run it as it was.
            escape_on: problem.scenario.robot != crate::scenario::RobotModel::IDEAL_POINT,
            nearest: (0..n).map(|_| None).collect(),
            targets: vec![None; n],
            progress: Progress::new(&problem.schedule.spec)
                .with_trigger_margin(problem.scenario.robot.tracking),
            key: first_key.clone(),
            idx: solved
                .index(&first_key)
                .expect("a SolvedScenario holds every key the schedule produces"),
            pending: None,
            observed_at: None,
            last_command: [0.0, 0.0],
        })
    }

    /// Back to the first goal and the phase of `t = 0` (cached filters are kept: they are
    /// stateless apart from their counters; so are the goal points of each phase).
    pub fn reset(&mut self) {
        self.progress = Progress::new(&self.problem.schedule.spec)
            .with_trigger_margin(self.problem.scenario.robot.tracking);
        self.set_key(self.problem.schedule.key_at(0.0, 0));
        self.pending = None;
        self.observed_at = None;
        self.last_command = [0.0, 0.0];
    }

    /// The loop settings.
    pub fn options(&self) -> &SimOptions {
        &self.opts
    }

    /// The nominal source.
    pub fn nominal(&self) -> &Nominal {
        self.nominal.borrow()
    }

    /// Time each goal was reached so far.
    pub fn goals_reached(&self) -> &[Option<f64>] {
        self.progress.reached()
    }

    /// Whether every goal has been reached.
    pub fn done(&self) -> bool {
        self.progress.done()
    }

    /// The current goal index.
    pub fn goal(&self) -> usize {
        self.progress.goal()
    }

    /// The velocity applied at the last step (zero before the first).
    pub fn last_command(&self) -> [f64; 2] {
        self.last_command
    }

    /// Records the position `p` at time `t`: the automaton ([`Progress`]) counts a visit
    /// when `p` is in one of the current goal's cells (of the field of the phase of the
    /// previous step) within its window (for a later step of a sequence, counted from the
    /// time the step before it was reached; for a patrol, after its last visit); a goal
    /// whose window passed is missed (reported) and the next one takes over. Then the phase
    /// of `t` becomes current.
    pub fn observe(&mut self, p: [f64; 2], t: f64) {
        let spec = &self.problem.schedule.spec;
        if let Some(idx) = self.pending.take() {
            let in_goal = self.solved.fields()[idx].field.kind_at(p.into()) == CellKind::Goal;
            self.progress.observe(spec, t, p.into(), in_goal);
        }
        self.set_key(self.problem.schedule.key_at(t, self.progress.goal()));
        self.observed_at = Some(t);
    }

    fn set_key(&mut self, key: PhaseKey) {
        if key != self.key {
            self.idx = self
                .solved
                .index(&key)
                .expect("a SolvedScenario holds every key the schedule produces");
            self.key = key;
        }
    }

    /// Index of the field of the phase active at `t` for the current goal.
    pub fn phase_at(&self, t: f64) -> usize {
        let key = self.problem.schedule.key_at(t, self.progress.goal());
        self.solved
            .index(&key)
            .expect("a SolvedScenario holds every key the schedule produces")
    }

    /// The field of phase `idx` as the filters read it.
    pub fn grid_field(&self, idx: usize) -> &GridField<'a> {
        &self.grid_fields[idx]
    }

    fn filter_of(&mut self, idx: usize) -> Result<(), SimError> {
        if self.filters[idx].is_none() {
            let f = build_filter(
                self.opts.filter,
                self.opts.settings,
                self.opts.level,
                &self.grid_fields[idx],
            )
            .map_err(|error| SimError::Filter {
                phase: idx,
                goal: self.solved.fields()[idx].key.goal,
                error,
            })?;
            self.filters[idx] = Some(f);
        }
        Ok(())
    }

    /// Builds the filter of every phase now, so a level that some phase cannot certify is
    /// reported before the first step (the loop itself builds them lazily, phase by phase).
    pub fn build_filters(&mut self) -> Result<(), SimError> {
        (0..self.grid_fields.len()).try_for_each(|idx| self.filter_of(idx))
    }

    /// Whether `p` lies in a cell of phase `idx` that only an appearing region makes unsafe,
    /// where the loop escapes instead of filtering the nominal.
    pub fn escaping(&self, idx: usize, p: [f64; 2]) -> bool {
        self.escape_on
            && self.opts.filter != FilterKind::None
            && self.solved.escape(idx).is_some_and(|e| {
                e.mask
                    .grid()
                    .cell_of(p.into())
                    .is_some_and(|c| e.mask.kind(c) == CellKind::Free)
            })
    }

    /// The command of the escape (docs/FILTERS.md, "Regions that appear"): straight toward
    /// the nearest way out at the robot's speed bound (the filter's `u_max` for the ideal
    /// point), through the `barrier` filter (whatever the loop's filter) on the phase without
    /// its appearing regions (whose unsafe cells are the regions that stay). The nominal is not consulted: the region is
    /// about to be forbidden.
    fn escape_in(&mut self, idx: usize, p: [f64; 2], t: f64) -> Result<Filtered, SimError> {
        if self.escape_filters[idx].is_none() {
            let eg = self.escape_fields[idx]
                .as_ref()
                .expect("escaping checked it");
            // Always `barrier`: the escape needs the regions that stay kept out and nothing
            // else. `clf-cbf`'s soft descent toward the goal would turn the escape toward
            // the goal, and through the region, instead of the nearest way out.
            let f = build_filter(FilterKind::Barrier, self.opts.settings, Level::Auto, eg)
                .map_err(|error| SimError::Filter {
                    phase: idx,
                    goal: self.solved.fields()[idx].key.goal,
                    error,
                })?;
            self.escape_filters[idx] = Some(f);
        }
        let eg = self.escape_fields[idx]
            .as_ref()
            .expect("escaping checked it");
        let s = &self.opts.settings;
        let speed = if s.speed().is_finite() {
            s.speed()
        } else {
            s.u_max()
        };
        let exits = &self.solved.escape(idx).expect("escaping checked it").exits;
        let u = straight_escape(exits, p, speed);
        let f = self.escape_filters[idx]
            .as_mut()
            .expect("built above")
            .as_mut()
            .expect("escaping is never unfiltered");
        let out = f.filter(eg, p.into(), u.into(), t);
        Ok(Filtered {
            command: out.command.into(),
            next: out.next.into(),
            intervened: true,
            status: format!("escaping, {}", status_text(&out)),
            halvings: out.halvings,
            saturated: out.saturated,
        })
    }

    /// The loop's filter on `(p, u)` in phase `idx`: the phase's filter (the command
    /// unchanged when unfiltered), or the escape where an appearing region covers `p`.
    pub fn filter_in(
        &mut self,
        idx: usize,
        p: [f64; 2],
        u: [f64; 2],
        t: f64,
    ) -> Result<Filtered, SimError> {
        if self.escaping(idx, p) {
            return self.escape_in(idx, p, t);
        }
        self.filter_of(idx)?;
        let gf = &self.grid_fields[idx];
        Ok(match self.filters[idx].as_mut().expect("built above") {
            Some(f) => {
                let out = f.filter(gf, p.into(), u.into(), t);
                Filtered {
                    command: out.command.into(),
                    next: out.next.into(),
                    intervened: out.intervened,
                    status: status_text(&out),
                    halvings: out.halvings,
                    saturated: out.saturated,
                }
            }
            None => {
                let dt = self.opts.settings.dt();
                Filtered {
                    command: u,
                    next: [p[0] + u[0] * dt, p[1] + u[1] * dt],
                    intervened: false,
                    status: "unfiltered".to_string(),
                    halvings: 0,
                    saturated: false,
                }
            }
        })
    }

    /// One control step at `(p, v, t)`: observe `p` at `t` (unless already observed at
    /// `t`), the policy's force at the nearest goal point, the admittance, the filter.
    /// [`SimError::ExternalNominal`] for the `external` policy (use
    /// [`ClosedLoop::step_external`]).
    pub fn step(&mut self, p: [f64; 2], v: [f64; 2], t: f64) -> Result<LoopStep, SimError> {
        self.step_with(p, t, Some(v), None)
    }

    /// One control step at `(p, t)` with the caller's nominal command `u_nominal` (a policy
    /// outside this library): the same step as [`ClosedLoop::step`] (observe `p` at `t`,
    /// phase, filter, goal bookkeeping), with `u_nominal` in place of the policy's `α F`.
    /// The recorded `target` is the goal point the scenario's policies would steer to.
    pub fn step_external(
        &mut self,
        p: [f64; 2],
        u_nominal: [f64; 2],
        t: f64,
    ) -> Result<LoopStep, SimError> {
        self.step_with(p, t, None, Some(u_nominal))
    }

    fn step_with(
        &mut self,
        p: [f64; 2],
        t: f64,
        v: Option<[f64; 2]>,
        external: Option<[f64; 2]>,
    ) -> Result<LoopStep, SimError> {
        if external.is_none() && matches!(self.nominal.borrow(), Nominal::External) {
            return Err(SimError::ExternalNominal);
        }
        if self.observed_at != Some(t) || self.pending.is_some() {
            self.observe(p, t);
        }
        let (idx, goal) = (self.idx, self.key.goal);
        let spec = &self.problem.schedule.spec;
        let pf = &self.solved.fields()[idx];
        let gf = &self.grid_fields[idx];
        // `idx` fixes the key, hence the goal, so the points are the phase's to keep.
        let targets =
            self.targets[idx].get_or_insert_with(|| goal_points(pf, &spec.goals[goal].regions));
        let target = nearest_point(targets, p);
        let admittance = self.admittance;
        let v = v.unwrap_or([0.0, 0.0]);
        let u_nominal = match (external, self.nominal.borrow_mut()) {
            (Some(u), _) => u,
            (None, Nominal::External) => return Err(SimError::ExternalNominal),
            (None, Nominal::Policy(pol)) => <[f64; 2]>::from(admittance.nominal(
                pol.as_mut(),
                p.into(),
                v.into(),
                t,
                target.into(),
            )),
            (None, Nominal::Adversarial { f_max }) => {
                let adv = self.nearest[idx].get_or_insert_with(|| {
                    TowardNearestUnsafe::new(unsafe_centres(&pf.field), *f_max).ok()
                });
                <[f64; 2]>::from(match adv {
                    Some(a) => admittance.nominal(a, p.into(), v.into(), t, target.into()),
                    None => crate::vector(0.0, 0.0),
                })
            }
            (None, Nominal::AdversarialGradient { f_max }) => {
                let mut a = AlongGradient::new(gf, *f_max)?;
                <[f64; 2]>::from(admittance.nominal(&mut a, p.into(), v.into(), t, target.into()))
            }
        };
        let value = gf.value(p.into());
        let f = self.filter_in(idx, p, u_nominal, t)?;
        self.pending = Some(idx);
        self.last_command = f.command;
        Ok(LoopStep {
            step: SimStep {
                t,
                p,
                u_nominal,
                u: f.command,
                v: value,
                intervened: f.intervened,
                status: f.status,
                goal: self.progress.goal(),
                phase: idx,
                halvings: f.halvings,
            },
            next: f.next,
            target,
            saturated: f.saturated,
        })
    }
}

/// Runs the closed loop from `start`: [`ClosedLoop::step`] at `t_k = k Δt`, moving to the
/// filter's checked successor, observed at `t_{k+1}`.
pub fn simulate(
    solved: &SolvedScenario,
    opts: &SimOptions,
    nominal: &mut Nominal,
    start: [f64; 2],
) -> Result<Simulation, SimError> {
    if !(start[0].is_finite() && start[1].is_finite()) {
        return Err(SimError::BadStart(start[0], start[1]));
    }
    if opts.steps > MAX_STEPS {
        return Err(SimError::TooManySteps {
            steps: opts.steps as f64,
        });
    }
    let problem = solved.problem();
    let mut lp = ClosedLoop::new(solved, opts, nominal)?;
    let dt = opts.settings.dt();
    let (mut p, mut v) = (start, [0.0, 0.0]);
    let mut steps = Vec::with_capacity(opts.steps);
    for k in 0..opts.steps {
        let t = k as f64 * dt;
        let s = lp.step(p, v, t)?;
        p = s.next;
        v = s.step.u;
        steps.push(s.step);
        lp.observe(p, (k + 1) as f64 * dt);
        if opts.stop_at_goal && lp.done() {
            break;
        }
    }
    let goals_reached = lp.goals_reached().to_vec();
    let times: Vec<f64> = (0..=steps.len()).map(|k| k as f64 * dt).collect();
    let mut points: Vec<[f64; 2]> = steps.iter().map(|s| s.p).collect();
    points.push(p);
    // The run is the filter's reference: its tube (footprint plus tracking bound) must keep
    // clear of the regions (docs/FILTERS.md, "The robot").
    let mut checker = TrajectoryChecker::new(&problem.schedule, &problem.grid)
        .with_body(problem.scenario.robot.clearance())
        .with_goal_times(&goals_reached);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_cover_the_horizon_up_to_the_limit() {
        assert_eq!(steps_for(30.0, 0.05).unwrap(), 600);
        assert_eq!(steps_for(30.01, 0.05).unwrap(), 601);
        assert_eq!(steps_for(0.0, 0.05).unwrap(), 1);
        assert_eq!(steps_for(1.0, 1e-6).unwrap(), MAX_STEPS);
        for (h, dt) in [(1.0, 0.9e-6), (1e300, 1.0), (1.0, 1e-320), (f64::NAN, 0.1)] {
            assert!(
                matches!(steps_for(h, dt), Err(SimError::TooManySteps { .. })),
                "{h} / {dt}"
            );
        }
    }
}
