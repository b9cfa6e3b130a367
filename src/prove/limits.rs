//! How long a proof may run, and where it says how far it got.
//!
//! The per-cell box budgets bound the work per cell; a grid of millions of cells, or a
//! level that leaves every box undecided, still takes minutes. A deadline stops every
//! search where it is: what is left is undecided (counted and measured), so the verdict is
//! `unknown`, never a proof. The progress counters are read by another thread (the
//! command line's progress bar) while the rayon workers add to them.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Counters of a running proof: the stage (a phase, a phase change) and the cells of it
/// done so far. One value may be shared by several proofs in turn; `const` so that it can
/// be a `static`.
#[derive(Debug)]
pub struct ProveProgress {
    done: AtomicU64,
    total: AtomicU64,
    stage: Mutex<String>,
}

impl ProveProgress {
    /// Nothing started.
    pub const fn new() -> ProveProgress {
        ProveProgress {
            done: AtomicU64::new(0),
            total: AtomicU64::new(0),
            stage: Mutex::new(String::new()),
        }
    }

    /// The stage, the cells of it done and its cells in all.
    pub fn snapshot(&self) -> (String, u64, u64) {
        let stage = self.stage.lock().map(|s| s.clone()).unwrap_or_default();
        (
            stage,
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }

    pub(crate) fn set_stage(&self, stage: String) {
        if let Ok(mut s) = self.stage.lock() {
            *s = stage;
        }
    }

    pub(crate) fn set_cells(&self, total: u64) {
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }

    pub(crate) fn step(&self) {
        self.done.fetch_add(1, Ordering::Relaxed);
    }
}

/// Counters are the same only when they are one value (their counts change all the time).
impl PartialEq for ProveProgress {
    fn eq(&self, o: &ProveProgress) -> bool {
        std::ptr::eq(self, o)
    }
}

impl Default for ProveProgress {
    fn default() -> Self {
        ProveProgress::new()
    }
}

/// A proof's time limit and progress counters (both optional; the default has neither).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Limits {
    /// Past this instant every search stops and leaves what is left undecided.
    pub deadline: Option<Instant>,
    /// Where the searches count the cells they finish.
    pub progress: Option<&'static ProveProgress>,
}

impl Limits {
    /// Whether the deadline has passed.
    pub fn out_of_time(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// Names the stage the next searches belong to (a phase, a phase change).
    pub(crate) fn stage(&self, stage: impl FnOnce() -> String) {
        if let Some(p) = self.progress {
            p.set_stage(stage());
        }
    }

    /// A search of `total` cells begins.
    pub(crate) fn cells(&self, total: usize) {
        if let Some(p) = self.progress {
            p.set_cells(total as u64);
        }
    }

    pub(crate) fn step(&self) {
        if let Some(p) = self.progress {
            p.step();
        }
    }
}

/// Boxes between two looks at the clock (a bound costs about a microsecond, a clock read
/// tens of nanoseconds).
pub(crate) const CLOCK_EVERY: u64 = 64;

/// Whether a search that has examined `examined` boxes must stop for the deadline: at its
/// first box and then every [`CLOCK_EVERY`] boxes.
pub(crate) fn late(limits: &Limits, examined: u64) -> bool {
    limits.deadline.is_some() && examined.is_multiple_of(CLOCK_EVERY) && limits.out_of_time()
}
