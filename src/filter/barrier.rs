//! The `barrier` filter: a pure barrier on the certified sublevel set `{V ≤ c}`, `c < c*`.
//! Constraint `∇V(p)ᵀu ≤ α (c − V(p))`, closed-form projection, then the sampled-data step.

use super::Fallback;
use super::{
    BarrierField, FilterError, FilterOutput, FilterSettings, FilterStats, FilterStatus,
    HalfspaceProjection, Infeasibility, SafetyFilter, check_level, finite2, hold,
    project_halfspace, sampled_step, sanitize,
};

/// The `barrier` filter. Away from obstacles (`V` well below `c`) the constraint is slack
/// and the policy's command passes unchanged.
#[derive(Debug, Clone)]
pub struct BarrierFilter {
    settings: FilterSettings,
    stats: FilterStats,
}

impl BarrierFilter {
    /// A `barrier` filter for fields like `field`: fails unless `level ≤ c* − margin`.
    pub fn new<F: BarrierField + ?Sized>(
        settings: FilterSettings,
        field: &F,
    ) -> Result<Self, FilterError> {
        check_level(&settings, field)?;
        Ok(BarrierFilter {
            settings,
            stats: FilterStats::default(),
        })
    }

    fn step<F: BarrierField + ?Sized>(&self, field: &F, p: [f64; 2], u: [f64; 2]) -> FilterOutput {
        let s = &self.settings;
        let (un, nonfinite) = sanitize(u);
        if !finite2(p) {
            return hold(p, u, Infeasibility::NonFinitePosition, nonfinite);
        }
        if check_level(s, field).is_err() {
            return hold(p, u, Infeasibility::LevelNotCertified, nonfinite);
        }
        let v = field.value(p);
        let a = field.gradient(p);
        if !(v.is_finite() && finite2(a)) {
            return hold(p, u, Infeasibility::NonFiniteField, nonfinite);
        }
        let (cont, status) = match project_halfspace(un, a, s.alpha() * (s.level() - v)) {
            HalfspaceProjection::Inside(x) => (x, FilterStatus::Accepted),
            HalfspaceProjection::Projected(x) => (x, FilterStatus::Projected),
            HalfspaceProjection::Empty => {
                // Outside the certified set at a critical point of V: no continuous
                // command helps, but holding the position is still checked below.
                (
                    [0.0, 0.0],
                    FilterStatus::Infeasible {
                        reason: Infeasibility::EmptyHalfspace,
                        fallback: Fallback::ZeroVelocity,
                    },
                )
            }
        };
        let st = sampled_step(
            field,
            p,
            cont,
            s.dt(),
            s.level(),
            s.margin(),
            s.max_halvings(),
        );
        let status = if st.accepted {
            status
        } else {
            FilterStatus::Infeasible {
                reason: Infeasibility::StepRejected,
                fallback: Fallback::ZeroVelocity,
            }
        };
        FilterOutput {
            command: st.command,
            next: st.next,
            intervened: nonfinite || st.command != u,
            status,
            nominal_was_nonfinite: nonfinite,
            halvings: if st.accepted { st.halvings } else { 0 },
        }
    }
}

impl<F: BarrierField + ?Sized> SafetyFilter<F> for BarrierFilter {
    fn name(&self) -> &'static str {
        "barrier"
    }
    fn settings(&self) -> &FilterSettings {
        &self.settings
    }
    fn filter(&mut self, field: &F, p: [f64; 2], u: [f64; 2], _t: f64) -> FilterOutput {
        let out = self.step(field, p, u);
        self.stats.record(&out);
        out
    }
    fn stats(&self) -> FilterStats {
        self.stats
    }
}
