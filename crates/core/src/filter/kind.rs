//! The filter kinds: one registry that every part of hclbf reads (the closed loop, the
//! prover, the replay, the command line, the bindings), so a filter is named, parsed,
//! printed and built in one place.
//!
//! Adding a filter kind is one module and one line: the module implements the filter
//! ([`SafetyFilter`]) and a [`FilterDef`] for it, and the line in [`filter_kinds!`] below
//! registers it under a variant of [`FilterKind`]. docs/FILTERS.md ("Adding a filter kind")
//! has a worked example.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::{FilterError, FilterSettings, GridField, SafetyFilter};

/// A filter built for the grid field of any phase (the filters keep no reference to the
/// field, so the closed loop caches one per phase and the prover one per worker).
pub type LoopFilter = Box<dyn for<'x> SafetyFilter<GridField<'x>>>;

/// What one filter kind is: its name, what it guarantees, and how to build it.
pub trait FilterDef: Sync {
    /// The name in scenario files, on the command line and in reports (kebab-case).
    fn name(&self) -> &'static str;
    /// One line for `--help` and the documentation.
    fn summary(&self) -> &'static str;
    /// Whether the filter enforces a barrier level `c`: the scenario's `[filter] level`, or
    /// per phase `c* − AUTO_LEVEL_GAP` when automatic. Its settings then carry that level.
    fn uses_level(&self) -> bool;
    /// Whether every successor the filter returns passed the sampled-data step
    /// ([`super::sampled_step`]) or holds the position. The sampled-data theorem
    /// (docs/FILTERS.md) and the prover's lemma (docs/PROVE.md) then apply to it unchanged.
    fn sampled_data(&self) -> bool;
    /// The filter for `field`, with `settings` (which already carry the level).
    fn build(
        &self,
        settings: FilterSettings,
        field: &GridField<'_>,
    ) -> Result<LoopFilter, FilterError>;
}

/// A kind name that is not one of the known ones.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} kind `{given}`: expected one of {}", known.join(", "))]
pub struct UnknownKind {
    /// What was being named (`filter`, `policy`).
    pub what: &'static str,
    /// The name given.
    pub given: String,
    /// The known names.
    pub known: Vec<&'static str>,
}

/// The registry: `Variant => definition`, one line per filter kind. `None` (no filter)
/// comes first and has no definition.
macro_rules! filter_kinds {
    ($( $(#[$doc:meta])* $variant:ident => $def:path ),+ $(,)?) => {
        /// Which safety filter the loop runs.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum FilterKind {
            /// No filter: the nominal command is applied (to show what a filter prevents).
            None,
            $( $(#[$doc])* $variant, )+
        }

        impl FilterKind {
            /// Every kind, `none` first, in registration order.
            pub const ALL: &'static [FilterKind] = &[FilterKind::None, $(FilterKind::$variant),+];

            /// The kind's definition; `None` for [`FilterKind::None`].
            pub fn def(self) -> Option<&'static dyn FilterDef> {
                match self {
                    FilterKind::None => None,
                    $( FilterKind::$variant => Some(&$def), )+
                }
            }
        }
    };
}

filter_kinds! {
    /// The paper's rule `∇Vᵀu ≤ −kα V` ([`super::PaperFilter`]).
    Paper => super::paper::PAPER,
    /// The sampled-data barrier filter ([`super::BarrierFilter`]).
    Barrier => super::barrier::BARRIER,
    /// The CLF-CBF quadratic program ([`super::ClfCbfFilter`]).
    ClfCbf => super::clf_cbf::CLF_CBF,
}

impl FilterKind {
    /// The name used in files, on the command line and in reports.
    pub fn name(self) -> &'static str {
        self.def().map_or("none", |d| d.name())
    }
    /// Every kind's name, `none` first.
    pub fn names() -> Vec<&'static str> {
        FilterKind::ALL.iter().map(|k| k.name()).collect()
    }
    /// Whether the kind enforces a barrier level (see [`FilterDef::uses_level`]).
    pub fn uses_level(self) -> bool {
        self.def().is_some_and(|d| d.uses_level())
    }
    /// Whether the kind ends in the sampled-data step (see [`FilterDef::sampled_data`]).
    pub fn sampled_data(self) -> bool {
        self.def().is_some_and(|d| d.sampled_data())
    }
    /// The filter for `field`, or `None` for [`FilterKind::None`].
    pub fn build(
        self,
        settings: FilterSettings,
        field: &GridField<'_>,
    ) -> Result<Option<LoopFilter>, FilterError> {
        self.def().map(|d| d.build(settings, field)).transpose()
    }
}

impl fmt::Display for FilterKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for FilterKind {
    type Err = UnknownKind;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        FilterKind::ALL
            .iter()
            .copied()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownKind {
                what: "filter",
                given: s.to_owned(),
                known: FilterKind::names(),
            })
    }
}

impl Serialize for FilterKind {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for FilterKind {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// The barrier level `c` of the filters that use one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Level {
    /// `c = c* − AUTO_LEVEL_GAP` for each phase's field.
    Auto,
    /// A fixed `c`, which must be below every phase's `c*`.
    Fixed(f64),
}

impl Level {
    /// The level for a field whose certified level is `c_star`.
    pub fn for_certified_level(self, c_star: f64) -> f64 {
        match self {
            Level::Fixed(c) => c,
            Level::Auto => c_star - super::defaults::AUTO_LEVEL_GAP,
        }
    }
}

/// As files record it: `"auto"` or the number.
impl Serialize for Level {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Level::Auto => s.serialize_str("auto"),
            Level::Fixed(c) => s.serialize_f64(*c),
        }
    }
}

/// `"auto"` or a number; the range (0, 1) is checked where a level is used.
impl<'de> Deserialize<'de> for Level {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(f64),
            Text(String),
        }
        match Raw::deserialize(d)? {
            Raw::Number(c) => Ok(Level::Fixed(c)),
            Raw::Text(t) if t == "auto" => Ok(Level::Auto),
            Raw::Text(t) => Err(serde::de::Error::custom(format!(
                "level `{t}` is neither a number nor \"auto\""
            ))),
        }
    }
}

impl fmt::Display for Level {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Level::Auto => f.write_str("auto"),
            Level::Fixed(c) => write!(f, "{c}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_known_ones() {
        for &k in FilterKind::ALL {
            assert_eq!(k.name().parse::<FilterKind>(), Ok(k));
            assert_eq!(k.to_string(), k.name());
            let json = serde_json::to_string(&k).unwrap();
            assert_eq!(json, format!("\"{}\"", k.name()));
            assert_eq!(serde_json::from_str::<FilterKind>(&json).unwrap(), k);
        }
        assert_eq!(FilterKind::names(), ["none", "paper", "barrier", "clf-cbf"]);
        let e = "qp".parse::<FilterKind>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown filter kind `qp`: expected one of none, paper, barrier, clf-cbf"
        );
        assert!(serde_json::from_str::<FilterKind>("\"Barrier\"").is_err());
    }

    /// The one-line summaries the command line shows beside each kind (`--filter` help)
    /// name the kind's own rule.
    #[test]
    fn summaries_name_each_kinds_rule() {
        for (kind, rule) in [
            (FilterKind::Paper, "−kα V"),
            (FilterKind::Barrier, "α (c − V)"),
            (FilterKind::ClfCbf, "QP"),
        ] {
            let d = kind.def().expect("a filter kind");
            assert!(d.summary().contains(rule), "{kind}: {}", d.summary());
        }
    }

    #[test]
    fn definitions_agree_with_the_filters_they_build() {
        use crate::grid::{CellKind, Grid, Mask};
        use crate::solve::{LaplaceSolver, Multigrid};
        let grid = Grid::new([0.0, 0.0], 0.125, [8, 8]).unwrap();
        let mut mask = Mask::filled(grid, CellKind::Free);
        mask.set(6 * 8 + 6, CellKind::Goal).unwrap();
        mask.set(2 * 8 + 2, CellKind::Unsafe).unwrap();
        let field = Multigrid::default().solve(&mask, None).unwrap().field;
        let gf = GridField::new(&field);
        let c = Level::Auto.for_certified_level(crate::filter::BarrierField::certified_level(&gf));
        let s = FilterSettings::builder().level(c).build().unwrap();
        assert!(FilterKind::None.build(s, &gf).unwrap().is_none());
        for &k in &FilterKind::ALL[1..] {
            let f = k.build(s, &gf).unwrap().unwrap();
            assert_eq!(f.name(), k.name());
            assert_eq!(k.uses_level(), k != FilterKind::Paper);
            assert_eq!(k.sampled_data(), k != FilterKind::Paper);
        }
    }
}
