//! Counterexample files (`hclbf-counterexample/1`): a self-contained closed-loop run that
//! violates (or once violated) a safety claim — the scenario inline, the filter, the policy
//! and its seed, the start, the step — and what it violated. `tests/counterexamples.rs`
//! replays every file under `counterexamples/`.

use serde::{Deserialize, Serialize};

use super::{Nominal, SimError, SimOptions, Simulation, Violation, simulate};
use crate::problem::{Problem, SolvedScenario};
use crate::scenario::{FilterKind, Level, PolicyKind, RobotModel, Scenario, ScenarioError};

/// The format tag.
pub const COUNTEREXAMPLE_FORMAT: &str = "hclbf-counterexample/1";

/// What replaying the file must show.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Expectation {
    /// A real, expected failure (e.g. the paper's filter at a large Δt): the replay must
    /// reproduce a violation.
    Violation,
    /// A regression case: it once failed, the cause is fixed, the replay must be safe.
    Safe,
}

/// A counterexample file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Counterexample {
    /// Must be [`COUNTEREXAMPLE_FORMAT`].
    pub format: String,
    /// Which claim, and why the case is kept.
    pub description: String,
    /// What the replay must show.
    pub expect: Expectation,
    /// The scenario, as TOML text.
    pub scenario: String,
    /// The filter.
    pub filter: FilterKind,
    /// Control period (s).
    pub dt: f64,
    /// The policy.
    pub policy: PolicyKind,
    /// Seed of the random policy.
    pub seed: u64,
    /// Start point.
    pub start: [f64; 2],
    /// Steps to run.
    pub steps: usize,
    /// The first violation when the case was recorded.
    pub violation: Option<Violation>,
    /// Whether the run stopped once every goal was reached (absent: yes). `hclbf certify`
    /// runs its random and adversarial policies to the horizon.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub stop_at_goal: bool,
    /// The learned actor of a `learned` run, inline, so the file replays with the network
    /// that produced it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actor: Option<crate::policy::InlineActor>,
    /// The robot model the run was made with; absent in files written before robot models
    /// existed, which replay with [`RobotModel::IDEAL_POINT`] (the loop they were made with).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<RobotModel>,
}

fn yes() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

/// Why a counterexample could not be replayed.
#[derive(Debug, thiserror::Error)]
pub enum CounterexampleError {
    /// The inline scenario is invalid.
    #[error("inline scenario: {0}")]
    Scenario(#[from] ScenarioError),
    /// The scenario does not compile.
    #[error("inline scenario: {0}")]
    Problem(Box<crate::problem::ProblemError>),
    /// The run failed.
    #[error("run: {0}")]
    Sim(#[from] SimError),
    /// The settings are invalid.
    #[error("filter settings: {0}")]
    Filter(#[from] crate::filter::FilterError),
    /// The inline actor cannot be decoded or built.
    #[error("inline actor: {0}")]
    Actor(#[from] crate::policy::ActorError),
}

impl Counterexample {
    /// Runs the case and returns the simulation.
    pub fn replay(&self) -> Result<Simulation, CounterexampleError> {
        let scenario = Scenario::from_toml(&self.scenario, "counterexample")?.with_robot(
            self.robot.unwrap_or(RobotModel::IDEAL_POINT),
            "counterexample",
        )?;
        let problem = Problem::new(scenario, "counterexample")
            .map_err(|e| CounterexampleError::Problem(Box::new(e)))?;
        let solved = SolvedScenario::solve(problem)
            .map_err(|e| CounterexampleError::Problem(Box::new(e)))?;
        let problem = solved.problem();
        let settings = problem
            .scenario
            .filter
            .settings
            .to_builder()
            .dt(self.dt)
            .build()?;
        let mut pcfg = problem.scenario.policy.clone();
        pcfg.kind = self.policy;
        pcfg.seed = self.seed;
        if let Some(inline) = &self.actor {
            pcfg.learned.actor = Some(inline.actor()?);
        }
        let mut nominal = Nominal::from_config(&pcfg).map_err(SimError::from)?;
        let opts = SimOptions {
            filter: self.filter,
            settings,
            level: match problem.scenario.filter.level {
                Level::Fixed(c) => Level::Fixed(c),
                Level::Auto => Level::Auto,
            },
            admittance: pcfg.alpha(self.policy),
            steps: self.steps,
            stop_at_goal: self.stop_at_goal,
        };
        Ok(simulate(&solved, &opts, &mut nominal, self.start)?)
    }
}
