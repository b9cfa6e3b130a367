//! Replay of a recorded episode (a robot's, or `hclbf simulate`'s) against its scenario: the
//! checks that make a recording evidence about *this* code.
//!
//! - **Safety**: the independent [`TrajectoryChecker`] on the measured positions (points and
//!   the segments between consecutive ones, against the cells unsafe at their times).
//! - **Filter**: the Rust filter recomputed on the recorded position, nominal command, time and
//!   phase must give the recorded command to [`COMMAND_TOLERANCE`].
//! - **Loop**: the whole [`ClosedLoop`] step recomputed on the recorded positions and policy
//!   velocities (policy, admittance, phase switching, goal bookkeeping) is compared with the
//!   recorded nominal command, phase and goal (reported; a different policy setup shows up
//!   here).
//! - **STL**: robustness of the scenario's formula on the measured trajectory.
//! - **Tracking**: `|p_{k+1} − target_k|`, the distance the arm ended from the target it was
//!   sent, against the distance of that target to the nearest unsafe cell.
//! - **Robot model** (files that record the `robot` model they ran with): the commanded
//!   speed against its bound at every step, the arm's distance from its reference against
//!   the tracking bound at every sample and over the recorded physics sub-steps (R2 of
//!   docs/FILTERS.md, "The robot": a model too optimistic for the arm fails here), the
//!   reference chain `q_{k+1} = target_k` (R1), and the reference judged with the body's
//!   clearance (R3). The measured positions are judged with the body's radius.
//!
//! A file whose policy is `external` (the user's own nominal, given to the loop at every
//! step) replays the filter and the loop on its recorded nominals; the policy itself is
//! not recomputed ([`LoopCheck::policy_checked`]).

use serde::Serialize;

use super::{ClosedLoop, Nominal, SimError, SimOptions, TrajectoryChecker, Violation};
use crate::filter::{BarrierField, FilterError};
use crate::io::{TrajectoryFile, text_hash};
use crate::problem::{Problem, SolvedScenario};
use crate::scenario::{FilterKind, PolicyKind, RobotModel};
use crate::stl::{Trace, robustness, satisfied};

/// Largest difference allowed between a recorded command and the recomputed one (m/s,
/// absolute, for every filter and every speed). The filter is deterministic and the JSON
/// floats round-trip exactly, so with the field of the recording the difference is 0 (it is
/// 0.0 on all 98 robosuite episodes, recorded with the mixed-precision multigrid solver). The
/// field is an iterative solve stored as log W, so its last bits depend on the solver's
/// version and on the libm `exp`/`ln`; the paper's projection divides by ‖∇V‖² and turns
/// those last bits into differences of 1e-4 m/s on its commands of 10⁴ m/s. Episodes recorded
/// with another solver therefore fail here and must be re-recorded (`record.sh`,
/// docs/ROBOSUITE.md), not passed with a looser rule.
pub const COMMAND_TOLERANCE: f64 = 1e-9;

/// Whether a recomputed command reproduces a recorded one: `|again − recorded|∞ ≤
/// COMMAND_TOLERANCE`.
pub fn command_matches(again: [f64; 2], recorded: [f64; 2]) -> bool {
    sup(again, recorded) <= COMMAND_TOLERANCE
}

/// Relative tolerance for the samples to count as uniformly spaced (robot clocks jitter by
/// far less; a dropped sample does not).
pub const UNIFORM_SPACING: f64 = 1e-6;

/// Why an episode cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The episode names another scenario than the one it is replayed against.
    #[error(
        "{path}: an episode of scenario `{found}`, replayed against `{expected}`; pass the scenario it was recorded with"
    )]
    ScenarioName {
        /// The episode file.
        path: String,
        /// The name in the file.
        found: String,
        /// The scenario's name.
        expected: String,
    },
    /// The scenario file changed since the recording (or the file was edited).
    #[error(
        "{path}: recorded with scenario hash {found}, but the scenario text hashes to {expected}; replay against the scenario file it was recorded with, or re-record"
    )]
    ScenarioHash {
        /// The episode file.
        path: String,
        /// The hash in the file.
        found: String,
        /// The hash of the scenario text.
        expected: String,
    },
    /// A key the check needs is missing from the file.
    #[error(
        "{path}: {place}: `{key}` is missing (robot episodes record it; see docs/ROBOSUITE.md)"
    )]
    Missing {
        /// The episode file.
        path: String,
        /// Where (`step 3`, `filter`, `file`).
        place: String,
        /// The key.
        key: &'static str,
    },
    /// The recorded filter or policy settings are unusable.
    #[error("{path}: {section} settings: {message}")]
    Settings {
        /// The episode file.
        path: String,
        /// `filter` or `policy`.
        section: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A recorded phase index is not a phase of the scenario.
    #[error("{path}: step {step}: phase {phase} is not a phase of the scenario (it has {count})")]
    Phase {
        /// The episode file.
        path: String,
        /// The step.
        step: usize,
        /// The recorded phase.
        phase: usize,
        /// How many phases the scenario has.
        count: usize,
    },
    /// The samples are not uniformly spaced, so STL robustness is undefined on them.
    #[error(
        "{path}: step {step}: time {t} is off the uniform grid of period {dt} (a dropped or repeated sample?)"
    )]
    Spacing {
        /// The episode file.
        path: String,
        /// The step.
        step: usize,
        /// Its time.
        t: f64,
        /// The period.
        dt: f64,
    },
    /// The loop could not be rebuilt (a filter level not below `c*`, a bad policy gain).
    #[error("{path}: {source}")]
    Loop {
        /// The episode file.
        path: String,
        /// The loop's error.
        source: Box<SimError>,
    },
    /// Some steps record the reference `q` and others do not.
    #[error(
        "{path}: step {step}: `q` is missing, but step {first} records it: a file on the reference loop records the reference at every step (docs/ROBOSUITE.md)"
    )]
    PartialReference {
        /// The episode file.
        path: String,
        /// The first step without `q`.
        step: usize,
        /// The first step with it.
        first: usize,
    },
    /// STL evaluation failed.
    #[error("{path}: STL robustness: {message}")]
    Stl {
        /// The episode file.
        path: String,
        /// The evaluator's message.
        message: String,
    },
}

/// The filter recomputed on the recorded inputs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CommandCheck {
    /// Steps compared.
    pub steps: usize,
    /// Largest `|u_recorded − u_recomputed|_∞` (m/s).
    pub max_error: f64,
    /// Steps whose difference exceeds [`COMMAND_TOLERANCE`].
    pub mismatches: usize,
    /// The first such step.
    pub first_mismatch: Option<usize>,
}

/// The whole loop step recomputed on the recorded positions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LoopCheck {
    /// Steps compared.
    pub steps: usize,
    /// Largest `|u_nominal_recorded − u_nominal_recomputed|_∞` (m/s).
    pub max_nominal_error: f64,
    /// Steps whose recorded phase differs from the recomputed one.
    pub phase_mismatches: usize,
    /// Steps whose recorded goal differs from the recomputed one.
    pub goal_mismatches: usize,
    /// Whether every goal was reached (by the loop's bookkeeping on the positions the
    /// filter ran on: the reference, else the measured positions).
    pub goal_reached: bool,
    /// Whether the nominal was recomputed by the recorded policy (`false` for the
    /// `external` policy, whose recorded nominals are the loop's input: the filter and the
    /// loop are checked, the policy is not).
    pub policy_checked: bool,
    /// Steps whose recomputed successor (`next`) differs from the recorded `target` by more
    /// than [`COMMAND_TOLERANCE`] (m).
    pub next_mismatches: usize,
}

/// How closely the arm followed the targets it was sent.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Tracking {
    /// Steps with a target and a next measured position.
    pub steps: usize,
    /// Largest `|p_{k+1} − target_k|` (m).
    pub max_error: f64,
    /// Mean of the same (m).
    pub mean_error: f64,
    /// Smallest distance of a target to a cell unsafe at `t_{k+1}` (m).
    pub min_target_clearance: f64,
    /// Smallest `clearance(target_k) − |p_{k+1} − target_k|` (m): negative means the
    /// tracking error alone could have carried the arm into an unsafe cell.
    pub min_margin: f64,
    /// Largest tracking error over the steps whose command is within the velocity bound
    /// (`|u|_∞ <= u_max`, the filter's setting): the error of normal operation, without the
    /// recovery bursts of `barrier` and the explosions of `paper`.
    pub max_error_within_bound: f64,
    /// The same steps' smallest margin.
    pub min_margin_within_bound: f64,
}

/// A step at which a robot-model bound was exceeded, with the numbers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Excess {
    /// The step (for tracking over sub-steps: the step whose interval it was).
    pub step: usize,
    /// Its time (s).
    pub t: f64,
    /// The value found (m/s for speed, m for tracking).
    pub value: f64,
    /// The bound.
    pub bound: f64,
}

/// The robot model the file records, checked against what the arm and the filter did
/// (docs/FILTERS.md, "The robot": R1 to R3).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RobotCheck {
    /// The recorded model.
    pub model: RobotModel,
    /// Whether the bounds are judged: every filter but `none` (an unfiltered run's
    /// command is the raw nominal, which no bound was promised for; reported only).
    pub judged: bool,
    /// Whether the file records the reference loop (`q` at every step).
    pub reference_loop: bool,
    /// Largest Euclidean commanded speed `|u_k|` (m/s).
    pub max_speed: f64,
    /// Steps whose command is faster than `model.speed`.
    pub speed_excesses: usize,
    /// The first of them.
    pub first_speed_excess: Option<Excess>,
    /// Largest distance (m) between the measured position and the reference at a sample:
    /// `|p_0 − q_0|` and `|p_{k+1} − target_k|`.
    pub max_tracking_samples: f64,
    /// Largest recorded sub-step deviation (m) from the reference path (`None`: not
    /// recorded).
    pub max_tracking_substeps: Option<f64>,
    /// Samples or sub-step intervals farther from the reference than `model.tracking`.
    pub tracking_excesses: usize,
    /// The first of them.
    pub first_tracking_excess: Option<Excess>,
    /// Steps where the next reference `q_{k+1}` is not the recorded target `target_k`
    /// (the loop did not run on its own reference, R1).
    pub reference_breaks: usize,
    /// The first of them.
    pub first_reference_break: Option<usize>,
    /// The reference judged with the clearance (`radius + tracking`) by the independent
    /// checker: samples and segments (R3).
    pub reference_violations: Vec<Violation>,
}

impl RobotCheck {
    /// What fails, in words (empty: the model holds on this episode, or it is not judged).
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        if !self.judged {
            return out;
        }
        if let Some(e) = &self.first_speed_excess {
            out.push(format!(
                "step {} (t = {:.3} s): commanded speed {} m/s is above the robot model's speed bound {} m/s ({} steps above it)",
                e.step, e.t, e.value, e.bound, self.speed_excesses
            ));
        }
        if let Some(e) = &self.first_tracking_excess {
            out.push(format!(
                "step {} (t = {:.3} s): the arm was {} m from its reference, above the robot model's tracking bound {} m ({} samples or intervals above it; largest {} m): the model is too optimistic for this arm: raise [robot] tracking or lower [robot] speed",
                e.step,
                e.t,
                e.value,
                e.bound,
                self.tracking_excesses,
                self.max_tracking_samples
                    .max(self.max_tracking_substeps.unwrap_or(0.0))
            ));
        }
        if let Some(k) = self.first_reference_break {
            out.push(format!(
                "step {k}: the next reference q is not the target the filter checked ({} steps): the loop did not run on its own reference (R1 of docs/FILTERS.md)",
                self.reference_breaks
            ));
        }
        if let Some(v) = self.reference_violations.first() {
            out.push(format!(
                "step {} (t = {:.3} s): the reference comes within the clearance {} m of an unsafe region ({} entries)",
                v.step,
                v.t,
                self.model.clearance(),
                self.reference_violations.len()
            ));
        }
        out
    }
}

/// Everything the replay found in one episode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeReport {
    /// Samples in the file.
    pub samples: usize,
    /// The filter kind recorded (`none` for unfiltered runs).
    pub filter: String,
    /// Unsafe entries of the measured trajectory (points and segments): against the
    /// specification's unsafe cells; on the reference loop (the file records `q`), entries of
    /// the measured arm's body into an active box of the formula, by exact distances
    /// ([`TrajectoryChecker::body_entries`]).
    pub violations: Vec<Violation>,
    /// Samples and segments of the measured positions in the specification's unsafe cells
    /// (equal to `violations.len()` unless the file is on the reference loop, where it is
    /// reported, not judged: cells round boxes outward by up to one cell).
    pub cell_entries: usize,
    /// The first sample at which a region appeared in the filter's field over the measured
    /// point (assumption C3 of docs/FILTERS.md broken: no filter can avoid it), if that
    /// happened no later than the first unsafe entry; as `hclbf certify` judges its runs.
    pub engulfed_at: Option<usize>,
    /// Whether the first sample lies in the certified set `{V <= c}` of its phase (the
    /// barrier filters' guarantee starts there); `None` for filters without a level.
    pub start_certified: Option<bool>,
    /// Smallest distance of a measured position to a cell unsafe at its time (m).
    pub min_clearance: f64,
    /// STL robustness at t = 0 of the scenario's formula on the measured trajectory (`None`:
    /// the samples are not uniformly spaced, allowed for [`Strictness::Trajectory`] only).
    pub robustness: Option<f64>,
    /// Boolean satisfaction at t = 0 (same condition).
    pub satisfied: Option<bool>,
    /// The filter recomputed (when the file records `u_nominal`, `u` and `phase`).
    pub commands: Option<CommandCheck>,
    /// The loop recomputed (when the file also records `filter` and `policy` settings).
    pub closed_loop: Option<LoopCheck>,
    /// Tracking (when the file records `target`).
    pub tracking: Option<Tracking>,
    /// The recorded robot model checked (when the file records one).
    pub robot: Option<RobotCheck>,
}

impl EpisodeReport {
    /// Whether the episode is clean: no unsafe entry, (where recomputed) every command and
    /// successor reproduced, and (where a robot model is recorded and judged) its bounds
    /// held.
    pub fn ok(&self) -> bool {
        self.violations.is_empty()
            && self.commands.as_ref().is_none_or(|c| c.mismatches == 0)
            && self
                .closed_loop
                .as_ref()
                .is_none_or(|l| l.next_mismatches == 0)
            && self.robot.as_ref().is_none_or(|r| r.problems().is_empty())
    }
}

/// What [`replay`] demands of a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strictness {
    /// Any trajectory: only `t` and `p` are needed; the other checks run where the file has
    /// what they need.
    Trajectory,
    /// A robot episode: `scenario_hash`, filter and policy settings, and per step (but the
    /// last) `u_nominal`, `u`, `phase`, `goal` and `target` must be present.
    Episode,
}

/// The loop options and nominal a file's `filter` and `policy` records describe, on top of
/// the scenario's own sections (keys the file leaves out keep the scenario's values).
fn recorded_loop(
    problem: &Problem,
    file: &TrajectoryFile,
    path: &str,
) -> Result<(SimOptions, Nominal), ReplayError> {
    let sc = &problem.scenario;
    let bad = |section: &'static str, message: String| ReplayError::Settings {
        path: path.to_owned(),
        section,
        message,
    };
    let f = file.filter.clone().unwrap_or_default();
    let kind = f.kind.unwrap_or(sc.filter.kind);
    let level = f.level.unwrap_or(sc.filter.level);
    let settings = f
        .settings_over(&sc.filter.settings, file.dt, level)
        .map_err(|e: FilterError| bad("filter", e.to_string()))?;
    let p = file.policy.clone().unwrap_or_default();
    let mut pcfg = sc.policy.clone();
    pcfg.kind = p.kind.unwrap_or(pcfg.kind);
    pcfg.k = p.k.unwrap_or(pcfg.k);
    pcfg.d = p.d.unwrap_or(pcfg.d);
    pcfg.f_max = p.f_max.unwrap_or(pcfg.f_max);
    pcfg.admittance = p.admittance.unwrap_or(pcfg.admittance);
    pcfg.seed = p.seed.unwrap_or(pcfg.seed);
    if pcfg.kind == PolicyKind::Learned {
        recorded_actor(&mut pcfg, &p).map_err(|m| bad("policy", m))?;
    }
    let nominal = Nominal::from_config(&pcfg).map_err(|e| bad("policy", e.to_string()))?;
    // The learned policy's α is its `learned.admittance`, else the actor's training α.
    let opts = SimOptions::stepper(kind, settings, level, pcfg.alpha(pcfg.kind));
    Ok((opts, nominal))
}

/// The actor a learned-policy record (`policy.learned`, as `hclbf simulate` and the Python
/// bindings write it) names: the scenario's own actor or the shipped one, whichever has the
/// recorded hash (no hash recorded: the scenario's, else the shipped). An actor that is
/// neither is refused rather than replayed with another network.
fn recorded_actor(
    pcfg: &mut crate::scenario::PolicyConfig,
    p: &crate::io::PolicyRecord,
) -> Result<(), String> {
    if let Some(l) = &p.learned {
        pcfg.learned.admittance = l.admittance;
    }
    let hash = p.actor_hash();
    let candidates = [
        pcfg.learned.actor.clone(),
        Some(crate::policy::Actor::shipped()),
    ];
    let found = candidates
        .into_iter()
        .flatten()
        .find(|a| hash.is_none_or(|h| a.hash() == h));
    match found {
        Some(a) => {
            pcfg.learned.actor = Some(a);
            Ok(())
        }
        None => Err(format!(
            "the learned actor with hash {} is neither the scenario's nor the shipped one ({}); replay it with the scenario's [policy] path set to that actor",
            hash.unwrap_or("?"),
            crate::policy::SHIPPED_ACTOR_PATH
        )),
    }
}

fn sup(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).abs().max((a[1] - b[1]).abs())
}

/// Replays `file` (named `path` in messages) against the solved scenario, whose file text
/// is `scenario_text`.
pub fn replay(
    solved: &SolvedScenario,
    scenario_text: &str,
    file: &TrajectoryFile,
    path: &str,
    strictness: Strictness,
) -> Result<EpisodeReport, ReplayError> {
    let problem = solved.problem();
    let strict = strictness == Strictness::Episode;
    let reference_loop = check_file(problem, scenario_text, file, path, strict)?;
    let run = Samples::of(file, reference_loop);
    // When each goal was reached on the positions the filter ran on: an until's constraints
    // are released there, as the loop released them.
    let goals = super::goal_times(solved, &run.times, &run.refs);
    let mut safety = judge_positions(problem, &run, &goals);
    let (robustness, satisfied) = stl_on(problem, file, &run, strict, path)?;
    let recomputed = if file.filter.is_some() {
        Some(recompute_loop(solved, file, &run, path)?)
    } else {
        None
    };
    let (commands, closed_loop, start_certified) = match recomputed {
        Some((c, l, s)) => (c, Some(l), s),
        None => (None, None, None),
    };
    let tracking = tracking(problem, file, &run, &mut safety.checker);
    let robot = file
        .robot
        .map(|model| robot_check(problem, file, &run, &goals, model));
    Ok(EpisodeReport {
        samples: run.n(),
        filter: match &file.filter {
            Some(f) => f.kind.unwrap_or(problem.scenario.filter.kind).name(),
            None => "unknown",
        }
        .to_owned(),
        violations: safety.violations,
        cell_entries: safety.cell_entries,
        engulfed_at: safety.engulfed_at,
        start_certified,
        min_clearance: safety.min_clearance,
        robustness,
        satisfied,
        commands,
        closed_loop,
        tracking,
        robot,
    })
}

/// The file against the scenario before any check: its name and hash, the keys a robot
/// episode must record, its robot model, and a reference recorded at every step or none.
/// Returns whether the file is on the reference loop (R1: the filter ran on `q`, the arm
/// was measured at `p`).
fn check_file(
    problem: &Problem,
    scenario_text: &str,
    file: &TrajectoryFile,
    path: &str,
    strict: bool,
) -> Result<bool, ReplayError> {
    let missing = |place: String, key: &'static str| ReplayError::Missing {
        path: path.to_owned(),
        place,
        key,
    };
    if file.scenario != problem.scenario.name {
        return Err(ReplayError::ScenarioName {
            path: path.to_owned(),
            found: file.scenario.clone(),
            expected: problem.scenario.name.clone(),
        });
    }
    let expected = text_hash(scenario_text);
    match &file.scenario_hash {
        Some(h) if *h != expected => {
            return Err(ReplayError::ScenarioHash {
                path: path.to_owned(),
                found: h.clone(),
                expected,
            });
        }
        None if strict => return Err(missing("file".into(), "scenario_hash")),
        _ => {}
    }
    if strict {
        if file.filter.is_none() {
            return Err(missing("file".into(), "filter"));
        }
        if file.policy.is_none() {
            return Err(missing("file".into(), "policy"));
        }
        for (k, s) in file.steps[..file.steps.len() - 1].iter().enumerate() {
            let place = || format!("step {k}");
            if s.u_nominal.is_none() {
                return Err(missing(place(), "u_nominal"));
            }
            if s.u.is_none() {
                return Err(missing(place(), "u"));
            }
            if s.phase.is_none() {
                return Err(missing(place(), "phase"));
            }
            if s.goal.is_none() {
                return Err(missing(place(), "goal"));
            }
            if s.target.is_none() {
                return Err(missing(place(), "target"));
            }
        }
    }
    let robot = problem.scenario.robot;
    let recorded_robot = file.robot.unwrap_or(RobotModel::IDEAL_POINT);
    if recorded_robot != robot {
        return Err(ReplayError::Settings {
            path: path.to_owned(),
            section: "robot",
            message: format!(
                "the file was recorded with the robot model {}, but the scenario was solved for {}; solve it with the file's model (`Scenario::with_robot`, as `hclbf replay` does)",
                recorded_robot.describe(),
                robot.describe()
            ),
        });
    }
    let first_q = file.steps.iter().position(|s| s.q.is_some());
    if let Some(first) = first_q
        && let Some(step) = file.steps.iter().position(|s| s.q.is_none())
    {
        return Err(ReplayError::PartialReference {
            path: path.to_owned(),
            step,
            first,
        });
    }
    Ok(first_q.is_some())
}

/// The recorded samples: times, measured positions, and the positions the filter ran on
/// (the reference on the reference loop, else the measured positions).
struct Samples {
    times: Vec<f64>,
    points: Vec<[f64; 2]>,
    refs: Vec<[f64; 2]>,
    reference_loop: bool,
}

impl Samples {
    fn of(file: &TrajectoryFile, reference_loop: bool) -> Samples {
        Samples {
            times: file.steps.iter().map(|s| s.t).collect(),
            points: file.steps.iter().map(|s| s.p).collect(),
            refs: file.steps.iter().map(|s| s.q.unwrap_or(s.p)).collect(),
            reference_loop,
        }
    }

    fn n(&self) -> usize {
        self.points.len()
    }
}

/// What the independent checker found on the measured positions.
struct Safety {
    checker: TrajectoryChecker,
    violations: Vec<Violation>,
    cell_entries: usize,
    min_clearance: f64,
    engulfed_at: Option<usize>,
}

/// Safety, by the independent checker. The recorded positions against the specification's
/// unsafe cells (and the body's radius): the judge of a point loop. On the reference loop
/// the filter's point is the reference, judged by [`robot_check`] with the clearance (R3),
/// and the measured arm is judged by what the body theorem claims for it: its body
/// (radius) meets no active box of the formula, by exact distances; the cells round every
/// box outward by up to one cell, which the arm, allowed `tracking` from its reference, may
/// touch without coming near the box (reported as `cell_entries`).
fn judge_positions(problem: &Problem, run: &Samples, goals: &[Option<f64>]) -> Safety {
    let radius = problem.scenario.robot.radius;
    let (times, points, refs) = (&run.times, &run.points, &run.refs);
    let mut checker = TrajectoryChecker::new(&problem.schedule, &problem.grid)
        .with_body(radius)
        .with_goal_times(goals);
    let cell_violations = checker.check(times, points);
    let cell_entries = cell_violations.len();
    let violations = if run.reference_loop {
        checker.body_entries(times, points, radius)
    } else {
        cell_violations
    };
    let min_clearance = times
        .iter()
        .zip(points)
        .map(|(&t, &q)| checker.distance(t, q))
        .fold(f64::INFINITY, f64::min);
    let first_entry = violations.iter().map(|v| v.step).min();
    let engulfed_at = first_entry.and_then(|first| {
        let mut seen = TrajectoryChecker::with_lookahead(&problem.schedule, &problem.grid);
        (1..run.n()).take_while(|&k| k <= first + 1).find(|&k| {
            seen.point_unsafe(times[k], refs[k]) && !seen.point_unsafe(times[k - 1], refs[k])
        })
    });
    Safety {
        checker,
        violations,
        cell_entries,
        min_clearance,
        engulfed_at,
    }
}

/// STL robustness and satisfaction at t = 0 on the measured trajectory, which must be
/// uniformly sampled (`None`, `None` when it is not and the file is not held to it).
fn stl_on(
    problem: &Problem,
    file: &TrajectoryFile,
    run: &Samples,
    strict: bool,
    path: &str,
) -> Result<(Option<f64>, Option<bool>), ReplayError> {
    let (times, points, n) = (&run.times, &run.points, run.n());
    let dt = file
        .dt
        .unwrap_or((times[n - 1] - times[0]) / (n - 1) as f64);
    let off_grid = times.iter().enumerate().find(|&(k, &t)| {
        let expect = times[0] + k as f64 * dt;
        // Times are finite (checked when the file was parsed).
        (t - expect).abs() > UNIFORM_SPACING * dt * (k.max(1) as f64)
    });
    match off_grid {
        Some((k, &t)) if strict => Err(ReplayError::Spacing {
            path: path.to_owned(),
            step: k,
            t,
            dt,
        }),
        Some(_) => Ok((None, None)),
        None => {
            let stl_err = |e: &dyn std::fmt::Display| ReplayError::Stl {
                path: path.to_owned(),
                message: e.to_string(),
            };
            let trace = Trace::new(
                dt,
                vec![
                    ("x".into(), points.iter().map(|p| p[0]).collect()),
                    ("y".into(), points.iter().map(|p| p[1]).collect()),
                ],
            )
            .map_err(|e| stl_err(&e))?;
            let rho = robustness(&problem.formula, &trace).map_err(|e| stl_err(&e))?[0];
            let sat = satisfied(&problem.formula, &trace).map_err(|e| stl_err(&e))?[0];
            Ok((Some(rho), Some(sat)))
        }
    }
}

/// The filter and the loop recomputed from the file's `filter` and `policy` records: the
/// filter alone on the recorded inputs and phase, then the whole loop; and whether the
/// start lay in the certified set (filters with a level).
fn recompute_loop(
    solved: &SolvedScenario,
    file: &TrajectoryFile,
    run: &Samples,
    path: &str,
) -> Result<(Option<CommandCheck>, LoopCheck, Option<bool>), ReplayError> {
    let (opts, nominal) = recorded_loop(solved.problem(), file, path)?;
    let loop_err = |e: SimError| ReplayError::Loop {
        path: path.to_owned(),
        source: Box::new(e),
    };
    let mut lp = ClosedLoop::new(solved, &opts, nominal).map_err(loop_err)?;
    let start_certified = opts.filter.uses_level().then(|| {
        let gf = lp.grid_field(lp.phase_at(run.times[0]));
        gf.value(run.refs[0].into()) <= opts.level.for_certified_level(gf.certified_level())
    });
    let commands = filter_alone(solved, &mut lp, file, run, path)?;
    let closed_loop = whole_loop(&mut lp, file, run, path)?;
    Ok((
        Some(commands).filter(|c| c.steps > 0),
        closed_loop,
        start_certified,
    ))
}

/// Step 1: the filter alone on the recorded inputs and phase must give the recorded
/// command.
fn filter_alone(
    solved: &SolvedScenario,
    lp: &mut ClosedLoop<'_, Nominal>,
    file: &TrajectoryFile,
    run: &Samples,
    path: &str,
) -> Result<CommandCheck, ReplayError> {
    let mut cmd = CommandCheck {
        steps: 0,
        max_error: 0.0,
        mismatches: 0,
        first_mismatch: None,
    };
    for (k, s) in file.steps[..run.n() - 1].iter().enumerate() {
        let (Some(un), Some(u), Some(phase)) = (s.u_nominal, s.u, s.phase) else {
            continue;
        };
        if phase >= solved.fields().len() {
            return Err(ReplayError::Phase {
                path: path.to_owned(),
                step: k,
                phase,
                count: solved.fields().len(),
            });
        }
        let again = lp
            .filter_in(phase, run.refs[k], un, s.t)
            .map_err(|e| ReplayError::Loop {
                path: path.to_owned(),
                source: Box::new(e),
            })?;
        let e = sup(again.command, u);
        cmd.steps += 1;
        cmd.max_error = cmd.max_error.max(e);
        // Both commands are finite (parsed file; filter output), so the test decides.
        if !command_matches(again.command, u) {
            cmd.mismatches += 1;
            cmd.first_mismatch.get_or_insert(k);
        }
    }
    Ok(cmd)
}

/// Step 2: the whole loop on the positions the filter ran on (the reference, else the
/// measured positions); the policy's velocity is the recorded `v_policy` (a robot's
/// measured motion), else the previous command. An external policy's recorded nominal is
/// the loop's input.
fn whole_loop(
    lp: &mut ClosedLoop<'_, Nominal>,
    file: &TrajectoryFile,
    run: &Samples,
    path: &str,
) -> Result<LoopCheck, ReplayError> {
    let loop_err = |e: SimError| ReplayError::Loop {
        path: path.to_owned(),
        source: Box::new(e),
    };
    let external = matches!(lp.nominal(), Nominal::External);
    let mut lc = LoopCheck {
        steps: 0,
        max_nominal_error: 0.0,
        phase_mismatches: 0,
        goal_mismatches: 0,
        goal_reached: false,
        policy_checked: !external,
        next_mismatches: 0,
    };
    let (refs, n) = (&run.refs, run.n());
    let mut v = [0.0, 0.0];
    for (k, s) in file.steps[..n - 1].iter().enumerate() {
        let out = if external {
            let Some(un) = s.u_nominal else {
                return Err(ReplayError::Missing {
                    path: path.to_owned(),
                    place: format!("step {k}"),
                    key: "u_nominal",
                });
            };
            lp.step_external(refs[k], un, s.t).map_err(loop_err)?
        } else {
            lp.step(refs[k], s.v_policy.unwrap_or(v), s.t)
                .map_err(loop_err)?
        };
        lc.steps += 1;
        if let Some(un) = s.u_nominal {
            lc.max_nominal_error = lc.max_nominal_error.max(sup(un, out.step.u_nominal));
        }
        if s.target
            .is_some_and(|t| sup(t, out.next) > COMMAND_TOLERANCE)
        {
            lc.next_mismatches += 1;
        }
        if s.phase.is_some_and(|ph| ph != out.step.phase) {
            lc.phase_mismatches += 1;
        }
        if s.goal.is_some_and(|g| g != out.step.goal) {
            lc.goal_mismatches += 1;
        }
        v = s.u.unwrap_or(out.step.u);
    }
    lp.observe(refs[n - 1], run.times[n - 1]);
    lc.goal_reached = lp.done();
    Ok(lc)
}

/// Tracking against clearance: the distance the arm ended from each target it was sent,
/// against the target's distance to the nearest unsafe cell (`None`: no target recorded).
fn tracking(
    problem: &Problem,
    file: &TrajectoryFile,
    run: &Samples,
    checker: &mut TrajectoryChecker,
) -> Option<Tracking> {
    let mut tr = Tracking {
        steps: 0,
        max_error: 0.0,
        mean_error: 0.0,
        min_target_clearance: f64::INFINITY,
        min_margin: f64::INFINITY,
        max_error_within_bound: 0.0,
        min_margin_within_bound: f64::INFINITY,
    };
    let u_max = file
        .filter
        .as_ref()
        .and_then(|f| f.u_max)
        .unwrap_or(problem.scenario.filter.settings.u_max());
    for k in 0..run.n() - 1 {
        let Some(target) = file.steps[k].target else {
            continue;
        };
        let q = run.points[k + 1];
        let e = ((q[0] - target[0]).powi(2) + (q[1] - target[1]).powi(2)).sqrt();
        let clearance = checker.distance(run.times[k + 1], target);
        tr.steps += 1;
        tr.max_error = tr.max_error.max(e);
        tr.mean_error += e;
        tr.min_target_clearance = tr.min_target_clearance.min(clearance);
        tr.min_margin = tr.min_margin.min(clearance - e);
        if let Some(u) = file.steps[k].u
            && u[0].abs().max(u[1].abs()) <= u_max
        {
            tr.max_error_within_bound = tr.max_error_within_bound.max(e);
            tr.min_margin_within_bound = tr.min_margin_within_bound.min(clearance - e);
        }
    }
    if tr.steps > 0 {
        tr.mean_error /= tr.steps as f64;
        Some(tr)
    } else {
        None
    }
}

/// The robot model against the arm (R1 to R3 of docs/FILTERS.md, "The robot").
fn robot_check(
    problem: &Problem,
    file: &TrajectoryFile,
    run: &Samples,
    goals: &[Option<f64>],
    model: RobotModel,
) -> RobotCheck {
    let (times, points, refs, n) = (&run.times, &run.points, &run.refs, run.n());
    let filter_kind = file
        .filter
        .as_ref()
        .and_then(|f| f.kind)
        .unwrap_or(problem.scenario.filter.kind);
    let mut rc = RobotCheck {
        model,
        judged: filter_kind != FilterKind::None,
        reference_loop: run.reference_loop,
        max_speed: 0.0,
        speed_excesses: 0,
        first_speed_excess: None,
        max_tracking_samples: 0.0,
        max_tracking_substeps: None,
        tracking_excesses: 0,
        first_tracking_excess: None,
        reference_breaks: 0,
        first_reference_break: None,
        reference_violations: Vec::new(),
    };
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let track = |rc: &mut RobotCheck, step: usize, value: f64, sub: bool| {
        if sub {
            rc.max_tracking_substeps = Some(rc.max_tracking_substeps.unwrap_or(0.0).max(value));
        } else {
            rc.max_tracking_samples = rc.max_tracking_samples.max(value);
        }
        if value > model.tracking {
            rc.tracking_excesses += 1;
            rc.first_tracking_excess.get_or_insert(Excess {
                step,
                t: times[step],
                value,
                bound: model.tracking,
            });
        }
    };
    // The arm starts where its reference does, up to the tracking bound.
    track(&mut rc, 0, dist(points[0], refs[0]), false);
    for k in 0..n - 1 {
        let s = &file.steps[k];
        if let Some(u) = s.u {
            let speed = u[0].hypot(u[1]);
            rc.max_speed = rc.max_speed.max(speed);
            if speed > model.speed {
                rc.speed_excesses += 1;
                rc.first_speed_excess.get_or_insert(Excess {
                    step: k,
                    t: s.t,
                    value: speed,
                    bound: model.speed,
                });
            }
        }
        if let Some(d) = s.deviation {
            track(&mut rc, k, d, true);
        }
        if let Some(target) = s.target {
            // At sample k+1 the reference is the target of step k (R1).
            track(&mut rc, k + 1, dist(points[k + 1], target), false);
            if run.reference_loop && target != refs[k + 1] {
                rc.reference_breaks += 1;
                rc.first_reference_break.get_or_insert(k);
            }
        }
    }
    let mut judge = TrajectoryChecker::new(&problem.schedule, &problem.grid)
        .with_body(model.clearance())
        .with_goal_times(goals);
    rc.reference_violations = judge.check(times, refs);
    rc
}
