//! JSON forms of a report and of a replayable counterexample.

use serde_json::{Value, json};

use super::search::{FieldProof, Found};
use super::{ProveSettings, Report, SwitchCause, SwitchSafety, SwitchVerdict};
use crate::io::{
    Float, PROVE_COUNTEREXAMPLE_KIND, PhaseRecord, ProveCounterexampleFile, ProveSettingsRecord,
    json_f64,
};
use crate::problem::{SolvedPhase, SolvedScenario};
use crate::scenario::RobotModel;

fn settings_record(s: &ProveSettings) -> ProveSettingsRecord {
    let st = &s.settings;
    ProveSettingsRecord {
        filter: s.filter,
        k_alpha: st.k_alpha(),
        alpha: st.alpha(),
        dt: st.dt(),
        u_max: st.u_max(),
        speed: Float(st.speed()),
        level: s.level,
        rho: st.rho(),
        max_halvings: st.max_halvings(),
        filter_margin: st.margin(),
        clearance: s.clearance,
        max_depth: s.max_depth,
        use_check_lemma: s.use_check_lemma,
    }
}

fn settings_json(s: &ProveSettings) -> Value {
    json!(settings_record(s))
}

fn phase_record(ph: &SolvedPhase) -> PhaseRecord {
    PhaseRecord {
        goal: ph.goal,
        index: ph.index,
        t0: Float(ph.t0),
        t1: Float(ph.t1),
        active: ph.key().active.clone(),
    }
}

fn phase_json(ph: &SolvedPhase) -> Value {
    json!(phase_record(ph))
}

/// A counterexample as a self-contained file ([`ProveCounterexampleFile`]): replay it with
/// [`super::replay`] on the phase's field (or by running the filter at `p` with nominal
/// `u` for one step), or `hclbf replay FILE`.
pub fn counterexample_file(
    scenario: &str,
    s: &ProveSettings,
    ph: &SolvedPhase,
    cx: &Found,
    robot: &RobotModel,
    scenario_hash: &str,
) -> ProveCounterexampleFile {
    ProveCounterexampleFile {
        kind: PROVE_COUNTEREXAMPLE_KIND.to_owned(),
        scenario: scenario.to_owned(),
        scenario_hash: Some(scenario_hash.to_owned()),
        robot: Some(*robot),
        settings: settings_record(s),
        level_used: s.settings.level(),
        phase: phase_record(ph),
        p: cx.p,
        u: cx.u,
        dt: s.settings.dt(),
        command: cx.out.command.into(),
        next: cx.out.next.map(Float).into(),
        violation: cx.violation.describe(s.settings.level(), s.clearance),
    }
}

/// [`counterexample_file`] as the JSON document the file holds (keys sorted, as written).
pub fn counterexample_json(
    scenario: &str,
    s: &ProveSettings,
    ph: &SolvedPhase,
    cx: &Found,
    robot: &RobotModel,
    scenario_hash: &str,
) -> Value {
    json!(counterexample_file(
        scenario,
        s,
        ph,
        cx,
        robot,
        scenario_hash
    ))
}

fn proof_json(p: &FieldProof) -> Value {
    let st = &p.stats;
    json!({
        "method": if p.lemma { "sampled-data-lemma" } else { "box-search" },
        "boxes_examined": st.examined, "max_depth_reached": st.max_depth,
        "seconds": p.seconds,
        "measure": {
            "vacuous": st.vacuous, "proved_by_enclosure": st.proved_by_enclosure,
            "proved_by_check": st.proved_by_check, "proved_by_lemma": st.proved_by_lemma,
            "unknown": st.unknown,
        },
        "unknown_boxes": p.unknown_count,
        "unknown_sample": p.unknown.iter().take(50).map(|b| json!({
            "p_lo": b.p.lo, "p_hi": b.p.hi, "u_lo": b.u.lo, "u_hi": b.u.hi, "depth": b.depth,
        })).collect::<Vec<_>>(),
    })
}

fn recovery_json(r: &super::RecoveryProof) -> Value {
    json!({
        "eta": r.settings.eta,
        "nominal": r.settings.nominal,
        "free_area": r.free_area,
        "settled_area": r.settled_area,
        "proved_area": r.proved_area,
        "undecided_area": r.undecided_area,
        "undecided_boxes": r.undecided_boxes,
        "covered": r.covered(),
        "band_decrease": r.band_decrease.iter().map(|d| json_f64(*d)).collect::<Vec<_>>(),
        "v_star": json_f64(r.v_star),
        "v_star_off_collar": json_f64(r.v_star_off_collar),
        "collar": r.collar,
        "v_top": r.v_top,
        "steps": r.steps,
        "time": json_f64(r.time),
        "stuck": r.stuck.map(|s| json!({"p": s.p, "u": s.u, "value": s.value})),
        "boxes_examined": r.examined,
        "timed_out": r.timed_out,
        "seconds": r.seconds,
    })
}

/// The whole report as JSON (`r` proved on `solved`).
pub fn report_json(scenario: &str, solved: &SolvedScenario, r: &Report) -> Value {
    let phases: Vec<SolvedPhase> = solved.phases().collect();
    let solved_source = |k: usize| solved.problem().schedule.spec.constraints[k].source.clone();
    let per_phase: Vec<Value> = r
        .phases
        .iter()
        .map(|pp| {
            let ph = &phases[pp.phase];
            json!({
                "phase": phase_json(ph),
                "c_star": pp.c_star,
                "level": pp.level,
                "proof": proof_json(&pp.proof),
                "recovery": pp.recovery.as_ref().map(recovery_json),
                "counterexample": pp.proof.counterexample.as_ref()
                    .map(|cx| counterexample_json(
                        scenario,
                        &r.settings.for_field(ph.field()).unwrap_or(r.settings),
                        ph,
                        cx,
                        &solved.problem().scenario.robot,
                        &solved.problem().scenario.source_hash,
                    )),
            })
        })
        .collect();
    let switches: Vec<Value> = r
        .switches
        .iter()
        .map(|sw| {
            let v = match sw.verdict {
                SwitchVerdict::Proved { examined } => {
                    json!({"verdict": "proved", "boxes_examined": examined})
                }
                SwitchVerdict::Counterexample { p, v_from, v_to } => json!({
                    "verdict": "counterexample", "p": p, "v_before": v_from, "v_after": v_to,
                }),
                SwitchVerdict::Unknown { boxes, area } => {
                    json!({"verdict": "unknown", "boxes": boxes, "area": area})
                }
            };
            let safety = match sw.safety {
                SwitchSafety::Safe {
                    new_unsafe,
                    escaped,
                } => json!({
                    "verdict": "safe", "new_unsafe_cells": new_unsafe, "escaped_cells": escaped,
                }),
                SwitchSafety::Engulfed { cell, p, v_from } => json!({
                    "verdict": "engulfed", "cell": cell, "p": p, "v_before": v_from,
                }),
            };
            let cause = match sw.cause {
                SwitchCause::Time => "time",
                SwitchCause::Goal => "goal",
            };
            json!({
                "from": phase_json(&phases[sw.from]), "to": phase_json(&phases[sw.to]),
                "t": json_f64(sw.t), "cause": cause, "safety": safety, "check": v,
            })
        })
        .collect();
    json!({
        "scenario": scenario,
        "verdict": r.verdict.name(),
        "timed_out": r.timed_out,
        "settings": settings_json(&r.settings),
        "seconds": r.seconds,
        "phases": per_phase,
        "phase_changes": switches,
        "lookaheads": r.lookaheads.iter().map(|l| json!({
            "constraint": l.constraint,
            "source": solved_source(l.constraint),
            "opens": json_f64(l.opens),
            "has": json_f64(l.has),
            "needs": json_f64(l.needs),
            "geometric": json_f64(l.geometric),
            "modified_steps": l.modified_steps,
            "proved": l.proved,
            "enough": l.has >= l.needs,
        })).collect::<Vec<_>>(),
    })
}
