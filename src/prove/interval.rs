//! A small closed interval type with outward rounding, enough for the prover's bounds.
//!
//! # Why it is sound
//! Every operation computes the round-to-nearest result `r` of the exact operation on the
//! interval ends and then steps one float outward (`next_down` for the lower end,
//! `next_up` for the upper end). Round-to-nearest is within half an ulp of the exact
//! value, so the exact value lies in `[r.next_down(), r.next_up()]`; for products and
//! quotients the extreme of the exact operation over a box is at a pair of ends, so the
//! result contains every exact result over the inputs. Overflow gives `±∞` ends (still
//! enclosing), and any NaN end (`0 · ∞`, `∞ − ∞`) widens the result to the whole line.
//!
//! The same argument covers **floating-point evaluations** of the same expression tree:
//! one float operation on inputs inside the input intervals returns the rounding of an
//! exact result inside the exact output range, which is within half an ulp of it, hence
//! inside the outward-rounded interval. By induction, evaluating a formula with these
//! intervals in the operation order of the code under test encloses that code's float
//! result (this is how the prover bounds the filters' own arithmetic).

/// A closed interval `[lo, hi]` of reals (ends may be infinite; never NaN).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Interval {
    /// The whole real line (the result of any operation that cannot be bounded).
    pub const ENTIRE: Interval = Interval {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };

    /// `[lo, hi]`; a NaN end or `lo > hi` gives [`Interval::ENTIRE`] (never a wrong bound).
    pub fn new(lo: f64, hi: f64) -> Interval {
        if lo <= hi {
            Interval { lo, hi }
        } else {
            Interval::ENTIRE
        }
    }

    /// The single point `x` (exact: no rounding is involved).
    pub fn point(x: f64) -> Interval {
        Interval::new(x, x)
    }

    /// Whether both ends are finite.
    pub fn is_finite(&self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    /// Whether `x` lies in the interval.
    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    /// `hi − lo` rounded up.
    pub fn width(&self) -> f64 {
        (self.hi - self.lo).next_up()
    }

    /// The smallest interval holding both.
    pub fn hull(self, o: Interval) -> Interval {
        Interval::new(self.lo.min(o.lo), self.hi.max(o.hi))
    }

    /// Intersection, `None` when empty.
    pub fn meet(self, o: Interval) -> Option<Interval> {
        let (lo, hi) = (self.lo.max(o.lo), self.hi.min(o.hi));
        (lo <= hi).then_some(Interval { lo, hi })
    }

    /// Clamp both ends into `[a, b]` (monotone, so it encloses the clamped values).
    pub fn clamp(self, a: f64, b: f64) -> Interval {
        Interval::new(self.lo.clamp(a, b), self.hi.clamp(a, b))
    }

    fn out(lo: f64, hi: f64) -> Interval {
        if lo.is_nan() || hi.is_nan() {
            return Interval::ENTIRE;
        }
        Interval::new(lo.next_down(), hi.next_up())
    }

    /// `self · k` for a float `k` (one rounding per end).
    pub fn scale(self, k: f64) -> Interval {
        self * Interval::point(k)
    }
}

impl std::ops::Add for Interval {
    type Output = Interval;
    fn add(self, o: Interval) -> Interval {
        Interval::out(self.lo + o.lo, self.hi + o.hi)
    }
}

impl std::ops::Sub for Interval {
    type Output = Interval;
    fn sub(self, o: Interval) -> Interval {
        Interval::out(self.lo - o.hi, self.hi - o.lo)
    }
}

impl std::ops::Neg for Interval {
    type Output = Interval;
    /// Exact: negation does not round.
    fn neg(self) -> Interval {
        Interval::new(-self.hi, -self.lo)
    }
}

impl std::ops::Mul for Interval {
    type Output = Interval;
    fn mul(self, o: Interval) -> Interval {
        // 0 times any real is exactly 0 (no rounding to step over).
        if self == Interval::point(0.0) || o == Interval::point(0.0) {
            return Interval::point(0.0);
        }
        let p = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        if p.iter().any(|x| x.is_nan()) {
            return Interval::ENTIRE;
        }
        let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Interval::out(lo, hi)
    }
}

impl std::ops::Div for Interval {
    type Output = Interval;
    /// A divisor containing 0 gives [`Interval::ENTIRE`].
    fn div(self, o: Interval) -> Interval {
        if o.lo <= 0.0 && o.hi >= 0.0 {
            return Interval::ENTIRE;
        }
        if self == Interval::point(0.0) {
            return self;
        }
        let q = [
            self.lo / o.lo,
            self.lo / o.hi,
            self.hi / o.lo,
            self.hi / o.hi,
        ];
        if q.iter().any(|x| x.is_nan()) {
            return Interval::ENTIRE;
        }
        let lo = q.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Interval::out(lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tenth_plus_fifth_encloses_three_tenths() {
        // 0.1 + 0.2 rounds to 0.30000000000000004 while the real sum of the decimal
        // values is 0.3; the enclosure of the float sum must hold the float result.
        let s = Interval::point(0.1) + Interval::point(0.2);
        assert!(s.contains(0.1 + 0.2) && s.lo < s.hi);
    }

    #[test]
    fn division_by_an_interval_holding_zero_is_entire() {
        let q = Interval::point(1.0) / Interval::new(-1.0, 1.0);
        assert_eq!(q, Interval::ENTIRE);
        let q = Interval::point(1.0) / Interval::new(2.0, 4.0);
        assert!(q.contains(0.25) && q.contains(0.5) && !q.contains(0.6));
    }

    #[test]
    fn nan_never_leaks() {
        // ∞ · 0 at the ends is NaN in floats: the product must widen, not leak NaN.
        let z = Interval::new(1.0, f64::INFINITY) * Interval::new(-1.0, 0.0);
        assert_eq!(z, Interval::ENTIRE);
        // The exact point 0 times anything real is exactly 0.
        assert_eq!(
            Interval::point(0.0) * Interval::new(-3.0, 5.0),
            Interval::point(0.0)
        );
        assert_eq!(Interval::new(f64::NAN, 1.0), Interval::ENTIRE);
    }
}
