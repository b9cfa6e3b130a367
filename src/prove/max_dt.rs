//! The largest control period the prover proves.
//!
//! `barrier` / `clf-cbf` proved by the sampled-data lemma: the proof does not involve Δt,
//! so one run decides every Δt of the validated range `[DT_MIN, DT_MAX]` at once (a second
//! run at `DT_MAX` is made as a check); the answer is that range's end, flagged
//! `dt_independent`.
//!
//! Otherwise (`paper`, or the box search): bracketing then bisection. Proofs need not be
//! monotone in Δt (a longer step can jump over trouble a shorter one meets), so the answer
//! is "the largest Δt of the sequence that was proved", with every run reported; each
//! proved Δt is a complete proof on its own.

use super::{DT_MAX, DT_MIN, ProveError, ProveSettings, SwitchCheck, Verdict, prove_phases};
use crate::problem::SolvedScenario;

/// One prover run of the bisection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DtRun {
    /// The control period tried.
    pub dt: f64,
    /// The verdict.
    pub verdict: Verdict,
    /// Seconds the run took.
    pub seconds: f64,
}

/// Result of [`max_dt`].
#[derive(Clone, Debug, PartialEq)]
pub struct MaxDt {
    /// Largest Δt proved (`None` when none of the tried ones was).
    pub largest_proved: Option<f64>,
    /// Smallest Δt tried above it that was not proved (`None` when the search reached the
    /// cap `dt_cap` with everything proved).
    pub smallest_unproved: Option<f64>,
    /// The cap on Δt (`DT_MAX` when `dt_independent`).
    pub dt_cap: f64,
    /// The proof does not depend on Δt (the sampled-data lemma): the verdict of one run
    /// holds for every Δt in `[DT_MIN, DT_MAX]`.
    pub dt_independent: bool,
    /// Every run, in order.
    pub runs: Vec<DtRun>,
    /// The search stopped at its run budget before bracketing/bisection finished (the
    /// largest proved Δt is then still a proved Δt, only possibly not the largest).
    pub truncated: bool,
}

fn with_dt(s: &ProveSettings, dt: f64) -> Result<ProveSettings, ProveError> {
    let settings = s
        .settings
        .to_builder()
        .dt(dt)
        .build()
        .map_err(|error| ProveError::Filter {
            filter: s.filter.name(),
            error,
        })?;
    // The search is about safety at each period; the recovery claim is the scenario's
    // period's (and at long periods would only be slow).
    Ok(ProveSettings {
        settings,
        recovery: None,
        ..*s
    })
}

/// The largest proved Δt. Sampled-data lemma: two runs (`s.settings.dt()` and `DT_MAX`),
/// answer `DT_MAX` or none. Otherwise, starting from `s.settings.dt()` (capped at
/// `dt_cap`): doubles while proved (up to `dt_cap`) or halves until proved (at most 30
/// times, not below `DT_MIN`), then `steps` bisection steps between the last proved and the
/// first unproved period; at most `max_runs` prover runs in all (then `truncated`).
pub fn max_dt(
    solved: &SolvedScenario,
    switches: &[SwitchCheck],
    s: &ProveSettings,
    dt_cap: f64,
    steps: u32,
    max_runs: usize,
) -> Result<MaxDt, ProveError> {
    let mut runs = Vec::new();
    if s.use_check_lemma && s.filter.sampled_data() {
        let mut proved = true;
        for dt in [s.settings.dt(), DT_MAX] {
            let r = prove_phases(solved, switches, &with_dt(s, dt)?)?;
            runs.push(DtRun {
                dt,
                verdict: r.verdict,
                seconds: r.seconds,
            });
            proved &= r.verdict == Verdict::Proved;
        }
        return Ok(MaxDt {
            largest_proved: proved.then_some(DT_MAX),
            smallest_unproved: (!proved).then_some(DT_MIN),
            dt_cap: DT_MAX,
            dt_independent: true,
            runs,
            truncated: false,
        });
    }
    let mut truncated = false;
    let mut run = |dt: f64| -> Result<Option<bool>, ProveError> {
        if runs.len() >= max_runs.max(1) {
            truncated = true;
            return Ok(None);
        }
        let r = prove_phases(solved, switches, &with_dt(s, dt)?)?;
        runs.push(DtRun {
            dt,
            verdict: r.verdict,
            seconds: r.seconds,
        });
        Ok(Some(r.verdict == Verdict::Proved))
    };
    let dt0 = s.settings.dt().min(dt_cap);
    let (mut lo, mut hi): (Option<f64>, Option<f64>) = (None, None);
    match run(dt0)? {
        Some(true) => {
            lo = Some(dt0);
            let mut dt = dt0;
            while dt < dt_cap {
                dt = (2.0 * dt).min(dt_cap);
                match run(dt)? {
                    Some(true) => lo = Some(dt),
                    Some(false) => {
                        hi = Some(dt);
                        break;
                    }
                    None => break,
                }
            }
        }
        Some(false) => {
            hi = Some(dt0);
            let mut dt = dt0;
            for _ in 0..30 {
                dt *= 0.5;
                if dt < DT_MIN {
                    break;
                }
                match run(dt)? {
                    Some(true) => {
                        lo = Some(dt);
                        break;
                    }
                    Some(false) => hi = Some(dt),
                    None => break,
                }
            }
        }
        None => {}
    }
    if let (Some(mut a), Some(mut b)) = (lo, hi) {
        for _ in 0..steps {
            let mid = 0.5 * (a + b);
            match run(mid)? {
                Some(true) => a = mid,
                Some(false) => b = mid,
                None => break,
            }
        }
        lo = Some(a);
        hi = Some(b);
    }
    Ok(MaxDt {
        largest_proved: lo,
        smallest_unproved: hi,
        dt_cap,
        dt_independent: false,
        truncated,
        runs,
    })
}
