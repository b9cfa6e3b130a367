//! The `clf-cbf` QP solved exactly, by enumerating the faces of its feasible polygon.
//!
//! ```text
//! minimise ½‖ũ − u‖² + ½ρ s²   over (ũ, s)
//! s.t.     aᵀũ ≤ β,  aᵀũ − s ≤ λ,  s ≥ 0,  |ũᵢ| ≤ m
//! ```
//!
//! The slack's optimum is `s = max(0, aᵀũ − λ)`, so the QP is the minimum of the convex,
//! continuously differentiable, piecewise quadratic
//! `f(ũ) = ½‖ũ − u‖² + ½ρ max(0, aᵀũ − λ)²` over the polygon `P = {aᵀũ ≤ β} ∩ box`.
//! `f` is `Q_A = ½‖ũ − u‖²` on `aᵀũ ≤ λ` and `Q_B = Q_A + ½ρ (aᵀũ − λ)²` on `aᵀũ ≥ λ`,
//! both strictly convex. Refine `P` by the break line `aᵀũ = λ`: the minimiser `x*` lies in
//! the relative interior of one face of the refined polygon, on which `f` is one of the two
//! quadratics, so `x*` is that quadratic's minimiser on the face's affine hull: the
//! unconstrained minimiser of `Q_A` or `Q_B` (a 2-D face), its minimiser on one of the six
//! lines (an edge), or an intersection of two lines (a vertex). Every candidate that lies
//! in `P` is a feasible point with `f ≥ f(x*)`, and `x*` is a candidate, so the feasible
//! candidate of least `f` is the optimum — 28 closed-form candidates, no iteration, no
//! tolerance of an interior-point method. `properties/projection.rs` checks it against
//! an active-set KKT enumeration and against clarabel on the same QP.
//!
//! Rows are normalised by `max |aᵢ|` (as the old interior-point form was) so that the
//! intersections are well scaled whatever the gradient's magnitude (`‖∇V‖` ranges from
//! about 1e-35 deep in a maze to 1e2 at a goal's edge).

/// Feasibility slack for a candidate, relative to the row's right-hand side: rounding of a
/// computed intersection puts it a few ulps on either side of its lines.
const FEASIBILITY_SLACK: f64 = 1e-12;

/// The velocity part of the QP's optimum for gradient `a`, barrier bound `beta`, Lyapunov
/// bound `lambda`, slack weight `rho`, box half-width `m` and nominal `u`; `None` when no
/// candidate is feasible (the polygon is empty, or rounding defeated every candidate: the
/// caller checks emptiness first, so this is not expected).
pub(crate) fn clf_cbf_qp(
    a: [f64; 2],
    beta: f64,
    lambda: f64,
    rho: f64,
    m: f64,
    u: [f64; 2],
) -> Option<[f64; 2]> {
    let sc = a[0].abs().max(a[1].abs());
    let (an, bn, ln, w) = if sc > 0.0 {
        // f's penalty ½ρ(aᵀũ − λ)² = ½ρ sc² (anᵀũ − λ/sc)².
        (
            [a[0] / sc, a[1] / sc],
            beta / sc,
            lambda / sc,
            rho * sc * sc,
        )
    } else {
        // a = 0: the barrier row reads 0 ≤ β and the penalty is a constant; only the box
        // shapes the optimum (the lines with a zero normal are skipped below).
        (a, beta, lambda, 0.0)
    };
    let qp = Qp {
        an,
        bn,
        ln,
        w,
        m,
        u,
    };
    // The lines: the four box sides, the barrier line and the break line.
    let lines: [([f64; 2], f64); 6] = [
        ([1.0, 0.0], m),
        ([-1.0, 0.0], m),
        ([0.0, 1.0], m),
        ([0.0, -1.0], m),
        (an, bn),
        (an, ln),
    ];
    let mut best: Option<([f64; 2], f64)> = None;
    let mut consider = |x: [f64; 2]| {
        if let Some(fx) = qp.feasible_value(x)
            && best.is_none_or(|(_, fb)| fx < fb)
        {
            best = Some((x, fx));
        }
    };
    // 2-D faces: the unconstrained minimisers of Q_A (u itself) and of Q_B.
    consider(u);
    consider(qp.min_on_line_or_plane(None, 1.0));
    // Edges: each quadratic's minimiser on each line (on the break line both agree).
    for (i, &(n, d)) in lines.iter().enumerate() {
        if n == [0.0, 0.0] {
            continue;
        }
        consider(qp.min_on_line_or_plane(Some((n, d)), 0.0));
        if i != 5 {
            consider(qp.min_on_line_or_plane(Some((n, d)), 1.0));
        }
    }
    // Vertices: the intersections of two lines.
    for i in 0..lines.len() {
        for j in i + 1..lines.len() {
            if let Some(x) = intersect(lines[i], lines[j]) {
                consider(x);
            }
        }
    }
    best.map(|(x, _)| x)
}

/// The QP in normalised form: `f(x) = ½‖x − u‖² + ½w max(0, anᵀx − ln)²` on
/// `anᵀx ≤ bn`, `|xᵢ| ≤ m`.
struct Qp {
    an: [f64; 2],
    bn: f64,
    ln: f64,
    w: f64,
    m: f64,
    u: [f64; 2],
}

impl Qp {
    /// `f(x)` when `x` is feasible (to the slack) and finite, else `None`.
    fn feasible_value(&self, x: [f64; 2]) -> Option<f64> {
        let within = |lhs: f64, rhs: f64| lhs <= rhs + FEASIBILITY_SLACK * (1.0 + rhs.abs());
        let ax = dot(self.an, x);
        let ok = x[0].is_finite()
            && x[1].is_finite()
            && within(x[0].abs(), self.m)
            && within(x[1].abs(), self.m)
            && within(ax, self.bn);
        ok.then(|| {
            let d = [x[0] - self.u[0], x[1] - self.u[1]];
            let excess = (ax - self.ln).max(0.0);
            0.5 * dot(d, d) + 0.5 * self.w * excess * excess
        })
    }

    /// The minimiser of `½‖x − u‖² + ½·wk·w (anᵀx − ln)²` (`wk` = 0 for `Q_A`, 1 for `Q_B`)
    /// on the line `nᵀx = d`, or on the whole plane for `None`.
    fn min_on_line_or_plane(&self, line: Option<([f64; 2], f64)>, wk: f64) -> [f64; 2] {
        let w = wk * self.w;
        let u = self.u;
        match line {
            None => {
                // ∇ = (x − u) + w (anᵀx − ln) an = 0 ⇒ x = u − t an with
                // t = w (anᵀu − ln) / (1 + w ‖an‖²).
                let t = w * (dot(self.an, u) - self.ln) / (1.0 + w * dot(self.an, self.an));
                [u[0] - t * self.an[0], u[1] - t * self.an[1]]
            }
            Some((n, d)) => {
                // x = x0 + t e with x0 = d n/‖n‖² on the line and e ⊥ n of unit length;
                // d/dt = eᵀ(x0 − u) + t + w (anᵀx0 − ln + t anᵀe) anᵀe = 0.
                let nn = dot(n, n);
                let x0 = [d * n[0] / nn, d * n[1] / nn];
                let len = nn.sqrt();
                let e = [-n[1] / len, n[0] / len];
                let ae = dot(self.an, e);
                let r = dot(self.an, x0) - self.ln;
                let t = -(e[0] * (x0[0] - u[0]) + e[1] * (x0[1] - u[1]) + w * r * ae)
                    / (1.0 + w * ae * ae);
                [x0[0] + t * e[0], x0[1] + t * e[1]]
            }
        }
    }
}

/// The intersection of two lines `nᵀx = d` by Cramer's rule; `None` when they are
/// (numerically) parallel or one normal is zero. Box corners come out exact.
fn intersect((n1, d1): ([f64; 2], f64), (n2, d2): ([f64; 2], f64)) -> Option<[f64; 2]> {
    let det = n1[0] * n2[1] - n1[1] * n2[0];
    let scale = (n1[0].abs() + n1[1].abs()) * (n2[0].abs() + n2[1].abs());
    // False for a NaN determinant too.
    let independent = det.abs() > 1e-14 * scale;
    if !independent {
        return None;
    }
    Some([
        (d1 * n2[1] - d2 * n1[1]) / det,
        (n1[0] * d2 - n2[0] * d1) / det,
    ])
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Only the box binds: the optimum is the nominal clamped to it.
    #[test]
    fn box_only_clamps() {
        let x = clf_cbf_qp([0.0, 0.0], 1.0, 1.0, 10.0, 0.5, [2.0, -0.25]).unwrap();
        assert_eq!(x, [0.5, -0.25]);
    }

    /// Barrier only (ρ = 0 makes the Lyapunov row free): the Euclidean projection onto the
    /// half-plane `x₀ ≤ 0.1`, analytically `(0.1, u₁)`.
    #[test]
    fn barrier_projection() {
        let x = clf_cbf_qp([2.0, 0.0], 0.2, 0.0, 0.0, 10.0, [1.0, 0.3]).unwrap();
        assert!((x[0] - 0.1).abs() < 1e-15 && x[1] == 0.3, "{x:?}");
    }

    /// Soft Lyapunov row only, a = (1, 0), λ = 0: minimise ½(x₀ − u₀)² + ½ρ x₀², whose
    /// minimiser is x₀ = u₀ / (1 + ρ).
    #[test]
    fn soft_decrease_shrinks_by_one_plus_rho() {
        let x = clf_cbf_qp([1.0, 0.0], 10.0, 0.0, 3.0, 10.0, [2.0, 0.5]).unwrap();
        assert!(
            (x[0] - 0.5).abs() < 1e-15 && (x[1] - 0.5).abs() < 1e-15,
            "{x:?}"
        );
    }

    /// A corner: the barrier x₀ + x₁ ≤ −1.5 with box 1 leaves the triangle near (−1, −1);
    /// from u = (1, 1) the optimum is the projection onto the line, (−0.75, −0.75).
    #[test]
    fn barrier_edge_inside_box() {
        let x = clf_cbf_qp([1.0, 1.0], -1.5, 10.0, 1.0, 1.0, [1.0, 1.0]).unwrap();
        assert!(
            (x[0] + 0.75).abs() < 1e-15 && (x[1] + 0.75).abs() < 1e-15,
            "{x:?}"
        );
    }

    /// An empty polygon gives `None`, never a point outside it.
    #[test]
    fn empty_polygon_is_none() {
        assert_eq!(
            clf_cbf_qp([1.0, 1.0], -3.0, 0.0, 1.0, 1.0, [0.0, 0.0]),
            None
        );
    }
}
