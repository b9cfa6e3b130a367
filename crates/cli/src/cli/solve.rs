//! `hclbf solve`: the field of one phase of a scenario, as the solved scenario holds it (every
//! phase solved in schedule order, warm-started: the field the loop, the prover and `certify`
//! read for that phase, not a separate cold solve).

use std::path::PathBuf;

use hclbf::io::{npy_f64, npy_kinds, write_field_json};
use hclbf::{CellKind, PhaseField, Problem, SolvedScenario, stall_cells};
use serde_json::json;

use super::{Outcome, beside, load_problem, write_file, write_files};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// One JSON document: geometry, phase, kinds, V and log W.
    Json,
    /// NumPy arrays of shape (ny, nx): V in OUT, log W and kinds (0 free, 1 goal, 2
    /// unsafe) beside it with OUT's extension replaced (f.npy: f.log_w.npy, f.kinds.npy);
    /// the three are written as a set.
    Npy,
}

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// The time (seconds) whose phase to solve.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    at: f64,
    /// Which goal is current (0 = the first by deadline).
    #[arg(long, default_value_t = 0, value_parser = super::parse_index, allow_negative_numbers = true)]
    goal: usize,
    /// Write the field here (written whole or not at all).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,
}

/// Checks `--at` and `--goal` against the problem, before anything is solved.
pub fn check_phase_args(problem: &Problem, at: f64, goal: usize) -> anyhow::Result<()> {
    if !(at.is_finite() && at >= 0.0) {
        anyhow::bail!("--at {at}: give a time in seconds, finite and >= 0");
    }
    let goals = problem.schedule.spec.goals.len();
    if goal >= goals {
        anyhow::bail!("--goal {goal}: the specification has {goals} goal(s), numbered from 0");
    }
    Ok(())
}

/// The field of the phase at (`at`, `goal`) of the solved scenario: the field the loop, the
/// prover and `certify` use for that phase (`check_phase_args` checked both).
pub fn phase_at(solved: &SolvedScenario, at: f64, goal: usize) -> anyhow::Result<&PhaseField> {
    solved.field_at(at, goal).ok_or_else(|| {
        anyhow::anyhow!("--at {at} --goal {goal}: no phase of the schedule is active then")
    })
}

/// The phase description used in JSON outputs.
pub fn phase_json(problem: &Problem, phase: &PhaseField, at: f64) -> serde_json::Value {
    let spec = &problem.schedule.spec;
    json!({
        "t": at,
        "goal": phase.key.goal,
        "goal_formula": spec.goals[phase.key.goal].source,
        "active": spec.constraints.iter().zip(&phase.key.active)
            .filter(|(_, on)| **on).map(|(c, _)| c.source.clone()).collect::<Vec<_>>(),
        "goal_cells_requested": phase.mask_stats.goal_cells_requested,
        "goal_cells_overruled": phase.mask_stats.goal_cells_overruled,
    })
}

pub fn run(args: Args) -> anyhow::Result<Outcome> {
    if let Some(out) = &args.out {
        super::check_out_file(out, "--out")?;
    }
    let problem = load_problem(&args.scenario)?;
    check_phase_args(&problem, args.at, args.goal)?;
    let solved = SolvedScenario::solve(problem)?;
    let problem = solved.problem();
    let phase = phase_at(&solved, args.at, args.goal)?;
    let field = &phase.field;
    let stalls = stall_cells(field);
    let s = &phase.stats;
    let solver = json!({
        "solver": s.solver,
        "iterations": s.iterations,
        "relative_residual": s.relative_residual,
        "deep_rounds": s.deep_rounds,
        "deep_cells": s.deep_cells,
        "unreachable_free_cells": s.unreachable.len(),
        "unresolved_cells": s.unresolved.len(),
        "stall_cells": stalls.len(),
    });
    let [nx, ny] = field.grid().shape();
    if let Some(out) = &args.out {
        match args.format {
            Format::Json => {
                // Streamed into memory (no `Value` per cell), then written whole.
                let mut doc = Vec::with_capacity(48 * nx * ny);
                write_field_json(
                    &mut doc,
                    field,
                    &problem.scenario.name,
                    &phase_json(problem, phase, args.at),
                    &solver,
                )?;
                write_file(out, &doc)?;
            }
            Format::Npy => {
                // One set: a V file beside stale log W or kinds would mislead.
                write_files(&[
                    (out, &npy_f64(&[ny, nx], field.values())),
                    (
                        &beside(out, ".log_w.npy"),
                        &npy_f64(&[ny, nx], field.log_w()),
                    ),
                    (
                        &beside(out, ".kinds.npy"),
                        &npy_kinds(&[ny, nx], field.kinds()),
                    ),
                ])?;
            }
        }
    }
    let count = |k: CellKind| field.kinds().iter().filter(|&&c| c == k).count();
    println!(
        "scenario:  {} ({})",
        problem.scenario.name,
        args.scenario.display()
    );
    println!(
        "grid:      {nx} x {ny} cells of {} m from ({}, {})",
        field.grid().cell(),
        field.grid().origin()[0],
        field.grid().origin()[1]
    );
    println!(
        "phase:     t = {}, goal {} `{}`, {} active constraint(s)",
        args.at,
        phase.key.goal,
        problem.schedule.spec.goals[phase.key.goal].source,
        phase.key.active.iter().filter(|a| **a).count()
    );
    println!(
        "cells:     {} free, {} goal ({} overruled by unsafe), {} unsafe",
        count(CellKind::Free),
        count(CellKind::Goal),
        phase.mask_stats.goal_cells_overruled,
        count(CellKind::Unsafe)
    );
    println!(
        "solver:    {} in {} iterations, relative residual {:.1e}; {} cells refined in log space",
        s.solver, s.iterations, s.relative_residual, s.deep_cells
    );
    println!(
        "checks:    {} stall cells, {} free cells with no path to the goal, {} unresolved",
        stalls.len(),
        s.unreachable.len(),
        s.unresolved.len()
    );
    if let Some(out) = &args.out {
        println!("wrote:     {}", out.display());
    }
    Ok(Outcome::Ok)
}
