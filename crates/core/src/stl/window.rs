//! Whole-signal kernels of the temporal operators, generic over the value lattice
//! (`f64` with ±∞ for robustness, `bool` for satisfaction).
//!
//! Every kernel is O(n) whatever the window and allocates only its output (plus one index
//! buffer for the sliding window). Only `min`, `max` and negation are used, so results are
//! exactly the values a naive evaluation of the definitions would select.

/// A bounded distributive lattice with an involutive negation: `f64` ordered by `<=` with
/// `±∞`, or `bool` with `false < true`.
pub(crate) trait Lattice: Copy + PartialOrd {
    /// Greatest element: the value of an empty `always`.
    const TOP: Self;
    /// Least element: the value of an empty `eventually` or `until`.
    const BOT: Self;
    /// Negation (`-x`, `!x`).
    fn neg(self) -> Self;
}

impl Lattice for f64 {
    const TOP: f64 = f64::INFINITY;
    const BOT: f64 = f64::NEG_INFINITY;
    fn neg(self) -> f64 {
        -self
    }
}

impl Lattice for bool {
    const TOP: bool = true;
    const BOT: bool = false;
    fn neg(self) -> bool {
        !self
    }
}

#[inline(always)]
pub(crate) fn meet<T: Lattice>(a: T, b: T) -> T {
    if b < a { b } else { a }
}

#[inline(always)]
pub(crate) fn join<T: Lattice>(a: T, b: T) -> T {
    if b > a { b } else { a }
}

/// Which extremum a window operator takes.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) enum Extremum {
    /// `min`, empty value `TOP` (always).
    Min,
    /// `max`, empty value `BOT` (eventually).
    Max,
}

impl Extremum {
    fn empty<T: Lattice>(self) -> T {
        match self {
            Extremum::Min => T::TOP,
            Extremum::Max => T::BOT,
        }
    }
}

/// `out[s] = ext { sig[j] : j in [s, s + w - 1] ∩ [0, n) }` for `w >= 1`, by Lemire's
/// monotone deque, scanning backwards so that the window's far end is the deque's front.
fn sliding<T: Lattice>(sig: &[T], w: usize, ext: Extremum) -> Vec<T> {
    let n = sig.len();
    let w = w.clamp(1, n.max(1));
    let mut out = vec![T::BOT; n];
    // Each index is pushed exactly once, so a flat buffer of n slots never overflows;
    // live entries are buf[head..tail], indices decreasing, values strictly improving.
    let mut buf = vec![0usize; n];
    let (mut head, mut tail) = (0usize, 0usize);
    for s in (0..n).rev() {
        let v = sig[s];
        // A newer (smaller-index) sample at least as good as an older one outlives it.
        while tail > head {
            let old = sig[buf[tail - 1]];
            let dominated = match ext {
                Extremum::Min => old >= v,
                Extremum::Max => old <= v,
            };
            if !dominated {
                break;
            }
            tail -= 1;
        }
        buf[tail] = s;
        tail += 1;
        let last = s + (w - 1);
        while buf[head] > last {
            head += 1;
        }
        out[s] = sig[buf[head]];
    }
    out
}

/// Shifts `m` left by `lo` and pads the end with `empty`: `out[i] = m[i + lo]`.
fn shift<T: Lattice>(mut m: Vec<T>, lo: usize, empty: T) -> Vec<T> {
    let n = m.len();
    if lo >= n {
        m.fill(empty);
        return m;
    }
    m.copy_within(lo.., 0);
    m[n - lo..].fill(empty);
    m
}

/// `always`/`eventually` over the index window `[lo, hi]` (`hi = None`: to the end):
/// `out[i] = ext { sig[j] : j in [i + lo, i + hi] ∩ [0, n) }`, the empty value past the end.
pub(crate) fn temporal<T: Lattice>(
    sig: &[T],
    lo: usize,
    hi: Option<usize>,
    ext: Extremum,
) -> Vec<T> {
    let n = sig.len();
    let empty = ext.empty::<T>();
    if lo >= n {
        return vec![empty; n];
    }
    let m = match hi {
        Some(hi) => sliding(sig, hi.saturating_sub(lo).saturating_add(1), ext),
        None => {
            let mut acc = empty;
            let mut m = vec![empty; n];
            for s in (0..n).rev() {
                acc = match ext {
                    Extremum::Min => meet(acc, sig[s]),
                    Extremum::Max => join(acc, sig[s]),
                };
                m[s] = acc;
            }
            m
        }
    };
    shift(m, lo, empty)
}

/// `phi until[lo, hi] psi` (`hi = None`: unbounded):
/// `out[i] = max_{j in [i+lo, i+hi] ∩ [0,n)} min(psi[j], min_{k in [i, j)} phi[k])`.
///
/// Decomposition (exact in any distributive lattice, hence in floating point, since only
/// min/max are taken):
/// - `phi[k]` for `k < i + lo` is common to every `j`, and min distributes over max, so
///   `out[i] = min(min_{k in [i, i+lo)} phi[k], W(i + lo))` with `W` the `[0, hi-lo]` until;
/// - `W(s) = min(F[0,w] psi (s), U(s))` with `U` the unbounded until: the left side is
///   `>=` each term of `W`; conversely, if both right terms are `>= r`, witnessed by `j1 <=
///   s + w` for `psi` and by `j2` for `U`, then either `j2 <= s + w` or `j1 < j2`, and the
///   prefix minimum of `phi` is non-increasing in `j`, so `j1` or `j2` witnesses `W >= r`;
/// - `U(s) = max(psi[s], min(phi[s], U(s+1)))`, `U(n) = BOT`.
pub(crate) fn until<T: Lattice>(phi: &[T], psi: &[T], lo: usize, hi: Option<usize>) -> Vec<T> {
    let n = psi.len();
    debug_assert_eq!(phi.len(), n);
    if lo >= n {
        return vec![T::BOT; n];
    }
    let mut w = vec![T::BOT; n];
    let mut acc = T::BOT;
    for s in (0..n).rev() {
        acc = join(psi[s], meet(phi[s], acc));
        w[s] = acc;
    }
    if let Some(hi) = hi {
        let reach = sliding(psi, hi.saturating_sub(lo).saturating_add(1), Extremum::Max);
        for (ws, r) in w.iter_mut().zip(reach) {
            *ws = meet(*ws, r);
        }
    }
    if lo == 0 {
        return w;
    }
    // For i + lo < n the window [i, i + lo) lies inside the trace, so the clipped sliding
    // minimum is the full one.
    let prefix = sliding(phi, lo, Extremum::Min);
    let mut out = shift(w, lo, T::BOT);
    for (o, p) in out.iter_mut().zip(prefix).take(n - lo) {
        *o = meet(p, *o);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive_window(sig: &[f64], lo: usize, hi: usize, ext: Extremum) -> Vec<f64> {
        let n = sig.len();
        (0..n)
            .map(|i| {
                let js = (i + lo)..=(i + hi).min(n - 1);
                match ext {
                    Extremum::Min => js.map(|j| sig[j]).fold(f64::INFINITY, f64::min),
                    Extremum::Max => js.map(|j| sig[j]).fold(f64::NEG_INFINITY, f64::max),
                }
            })
            .collect()
    }

    #[test]
    fn sliding_matches_definition_on_ties_and_ends() {
        let sig = [3.0, 1.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0, 2.0];
        for lo in 0..12 {
            for hi in lo..14 {
                for ext in [Extremum::Min, Extremum::Max] {
                    assert_eq!(
                        temporal(&sig, lo, Some(hi), ext),
                        naive_window(&sig, lo, hi, ext),
                        "lo={lo} hi={hi} {ext:?}"
                    );
                }
            }
            for ext in [Extremum::Min, Extremum::Max] {
                assert_eq!(
                    temporal(&sig, lo, None, ext),
                    naive_window(&sig, lo, usize::MAX / 2, ext)
                );
            }
        }
    }

    #[test]
    fn until_hand_computed() {
        // phi holds (robustness 2) until index 2, psi peaks at 3 at index 3.
        let phi = [2.0, 2.0, 2.0, -1.0, 5.0];
        let psi = [-4.0, -3.0, 0.0, 3.0, 1.0];
        // [0, 1] at 0: max(min(-4, +inf), min(-3, 2)) = -3.
        assert_eq!(until(&phi, &psi, 0, Some(1))[0], -3.0);
        // [0, 3] at 0: j = 3 gives min(3, min(2, 2, 2)) = 2.
        assert_eq!(until(&phi, &psi, 0, Some(3))[0], 2.0);
        // [1, 2] at 3: j = 4 gives min(1, min(-1)) = -1; j = 5 is past the end.
        assert_eq!(until(&phi, &psi, 1, Some(2))[3], -1.0);
        // Window entirely past the end.
        assert_eq!(until(&phi, &psi, 2, Some(3))[3], f64::NEG_INFINITY);
        // Unbounded at 4: psi[4] = 1.
        assert_eq!(until(&phi, &psi, 0, None)[4], 1.0);
    }
}
