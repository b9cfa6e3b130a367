//! The paper's filter (Fawn & Scheutz, FMAS 2025): keep `u` if `∇V(p)ᵀu ≤ −kα V(p)`, else
//! project onto that half-space in closed form; then the speed bound (a robot's, `speed`, none
//! by default). No sampled-data check.

use super::{
    BarrierField, FilterOutput, FilterSettings, FilterStats, FilterStatus, HalfspaceProjection,
    Infeasibility, finite2, hold, project_halfspace, sanitize, successor,
};
use crate::geometry::{Point, Vector};

/// The `paper` filter. `∇V = 0` with `V > 0` makes the half-space empty: the filter then
/// reports `Infeasible { EmptyHalfspace, ZeroVelocity }` and holds the position.
#[derive(Debug, Clone)]
pub struct PaperFilter {
    settings: FilterSettings,
    stats: FilterStats,
}

impl PaperFilter {
    /// A `paper` filter (uses `k_alpha` and `dt` from the settings).
    pub fn new(settings: FilterSettings) -> Self {
        PaperFilter {
            settings,
            stats: FilterStats::default(),
        }
    }

    fn step<F: BarrierField + ?Sized>(&self, field: &F, p: Point, u: Vector) -> FilterOutput {
        let (un, nonfinite) = sanitize(u);
        if !finite2(p.coords) {
            return hold(p, u, Infeasibility::NonFinitePosition, nonfinite);
        }
        let (v, a) = field.value_and_gradient(p);
        if !(v.is_finite() && finite2(a)) {
            return hold(p, u, Infeasibility::NonFiniteField, nonfinite);
        }
        let (command, status) = match project_halfspace(un, a, -self.settings.k_alpha() * v) {
            HalfspaceProjection::Inside(x) => (x, FilterStatus::Accepted),
            HalfspaceProjection::Projected(x) => (x, FilterStatus::Projected),
            HalfspaceProjection::Empty => {
                return hold(p, u, Infeasibility::EmptyHalfspace, nonfinite);
            }
        };
        let (command, saturated) = super::saturate(command, self.settings.speed());
        let status = if saturated {
            FilterStatus::Projected
        } else {
            status
        };
        let next = successor(p, command, self.settings.dt());
        if !finite2(next.coords) {
            return hold(p, u, Infeasibility::EmptyHalfspace, nonfinite);
        }
        FilterOutput {
            command,
            next,
            intervened: nonfinite || command != u,
            status,
            nominal_was_nonfinite: nonfinite,
            halvings: 0,
            saturated,
        }
    }
}

super::time_invariant_filter!(PaperFilter, PAPER);

/// The registry's definition of `paper` ([`super::FilterKind::Paper`]).
pub(crate) struct PaperDef;

/// The one value of [`PaperDef`].
pub(crate) static PAPER: PaperDef = PaperDef;

impl super::FilterDef for PaperDef {
    fn name(&self) -> &'static str {
        "paper"
    }
    fn summary(&self) -> &'static str {
        "the paper's rule: ∇Vᵀu ≤ −kα V, closed-form projection, no velocity bound and no sampled-data check (kept as published)"
    }
    fn uses_level(&self) -> bool {
        false
    }
    fn sampled_data(&self) -> bool {
        false
    }
    fn build(
        &self,
        settings: FilterSettings,
        _field: &super::GridField<'_>,
    ) -> Result<super::LoopFilter, super::FilterError> {
        Ok(Box::new(PaperFilter::new(settings)))
    }
}

#[cfg(test)]
mod tests {
    //! The paper's rule by hand on `V = ‖p‖²` (cargo-mutants found the rule's right-hand
    //! side and the `intervened` flag unchecked by this crate's own tests; the property
    //! suites check them from the root crate).

    use super::*;
    use crate::filter::SafetyFilter;

    #[test]
    fn the_rule_keeps_or_projects_by_hand() {
        let field = crate::filter::analytic::unit_bowl();
        let s = FilterSettings::builder()
            .k_alpha(2.0)
            .dt(0.1)
            .build()
            .unwrap();
        let mut f = PaperFilter::new(s);
        // At p = (0.5, 0): V = 0.25, ∇V = (1, 0); the rule is u₀ ≤ −kα V = −0.5.
        let p = [0.5, 0.0];
        let kept = f.filter(
            &field,
            crate::geometry::Point::from(p),
            crate::geometry::vector(-0.6, 0.3),
            0.0,
        );
        assert_eq!(
            (kept.command, kept.status, kept.intervened),
            (
                crate::geometry::vector(-0.6, 0.3),
                FilterStatus::Accepted,
                false
            )
        );
        assert!((kept.next[0] - 0.44).abs() < 1e-15 && (kept.next[1] - 0.03).abs() < 1e-15);
        let projected = f.filter(
            &field,
            crate::geometry::Point::from(p),
            crate::geometry::vector(0.1, 0.3),
            0.0,
        );
        assert_eq!(projected.status, FilterStatus::Projected);
        assert!(projected.intervened);
        assert!(
            (projected.command[0] + 0.5).abs() < 1e-15 && projected.command[1] == 0.3,
            "{:?}",
            projected.command
        );
    }
}
