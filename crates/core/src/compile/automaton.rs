//! The state of the phase automaton along a run: which goal is current, when each goal was
//! reached, and the visits of a patrol. One implementation for every consumer (the closed
//! loop, the replay of recorded runs, the soundness property's runs), so they advance alike.
//!
//! Goals are pursued one at a time in the order of [`CompiledSpec::goals`]. A goal counts
//! when the run is in one of its goal cells (the caller says so: the cells of the field the
//! step ran on) at a time inside its window:
//! - an `F[a,b]` goal (or an until's): `[a, b]`;
//! - a later step of a sequence: `[t + c, t + d]`, `t` the time the step before it was
//!   reached (missed at once when that step was missed);
//! - a patrol `G[a,b] F[c,d] B`: the first visit in `[a + c, a + d]`, every next one at a
//!   later sample within `d − c` of the one before; it is complete (reached) at the first
//!   visit at or after `b + c`.
//!
//! A goal whose window has passed is missed, and the next one becomes current.
//!
//! A response `G[a,b](A → F[c,d] B)` is outside that order: every sample in `A` during
//! `[a, b]` is a trigger that obliges a visit to `B` within `[τ + c, τ + d]` of it. While an
//! obligation is pending the response interrupts the ordered goal (the response due first,
//! if several); a visit discharges every trigger it meets the window of; a trigger whose
//! window passes is a missed obligation, and the response is not pursued again.

use super::extract::CompiledSpec;

/// Where a run stands in the automaton.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    /// The current goal among those pursued in order.
    ordered: usize,
    /// The response being served, which interrupts the ordered goal.
    interrupt: Option<usize>,
    reached: Vec<Option<f64>>,
    /// The current patrol's last visit.
    last_visit: Option<f64>,
    /// Per response, the times of its pending triggers (samples in the trigger box).
    triggers: Vec<Vec<f64>>,
    /// Per response, whether an obligation was missed.
    failed: Vec<bool>,
    /// How far from a trigger box a position still counts as in it (m): the robot's
    /// tracking bound, since the arm may be that far from the position the loop observes.
    trigger_margin: f64,
}

impl Progress {
    /// The start of a run: goal 0 current, nothing reached (a response holds, with no
    /// obligation yet).
    pub fn new(spec: &CompiledSpec) -> Progress {
        let n = spec.goals.len();
        Progress {
            ordered: 0,
            interrupt: None,
            reached: spec
                .goals
                .iter()
                .map(|g| g.response.as_ref().map(|_| 0.0))
                .collect(),
            last_visit: None,
            triggers: vec![Vec::new(); n],
            failed: vec![false; n],
            trigger_margin: 0.0,
        }
    }

    /// The same start, with a position within `margin` metres of a response's trigger box
    /// (on every axis) counted as in it: the arm tracks the observed position to within
    /// `margin`, so it may be in the box when the position is not. Never fewer triggers
    /// than the STL semantics of the box at the position (`margin = 0`: exactly those).
    pub fn with_trigger_margin(mut self, margin: f64) -> Progress {
        self.trigger_margin = margin;
        self
    }

    /// The current goal: the response being served, else the ordered goal (the last one
    /// once every ordered goal is reached or missed).
    pub fn goal(&self) -> usize {
        self.interrupt.unwrap_or(self.ordered)
    }

    /// The time each goal was reached (a patrol: completed; a response: the time its last
    /// obligation was met, 0 before any), `None` if not (yet), or for a response with a
    /// pending or missed obligation.
    pub fn reached(&self) -> &[Option<f64>] {
        &self.reached
    }

    /// Whether every goal has been reached and no response is pending.
    pub fn done(&self) -> bool {
        self.reached.iter().all(Option::is_some)
    }

    /// The window in which a visit to the current goal counts now, `None` when it can no
    /// longer be met (a later step of a sequence whose step before was missed) or is
    /// reached. A patrol's window after a visit excludes that visit's time (the next visit
    /// is a later sample); a response's counts from its earliest pending trigger.
    pub fn window(&self, spec: &CompiledSpec) -> Option<[f64; 2]> {
        if let Some(r) = self.interrupt {
            let [c, d] = spec.goals[r].interval;
            let first = self.triggers[r].first()?;
            return Some([first + c, first + d]);
        }
        self.ordered_window(spec)
    }

    /// The current ordered goal's window (a patrol's after its last visit).
    fn ordered_window(&self, spec: &CompiledSpec) -> Option<[f64; 2]> {
        let k = self.ordered;
        if self.reached[k].is_some() {
            return None;
        }
        let g = &spec.goals[k];
        if let (Some(p), Some(last)) = (&g.patrol, self.last_visit) {
            return Some([last, last + p.every]);
        }
        spec.goal_window(k, &self.reached)
    }

    /// Records the run at point `p` and time `t`, `in_goal`: whether it is in one of the
    /// current goal's cells. Returns whether the current goal changed.
    pub fn observe(&mut self, spec: &CompiledSpec, t: f64, p: crate::Point, in_goal: bool) -> bool {
        let before = self.goal();
        match self.interrupt {
            Some(r) => {
                if in_goal {
                    let [c, d] = spec.goals[r].interval;
                    self.triggers[r].retain(|&tau| !(tau + c <= t && t <= tau + d));
                }
                // The ordered goal's window may pass meanwhile.
                self.observe_ordered(spec, t, false);
            }
            None => self.observe_ordered(spec, t, in_goal),
        }
        for (r, g) in spec.goals.iter().enumerate() {
            let Some(resp) = &g.response else { continue };
            if self.failed[r] {
                continue;
            }
            let [a, b] = resp.window;
            let in_trigger = if self.trigger_margin > 0.0 {
                resp.trigger
                    .meets_square_within(p, p, 0.0, self.trigger_margin)
            } else {
                resp.trigger.contains(p)
            };
            if a <= t && t <= b && in_trigger {
                self.triggers[r].push(t);
            }
            let d = g.interval[1];
            if self.triggers[r].iter().any(|&tau| tau + d < t) {
                self.failed[r] = true;
                self.triggers[r].clear();
            }
            self.reached[r] = if self.failed[r] || !self.triggers[r].is_empty() {
                None
            } else {
                Some(self.reached[r].unwrap_or(t))
            };
        }
        if self.interrupt.is_some_and(|r| self.triggers[r].is_empty()) {
            self.interrupt = None;
        }
        if self.interrupt.is_none() {
            // The pending response due first (ties: the first one).
            self.interrupt = (0..spec.goals.len())
                .filter(|&r| !self.triggers[r].is_empty())
                .min_by(|&x, &y| {
                    let due = |r: usize| self.triggers[r][0] + spec.goals[r].interval[1];
                    due(x).total_cmp(&due(y))
                });
        }
        self.goal() != before
    }

    /// The ordered goals: a visit in the window, or the window passing.
    fn observe_ordered(&mut self, spec: &CompiledSpec, t: f64, in_goal: bool) {
        let k = self.ordered;
        if self.reached[k].is_some() {
            return;
        }
        let g = &spec.goals[k];
        let window = self.ordered_window(spec);
        let open = window.is_some_and(|[a, b]| {
            let after_last = self.last_visit.is_none_or(|last| t > last);
            a <= t && t <= b && after_last
        });
        if in_goal && open {
            match &g.patrol {
                Some(p) if t < p.until => {
                    self.last_visit = Some(t);
                    return;
                }
                _ => self.reached[k] = Some(t),
            }
        } else if window.is_some_and(|[_, b]| t <= b) {
            return;
        }
        // Reached, or missed (the window passed, or it can no longer open): the next goal.
        if k + 1 < spec.ordered_goals() {
            self.ordered += 1;
            self.last_visit = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compile::compile_formula;
    use crate::stl::parse;

    fn spec(s: &str) -> CompiledSpec {
        compile_formula(&parse(s).unwrap()).unwrap()
    }

    impl Progress {
        /// `observe` at a point in no trigger box.
        fn observe_at(&mut self, spec: &CompiledSpec, t: f64, in_goal: bool) -> bool {
            self.observe(spec, t, crate::geometry::point(1e9, 1e9), in_goal)
        }
    }

    #[test]
    fn a_response_interrupts_and_hands_back() {
        // Goal 0: reach x > 5 by 30; the response: after x in [0, 1], reach y > 5 within 4 s.
        let s = spec("F[0,30] (x > 5) & G[0,20] ((x >= 0 & x <= 1) -> F[0,4] (y > 5))");
        assert_eq!(s.ordered_goals(), 1);
        let mut p = Progress::new(&s);
        assert!(!p.done() && p.reached()[1] == Some(0.0));
        assert!(
            p.observe(&s, 1.0, crate::geometry::point(0.5, 0.0), false),
            "a trigger: the response is current"
        );
        assert_eq!(p.goal(), 1);
        assert_eq!(p.window(&s), Some([1.0, 5.0]));
        assert!(
            !p.observe(&s, 2.0, crate::geometry::point(0.5, 0.0), false),
            "a second trigger at 2"
        );
        assert!(
            p.observe(&s, 3.0, crate::geometry::point(2.0, 6.0), true),
            "met: both triggers discharged"
        );
        assert_eq!(p.goal(), 0);
        assert_eq!(p.reached()[1], Some(3.0));
        p.observe(&s, 4.0, crate::geometry::point(6.0, 6.0), true);
        assert!(p.done());
        // A trigger whose window passes is a missed obligation.
        let mut q = Progress::new(&s);
        q.observe(&s, 1.0, crate::geometry::point(0.5, 0.0), false);
        q.observe(&s, 5.5, crate::geometry::point(2.0, 0.0), false);
        assert_eq!(q.reached()[1], None);
        assert_eq!(q.goal(), 0, "not pursued again");
        q.observe(&s, 6.0, crate::geometry::point(6.0, 0.0), true);
        assert!(!q.done());
    }

    /// A delay `c > 0`: a visit before `τ + c` discharges nothing, one at `τ + d` does, and
    /// the obligation is missed only after `τ + d` (killed the survivors of docs/MUTANTS.md).
    #[test]
    fn a_response_with_a_delay_counts_from_tau_plus_c_to_tau_plus_d() {
        let s = spec("F[0,30] (x > 5) & G[0,20] ((x >= 0 & x <= 1) -> F[2,4] (y > 5))");
        let mut p = Progress::new(&s);
        p.observe(&s, 1.0, crate::geometry::point(0.5, 0.0), false);
        assert_eq!(p.window(&s), Some([3.0, 5.0]));
        p.observe(&s, 2.0, crate::geometry::point(2.0, 6.0), true);
        assert_eq!(
            (p.goal(), p.reached()[1]),
            (1, None),
            "too early: still pending"
        );
        p.observe(&s, 5.0, crate::geometry::point(2.0, 0.0), false);
        assert_eq!(
            (p.goal(), p.reached()[1]),
            (1, None),
            "at tau + d: not yet missed"
        );
        p.observe(&s, 5.5, crate::geometry::point(2.0, 0.0), false);
        assert_eq!(
            (p.goal(), p.reached()[1]),
            (0, None),
            "after tau + d: missed"
        );
        let mut q = Progress::new(&s);
        q.observe(&s, 1.0, crate::geometry::point(0.5, 0.0), false);
        q.observe(&s, 5.0, crate::geometry::point(2.0, 6.0), true);
        assert_eq!(
            (q.goal(), q.reached()[1]),
            (0, Some(5.0)),
            "a visit at tau + d counts"
        );
    }

    #[test]
    fn a_trigger_margin_counts_positions_near_the_box() {
        let s = spec("F[0,30] (x > 5) & G[0,20] ((x >= 0 & x <= 1) -> F[0,4] (y > 5))");
        let mut exact = Progress::new(&s);
        exact.observe(&s, 1.0, crate::geometry::point(1.004, 0.0), false);
        assert_eq!(exact.goal(), 0, "outside the box: no trigger");
        let mut near = Progress::new(&s).with_trigger_margin(0.005);
        near.observe(&s, 1.0, crate::geometry::point(1.004, 0.0), false);
        assert_eq!(near.goal(), 1, "within the tracking bound: a trigger");
    }

    #[test]
    fn a_sequence_counts_its_later_step_from_the_step_before() {
        let s = spec("F[0,10] (x > 0 & F[2,4] (y > 0))");
        let mut p = Progress::new(&s);
        assert!(!p.observe_at(&s, 1.0, false));
        assert!(p.observe_at(&s, 3.0, true), "step 0 reached at 3");
        assert_eq!(p.window(&s), Some([5.0, 7.0]));
        assert!(!p.observe_at(&s, 4.0, true), "too early for step 1");
        assert!(!p.done());
        p.observe_at(&s, 6.0, true);
        assert_eq!(p.reached(), &[Some(3.0), Some(6.0)]);
        assert!(p.done());
    }

    #[test]
    fn a_missed_step_misses_the_rest_of_its_sequence() {
        let s = spec("F[0,2] (x > 0 & F[0,1] (y > 0)) & F[0,9] (x < 0)");
        let mut p = Progress::new(&s);
        assert!(p.observe_at(&s, 2.5, false), "step 0 missed");
        assert_eq!(p.goal(), 1);
        assert_eq!(p.window(&s), None);
        assert!(p.observe_at(&s, 3.0, true), "step 1 can no longer be met");
        assert_eq!(p.goal(), 2);
        p.observe_at(&s, 3.5, true);
        assert_eq!(p.reached(), &[None, None, Some(3.5)]);
        assert!(!p.done());
    }

    #[test]
    fn a_patrol_is_complete_at_its_first_visit_from_b_plus_c() {
        // G[0,10] F[0,4] A: visits every 4 s at most, from [0, 4] on, until one at t >= 10.
        let s = spec("G[0,10] F[0,4] (x > 0)");
        let mut p = Progress::new(&s);
        assert_eq!(p.window(&s), Some([0.0, 4.0]));
        assert!(!p.observe_at(&s, 3.0, true));
        assert_eq!(p.window(&s), Some([3.0, 7.0]));
        assert!(
            !p.observe_at(&s, 3.0, true),
            "the same time is no new visit"
        );
        assert!(!p.observe_at(&s, 6.5, true));
        assert!(!p.observe_at(&s, 9.0, true));
        assert!(!p.done());
        p.observe_at(&s, 10.0, true);
        assert_eq!(p.reached(), &[Some(10.0)]);
        // A gap longer than 4 s misses it.
        let mut q = Progress::new(&s);
        q.observe_at(&s, 1.0, true);
        q.observe_at(&s, 5.5, false);
        assert!(!q.done());
        q.observe_at(&s, 10.0, true);
        assert!(!q.done());
    }
}
