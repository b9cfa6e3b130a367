//! Closed loops on a solved grid field: every policy through the `barrier` and `clf-cbf`
//! filters stays safe (checked by dense sampling of every step with the field's own
//! `value` and `kind_at`), and the goal policy through `paper` makes progress.

use hclbf::Field;
use hclbf::filter::{
    BarrierField, BarrierFilter, ClfCbfFilter, FilterSettings, GridField, PaperFilter, SafetyFilter,
};
use hclbf::grid::{CellKind, Grid, Mask};
use hclbf::policy::{
    Admittance, AlongGradient, GoalPolicy, Policy, RandomPolicy, TowardNearestUnsafe,
    unsafe_centres,
};
use hclbf::sim::run_field_loop;
use hclbf::solve::{LaplaceSolver, default_solver};

/// 24×24 unit cells, a wall with a gap, goal in the upper right.
fn field() -> Field {
    let grid = Grid::new([0.0, 0.0], 1.0, [24, 24]).unwrap();
    let mut m = Mask::filled(grid, CellKind::Free);
    m.set_rect(10, 0, 12, 16, CellKind::Unsafe);
    m.set_rect(4, 18, 8, 21, CellKind::Unsafe);
    m.set_rect(20, 20, 22, 22, CellKind::Goal);
    default_solver().solve(&m, None).unwrap().field
}

fn check_trace(f: &Field, trace: &[hclbf::sim::FieldLoopStep], c: f64) {
    for s in trace {
        assert!(s.out.command.iter().all(|x| x.is_finite()));
        for k in 0..=200 {
            let t = k as f64 / 200.0;
            let q = [
                s.p[0] + t * (s.out.next[0] - s.p[0]),
                s.p[1] + t * (s.out.next[1] - s.p[1]),
            ];
            assert!(
                f.value(q.into()) <= c + 1e-12,
                "V = {} > {c} at {q:?}",
                f.value(q.into())
            );
            assert_ne!(f.kind_at(q.into()), CellKind::Unsafe, "unsafe at {q:?}");
        }
    }
}

#[test]
fn every_policy_stays_safe_through_barrier_and_clf_cbf() {
    let f = field();
    let gf = GridField::new(&f);
    let c_star = gf.certified_level();
    assert!(c_star > 0.5, "c* = {c_star}");
    let c = 0.98 * c_star;
    let s = FilterSettings::builder()
        .level(c)
        .dt(0.1)
        .u_max(2.0)
        .build()
        .unwrap();
    let adm = Admittance::new(1.0).unwrap();
    // Far from the goal V rounds to within 1e-4 of 1 (above c*): start where V < c.
    let p0 = [15.0, 15.0];
    assert!(
        gf.value(p0.into()) <= c,
        "start V = {}",
        gf.value(p0.into())
    );
    let goal = [21.0, 21.0];
    let policies: Vec<Box<dyn Policy + '_>> = vec![
        Box::new(GoalPolicy::new(1.0, 0.2).unwrap()),
        Box::new(TowardNearestUnsafe::new(unsafe_centres(&f), 5.0).unwrap()),
        Box::new(AlongGradient::new(&gf, 5.0).unwrap()),
        Box::new(RandomPolicy::new(5.0, 42).unwrap()),
    ];
    for mut pol in policies {
        let mut filters: Vec<Box<dyn SafetyFilter<GridField>>> = vec![
            Box::new(BarrierFilter::new(s, &gf).unwrap()),
            Box::new(ClfCbfFilter::new(s, &gf).unwrap()),
        ];
        for filt in &mut filters {
            let trace = run_field_loop(&gf, filt.as_mut(), &mut pol, adm, p0, goal, 400);
            check_trace(&f, &trace, c);
            assert_eq!(filt.stats().steps, 400);
            if pol.name().starts_with("adversarial") {
                // The adversaries must actually press on the barrier.
                assert!(
                    filt.stats().projected > 0,
                    "{} {:?}",
                    pol.name(),
                    filt.stats()
                );
            }
        }
    }
}

#[test]
fn paper_filter_descends_with_small_steps_near_the_goal() {
    let f = field();
    let gf = GridField::new(&f);
    let s = FilterSettings::builder().dt(0.01).build().unwrap();
    let mut filt = PaperFilter::new(s);
    let mut pol = GoalPolicy::new(1.0, 0.2).unwrap();
    let adm = Admittance::new(1.0).unwrap();
    let p0 = [17.0, 17.0];
    let trace = run_field_loop(&gf, &mut filt, &mut pol, adm, p0, [21.0, 21.0], 2000);
    let end = trace.last().unwrap().out.next;
    // The decrease condition forces dV/dt ≤ −kα V along the flow; with small steps V
    // must fall well below its start value.
    assert!(
        gf.value(end) < 0.5 * gf.value(p0.into()),
        "V: {} → {}",
        gf.value(p0.into()),
        gf.value(end)
    );
}

/// The paper's rule far from the goal: V ≈ 1 − 4e-5 and ‖∇V‖ ≈ 2e-5, so the projection
/// demands a speed of about kα V / ‖∇V‖ ≈ 5e4 cells/s, and one step leaves the grid
/// (into the unsafe outside). Kept as a regression of the documented failure mode.
#[test]
fn paper_filter_jumps_out_of_the_grid_far_from_the_goal() {
    let f = field();
    let gf = GridField::new(&f);
    let s = FilterSettings::builder().dt(0.05).build().unwrap();
    let mut filt = PaperFilter::new(s);
    let mut pol = GoalPolicy::new(1.0, 0.2).unwrap();
    let adm = Admittance::new(1.0).unwrap();
    let trace = run_field_loop(&gf, &mut filt, &mut pol, adm, [3.0, 3.0], [21.0, 21.0], 3);
    assert_eq!(
        f.kind_at(trace[0].out.next),
        CellKind::Unsafe,
        "{:?}",
        trace[0].out
    );
}

/// Far from the goal V rounds to nearly 1, above c*: the start is outside the certified
/// set and the sampled-data step runs in recovery mode (V must not rise along a step;
/// the exact segment test keeps unsafe cells untouched). The goal policy still makes
/// progress and never touches an unsafe cell.
#[test]
fn barrier_recovers_from_a_far_start() {
    let f = field();
    let gf = GridField::new(&f);
    let c = 0.98 * gf.certified_level();
    let s = FilterSettings::builder().level(c).dt(0.1).build().unwrap();
    let mut filt = BarrierFilter::new(s, &gf).unwrap();
    let mut pol = GoalPolicy::new(1.0, 0.2).unwrap();
    let adm = Admittance::new(1.0).unwrap();
    let p0 = [3.0, 3.0];
    assert!(gf.value(p0.into()) > c);
    let trace = run_field_loop(&gf, &mut filt, &mut pol, adm, p0, [21.0, 21.0], 1000);
    for st in &trace {
        for k in 0..=200 {
            let t = k as f64 / 200.0;
            let q = [
                st.p[0] + t * (st.out.next[0] - st.p[0]),
                st.p[1] + t * (st.out.next[1] - st.p[1]),
            ];
            assert_ne!(f.kind_at(q.into()), CellKind::Unsafe, "unsafe at {q:?}");
            assert!(f.value(q.into()) <= gf.value(st.p.into()).max(c) + 1e-12);
        }
    }
    let end = trace.last().unwrap().out.next;
    assert!(
        gf.value(end) < gf.value(p0.into()),
        "no progress: stuck at {end:?}"
    );
}
