//! The judge: is a trajectory safe by the formula itself?
//!
//! The cell checker (`sim::TrajectoryChecker`) judges by the compiled masks, so a fault in
//! compilation reaches the field, the filter and the checker alike and they agree on the
//! wrong cells. The judge reads only the formula: it takes the boxes of the `G` conjuncts
//! from the parsed STL (its own reading, not `compile`'s: the layering test keeps this
//! module off `compile`), each with its time interval, and decides every entry by exact
//! segment/box geometry ([`geometry`]) and with the STL robustness of the trajectory (our
//! evaluator, which `tests/rtamt.rs` checks against RTAMT).
//!
//! The rules, for a body of radius `r` around the trajectory (0: the point):
//! - boxes are closed: open ends are taken as closed and `!=` lines are ignored, so a box is
//!   the closure of its region;
//! - a keep-out box `G[a,b] !(B)` is entered when the part of a step's segment that lies in
//!   time in `[a, b]` (the robot moves along the segment at constant speed) comes within
//!   distance `r` of `B` (distance `≤ r`; touching counts);
//! - a keep-in box `G[a,b](B)` is left when a point of that part is closer than `r` to the
//!   outside of `B` or outside it (depth `< r`; on the boundary is inside for the point);
//! - every sample is also judged alone at its own time, and a sample that is not a finite
//!   point is an entry;
//! - the workspace (when given) is a keep-in box for the point at all times;
//! - the left side of `φ U[a,b] ψ` is read like a `G[0,b]` body, up to the first sample in
//!   `[a, b]` strictly inside one of ψ's boxes (the earliest witness of the until: the
//!   weakest requirement the formula makes of φ; on a boundary counts as not yet, so a
//!   release is never early); after it, its boxes are free;
//! - the boxes are read from the formula with the audit's equivalence rewrites applied
//!   (`stl::normalized`: `G !(A | B)` is two keep-out boxes), and the robustness is that of
//!   the formula as written.
//!
//! The cell checker may report more than the judge (cells round every box outward by up to
//! a cell, and it holds each step's whole segment against the regions active at either of
//! its ends), never less: [`Judge::disagreements`] says where that fails.

mod geometry;

use serde::Serialize;

use crate::stl::{CmpOp, Formula, Trace, robustness};
use geometry::{depth_in_box, point_box_distance, segment_box_distance};

/// What a region of the judge forbids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum JudgeRegionKind {
    /// `G[a,b] !(box)`: stay out of the box.
    KeepOut,
    /// `G[a,b](box)`: stay in the box.
    KeepIn,
    /// The scenario's workspace: the point stays in it at all times.
    Workspace,
}

/// A closed box of the formula with its time interval.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JudgeRegion {
    /// Keep-out, keep-in or the workspace.
    pub kind: JudgeRegionKind,
    /// Lower corner (bounds may be −∞).
    pub lo: [f64; 2],
    /// Upper corner (bounds may be +∞).
    pub hi: [f64; 2],
    /// Whether the region holds no point (`x > 1 & x < 1`): a keep-out box that is never
    /// met, a keep-in box that is always left.
    pub empty: bool,
    /// `[a, b]` in seconds (`b` may be ∞).
    pub interval: [f64; 2],
    /// The conjunct as printed STL (`workspace` for the workspace).
    pub source: String,
    /// For the left side of an until: its index among the untils, whose goal's first
    /// sample releases the box.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub until: Option<usize>,
}

/// The goal of an until, as the judge reads it: its closed boxes and its window.
#[derive(Clone, Debug, PartialEq)]
struct UntilGoal {
    boxes: Vec<([f64; 2], [f64; 2])>,
    window: [f64; 2],
}

impl UntilGoal {
    /// The first sample time in the window strictly inside one of the boxes (∞: none).
    fn release(&self, times: &[f64], points: &[[f64; 2]]) -> f64 {
        let [a, b] = self.window;
        times
            .iter()
            .zip(points)
            .find(|&(&t, p)| {
                a <= t
                    && t <= b
                    && self
                        .boxes
                        .iter()
                        .any(|(lo, hi)| (0..2).all(|j| lo[j] < p[j] && p[j] < hi[j]))
            })
            .map_or(f64::INFINITY, |(&t, _)| t)
    }
}

impl JudgeRegion {
    fn active(&self, t: f64) -> bool {
        self.interval[0] <= t && t <= self.interval[1]
    }
}

/// Why the judge cannot read a formula.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum JudgeError {
    /// A conjunct is neither `G[a,b]` over boxes and negated boxes nor `F[a,b]` (which the
    /// judge leaves to the robustness).
    #[error(
        "the judge cannot read `{conjunct}`: {reason} (the safety judge reads `G[a,b]` over boxes and negated boxes; run `hclbf audit` for the fragment)"
    )]
    Unsupported {
        /// The conjunct, printed.
        conjunct: String,
        /// Why.
        reason: String,
    },
}

/// How an entry was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EntryKind {
    /// A sample, at its own time.
    Point,
    /// The segment between two samples (the part of it in the region's interval).
    Segment,
    /// A sample that is not a finite point.
    NotFinite,
}

/// One unsafe entry found by the judge.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Entry {
    /// The sample (for a segment: its first end).
    pub step: usize,
    /// Its time.
    pub t: f64,
    /// Point, segment or not finite.
    pub kind: EntryKind,
    /// Index of the region in [`Judge::regions`] (`None` for a point that is not finite).
    pub region: Option<usize>,
    /// Keep-out: the distance from the point or segment to the box; keep-in and the
    /// workspace: the least depth inside the box (negative outside, −∞ for an empty box).
    /// `None` for a sample that is not finite.
    pub distance: Option<f64>,
}

/// The judge's verdict on one trajectory.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Judgement {
    /// The body radius judged (m).
    pub radius: f64,
    /// Every entry, in step order (at most one per sample and one per segment: the first
    /// region met).
    pub entries: Vec<Entry>,
    /// STL robustness at t = 0 of the whole formula on the samples (`None`: see `note`).
    pub robustness: Option<f64>,
    /// STL robustness at t = 0 of the conjunction of the `G` conjuncts alone.
    pub safety_robustness: Option<f64>,
    /// Why the robustness was not computed, if it was not.
    pub note: Option<String>,
}

impl Judgement {
    /// Whether the judge found no entry.
    pub fn safe(&self) -> bool {
        self.entries.is_empty()
    }

    /// Whether the robustness agrees with the geometry: a negative safety robustness means
    /// a sample strictly inside a keep-out box (or outside a keep-in one) at a time its
    /// conjunct holds, which the point rule must have found.
    pub fn consistent(&self) -> bool {
        !(self.safety_robustness.is_some_and(|r| r < 0.0) && self.entries.is_empty())
    }

    /// One line for the command line: the verdict, the first entry, the robustness.
    pub fn describe(&self, judge: &Judge) -> String {
        let verdict = match self.entries.first() {
            None => "no entry".to_owned(),
            Some(e) => {
                let what = match (e.kind, e.region) {
                    (EntryKind::NotFinite, _) | (_, None) => {
                        "a sample is not a finite point".to_owned()
                    }
                    (kind, Some(k)) => {
                        let r = &judge.regions[k];
                        let by = if kind == EntryKind::Point {
                            "the sample"
                        } else {
                            "the step's segment"
                        };
                        match r.kind {
                            JudgeRegionKind::KeepOut => format!(
                                "{by} comes within {} m of the box of `{}` (distance {:.4} m)",
                                self.radius,
                                r.source,
                                e.distance.unwrap_or(0.0)
                            ),
                            JudgeRegionKind::KeepIn => format!(
                                "{by} is less than {} m inside the box of `{}` (depth {:.4} m)",
                                self.radius,
                                r.source,
                                e.distance.unwrap_or(0.0)
                            ),
                            JudgeRegionKind::Workspace => {
                                format!("{by} leaves the workspace")
                            }
                        }
                    }
                };
                format!(
                    "{} (first: step {}, t = {:.3} s: {what})",
                    if self.entries.len() == 1 {
                        "1 entry".to_owned()
                    } else {
                        format!("{} entries", self.entries.len())
                    },
                    e.step,
                    e.t
                )
            }
        };
        let rho = match (self.safety_robustness, self.robustness, &self.note) {
            (Some(s), Some(r), _) => {
                format!("; STL robustness {r:.4} (safety conjuncts {s:.4})")
            }
            (None, Some(r), _) => format!("; STL robustness {r:.4}"),
            (_, _, Some(n)) => format!("; STL robustness not computed: {n}"),
            _ => String::new(),
        };
        format!(
            "{verdict} by the formula's boxes (exact distances, body radius {} m){rho}",
            self.radius
        )
    }
}

/// An entry of the cell checker, as [`Judge::disagreements`] compares it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellEntry {
    /// The sample (for a segment: its first end).
    pub step: usize,
    /// Whether it is the step's segment (else the sample).
    pub segment: bool,
    /// Whether it is outside the workspace or a sample that is not finite (the workspace
    /// is judged by the judge's own workspace box).
    pub outside: bool,
}

/// Where the judge and the cell checker disagree.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Disagreement {
    /// The sample (for a segment: its first end).
    pub step: usize,
    /// In words.
    pub message: String,
}

/// The judge of one formula.
#[derive(Clone, Debug, PartialEq)]
pub struct Judge {
    regions: Vec<JudgeRegion>,
    untils: Vec<UntilGoal>,
    formula: Formula,
    safety: Option<Formula>,
}

impl Judge {
    /// Reads the `G` conjuncts of `formula` (and the left sides of its untils) into boxes,
    /// after the audit's equivalence rewrites; `F` conjuncts and `true` are left to the
    /// robustness.
    pub fn new(formula: &Formula) -> Result<Judge, JudgeError> {
        let normal = crate::stl::normalized(formula);
        let mut conjuncts = Vec::new();
        conjunction(&normal, &mut conjuncts);
        let mut regions = Vec::new();
        let mut untils = Vec::new();
        let mut safety: Option<Formula> = None;
        for c in conjuncts {
            let unsupported = |reason: &str| JudgeError::Unsupported {
                conjunct: c.to_string(),
                reason: reason.to_owned(),
            };
            match c {
                // Goals, and patrols `G F` (liveness), are left to the robustness.
                Formula::True | Formula::Eventually(..) => continue,
                Formula::Always(_, body) if liveness(body) => continue,
                Formula::Always(i, body) => {
                    let interval = [i.lo, i.hi.unwrap_or(f64::INFINITY)];
                    read_body(c, body, interval, None, &mut regions)
                        .map_err(|r| unsupported(&r))?;
                    safety = Some(match safety {
                        None => c.clone(),
                        Some(s) => Formula::And(Box::new(s), Box::new(c.clone())),
                    });
                }
                Formula::Until(i, left, right) => {
                    let b = i.hi.unwrap_or(f64::INFINITY);
                    let mut alternatives = Vec::new();
                    disjunction(right, &mut alternatives);
                    let mut boxes = Vec::new();
                    for alt in alternatives {
                        let mut bx = Bounds::everything();
                        if !bx.literal(alt).map_err(|r| unsupported(&r))? {
                            return Err(unsupported(&format!(
                                "the goal `{alt}` of the until is not a box"
                            )));
                        }
                        boxes.push((bx.lo, bx.hi));
                    }
                    read_body(c, left, [0.0, b], Some(untils.len()), &mut regions)
                        .map_err(|r| unsupported(&r))?;
                    untils.push(UntilGoal {
                        boxes,
                        window: [i.lo, b],
                    });
                }
                _ => {
                    return Err(unsupported(
                        "each conjunct must be one G[a,b], F[a,b] or U[a,b] (or true)",
                    ));
                }
            }
        }
        Ok(Judge {
            regions,
            untils,
            formula: formula.clone(),
            safety,
        })
    }

    /// Also judges the workspace `[lo, hi]`: the point (not the body) stays in it.
    pub fn with_workspace(mut self, lo: [f64; 2], hi: [f64; 2]) -> Judge {
        self.regions.push(JudgeRegion {
            kind: JudgeRegionKind::Workspace,
            lo,
            hi,
            empty: false,
            interval: [f64::NEG_INFINITY, f64::INFINITY],
            source: "workspace".to_owned(),
            until: None,
        });
        self
    }

    /// The boxes judged, keep-out and keep-in in formula order, the workspace last.
    pub fn regions(&self) -> &[JudgeRegion] {
        &self.regions
    }

    /// Judges the trajectory `(t_k, p_k)` for a body of `radius` m (0: the point).
    pub fn judge(&self, times: &[f64], points: &[[f64; 2]], radius: f64) -> Judgement {
        let n = times.len().min(points.len());
        let finite = |p: [f64; 2]| p[0].is_finite() && p[1].is_finite();
        // The until boxes end at their goal's first sample.
        let releases: Vec<f64> = self
            .untils
            .iter()
            .map(|u| u.release(&times[..n], &points[..n]))
            .collect();
        let regions: Vec<JudgeRegion> = self
            .regions
            .iter()
            .map(|r| {
                let mut r = r.clone();
                if let Some(u) = r.until {
                    r.interval[1] = r.interval[1].min(releases[u]);
                }
                r
            })
            .collect();
        let mut entries = Vec::new();
        for k in 0..n {
            let (t, p) = (times[k], points[k]);
            if !finite(p) {
                entries.push(Entry {
                    step: k,
                    t,
                    kind: EntryKind::NotFinite,
                    region: None,
                    distance: None,
                });
                continue;
            }
            if let Some((region, distance)) =
                first_met(&regions, radius, |r| r.active(t).then_some((p, p)))
            {
                entries.push(Entry {
                    step: k,
                    t,
                    kind: EntryKind::Point,
                    region: Some(region),
                    distance: Some(distance),
                });
            }
            if k + 1 < n && finite(points[k + 1]) {
                let (t1, q) = (times[k + 1], points[k + 1]);
                if let Some((region, distance)) =
                    first_met(&regions, radius, |r| active_part(r, t, t1, p, q))
                {
                    entries.push(Entry {
                        step: k,
                        t,
                        kind: EntryKind::Segment,
                        region: Some(region),
                        distance: Some(distance),
                    });
                }
            }
        }
        let (robustness, safety_robustness, note) = self.robustness(&times[..n], &points[..n]);
        Judgement {
            radius,
            entries,
            robustness,
            safety_robustness,
            note,
        }
    }

    /// The robustness of the formula and of its safety conjuncts at t = 0, when the samples
    /// start at 0 with a uniform period (to 1e-9 of it, as `hclbf replay` asks).
    fn robustness(
        &self,
        times: &[f64],
        points: &[[f64; 2]],
    ) -> (Option<f64>, Option<f64>, Option<String>) {
        let n = times.len();
        if n == 0 {
            return (None, None, Some("the trajectory has no sample".into()));
        }
        let dt = if n > 1 {
            (times[n - 1] - times[0]) / (n - 1) as f64
        } else {
            1.0
        };
        let uniform = times[0] == 0.0
            && dt > 0.0
            && times
                .iter()
                .enumerate()
                .all(|(k, &t)| (t - k as f64 * dt).abs() <= 1e-9 * dt * (k.max(1) as f64));
        if !uniform {
            return (
                None,
                None,
                Some("the samples do not start at t = 0 with a uniform period".into()),
            );
        }
        let trace = match Trace::new(
            dt,
            vec![
                ("x".into(), points.iter().map(|p| p[0]).collect()),
                ("y".into(), points.iter().map(|p| p[1]).collect()),
            ],
        ) {
            Ok(t) => t,
            Err(e) => return (None, None, Some(e.to_string())),
        };
        let whole = robustness(&self.formula, &trace).map(|r| r[0]);
        let safety = self
            .safety
            .as_ref()
            .map(|s| robustness(s, &trace).map(|r| r[0]));
        let note = whole
            .as_ref()
            .err()
            .or(safety.as_ref().and_then(|s| s.as_ref().err()))
            .map(|e| e.to_string());
        (whole.ok(), safety.and_then(Result::ok), note)
    }

    /// How close a step comes to the regions as the cell checker holds them: the whole
    /// segment `[p, q]` (a point when `p = q`) against every formula region active at `t0`
    /// or at `t1`; keep-out by distance, keep-in by depth (0 outside). ∞ when none is
    /// active.
    fn margin(&self, t0: f64, t1: f64, p: [f64; 2], q: [f64; 2]) -> f64 {
        self.regions
            .iter()
            .filter(|r| r.kind != JudgeRegionKind::Workspace && (r.active(t0) || r.active(t1)))
            .map(|r| match r.kind {
                JudgeRegionKind::KeepOut if r.empty => f64::INFINITY,
                _ if r.empty => 0.0,
                JudgeRegionKind::KeepOut => segment_box_distance(p, q, r.lo, r.hi),
                _ => depth_in_box(p, r.lo, r.hi)
                    .min(depth_in_box(q, r.lo, r.hi))
                    .max(0.0),
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Where the judge's `judgement` of `(times, points)` and the cell checker's `cells`
    /// disagree, on a grid of cell side `cell`:
    /// - an entry of the judge at a sample (segment) with no entry of the checker at that
    ///   sample or the segment before (that segment or its end); except a body entry within
    ///   `body_tolerance` of the radius, which the checker's body test grants by design;
    /// - an entry of the checker inside the workspace that comes no closer than the radius
    ///   plus a cell diagonal (`√2·cell`, times 1 + 1e-9 for the cells' slack) to any
    ///   region active at either end of its step: cells round a box outward by less than
    ///   one cell, so that much is the checker's documented conservatism, no more.
    pub fn disagreements(
        &self,
        judgement: &Judgement,
        cells: &[CellEntry],
        times: &[f64],
        points: &[[f64; 2]],
        cell: f64,
        body_tolerance: f64,
    ) -> Vec<Disagreement> {
        let r = judgement.radius;
        let mut out = Vec::new();
        for e in &judgement.entries {
            let steps = match e.kind {
                EntryKind::Segment => [e.step, e.step + 1],
                _ => [e.step.saturating_sub(1), e.step],
            };
            let seen = cells.iter().any(|c| steps.contains(&c.step));
            let body_band = r > 0.0
                && e.distance.is_some_and(|d| d >= r - body_tolerance)
                && e.region
                    .is_some_and(|k| self.regions[k].kind != JudgeRegionKind::Workspace);
            if !seen && !body_band {
                let region = e
                    .region
                    .map_or("a sample that is not finite".to_owned(), |k| {
                        format!("`{}`", self.regions[k].source)
                    });
                let what = match e.kind {
                    EntryKind::Segment => "the segment",
                    _ => "a sample",
                };
                let distance = e
                    .distance
                    .map_or(String::new(), |d| format!(" at {d:.3e} m"));
                out.push(Disagreement {
                    step: e.step,
                    message: format!(
                        "the judge finds an entry the cell checker does not: step {} (t = {:.3} s), {what} of the trajectory, {region}{distance} (body radius {r} m)",
                        e.step, e.t
                    ),
                });
            }
        }
        let allowance = r + std::f64::consts::SQRT_2 * cell * (1.0 + 1e-9);
        let n = times.len().min(points.len());
        for c in cells.iter().filter(|c| !c.outside && c.step < n) {
            let k = c.step;
            let (t0, p) = (times[k], points[k]);
            let (t1, q) = if c.segment && k + 1 < n {
                (times[k + 1], points[k + 1])
            } else {
                (t0, p)
            };
            let m = self.margin(t0, t1, p, q);
            if m > allowance {
                out.push(Disagreement {
                    step: k,
                    message: format!(
                        "the cell checker finds an entry the formula's boxes do not explain: step {k} (t = {t0:.3} s), {} {m:.4} m from every active region, beyond the radius {r} m and a cell diagonal",
                        if c.segment { "the segment" } else { "a sample" }
                    ),
                });
            }
        }
        out
    }
}

/// The first of `regions` whose active part of a step (`part`: `None` when the region is not
/// active during it) the body of `radius` meets, with its distance (depth).
fn first_met(
    regions: &[JudgeRegion],
    radius: f64,
    part: impl Fn(&JudgeRegion) -> Option<([f64; 2], [f64; 2])>,
) -> Option<(usize, f64)> {
    regions.iter().enumerate().find_map(|(i, r)| {
        let (a, b) = part(r)?;
        let (d, met) = measure(r, a, b, radius);
        met.then_some((i, d))
    })
}

/// Reads a `G` body (or an until's left side) into keep-in and keep-out boxes, active
/// during `interval` (released by `until`'s goal when given).
fn read_body(
    c: &Formula,
    body: &Formula,
    interval: [f64; 2],
    until: Option<usize>,
    regions: &mut Vec<JudgeRegion>,
) -> Result<(), String> {
    let mut parts = Vec::new();
    conjunction(body, &mut parts);
    let mut keep_in = Bounds::everything();
    let mut any_literal = false;
    for part in parts {
        if keep_in.literal(part)? {
            any_literal = true;
            continue;
        }
        let Formula::Not(inner) = part else {
            return Err(format!("`{part}` is neither a literal nor a negated box"));
        };
        let mut b = Bounds::everything();
        let mut inner_parts = Vec::new();
        conjunction(inner, &mut inner_parts);
        for l in inner_parts {
            if !b.literal(l)? {
                return Err(format!(
                    "`{l}` inside a negated box is not an atom on x or y"
                ));
            }
        }
        regions.push(b.region(JudgeRegionKind::KeepOut, interval, c, until));
    }
    if any_literal {
        regions.push(keep_in.region(JudgeRegionKind::KeepIn, interval, c, until));
    }
    Ok(())
}

/// A patrol's or a response's body (`F`, or `A -> F`): liveness, which the robustness
/// judges.
fn liveness(body: &Formula) -> bool {
    match body {
        Formula::Eventually(..) => true,
        Formula::Implies(_, then) => matches!(**then, Formula::Eventually(..)),
        _ => false,
    }
}

/// The operands of a (nested) disjunction.
fn disjunction<'a>(f: &'a Formula, out: &mut Vec<&'a Formula>) {
    match f {
        Formula::Or(a, b) => {
            disjunction(a, out);
            disjunction(b, out);
        }
        _ => out.push(f),
    }
}

/// The part of the segment `[p, q]`, travelled at constant speed over `[t0, t1]`, that lies
/// in time in the region's interval; `None` when the two times do not meet it.
fn active_part(
    r: &JudgeRegion,
    t0: f64,
    t1: f64,
    p: [f64; 2],
    q: [f64; 2],
) -> Option<([f64; 2], [f64; 2])> {
    let [a, b] = r.interval;
    if t1 <= t0 {
        // No time passes: the segment is a jump, judged whole at either time.
        return (r.active(t0) || r.active(t1)).then_some((p, q));
    }
    let (s0, s1) = (a.max(t0), b.min(t1));
    if s0 > s1 {
        return None;
    }
    let at = |s: f64| {
        if s == t0 {
            p
        } else if s == t1 {
            q
        } else {
            let w = (s - t0) / (t1 - t0);
            [p[0] + w * (q[0] - p[0]), p[1] + w * (q[1] - p[1])]
        }
    };
    Some((at(s0), at(s1)))
}

/// The distance (keep-out) or least depth (keep-in, workspace) of the segment `[a, b]` for
/// region `r`, and whether a body of `radius` meets the region there. The workspace holds
/// the point (radius 0). Depth is concave along a segment inside a box and the box is
/// convex, so the ends decide a keep-in box.
fn measure(r: &JudgeRegion, a: [f64; 2], b: [f64; 2], radius: f64) -> (f64, bool) {
    if r.empty {
        return match r.kind {
            JudgeRegionKind::KeepOut => (f64::INFINITY, false),
            _ => (f64::NEG_INFINITY, true),
        };
    }
    match r.kind {
        JudgeRegionKind::KeepOut => {
            let d = if a == b {
                point_box_distance(a, r.lo, r.hi)
            } else {
                segment_box_distance(a, b, r.lo, r.hi)
            };
            (d, d <= radius)
        }
        JudgeRegionKind::KeepIn => {
            let d = depth_in_box(a, r.lo, r.hi).min(depth_in_box(b, r.lo, r.hi));
            (d, d < radius || d < 0.0)
        }
        JudgeRegionKind::Workspace => {
            let d = depth_in_box(a, r.lo, r.hi).min(depth_in_box(b, r.lo, r.hi));
            (d, d < 0.0)
        }
    }
}

/// The conjuncts of `f` (nested `&` flattened).
fn conjunction<'a>(f: &'a Formula, out: &mut Vec<&'a Formula>) {
    match f {
        Formula::And(a, b) => {
            conjunction(a, out);
            conjunction(b, out);
        }
        _ => out.push(f),
    }
}

/// A box being read from literals: its closure, and whether the region itself is empty
/// (which the closure alone cannot say: `x > 1 & x < 1` closes to the line `x = 1`).
struct Bounds {
    lo: [f64; 2],
    hi: [f64; 2],
    /// Per axis, whether the lower (upper) end is open.
    lo_open: [bool; 2],
    hi_open: [bool; 2],
}

impl Bounds {
    fn everything() -> Bounds {
        Bounds {
            lo: [f64::NEG_INFINITY; 2],
            hi: [f64::INFINITY; 2],
            lo_open: [true; 2],
            hi_open: [true; 2],
        }
    }

    /// Narrows the box by `f` when it is a literal (`true`, an atom on `x` or `y`, a
    /// negated atom, a conjunction of them): `Ok(true)`. `Ok(false)`: not a literal, and
    /// the box is unchanged. An atom on another variable is an error.
    fn literal(&mut self, f: &Formula) -> Result<bool, String> {
        match f {
            Formula::True => Ok(true),
            Formula::And(a, b) => {
                // Both or neither: a mixed conjunction is read part by part by the caller.
                let mut trial = Bounds { ..*self };
                if trial.literal(a)? && trial.literal(b)? {
                    *self = trial;
                    Ok(true)
                } else {
                    Ok(false)
                }
            }
            Formula::Pred { var, op, c } => self.atom(var, *op, *c).map(|()| true),
            Formula::Not(inner) => match &**inner {
                Formula::Pred { var, op, c } => self.atom(var, op.negate(), *c).map(|()| true),
                Formula::Not(atom) => self.literal(atom),
                _ => Ok(false),
            },
            _ => Ok(false),
        }
    }

    fn atom(&mut self, var: &str, op: CmpOp, c: f64) -> Result<(), String> {
        let j = match var {
            "x" => 0,
            "y" => 1,
            _ => {
                return Err(format!(
                    "the variable `{var}` is not a workspace axis (x or y)"
                ));
            }
        };
        // `!=` removes a line, which leaves the closure (and the region non-empty unless
        // it is that line, which a closed judge treats as the line).
        let (lower, upper, open) = match op {
            CmpOp::Ge => (true, false, false),
            CmpOp::Gt => (true, false, true),
            CmpOp::Le => (false, true, false),
            CmpOp::Lt => (false, true, true),
            CmpOp::Eq => (true, true, false),
            CmpOp::Ne => (false, false, false),
        };
        if lower {
            if c > self.lo[j] {
                (self.lo[j], self.lo_open[j]) = (c, open);
            } else if c == self.lo[j] {
                self.lo_open[j] |= open;
            }
        }
        if upper {
            if c < self.hi[j] {
                (self.hi[j], self.hi_open[j]) = (c, open);
            } else if c == self.hi[j] {
                self.hi_open[j] |= open;
            }
        }
        Ok(())
    }

    /// Whether no point satisfies the bounds.
    fn empty(&self) -> bool {
        (0..2).any(|j| {
            self.lo[j] > self.hi[j]
                || (self.lo[j] == self.hi[j] && (self.lo_open[j] || self.hi_open[j]))
        })
    }

    fn region(
        &self,
        kind: JudgeRegionKind,
        interval: [f64; 2],
        source: &Formula,
        until: Option<usize>,
    ) -> JudgeRegion {
        JudgeRegion {
            kind,
            lo: self.lo,
            hi: self.hi,
            empty: self.empty(),
            interval,
            source: source.to_string(),
            until,
        }
    }
}

#[cfg(test)]
mod tests;
