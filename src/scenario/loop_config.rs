//! The closed-loop sections of a scenario: `[filter]` and `[policy]`, typed and validated,
//! with every default in one place ([`loop_defaults`]).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::ScenarioError;
pub use crate::filter::{FilterKind, Level};
use crate::filter::{FilterSettings, defaults as filter_defaults};
use crate::policy::ActorSpec;
pub use crate::policy::PolicyKind;
use crate::policy::cube::CubeConfig;
use crate::policy::{Actor, ActorFormat, POS_SCALE, VEL_SCALE};

/// Defaults of the `[policy]` keys; those of `[filter]` are `crate::filter::defaults` (one
/// set for the library and the scenario), re-exported here.
pub mod loop_defaults {
    pub use crate::filter::defaults::{AUTO_LEVEL_GAP, DT, U_MAX};
    /// Stiffness `K` of the goal policy `F = K (x_goal − x) − D v` (N/m).
    pub const K: f64 = 1.0;
    /// Damping `D` of the goal policy (N·s/m).
    pub const D: f64 = 0.2;
    /// Force saturation (N).
    pub const F_MAX: f64 = 1.0;
    /// Admittance `α` of `u = α F` (m/s per N): 1 N gives 0.1 m/s.
    pub const ADMITTANCE: f64 = 0.1;
    /// Seed of the random policy.
    pub const SEED: u64 = 0;
}

/// The `[filter]` section.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FilterConfig {
    /// Which filter.
    pub kind: FilterKind,
    /// Validated gains, period and bound (the level inside is replaced per phase when
    /// `level` is `Auto`).
    #[serde(skip)]
    pub settings: FilterSettings,
    /// The barrier level.
    pub level: Level,
}

/// The `[policy]` section.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PolicyConfig {
    /// Which policy.
    pub kind: PolicyKind,
    /// Stiffness of the goal policy.
    pub k: f64,
    /// Damping of the goal policy.
    pub d: f64,
    /// Force bound of every policy.
    pub f_max: f64,
    /// Admittance `α` of `u = α F`.
    pub admittance: f64,
    /// Seed of the random policy.
    pub seed: u64,
    /// The learned actor (used when `kind` is `learned`, or `--policy learned`).
    pub learned: LearnedConfig,
}

/// The learned-policy keys of `[policy]`: `path`, `pos_scale`, `vel_scale`, and whether
/// `admittance` was given.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LearnedConfig {
    /// The actor file as written (`.safetensors` or `.onnx`), relative to the scenario file;
    /// `None`: the shipped actor, embedded at build time.
    pub path: Option<PathBuf>,
    /// Metres per unit of the relative-goal observation of an ONNX actor (a safetensors
    /// actor carries its own).
    pub pos_scale: f64,
    /// Metres per second per unit of the velocity observation of an ONNX actor.
    pub vel_scale: f64,
    /// `[policy] admittance` if given: the learned policy's `α`. Absent, the learned policy
    /// runs at the admittance it was trained with (the actor's `alpha`), because its
    /// velocity observation only means what it meant in training at that `α`.
    pub admittance: Option<f64>,
    /// The loaded actor: the shipped one is attached when the TOML is parsed, a file by
    /// [`crate::io::attach_actor`] (which `io::read_scenario` calls).
    pub actor: Option<Actor>,
}

impl PolicyConfig {
    /// The admittance `α` of `u = α F` that policy `kind` runs with: `[policy] admittance`
    /// (default [`loop_defaults::ADMITTANCE`]) for the hand-written policies; for `learned`
    /// the given admittance, else the actor's training `α`.
    pub fn alpha(&self, kind: PolicyKind) -> f64 {
        match kind {
            PolicyKind::Learned => self
                .learned
                .admittance
                .or_else(|| self.learned.actor.as_ref().map(|a| a.spec().alpha))
                .unwrap_or(self.admittance),
            _ => self.admittance,
        }
    }
    /// The scales an ONNX actor runs with: `f_max`, `pos_scale`, `vel_scale` of `[policy]`,
    /// and the admittance (given, else the cube's training `α`).
    pub fn onnx_spec(&self) -> ActorSpec {
        ActorSpec {
            f_max: self.f_max,
            pos_scale: self.learned.pos_scale,
            vel_scale: self.learned.vel_scale,
            alpha: self
                .learned
                .admittance
                .unwrap_or(CubeConfig::default().alpha),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFilter {
    kind: Option<FilterKind>,
    k_alpha: Option<f64>,
    alpha: Option<f64>,
    dt: Option<f64>,
    u_max: Option<f64>,
    level: Option<f64>,
    rho: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPolicy {
    kind: Option<PolicyKind>,
    k: Option<f64>,
    d: Option<f64>,
    f_max: Option<f64>,
    admittance: Option<f64>,
    seed: Option<u64>,
    path: Option<String>,
    pos_scale: Option<f64>,
    vel_scale: Option<f64>,
}

fn typed<T: for<'de> Deserialize<'de>>(
    table: Option<&toml::Table>,
    section: &str,
    place: &str,
) -> Result<Option<T>, ScenarioError> {
    table
        .map(|t| {
            toml::Value::Table(t.clone())
                .try_into::<T>()
                .map_err(|e| ScenarioError::Toml {
                    place: place.to_owned(),
                    message: format!("in [{section}]: {}", e.to_string().trim_end()),
                })
        })
        .transpose()
}

/// Parses and validates `[filter]` (absent: the defaults, `barrier`).
pub fn filter_config(
    table: Option<&toml::Table>,
    place: &str,
) -> Result<FilterConfig, ScenarioError> {
    let raw: Option<RawFilter> = typed(table, "filter", place)?;
    let raw = raw.unwrap_or(RawFilter {
        kind: None,
        k_alpha: None,
        alpha: None,
        dt: None,
        u_max: None,
        level: None,
        rho: None,
    });
    let mut b = FilterSettings::builder()
        .k_alpha(raw.k_alpha.unwrap_or(filter_defaults::K_ALPHA))
        .alpha(raw.alpha.unwrap_or(filter_defaults::ALPHA))
        .dt(raw.dt.unwrap_or(filter_defaults::DT))
        .u_max(raw.u_max.unwrap_or(filter_defaults::U_MAX))
        .rho(raw.rho.unwrap_or(filter_defaults::RHO));
    if let Some(c) = raw.level {
        if !is_fixed_level(c) {
            return Err(ScenarioError::Invalid {
                place: place.to_owned(),
                key: "filter.level".into(),
                message: format!(
                    "= {}: the barrier level must lie in (0, 1), at least {MIN_LEVEL:e} (V is \
                     in [0, 1], so at or below 0 the certified set {{V <= c}} is empty or the \
                     goal alone and every check of it vacuous; below {MIN_LEVEL:e} it is a hair \
                     around the goal and the prover's boxes shrink without bound); omit the \
                     key for the automatic level c* - 1e-6",
                    super::short_number(c)
                ),
            });
        }
        b = b.level(c);
    }
    let settings = b.build().map_err(|e| ScenarioError::Invalid {
        place: place.to_owned(),
        key: "filter".into(),
        message: format!("is invalid: {e}"),
    })?;
    Ok(FilterConfig {
        kind: raw.kind.unwrap_or(FilterKind::Barrier),
        settings,
        level: raw.level.map_or(Level::Auto, Level::Fixed),
    })
}

/// The smallest fixed barrier level. Below it the certified set {V ≤ c} is a hair around
/// the goal, and the work of proving it grows without bound as c shrinks (`prove` at
/// c = 1e-300 examined 9 million boxes); 1e-6 already lies far inside the first cell
/// around the goal.
pub const MIN_LEVEL: f64 = 1e-6;

/// Whether `c` may be a fixed barrier level: in [[`MIN_LEVEL`], 1). A grid field's V
/// lies in [0, 1], so at or below 0 the certified set {V ≤ c} is empty or the goal alone
/// and every claim about it would hold vacuously (the scenario's `[filter] level` and
/// `prove --level` both check this).
pub fn is_fixed_level(c: f64) -> bool {
    (MIN_LEVEL..1.0).contains(&c)
}

/// Parses and validates `[policy]` (absent: the defaults, `goal`).
pub fn policy_config(
    table: Option<&toml::Table>,
    place: &str,
) -> Result<PolicyConfig, ScenarioError> {
    let raw: Option<RawPolicy> = typed(table, "policy", place)?;
    let raw = raw.unwrap_or(RawPolicy {
        kind: None,
        k: None,
        d: None,
        f_max: None,
        admittance: None,
        seed: None,
        path: None,
        pos_scale: None,
        vel_scale: None,
    });
    if let Some(p) = &raw.path
        && ActorFormat::from_name(p).is_none()
    {
        return Err(ScenarioError::Invalid {
            place: place.to_owned(),
            key: "policy.path".into(),
            message: format!(
                "= {p:?}: give an hclbf actor (`.safetensors`, from `hclbf train-policy`) or an ONNX actor (`.onnx`)"
            ),
        });
    }
    let kind = raw.kind.unwrap_or(PolicyKind::Goal);
    let cfg = PolicyConfig {
        kind,
        k: raw.k.unwrap_or(loop_defaults::K),
        d: raw.d.unwrap_or(loop_defaults::D),
        f_max: raw.f_max.unwrap_or(loop_defaults::F_MAX),
        admittance: raw.admittance.unwrap_or(loop_defaults::ADMITTANCE),
        seed: raw.seed.unwrap_or(loop_defaults::SEED),
        learned: LearnedConfig {
            actor: (kind == PolicyKind::Learned && raw.path.is_none()).then(Actor::shipped),
            path: raw.path.map(PathBuf::from),
            pos_scale: raw.pos_scale.unwrap_or(POS_SCALE),
            vel_scale: raw.vel_scale.unwrap_or(VEL_SCALE),
            admittance: raw.admittance,
        },
    };
    let positive = [
        ("policy.k", cfg.k),
        ("policy.f_max", cfg.f_max),
        ("policy.admittance", cfg.admittance),
        ("policy.pos_scale", cfg.learned.pos_scale),
        ("policy.vel_scale", cfg.learned.vel_scale),
    ];
    for (key, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(ScenarioError::Invalid {
                place: place.to_owned(),
                key: key.into(),
                message: format!("= {v} must be a finite number > 0"),
            });
        }
    }
    if !(cfg.d.is_finite() && cfg.d >= 0.0) {
        return Err(ScenarioError::Invalid {
            place: place.to_owned(),
            key: "policy.d".into(),
            message: format!("= {} must be a finite number >= 0", cfg.d),
        });
    }
    Ok(cfg)
}
