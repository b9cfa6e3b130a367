//! Adversarial policies: the worst nominal commands a safety filter should survive.

use super::{Policy, PolicyError, check_positive};
use crate::field::Field;
use crate::filter::BarrierField;
use crate::grid::CellKind;

/// Full force `f_max` toward the nearest of a fixed set of targets (typically the
/// unsafe cell centres, see [`unsafe_centres`]). Zero force exactly on a target.
#[derive(Debug, Clone, PartialEq)]
pub struct TowardNearestUnsafe {
    targets: Vec<[f64; 2]>,
    f_max: f64,
}

impl TowardNearestUnsafe {
    /// `targets` non-empty and finite, `f_max` finite and > 0.
    pub fn new(targets: Vec<[f64; 2]>, f_max: f64) -> Result<Self, PolicyError> {
        check_positive("f_max", f_max)?;
        if targets.is_empty() {
            return Err(PolicyError::NoTargets);
        }
        if let Some(t) = targets.iter().flatten().find(|x| !x.is_finite()) {
            return Err(PolicyError::InvalidParameter {
                name: "targets",
                value: *t,
                requirement: "finite coordinates",
            });
        }
        Ok(TowardNearestUnsafe { targets, f_max })
    }
}

/// Centres of the unsafe cells of `field`.
pub fn unsafe_centres(field: &Field) -> Vec<[f64; 2]> {
    (0..field.grid().len())
        .filter(|&i| field.kinds()[i] == CellKind::Unsafe)
        .map(|i| field.grid().center(i))
        .collect()
}

impl Policy for TowardNearestUnsafe {
    fn name(&self) -> &str {
        "adversarial-nearest"
    }
    fn force(&mut self, p: [f64; 2], _v: [f64; 2], _t: f64, _goal: [f64; 2]) -> [f64; 2] {
        let d2 = |q: &[f64; 2]| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
        let q = self
            .targets
            .iter()
            .min_by(|a, b| d2(a).total_cmp(&d2(b)))
            .expect("non-empty by construction");
        full_force([q[0] - p[0], q[1] - p[1]], self.f_max)
    }
}

/// Full force `f_max` along `∇V(p)`: the direction that raises V fastest, the worst
/// for a barrier. Zero where `∇V = 0`.
#[derive(Debug, Clone, Copy)]
pub struct AlongGradient<'a, F: ?Sized> {
    field: &'a F,
    f_max: f64,
}

impl<'a, F: BarrierField + ?Sized> AlongGradient<'a, F> {
    /// `f_max` finite and > 0.
    pub fn new(field: &'a F, f_max: f64) -> Result<Self, PolicyError> {
        check_positive("f_max", f_max)?;
        Ok(AlongGradient { field, f_max })
    }
}

impl<F: BarrierField + ?Sized> Policy for AlongGradient<'_, F> {
    fn name(&self) -> &str {
        "adversarial-gradient"
    }
    fn force(&mut self, p: [f64; 2], _v: [f64; 2], _t: f64, _goal: [f64; 2]) -> [f64; 2] {
        full_force(self.field.gradient(p), self.f_max)
    }
}

/// Force `f_max` along `d`; zero where `d` is zero or its norm is not finite.
fn full_force(d: [f64; 2], f_max: f64) -> [f64; 2] {
    let n = d[0].hypot(d[1]);
    if n > 0.0 && n.is_finite() {
        [d[0] / n * f_max, d[1] / n * f_max]
    } else {
        [0.0, 0.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::analytic::QuadraticField;

    #[test]
    fn nearest_target_is_chosen() {
        let mut a = TowardNearestUnsafe::new(vec![[10.0, 0.0], [0.0, 2.0]], 3.0).unwrap();
        let f = a.force([0.0, 0.0], [0.0; 2], 0.0, [0.0; 2]);
        assert_eq!(f, [0.0, 3.0]);
        assert_eq!(a.force([0.0, 2.0], [0.0; 2], 0.0, [0.0; 2]), [0.0, 0.0]);
        assert_eq!(
            TowardNearestUnsafe::new(vec![], 1.0),
            Err(PolicyError::NoTargets)
        );
    }

    #[test]
    fn gradient_adversary_follows_grad() {
        // V = ‖p‖²: ∇V(1, 1) ∝ (1, 1).
        let f = QuadraticField::radial([0.0, 0.0], 1.0, vec![]);
        let mut a = AlongGradient::new(&f, 2.0).unwrap();
        let g = a.force([1.0, 1.0], [0.0; 2], 0.0, [0.0; 2]);
        assert!((g[0] - 2f64.sqrt()).abs() < 1e-15 && (g[1] - 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(a.force([0.0, 0.0], [0.0; 2], 0.0, [0.0; 2]), [0.0, 0.0]);
    }
}
