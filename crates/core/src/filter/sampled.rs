//! The sampled-data step: shrink a command until the straight motion over one control
//! period provably stays in the certified sublevel set and meets no unsafe region.

use super::{BarrierField, finite2};
use crate::geometry::{Point, Vector};

/// `p + u Δt`, the one successor formula used everywhere (so the point the filter
/// checked is bit-for-bit the point the loop moves to).
#[inline]
pub fn successor(p: Point, u: Vector, dt: f64) -> Point {
    Point::new(p[0] + u[0] * dt, p[1] + u[1] * dt)
}

/// Result of [`sampled_step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampledStep {
    /// The (possibly halved) command; zero when `accepted` is false.
    pub command: Vector,
    /// `successor(p, command, dt)`.
    pub next: Point,
    /// How many halvings were applied before the step passed.
    pub halvings: u32,
    /// Whether a halving passed the check (otherwise the command is zero).
    pub accepted: bool,
}

/// Slack on the recovery ceiling `V(p)`: thousands of ulps of `V ≈ 1` (1.1e-16), far below
/// any meaningful change of `V`. Safety in recovery rests on the exact segment test, which
/// the slack does not touch.
pub const RECOVERY_SLACK: f64 = 1e-12;

/// Find the largest `u · 2^-k`, `k = 0..=max_halvings`, whose step from `p` passes:
/// `field.segment_max(p, next) ≤ ceiling`, `field.value(next) ≤ ceiling` and
/// `!field.segment_meets_unsafe(p, next)`, with `ceiling = level` when `V(p) ≤ level`
/// (invariance of the certified set) and `ceiling = V(p) + RECOVERY_SLACK` otherwise (recovery from
/// outside the set, e.g. far from the goal where V rounds to nearly 1: V does not rise
/// along the step, and the exact segment test alone keeps unsafe squares untouched). If
/// none passes, the command is zero and the position is held.
///
/// The separate `value(next)` test makes the invariant hold for the very evaluation the
/// next step uses to choose its ceiling: `segment_max` and `value` may round differently
/// (by an ulp or so), and without it a step could end a few ulps above `level` and so
/// switch the next step into recovery mode.
///
/// Halving a command keeps the continuous barrier condition `∇Vᵀu ≤ α(c − V)` whenever its
/// right-hand side is non-negative, i.e. inside the certified set; and `2^-k` scaling
/// is exact in floating point.
pub fn sampled_step<F: BarrierField + ?Sized>(
    field: &F,
    p: Point,
    u: Vector,
    dt: f64,
    level: f64,
    max_halvings: u32,
) -> SampledStep {
    let v = field.value(p);
    // In recovery the ceiling is V(p) itself, and the segment maximum re-evaluates V(p) by a
    // different formula (per-patch coordinates), which can round a few ulps above
    // `field.value(p)`: without a slack every step is rejected there and the loop holds
    // still forever (found on the tabletop: all 600 steps rejected from a far start).
    let ceiling = if v <= level {
        level
    } else {
        v + RECOVERY_SLACK
    };
    let mut cmd = u;
    for k in 0..=max_halvings {
        let next = successor(p, cmd, dt);
        if finite2(next.coords)
            && field.value(next) <= ceiling
            && field.segment_max(p, next) <= ceiling
            && !field.segment_meets_unsafe(p, next)
        {
            return SampledStep {
                command: cmd,
                next,
                halvings: k,
                accepted: true,
            };
        }
        cmd = Vector::new(cmd[0] * 0.5, cmd[1] * 0.5);
    }
    SampledStep {
        command: Vector::zeros(),
        next: p,
        halvings: max_halvings,
        accepted: false,
    }
}

#[cfg(test)]
mod tests {
    //! Each of the step's three checks has the case that only it rejects: remove the check
    //! and its test fails (verified by deleting each in a scratch edit, issue 22).

    use super::*;

    /// Which one check a [`Scripted`] field makes necessary.
    #[derive(Clone, Copy)]
    enum Trap {
        /// `value` jumps by 1 past x = 0.2 while `segment_max` (another formula) does not
        /// see it: the end point's own evaluation must be checked.
        Value,
        /// `segment_max` is 1 higher for segments longer than 0.2 (V rises between the
        /// ends of a long step, as in a thin ridge).
        SegmentMax,
        /// An unsafe line x = 0.2 that V does not show (a paper-thin wall).
        Unsafe,
    }

    /// V(p) = x with the trap; c* = 1.
    struct Scripted(Trap);

    impl BarrierField for Scripted {
        fn value(&self, p: crate::geometry::Point) -> f64 {
            match self.0 {
                Trap::Value if p[0] > 0.2 => p[0] + 1.0,
                _ => p[0],
            }
        }
        fn gradient(&self, _: crate::geometry::Point) -> crate::geometry::Vector {
            crate::geometry::vector(1.0, 0.0)
        }
        fn certified_level(&self) -> f64 {
            1.0
        }
        fn segment_max(&self, a: crate::geometry::Point, b: crate::geometry::Point) -> f64 {
            let long = (b[0] - a[0]).hypot(b[1] - a[1]) > 0.2;
            let bump = if matches!(self.0, Trap::SegmentMax) && long {
                1.0
            } else {
                0.0
            };
            a[0].max(b[0]) + bump
        }
        fn segment_meets_unsafe(
            &self,
            a: crate::geometry::Point,
            b: crate::geometry::Point,
        ) -> bool {
            matches!(self.0, Trap::Unsafe) && a[0].min(b[0]) <= 0.2 && 0.2 <= a[0].max(b[0])
        }
    }

    /// From the origin (V = 0) with u = (1, 0) over 0.25 s at level 0.5: the full step ends
    /// at x = 0.25, inside the level but in the trap; the one halving ends at 0.125, clear
    /// of it. Without the trap's check the full step would pass.
    fn expect_one_halving(trap: Trap) {
        let s = sampled_step(
            &Scripted(trap),
            crate::geometry::point(0.0, 0.0),
            crate::geometry::vector(1.0, 0.0),
            0.25,
            0.5,
            4,
        );
        assert_eq!(
            s,
            SampledStep {
                command: crate::geometry::vector(0.5, 0.0),
                next: crate::geometry::point(0.125, 0.0),
                halvings: 1,
                accepted: true,
            }
        );
    }

    #[test]
    fn the_end_value_check_rejects_an_end_above_the_ceiling() {
        expect_one_halving(Trap::Value);
    }

    #[test]
    fn the_segment_max_check_rejects_a_rise_between_the_ends() {
        expect_one_halving(Trap::SegmentMax);
    }

    #[test]
    fn the_unsafe_check_rejects_a_wall_the_field_does_not_show() {
        expect_one_halving(Trap::Unsafe);
    }

    /// A halving halves both components: a diagonal step across the wall at x = 0.2 is
    /// halved once, along the same diagonal.
    #[test]
    fn a_halving_halves_both_components() {
        let s = sampled_step(
            &Scripted(Trap::Unsafe),
            crate::geometry::point(0.0, 0.0),
            crate::geometry::vector(1.0, 1.0),
            0.25,
            0.5,
            4,
        );
        assert_eq!(
            (s.accepted, s.halvings, s.command, s.next),
            (
                true,
                1,
                crate::geometry::vector(0.5, 0.5),
                crate::geometry::point(0.125, 0.125)
            )
        );
    }

    #[test]
    fn without_a_trap_the_full_step_passes() {
        // The same step on the plain field: the traps, not the geometry, cause the halving.
        struct Plain;
        impl BarrierField for Plain {
            fn value(&self, p: crate::geometry::Point) -> f64 {
                p[0]
            }
            fn gradient(&self, _: crate::geometry::Point) -> crate::geometry::Vector {
                crate::geometry::vector(1.0, 0.0)
            }
            fn certified_level(&self) -> f64 {
                1.0
            }
            fn segment_max(&self, a: crate::geometry::Point, b: crate::geometry::Point) -> f64 {
                a[0].max(b[0])
            }
            fn segment_meets_unsafe(
                &self,
                _: crate::geometry::Point,
                _: crate::geometry::Point,
            ) -> bool {
                false
            }
        }
        let s = sampled_step(
            &Plain,
            crate::geometry::point(0.0, 0.0),
            crate::geometry::vector(1.0, 0.0),
            0.25,
            0.5,
            4,
        );
        assert_eq!((s.halvings, s.next), (0, crate::geometry::point(0.25, 0.0)));
        // Recovery (V = 0.7 above the level 0.5): the ceiling is V(p) itself plus the
        // slack, so a step along the level set (V unchanged) passes whole, and one that
        // lowers V too; one that raises V is halved down to nothing.
        let s = sampled_step(
            &Plain,
            crate::geometry::point(0.7, 0.0),
            crate::geometry::vector(0.0, 1.0),
            0.25,
            0.5,
            4,
        );
        assert!(s.accepted, "along the level set");
        assert_eq!((s.halvings, s.next), (0, crate::geometry::point(0.7, 0.25)));
        let s = sampled_step(
            &Plain,
            crate::geometry::point(0.7, 0.0),
            crate::geometry::vector(-1.0, 0.0),
            0.25,
            0.5,
            4,
        );
        assert_eq!(
            (s.halvings, s.next),
            (0, crate::geometry::point(0.7 - 0.25, 0.0))
        );
        let s = sampled_step(
            &Plain,
            crate::geometry::point(0.7, 0.0),
            crate::geometry::vector(1.0, 0.0),
            0.25,
            0.5,
            4,
        );
        assert!(!s.accepted && s.next == crate::geometry::point(0.7, 0.0));
    }

    /// `successor` is `p + u Δt` in both components (the loop moves to this very point).
    #[test]
    fn the_successor_is_p_plus_u_dt() {
        assert_eq!(
            successor(
                crate::geometry::point(1.0, 2.0),
                crate::geometry::vector(3.0, -4.0),
                0.5
            ),
            crate::geometry::point(2.5, 0.0)
        );
        assert_eq!(
            successor(
                crate::geometry::point(-1.0, 0.25),
                crate::geometry::vector(0.5, 0.5),
                2.0
            ),
            crate::geometry::point(0.0, 1.25)
        );
    }
}
