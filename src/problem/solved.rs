//! A scenario with every phase of its schedule solved exactly once: the one value the field
//! audit, the closed loop, the prover, certification, the pictures and the replays read, so
//! that they all see the same field for the same phase and no command solves a phase twice.
//!
//! Order and warm starts are fixed: for every goal in order, for every phase of that goal's
//! schedule, a key not solved yet is solved, warm-started from the field solved last (the
//! first cold). A warm start changes the last bits of a field (the solve stops at a
//! tolerance, not at the exact solution), so this order is part of every result: closed-loop
//! runs, counterexample files and replays are bit for bit those of this order. A key whose
//! mask is cell for cell that of a key solved before (a goal the automaton visits twice, a
//! region that changes no cell) is not solved again: it shares that field.

use std::cell::Cell;
use std::sync::Arc;

use super::{Problem, ProblemError};
use crate::compile::{MaskStats, PhaseKey};
use crate::field::Field;
use crate::solve::{LaplaceSolver, Multigrid, SolveStats};

thread_local! {
    /// Phase solves made on this thread, over every [`SolvedScenario`]: a thread-wide count,
    /// so a test can tell that a command solved nothing beyond the scenario it was given.
    static SOLVES_ON_THIS_THREAD: Cell<usize> = const { Cell::new(0) };
}

/// The solved field of one phase key.
#[derive(Clone, Debug)]
pub struct PhaseField {
    /// The phase.
    pub key: PhaseKey,
    /// The field, shared with every other key whose mask is the same cell for cell (a
    /// goal visited twice, a region that changes no cell): solved once.
    pub field: Arc<Field>,
    /// How the solve went.
    pub stats: SolveStats,
    /// Goal-cell counts of the mask.
    pub mask_stats: MaskStats,
}

/// One phase of the schedule (a stretch of time for one goal), where its field is.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Entry {
    goal: usize,
    index: usize,
    t0: f64,
    t1: f64,
    slot: usize,
}

/// One phase of the schedule as a view into a [`SolvedScenario`]: a stretch of time for one
/// goal and the field it reads (shared with every other phase of the same key).
#[derive(Clone, Copy, Debug)]
pub struct SolvedPhase<'a> {
    /// Current goal.
    pub goal: usize,
    /// Position in that goal's phase list ([`crate::compile::Schedule::phases`]).
    pub index: usize,
    /// Start time (s).
    pub t0: f64,
    /// End time (s, may be ∞).
    pub t1: f64,
    /// Index of its field in [`SolvedScenario::fields`] (the loop's `SimStep::phase`).
    pub slot: usize,
    /// Its solved field.
    pub solved: &'a PhaseField,
}

impl<'a> SolvedPhase<'a> {
    /// The phase key.
    pub fn key(&self) -> &'a PhaseKey {
        &self.solved.key
    }

    /// The field.
    pub fn field(&self) -> &'a Field {
        &self.solved.field
    }

    /// `goal g phase i (t in [t0, t1])`.
    pub fn label(&self) -> String {
        format!(
            "goal {} phase {} (t in [{}, {}])",
            self.goal, self.index, self.t0, self.t1
        )
    }
}

/// A [`Problem`] with every phase of its schedule solved exactly once (see the module
/// documentation for the order and the warm starts). Immutable: what was solved is what
/// every reader sees.
#[derive(Debug)]
pub struct SolvedScenario {
    problem: Problem,
    /// One per distinct key, in the order solved.
    fields: Vec<PhaseField>,
    /// The schedule's phases, goal by goal, each pointing at its field.
    phases: Vec<Entry>,
    solves: usize,
    /// Per field (same index), the escape from its appearing regions (docs/FILTERS.md,
    /// "Regions that appear").
    escapes: Vec<Option<Escape>>,
}

/// Solves phase `key` with the default solver, warm-started from `warm` if given. Private
/// to this module: [`SolvedScenario::solve`] is the only caller, so nothing else solves.
fn solve_phase(
    problem: &Problem,
    key: &PhaseKey,
    t: f64,
    warm: Option<&Field>,
) -> Result<PhaseField, ProblemError> {
    let (mask, mask_stats) = problem.mask(key, t)?;
    solve_mask(problem, key, t, mask, mask_stats, warm)
}

/// Solves a phase whose mask is built.
fn solve_mask(
    problem: &Problem,
    key: &PhaseKey,
    t: f64,
    mask: crate::grid::Mask,
    mask_stats: MaskStats,
    warm: Option<&Field>,
) -> Result<PhaseField, ProblemError> {
    SOLVES_ON_THIS_THREAD.with(|n| n.set(n.get() + 1));
    let solution =
        Multigrid::default()
            .solve(&mask, warm)
            .map_err(|error| ProblemError::Solve {
                place: problem.place.clone(),
                t,
                error,
            })?;
    Ok(PhaseField {
        key: key.clone(),
        field: Arc::new(solution.field),
        stats: solution.stats,
        mask_stats,
    })
}

/// The escape from the regions of a phase that appear (docs/FILTERS.md, "Regions that
/// appear"): which cells they alone make unsafe, where they can be left, and the field the
/// escape is filtered on (the phase without them: the regions that stay are its unsafe
/// cells, the appearing ones free space).
#[derive(Clone, Debug)]
pub struct Escape {
    /// `Schedule::escape_mask`: free where only appearing regions make the phase unsafe,
    /// goal where the phase is free, unsafe where a region stays.
    pub mask: crate::grid::Mask,
    /// Centres of the goal cells of `mask` next to one of its free cells: the ways out.
    pub exits: Vec<[f64; 2]>,
    field: EscapeField,
}

#[derive(Clone, Debug)]
enum EscapeField {
    /// The field of another phase whose key is this phase's without the appearing regions.
    Phase(usize),
    /// That key's field, solved for the escape (cold).
    Own(Box<Field>),
}

/// The escape of phase `key` (`None` without appearing regions with cells of their own);
/// `fields` are the phases solved so far, whose field is reused when one has the key the
/// escape needs.
fn solve_escape(
    problem: &Problem,
    key: &PhaseKey,
    t: f64,
    fields: &[PhaseField],
) -> Result<Option<Escape>, ProblemError> {
    let schedule = &problem.schedule;
    let Some(mask) = schedule.escape_mask(&problem.grid, key) else {
        return Ok(None);
    };
    use crate::grid::CellKind;
    if mask.count(CellKind::Free) == 0 {
        return Ok(None);
    }
    let grid = &problem.grid;
    let exits = (0..grid.len())
        .filter(|&c| {
            mask.kind(c) == CellKind::Goal
                && grid.neighbors(c).any(|n| mask.kind(n) == CellKind::Free)
        })
        .map(|c| {
            let (lo, hi) = grid.cell_square(c);
            [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])]
        })
        .collect();
    let stay = PhaseKey {
        active: key
            .active
            .iter()
            .enumerate()
            .map(|(k, &on)| on && !schedule.appears(k))
            .collect(),
        goal: key.goal,
    };
    let field = match fields.iter().position(|f| f.key == stay) {
        Some(i) => EscapeField::Phase(i),
        None => EscapeField::Own(Box::new(Arc::unwrap_or_clone(
            solve_phase(problem, &stay, t, None)?.field,
        ))),
    };
    Ok(Some(Escape { mask, exits, field }))
}

impl SolvedScenario {
    /// Solves every phase of every goal of `problem`: each distinct mask once, in schedule
    /// order, warm-started from the field solved last.
    pub fn solve(problem: Problem) -> Result<SolvedScenario, ProblemError> {
        let mut fields: Vec<PhaseField> = Vec::new();
        let mut phases = Vec::new();
        let mut solves = 0;
        let mut first_t0 = Vec::new();
        let mut last_solved: Option<Arc<Field>> = None;
        for goal in 0..problem.schedule.spec.goals.len() {
            for (index, ph) in problem.schedule.phases(goal).into_iter().enumerate() {
                let slot = match fields.iter().position(|f| f.key == ph.key) {
                    Some(slot) => slot,
                    None => {
                        let (mask, mask_stats) = problem.mask(&ph.key, ph.t0)?;
                        // A key whose mask an earlier key has, cell for cell, shares that
                        // key's field: the same Laplace problem, solved once.
                        let same = fields
                            .iter()
                            .find(|f| f.field.kinds() == mask.kinds())
                            .map(|f| (Arc::clone(&f.field), f.stats.clone()));
                        let pf = match same {
                            Some((field, stats)) => PhaseField {
                                key: ph.key.clone(),
                                field,
                                stats,
                                mask_stats,
                            },
                            None => {
                                // From the field solved last, not the one used last: a
                                // repeated key does not change the start of the next solve.
                                let warm = last_solved.as_deref();
                                let solved =
                                    solve_mask(&problem, &ph.key, ph.t0, mask, mask_stats, warm)?;
                                solves += 1;
                                last_solved = Some(Arc::clone(&solved.field));
                                solved
                            }
                        };
                        first_t0.push(ph.t0);
                        fields.push(pf);
                        fields.len() - 1
                    }
                };
                phases.push(Entry {
                    goal,
                    index,
                    t0: ph.t0,
                    t1: ph.t1,
                    slot,
                });
            }
        }
        // After every phase, so that a key the escape needs is solved once, with the
        // phases, and the phases' order and warm starts are untouched; a key no phase has
        // is solved cold.
        let mut escapes = Vec::with_capacity(fields.len());
        for (f, &t0) in fields.iter().zip(&first_t0) {
            let e = solve_escape(&problem, &f.key, t0, &fields)?;
            solves += usize::from(matches!(
                e,
                Some(Escape {
                    field: EscapeField::Own(_),
                    ..
                })
            ));
            escapes.push(e);
        }
        Ok(SolvedScenario {
            problem,
            fields,
            phases,
            solves,
            escapes,
        })
    }

    /// The escape of field `slot`'s appearing regions; `None` when none is in its phase.
    pub fn escape(&self, slot: usize) -> Option<&Escape> {
        self.escapes.get(slot).and_then(Option::as_ref)
    }

    /// The field the escape of field `slot` is filtered on (its phase without the regions
    /// that appear).
    pub fn escape_field(&self, slot: usize) -> Option<&Field> {
        self.escape(slot).map(|e| match &e.field {
            EscapeField::Phase(i) => &self.fields[*i].field,
            EscapeField::Own(f) => f.as_ref(),
        })
    }

    /// The problem (scenario, formula, schedule, grid).
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The solved fields, one per distinct phase key, in the order solved (the loop's
    /// phase index is a position here).
    pub fn fields(&self) -> &[PhaseField] {
        &self.fields
    }

    /// Index in [`SolvedScenario::fields`] of the field of `key`.
    pub fn index(&self, key: &PhaseKey) -> Option<usize> {
        self.fields.iter().position(|f| f.key == *key)
    }

    /// The field of the phase active at `t` with goal `goal` current (clamped to the last
    /// goal); `None` only for a time before 0 whose key no phase has.
    pub fn field_at(&self, t: f64, goal: usize) -> Option<&PhaseField> {
        let key = self.problem.schedule.key_at(t, goal);
        self.index(&key).map(|i| &self.fields[i])
    }

    /// The schedule's phases, goal by goal and in time order within a goal (a key that
    /// recurs appears once per stretch of time, sharing its field).
    pub fn phases(&self) -> impl ExactSizeIterator<Item = SolvedPhase<'_>> + '_ {
        self.phases.iter().map(|e| self.view(e))
    }

    /// Phase `i` of [`SolvedScenario::phases`].
    pub fn phase(&self, i: usize) -> Option<SolvedPhase<'_>> {
        self.phases.get(i).map(|e| self.view(e))
    }

    fn view(&self, e: &Entry) -> SolvedPhase<'_> {
        SolvedPhase {
            goal: e.goal,
            index: e.index,
            t0: e.t0,
            t1: e.t1,
            slot: e.slot,
            solved: &self.fields[e.slot],
        }
    }

    /// How many phase solves building this scenario took: one per distinct key, plus one
    /// for the field of an escape whose key (a phase without its appearing regions) no
    /// phase has.
    pub fn solves(&self) -> usize {
        self.solves
    }

    /// Phase solves made so far by the calling thread, over every [`SolvedScenario`] it
    /// built. A command given a `SolvedScenario` that leaves this count unchanged solved
    /// nothing on its own (the tests pin that for certify, prove, simulate and audit).
    pub fn solves_on_this_thread() -> usize {
        SOLVES_ON_THIS_THREAD.with(Cell::get)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    /// A keep-out box in the field over [1.5, 12] on the way to the goal, another over
    /// [0, 30]: the phases of goal 0 are A, B, A, C (A recurs after B).
    const RECURRING: &str = r#"
name = "recurring"
[workspace]
x = [-0.40, 0.40]
y = [-0.40, 0.40]
cell = 0.04
[spec]
lookahead = 2.5
formula = """
F[0,30](x >= 0.25 & x <= 0.35 & y >= -0.05 & y <= 0.05)
& G[4,12] !(x >= -0.05 & x <= 0.10 & y >= -0.20 & y <= 0.20)
& G[0,30] !(x >= -0.25 & x <= -0.15 & y >= 0.15 & y <= 0.35)
"""
"#;

    /// A goal visited twice (a sequence back to its first box) has two keys and one mask:
    /// solved once, the field shared.
    #[test]
    fn keys_with_the_same_mask_share_one_solve() {
        let sc = Scenario::from_toml(
            r#"name = "back"
[workspace]
x = [-0.4, 0.4]
y = [-0.4, 0.4]
cell = 0.02
[spec]
formula = "F[0,20]((x >= -0.3 & x <= -0.2 & y >= 0.2 & y <= 0.3) & F[0,20]((x >= 0.2 & x <= 0.3 & y >= -0.3 & y <= -0.2) & F[0,20](x >= -0.3 & x <= -0.2 & y >= 0.2 & y <= 0.3)))"
"#,
            "back",
        )
        .unwrap();
        let problem = Problem::new(sc, "back").unwrap();
        let before = SolvedScenario::solves_on_this_thread();
        let solved = SolvedScenario::solve(problem).unwrap();
        assert_eq!(solved.fields().len(), 3, "one key per goal");
        assert_eq!(solved.solves(), 2);
        assert_eq!(SolvedScenario::solves_on_this_thread() - before, 2);
        let f = solved.fields();
        assert!(Arc::ptr_eq(&f[0].field, &f[2].field));
        assert_eq!(f[2].key.goal, 2);
        assert!(!Arc::ptr_eq(&f[0].field, &f[1].field));
    }

    #[test]
    fn every_key_solved_once_in_schedule_order_warm_from_the_last_solved() {
        let sc = Scenario::from_toml(RECURRING, "recurring").unwrap();
        let problem = Problem::new(sc, "recurring").unwrap();
        let keys: Vec<PhaseKey> = problem
            .schedule
            .phases(0)
            .into_iter()
            .map(|p| p.key)
            .collect();
        assert_eq!(keys.len(), 4);
        assert_eq!(keys[0], keys[2]);
        let before = SolvedScenario::solves_on_this_thread();
        let solved = SolvedScenario::solve(problem).unwrap();
        assert_eq!(solved.solves(), 3);
        assert_eq!(SolvedScenario::solves_on_this_thread() - before, 3);
        let order: Vec<&PhaseKey> = solved.fields().iter().map(|f| &f.key).collect();
        assert_eq!(order, [&keys[0], &keys[1], &keys[3]]);
        let slots: Vec<usize> = solved.phases().map(|p| p.slot).collect();
        assert_eq!(slots, [0, 1, 0, 2]);
        // The third field is warm-started from the second (solved last), not from the
        // first (used last): solved again that way it comes out bit for bit the same.
        let pb = solved.problem();
        let again = solve_phase(pb, &keys[3], 30.0, Some(&solved.fields()[1].field)).unwrap();
        assert_eq!(again.field.log_w(), solved.fields()[2].field.log_w());
        let first = solve_phase(pb, &keys[0], 0.0, None).unwrap();
        assert_eq!(first.field.log_w(), solved.fields()[0].field.log_w());
    }
}
