//! Projection suite: the closed-form half-space projection and the three filters' command
//! computations, against independent references (clarabel solving the same QP; a KKT
//! active-set enumeration for the clf-cbf QP; the constraints evaluated directly).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use hclbf::filter::analytic::{AxisBox, QuadraticField};
use hclbf::filter::{
    BarrierField, BarrierFilter, ClfCbfFilter, FilterSettings, FilterStatus, HalfspaceProjection,
    Infeasibility, PaperFilter, SafetyFilter, project_halfspace,
};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

use crate::common;

fn cfg(cases: u32) -> ProptestConfig {
    common::config("counterexamples/proptest/projection.txt", cases)
}

/// Clarabel, tight tolerances: `min ½‖x − u‖² s.t. aᵀx ≤ b`.
fn clarabel_projection(u: [f64; 2], a: [f64; 2], b: f64) -> [f64; 2] {
    let p = CscMatrix::new(2, 2, vec![0, 1, 2], vec![0, 1], vec![1.0, 1.0]);
    let am = CscMatrix::new(1, 2, vec![0, 1, 2], vec![0, 0], vec![a[0], a[1]]);
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .build()
        .unwrap();
    let mut s = DefaultSolver::new(
        &p,
        &[-u[0], -u[1]],
        &am,
        &[b],
        &[SupportedConeT::NonnegativeConeT(1)],
        settings,
    )
    .unwrap();
    s.solve();
    assert!(
        matches!(s.solution.status, SolverStatus::Solved),
        "reference solver: {:?}",
        s.solution.status
    );
    [s.solution.x[0], s.solution.x[1]]
}

/// Clarabel, tight tolerances, on the clf-cbf QP in the filter's own form: variables
/// (ũ₀, ũ₁, s), `min ½‖ũ − u‖² + ½ρ s²` subject to the barrier, the soft decrease, `s ≥ 0`
/// and the box, rows normalised by `max |aᵢ|` as an interior-point method needs for the
/// gradients of a real field. `None` when clarabel does not report the QP solved.
fn clarabel_clf_cbf(a: [f64; 2], v: f64, u: [f64; 2], s: &FilterSettings) -> Option<[f64; 2]> {
    let sc = a[0].abs().max(a[1].abs());
    let (an, inv) = if sc > 0.0 {
        ([a[0] / sc, a[1] / sc], 1.0 / sc)
    } else {
        (a, 1.0)
    };
    let m = s.u_max();
    let p = CscMatrix::new(
        3,
        3,
        vec![0, 1, 2, 3],
        vec![0, 1, 2],
        vec![1.0, 1.0, s.rho()],
    );
    // Columns: ũ₀ in rows (barrier, decrease, +box₀, −box₀), ũ₁ likewise, s in (decrease, s ≥ 0).
    let am = CscMatrix::new(
        7,
        3,
        vec![0, 4, 8, 10],
        vec![0, 1, 3, 4, 0, 1, 5, 6, 1, 2],
        vec![an[0], an[0], 1.0, -1.0, an[1], an[1], 1.0, -1.0, -inv, -1.0],
    );
    let b = [
        s.alpha() * (s.level() - v) * inv,
        -s.k_alpha() * v * inv,
        0.0,
        m,
        m,
        m,
        m,
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .max_iter(500)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(
        &p,
        &[-u[0], -u[1], 0.0],
        &am,
        &b,
        &[SupportedConeT::NonnegativeConeT(7)],
        settings,
    )
    .ok()?;
    solver.solve();
    matches!(solver.solution.status, SolverStatus::Solved)
        .then(|| [solver.solution.x[0], solver.solution.x[1]])
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn norm(a: [f64; 2]) -> f64 {
    dot(a, a).sqrt()
}

fn vec2(r: f64) -> impl Strategy<Value = [f64; 2]> {
    [-r..r, -r..r]
}

/// A gradient with `‖a‖ ≥ 1e-3` (the `a = 0` case is a separate property).
fn normal() -> impl Strategy<Value = [f64; 2]> {
    vec2(10.0).prop_filter("‖a‖ ≥ 1e-3", |a| norm(*a) >= 1e-3)
}

fn radial_field() -> impl Strategy<Value = QuadraticField> {
    (vec2(1.0), 0.5..3.0f64, vec2(3.0), 0.1..1.5f64, 0.1..1.5f64).prop_filter_map(
        "unsafe box must not contain the goal",
        |(o, r, lo, w, h)| {
            let b = AxisBox {
                lo,
                hi: [lo[0] + w, lo[1] + h],
            };
            let f = QuadraticField::radial(o, r, vec![b]);
            (f.certified_level() > 1e-3).then_some(f)
        },
    )
}

/// A non-finite component.
fn bad() -> impl Strategy<Value = f64> {
    prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}

fn nonfinite_nominal() -> impl Strategy<Value = [f64; 2]> {
    prop_oneof![
        (bad(), -5.0..5.0f64).prop_map(|(x, y)| [x, y]),
        (-5.0..5.0f64, bad()).prop_map(|(x, y)| [x, y]),
        (bad(), bad()).prop_map(|(x, y)| [x, y]),
    ]
}

/// Reference solution of the clf-cbf QP by enumerating active sets and solving each KKT
/// system (a convex QP's KKT point is its optimum). Variables x = (ũ₀, ũ₁, s),
/// objective ½xᵀPx + qᵀx with P = diag(2, 2, 2ρ), q = (−2u, 0); rows G x ≤ h.
/// Returns None when no KKT point exists (infeasible).
fn qp_reference(a: [f64; 2], v: f64, u: [f64; 2], s: &FilterSettings) -> Option<[f64; 2]> {
    let m = s.u_max();
    let g = [
        [a[0], a[1], 0.0],
        [a[0], a[1], -1.0],
        [0.0, 0.0, -1.0],
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
    ];
    let h = [
        s.alpha() * (s.level() - v),
        -s.k_alpha() * v,
        0.0,
        m,
        m,
        m,
        m,
    ];
    let pd = [2.0, 2.0, 2.0 * s.rho()];
    let q = [-2.0 * u[0], -2.0 * u[1], 0.0];
    let mut best: Option<([f64; 3], f64)> = None;
    for mask in 0u32..128 {
        let act: Vec<usize> = (0..7).filter(|k| mask & (1 << k) != 0).collect();
        if act.len() > 3 {
            continue;
        }
        let n = 3 + act.len();
        let mut k = DMatrix::<f64>::zeros(n, n);
        let mut r = DVector::<f64>::zeros(n);
        for i in 0..3 {
            k[(i, i)] = pd[i];
            r[i] = -q[i];
        }
        for (j, &row) in act.iter().enumerate() {
            for i in 0..3 {
                k[(i, 3 + j)] = g[row][i];
                k[(3 + j, i)] = g[row][i];
            }
            r[3 + j] = h[row];
        }
        let Some(sol) = k.clone().lu().solve(&r) else {
            continue;
        };
        if (&k * &sol - &r).norm() > 1e-9 * (1.0 + r.norm()) {
            continue;
        }
        let x = [sol[0], sol[1], sol[2]];
        let feasible = (0..7).all(|i| {
            g[i][0] * x[0] + g[i][1] * x[1] + g[i][2] * x[2] <= h[i] + 1e-9 * (1.0 + h[i].abs())
        });
        let duals_ok = (0..act.len()).all(|j| sol[3 + j] >= -1e-9);
        if feasible && duals_ok {
            let obj = 0.5 * (pd[0] * x[0] * x[0] + pd[1] * x[1] * x[1] + pd[2] * x[2] * x[2])
                + q[0] * x[0]
                + q[1] * x[1];
            if best.is_none_or(|(_, o)| obj < o) {
                best = Some((x, obj));
            }
        }
    }
    best.map(|(x, _)| [x[0], x[1]])
}

proptest! {
    #![proptest_config(cfg(2048))]

    /// Closed form = clarabel on the same QP. Tolerance 1e-7·max(1, ‖u‖, |b|/‖a‖): the
    /// reference runs at 1e-12 gap/feasibility tolerance; 1e-7 is the brief's bound,
    /// scaled by the problem's magnitude.
    #[test]
    fn closed_form_equals_clarabel(u in vec2(10.0), a in normal(), b in -10.0..10.0f64) {
        let x = match project_halfspace(u.into(), a.into(), b) {
            HalfspaceProjection::Inside(x) | HalfspaceProjection::Projected(x) => x,
            HalfspaceProjection::Empty => panic!("non-empty half-space reported empty"),
        };
        let r = clarabel_projection(u, a, b);
        let scale = 1f64.max(norm(u)).max(b.abs() / norm(a));
        prop_assert!(norm([x[0] - r[0], x[1] - r[1]]) <= 1e-7 * scale, "{x:?} vs {r:?}");
    }

    /// The output satisfies aᵀx ≤ b to 1e-13·(‖a‖‖x‖ + |b|): a few ulps of the dot product.
    #[test]
    fn output_satisfies_constraint(u in vec2(1e3), a in normal(), b in -1e3..1e3f64) {
        if let HalfspaceProjection::Inside(x) | HalfspaceProjection::Projected(x) =
            project_halfspace(u.into(), a.into(), b)
        {
            prop_assert!(dot(a, x.into()) - b <= 1e-13 * (norm(a) * norm(x.into()) + b.abs()));
        } else {
            panic!("non-empty half-space reported empty");
        }
    }

    /// Minimal intervention: a command satisfying aᵀu ≤ b (evaluated directly) is returned
    /// bit-exact, by the projection and by the paper filter.
    #[test]
    fn satisfied_command_is_unchanged(u in vec2(10.0), a in normal(), b in -10.0..10.0f64,
                                      field in radial_field(), p in vec2(2.0),
                                      k in 0.1..5.0f64) {
        if dot(a, u) <= b {
            prop_assert_eq!(project_halfspace(u.into(), a.into(), b), HalfspaceProjection::Inside(u.into()));
        } else {
            prop_assert!(matches!(project_halfspace(u.into(), a.into(), b), HalfspaceProjection::Projected(_)));
        }
        let s = FilterSettings::builder().k_alpha(k).dt(0.01).build().unwrap();
        let mut f = PaperFilter::new(s);
        let out = f.filter(&field, p.into(), u.into(), 0.0);
        let g = field.gradient(p.into());
        if dot(g.into(), u) <= -k * field.value(p.into()) {
            prop_assert_eq!(out.command, hclbf::Vector::from(u));
            prop_assert_eq!(out.status, FilterStatus::Accepted);
            prop_assert!(!out.intervened);
        } else {
            prop_assert_eq!(out.status, FilterStatus::Projected);
            prop_assert!(dot(g.into(), out.command.into()) + k * field.value(p.into())
                <= 1e-13 * (norm(g.into()) * norm(out.command.into()) + k * field.value(p.into()).abs()));
        }
    }

    /// Idempotence: projecting the projection moves it by at most 1e-13·(1 + ‖x‖) (the
    /// second call may see a violation of a few ulps and correct it by that much).
    #[test]
    fn projection_is_idempotent(u in vec2(100.0), a in normal(), b in -100.0..100.0f64) {
        let x = match project_halfspace(u.into(), a.into(), b) {
            HalfspaceProjection::Inside(x) | HalfspaceProjection::Projected(x) => x,
            HalfspaceProjection::Empty => panic!("non-empty half-space reported empty"),
        };
        let y = match project_halfspace(x, a.into(), b) {
            HalfspaceProjection::Inside(y) | HalfspaceProjection::Projected(y) => y,
            HalfspaceProjection::Empty => panic!("non-empty half-space reported empty"),
        };
        prop_assert!(norm([x[0] - y[0], x[1] - y[1]]) <= 1e-13 * (1.0 + norm(x.into())));
    }

    /// a = 0: all of R² if b ≥ 0 (u unchanged), empty if b < 0.
    #[test]
    fn zero_normal(u in vec2(10.0), b in -10.0..10.0f64) {
        let r = project_halfspace(u.into(), hclbf::vector(0.0, 0.0), b);
        if b >= 0.0 {
            prop_assert_eq!(r, HalfspaceProjection::Inside(u.into()));
        } else {
            prop_assert_eq!(r, HalfspaceProjection::Empty);
        }
    }

    /// NaN/inf nominal: every filter returns a finite command and successor, flags and
    /// counts the rejection, and (for paper) applies the filtered zero command, which is
    /// the closed-form projection of 0 (computed here directly).
    #[test]
    fn nonfinite_nominal_falls_back(u in nonfinite_nominal(), field in radial_field(),
                                    frac in 0.0..1.0f64, dir in 0.0..std::f64::consts::TAU) {
        let s = FilterSettings::builder()
            .level(field.certified_level() * 0.9)
            .dt(0.01)
            .u_max(1.0)
            .build()
            .unwrap();
        // A point inside the certified set: radius so that V = frac · c.
        let o = goal_of(&field);
        let r = (frac * s.level()).sqrt() * radius_of(&field);
        let p = [o[0] + r * dir.cos(), o[1] + r * dir.sin()];
        let mut paper = PaperFilter::new(s);
        let mut barrier = BarrierFilter::new(s, &field).unwrap();
        let mut clf = ClfCbfFilter::new(s, &field).unwrap();
        let outs = [
            paper.filter(&field, p.into(), u.into(), 0.0),
            barrier.filter(&field, p.into(), u.into(), 0.0),
            clf.filter(&field, p.into(), u.into(), 0.0),
        ];
        for out in outs {
            prop_assert!(out.command.iter().chain(out.next.iter()).all(|x| x.is_finite()), "{out:?}");
            prop_assert!(out.nominal_was_nonfinite && out.intervened);
        }
        prop_assert_eq!(SafetyFilter::<QuadraticField>::stats(&paper).nonfinite_nominal, 1);
        prop_assert_eq!(SafetyFilter::<QuadraticField>::stats(&barrier).nonfinite_nominal, 1);
        prop_assert_eq!(SafetyFilter::<QuadraticField>::stats(&clf).nonfinite_nominal, 1);
        // Paper: projection of 0 onto ∇Vᵀx ≤ −kα V is −kα V/‖∇V‖² ∇V (V > 0 off the goal).
        let g = field.gradient(p.into());
        let v = field.value(p.into());
        if norm(g.into()) > 1e-6 {
            let expect = [-s.k_alpha() * v / dot(g.into(), g.into()) * g[0], -s.k_alpha() * v / dot(g.into(), g.into()) * g[1]];
            let c = outs[0].command;
            prop_assert!(norm([c[0] - expect[0], c[1] - expect[1]]) <= 1e-12 * (1.0 + norm(expect)));
        }
        // Barrier inside the certified set: zero already satisfies ∇Vᵀ0 ≤ α(c − V).
        prop_assert_eq!(outs[1].command, hclbf::Vector::zeros());
    }

    /// clf-cbf: the command satisfies the bound exactly and the hard barrier to
    /// QP_BARRIER_TOL (row-normalised), or the filter reports infeasibility exactly when
    /// the independent predicate `−u_max ‖∇V‖₁ > α(c − V)` holds; and its velocity agrees
    /// with an active-set KKT solution of the same QP to 1e-9 and with clarabel's solution
    /// of it to 1e-5 (interior-point accuracy).
    #[test]
    fn clf_cbf_hard_constraints_or_reports(a in vec2(5.0), v in -0.5..0.99f64,
                                           u in vec2(5.0), level in 0.1..0.9f64,
                                           u_max in 0.1..3.0f64, rho in 1.0..1000.0f64) {
        // A linear field with prescribed V and ∇V at the origin and c* = 1 > level; V < c*
        // so that holding the position is always an admissible step (no StepRejected).
        let field = QuadraticField::linear(v, a, vec![]);
        let field = LevelShim { inner: field, c_star: 1.0 };
        let s = FilterSettings::builder().level(level).u_max(u_max).rho(rho).dt(1e-9)
            .build().unwrap();
        let mut f = ClfCbfFilter::new(s, &field).unwrap();
        let out = f.filter(&field, hclbf::point(0.0, 0.0), u.into(), 0.0);
        let b_bar = s.alpha() * (level - v);
        let infeasible = -u_max * (a[0].abs() + a[1].abs()) > b_bar;
        match out.status {
            FilterStatus::Infeasible { reason: Infeasibility::BarrierBoundIncompatible, .. } => {
                prop_assert!(infeasible);
            }
            FilterStatus::Accepted | FilterStatus::Projected => {
                prop_assert!(!infeasible);
                // Undo the exact power-of-two halvings to see the QP's command.
                let k = 2f64.powi(out.halvings as i32);
                let x = [out.command[0] * k, out.command[1] * k];
                prop_assert!(x[0].abs() <= u_max && x[1].abs() <= u_max);
                let sc = a[0].abs().max(a[1].abs()).max(f64::MIN_POSITIVE);
                prop_assert!((dot(a, x) - b_bar) / sc
                    <= hclbf::filter::QP_BARRIER_TOL * (1.0 + (b_bar / sc).abs() + u_max));
                if out.status == FilterStatus::Accepted {
                    prop_assert_eq!(x, u);
                }
                let r = qp_reference(a, v, u, &s).expect("feasible QP has a KKT point");
                prop_assert!(norm([x[0] - r[0], x[1] - r[1]]) <= 1e-9 * (1.0 + norm(r)),
                    "filter {x:?} vs KKT reference {r:?}");
                // Clarabel at 1e-12 tolerances: an interior-point optimum is accurate to
                // about the square root of its tolerance where a constraint is degenerate
                // (tight with a zero multiplier), hence 1e-5.
                if let Some(c) = clarabel_clf_cbf(a, v, u, &s) {
                    prop_assert!(norm([x[0] - c[0], x[1] - c[1]]) <= 1e-5 * (1.0 + norm(c)),
                        "filter {x:?} vs clarabel {c:?}");
                }
            }
            other => panic!("unexpected status {other:?}"),
        }
    }
}

/// A field wrapper overriding the certified level (for QP tests on a linear field with no
/// unsafe set; the segment checks are never binding there because Δt is tiny).
struct LevelShim {
    inner: QuadraticField,
    c_star: f64,
}

impl BarrierField for LevelShim {
    fn value(&self, p: hclbf::Point) -> f64 {
        self.inner.value(p)
    }
    fn gradient(&self, p: hclbf::Point) -> hclbf::Vector {
        self.inner.gradient(p)
    }
    fn certified_level(&self) -> f64 {
        self.c_star
    }
    fn segment_max(&self, a: hclbf::Point, b: hclbf::Point) -> f64 {
        self.inner.segment_max(a, b)
    }
    fn segment_meets_unsafe(&self, a: hclbf::Point, b: hclbf::Point) -> bool {
        self.inner.segment_meets_unsafe(a, b)
    }
}

/// The goal `o` of a radial field: where ∇V = 0 (∇V = 2(p − o)/R², so o = p − R²/2 ∇V).
fn goal_of(f: &QuadraticField) -> [f64; 2] {
    let r2 = radius_of(f).powi(2);
    let g = f.gradient(hclbf::point(0.0, 0.0));
    [-r2 / 2.0 * g[0], -r2 / 2.0 * g[1]]
}

/// The radius `R` of a radial field, from its curvature: ∂V/∂x grows by 2/R² per unit.
fn radius_of(f: &QuadraticField) -> f64 {
    let k = f.gradient(hclbf::point(1.0, 0.0))[0] - f.gradient(hclbf::point(0.0, 0.0))[0];
    (2.0 / k).sqrt()
}

// ---- The paper filter on the grid field ------------------------------------------------

use hclbf::Field;
use hclbf::filter::GridField;
use hclbf::grid::{CellKind, Grid, Mask};

/// A random 6×6 grid field (random W on free cells, ~20 % unsafe, one goal).
fn small_grid_field() -> impl Strategy<Value = Field> {
    (
        prop::collection::vec((0.0..1.0f64, 1e-3..1.0f64), 36),
        0usize..36,
    )
        .prop_map(|(cells, goal)| {
            let grid = Grid::new([0.0, 0.0], 0.5, [6, 6]).unwrap();
            let (kinds, log_w): (Vec<_>, Vec<_>) = cells
                .iter()
                .enumerate()
                .map(|(i, (u, w))| {
                    if i == goal {
                        (CellKind::Goal, 0.0)
                    } else if *u < 0.2 {
                        (CellKind::Unsafe, f64::NEG_INFINITY)
                    } else {
                        (CellKind::Free, w.ln())
                    }
                })
                .unzip();
            Field::from_log_w(&Mask::new(grid, kinds).unwrap(), log_w).unwrap()
        })
}

proptest! {
    #![proptest_config(cfg(512))]

    /// Paper filter on the grid field, with the field's own value and gradient as the
    /// reference: bit-exact acceptance when ∇Vᵀu ≤ −kα V, else the output satisfies it to
    /// rounding; where ∇V = 0 and V > 0 (outside the grid, or a flat spot) it holds.
    #[test]
    fn paper_on_grid(f in small_grid_field(), fp in [-0.2..3.2f64, -0.2..3.2f64],
                     u in vec2(5.0), k in 0.1..5.0f64) {
        let gf = GridField::new(&f);
        let s = FilterSettings::builder().k_alpha(k).dt(0.01).build().unwrap();
        let mut pf = PaperFilter::new(s);
        let out = pf.filter(&gf, fp.into(), u.into(), 0.0);
        let (v, g) = (f.value(fp.into()), f.gradient(fp.into()));
        prop_assert!(out.command.iter().all(|x| x.is_finite()));
        if dot(g.into(), u) <= -k * v {
            prop_assert_eq!(out.command, hclbf::Vector::from(u));
            prop_assert_eq!(out.status, FilterStatus::Accepted);
        } else if g == hclbf::vector(0.0, 0.0) {
            prop_assert_eq!(out.command, hclbf::Vector::zeros());
            let empty = matches!(
                out.status,
                FilterStatus::Infeasible { reason: Infeasibility::EmptyHalfspace, .. }
            );
            prop_assert!(empty, "status {:?}", out.status);
        } else {
            prop_assert_eq!(out.status, FilterStatus::Projected);
            prop_assert!(dot(g.into(), out.command.into()) + k * v
                <= 1e-12 * (norm(g.into()) * norm(out.command.into()) + k * v.abs()));
        }
    }
}

proptest! {
    #![proptest_config(cfg(512))]

    /// `Field::value_and_gradient` is bit for bit `(Field::value, Field::gradient)`, inside
    /// the grid, on its border lines, outside it and for non-finite points (the reference is
    /// the two separate accessors, each of which locates the patch on its own).
    #[test]
    fn value_and_gradient_is_value_plus_gradient(
        f in small_grid_field(),
        fp in prop_oneof![
            4 => [-0.2..3.2f64, -0.2..3.2f64],
            // Lines through cell centres and cell borders (kinks of the interpolant, and the
            // half-open edge of the grid box).
            2 => (0usize..13, 0usize..13, -0.2..3.2f64, any::<bool>()).prop_map(|(i, j, x, sw)| {
                let (a, b) = (i as f64 * 0.25, j as f64 * 0.25);
                if sw { [a, x] } else { [x, b] }
            }),
            1 => prop::sample::select(vec![
                [f64::NAN, 1.0], [1.0, f64::INFINITY], [f64::NEG_INFINITY, f64::NAN],
                [3.0, 3.0], [0.0, 0.0], [3.0 - 1e-15, 1.0], [-0.0, 2.9999999999999996],
            ]),
        ]) {
        let (v, g) = f.value_and_gradient(fp.into());
        let (v0, g0) = (f.value(fp.into()), f.gradient(fp.into()));
        prop_assert_eq!(v.to_bits(), v0.to_bits());
        prop_assert_eq!([g[0].to_bits(), g[1].to_bits()], [g0[0].to_bits(), g0[1].to_bits()]);
        // Outside the half-open grid box (as `Grid::cell_of` defines it): V = 1, ∇V = 0.
        if f.grid().cell_of(fp.into()).is_none() {
            prop_assert_eq!((v, g), (1.0, hclbf::Vector::zeros()));
        }
        let gf = GridField::new(&f);
        let (vb, gb) = BarrierField::value_and_gradient(&gf, fp.into());
        prop_assert_eq!(vb.to_bits(), v0.to_bits());
        prop_assert_eq!([gb[0].to_bits(), gb[1].to_bits()], [g0[0].to_bits(), g0[1].to_bits()]);
    }
}
