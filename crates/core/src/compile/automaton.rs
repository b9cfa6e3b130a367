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

use super::extract::CompiledSpec;

/// Where a run stands in the automaton.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    goal: usize,
    reached: Vec<Option<f64>>,
    /// The current patrol's last visit.
    last_visit: Option<f64>,
}

impl Progress {
    /// The start of a run: goal 0 current, nothing reached.
    pub fn new(spec: &CompiledSpec) -> Progress {
        Progress {
            goal: 0,
            reached: vec![None; spec.goals.len()],
            last_visit: None,
        }
    }

    /// The current goal (the last one once every goal is reached or missed).
    pub fn goal(&self) -> usize {
        self.goal
    }

    /// The time each goal was reached (a patrol: completed), `None` if not (yet).
    pub fn reached(&self) -> &[Option<f64>] {
        &self.reached
    }

    /// Whether every goal has been reached.
    pub fn done(&self) -> bool {
        self.reached.iter().all(Option::is_some)
    }

    /// The window in which a visit to the current goal counts now, `None` when it can no
    /// longer be met (a later step of a sequence whose step before was missed) or is
    /// reached. A patrol's window after a visit excludes that visit's time (the next visit
    /// is a later sample).
    pub fn window(&self, spec: &CompiledSpec) -> Option<[f64; 2]> {
        let k = self.goal;
        if self.reached[k].is_some() {
            return None;
        }
        let g = &spec.goals[k];
        if let (Some(p), Some(last)) = (&g.patrol, self.last_visit) {
            return Some([last, last + p.every]);
        }
        spec.goal_window(k, &self.reached)
    }

    /// Records the run at time `t`, `in_goal`: whether it is in one of the current goal's
    /// cells. Returns whether the current goal changed.
    pub fn observe(&mut self, spec: &CompiledSpec, t: f64, in_goal: bool) -> bool {
        let k = self.goal;
        if self.reached[k].is_some() {
            return false;
        }
        let g = &spec.goals[k];
        let window = self.window(spec);
        let open = window.is_some_and(|[a, b]| {
            let after_last = self.last_visit.is_none_or(|last| t > last);
            a <= t && t <= b && after_last
        });
        if in_goal && open {
            match &g.patrol {
                Some(p) if t < p.until => {
                    self.last_visit = Some(t);
                    return false;
                }
                _ => self.reached[k] = Some(t),
            }
        } else if window.is_some_and(|[_, b]| t <= b) {
            return false;
        }
        // Reached, or missed (the window passed, or it can no longer open): the next goal.
        if k + 1 < spec.goals.len() {
            self.goal += 1;
            self.last_visit = None;
            true
        } else {
            false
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

    #[test]
    fn a_sequence_counts_its_later_step_from_the_step_before() {
        let s = spec("F[0,10] (x > 0 & F[2,4] (y > 0))");
        let mut p = Progress::new(&s);
        assert!(!p.observe(&s, 1.0, false));
        assert!(p.observe(&s, 3.0, true), "step 0 reached at 3");
        assert_eq!(p.window(&s), Some([5.0, 7.0]));
        assert!(!p.observe(&s, 4.0, true), "too early for step 1");
        assert!(!p.done());
        p.observe(&s, 6.0, true);
        assert_eq!(p.reached(), &[Some(3.0), Some(6.0)]);
        assert!(p.done());
    }

    #[test]
    fn a_missed_step_misses_the_rest_of_its_sequence() {
        let s = spec("F[0,2] (x > 0 & F[0,1] (y > 0)) & F[0,9] (x < 0)");
        let mut p = Progress::new(&s);
        assert!(p.observe(&s, 2.5, false), "step 0 missed");
        assert_eq!(p.goal(), 1);
        assert_eq!(p.window(&s), None);
        assert!(p.observe(&s, 3.0, true), "step 1 can no longer be met");
        assert_eq!(p.goal(), 2);
        p.observe(&s, 3.5, true);
        assert_eq!(p.reached(), &[None, None, Some(3.5)]);
        assert!(!p.done());
    }

    #[test]
    fn a_patrol_is_complete_at_its_first_visit_from_b_plus_c() {
        // G[0,10] F[0,4] A: visits every 4 s at most, from [0, 4] on, until one at t >= 10.
        let s = spec("G[0,10] F[0,4] (x > 0)");
        let mut p = Progress::new(&s);
        assert_eq!(p.window(&s), Some([0.0, 4.0]));
        assert!(!p.observe(&s, 3.0, true));
        assert_eq!(p.window(&s), Some([3.0, 7.0]));
        assert!(!p.observe(&s, 3.0, true), "the same time is no new visit");
        assert!(!p.observe(&s, 6.5, true));
        assert!(!p.observe(&s, 9.0, true));
        assert!(!p.done());
        p.observe(&s, 10.0, true);
        assert_eq!(p.reached(), &[Some(10.0)]);
        // A gap longer than 4 s misses it.
        let mut q = Progress::new(&s);
        q.observe(&s, 1.0, true);
        q.observe(&s, 5.5, false);
        assert!(!q.done());
        q.observe(&s, 10.0, true);
        assert!(!q.done());
    }
}
