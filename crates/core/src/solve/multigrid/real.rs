//! The floating-point type of the multigrid work vectors. The cycle runs in `f32` for
//! the kept top-level solves (half the memory traffic of `f64`, which is what a
//! V-cycle's passes are bound by) inside an `f64` refinement loop, and in `f64` for the
//! log-space refinement rounds, whose right-hand sides span more decades than `f32`
//! holds. One generic implementation serves both.

use std::ops::{Add, AddAssign, Mul, MulAssign, Sub, SubAssign};

/// `f32` or `f64`.
pub(super) trait Real:
    Copy
    + Default
    + PartialEq
    + PartialOrd
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Send
    + Sync
    + bytemuck::Zeroable
    + 'static
{
    const ZERO: Self;
    /// From a stored coefficient or a small literal (exact for both types).
    fn of(c: f32) -> Self;
    /// Rounded from `f64`.
    fn from_f64(v: f64) -> Self;
    fn to_f64(self) -> f64;
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn of(c: f32) -> Self {
        c
    }
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn of(c: f32) -> Self {
        f64::from(c)
    }
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
}
