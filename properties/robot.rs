//! Robot suite: the speed bound every filter respects (`filter::saturate`, `speed` in the
//! settings) and the clearance of compiled regions (a robot's footprint plus its tracking
//! bound, `Region::meets_square_within`), against independent references: `hypot` of the
//! command, the sign and size of each component, dense sampling of the step, and the
//! per-axis gap between a square and a box computed here.

use hclbf::compile::Region;
use hclbf::filter::analytic::{AxisBox, QuadraticField};
use hclbf::filter::{
    BarrierField, BarrierFilter, ClfCbfFilter, FilterSettings, PaperFilter, SafetyFilter, saturate,
};
use hclbf::stl::CmpOp;
use proptest::prelude::*;
use proptest_derive::Arbitrary;

use crate::common;

fn cfg(cases: u32) -> ProptestConfig {
    common::config("counterexamples/proptest/robot.txt", cases)
}

/// A command from tiny to far beyond any bound, some exactly zero.
fn command() -> impl Strategy<Value = [f64; 2]> {
    let c = prop_oneof![
        2 => -1e6..1e6f64,
        2 => -1.0..1.0f64,
        1 => Just(0.0),
        1 => -1e-300..1e-300f64,
    ];
    [c.clone(), c]
}

/// One speed-bound case: a command and a bound.
#[derive(Debug, Clone, Arbitrary)]
struct SpeedCase {
    #[proptest(strategy = "command()")]
    u: [f64; 2],
    #[proptest(strategy = "prop_oneof![1e-6..10.0f64, Just(0.1), Just(f64::INFINITY)]")]
    speed: f64,
}

/// A quadratic field with one unsafe box and a level below its `c*`.
#[derive(Debug, Clone, Arbitrary)]
struct FieldCase {
    #[proptest(strategy = "[-1.0..1.0f64, -1.0..1.0f64]")]
    centre: [f64; 2],
    #[proptest(strategy = "0.5..3.0f64")]
    radius: f64,
    #[proptest(strategy = "[-2.0..2.0f64, -2.0..2.0f64]")]
    box_lo: [f64; 2],
    #[proptest(strategy = "[0.05..1.0f64, 0.05..1.0f64]")]
    box_size: [f64; 2],
    #[proptest(strategy = "[-3.0..3.0f64, -3.0..3.0f64]")]
    p: [f64; 2],
    #[proptest(strategy = "command()")]
    u: [f64; 2],
    #[proptest(strategy = "prop_oneof![0.01..0.5f64, Just(0.1)]")]
    speed: f64,
    #[proptest(strategy = "prop_oneof![0.01..0.3f64, Just(0.05)]")]
    dt: f64,
    #[proptest(strategy = "0.0..1.0f64")]
    level_fraction: f64,
}

impl FieldCase {
    fn field(&self) -> QuadraticField {
        let lo = self.box_lo;
        QuadraticField::radial(
            self.centre,
            self.radius,
            vec![AxisBox {
                lo,
                hi: [lo[0] + self.box_size[0], lo[1] + self.box_size[1]],
            }],
        )
    }
}

/// The distance between a closed square and a closed box per axis (0 where they overlap),
/// computed here from the coordinates.
fn gaps(lo: [f64; 2], hi: [f64; 2], b_lo: [f64; 2], b_hi: [f64; 2]) -> [f64; 2] {
    [0, 1].map(|k| (b_lo[k] - hi[k]).max(lo[k] - b_hi[k]).max(0.0))
}

proptest! {
    #![proptest_config(cfg(2000))]

    /// `|saturate(u)| ≤ speed` always; `u` itself, bit for bit, when already within; else
    /// `u · s` with `s ∈ [0, 1]` (each component keeps its sign and shrinks) and the bound
    /// met to a few ulps from below (not needlessly slow).
    #[test]
    fn saturation_bounds_the_speed_and_keeps_the_direction(c in any::<SpeedCase>()) {
        let (v, saturated) = saturate(c.u.into(), c.speed);
        let n = c.u[0].hypot(c.u[1]);
        prop_assert!(v[0].hypot(v[1]) <= c.speed, "{v:?} exceeds {}", c.speed);
        if n <= c.speed {
            prop_assert!(!saturated);
            prop_assert_eq!(v[0].to_bits(), c.u[0].to_bits());
            prop_assert_eq!(v[1].to_bits(), c.u[1].to_bits());
        } else {
            prop_assert!(saturated);
            for (vk, uk) in v.iter().zip(c.u) {
                prop_assert!(vk.abs() <= uk.abs());
                prop_assert!(*vk == 0.0 || vk.signum() == uk.signum());
            }
            // Proportional: the cross product vanishes up to rounding.
            let cross = v[0] * c.u[1] - v[1] * c.u[0];
            prop_assert!(cross.abs() <= 1e-12 * n * c.speed, "cross {cross}");
            prop_assert!(v[0].hypot(v[1]) >= c.speed * (1.0 - 1e-12));
        }
    }

    /// The same claims where the squared-norm shortcut of `saturate` cannot decide and
    /// `hypot` must: commands within 1e-13 of the bound, and magnitudes where the squares
    /// under- or overflow (speed and command near 1e-200 or 1e200).
    #[test]
    fn saturation_at_the_bound_and_at_extreme_magnitudes(
        theta in 0.0..std::f64::consts::TAU,
        delta in prop_oneof![-1e-13..1e-13f64, Just(0.0), -1e-3..1e-3f64],
        speed in prop_oneof![1e-6..10.0f64, 1e-200..1e-190f64, 1e190..1e200f64, Just(1e-140), Just(1e140)],
    ) {
        let u = [speed * (1.0 + delta) * theta.cos(), speed * (1.0 + delta) * theta.sin()];
        let (v, saturated) = saturate(u.into(), speed);
        prop_assert!(v.iter().all(|x| x.is_finite()));
        prop_assert!(v[0].hypot(v[1]) <= speed, "{v:?} exceeds {speed}");
        if u[0].hypot(u[1]) <= speed {
            prop_assert!(!saturated);
            prop_assert_eq!(v[0].to_bits(), u[0].to_bits());
            prop_assert_eq!(v[1].to_bits(), u[1].to_bits());
        } else {
            prop_assert!(saturated);
            prop_assert!(v[0].hypot(v[1]) >= speed * (1.0 - 1e-12));
        }
    }

    /// Every filter's command respects the speed bound, at any position and for any
    /// nominal; `barrier` and `clf-cbf` keep the sampled-data guarantee with it (from a
    /// certified start the successor stays in {V ≤ c} and the step misses the unsafe box,
    /// checked by dense sampling).
    #[test]
    fn every_filter_respects_the_speed_bound(c in any::<FieldCase>()) {
        let f = c.field();
        let level = f.certified_level() * c.level_fraction;
        let s = FilterSettings::builder()
            .level(level.min(f.certified_level() - 1e-6))
            .dt(c.dt)
            .u_max(10.0)
            .speed(c.speed)
            .build()
            .unwrap();
        speed_and_step_hold(&c, &f, s)?;
    }

    /// The same claims under any valid settings (`FilterSettings`' `Arbitrary`: gains,
    /// periods, bounds, halvings and margins over their ranges, the speed bound finite or
    /// none), the level put below the field's `c*`.
    #[test]
    fn every_filter_respects_the_speed_bound_under_any_settings(
        c in any::<FieldCase>(),
        s in any::<FilterSettings>(),
    ) {
        let f = c.field();
        let level = (f.certified_level() * c.level_fraction)
            .min(f.certified_level() - 1e-6);
        let s = s.to_builder().level(level).build().unwrap();
        speed_and_step_hold(&c, &f, s)?;
    }

    /// Clearance is conservative: a cell within `clearance` (Euclidean) of a keep-out box
    /// is unsafe, and one farther than `clearance` (per axis, beyond the slack) is not; a
    /// keep-in cell is kept only when the box holds the cell grown by `clearance`.
    #[test]
    fn clearance_matches_the_gap_between_cell_and_box(
        b_lo in [-1.0..1.0f64, -1.0..1.0f64],
        b_size in [0.01..1.0f64, 0.01..1.0f64],
        lo in [-2.0..2.0f64, -2.0..2.0f64],
        side in 0.01..0.2f64,
        clearance in prop_oneof![Just(0.0), 0.0..0.3f64],
    ) {
        let b_hi = [b_lo[0] + b_size[0], b_lo[1] + b_size[1]];
        let mut r = Region::everything();
        for k in 0..2 {
            r.restrict(k, CmpOp::Ge, b_lo[k]);
            r.restrict(k, CmpOp::Le, b_hi[k]);
        }
        let hi = [lo[0] + side, lo[1] + side];
        let g = gaps(lo, hi, b_lo, b_hi);
        let slack = 1e-9 * side;
        let meets = r.meets_square_within(lo.into(), hi.into(), side, clearance);
        if g[0].hypot(g[1]) <= clearance {
            prop_assert!(meets, "gap {g:?} within {clearance} but the cell is free");
        }
        if g[0].max(g[1]) > clearance + 2.0 * slack + 1e-12 {
            prop_assert!(!meets, "gap {g:?} beyond {clearance} but the cell is unsafe");
        }
        // Keep-in: the grown cell inside the box, per axis.
        let inside = (0..2).all(|k| {
            lo[k] - clearance - slack >= b_lo[k] && hi[k] + clearance + slack <= b_hi[k]
        });
        let kept = r.contains_square_within(lo.into(), hi.into(), side, clearance);
        let near = (0..2).any(|k| {
            ((lo[k] - clearance - slack) - b_lo[k]).abs() < 1e-12
                || ((hi[k] + clearance + slack) - b_hi[k]).abs() < 1e-12
        });
        if !near {
            prop_assert_eq!(kept, inside);
        }
    }
}

/// Every filter's command at `c.p` for nominal `c.u` is within the speed bound of `s`; for
/// `barrier` and `clf-cbf` from a certified start, the step misses the unsafe box (dense
/// sampling) and ends in {V ≤ c}.
fn speed_and_step_hold(
    c: &FieldCase,
    f: &QuadraticField,
    s: FilterSettings,
) -> Result<(), TestCaseError> {
    let mut filters: Vec<Box<dyn SafetyFilter<QuadraticField>>> = vec![
        Box::new(PaperFilter::new(s)),
        Box::new(BarrierFilter::new(s, f).unwrap()),
        Box::new(ClfCbfFilter::new(s, f).unwrap()),
    ];
    for filt in filters.iter_mut() {
        let out = filt.filter(f, c.p.into(), c.u.into(), 0.0);
        let speed = out.command[0].hypot(out.command[1]);
        prop_assert!(
            speed <= s.speed(),
            "{}: |u| = {speed} > {}",
            filt.name(),
            s.speed()
        );
        if filt.name() != "paper" && f.value(c.p.into()) <= s.level() {
            let b = &f.unsafe_boxes()[0];
            for k in 0..=400 {
                let t = f64::from(k) / 400.0;
                let q = [
                    c.p[0] + t * (out.next[0] - c.p[0]),
                    c.p[1] + t * (out.next[1] - c.p[1]),
                ];
                let inside =
                    (b.lo[0]..=b.hi[0]).contains(&q[0]) && (b.lo[1]..=b.hi[1]).contains(&q[1]);
                prop_assert!(
                    !inside,
                    "{}: the step meets the unsafe box at {q:?}",
                    filt.name()
                );
            }
            prop_assert!(f.value(out.next) <= s.level() + 1e-9);
        }
    }
    Ok(())
}
