//! The judge against hand-computed expectations.

use super::*;
use crate::stl::parse;

fn judge(formula: &str) -> Judge {
    Judge::new(&parse(formula).unwrap()).unwrap()
}

/// A unit box kept out over `[0, 10]`, a goal the judge leaves to the robustness.
const WALL: &str =
    "F[0,10](x >= 3 & x <= 4 & y >= 0 & y <= 1) & G[0,10] !(x >= 1 & x <= 2 & y >= 0 & y <= 1)";

#[test]
fn reads_keep_out_and_keep_in_boxes_from_the_text() {
    let j = judge(
        "G[0,5](x >= 0 & x < 4 & !(y > 3)) & G[1,2] !(x > 1 & x <= 2 & y == 0.5) & F[0,5](x >= 1)",
    );
    let r = j.regions();
    assert_eq!(r.len(), 2);
    assert_eq!(r[0].kind, JudgeRegionKind::KeepIn);
    assert_eq!(r[0].lo, [0.0, f64::NEG_INFINITY]);
    assert_eq!(r[0].hi, [4.0, 3.0]);
    assert_eq!(r[0].interval, [0.0, 5.0]);
    assert_eq!(r[1].kind, JudgeRegionKind::KeepOut);
    assert_eq!(
        (r[1].lo, r[1].hi),
        ([1.0, 0.5], [2.0, 0.5]),
        "closure of the box"
    );
    assert_eq!(r[1].interval, [1.0, 2.0]);
    assert!(!r[0].empty && !r[1].empty);
    let empty = judge("G[0,1] !(x > 1 & x < 1) & F[0,1](x >= 0)");
    assert!(empty.regions()[0].empty);
    assert!(!judge("G[0,1] !(x >= 1 & x <= 1) & F[0,1](x >= 0)").regions()[0].empty);
}

/// The boxes come from the formula after the audit's equivalence rewrites: a disjunctive
/// keep-out is two boxes, a disjunction under `G` one keep-out box.
#[test]
fn reads_the_rewritten_formula() {
    let j = judge("G[0,1] !((x >= 0 & x <= 1) | (y >= 2 & y <= 3)) & F[0,1](x >= 5)");
    let r = j.regions();
    assert_eq!(r.len(), 2);
    assert!(r.iter().all(|r| r.kind == JudgeRegionKind::KeepOut));
    assert_eq!((r[0].lo[0], r[0].hi[0]), (0.0, 1.0));
    assert_eq!((r[1].lo[1], r[1].hi[1]), (2.0, 3.0));
    // `G (x > 1 | y > 1)` is `G !(x <= 1 & y <= 1)`.
    let j = judge("G[0,1](x > 1 | y > 1) & F[0,1](x >= 5)");
    assert_eq!(j.regions()[0].kind, JudgeRegionKind::KeepOut);
    assert_eq!(j.regions()[0].hi, [1.0, 1.0]);
    // The robustness is the formula's as written.
    assert_eq!(
        j.judge(&[0.0], &[[2.0, 0.0]], 0.0).robustness,
        Some(-3.0),
        "min(F[0,1](x >= 5), G …) on a one-sample trace at x = 2"
    );
}

/// The left side of an until holds up to the goal's first sample strictly inside its box,
/// and is free after it.
#[test]
fn an_until_box_is_released_by_its_goal() {
    let j =
        judge("!(x >= 1 & x <= 2 & y >= 0 & y <= 1) U[0,10] (x >= 4 & x <= 5 & y >= 0 & y <= 1)");
    assert_eq!(j.regions().len(), 1);
    assert_eq!(j.regions()[0].until, Some(0));
    assert_eq!(j.regions()[0].interval, [0.0, 10.0]);
    // A hop across the box before the goal: a segment entry, which the samples' robustness
    // cannot see.
    let hop = j.judge(&[0.0, 1.0, 2.0], &[[0.5, 0.5], [2.5, 0.5], [4.5, 0.5]], 0.0);
    assert_eq!(hop.entries.len(), 1, "{hop:?}");
    assert_eq!(
        (hop.entries[0].step, hop.entries[0].kind),
        (0, EntryKind::Segment)
    );
    assert!(hop.robustness.unwrap() > 0.0);
    // A sample in the box before the goal: entries, and the formula is violated.
    let inside = j.judge(&[0.0, 1.0, 2.0], &[[0.5, 0.5], [1.5, 0.5], [4.5, 0.5]], 0.0);
    assert_eq!(inside.entries[0].step, 0, "{inside:?}");
    assert!(inside.robustness.unwrap() < 0.0);
    // The goal first, then back through the box: no entry, and the formula holds.
    let after = j.judge(
        &[0.0, 1.0, 2.0, 3.0],
        &[[4.5, 2.5], [4.5, 0.5], [1.5, 0.5], [0.5, 0.5]],
        0.0,
    );
    assert!(after.entries.is_empty(), "{after:?}");
    assert!(after.robustness.unwrap() > 0.0);
    // On the goal box's boundary is not yet inside: the box is not released.
    let edge = j.judge(&[0.0, 1.0], &[[4.0, 0.5], [1.5, 0.5]], 0.0);
    assert_eq!(edge.entries.len(), 2, "{edge:?}");
}

#[test]
fn refuses_what_it_cannot_read() {
    for f in [
        "G[0,1](z > 1)",
        "G[0,1] !(z > 1 | y > 1)",
        "G[0,1](x > 1) | F[0,1](y > 1)",
    ] {
        let e = Judge::new(&parse(f).unwrap()).unwrap_err();
        assert!(e.to_string().contains("the judge cannot read"), "{f}: {e}");
    }
}

#[test]
fn a_hop_across_the_wall_is_a_segment_entry() {
    // Samples on both sides of the wall x in [1, 2]; neither is in it.
    let j = judge(WALL);
    let v = j.judge(&[0.0, 1.0], &[[0.5, 0.5], [2.5, 0.5]], 0.0);
    assert_eq!(v.entries.len(), 1);
    let e = &v.entries[0];
    assert_eq!((e.step, e.kind, e.region), (0, EntryKind::Segment, Some(0)));
    assert_eq!(e.distance, Some(0.0));
}

#[test]
fn corner_graze_edge_and_boundary() {
    let j = judge(WALL);
    // Passing the corner (2, 1) along x + y = 3.2: distance 0.2/√2 ≈ 0.1414. A body of
    // radius 0.15 grazes it, one of 0.14 does not.
    let (t, p) = ([0.0, 1.0], [[1.8, 1.4], [2.4, 0.8]]);
    let d = 0.2 / 2f64.sqrt();
    let v = j.judge(&t, &p, 0.15);
    assert_eq!(v.entries.len(), 1);
    assert!((v.entries[0].distance.unwrap() - d).abs() < 1e-15);
    assert!(j.judge(&t, &p, 0.14).safe());
    assert!(j.judge(&t, &p, 0.0).safe());
    // Through the corner exactly: touching counts for the point.
    let v = j.judge(&t, &[[1.5, 1.5], [2.5, 0.5]], 0.0);
    assert_eq!(v.entries.len(), 1);
    // Along the top edge y = 1, from outside the box in x.
    let v = j.judge(&t, &[[0.0, 1.0], [3.0, 1.0]], 0.0);
    assert_eq!(v.entries.len(), 1);
    // A sample exactly on the left edge: the sample and both segments at it.
    let v = j.judge(&[0.0, 1.0, 2.0], &[[0.5, 0.5], [1.0, 0.5], [0.5, 0.5]], 0.0);
    let kinds: Vec<_> = v.entries.iter().map(|e| (e.step, e.kind)).collect();
    assert_eq!(
        kinds,
        [
            (0, EntryKind::Segment),
            (1, EntryKind::Point),
            (1, EntryKind::Segment)
        ]
    );
}

#[test]
fn keep_in_by_depth() {
    let j = judge("G[0,10](x >= 0 & x <= 1) & F[0,10](x >= 0.5)");
    // On the boundary: in for the point, not for a body.
    assert!(j.judge(&[0.0, 1.0], &[[0.5, 0.0], [1.0, 7.0]], 0.0).safe());
    let v = j.judge(&[0.0, 1.0], &[[0.5, 0.0], [1.0, 7.0]], 0.1);
    assert_eq!(v.entries.len(), 2, "the segment and its end sample");
    let v = j.judge(&[0.0], &[[1.25, 0.0]], 0.0);
    assert_eq!(v.entries[0].distance, Some(-0.25));
}

#[test]
fn the_time_part_of_a_step_decides() {
    // A box that holds over [1.25, 1.5] only, met by the middle of a step from t = 1 to 2.
    let j = judge("G[1.25,1.5] !(x >= 0.4 & x <= 0.6) & F[0,10](x >= 9)");
    let (t, p) = ([1.0, 2.0], [[0.0, 0.0], [1.0, 0.0]]);
    let v = j.judge(&t, &p, 0.0);
    assert_eq!(
        v.entries.len(),
        1,
        "no sample in the interval, the segment in it"
    );
    assert_eq!(v.entries[0].kind, EntryKind::Segment);
    // Over [1.25, 1.5] the point covers x in [0.25, 0.5]: it reaches the box at 0.4.
    // Moving twice as slowly it covers [0.125, 0.25], and stays 0.15 short.
    let v = j.judge(&t, &[[0.0, 0.0], [0.5, 0.0]], 0.0);
    assert!(v.safe());
    let v = j.judge(&t, &[[0.0, 0.0], [0.5, 0.0]], 0.16);
    assert_eq!(v.entries.len(), 1);
    assert!((v.entries[0].distance.unwrap() - 0.15).abs() < 1e-15);
    // After the interval: nothing.
    assert!(j.judge(&[2.0, 3.0], &[[0.0, 0.0], [1.0, 0.0]], 0.0).safe());
}

#[test]
fn workspace_and_non_finite_samples() {
    let j = judge(WALL).with_workspace([0.0, 0.0], [5.0, 5.0]);
    let v = j.judge(&[0.0, 1.0], &[[4.5, 4.5], [5.5, 4.5]], 0.3);
    let regions: Vec<_> = v.entries.iter().map(|e| (e.kind, e.region)).collect();
    assert_eq!(
        regions,
        [(EntryKind::Segment, Some(1)), (EntryKind::Point, Some(1))]
    );
    let v = j.judge(&[0.0, 1.0], &[[4.5, 4.5], [f64::NAN, 4.5]], 0.0);
    assert_eq!(v.entries.len(), 1);
    assert_eq!(v.entries[0].kind, EntryKind::NotFinite);
    assert_eq!(v.entries[0].distance, None);
    assert!(v.robustness.is_none() && v.note.is_some());
}

#[test]
fn robustness_agrees_with_the_points() {
    let j = judge(WALL);
    // Through the middle of the wall at a sample (t = 1), then to the goal by t = 2.
    let t = [0.0, 1.0, 2.0];
    let p = [[0.5, 0.5], [1.5, 0.5], [3.5, 0.5]];
    let v = j.judge(&t, &p, 0.0);
    // At (1.5, 0.5) the negated box has robustness −min(0.5, 0.5, 0.5, 0.5) = −0.5; the goal
    // is reached at t = 2 with robustness min(0.5, 0.5, 0.5, 0.5) = 0.5.
    assert_eq!(v.safety_robustness, Some(-0.5));
    assert_eq!(v.robustness, Some(-0.5));
    assert!(!v.safe() && v.consistent());
    // Around the wall: 0.5 clear of it at every sample (the closest, (1.5, 1.5), is 0.5
    // above it).
    let p = [[0.5, 1.5], [1.5, 1.5], [3.5, 0.5]];
    let v = j.judge(&t, &p, 0.0);
    assert!(v.safe() && v.consistent());
    assert_eq!(v.safety_robustness, Some(0.5));
    // Bounds that are no multiple of the period: not computed, said why.
    let v = j.judge(&[0.0, 0.3], &[[0.5, 1.5], [0.5, 1.5]], 0.0);
    assert!(v.robustness.is_none());
    assert!(v.note.unwrap().contains("multiple"));
}

#[test]
fn disagreements_both_ways() {
    let j = judge(WALL);
    let (t, p) = ([0.0, 1.0], [[0.5, 0.5], [2.5, 0.5]]);
    let v = j.judge(&t, &p, 0.0);
    let hop = CellEntry {
        step: 0,
        segment: true,
        outside: false,
    };
    // The checker saw the hop: agreed.
    assert!(j.disagreements(&v, &[hop], &t, &p, 0.1, 1e-9).is_empty());
    // The checker missed it.
    let d = j.disagreements(&v, &[], &t, &p, 0.1, 1e-9);
    assert_eq!(d.len(), 1);
    assert!(
        d[0].message.contains("the judge finds an entry"),
        "{}",
        d[0].message
    );
    // A checker entry of a sample 0.1 left of the wall is within a cell of 0.1 (√2·0.1);
    // 0.5 left is not.
    for (x, expect) in [(0.9, 0), (0.5, 1)] {
        let p = [[x, 0.5], [x, 0.5]];
        let v = j.judge(&t, &p, 0.0);
        assert!(v.safe());
        let c = CellEntry {
            step: 0,
            segment: false,
            outside: false,
        };
        let d = j.disagreements(&v, &[c], &t, &p, 0.1, 1e-9);
        assert_eq!(d.len(), expect, "{x}: {d:?}");
    }
    // A body entry within the checker's tolerance of the radius is granted.
    let p = [[0.5, 1.2], [2.5, 1.2]];
    let v = j.judge(&t, &p, 0.2);
    assert_eq!(v.entries.len(), 1);
    assert!(j.disagreements(&v, &[], &t, &p, 0.1, 1e-9).is_empty());
}
