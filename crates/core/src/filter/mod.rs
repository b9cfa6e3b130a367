//! Safety filters: given a position `p`, a nominal velocity `u` (from a policy through the
//! admittance map) and the time, return the command actually applied.
//!
//! Three filters implement [`SafetyFilter`]:
//! - [`PaperFilter`] (`paper`): the paper's rule, `∇Vᵀu ≤ −kα V`, closed-form projection,
//!   no velocity bound, no sampled-data check (kept as published, so the harness can show
//!   where it fails);
//! - [`BarrierFilter`] (`barrier`): `∇Vᵀu ≤ α (c − V)` for a level `c` below the certified
//!   level `c*`, closed-form projection, then the sampled-data step;
//! - [`ClfCbfFilter`] (`clf-cbf`): a QP (solved exactly in closed form) with the hard barrier, a soft Lyapunov
//!   decrease and a velocity bound, then the sampled-data step.
//!
//! No filter returns a non-finite command. A non-finite nominal command is replaced by the
//! zero command *before* filtering (so the fallback is itself filtered: for `paper` the
//! projected zero command is the field's descent direction scaled to satisfy the
//! condition exactly), flagged in [`FilterOutput::nominal_was_nonfinite`] and counted.
//! See `docs/FILTERS.md` for the sampled-data theorem.
//!
//! Invariant: no I/O in this module.

pub mod analytic;
mod barrier;
mod clf_cbf;
mod error;
mod field;
mod grid_field;
mod halfspace;
mod kind;
mod paper;
mod qp;
mod sampled;
pub mod segment;
mod settings;

use crate::geometry::{Point, Vector};

pub use barrier::BarrierFilter;
pub use clf_cbf::{ClfCbfFilter, QP_BARRIER_TOL};
pub use error::FilterError;
pub use field::BarrierField;
pub use grid_field::{GridField, SQUARE_INFLATION};
pub use halfspace::{HalfspaceProjection, project_halfspace};
pub use kind::{FilterDef, FilterKind, Level, LoopFilter, UnknownKind};
pub use paper::PaperFilter;
pub use sampled::{RECOVERY_SLACK, SampledStep, sampled_step, successor};
pub use settings::{FilterSettings, FilterSettingsBuilder, defaults};

/// A safety filter, generic over the field it reads (so it can be boxed as
/// `Box<dyn SafetyFilter<Field>>`).
pub trait SafetyFilter<F: BarrierField + ?Sized> {
    /// Short name: `paper`, `barrier`, `clf-cbf`.
    fn name(&self) -> &'static str;
    /// The settings the filter was built with.
    fn settings(&self) -> &FilterSettings;
    /// Filter the nominal velocity `u` at position `p` and time `t` (the current filters
    /// are time-invariant; `t` is part of the interface for time-varying ones).
    fn filter(&mut self, field: &F, p: Point, u: Vector, t: f64) -> FilterOutput;
    /// Counters since construction.
    fn stats(&self) -> FilterStats;
}

/// What a filter returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterOutput {
    /// The velocity to apply. Always finite.
    pub command: Vector,
    /// The successor `p + command · Δt`, computed exactly as the filter checked it (use
    /// this point, not a recomputation, to keep the sampled-data guarantee bit-for-bit).
    /// Equal to `p` when `p` is not finite.
    pub next: Point,
    /// Whether `command` differs from the nominal `u`.
    pub intervened: bool,
    /// The filter's decision.
    pub status: FilterStatus,
    /// The nominal had a NaN or infinite component and was replaced by zero before
    /// filtering.
    pub nominal_was_nonfinite: bool,
    /// How many times the sampled-data step halved the command (0 for `paper`).
    pub halvings: u32,
    /// The filter's command exceeded the speed bound and was scaled onto it (before the
    /// sampled-data step, which may halve it further).
    pub saturated: bool,
}

/// The filter's decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FilterStatus {
    /// The (finite) nominal satisfied the filter's constraints and was kept.
    Accepted,
    /// The nominal was replaced by the solution of the filter's projection / QP, or scaled
    /// onto the speed bound.
    Projected,
    /// No command satisfies the constraints (or they could not be evaluated);
    /// `fallback` says what was applied instead.
    Infeasible {
        /// Why.
        reason: Infeasibility,
        /// What was applied instead.
        fallback: Fallback,
    },
}

/// Why a filter could not produce a command satisfying its constraints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Infeasibility {
    /// The position has a NaN or infinite coordinate.
    NonFinitePosition,
    /// The field returned a NaN or infinite value or gradient at `p`.
    NonFiniteField,
    /// `∇V(p) = 0` and the constraint's right-hand side is negative: the half-space is
    /// empty (or the projection overflowed).
    EmptyHalfspace,
    /// The field's certified level `c*` is not above the filter's level `c` plus margin.
    LevelNotCertified,
    /// `clf-cbf`: the hard barrier and the velocity bound have no common point.
    BarrierBoundIncompatible,
    /// `clf-cbf`: the QP solve found no optimum satisfying the hard constraints (not expected:
    /// the closed form is exact; kept as a guard against rounding).
    SolverFailed,
    /// Sampled-data step: no halving of the command gave a safe step.
    StepRejected,
}

/// What a filter applied when its constraints were infeasible.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fallback {
    /// Zero velocity: the position is held.
    ZeroVelocity,
    /// `−u_max · sign(∇V)`: the point of the velocity box that decreases `V` fastest
    /// (then checked by the sampled-data step like any command).
    BoxDescent,
}

/// Counters of a filter since construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FilterStats {
    /// Calls to `filter`.
    pub steps: u64,
    /// Steps with status `Accepted`.
    pub accepted: u64,
    /// Steps with status `Projected`.
    pub projected: u64,
    /// Steps with status `Infeasible`.
    pub infeasible: u64,
    /// Steps whose nominal was non-finite.
    pub nonfinite_nominal: u64,
    /// Steps where the sampled-data check halved the command at least once.
    pub shrunk: u64,
    /// Steps whose command was scaled onto the speed bound.
    pub saturated: u64,
}

impl FilterStats {
    fn record(&mut self, out: &FilterOutput) {
        self.steps += 1;
        match out.status {
            FilterStatus::Accepted => self.accepted += 1,
            FilterStatus::Projected => self.projected += 1,
            FilterStatus::Infeasible { .. } => self.infeasible += 1,
        }
        self.nonfinite_nominal += u64::from(out.nominal_was_nonfinite);
        self.shrunk += u64::from(out.halvings > 0);
        self.saturated += u64::from(out.saturated);
    }
}

/// `SafetyFilter` for a filter struct with `settings` and `stats` fields and a
/// time-invariant `step(field, p, u)`: the trait's `filter` is that step, counted. Every
/// name is written in full, so a filter module needs no import for it.
macro_rules! time_invariant_filter {
    ($filter:ty, $def:expr) => {
        impl<F: $crate::filter::BarrierField + ?Sized> $crate::filter::SafetyFilter<F> for $filter {
            fn name(&self) -> &'static str {
                $crate::filter::FilterDef::name(&$def)
            }
            fn settings(&self) -> &$crate::filter::FilterSettings {
                &self.settings
            }
            fn filter(
                &mut self,
                field: &F,
                p: $crate::geometry::Point,
                u: $crate::geometry::Vector,
                _t: f64,
            ) -> $crate::filter::FilterOutput {
                let out = self.step(field, p, u);
                self.stats.record(&out);
                out
            }
            fn stats(&self) -> $crate::filter::FilterStats {
                self.stats
            }
        }
    };
}
pub(crate) use time_invariant_filter;

fn finite2(x: Vector) -> bool {
    x[0].is_finite() && x[1].is_finite()
}

/// Replace a non-finite nominal by zero; the flag says whether it happened.
fn sanitize(u: Vector) -> (Vector, bool) {
    if finite2(u) {
        (u, false)
    } else {
        (Vector::zeros(), true)
    }
}

/// The shared tail of the sampled-data filters: run the sampled-data step on the continuous
/// command `cont` (decided with `status`) and package the output; a rejected step holds the
/// position and reports `StepRejected`.
pub(crate) fn checked_output<F: BarrierField + ?Sized>(
    field: &F,
    s: &FilterSettings,
    p: Point,
    u: Vector,
    cont: Vector,
    status: FilterStatus,
    nonfinite: bool,
) -> FilterOutput {
    let (cont, saturated) = saturate(cont, s.speed());
    let status = match status {
        FilterStatus::Accepted if saturated => FilterStatus::Projected,
        other => other,
    };
    let st = sampled_step(field, p, cont, s.dt(), s.level(), s.max_halvings());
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
        saturated: saturated && st.accepted,
    }
}

fn check_level<F: BarrierField + ?Sized>(s: &FilterSettings, field: &F) -> Result<(), FilterError> {
    let c_star = field.certified_level();
    if !c_star.is_finite() {
        return Err(FilterError::FieldLevelNotFinite(c_star));
    }
    if s.level() <= c_star - s.margin() {
        Ok(())
    } else {
        Err(FilterError::LevelNotCertified {
            level: s.level(),
            c_star,
            margin: s.margin(),
        })
    }
}

/// `u` within the speed bound: `u` itself, bit for bit, when `|u| ≤ speed` (always for
/// `speed = ∞`), else `u` scaled toward 0 until `|u| ≤ speed` holds in floating point. The
/// flag says whether it scaled. `u` must be finite (the filters sanitise it first).
///
/// The scale is `speed / |u|` lowered by `SATURATION_SHORTFALL` (2e-14 relative, 2e-15 m/s
/// at 0.1 m/s): then the squared norm proves `|v| ≤ speed` without `hypot` (see
/// `surely_within`), which keeps the step near the cost of the projection alone. Where that
/// test cannot decide (extreme magnitudes), `hypot` decides, and the scale is lowered an ulp
/// at a time until it passes (a zero scale always does).
pub fn saturate(u: Vector, speed: f64) -> (Vector, bool) {
    if speed == f64::INFINITY {
        return (u, false);
    }
    let n2 = u[0] * u[0] + u[1] * u[1];
    let n = match compare_norm(n2, speed) {
        Some(std::cmp::Ordering::Less) => return (u, false),
        Some(std::cmp::Ordering::Greater) => n2.sqrt(),
        // Within 1e-14 of the bound, or extreme magnitudes: `hypot` decides.
        _ => {
            let n = u[0].hypot(u[1]);
            if n <= speed {
                return (u, false);
            }
            n
        }
    };
    let mut s = (speed / n) * (1.0 - SATURATION_SHORTFALL);
    loop {
        let v = Vector::new(u[0] * s, u[1] * s);
        let v2 = v[0] * v[0] + v[1] * v[1];
        if compare_norm(v2, speed) == Some(std::cmp::Ordering::Less) || v[0].hypot(v[1]) <= speed {
            return (v, true);
        }
        s = s.next_down().max(0.0);
    }
}

/// How far below the bound a saturated command's scale is put (relative).
const SATURATION_SHORTFALL: f64 = 2e-14;

/// `|u|` against `speed` from the computed `n2 = u₀² + u₁²`, where that decides it for the
/// exact norm and for `hypot` alike: `Less` when `n2 ≤ speed² (1 − 1e-14)`, `Greater` when
/// `n2 ≥ speed² (1 + 1e-14)`, `None` in between or where a square may under- or overflow
/// (`speed` outside [1e-140, 1e140], `n2` not finite). Why it is sound: `n2` errs by at most
/// 2.3e-16 relative and `speed²` by 1.2e-16, so `Less` leaves `|u| < speed (1 − 4e-15)` and
/// `Greater` `|u| > speed (1 + 4e-15)`, more than `hypot`'s one ulp either way.
fn compare_norm(n2: f64, speed: f64) -> Option<std::cmp::Ordering> {
    if !(1e-140..=1e140).contains(&speed) || !n2.is_finite() {
        return None;
    }
    let lim2 = speed * speed;
    if n2 <= lim2 * (1.0 - 1e-14) {
        Some(std::cmp::Ordering::Less)
    } else if n2 >= lim2 * (1.0 + 1e-14) {
        Some(std::cmp::Ordering::Greater)
    } else {
        None
    }
}

/// The output for a step where nothing can be evaluated: hold the position.
fn hold(p: Point, u: Vector, reason: Infeasibility, nonfinite: bool) -> FilterOutput {
    FilterOutput {
        command: Vector::zeros(),
        next: p,
        intervened: u != Vector::zeros(),
        status: FilterStatus::Infeasible {
            reason,
            fallback: Fallback::ZeroVelocity,
        },
        nominal_was_nonfinite: nonfinite,
        halvings: 0,
        saturated: false,
    }
}

#[cfg(test)]
mod guard_tests {
    //! The guard every filter has before it uses the field: a non-finite value *or* a
    //! non-finite gradient holds the position (cargo-mutants found `&&` → `||` in
    //! `barrier`'s guard surviving: no test had a field that is finite in one and not the
    //! other).

    use super::analytic::QuadraticField;
    use super::*;

    /// `V = ‖p‖²` (c* = 1), with the value or the gradient made non-finite at x > 0.4.
    struct Broken {
        inner: QuadraticField,
        value: bool,
    }

    impl BarrierField for Broken {
        fn value(&self, p: crate::geometry::Point) -> f64 {
            if self.value && p[0] > 0.4 {
                f64::NAN
            } else {
                self.inner.value(p)
            }
        }
        fn gradient(&self, p: crate::geometry::Point) -> crate::geometry::Vector {
            if !self.value && p[0] > 0.4 {
                crate::geometry::vector(f64::INFINITY, 0.0)
            } else {
                crate::geometry::Vector::from(<[f64; 2]>::from(self.inner.gradient(p)))
            }
        }
        fn certified_level(&self) -> f64 {
            self.inner.certified_level()
        }
        fn segment_max(&self, a: crate::geometry::Point, b: crate::geometry::Point) -> f64 {
            self.inner.segment_max(
                crate::geometry::Point::from(a),
                crate::geometry::Point::from(b),
            )
        }
        fn segment_meets_unsafe(
            &self,
            a: crate::geometry::Point,
            b: crate::geometry::Point,
        ) -> bool {
            self.inner.segment_meets_unsafe(
                crate::geometry::Point::from(a),
                crate::geometry::Point::from(b),
            )
        }
    }

    #[test]
    fn a_field_non_finite_in_value_or_gradient_alone_holds_the_position() {
        for value in [true, false] {
            let field = Broken {
                inner: crate::filter::analytic::unit_bowl(),
                value,
            };
            let s = FilterSettings::builder()
                .level(0.9)
                .dt(0.1)
                .build()
                .unwrap();
            let mut filters: Vec<(&str, Box<dyn SafetyFilter<Broken>>)> = vec![
                ("paper", Box::new(PaperFilter::new(s))),
                ("barrier", Box::new(BarrierFilter::new(s, &field).unwrap())),
                ("clf-cbf", Box::new(ClfCbfFilter::new(s, &field).unwrap())),
            ];
            for (name, f) in &mut filters {
                // Where the field is whole the command moves the point.
                let ok = f.filter(
                    &field,
                    crate::geometry::point(0.2, 0.0),
                    crate::geometry::vector(0.1, 0.0),
                    0.0,
                );
                assert_ne!(ok.command, crate::geometry::Vector::zeros(), "{name}");
                let o = f.filter(
                    &field,
                    crate::geometry::point(0.5, 0.0),
                    crate::geometry::vector(0.1, 0.0),
                    0.0,
                );
                assert!(
                    matches!(
                        o.status,
                        FilterStatus::Infeasible {
                            reason: Infeasibility::NonFiniteField,
                            ..
                        }
                    ),
                    "{name}, non-finite {}: {:?}",
                    if value { "value" } else { "gradient" },
                    o.status
                );
                assert_eq!(
                    (o.command, o.next),
                    (
                        crate::geometry::vector(0.0, 0.0),
                        crate::geometry::point(0.5, 0.0)
                    ),
                    "{name}"
                );
            }
        }
    }
}
