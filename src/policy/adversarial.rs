//! Adversarial policies: the worst nominal commands a safety filter should survive.

use super::{Policy, PolicyError, check_positive};
use crate::field::Field;
use crate::filter::BarrierField;
use crate::grid::CellKind;
use crate::{Point, Vector};

/// Full force `f_max` toward the nearest of a fixed set of targets (typically the
/// unsafe cell centres, see [`unsafe_centres`]). Zero force exactly on a target.
#[derive(Debug, Clone, PartialEq)]
pub struct TowardNearestUnsafe {
    targets: Vec<[f64; 2]>,
    f_max: f64,
    buckets: Buckets,
}

/// The targets sorted into a uniform grid of buckets over their bounding box, so the
/// nearest one is found by searching rings of buckets around the query instead of every
/// target (the maze has ~600 unsafe cells and the loop asks at every step).
#[derive(Debug, Clone, PartialEq)]
struct Buckets {
    lo: [f64; 2],
    size: [f64; 2],
    n: [usize; 2],
    /// Target indices per bucket, row-major, each list in increasing order.
    cells: Vec<Vec<u32>>,
}

impl Buckets {
    fn new(targets: &[[f64; 2]]) -> Buckets {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for t in targets {
            for k in 0..2 {
                lo[k] = lo[k].min(t[k]);
                hi[k] = hi[k].max(t[k]);
            }
        }
        let side = ((targets.len() as f64 / 4.0).sqrt().ceil() as usize).clamp(1, 256);
        let n = [side, side];
        let size = [0, 1].map(|k| ((hi[k] - lo[k]) / side as f64).max(f64::MIN_POSITIVE));
        let mut cells = vec![Vec::new(); side * side];
        let mut b = Buckets {
            lo,
            size,
            n,
            cells: Vec::new(),
        };
        for (i, t) in targets.iter().enumerate() {
            let [bi, bj] = b.bucket(*t);
            cells[bj * side + bi].push(i as u32);
        }
        b.cells = cells;
        b
    }

    /// The bucket of `p`, clamped to the grid of buckets.
    fn bucket(&self, p: [f64; 2]) -> [usize; 2] {
        [0, 1].map(|k| {
            let x = ((p[k] - self.lo[k]) / self.size[k]).floor();
            if x.is_nan() || x < 0.0 {
                0
            } else {
                (x as usize).min(self.n[k] - 1)
            }
        })
    }

    /// Index of the target nearest to `p` by `d2`, the lowest index among equals (what a
    /// scan in order with `min_by` returns).
    fn nearest(&self, targets: &[[f64; 2]], p: [f64; 2]) -> usize {
        let d2 = |q: &[f64; 2]| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
        let [bi, bj] = self.bucket(p);
        let mut best: Option<(f64, usize)> = None;
        for r in 0.. {
            let (i0, i1) = (bi.saturating_sub(r), (bi + r).min(self.n[0] - 1));
            let (j0, j1) = (bj.saturating_sub(r), (bj + r).min(self.n[1] - 1));
            for j in j0..=j1 {
                for i in i0..=i1 {
                    // Only the ring: inner buckets were searched before.
                    if r > 0 && i != i0 && i != i1 && j != j0 && j != j1 {
                        continue;
                    }
                    if r > 0 && (i.abs_diff(bi) < r && j.abs_diff(bj) < r) {
                        continue;
                    }
                    for &t in &self.cells[j * self.n[0] + i] {
                        let t = t as usize;
                        let d = d2(&targets[t]);
                        let better = match best {
                            None => true,
                            Some((bd, bt)) => d.total_cmp(&bd).then(t.cmp(&bt)).is_lt(),
                        };
                        if better {
                            best = Some((d, t));
                        }
                    }
                }
            }
            let all = i0 == 0 && j0 == 0 && i1 == self.n[0] - 1 && j1 == self.n[1] - 1;
            if all {
                break;
            }
            if let Some((bd, _)) = best {
                // A target not searched yet lies beyond a side of the searched rectangle
                // that is not the bounding box's edge: at least that far from `p`.
                let mut gap = f64::INFINITY;
                if i0 > 0 {
                    gap = gap.min(p[0] - (self.lo[0] + i0 as f64 * self.size[0]));
                }
                if i1 < self.n[0] - 1 {
                    gap = gap.min(self.lo[0] + (i1 + 1) as f64 * self.size[0] - p[0]);
                }
                if j0 > 0 {
                    gap = gap.min(p[1] - (self.lo[1] + j0 as f64 * self.size[1]));
                }
                if j1 < self.n[1] - 1 {
                    gap = gap.min(self.lo[1] + (j1 + 1) as f64 * self.size[1] - p[1]);
                }
                // A relative margin far above the rounding of `d2` and of the bucket
                // edges, so an equal or nearer target is never skipped.
                if gap > 0.0 && gap * gap * (1.0 - 1e-9) > bd * (1.0 + 1e-9) + 1e-300 {
                    break;
                }
            }
        }
        best.map_or(0, |(_, t)| t)
    }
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
        let buckets = Buckets::new(&targets);
        Ok(TowardNearestUnsafe {
            targets,
            f_max,
            buckets,
        })
    }
}

/// Centres of the unsafe cells of `field`.
pub fn unsafe_centres(field: &Field) -> Vec<[f64; 2]> {
    (0..field.grid().len())
        .filter(|&i| field.kinds()[i] == CellKind::Unsafe)
        .map(|i| field.grid().center(i).into())
        .collect()
}

impl Policy for TowardNearestUnsafe {
    fn name(&self) -> &str {
        "adversarial-nearest"
    }
    fn force(&mut self, p: Point, _v: Vector, _t: f64, _goal: Point) -> Vector {
        let q = self.targets[self.buckets.nearest(&self.targets, p.into())];
        crate::Vector::from(full_force([q[0] - p[0], q[1] - p[1]], self.f_max))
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
    fn force(&mut self, p: Point, _v: Vector, _t: f64, _goal: Point) -> Vector {
        crate::Vector::from(full_force(
            <[f64; 2]>::from(self.field.gradient(p)),
            self.f_max,
        ))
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
    use proptest::prelude::*;

    proptest! {
        /// The bucket search picks the same target as a scan of every target in order
        /// with `min_by` (the first of equals), for clustered, spread and duplicated
        /// targets and queries inside and far outside their bounding box.
        #[test]
        fn bucket_search_equals_the_linear_scan(
            targets in prop::collection::vec(
                prop_oneof![
                    [-1.0..1.0f64, -1.0..1.0f64],
                    [0.0..0.01f64, 0.0..0.01f64],
                    prop::sample::select(vec![[0.5, 0.5], [0.0, 0.0], [0.25, -0.5]]),
                ],
                1..300,
            ),
            queries in prop::collection::vec(
                prop_oneof![[-1.2..1.2f64, -1.2..1.2f64], [-50.0..50.0f64, -50.0..50.0f64]],
                1..20,
            ),
        ) {
            let b = Buckets::new(&targets);
            for p in queries {
                let d2 = |q: &[f64; 2]| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
                let scan = targets
                    .iter()
                    .enumerate()
                    .min_by(|a, b| d2(a.1).total_cmp(&d2(b.1)))
                    .map(|(i, _)| i)
                    .unwrap();
                prop_assert_eq!(b.nearest(&targets, p), scan, "query {:?}", p);
            }
        }
    }

    /// Two targets at the same distance in different buckets, the later-visited bucket
    /// holding the lower index: the scan's choice (the first in order) must win.
    #[test]
    fn bucket_search_breaks_ties_as_the_scan_does() {
        let mut targets = vec![[-1.0, 0.0], [1.0, 0.0]];
        targets.extend((0..60).map(|k| [-3.0 + 0.1 * f64::from(k), 3.0]));
        let b = Buckets::new(&targets);
        assert!(b.n[0] > 2, "several buckets per side");
        assert_eq!(b.nearest(&targets, [0.0, 0.0]), 0);
    }

    #[test]
    fn nearest_target_is_chosen() {
        let mut a = TowardNearestUnsafe::new(vec![[10.0, 0.0], [0.0, 2.0]], 3.0).unwrap();
        let f = a.force(
            crate::point(0.0, 0.0),
            crate::Vector::from([0.0; 2]),
            0.0,
            crate::Point::from([0.0; 2]),
        );
        assert_eq!(f, crate::vector(0.0, 3.0));
        assert_eq!(
            a.force(
                crate::point(0.0, 2.0),
                crate::Vector::from([0.0; 2]),
                0.0,
                crate::Point::from([0.0; 2])
            ),
            crate::vector(0.0, 0.0)
        );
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
        let g = a.force(
            crate::point(1.0, 1.0),
            crate::Vector::from([0.0; 2]),
            0.0,
            crate::Point::from([0.0; 2]),
        );
        assert!((g[0] - 2f64.sqrt()).abs() < 1e-15 && (g[1] - 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(
            a.force(
                crate::point(0.0, 0.0),
                crate::Vector::from([0.0; 2]),
                0.0,
                crate::Point::from([0.0; 2])
            ),
            crate::vector(0.0, 0.0)
        );
    }
}
