//! Typed records shared by the file formats: the filter and policy settings a trajectory
//! file (and `report.json`) records, and the replayable counterexample of `hclbf prove`.
//!
//! **Key order.** serde_json here keeps no insertion order: a document built as a `Value`
//! (as every file was before these types existed) writes its keys sorted. The fields of the
//! records written inside a derived struct (`FilterRecord`, `PolicyRecord` and theirs) are
//! therefore declared in alphabetical order, so that the bytes of every file stay what they
//! were (a unit test holds each record to it); the prover's counterexample is written
//! through a `Value` and may declare its fields in reading order.
//!
//! **Reading.** Every field a reader may miss is an `Option`: a file written by an older
//! version, or by the Python recorder (which adds keys of its own, kept or ignored), reads;
//! what a check needs and the file lacks is the reader's error, naming the key.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::filter::{FilterError, FilterSettings, FilterSettingsBuilder};
use crate::policy::ActorFormat;
use crate::scenario::{FilterKind, Level, PolicyConfig, PolicyKind, RobotModel};

/// A float as the files write it: a number, or `"inf"` / `"-inf"` (JSON has no infinities;
/// [`super::json_f64`] writes the same). `"nan"` is refused when read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Float(pub f64);

impl Serialize for Float {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0 == f64::INFINITY {
            s.serialize_str("inf")
        } else if self.0 == f64::NEG_INFINITY {
            s.serialize_str("-inf")
        } else if self.0.is_nan() {
            s.serialize_str("nan")
        } else {
            s.serialize_f64(self.0)
        }
    }
}

impl<'de> Deserialize<'de> for Float {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(f64),
            Text(String),
        }
        match Raw::deserialize(d)? {
            Raw::Number(x) => Ok(Float(x)),
            Raw::Text(t) if t == "inf" => Ok(Float(f64::INFINITY)),
            Raw::Text(t) if t == "-inf" => Ok(Float(f64::NEG_INFINITY)),
            Raw::Text(t) => Err(serde::de::Error::custom(format!(
                "`{t}` is not a number (only \"inf\" and \"-inf\" may be written as text)"
            ))),
        }
    }
}

/// The filter a run was made with: the `filter` record of a trajectory file and of
/// `report.json`. Keys a file leaves out keep the scenario's values on replay.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FilterRecord {
    /// `α` of the barrier rule.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// Control period (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// Gain `k_α` of the paper's filter.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_alpha: Option<f64>,
    /// The filter kind.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<FilterKind>,
    /// The configured level (`"auto"` or a number).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level: Option<Level>,
    /// The level each phase's filter used (the Python recorder writes it; for the record).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub levels: Option<Vec<f64>>,
    /// Halving ratio of the sampled-data step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho: Option<f64>,
    /// Bound on each command component (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_max: Option<f64>,
}

impl FilterRecord {
    /// The record of a filter of kind `kind` with `settings` and configured `level`.
    pub fn new(kind: FilterKind, settings: &FilterSettings, level: Level) -> FilterRecord {
        FilterRecord {
            alpha: Some(settings.alpha()),
            dt: Some(settings.dt()),
            k_alpha: Some(settings.k_alpha()),
            kind: Some(kind),
            level: Some(level),
            levels: None,
            rho: Some(settings.rho()),
            u_max: Some(settings.u_max()),
        }
    }

    /// `base` with the recorded gains, period (`dt`, else `fallback_dt`) and bound, and
    /// `level` if it is fixed; validated.
    pub fn settings_over(
        &self,
        base: &FilterSettings,
        fallback_dt: Option<f64>,
        level: Level,
    ) -> Result<FilterSettings, FilterError> {
        let mut b: FilterSettingsBuilder = base.to_builder();
        if let Level::Fixed(c) = level {
            b = b.level(c);
        }
        if let Some(x) = self.k_alpha {
            b = b.k_alpha(x);
        }
        if let Some(x) = self.alpha {
            b = b.alpha(x);
        }
        if let Some(x) = self.dt.or(fallback_dt) {
            b = b.dt(x);
        }
        if let Some(x) = self.u_max {
            b = b.u_max(x);
        }
        if let Some(x) = self.rho {
            b = b.rho(x);
        }
        b.build()
    }
}

/// The policy a run was made with: the `policy` record of a trajectory file. `hclbf
/// simulate` writes the scenario's whole `[policy]` section; the Python recorder adds the
/// `alpha` it ran with.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PolicyRecord {
    /// Admittance `α` of `u = α F` of the hand-written policies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub admittance: Option<f64>,
    /// The `α` the policy ran with (Python recorder; for the record).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// Damping of the goal policy.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d: Option<f64>,
    /// Force bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_max: Option<f64>,
    /// Stiffness of the goal policy.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    /// The policy kind.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<PolicyKind>,
    /// The learned actor's keys.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub learned: Option<LearnedRecord>,
    /// Seed of the random policy.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

/// The learned-policy keys of a [`PolicyRecord`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LearnedRecord {
    /// The actor that ran (absent in a record of a scenario with no actor loaded).
    #[serde(default)]
    pub actor: Option<ActorRecord>,
    /// `[policy] admittance` if given (`null`: the actor's training `α`).
    #[serde(default)]
    pub admittance: Option<f64>,
    /// The actor file as the scenario wrote it (`null`: the shipped actor).
    #[serde(default)]
    pub path: Option<String>,
    /// Metres per unit of an ONNX actor's relative-goal observation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pos_scale: Option<f64>,
    /// Metres per second per unit of an ONNX actor's velocity observation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vel_scale: Option<f64>,
}

/// Which actor ran: where it came from, its format, its hash (replay finds the network by
/// it) and its scales.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ActorRecord {
    /// `safetensors` or `onnx`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format: Option<ActorFormat>,
    /// FNV-1a 64-bit hash of the actor's bytes, hex.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hash: Option<String>,
    /// The file it was loaded from, or `shipped`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Its scales and training admittance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spec: Option<ActorSpecRecord>,
}

/// The scales of an actor, as [`ActorRecord::spec`] writes them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActorSpecRecord {
    /// The admittance it was trained with.
    pub alpha: f64,
    /// Its force bound.
    pub f_max: f64,
    /// Metres per unit of the relative-goal observation.
    pub pos_scale: f64,
    /// Metres per second per unit of the velocity observation.
    pub vel_scale: f64,
}

impl PolicyRecord {
    /// The record of the scenario's `[policy]` section as a run used it: every key of
    /// `cfg`, the learned keys included.
    pub fn new(cfg: &PolicyConfig) -> PolicyRecord {
        let l = &cfg.learned;
        PolicyRecord {
            admittance: Some(cfg.admittance),
            alpha: None,
            d: Some(cfg.d),
            f_max: Some(cfg.f_max),
            k: Some(cfg.k),
            kind: Some(cfg.kind),
            learned: Some(LearnedRecord {
                actor: l.actor.as_ref().map(|a| {
                    let s = a.spec();
                    ActorRecord {
                        format: Some(a.format()),
                        hash: Some(a.hash()),
                        source: Some(a.source().to_owned()),
                        spec: Some(ActorSpecRecord {
                            alpha: s.alpha,
                            f_max: s.f_max,
                            pos_scale: s.pos_scale,
                            vel_scale: s.vel_scale,
                        }),
                    }
                }),
                admittance: l.admittance,
                path: l.path.as_ref().map(|p| p.display().to_string()),
                pos_scale: Some(l.pos_scale),
                vel_scale: Some(l.vel_scale),
            }),
            seed: Some(cfg.seed),
        }
    }

    /// The recorded actor's hash, if the record names one.
    pub fn actor_hash(&self) -> Option<&str> {
        self.learned
            .as_ref()
            .and_then(|l| l.actor.as_ref())
            .and_then(|a| a.hash.as_deref())
    }
}

/// The `kind` tag of a prover counterexample file.
pub const PROVE_COUNTEREXAMPLE_KIND: &str = "prove-counterexample";

/// A counterexample of `hclbf prove`, self-contained: the scenario (its name as given and
/// the hash of its text, so that a replay against another scenario is refused), the
/// prover's settings, the phase, the step `p`, `u`, `dt`, the filter's command and
/// successor, and the violation. `hclbf replay FILE` re-runs the one filter step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProveCounterexampleFile {
    /// Must be [`PROVE_COUNTEREXAMPLE_KIND`].
    pub kind: String,
    /// The scenario file as `hclbf prove` was given it.
    pub scenario: String,
    /// Hash of the scenario's text (absent in files written before it was recorded).
    #[serde(default)]
    pub scenario_hash: Option<String>,
    /// The prover's robot model (absent in files written before robot models: the ideal
    /// point).
    #[serde(default)]
    pub robot: Option<RobotModel>,
    /// The prover's settings.
    pub settings: ProveSettingsRecord,
    /// The level `c` the filter ran with.
    pub level_used: f64,
    /// The phase.
    pub phase: PhaseRecord,
    /// The position.
    pub p: [f64; 2],
    /// The nominal command.
    pub u: [f64; 2],
    /// The period (s).
    pub dt: f64,
    /// The filter's command.
    pub command: [f64; 2],
    /// The successor the filter checked.
    pub next: [Float; 2],
    /// What the step violates, in words.
    pub violation: String,
}

/// The settings block of a [`ProveCounterexampleFile`] (and of `prove --json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProveSettingsRecord {
    /// The filter kind.
    pub filter: FilterKind,
    /// Gain `k_α` of the paper's filter.
    pub k_alpha: f64,
    /// `α` of the barrier rule.
    pub alpha: f64,
    /// The period (s).
    pub dt: f64,
    /// Bound on each command component (m/s).
    pub u_max: f64,
    /// The robot's speed bound (absent in files written before robot models: none).
    #[serde(default = "no_speed_bound")]
    pub speed: Float,
    /// The configured level.
    pub level: Level,
    /// Halving ratio of the sampled-data step.
    pub rho: f64,
    /// Halvings of the sampled-data step.
    pub max_halvings: u32,
    /// The filter's margin below the level.
    pub filter_margin: f64,
    /// The clearance `E` kept from unsafe squares.
    pub clearance: f64,
    /// The search's depth limit.
    pub max_depth: u32,
    /// Whether the sampled-data lemma was used.
    pub use_check_lemma: bool,
}

fn no_speed_bound() -> Float {
    Float(f64::INFINITY)
}

impl ProveSettingsRecord {
    /// The filter settings the counterexample's step ran with, at `level` (validated).
    pub fn filter_settings(&self, level: f64) -> Result<FilterSettings, FilterError> {
        FilterSettings::builder()
            .k_alpha(self.k_alpha)
            .alpha(self.alpha)
            .dt(self.dt)
            .u_max(self.u_max)
            .rho(self.rho)
            .margin(self.filter_margin)
            .speed(self.speed.0)
            .max_halvings(self.max_halvings)
            .level(level)
            .build()
    }
}

/// A phase as the prover's files name it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseRecord {
    /// The goal index.
    pub goal: usize,
    /// The phase's index within its goal.
    pub index: usize,
    /// Start of the phase (s).
    pub t0: Float,
    /// End of the phase (s; `"inf"` for the last).
    pub t1: Float,
    /// Which time-bounded constraints are active (by index).
    pub active: Vec<bool>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record written directly must give the bytes of the same record written through a
    /// `Value` (keys sorted), which is how every file was written before these types.
    fn assert_sorted(name: &str, v: &impl Serialize) {
        let direct = serde_json::to_string(v).unwrap();
        let through_value = serde_json::to_string(&serde_json::to_value(v).unwrap()).unwrap();
        assert_eq!(
            direct, through_value,
            "{name}: fields must be declared in alphabetical order"
        );
    }

    #[test]
    fn records_written_inside_derived_files_have_sorted_keys() {
        let full = FilterRecord {
            levels: Some(vec![0.9]),
            ..FilterRecord::new(FilterKind::Barrier, &FilterSettings::default(), Level::Auto)
        };
        assert_sorted("FilterRecord", &full);
        let sc = tabletop();
        let p = PolicyRecord {
            alpha: Some(0.1),
            ..PolicyRecord::new(&sc.policy)
        };
        assert_sorted("PolicyRecord", &p);
        let l = LearnedRecord {
            actor: Some(ActorRecord {
                format: Some(ActorFormat::Safetensors),
                hash: Some("0".into()),
                source: Some("shipped".into()),
                spec: Some(ActorSpecRecord {
                    alpha: 0.1,
                    f_max: 1.0,
                    pos_scale: 1.0,
                    vel_scale: 1.0,
                }),
            }),
            admittance: None,
            path: None,
            pos_scale: Some(1.0),
            vel_scale: Some(1.0),
        };
        assert_sorted("LearnedRecord", &l);
        assert_sorted("ActorRecord", l.actor.as_ref().unwrap());
        assert_sorted("ActorSpecRecord", &l.actor.unwrap().spec.unwrap());
    }

    #[test]
    fn a_filter_record_is_the_document_the_files_held() {
        let s = FilterSettings::default();
        let typed = serde_json::to_string(&FilterRecord::new(
            FilterKind::ClfCbf,
            &s,
            Level::Fixed(0.5),
        ))
        .unwrap();
        // As `filter_json` built it before this type: a `Value`, keys sorted.
        let old = serde_json::json!({
            "kind": "clf-cbf", "k_alpha": s.k_alpha(), "alpha": s.alpha(), "dt": s.dt(),
            "u_max": s.u_max(), "rho": s.rho(), "level": 0.5,
        });
        assert_eq!(typed, serde_json::to_string(&old).unwrap());
    }

    fn tabletop() -> crate::scenario::Scenario {
        let text = include_str!("../../examples/tabletop.toml");
        crate::scenario::Scenario::from_toml(text, "tabletop.toml").unwrap()
    }

    #[test]
    fn a_policy_record_is_the_document_the_files_held() {
        // `hclbf simulate` wrote `json!(cfg)`: the scenario's `[policy]` as a `Value`, with
        // and without a learned actor attached.
        let mut sc = tabletop();
        for kind in [PolicyKind::Goal, PolicyKind::Learned] {
            sc.policy.kind = kind;
            if kind == PolicyKind::Learned {
                sc.policy.learned.actor = Some(crate::policy::Actor::shipped());
                sc.policy.learned.admittance = Some(0.05);
            }
            let typed = serde_json::to_string(&PolicyRecord::new(&sc.policy)).unwrap();
            let old = serde_json::to_string(&serde_json::json!(sc.policy)).unwrap();
            assert_eq!(typed, old, "{}", kind.name());
        }
    }

    #[test]
    fn floats_read_inf_and_refuse_other_text() {
        let f: [Float; 3] = serde_json::from_str(r#"[1.5, "inf", "-inf"]"#).unwrap();
        assert_eq!(
            f,
            [Float(1.5), Float(f64::INFINITY), Float(f64::NEG_INFINITY)]
        );
        let e = serde_json::from_str::<Float>(r#""fast""#).unwrap_err();
        assert!(e.to_string().contains("`fast` is not a number"), "{e}");
        assert_eq!(
            serde_json::to_string(&[Float(f64::INFINITY), Float(2.0)]).unwrap(),
            r#"["inf",2.0]"#
        );
    }

    #[test]
    fn a_record_from_an_older_file_reads_with_what_it_has() {
        let f: FilterRecord = serde_json::from_str(r#"{"kind": "barrier", "dt": 0.05}"#).unwrap();
        assert_eq!(f.kind, Some(FilterKind::Barrier));
        assert_eq!((f.dt, f.u_max, f.level), (Some(0.05), None, None));
        let e = serde_json::from_str::<FilterRecord>(r#"{"kind": "fastest"}"#).unwrap_err();
        assert!(e.to_string().contains("fastest"), "{e}");
        let p: PolicyRecord =
            serde_json::from_str(r#"{"kind": "learned", "learned": {"actor": {"hash": "ab"}}}"#)
                .unwrap();
        assert_eq!(p.actor_hash(), Some("ab"));
    }
}
