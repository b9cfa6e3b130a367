//! The policy kinds a scenario, the command line and the bindings name: parsed, printed and
//! (de)serialised here, nowhere else.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::filter::UnknownKind;

/// Which nominal policy drives the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PolicyKind {
    /// Spring-damper toward the current goal, blind to obstacles.
    Goal,
    /// Full force toward the nearest unsafe cell.
    Adversarial,
    /// Full force along ∇V: the worst direction for a barrier.
    AdversarialGradient,
    /// Bounded uniform random forces, seeded.
    Random,
    /// A learned actor (`[policy] path`, default the shipped `policies/cube_sac.safetensors`),
    /// blind to obstacles.
    Learned,
    /// The user's own policy, outside this library: its nominal command is given at every
    /// step (the Python bindings' `step(p, t, nominal=u)`, `ClosedLoop::step_external`).
    /// Nothing here can recompute it, so `hclbf replay` checks the filter and the loop on
    /// the recorded nominals, not the policy.
    External,
}

impl PolicyKind {
    /// Every kind, in the order of the documentation.
    pub const ALL: &'static [PolicyKind] = &[
        PolicyKind::Goal,
        PolicyKind::Adversarial,
        PolicyKind::AdversarialGradient,
        PolicyKind::Random,
        PolicyKind::Learned,
        PolicyKind::External,
    ];

    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PolicyKind::Goal => "goal",
            PolicyKind::Adversarial => "adversarial",
            PolicyKind::AdversarialGradient => "adversarial-gradient",
            PolicyKind::Random => "random",
            PolicyKind::Learned => "learned",
            PolicyKind::External => "external",
        }
    }

    /// One line for `--help` and the documentation.
    pub fn summary(self) -> &'static str {
        match self {
            PolicyKind::Goal => "spring-damper toward the current goal, blind to obstacles",
            PolicyKind::Adversarial => "full force toward the nearest unsafe cell",
            PolicyKind::AdversarialGradient => "full force along the gradient of V",
            PolicyKind::Random => "bounded uniform random forces, seeded",
            PolicyKind::Learned => "the learned actor (SAC), blind to obstacles",
            PolicyKind::External => {
                "your own policy: its nominal command is given at every step (Python bindings); replay checks the filter and the loop, not the policy"
            }
        }
    }

    /// Whether this library can compute the policy's force (every kind but `external`,
    /// whose nominal comes from the caller at every step).
    pub fn is_internal(self) -> bool {
        self != PolicyKind::External
    }

    /// Every kind's name.
    pub fn names() -> Vec<&'static str> {
        PolicyKind::ALL.iter().map(|k| k.name()).collect()
    }
}

impl fmt::Display for PolicyKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PolicyKind {
    type Err = UnknownKind;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        PolicyKind::ALL
            .iter()
            .copied()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownKind {
                what: "policy",
                given: s.to_owned(),
                known: PolicyKind::names(),
            })
    }
}

impl Serialize for PolicyKind {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for PolicyKind {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_known_ones() {
        for &k in PolicyKind::ALL {
            assert_eq!(k.name().parse::<PolicyKind>(), Ok(k));
            assert_eq!(k.to_string(), k.name());
            let json = serde_json::to_string(&k).unwrap();
            assert_eq!(serde_json::from_str::<PolicyKind>(&json).unwrap(), k);
        }
        let e = "sac".parse::<PolicyKind>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown policy kind `sac`: expected one of goal, adversarial, adversarial-gradient, random, learned, external"
        );
    }
}
