//! Goal-seeking, random and closure-backed policies.

use super::{Policy, PolicyError, check, check_positive};
use crate::grid::generate::SplitMix64;
use crate::{Point, Vector};

/// `F = K (x_goal − x) − D v`, optionally saturated at `‖F‖ ≤ f_max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalPolicy {
    k: f64,
    d: f64,
    f_max: f64,
}

impl GoalPolicy {
    /// Stiffness `k > 0`, damping `d ≥ 0`, no saturation.
    pub fn new(k: f64, d: f64) -> Result<Self, PolicyError> {
        check_positive("k", k)?;
        check("d", d, d.is_finite() && d >= 0.0, "a finite number ≥ 0")?;
        Ok(GoalPolicy {
            k,
            d,
            f_max: f64::INFINITY,
        })
    }
    /// Saturate the force at norm `f_max > 0`.
    pub fn with_saturation(mut self, f_max: f64) -> Result<Self, PolicyError> {
        check(
            "f_max",
            f_max,
            f_max > 0.0 && !f_max.is_nan(),
            "a number > 0",
        )?;
        self.f_max = f_max;
        Ok(self)
    }
}

impl Policy for GoalPolicy {
    fn name(&self) -> &str {
        "goal"
    }
    fn force(&mut self, p: Point, v: Vector, _t: f64, goal: Point) -> Vector {
        let f = [
            self.k * (goal[0] - p[0]) - self.d * v[0],
            self.k * (goal[1] - p[1]) - self.d * v[1],
        ];
        let n = f[0].hypot(f[1]);
        if n > self.f_max {
            crate::Vector::from([f[0] * self.f_max / n, f[1] * self.f_max / n])
        } else {
            crate::Vector::from(f)
        }
    }
}

/// Uniform forces in the box `[−f_max, f_max]²` from a SplitMix64 stream (the same
/// generator as `grid::gen`, so runs are reproducible across platforms from the seed).
#[derive(Debug, Clone)]
pub struct RandomPolicy {
    rng: SplitMix64,
    f_max: f64,
}

impl RandomPolicy {
    /// Bound `f_max` finite and > 0; `seed` fixes the stream.
    pub fn new(f_max: f64, seed: u64) -> Result<Self, PolicyError> {
        check_positive("f_max", f_max)?;
        Ok(RandomPolicy {
            rng: SplitMix64::new(seed),
            f_max,
        })
    }
    fn unit(&mut self) -> f64 {
        // 53 random bits → [0, 1), then [−1, 1).
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

impl Policy for RandomPolicy {
    fn name(&self) -> &str {
        "random"
    }
    fn force(&mut self, _p: Point, _v: Vector, _t: f64, _goal: Point) -> Vector {
        crate::vector(self.unit() * self.f_max, self.unit() * self.f_max)
    }
}

/// A policy backed by a closure: the hook for learned policies (wrap the model's
/// inference call). Box it as `Box<dyn Policy>` to choose policies at run time.
pub struct FnPolicy<F> {
    name: String,
    f: F,
}

impl<F> FnPolicy<F>
where
    F: FnMut(Point, Vector, f64, Point) -> Vector,
{
    /// A policy named `name` computing `f(p, v, t, goal)`.
    pub fn new(name: impl Into<String>, f: F) -> Self {
        FnPolicy {
            name: name.into(),
            f,
        }
    }
}

impl<F> Policy for FnPolicy<F>
where
    F: FnMut(Point, Vector, f64, Point) -> Vector,
{
    fn name(&self) -> &str {
        &self.name
    }
    fn force(&mut self, p: Point, v: Vector, t: f64, goal: Point) -> Vector {
        (self.f)(p, v, t, goal)
    }
}

impl<F> std::fmt::Debug for FnPolicy<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FnPolicy")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::Admittance;

    #[test]
    fn goal_force_is_spring_damper() {
        let mut g = GoalPolicy::new(2.0, 0.5).unwrap();
        // 2 (1 − 0, 3 − 1) − 0.5 (1, −2) = (1.5, 5).
        assert_eq!(
            g.force(
                crate::point(0.0, 1.0),
                crate::vector(1.0, -2.0),
                0.0,
                crate::point(1.0, 3.0)
            ),
            crate::vector(1.5, 5.0)
        );
        let mut s = g.with_saturation(1.0).unwrap();
        let f = s.force(
            crate::point(0.0, 0.0),
            crate::vector(0.0, 0.0),
            0.0,
            crate::point(3.0, 4.0),
        );
        assert!((f[0] - 0.6).abs() < 1e-15 && (f[1] - 0.8).abs() < 1e-15);
        assert!(GoalPolicy::new(0.0, 1.0).is_err() && GoalPolicy::new(1.0, -1.0).is_err());
    }

    #[test]
    fn admittance_scales_force() {
        let a = Admittance::new(0.5).unwrap();
        let mut g = GoalPolicy::new(1.0, 0.0).unwrap();
        assert_eq!(
            a.nominal(
                &mut g,
                crate::point(0.0, 0.0),
                crate::vector(0.0, 0.0),
                0.0,
                crate::point(2.0, -4.0)
            ),
            crate::vector(1.0, -2.0)
        );
        assert!(Admittance::new(f64::NAN).is_err());
    }

    #[test]
    fn random_is_bounded_and_reproducible() {
        let mut a = RandomPolicy::new(3.0, 7).unwrap();
        let mut b = RandomPolicy::new(3.0, 7).unwrap();
        let mut c = RandomPolicy::new(3.0, 8).unwrap();
        let z = [0.0, 0.0];
        let xs: Vec<_> = (0..1000)
            .map(|_| a.force(z.into(), z.into(), 0.0, z.into()))
            .collect();
        let ys: Vec<_> = (0..1000)
            .map(|_| b.force(z.into(), z.into(), 0.0, z.into()))
            .collect();
        let zs: Vec<_> = (0..1000)
            .map(|_| c.force(z.into(), z.into(), 0.0, z.into()))
            .collect();
        assert_eq!(xs, ys);
        assert_ne!(xs, zs);
        assert!(xs.iter().flatten().all(|x| x.abs() <= 3.0));
        // Roughly uniform: the mean of 2000 draws on [−3, 3) is within 4σ (σ = √3/√2000).
        let mean: f64 = xs.iter().flatten().sum::<f64>() / 2000.0;
        assert!(mean.abs() < 4.0 * 3f64.sqrt() / 2000f64.sqrt(), "{mean}");
    }

    #[test]
    fn learned_hook_boxes() {
        let mut p: Box<dyn Policy> = Box::new(FnPolicy::new("model", |p: Point, _v, _t, _g| {
            crate::vector(-p[0], -p[1])
        }));
        assert_eq!(p.name(), "model");
        assert_eq!(
            p.force(
                crate::point(1.0, 2.0),
                Vector::zeros(),
                0.0,
                Point::origin()
            ),
            crate::vector(-1.0, -2.0)
        );
    }
}
