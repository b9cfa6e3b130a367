//! The `clf-cbf` filter: the QP
//!
//! ```text
//! minimise ‖ũ − u‖² + ρ s²   over (ũ, s)
//! s.t.     ∇Vᵀũ ≤ α (c − V)          (hard barrier)
//!          ∇Vᵀũ ≤ −kα V + s,  s ≥ 0  (soft Lyapunov decrease)
//!          |ũ_i| ≤ u_max             (velocity bound)
//! ```
//! solved exactly in closed form over the faces of its feasible polygon (`super::qp`),
//! then the sampled-data step. Clarabel solves the same QP in `properties/projection.rs`
//! as the independent reference (and did here until its per-solve overhead — timers, a
//! 10×10 KKT factorisation — was measured at half of `hclbf certify examples/maze.toml`).

use super::{
    BarrierField, Fallback, FilterError, FilterOutput, FilterSettings, FilterStats, FilterStatus,
    Infeasibility, check_level, finite2, hold, sanitize,
};
use crate::geometry::{Point, Vector};

/// Relative tolerance to which the QP solution must satisfy the (row-normalised) hard
/// barrier: the closed form's vertices and edge minimisers satisfy it to a few ulps; 1e-7
/// is the bound the filter has promised since it used an interior-point solver (whose
/// feasibility tolerance was 1e-8). The sampled-data step, not this tolerance, carries the
/// safety guarantee.
pub const QP_BARRIER_TOL: f64 = 1e-7;

/// The `clf-cbf` filter.
#[derive(Debug, Clone)]
pub struct ClfCbfFilter {
    settings: FilterSettings,
    stats: FilterStats,
    /// The QP's solution of the last [`ClfCbfFilter::solve`] that reached it, before the
    /// clamp: the tests pin that the velocity-bound rows, not the clamp, bound it.
    #[cfg(test)]
    unclamped: Option<[f64; 2]>,
}

impl ClfCbfFilter {
    /// A `clf-cbf` filter for fields like `field`: fails unless `level ≤ c* − margin`.
    pub fn new<F: BarrierField + ?Sized>(
        settings: FilterSettings,
        field: &F,
    ) -> Result<Self, FilterError> {
        check_level(&settings, field)?;
        Ok(ClfCbfFilter {
            settings,
            stats: FilterStats::default(),
            #[cfg(test)]
            unclamped: None,
        })
    }

    /// Solve the QP for gradient `a`, value `v`, nominal `u`. Returns the velocity part and
    /// the decision, or the infeasibility (with the fallback command).
    fn solve(&mut self, a: Vector, v: f64, u: Vector) -> (Vector, FilterStatus) {
        #[cfg(test)]
        {
            self.unclamped = None;
        }
        let s = self.settings;
        let m = s.u_max();
        let b_bar = s.alpha() * (s.level() - v);
        let b_lyap = -s.k_alpha() * v;
        let dot = a[0] * u[0] + a[1] * u[1];
        let in_box = u[0].abs() <= m && u[1].abs() <= m;
        if in_box && dot <= b_bar && dot <= b_lyap {
            // s = 0 and ũ = u is feasible with zero cost: the optimum, returned bit-exact.
            return (u, FilterStatus::Accepted);
        }
        let descent = Vector::new(-m * sign(a[0]), -m * sign(a[1]));
        // min over the box of ∇Vᵀũ is −u_max ‖∇V‖₁.
        if -m * (a[0].abs() + a[1].abs()) > b_bar {
            return (
                descent,
                FilterStatus::Infeasible {
                    reason: Infeasibility::BarrierBoundIncompatible,
                    fallback: Fallback::BoxDescent,
                },
            );
        }
        let failed = FilterStatus::Infeasible {
            reason: Infeasibility::SolverFailed,
            fallback: Fallback::BoxDescent,
        };
        let Some(x) = super::qp::clf_cbf_qp(a.into(), b_bar, b_lyap, s.rho(), m, u.into()) else {
            return (descent, failed);
        };
        #[cfg(test)]
        {
            self.unclamped = Some(x);
        }
        // Clamp: a candidate may exceed the box by the few ulps its feasibility test allows.
        let x = Vector::new(x[0].clamp(-m, m), x[1].clamp(-m, m));
        let sc = a[0].abs().max(a[1].abs());
        let (an, inv) = if sc > 0.0 {
            ([a[0] / sc, a[1] / sc], 1.0 / sc)
        } else {
            ([a[0], a[1]], 1.0)
        };
        let viol = an[0] * x[0] + an[1] * x[1] - b_bar * inv;
        if !(finite2(x) && viol <= QP_BARRIER_TOL * (1.0 + (b_bar * inv).abs() + m)) {
            return (descent, failed);
        }
        (x, FilterStatus::Projected)
    }

    fn step<F: BarrierField + ?Sized>(&mut self, field: &F, p: Point, u: Vector) -> FilterOutput {
        let s = self.settings;
        let (un, nonfinite) = sanitize(u);
        if !finite2(p.coords) {
            return hold(p, u, Infeasibility::NonFinitePosition, nonfinite);
        }
        if check_level(&s, field).is_err() {
            return hold(p, u, Infeasibility::LevelNotCertified, nonfinite);
        }
        let (v, a) = field.value_and_gradient(p);
        if !(v.is_finite() && finite2(a)) {
            return hold(p, u, Infeasibility::NonFiniteField, nonfinite);
        }
        let (cont, status) = self.solve(a, v, un);
        super::checked_output(field, &s, p, u, cont, status, nonfinite)
    }
}

fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

super::time_invariant_filter!(ClfCbfFilter, CLF_CBF);

/// The registry's definition of `clf-cbf` ([`super::FilterKind::ClfCbf`]).
pub(crate) struct ClfCbfDef;

/// The one value of [`ClfCbfDef`].
pub(crate) static CLF_CBF: ClfCbfDef = ClfCbfDef;

impl super::FilterDef for ClfCbfDef {
    fn name(&self) -> &'static str {
        "clf-cbf"
    }
    fn summary(&self) -> &'static str {
        "a QP solved exactly (closed form): the hard barrier, a soft Lyapunov decrease and the velocity bound u_max, then the sampled-data step"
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
        Ok(Box::new(ClfCbfFilter::new(settings, field)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::analytic::{AxisBox, QuadraticField};
    use proptest::prelude::*;

    proptest! {
        /// Whenever the QP's solution is returned (`Projected`), the velocity-bound rows
        /// hold it in the box before the clamp: |ũᵢ| ≤ u_max up to the closed form's
        /// feasibility slack (1e-12 relative, `filter::qp`; 1e-7 (1 + u_max), the
        /// QP_BARRIER_TOL scale, is far above it). The clamp after the QP would hide rows
        /// that were dropped (issue 22: only the reference QP caught it).
        #[test]
        fn the_velocity_rows_bound_the_solution_before_the_clamp(
            a in (-10.0..10.0f64, -10.0..10.0f64),
            v in 0.0..0.5f64,
            u in (-5.0..5.0f64, -5.0..5.0f64),
            u_max in 0.05..2.0f64,
        ) {
            let field = QuadraticField::radial(
                [0.0, 0.0],
                1.0,
                vec![AxisBox { lo: [1.0, -1.0], hi: [2.0, 1.0] }],
            );
            let s = FilterSettings::builder().level(0.5).u_max(u_max).build().unwrap();
            let mut f = ClfCbfFilter::new(s, &field).unwrap();
            let (x, status) = f.solve(crate::geometry::vector(a.0, a.1), v, crate::geometry::vector(u.0, u.1));
            if status == FilterStatus::Projected {
                let raw = f.unclamped.expect("a projected solution went through the QP");
                let tol = 1e-7 * (1.0 + u_max);
                prop_assert!(
                    raw[0].abs() <= u_max + tol && raw[1].abs() <= u_max + tol,
                    "QP solution {raw:?} outside the box of {u_max} (returned {x:?})"
                );
            }
        }
    }

    #[test]
    fn a_large_nominal_is_bounded_by_the_rows() {
        // ∇V = (1, 0) at V = 0.25, level 0.5: the barrier allows ∇Vᵀũ ≤ α·0.25; a nominal
        // (0, 10) far outside the box |ũᵢ| ≤ 1 is projected by the rows onto ũ₂ = 1.
        let field = crate::filter::analytic::unit_bowl();
        let s = FilterSettings::builder()
            .level(0.5)
            .u_max(1.0)
            .build()
            .unwrap();
        let mut f = ClfCbfFilter::new(s, &field).unwrap();
        let (_, status) = f.solve(
            crate::geometry::vector(1.0, 0.0),
            0.25,
            crate::geometry::vector(0.0, 10.0),
        );
        assert_eq!(status, FilterStatus::Projected);
        let raw = f.unclamped.unwrap();
        assert!((raw[1] - 1.0).abs() <= 1e-7, "{raw:?}");
    }
}
