//! The closed loop on one field alone, `u = α F(p, v, t, goal)`, `ũ = filter(p, u, t)`,
//! `p ← p + ũ Δt`, with the object's velocity taken as the applied command (rigid grasp,
//! kinematic model): no scenario, no phases, no checker. The property suites and the
//! learned-policy tests run filters on analytic and grid fields with it; the scenario-level
//! loop is [`super::ClosedLoop`].

use crate::filter::{BarrierField, FilterOutput, SafetyFilter};
use crate::policy::{Admittance, Policy};

/// One step of a run on a single field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldLoopStep {
    /// Time at the start of the step (`k Δt`).
    pub t: f64,
    /// Position at the start of the step.
    pub p: [f64; 2],
    /// The nominal velocity `α F`.
    pub nominal: [f64; 2],
    /// The filter's output; `out.next` is the next position.
    pub out: FilterOutput,
}

/// Run `steps` steps from `p0` toward `goal`. The next position is always the filter's
/// `out.next` (the point it checked).
pub fn run_field_loop<F, S, P>(
    field: &F,
    filter: &mut S,
    policy: &mut P,
    admittance: Admittance,
    p0: [f64; 2],
    goal: [f64; 2],
    steps: usize,
) -> Vec<FieldLoopStep>
where
    F: BarrierField + ?Sized,
    S: SafetyFilter<F> + ?Sized,
    P: Policy + ?Sized,
{
    let dt = filter.settings().dt();
    let mut p = p0;
    let mut v = [0.0, 0.0];
    let mut trace = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * dt;
        let nominal = admittance.nominal(policy, p.into(), v.into(), t, goal.into());
        let out = filter.filter(field, p.into(), nominal, t);
        trace.push(FieldLoopStep {
            t,
            p,
            nominal: <[f64; 2]>::from(nominal),
            out,
        });
        p = out.next.into();
        v = out.command.into();
    }
    trace
}
