//! The `barrier` filter: a pure barrier on the certified sublevel set `{V ≤ c}`, `c < c*`.
//! Constraint `∇V(p)ᵀu ≤ α (c − V(p))`, closed-form projection, then the sampled-data step.

use super::Fallback;
use super::{
    BarrierField, FilterError, FilterOutput, FilterSettings, FilterStats, FilterStatus,
    HalfspaceProjection, Infeasibility, check_level, finite2, hold, project_halfspace, sanitize,
};
use crate::geometry::{Point, Vector};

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

    fn step<F: BarrierField + ?Sized>(&self, field: &F, p: Point, u: Vector) -> FilterOutput {
        let s = &self.settings;
        let (un, nonfinite) = sanitize(u);
        if !finite2(p.coords) {
            return hold(p, u, Infeasibility::NonFinitePosition, nonfinite);
        }
        if check_level(s, field).is_err() {
            return hold(p, u, Infeasibility::LevelNotCertified, nonfinite);
        }
        let (v, a) = field.value_and_gradient(p);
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
                    Vector::zeros(),
                    FilterStatus::Infeasible {
                        reason: Infeasibility::EmptyHalfspace,
                        fallback: Fallback::ZeroVelocity,
                    },
                )
            }
        };
        super::checked_output(field, s, p, u, cont, status, nonfinite)
    }
}

super::time_invariant_filter!(BarrierFilter, BARRIER);

/// The registry's definition of `barrier` ([`super::FilterKind::Barrier`]).
pub(crate) struct BarrierDef;

/// The one value of [`BarrierDef`].
pub(crate) static BARRIER: BarrierDef = BarrierDef;

impl super::FilterDef for BarrierDef {
    fn name(&self) -> &'static str {
        "barrier"
    }
    fn summary(&self) -> &'static str {
        "∇Vᵀu ≤ α (c − V) on the certified set {V ≤ c}, closed-form projection, then the sampled-data step"
    }
    fn uses_level(&self) -> bool {
        true
    }
    fn sampled_data(&self) -> bool {
        true
    }
    fn build(
        &self,
        settings: FilterSettings,
        field: &super::GridField<'_>,
    ) -> Result<super::LoopFilter, FilterError> {
        Ok(Box::new(BarrierFilter::new(settings, field)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::SafetyFilter;
    use crate::filter::analytic::QuadraticField;

    fn field() -> QuadraticField {
        // V = ‖p‖², c* = 1 (box at distance 1).
        crate::filter::analytic::unit_bowl()
    }

    #[test]
    fn level_must_be_below_certified_level() {
        let f = field();
        let s = FilterSettings::builder().level(1.0).build().unwrap();
        assert!(matches!(
            BarrierFilter::new(s, &f),
            Err(FilterError::LevelNotCertified { .. })
        ));
        let s = FilterSettings::builder().level(0.999).build().unwrap();
        assert!(BarrierFilter::new(s, &f).is_ok());
        let none = QuadraticField::radial([0.0, 0.0], 1.0, vec![]);
        assert!(matches!(
            BarrierFilter::new(s, &none),
            Err(FilterError::FieldLevelNotFinite(_))
        ));
    }

    #[test]
    fn stats_count_decisions() {
        let f = field();
        let s = FilterSettings::builder()
            .level(0.5)
            .dt(0.1)
            .build()
            .unwrap();
        let mut b = BarrierFilter::new(s, &f).unwrap();
        let p = [0.5, 0.0];
        // ∇V = (1, 0), α (c − V) = 0.25: (0.1, 0) is kept, (5, 0) projected to (0.25, 0).
        let o1 = b.filter(
            &f,
            crate::geometry::Point::from(p),
            crate::geometry::vector(0.1, 0.0),
            0.0,
        );
        assert_eq!(
            (o1.command, o1.status),
            (crate::geometry::vector(0.1, 0.0), FilterStatus::Accepted)
        );
        let o2 = b.filter(
            &f,
            crate::geometry::Point::from(p),
            crate::geometry::vector(5.0, 0.0),
            0.0,
        );
        assert_eq!(
            (o2.command, o2.status),
            (crate::geometry::vector(0.25, 0.0), FilterStatus::Projected)
        );
        let o3 = b.filter(
            &f,
            crate::geometry::Point::from(p),
            crate::geometry::vector(f64::NAN, 0.0),
            0.0,
        );
        assert!(o3.nominal_was_nonfinite && o3.command == crate::geometry::vector(0.0, 0.0));
        let st = SafetyFilter::<QuadraticField>::stats(&b);
        assert_eq!(
            (st.steps, st.accepted, st.projected, st.nonfinite_nominal),
            (3, 2, 1, 1)
        );
    }
}
