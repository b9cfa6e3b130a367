//! `prove`: exhaustive safety proofs of the filtered loop, for every certified state and
//! every nominal command — not only samples.
//!
//! Claim, per phase of the schedule: for every `p` with `V(p) ≤ c` (`V` the field's own
//! float `Field::value`, `c` the filter level) and every nominal `u ∈ [−u_max, u_max]²`,
//! the filter's successor `p'` has `V(p') ≤ c`, and the segment `p → p'` is farther than
//! `E` from every unsafe cell's closed square. Phase changes: the certified set of a phase
//! must lie inside the certified set of the phase that follows (then every state the loop
//! can be in at the switch is certified in the new phase).
//!
//! Method: branch and bound over boxes of `(p, u)` (4-D, started from the four quarters of
//! every cell, each inside one interpolation patch), with sound interval bounds of what
//! the field and the filter compute over a box ([`enclose`], [`interval`]); undecided boxes
//! are split along their widest dimension (in successor displacement: position widths as
//! they are, command widths times Δt) and their centre (at the depth limit also their 16
//! corners) is run through the real filter on the real field: a violation there is a
//! counterexample. `docs/PROVE.md` has the argument for each filter.
//!
//! Progress from outside the certified set ([`prove_recovery`], reported beside the
//! verdict): a 2-D branch and bound proving, for the nominal at rest (or a small bound),
//! that `barrier`/`clf-cbf` take the full step and lower `V` by a proved amount, which
//! gives a time bound into `{V ≤ c + η}` for every start below `v*`. Invariant: no I/O.

pub mod enclose;
pub mod geometry;
pub mod interval;
pub mod lemma;
mod limits;
mod max_dt;
mod phase;
mod picture;
mod point;
mod recovery;
mod report;
mod search;

pub use lemma::prove_by_lemma;
pub use limits::{Limits, ProveProgress};
pub use max_dt::{DtRun, MaxDt, max_dt};
pub use phase::{
    SwitchCause, SwitchCheck, SwitchSafety, SwitchVerdict, check_switch, check_switch_safety,
};
pub use picture::proof_overlay;
pub use point::{StepViolation, check_point, make_filter, replay};
pub use recovery::{
    RECOVERY_ETA, RECOVERY_MAX_DEPTH, RecoveryProof, RecoverySettings, Stuck, prove_recovery,
};
pub use report::{counterexample_file, counterexample_json, report_json};
pub use search::{BoxStats, FieldProof, Found, UnknownBox, box_search, prove_field};

use std::time::Instant;

use crate::field::Field;
use crate::filter::{BarrierField, FilterError, FilterSettings, GridField};
use crate::problem::SolvedScenario;
use crate::scenario::loop_defaults::AUTO_LEVEL_GAP;

/// Which filter the proof is about: the scenario's own enum (one type for the scenario's
/// `[filter] kind`, the loop and the prover). `None` cannot be proved (there is no filter
/// whose claim could hold): [`ProveSettings::validate`] rejects it with
/// [`ProveError::NoFilter`].
pub use crate::scenario::FilterKind;
/// The certified level: fixed, or `auto` (`c = c* − AUTO_LEVEL_GAP` per phase), as in the
/// scenario's `[filter] level`.
pub use crate::scenario::Level;

/// What to prove and how hard to try.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProveSettings {
    /// The filter.
    pub filter: FilterKind,
    /// Its settings (`level` is the certified level `c` when `level` is fixed, `u_max`
    /// bounds the nominal).
    pub settings: FilterSettings,
    /// The certified level: `Fixed(c)` uses `settings.level()` (which must equal `c`),
    /// `Auto` replaces it per phase by `c* − AUTO_LEVEL_GAP` ([`ProveSettings::for_field`]).
    pub level: Level,
    /// Clearance `E ≥ 0` the segment must keep from unsafe squares (world units).
    pub clearance: f64,
    /// Splits allowed below an initial box (4-D: 4 splits halve every side once).
    pub max_depth: u32,
    /// Boxes bounded per cell before the rest of the cell is left undecided (keeps the
    /// run time bounded where the bounds are too loose to decide).
    pub max_boxes_per_cell: u64,
    /// How many undecided boxes to keep in the report (all are counted and measured).
    pub keep_unknown: usize,
    /// `barrier`/`clf-cbf`: prove by the sampled-data lemma (every Δt at once, see
    /// [`lemma`]); `false` runs the 4-D box search instead (interval bounds of the
    /// clearance at the given Δt, membership still from the check's value test).
    pub use_check_lemma: bool,
    /// Time limit and progress counters (default: neither).
    pub limits: Limits,
    /// `barrier`/`clf-cbf`: the recovery claim (progress from outside the certified set
    /// into `{V̂ ≤ c + η}`, [`prove_recovery`]); `None` skips that search.
    pub recovery: Option<RecoverySettings>,
}

/// Depth limit of the phase-change check (2-D boxes are cheap: 40 splits halve each side
/// of a cell 20 times).
pub const SWITCH_MAX_DEPTH: u32 = 40;

/// Smallest control period the prover accepts (s): the rounding arguments are checked in
/// `[DT_MIN, DT_MAX]`.
pub const DT_MIN: f64 = 1e-9;

/// Largest control period the prover accepts (s).
pub const DT_MAX: f64 = 1e6;

/// Default budget of boxes per cell.
pub const MAX_BOXES_PER_CELL: u64 = 2000;

/// Default depth limit: 16 splits, i.e. every side of a (p, u) box halved about 4 times.
pub const MAX_DEPTH: u32 = 16;

impl ProveSettings {
    /// Settings with the default depth (16) and clearance 0.
    pub fn new(filter: FilterKind, settings: FilterSettings) -> ProveSettings {
        ProveSettings {
            filter,
            settings,
            level: Level::Fixed(settings.level()),
            clearance: 0.0,
            max_depth: MAX_DEPTH,
            max_boxes_per_cell: MAX_BOXES_PER_CELL,
            keep_unknown: 2000,
            use_check_lemma: true,
            limits: Limits::default(),
            recovery: Some(RecoverySettings::default()),
        }
    }

    /// The settings for one phase's field: with `Level::Auto` the level becomes
    /// `c* − AUTO_LEVEL_GAP` of that field (as the loop does), else unchanged.
    pub fn for_field(&self, field: &Field) -> Result<ProveSettings, ProveError> {
        match self.level {
            Level::Fixed(_) => Ok(*self),
            Level::Auto => {
                let c = GridField::new(field).certified_level() - AUTO_LEVEL_GAP;
                let settings = self
                    .settings
                    .to_builder()
                    .level(c)
                    .build()
                    .map_err(|error| ProveError::Filter {
                        filter: self.filter.name(),
                        error,
                    })?;
                Ok(ProveSettings { settings, ..*self })
            }
        }
    }

    /// Checks the ranges in which the prover's rounding arguments hold.
    pub fn validate(&self) -> Result<(), ProveError> {
        if self.filter == FilterKind::None {
            return Err(ProveError::NoFilter);
        }
        if let Level::Fixed(c) = self.level
            && c != self.settings.level()
        {
            return Err(ProveError::OutOfRange {
                name: "level (fixed level differs from settings.level())",
                value: c,
                lo: self.settings.level(),
                hi: self.settings.level(),
            });
        }
        let s = &self.settings;
        let checks: [(&'static str, f64, f64, f64); 4] = [
            ("k_alpha", s.k_alpha(), 1e-6, 1e6),
            ("alpha", s.alpha(), 1e-6, 1e6),
            ("dt", s.dt(), DT_MIN, DT_MAX),
            ("u_max", s.u_max(), 1e-9, 1e6),
        ];
        for (name, value, lo, hi) in checks {
            if !(lo..=hi).contains(&value) {
                return Err(ProveError::OutOfRange {
                    name,
                    value,
                    lo,
                    hi,
                });
            }
        }
        if !(self.clearance.is_finite() && self.clearance >= 0.0) {
            return Err(ProveError::OutOfRange {
                name: "margin (clearance E)",
                value: self.clearance,
                lo: 0.0,
                hi: f64::MAX,
            });
        }
        if let Some(rs) = &self.recovery {
            rs.validate(self.settings.level(), s.u_max())?;
        }
        if self.max_depth > 64 {
            return Err(ProveError::OutOfRange {
                name: "max_depth",
                value: f64::from(self.max_depth),
                lo: 0.0,
                hi: 64.0,
            });
        }
        Ok(())
    }
}

/// Why a proof could not be attempted.
#[derive(Debug, thiserror::Error)]
pub enum ProveError {
    /// The filter kind is `none`: without a filter there is no claim to prove.
    #[error(
        "filter kind `none` cannot be proved (no filter, no claim); set [filter] kind or --filter to paper, barrier or clf-cbf"
    )]
    NoFilter,
    /// A setting is outside the range where the prover's rounding argument holds.
    #[error(
        "{name} = {value} is outside [{lo}, {hi}], where the prover's bounds are sound; choose a value inside"
    )]
    OutOfRange {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
        /// Smallest allowed.
        lo: f64,
        /// Largest allowed.
        hi: f64,
    },
    /// The level `c` is not below the field's certified level `c*` by the margin.
    #[error(
        "phase {phase}: level c = {level} is not ≤ c* − margin = {c_star} − {margin}; lower --level"
    )]
    LevelNotCertified {
        /// Which phase (goal and time range).
        phase: String,
        /// The level.
        level: f64,
        /// The field's certified level.
        c_star: f64,
        /// The filter's rounding margin.
        margin: f64,
    },
    /// The filter could not be built.
    #[error("building the {filter} filter: {error}")]
    Filter {
        /// Its name.
        filter: &'static str,
        /// Why.
        error: FilterError,
    },
}

/// The overall verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The claim holds for every phase and phase change.
    Proved,
    /// A concrete violation was found.
    Counterexample,
    /// Neither: boxes were left undecided at the depth limit.
    Unknown,
}

impl Verdict {
    /// `proved`, `counterexample`, `unknown`.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Proved => "proved",
            Verdict::Counterexample => "counterexample",
            Verdict::Unknown => "unknown",
        }
    }
}

/// The proof of one phase.
#[derive(Clone, Debug)]
pub struct PhaseProof {
    /// Which phase (index into [`SolvedScenario::phases`]).
    pub phase: usize,
    /// The field's certified level `c*`.
    pub c_star: f64,
    /// The level `c` proved for this phase (differs per phase with `Level::Auto`).
    pub level: f64,
    /// The search result.
    pub proof: FieldProof,
    /// Progress from outside the certified set (`barrier`, `clf-cbf`, unless skipped):
    /// reported beside the verdict, which is about safety.
    pub recovery: Option<RecoveryProof>,
}

/// Everything `prove` found.
#[derive(Clone, Debug)]
pub struct Report {
    /// The verdict.
    pub verdict: Verdict,
    /// The settings used.
    pub settings: ProveSettings,
    /// Per phase.
    pub phases: Vec<PhaseProof>,
    /// Per phase change (consecutive phases of one goal, and goal changes).
    pub switches: Vec<SwitchCheck>,
    /// Per region that appears: the lookahead it has and the one the robot needs to leave
    /// it. A switch that lets a certified state escape is safe only when it has enough.
    pub lookaheads: Vec<crate::sim::Lookahead>,
    /// Whether the time limit ([`Limits::deadline`]) left boxes undecided: the verdict is
    /// then `unknown` for want of time.
    pub timed_out: bool,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Checks that `level ≤ c* − margin` for `field`; returns `c*`.
pub fn certified_level(field: &Field, s: &FilterSettings, label: &str) -> Result<f64, ProveError> {
    let c_star = GridField::new(field).certified_level();
    if s.level() <= c_star - s.margin() {
        Ok(c_star)
    } else {
        Err(ProveError::LevelNotCertified {
            phase: label.to_owned(),
            level: s.level(),
            c_star,
            margin: s.margin(),
        })
    }
}

/// Phase-change checks of consecutive phases of one goal (independent of Δt and of the
/// filter), each with the two phases' own levels (they differ with `Level::Auto`).
pub fn check_switches(
    solved: &SolvedScenario,
    s: &ProveSettings,
) -> Result<Vec<SwitchCheck>, ProveError> {
    let phases: Vec<_> = solved.phases().collect();
    // (from, to, t, cause): consecutive phases of one goal, and the phases of goals g and h
    // over the same stretch of time for every goal change g -> h the automaton can make
    // (`CompiledSpec::goal_changes`: the next goal, or to and from a response); the goal may
    // change at any time of the stretch.
    // Which constraints are active does not depend on the goal, so every goal's phases cut
    // time at the same instants: stretches either coincide or are disjoint. Comparing the
    // end points would pair `[0, 40]` with `(40, inf)`, which never hold at once.
    let mut pairs: Vec<(usize, usize, f64, SwitchCause)> = Vec::new();
    for (w, pair) in phases.windows(2).enumerate() {
        if pair[0].goal == pair[1].goal {
            pairs.push((w, w + 1, pair[0].t1, SwitchCause::Time));
        }
    }
    let changes = solved.problem().schedule.spec.goal_changes();
    for (i, a) in phases.iter().enumerate() {
        for (j, b) in phases.iter().enumerate() {
            if changes.contains(&(a.goal, b.goal)) && a.t0 == b.t0 && a.t1 == b.t1 {
                pairs.push((i, j, a.t0, SwitchCause::Goal));
            }
        }
    }
    // A pair of fields is checked once, whichever phases share them.
    let mut done: Vec<((usize, usize), SwitchSafety, SwitchVerdict)> = Vec::new();
    let mut out = Vec::new();
    let n_pairs = pairs.len();
    for (k, (from, to, t, cause)) in pairs.into_iter().enumerate() {
        let (a, b) = (&phases[from], &phases[to]);
        let (safety, verdict) = match done.iter().find(|(k, _, _)| *k == (a.slot, b.slot)) {
            Some(&(_, sf, v)) => (sf, v),
            None => {
                let ca = s.for_field(a.field())?.settings.level();
                let cb = s.for_field(b.field())?.settings.level();
                let sf = check_switch_safety(
                    a.field(),
                    b.field(),
                    solved.escape(b.slot).map(|e| &e.mask),
                    ca,
                );
                let v = if a.slot == b.slot {
                    SwitchVerdict::Proved { examined: 0 }
                } else {
                    s.limits.stage(|| {
                        format!(
                            "phase change {} of {n_pairs}: {} -> {}",
                            k + 1,
                            a.label(),
                            b.label()
                        )
                    });
                    check_switch(a.field(), b.field(), ca, cb, SWITCH_MAX_DEPTH, &s.limits)
                };
                done.push(((a.slot, b.slot), sf, v));
                (sf, v)
            }
        };
        out.push(SwitchCheck {
            from,
            to,
            t,
            cause,
            safety,
            verdict,
        });
    }
    Ok(out)
}

/// Proves the claim for every phase of the solved scenario, with precomputed phase-change
/// checks ([`check_switches`]).
pub fn prove_phases(
    solved: &SolvedScenario,
    switches: &[SwitchCheck],
    s: &ProveSettings,
) -> Result<Report, ProveError> {
    s.validate()?;
    let start = Instant::now();
    let mut out = Vec::new();
    let mut verdict = Verdict::Proved;
    let n_phases = solved.phases().count();
    let mut recovered: Vec<(usize, f64, Option<RecoveryProof>)> = Vec::new();
    for (i, ph) in solved.phases().enumerate() {
        let sp = s.for_field(ph.field())?;
        let c_star = certified_level(ph.field(), &sp.settings, &ph.label())?;
        s.limits.stage(|| {
            let how = if sp.use_check_lemma && sp.filter.sampled_data() {
                "sampled-data lemma over the unsafe squares"
            } else {
                "box search over the cells"
            };
            format!("phase {} of {n_phases}: {}, {how}", i + 1, ph.label())
        });
        let proof = prove_field(ph.field(), &sp)?;
        // Phases that share a field (same slot) and level share the recovery result.
        let cached = recovered
            .iter()
            .find(|(slot, level, _)| *slot == ph.slot && *level == sp.settings.level())
            .map(|(_, _, r)| r.clone());
        let recovery = match sp.recovery {
            _ if cached.is_some() => cached.flatten(),
            Some(rs) if proof.counterexample.is_none() => {
                s.limits.stage(|| {
                    format!(
                        "phase {} of {n_phases}: {}, recovery from outside the certified set",
                        i + 1,
                        ph.label()
                    )
                });
                prove_recovery(ph.field(), &sp, &rs)?
            }
            _ => None,
        };
        if proof.counterexample.is_none() {
            recovered.push((ph.slot, sp.settings.level(), recovery.clone()));
        }
        if proof.counterexample.is_some() {
            verdict = Verdict::Counterexample;
        } else if proof.unknown_count > 0 && verdict == Verdict::Proved {
            verdict = Verdict::Unknown;
        }
        out.push(PhaseProof {
            phase: i,
            c_star,
            level: sp.settings.level(),
            proof,
            recovery,
        });
        if verdict == Verdict::Counterexample {
            break;
        }
    }
    // Safety decides the verdict; a certified state that leaves the certified set at a
    // switch recovers there (reported with each switch, not a failure of the claim).
    for sw in switches {
        if matches!(sw.safety, SwitchSafety::Engulfed { .. }) {
            verdict = Verdict::Counterexample;
        }
    }
    // An escaped cell is safe only if the escape ends before the region opens.
    let lookaheads = if switches
        .iter()
        .any(|sw| matches!(sw.safety, SwitchSafety::Safe { escaped, .. } if escaped > 0))
    {
        crate::sim::lookaheads(solved)
    } else {
        Vec::new()
    };
    if lookaheads.iter().any(|l| l.has < l.needs) {
        verdict = Verdict::Counterexample;
    }
    // Undecided boxes after the deadline: the time limit, not the depth limit, left them.
    let timed_out = verdict == Verdict::Unknown && s.limits.out_of_time();
    Ok(Report {
        verdict,
        timed_out,
        settings: *s,
        phases: out,
        switches: switches.to_vec(),
        lookaheads,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Proves every phase and phase change of the solved scenario.
pub fn prove_scenario(solved: &SolvedScenario, s: &ProveSettings) -> Result<Report, ProveError> {
    s.validate()?;
    let switches = check_switches(solved, s)?;
    prove_phases(solved, &switches, s)
}
