//! The closed-form Euclidean projection onto a half-space `{x : aᵀx ≤ b}` in R².

/// Result of [`project_halfspace`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HalfspaceProjection {
    /// `u` already satisfies `aᵀu ≤ b`; returned unchanged (bit-exact).
    Inside([f64; 2]),
    /// `u` violated the constraint; this is `u − (aᵀu − b)/‖a‖² · a`.
    Projected([f64; 2]),
    /// The half-space is empty (`a = 0` and `b < 0`), or the data or the result are not
    /// finite.
    Empty,
}

/// Project `u` onto `{x : aᵀx ≤ b}`.
///
/// `a = 0`: the set is all of R² when `b ≥ 0` (so `u` is `Inside`) and empty when `b < 0`.
/// The computation is done on `a` and `b` divided by `max(|a₀|, |a₁|)`, which avoids
/// overflow and underflow of `‖a‖²` for extreme gradients without changing the set.
pub fn project_halfspace(u: [f64; 2], a: [f64; 2], b: f64) -> HalfspaceProjection {
    if !(u[0].is_finite() && u[1].is_finite() && a[0].is_finite() && a[1].is_finite()) || b.is_nan()
    {
        return HalfspaceProjection::Empty;
    }
    let s = a[0].abs().max(a[1].abs());
    if s == 0.0 {
        return if b >= 0.0 {
            HalfspaceProjection::Inside(u)
        } else {
            HalfspaceProjection::Empty
        };
    }
    let (a, b) = ([a[0] / s, a[1] / s], b / s);
    let viol = a[0] * u[0] + a[1] * u[1] - b;
    if viol <= 0.0 {
        return HalfspaceProjection::Inside(u);
    }
    // ‖a‖² ∈ [1, 2] after scaling.
    let k = viol / (a[0] * a[0] + a[1] * a[1]);
    let out = [u[0] - k * a[0], u[1] - k * a[1]];
    if out[0].is_finite() && out[1].is_finite() {
        HalfspaceProjection::Projected(out)
    } else {
        HalfspaceProjection::Empty
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_normal_cases() {
        assert_eq!(
            project_halfspace([1.0, 2.0], [0.0, 0.0], 0.0),
            HalfspaceProjection::Inside([1.0, 2.0])
        );
        assert_eq!(
            project_halfspace([1.0, 2.0], [0.0, 0.0], -1.0),
            HalfspaceProjection::Empty
        );
    }

    #[test]
    fn hand_computed_projection() {
        // a = (1, 1), b = 0, u = (1, 1): u* = u − 2/2 (1, 1) = 0.
        assert_eq!(
            project_halfspace([1.0, 1.0], [1.0, 1.0], 0.0),
            HalfspaceProjection::Projected([0.0, 0.0])
        );
        // Huge gradient: no overflow.
        match project_halfspace([1.0, 0.0], [1e300, 0.0], 0.0) {
            HalfspaceProjection::Projected(x) => assert_eq!(x, [0.0, 0.0]),
            o => panic!("{o:?}"),
        }
    }
}
