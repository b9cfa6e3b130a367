//! A scenario taken through the pipeline: parsed formula, compiled schedule, grid
//! ([`Problem`]); and the same with every phase of its schedule solved once
//! ([`SolvedScenario`], the only place a phase is solved).

mod solved;

pub use solved::{PhaseField, SolvedPhase, SolvedScenario};

use crate::compile::{CompileError, MaskStats, PhaseKey, Schedule, compile_formula};
use crate::grid::{Grid, GridError, Mask};
use crate::scenario::Scenario;
use crate::solve::SolveError;
use crate::stl::{Audit, Formula, FragmentClass, ParseError, audit, parse_with_spans};

/// Why a scenario could not be taken through the pipeline.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    /// `spec.formula` does not parse.
    #[error("{place}: `spec.formula` does not parse: {error}")]
    Parse {
        /// The scenario file.
        place: String,
        /// The parser's located error (line and column within the formula).
        error: ParseError,
    },
    /// The formula is outside the fragments; `hclbf audit` shows each offending subformula.
    #[error("{place}: `spec.formula` is outside the fragments the compiler accepts: {}; run `hclbf audit {place}` for spans and equivalent formulas", .audit.diagnostics.iter().map(|d| format!("`{}`: {}", d.subformula, d.reason)).collect::<Vec<_>>().join("; "))]
    Outside {
        /// The scenario file.
        place: String,
        /// The audit, with one diagnostic per offending subformula.
        audit: Audit,
    },
    /// The formula cannot be compiled (no goal, a goal with no cell).
    #[error("{place}: {error}")]
    Compile {
        /// The scenario file.
        place: String,
        /// What cannot be compiled, and the fix.
        error: CompileError,
    },
    /// `spec.lookahead` is longer than the specification's horizon: it would announce
    /// regions before the task begins, and usually means a unit or typing mistake.
    #[error(
        "{place}: `spec.lookahead` = {lookahead} s is longer than the specification's horizon ({horizon} s, the latest interval end); use at most {horizon}"
    )]
    Lookahead {
        /// The scenario file.
        place: String,
        /// The lookahead asked for (s).
        lookahead: f64,
        /// The latest interval end of the formula (s).
        horizon: f64,
    },
    /// The workspace does not make a valid grid.
    #[error("{place}: the workspace is not a valid grid: {error}")]
    Grid {
        /// The scenario file.
        place: String,
        /// The grid's error.
        error: GridError,
    },
    /// The Laplace solve failed.
    #[error("{place}: solving the field at t = {t}: {error}")]
    Solve {
        /// The scenario file.
        place: String,
        /// The phase time.
        t: f64,
        /// The solver's error.
        error: SolveError,
    },
}

/// A scenario with everything derived from it that does not depend on time.
#[derive(Debug)]
pub struct Problem {
    /// The validated scenario.
    pub scenario: Scenario,
    /// Where it came from (for messages).
    pub place: String,
    /// The parsed formula.
    pub formula: Formula,
    /// Its fragment audit (never `Outside` in a built problem).
    pub audit: Audit,
    /// The compiled schedule.
    pub schedule: Schedule,
    /// The workspace grid.
    pub grid: Grid,
}

impl Problem {
    /// Parses and compiles a scenario; `place` names it in messages.
    pub fn new(scenario: Scenario, place: &str) -> Result<Problem, ProblemError> {
        let place = place.to_owned();
        let (formula, spans) =
            parse_with_spans(&scenario.spec.formula).map_err(|error| ProblemError::Parse {
                place: place.clone(),
                error,
            })?;
        let audit = audit(&formula, Some(&spans));
        if audit.class == FragmentClass::Outside {
            return Err(ProblemError::Outside { place, audit });
        }
        let spec = compile_formula(&formula).map_err(|error| ProblemError::Compile {
            place: place.clone(),
            error,
        })?;
        let horizon = spec
            .goals
            .iter()
            .map(|g| g.interval[1])
            .chain(spec.constraints.iter().map(|c| c.interval[1]))
            .fold(0.0, f64::max);
        if scenario.spec.lookahead > horizon {
            return Err(ProblemError::Lookahead {
                place,
                lookahead: scenario.spec.lookahead,
                horizon,
            });
        }
        let ws = &scenario.workspace;
        let grid = Grid::new(ws.origin, ws.cell, ws.cells).map_err(|error| ProblemError::Grid {
            place: place.clone(),
            error,
        })?;
        // Keep-out regions grow by the robot's footprint and tracking bound (docs/FILTERS.md,
        // "The robot").
        let schedule =
            Schedule::new(spec, scenario.spec.lookahead).with_clearance(scenario.robot.clearance());
        Ok(Problem {
            scenario,
            place,
            formula,
            audit,
            schedule,
            grid,
        })
    }

    /// The mask of phase `key` (`t` is only used in messages).
    pub fn mask(&self, key: &PhaseKey, t: f64) -> Result<(Mask, MaskStats), ProblemError> {
        self.schedule
            .mask(&self.grid, key, t)
            .map_err(|error| ProblemError::Compile {
                place: self.place.clone(),
                error,
            })
    }
}
