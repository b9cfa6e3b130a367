//! A scenario taken through the pipeline: parsed formula, compiled schedule, grid
//! ([`Problem`]); and the same with every phase of its schedule solved once
//! ([`SolvedScenario`], the only place a phase is solved).

mod solved;

pub use solved::{PhaseField, SolvedPhase, SolvedScenario};

use crate::compile::{CompileError, MaskStats, PhaseKey, Schedule, compile_formula};
use crate::grid::{Grid, GridError, Mask};
use crate::scenario::{Scenario, short_number};
use crate::solve::SolveError;
use crate::stl::{Audit, Formula, FragmentClass, ParseError, audit, parse_with_spans};

/// The most distinct phases (fields) a scenario may have.
pub const MAX_PHASES: usize = 256;

/// The most cells over all phases of a scenario (2²⁵: 8 phases of the largest grid, 2048²).
pub const MAX_PHASE_CELLS: usize = 1 << 25;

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
    /// The phase automaton has more distinct phases than [`MAX_PHASES`], or more cells
    /// over all of them than [`MAX_PHASE_CELLS`]: each is a field solved and kept.
    #[error(
        "{place}: the specification makes {phases} distinct phases of {cells} cells each ({} cells in all); the limit is {} phases and {} cells over all phases (each phase is a field solved and held in memory): use fewer constraints with distinct intervals or fewer goals, or a coarser `workspace.cell`",
        phases * cells, MAX_PHASES, MAX_PHASE_CELLS
    )]
    TooManyPhases {
        /// The scenario file.
        place: String,
        /// Distinct phase keys of the schedule.
        phases: usize,
        /// Cells of the grid.
        cells: usize,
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
    /// A start point (a `[[start]]` or `--start`) lies outside the workspace or, at t = 0,
    /// inside a region the specification forbids: every run from it would be unsafe at
    /// its first sample.
    #[error("{place}: {name} = ({}, {}) {why}", short_number(p[0]), short_number(p[1]))]
    Start {
        /// The scenario file.
        place: String,
        /// The start as the user named it: `start[k]` or `--start`.
        name: String,
        /// The point.
        p: [f64; 2],
        /// Where it lies and the fix.
        why: String,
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
        let horizon = spec.horizon();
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
        // Bounded work and memory before any solve: every distinct key is a field.
        let mut keys = std::collections::HashSet::new();
        for goal in 0..schedule.spec.goals.len() {
            for ph in schedule.phases(goal) {
                keys.insert(ph.key);
                if keys.len() > MAX_PHASES {
                    break;
                }
            }
        }
        if keys.len() > MAX_PHASES || keys.len() * grid.len() > MAX_PHASE_CELLS {
            return Err(ProblemError::TooManyPhases {
                place,
                phases: keys.len(),
                cells: grid.len(),
            });
        }
        let problem = Problem {
            scenario,
            place,
            formula,
            audit,
            schedule,
            grid,
        };
        for (k, &p) in problem.scenario.starts.iter().enumerate() {
            problem.check_start(p, &format!("start[{k}]"))?;
        }
        Ok(problem)
    }

    /// Checks a start point: strictly inside the workspace, and at t = 0 in no closed square
    /// of a cell the specification makes unsafe (the specification's own cells: no
    /// lookahead, no robot clearance, as the trajectory checker judges the first sample).
    /// `name` is how the user wrote it (`start[0]`, `--start`).
    pub fn check_start(&self, p: [f64; 2], name: &str) -> Result<(), ProblemError> {
        let err = |why: String| ProblemError::Start {
            place: self.place.clone(),
            name: name.to_owned(),
            p,
            why,
        };
        let (lo, hi) = (self.grid.origin(), self.grid.upper());
        let inside = |k: usize| p[k].is_finite() && lo[k] < p[k] && p[k] < hi[k];
        if !(inside(0) && inside(1)) {
            return Err(err(format!(
                "lies outside the workspace [{}, {}] x [{}, {}] (or on its border); give a start inside it",
                short_number(lo[0]),
                short_number(hi[0]),
                short_number(lo[1]),
                short_number(hi[1])
            )));
        }
        let spec = Schedule::new(self.schedule.spec.clone(), 0.0);
        let (mask, _) = spec.mask_unchecked(&self.grid, &spec.key_at(0.0, 0));
        // The cells whose closed squares hold p (one, or two to four on a cell border),
        // among the cell containing p and its neighbours.
        let around = |k: usize| {
            let i = ((p[k] - lo[k]) / self.grid.cell()).floor() as usize;
            i.saturating_sub(1)..=(i + 1).min(self.grid.shape()[k] - 1)
        };
        for i in around(0) {
            for j in around(1) {
                let Some(idx) = self.grid.index2(i, j) else {
                    continue;
                };
                let (a, b) = self.grid.cell_square(idx);
                let holds = (0..2).all(|k| a[k] <= p[k] && p[k] <= b[k]);
                if holds && mask.kind(idx) == crate::grid::CellKind::Unsafe {
                    return Err(err(format!(
                        "lies in the cell [{}, {}] x [{}, {}], which the specification makes unsafe at t = 0 (an obstacle, or outside a keep-in box); move the start into a free cell",
                        short_number(a[0]),
                        short_number(b[0]),
                        short_number(a[1]),
                        short_number(b[1])
                    )));
                }
            }
        }
        Ok(())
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
