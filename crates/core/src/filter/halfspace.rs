//! The closed-form Euclidean projection onto a half-space `{x : aᵀx ≤ b}` in R².

use crate::geometry::Vector;

/// Result of [`project_halfspace`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HalfspaceProjection {
    /// `u` already satisfies `aᵀu ≤ b`; returned unchanged (bit-exact).
    Inside(Vector),
    /// `u` violated the constraint; this is `u − (aᵀu − b)/‖a‖² · a`.
    Projected(Vector),
    /// The half-space is empty (`a = 0` and `b < 0`), or the data or the result are not
    /// finite.
    Empty,
}

/// Project `u` onto `{x : aᵀx ≤ b}`.
///
/// `a = 0`: the set is all of R² when `b ≥ 0` (so `u` is `Inside`) and empty when `b < 0`.
/// The computation is done on `a` and `b` divided by the power of two at or below
/// `max(|a₀|, |a₁|)`, which avoids
/// overflow and underflow of `‖a‖²` for extreme gradients without changing the set.
pub fn project_halfspace(u: Vector, a: Vector, b: f64) -> HalfspaceProjection {
    if !(u[0].is_finite() && u[1].is_finite() && a[0].is_finite() && a[1].is_finite()) || b.is_nan()
    {
        return HalfspaceProjection::Empty;
    }
    let m = a[0].abs().max(a[1].abs());
    if m == 0.0 {
        return if b >= 0.0 {
            HalfspaceProjection::Inside(u)
        } else {
            HalfspaceProjection::Empty
        };
    }
    // A power of two: the scaling is exact, so the Inside decision is the unscaled
    // `aᵀu ≤ b` whenever that one does not overflow.
    let s = pow2_below(m);
    let (a, b) = (Vector::new(a[0] / s, a[1] / s), b / s);
    let viol = a[0] * u[0] + a[1] * u[1] - b;
    if viol <= 0.0 {
        return HalfspaceProjection::Inside(u);
    }
    // ‖a‖² ∈ [1, 8) after scaling.
    let k = viol / (a[0] * a[0] + a[1] * a[1]);
    let out = Vector::new(u[0] - k * a[0], u[1] - k * a[1]);
    if out[0].is_finite() && out[1].is_finite() {
        HalfspaceProjection::Projected(out)
    } else {
        HalfspaceProjection::Empty
    }
}

/// The largest power of two `≤ m`, for finite `m > 0` (subnormals included).
fn pow2_below(m: f64) -> f64 {
    let bits = m.to_bits();
    let exp = (bits >> 52) & 0x7ff;
    if exp == 0 {
        // Subnormal: keep the highest set mantissa bit.
        let mant = bits & ((1u64 << 52) - 1);
        f64::from_bits(1u64 << (63 - mant.leading_zeros()))
    } else {
        f64::from_bits(exp << 52)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pow2_below_is_a_power_of_two_at_most_m() {
        for m in [1.0, 1.5, 3.0, 1e-300, 5e-324, 1e-310, 1e300, f64::MAX] {
            let s = pow2_below(m);
            assert!(s <= m && 2.0 * s > m, "{m}: {s}");
            assert!(s.to_bits() & ((1u64 << 52) - 1) == 0 || s < f64::MIN_POSITIVE);
        }
    }

    /// Each input non-finite on its own (the others finite, a case that would project
    /// otherwise) gives `Empty`: cargo-mutants found every `&&`/`||` of the guard
    /// replaceable with no test failing.
    #[test]
    fn any_one_non_finite_input_is_empty() {
        let (u, a, b) = ([1.0, 2.0], [1.0, -0.5], -0.25);
        assert!(matches!(
            project_halfspace(
                crate::geometry::Vector::from(u),
                crate::geometry::Vector::from(a),
                b
            ),
            HalfspaceProjection::Projected(_)
        ));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for k in 0..4 {
                let (mut u, mut a) = (u, a);
                if k < 2 {
                    u[k] = bad;
                } else {
                    a[k - 2] = bad;
                }
                assert_eq!(
                    project_halfspace(
                        crate::geometry::Vector::from(u),
                        crate::geometry::Vector::from(a),
                        b
                    ),
                    HalfspaceProjection::Empty,
                    "input {k} = {bad}"
                );
            }
        }
        assert_eq!(
            project_halfspace(
                crate::geometry::Vector::from(u),
                crate::geometry::Vector::from(a),
                f64::NAN
            ),
            HalfspaceProjection::Empty
        );
        // A projection that overflows in one component only (the real result is
        // (0.85e308, −2.55e308)) is refused, not half returned.
        assert_eq!(
            project_halfspace(
                crate::geometry::vector(1.7e308, -1.7e308),
                crate::geometry::vector(1.0, 1.0),
                -1.7e308
            ),
            HalfspaceProjection::Empty
        );
        // An infinite bound is a set like any other: all of R², or none of it.
        assert_eq!(
            project_halfspace(
                crate::geometry::Vector::from(u),
                crate::geometry::Vector::from(a),
                f64::INFINITY
            ),
            HalfspaceProjection::Inside(u.into())
        );
        assert_eq!(
            project_halfspace(
                crate::geometry::Vector::from(u),
                crate::geometry::Vector::from(a),
                f64::NEG_INFINITY
            ),
            HalfspaceProjection::Empty
        );
    }

    /// `{x : aᵀx ≤ b}` is the same set for `(λa, λb)`, λ > 0: the projection must not
    /// depend on λ, from gradients near underflow to near overflow (the power-of-two
    /// scaling is what makes that hold; cargo-mutants found its divisions replaceable by
    /// products with every test's `max|aᵢ|` in [1, 2), where the scale is 1).
    #[test]
    fn the_projection_does_not_depend_on_the_scale_of_the_constraint() {
        let (u, a, b) = ([1.0, 2.0], [1.0, -0.5], -0.25);
        let HalfspaceProjection::Projected(x) = project_halfspace(
            crate::geometry::Vector::from(u),
            crate::geometry::Vector::from(a),
            b,
        ) else {
            panic!("projects")
        };
        // By hand: aᵀu − b = 0.25, ‖a‖² = 1.25, so x = u − 0.2 a = (0.8, 2.1).
        assert!(
            (x[0] - 0.8).abs() < 1e-15 && (x[1] - 2.1).abs() < 1e-15,
            "{x:?}"
        );
        for lambda in [1e-300, 3e-200, 1e-10, 0.3, 4.0, 7.5e9, 1e200, 1e300] {
            let y = match project_halfspace(
                crate::geometry::Vector::from(u),
                crate::geometry::Vector::from([a[0] * lambda, a[1] * lambda]),
                b * lambda,
            ) {
                HalfspaceProjection::Projected(y) => y,
                other => panic!("λ = {lambda}: {other:?}"),
            };
            assert!(
                (y[0] - x[0]).abs() < 1e-14 && (y[1] - x[1]).abs() < 1e-14,
                "λ = {lambda}: {y:?} vs {x:?}"
            );
        }
    }

    #[test]
    fn zero_normal_cases() {
        assert_eq!(
            project_halfspace(
                crate::geometry::vector(1.0, 2.0),
                crate::geometry::vector(0.0, 0.0),
                0.0
            ),
            HalfspaceProjection::Inside(crate::geometry::vector(1.0, 2.0))
        );
        assert_eq!(
            project_halfspace(
                crate::geometry::vector(1.0, 2.0),
                crate::geometry::vector(0.0, 0.0),
                -1.0
            ),
            HalfspaceProjection::Empty
        );
    }

    #[test]
    fn hand_computed_projection() {
        // a = (1, 1), b = 0, u = (1, 1): u* = u − 2/2 (1, 1) = 0.
        assert_eq!(
            project_halfspace(
                crate::geometry::vector(1.0, 1.0),
                crate::geometry::vector(1.0, 1.0),
                0.0
            ),
            HalfspaceProjection::Projected(crate::geometry::vector(0.0, 0.0))
        );
        // Huge gradient: no overflow.
        match project_halfspace(
            crate::geometry::vector(1.0, 0.0),
            crate::geometry::vector(1e300, 0.0),
            0.0,
        ) {
            HalfspaceProjection::Projected(x) => assert!(x[0].abs() < 1e-15 && x[1] == 0.0),
            o => panic!("{o:?}"),
        }
    }
}
