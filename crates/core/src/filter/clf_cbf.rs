//! The `clf-cbf` filter: a QP solved with clarabel,
//!
//! ```text
//! minimise ‖ũ − u‖² + ρ s²   over (ũ, s)
//! s.t.     ∇Vᵀũ ≤ α (c − V)          (hard barrier)
//!          ∇Vᵀũ ≤ −kα V + s,  s ≥ 0  (soft Lyapunov decrease)
//!          |ũ_i| ≤ u_max             (velocity bound)
//! ```
//! then the sampled-data step. The clarabel problem is built once; each step overwrites
//! `q`, the values of `A` (same sparsity) and `b`.

use std::iter::zip;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use super::{
    BarrierField, Fallback, FilterError, FilterOutput, FilterSettings, FilterStats, FilterStatus,
    Infeasibility, SafetyFilter, check_level, finite2, hold, sanitize,
};

/// Relative tolerance to which the QP solution must satisfy the (row-normalised) hard
/// barrier when polishing did not apply: clarabel's feasibility tolerance is 1e-8; 1e-7
/// leaves room for the clamp to the box. The sampled-data step, not this tolerance,
/// carries the safety guarantee.
pub const QP_BARRIER_TOL: f64 = 1e-7;

/// The `clf-cbf` filter (owns its clarabel solver, hence `&mut self` to filter).
pub struct ClfCbfFilter {
    settings: FilterSettings,
    stats: FilterStats,
    solver: DefaultSolver<f64>,
    /// The QP's solution of the last [`ClfCbfFilter::solve`] that reached it, before the
    /// clamp: the tests pin that the velocity-bound rows, not the clamp, bound it.
    #[cfg(test)]
    unclamped: Option<[f64; 2]>,
}

impl std::fmt::Debug for ClfCbfFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClfCbfFilter")
            .field("settings", &self.settings)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// Nonzeros of `A` in CSC order: col 0 rows (0,1,3,4), col 1 rows (0,1,5,6), col 2 rows (1,2).
fn a_values(an: [f64; 2], inv_scale: f64) -> [f64; 10] {
    [
        an[0], an[0], 1.0, -1.0, an[1], an[1], 1.0, -1.0, -inv_scale, -1.0,
    ]
}

impl ClfCbfFilter {
    /// A `clf-cbf` filter for fields like `field`: fails unless `level ≤ c* − margin`.
    pub fn new<F: BarrierField + ?Sized>(
        settings: FilterSettings,
        field: &F,
    ) -> Result<Self, FilterError> {
        check_level(&settings, field)?;
        let p = CscMatrix::new(
            3,
            3,
            vec![0, 1, 2, 3],
            vec![0, 1, 2],
            vec![1.0, 1.0, settings.rho()],
        );
        // Representative values; every entry is overwritten before each solve. Structural
        // zeros are kept (dropzeros off) so that a zero gradient component fits the pattern.
        let a = CscMatrix::new(
            7,
            3,
            vec![0, 4, 8, 10],
            vec![0, 1, 3, 4, 0, 1, 5, 6, 1, 2],
            a_values([1.0, 1.0], 1.0).to_vec(),
        );
        let m = settings.u_max();
        let b = [1.0, 1.0, 0.0, m, m, m, m];
        let cones = [SupportedConeT::NonnegativeConeT(7)];
        // Data updates need presolve and zero-dropping off; equilibration is off because
        // the rows are normalised by hand each step (an equilibration computed once at
        // setup would be wrong for later gradients). Single-threaded QDLDL and no
        // iterative refinement: on this 10×10 KKT system refinement costs about a third
        // of the solve time and did not improve the agreement with an exact KKT
        // solution (the interior-point tolerance dominates; `SmallQp::polish` then makes
        // the solution exact).
        let qp_settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .equilibrate_enable(false)
            .max_iter(100)
            .direct_solve_method("qdldl".to_string())
            .max_threads(1)
            .iterative_refinement_enable(false)
            .build()
            .map_err(|e| FilterError::SolverSetup(e.to_string()))?;
        let solver = DefaultSolver::new(&p, &[0.0, 0.0, 0.0], &a, &b, &cones, qp_settings)
            .map_err(|e| FilterError::SolverSetup(e.to_string()))?;
        Ok(ClfCbfFilter {
            settings,
            stats: FilterStats::default(),
            solver,
            #[cfg(test)]
            unclamped: None,
        })
    }

    /// Solve the QP for gradient `a`, value `v`, nominal `u`. Returns the velocity part and
    /// the decision, or the infeasibility (with the fallback command).
    fn solve(&mut self, a: [f64; 2], v: f64, u: [f64; 2]) -> ([f64; 2], FilterStatus) {
        #[cfg(test)]
        {
            self.unclamped = None;
        }
        let s = self.settings;
        let m = s.u_max();
        let b_bar = s.alpha() * (s.level() - v);
        let b_lyap = -s.k_alpha() * v;
        let dot = a[0] * u[0] + a[1] * u[1];
        let in_box = u[0].abs() <= m && u[1].abs() <= m;
        if in_box && dot <= b_bar && dot <= b_lyap {
            // s = 0 and ũ = u is feasible with zero cost: the optimum, returned bit-exact.
            return (u, FilterStatus::Accepted);
        }
        let descent = [-m * sign(a[0]), -m * sign(a[1])];
        // min over the box of ∇Vᵀũ is −u_max ‖∇V‖₁.
        if -m * (a[0].abs() + a[1].abs()) > b_bar {
            return (
                descent,
                FilterStatus::Infeasible {
                    reason: Infeasibility::BarrierBoundIncompatible,
                    fallback: Fallback::BoxDescent,
                },
            );
        }
        let sc = a[0].abs().max(a[1].abs());
        let (an, inv) = if sc > 0.0 {
            ([a[0] / sc, a[1] / sc], 1.0 / sc)
        } else {
            (a, 1.0)
        };
        let q = [-u[0], -u[1], 0.0];
        let av = a_values(an, inv);
        let b = [b_bar * inv, b_lyap * inv, 0.0, m, m, m, m];
        // Index/value zips: clarabel's allocation-free update form.
        const IDX: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9];
        let updated = self
            .solver
            .update_q(&zip(IDX[..3].iter(), q.iter()))
            .and_then(|_| self.solver.update_A(&zip(IDX.iter(), av.iter())))
            .and_then(|_| self.solver.update_b(&zip(IDX[..7].iter(), b.iter())));
        let failed = FilterStatus::Infeasible {
            reason: Infeasibility::SolverFailed,
            fallback: Fallback::BoxDescent,
        };
        if updated.is_err() {
            return (descent, failed);
        }
        let qp = SmallQp {
            pd: [1.0, 1.0, s.rho()],
            q,
            g: [
                [an[0], an[1], 0.0],
                [an[0], an[1], -inv],
                [0.0, 0.0, -1.0],
                [1.0, 0.0, 0.0],
                [-1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, -1.0, 0.0],
            ],
            h: b,
        };
        self.solver.solve();
        let sol = &self.solver.solution;
        let x = if matches!(
            sol.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) {
            let raw = [sol.x[0], sol.x[1], sol.x[2]];
            qp.polish(raw).unwrap_or(raw)
        } else {
            // The QP is feasible (checked above) and strictly convex, so its optimum is
            // the KKT point of some active set: search them all rather than give up when
            // the interior-point method stalls (seen on a well-posed instance, committed
            // in counterexamples/proptest/projection.txt).
            match qp.exact() {
                Some(x) => x,
                None => return (descent, failed),
            }
        };
        #[cfg(test)]
        {
            self.unclamped = Some([x[0], x[1]]);
        }
        // Clamp: clarabel's iterate may exceed the box by its feasibility tolerance.
        let x = [x[0].clamp(-m, m), x[1].clamp(-m, m)];
        let viol = an[0] * x[0] + an[1] * x[1] - b_bar * inv;
        if !(finite2(x) && viol <= QP_BARRIER_TOL * (1.0 + (b_bar * inv).abs() + m)) {
            return (descent, failed);
        }
        (x, FilterStatus::Projected)
    }

    fn step<F: BarrierField + ?Sized>(
        &mut self,
        field: &F,
        p: [f64; 2],
        u: [f64; 2],
    ) -> FilterOutput {
        let s = self.settings;
        let (un, nonfinite) = sanitize(u);
        if !finite2(p) {
            return hold(p, u, Infeasibility::NonFinitePosition, nonfinite);
        }
        if check_level(&s, field).is_err() {
            return hold(p, u, Infeasibility::LevelNotCertified, nonfinite);
        }
        let (v, a) = field.value_and_gradient(p);
        if !(v.is_finite() && finite2(a)) {
            return hold(p, u, Infeasibility::NonFiniteField, nonfinite);
        }
        let (cont, status) = self.solve(a, v, un);
        super::checked_output(field, &s, p, u, cont, status, nonfinite)
    }
}

/// The clf-cbf QP in the solver's (row-normalised) form: minimise
/// `½ xᵀ diag(pd) x + qᵀx` subject to `g x ≤ h`.
struct SmallQp {
    pd: [f64; 3],
    q: [f64; 3],
    g: [[f64; 3]; 7],
    h: [f64; 7],
}

impl SmallQp {
    /// Active-set polishing of an interior-point solution: among the constraints that are
    /// nearly tight at `x`, find a subset whose equality-constrained KKT solution is
    /// primal feasible with non-negative multipliers. The QP is strictly convex, so such a
    /// point is *the* optimum, exact to rounding. Interior-point solutions of degenerate
    /// instances (a constraint tight with zero multiplier) are only accurate to about the
    /// square root of the solver tolerance, hence the polish. `None`: no subset passed
    /// (the caller keeps the interior-point solution).
    fn polish(&self, x: [f64; 3]) -> Option<[f64; 3]> {
        let mut near = [0usize; 7];
        let mut nn = 0;
        for i in 0..7 {
            let gx: f64 = (0..3).map(|k| self.g[i][k] * x[k]).sum();
            if self.h[i] - gx <= 1e-3 * (1.0 + self.h[i].abs()) {
                near[nn] = i;
                nn += 1;
            }
        }
        // 2^nn subsets; more than 5 near-tight rows of 7 does not happen for a 3-variable
        // QP unless the data are degenerate beyond use, so give up there.
        if nn > 5 {
            return None;
        }
        for mask in 0u32..(1 << nn) {
            if mask.count_ones() > 3 {
                continue;
            }
            let mut act = [0usize; 3];
            let mut na = 0;
            for (j, &row) in near[..nn].iter().enumerate() {
                if mask & (1 << j) != 0 {
                    act[na] = row;
                    na += 1;
                }
            }
            if let Some(xp) = self.kkt(&act[..na]) {
                return Some(xp);
            }
        }
        None
    }

    /// The optimum by exhaustive active-set search: every set of at most three of the
    /// seven rows (64 KKT systems of size ≤ 6). A strictly convex QP in three variables has
    /// an optimal active set of at most three linearly independent rows, so a feasible QP
    /// always yields one; `None` only when rounding defeats every candidate.
    fn exact(&self) -> Option<[f64; 3]> {
        (0u32..(1 << 7))
            .filter(|m| m.count_ones() <= 3)
            .find_map(|m| {
                let mut act = [0usize; 3];
                let mut na = 0;
                for row in (0..7).filter(|&r| m & (1 << r) != 0) {
                    act[na] = row;
                    na += 1;
                }
                self.kkt(&act[..na])
            })
    }

    /// The KKT point with constraints `act` held as equalities, if it is primal feasible
    /// with non-negative multipliers.
    // Index loops mirror the block structure of the KKT matrix; iterators would obscure it.
    #[allow(clippy::needless_range_loop)]
    fn kkt(&self, act: &[usize]) -> Option<[f64; 3]> {
        let na = act.len();
        let n = 3 + na;
        let mut k = [[0.0f64; 7]; 6];
        for i in 0..3 {
            k[i][i] = self.pd[i];
            k[i][6] = -self.q[i];
        }
        for (j, &row) in act.iter().enumerate() {
            for i in 0..3 {
                k[i][3 + j] = self.g[row][i];
                k[3 + j][i] = self.g[row][i];
            }
            k[3 + j][6] = self.h[row];
        }
        let sol = solve_dense(&mut k, n)?;
        let xp = [sol[0], sol[1], sol[2]];
        let feasible = (0..7).all(|i| {
            let gx: f64 = (0..3).map(|c| self.g[i][c] * xp[c]).sum();
            gx <= self.h[i] + 1e-12 * (1.0 + self.h[i].abs())
        });
        let duals = (0..na).all(|j| sol[3 + j] >= -1e-12);
        (feasible && duals && xp.iter().all(|v| v.is_finite())).then_some(xp)
    }
}

/// Gaussian elimination with partial pivoting on the augmented `n × (n+1)` system stored
/// in `k` (right-hand side in column 6). `None` if (numerically) singular.
#[allow(clippy::needless_range_loop)] // row/column indices are the algorithm
fn solve_dense(k: &mut [[f64; 7]; 6], n: usize) -> Option<[f64; 6]> {
    for c in 0..n {
        let piv = (c..n).max_by(|&a, &b| k[a][c].abs().total_cmp(&k[b][c].abs()))?;
        if k[piv][c].abs() < 1e-12 {
            return None;
        }
        k.swap(c, piv);
        for r in c + 1..n {
            let f = k[r][c] / k[c][c];
            if f != 0.0 {
                for j in c..n {
                    k[r][j] -= f * k[c][j];
                }
                k[r][6] -= f * k[c][6];
            }
        }
    }
    let mut x = [0.0; 6];
    for r in (0..n).rev() {
        let mut acc = k[r][6];
        for j in r + 1..n {
            acc -= k[r][j] * x[j];
        }
        x[r] = acc / k[r][r];
    }
    Some(x)
}

fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

super::time_invariant_filter!(ClfCbfFilter, CLF_CBF);

/// The registry's definition of `clf-cbf` ([`super::FilterKind::ClfCbf`]).
pub(crate) struct ClfCbfDef;

/// The one value of [`ClfCbfDef`].
pub(crate) static CLF_CBF: ClfCbfDef = ClfCbfDef;

impl super::FilterDef for ClfCbfDef {
    fn name(&self) -> &'static str {
        "clf-cbf"
    }
    fn summary(&self) -> &'static str {
        "a QP (clarabel): the hard barrier, a soft Lyapunov decrease and the velocity bound u_max, then the sampled-data step"
    }
    fn uses_level(&self) -> bool {
        true
    }
    fn sampled_data(&self) -> bool {
        true
    }
    fn build(
        &self,
        settings: FilterSettings,
        field: &super::GridField<'_>,
    ) -> Result<super::LoopFilter, FilterError> {
        Ok(Box::new(ClfCbfFilter::new(settings, field)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::analytic::{QuadraticField, Rect};
    use proptest::prelude::*;

    proptest! {
        /// Whenever the QP's solution is returned (`Projected`), the velocity-bound rows
        /// hold it in the box before the clamp: |ũᵢ| ≤ u_max up to the solver's tolerance
        /// (clarabel's feasibility tolerance is 1e-8 relative; polishing makes it exact to
        /// rounding; 1e-7 (1 + u_max) is the QP_BARRIER_TOL scale). The clamp after the QP
        /// would hide rows that were dropped (issue 22: only the reference QP caught it).
        #[test]
        fn the_velocity_rows_bound_the_solution_before_the_clamp(
            a in (-10.0..10.0f64, -10.0..10.0f64),
            v in 0.0..0.5f64,
            u in (-5.0..5.0f64, -5.0..5.0f64),
            u_max in 0.05..2.0f64,
        ) {
            let field = QuadraticField::radial(
                [0.0, 0.0],
                1.0,
                vec![Rect { lo: [1.0, -1.0], hi: [2.0, 1.0] }],
            );
            let s = FilterSettings::builder().level(0.5).u_max(u_max).build().unwrap();
            let mut f = ClfCbfFilter::new(s, &field).unwrap();
            let (x, status) = f.solve([a.0, a.1], v, [u.0, u.1]);
            if status == FilterStatus::Projected {
                let raw = f.unclamped.expect("a projected solution went through the QP");
                let tol = 1e-7 * (1.0 + u_max);
                prop_assert!(
                    raw[0].abs() <= u_max + tol && raw[1].abs() <= u_max + tol,
                    "QP solution {raw:?} outside the box of {u_max} (returned {x:?})"
                );
            }
        }
    }

    #[test]
    fn a_large_nominal_is_bounded_by_the_rows() {
        // ∇V = (1, 0) at V = 0.25, level 0.5: the barrier allows ∇Vᵀũ ≤ α·0.25; a nominal
        // (0, 10) far outside the box |ũᵢ| ≤ 1 is projected by the rows onto ũ₂ = 1.
        let field = QuadraticField::radial(
            [0.0, 0.0],
            1.0,
            vec![Rect {
                lo: [1.0, -1.0],
                hi: [2.0, 1.0],
            }],
        );
        let s = FilterSettings::builder()
            .level(0.5)
            .u_max(1.0)
            .build()
            .unwrap();
        let mut f = ClfCbfFilter::new(s, &field).unwrap();
        let (_, status) = f.solve([1.0, 0.0], 0.25, [0.0, 10.0]);
        assert_eq!(status, FilterStatus::Projected);
        let raw = f.unclamped.unwrap();
        assert!((raw[1] - 1.0).abs() <= 1e-7, "{raw:?}");
    }
}
