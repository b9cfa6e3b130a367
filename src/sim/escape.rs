//! The lookahead a region that appears needs (docs/FILTERS.md, "Regions that appear"): the
//! loop leaves an appearing region along its escape at the robot's speed, and must be out
//! of it (and of the robot's clearance around it) when its interval opens.
//!
//! Two bounds, the larger counts. *Geometric*: an escape step the filter leaves unchanged
//! moves `speed · dt` straight toward the nearest way out, so the distance `D` to the
//! nearest way out (1-Lipschitz, so at most `D(centre) + half a diagonal` on a cell) falls
//! by `speed · dt` per step: `ceil(D / (speed · dt))` steps from anywhere in the region.
//! *Measured*: the loop's own escape run from the centre of every cell, which also counts
//! the steps the filter on the regions that stay slowed down; those steps are counted and
//! reported, since from them on the bound is measured from cell centres, not proved. Both
//! add one control period: the escape starts at the first sample after the region enters
//! the field. A region whose lookahead is shorter than it needs is an error finding.
use crate::filter::FilterKind;
use crate::policy::PolicyKind;
use crate::problem::SolvedScenario;
use crate::scenario::PolicyConfig;

use super::{ClosedLoop, Nominal, SimOptions, straight_escape};

/// Escape steps tried from one cell before it counts as unable to leave.
pub const MAX_ESCAPE_STEPS: usize = 100_000;

/// What one appearing region needs, per phase where it is in the field.
#[derive(Clone, Debug, PartialEq)]
pub struct Lookahead {
    /// The constraint (index into the compiled specification).
    pub constraint: usize,
    /// Its interval's opening time (s).
    pub opens: f64,
    /// The time it is in the field before it opens (s): `min(lookahead, opens)`.
    pub has: f64,
    /// The time the robot needs to leave it from anywhere in it (s; ∞ if some cell cannot).
    pub needs: f64,
    /// The geometric part of `needs` (s): straight escapes the filter does not change.
    pub geometric: f64,
    /// Escape steps (from cell centres) whose command the filter changed: where the
    /// measured bound is a measurement, not a proof.
    pub modified_steps: usize,
    /// Whether `needs` is proved: no escape step modified, and one step (`speed · dt`) at
    /// most half a cell, so a step past the nearest way out ends in its cell.
    pub proved: bool,
}

/// The lookahead every appearing region of `solved` has and the one the robot needs (one
/// entry per region that appears). Empty when the scenario's filter is `none` (no escape)
/// or no region appears.
pub fn lookaheads(solved: &SolvedScenario) -> Vec<Lookahead> {
    let problem = solved.problem();
    let sc = &problem.scenario;
    let schedule = &problem.schedule;
    let mut out = Vec::new();
    if sc.filter.kind == FilterKind::None {
        return out;
    }
    let s = sc.filter.settings;
    let dt = s.dt();
    let speed = if s.speed().is_finite() {
        s.speed()
    } else {
        s.u_max()
    };
    let opts = SimOptions::stepper(sc.filter.kind, s, sc.filter.level, sc.policy.admittance);
    let cfg = PolicyConfig {
        kind: PolicyKind::Goal,
        ..sc.policy.clone()
    };
    let Ok(nominal) = Nominal::from_config(&cfg) else {
        return out;
    };
    let Ok(mut lp) = ClosedLoop::new(solved, &opts, nominal) else {
        return out;
    };
    let grid = &problem.grid;
    let half_diagonal = 0.5 * grid.cell() * std::f64::consts::SQRT_2;
    // Per constraint: (needs, geometric, modified steps), the worst over its phases.
    let mut needs_of: Vec<Option<(f64, f64, usize)>> = vec![None; schedule.spec.constraints.len()];
    for slot in 0..solved.fields().len() {
        let Some(escape) = solved.escape(slot) else {
            continue;
        };
        let distance = |p: [f64; 2]| {
            escape
                .exits
                .iter()
                .map(|e| (e[0] - p[0]).hypot(e[1] - p[1]))
                .fold(f64::INFINITY, f64::min)
        };
        // The longest escape from a cell centre, in control steps; the farthest way out.
        let (mut worst, mut farthest, mut modified) = (0usize, 0.0f64, 0usize);
        for c in 0..grid.len() {
            if escape.mask.kind(c) != crate::grid::CellKind::Free {
                continue;
            }
            let (lo, hi) = grid.cell_square(c);
            let mut p = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
            farthest = farthest.max(distance(p) + half_diagonal);
            let mut steps = 0;
            while lp.escaping(slot, p) && steps < MAX_ESCAPE_STEPS {
                match lp.filter_in(slot, p, [0.0, 0.0], 0.0) {
                    Ok(f) if f.next != p => {
                        if f.command != straight_escape(&escape.exits, p, speed) {
                            modified += 1;
                        }
                        p = f.next;
                    }
                    _ => {
                        steps = MAX_ESCAPE_STEPS;
                        break;
                    }
                }
                steps += 1;
            }
            worst = worst.max(steps);
        }
        let geometric = (farthest / (speed * dt)).ceil() * dt + dt;
        let needs = if worst >= MAX_ESCAPE_STEPS || !farthest.is_finite() {
            f64::INFINITY
        } else {
            (worst as f64 * dt + half_diagonal / speed + dt).max(geometric)
        };
        let key = &solved.fields()[slot].key;
        for (k, need) in needs_of.iter_mut().enumerate() {
            if key.active[k] && schedule.appears(k) {
                *need = Some(match *need {
                    None => (needs, geometric, modified),
                    Some((n, g, m)) => (n.max(needs), g.max(geometric), m + modified),
                });
            }
        }
    }
    for (k, need) in needs_of.iter().enumerate() {
        if let Some((needs, geometric, modified_steps)) = *need {
            let opens = schedule.spec.constraints[k].interval[0];
            out.push(Lookahead {
                constraint: k,
                opens,
                has: opens - schedule.window(k)[0],
                needs,
                geometric,
                modified_steps,
                proved: modified_steps == 0 && speed * dt <= 0.5 * grid.cell(),
            });
        }
    }
    out
}
