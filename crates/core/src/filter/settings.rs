//! Filter settings: validated defaults in one place, built with [`FilterSettingsBuilder`].

use super::FilterError;

/// Validated settings shared by all filters. Build with [`FilterSettings::builder`];
/// every value in a `FilterSettings` has passed validation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterSettings {
    k_alpha: f64,
    alpha: f64,
    dt: f64,
    u_max: f64,
    speed: f64,
    level: f64,
    rho: f64,
    max_halvings: u32,
    margin: f64,
}

/// Defaults. One place, so documentation, builder and tests agree.
pub mod defaults {
    /// Gain of the paper's decrease condition `∇Vᵀu ≤ −kα V`.
    pub const K_ALPHA: f64 = 1.0;
    /// Gain of the barrier condition `∇Vᵀu ≤ α (c − V)`.
    pub const ALPHA: f64 = 1.0;
    /// Control period in seconds (`p ← p + u Δt`): robosuite's 20 Hz, the paper's setting.
    pub const DT: f64 = 0.05;
    /// Per-component velocity bound of the `clf-cbf` filter (m/s): a tenth of the Panda's
    /// task-space speed, the speed the robosuite episodes were recorded at.
    pub const U_MAX: f64 = 0.1;
    /// Speed bound `|ũ| ≤ speed` (Euclidean) that every filter's command respects: none by
    /// default in the library; a scenario's `[robot] speed` sets it.
    pub const SPEED: f64 = f64::INFINITY;
    /// Barrier level `c` (must be below the field's certified level `c*`).
    pub const LEVEL: f64 = 0.9;
    /// Weight of the Lyapunov slack in the `clf-cbf` objective.
    pub const RHO: f64 = 100.0;
    /// Maximum number of halvings of the command in the sampled-data step before the
    /// filter falls back to zero velocity. 2^-60 is far below any useful step.
    pub const MAX_HALVINGS: u32 = 60;
    /// Rounding margin on V (V is in [0, 1]): the level must satisfy `c ≤ c* − margin`, so
    /// that rounding in the evaluation of V (a few ulps) cannot carry a certified point
    /// into an unsafe square. See the theorem in `docs/FILTERS.md`.
    pub const MARGIN: f64 = 1e-9;
    /// How far below the certified level `c*` the automatic barrier level sits
    /// ([`super::Level::Auto`]).
    pub const AUTO_LEVEL_GAP: f64 = 1e-6;
}

impl Default for FilterSettings {
    fn default() -> Self {
        FilterSettings {
            k_alpha: defaults::K_ALPHA,
            alpha: defaults::ALPHA,
            dt: defaults::DT,
            u_max: defaults::U_MAX,
            speed: defaults::SPEED,
            level: defaults::LEVEL,
            rho: defaults::RHO,
            max_halvings: defaults::MAX_HALVINGS,
            margin: defaults::MARGIN,
        }
    }
}

impl FilterSettings {
    /// A builder starting from the defaults in [`defaults`].
    pub fn builder() -> FilterSettingsBuilder {
        FilterSettings::default().to_builder()
    }

    /// A builder starting from these settings (to change one value and validate again).
    pub fn to_builder(self) -> FilterSettingsBuilder {
        FilterSettingsBuilder { s: self }
    }
    /// `kα > 0`.
    pub fn k_alpha(&self) -> f64 {
        self.k_alpha
    }
    /// `α > 0`.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
    /// `Δt > 0`.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// `u_max > 0`.
    pub fn u_max(&self) -> f64 {
        self.u_max
    }
    /// The speed bound `|ũ| ≤ speed` (> 0, may be ∞: no bound).
    pub fn speed(&self) -> f64 {
        self.speed
    }
    /// Barrier level `c`.
    pub fn level(&self) -> f64 {
        self.level
    }
    /// Slack weight `ρ > 0`.
    pub fn rho(&self) -> f64 {
        self.rho
    }
    /// Maximum halvings in the sampled-data step.
    pub fn max_halvings(&self) -> u32 {
        self.max_halvings
    }
    /// Rounding margin.
    pub fn margin(&self) -> f64 {
        self.margin
    }
}

/// Builder of [`FilterSettings`]; [`FilterSettingsBuilder::build`] validates.
#[derive(Debug, Clone, Copy)]
pub struct FilterSettingsBuilder {
    s: FilterSettings,
}

impl FilterSettingsBuilder {
    /// Gain `kα` of the decrease condition (finite, > 0).
    pub fn k_alpha(mut self, v: f64) -> Self {
        self.s.k_alpha = v;
        self
    }
    /// Gain `α` of the barrier condition (finite, > 0).
    pub fn alpha(mut self, v: f64) -> Self {
        self.s.alpha = v;
        self
    }
    /// Control period `Δt` (finite, > 0).
    pub fn dt(mut self, v: f64) -> Self {
        self.s.dt = v;
        self
    }
    /// Velocity bound `u_max` (finite, > 0).
    pub fn u_max(mut self, v: f64) -> Self {
        self.s.u_max = v;
        self
    }
    /// Speed bound `|ũ| ≤ speed` of every filter's command (> 0; ∞ for none).
    pub fn speed(mut self, v: f64) -> Self {
        self.s.speed = v;
        self
    }
    /// Barrier level `c` (finite; checked against the field's `c*` when a filter is built).
    pub fn level(mut self, v: f64) -> Self {
        self.s.level = v;
        self
    }
    /// Slack weight `ρ` (finite, > 0).
    pub fn rho(mut self, v: f64) -> Self {
        self.s.rho = v;
        self
    }
    /// Maximum number of halvings in the sampled-data step (1..=1000).
    pub fn max_halvings(mut self, v: u32) -> Self {
        self.s.max_halvings = v;
        self
    }
    /// Rounding margin (finite, in [1e-15, 1e-3]).
    pub fn margin(mut self, v: f64) -> Self {
        self.s.margin = v;
        self
    }

    /// Validate and return the settings.
    pub fn build(self) -> Result<FilterSettings, FilterError> {
        let s = self.s;
        positive("k_alpha", s.k_alpha)?;
        positive("alpha", s.alpha)?;
        positive("dt", s.dt)?;
        positive("u_max", s.u_max)?;
        positive("rho", s.rho)?;
        if s.speed.is_nan() || s.speed <= 0.0 {
            return Err(FilterError::InvalidSetting {
                name: "speed",
                value: s.speed,
                requirement: "a number > 0 (m/s; infinite for no bound)",
            });
        }
        if !s.level.is_finite() {
            return Err(FilterError::InvalidSetting {
                name: "level",
                value: s.level,
                requirement: "a finite number below the field's certified level c*",
            });
        }
        if !(1..=1000).contains(&s.max_halvings) {
            return Err(FilterError::InvalidSetting {
                name: "max_halvings",
                value: f64::from(s.max_halvings),
                requirement: "an integer in 1..=1000",
            });
        }
        if !(s.margin.is_finite() && (1e-15..=1e-3).contains(&s.margin)) {
            return Err(FilterError::InvalidSetting {
                name: "margin",
                value: s.margin,
                requirement: "a finite number in [1e-15, 1e-3]",
            });
        }
        Ok(s)
    }
}

fn positive(name: &'static str, value: f64) -> Result<(), FilterError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(FilterError::InvalidSetting {
            name,
            value,
            requirement: "a finite number > 0",
        })
    }
}

/// As files write it: every value by name, the speed bound `"inf"` when there is none (JSON
/// has no infinity). Reading validates as [`FilterSettingsBuilder::build`] does (keys left
/// out keep their [`defaults`]), so a deserialised `FilterSettings` is as valid as a built one.
impl serde::Serialize for FilterSettings {
    fn serialize<S: serde::Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct as _;
        let mut st = ser.serialize_struct("FilterSettings", 9)?;
        st.serialize_field("alpha", &self.alpha)?;
        st.serialize_field("dt", &self.dt)?;
        st.serialize_field("k_alpha", &self.k_alpha)?;
        st.serialize_field("level", &self.level)?;
        st.serialize_field("margin", &self.margin)?;
        st.serialize_field("max_halvings", &self.max_halvings)?;
        st.serialize_field("rho", &self.rho)?;
        if self.speed == f64::INFINITY {
            st.serialize_field("speed", "inf")?;
        } else {
            st.serialize_field("speed", &self.speed)?;
        }
        st.serialize_field("u_max", &self.u_max)?;
        st.end()
    }
}

impl<'de> serde::Deserialize<'de> for FilterSettings {
    fn deserialize<D: serde::Deserializer<'de>>(de: D) -> Result<Self, D::Error> {
        #[derive(serde::Deserialize)]
        #[serde(untagged)]
        enum Speed {
            Number(f64),
            Text(String),
        }
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Raw {
            alpha: Option<f64>,
            dt: Option<f64>,
            k_alpha: Option<f64>,
            level: Option<f64>,
            margin: Option<f64>,
            max_halvings: Option<u32>,
            rho: Option<f64>,
            speed: Option<Speed>,
            u_max: Option<f64>,
        }
        let r = Raw::deserialize(de)?;
        let mut b = FilterSettings::builder();
        let set =
            |b: FilterSettingsBuilder,
             v: Option<f64>,
             f: fn(FilterSettingsBuilder, f64) -> FilterSettingsBuilder| match v {
                Some(x) => f(b, x),
                None => b,
            };
        b = set(b, r.alpha, FilterSettingsBuilder::alpha);
        b = set(b, r.dt, FilterSettingsBuilder::dt);
        b = set(b, r.k_alpha, FilterSettingsBuilder::k_alpha);
        b = set(b, r.level, FilterSettingsBuilder::level);
        b = set(b, r.margin, FilterSettingsBuilder::margin);
        b = set(b, r.rho, FilterSettingsBuilder::rho);
        b = set(b, r.u_max, FilterSettingsBuilder::u_max);
        if let Some(h) = r.max_halvings {
            b = b.max_halvings(h);
        }
        match r.speed {
            None => {}
            Some(Speed::Number(x)) => b = b.speed(x),
            Some(Speed::Text(t)) if t == "inf" => b = b.speed(f64::INFINITY),
            Some(Speed::Text(t)) => {
                return Err(serde::de::Error::custom(format!(
                    "speed `{t}` is neither a number nor \"inf\""
                )));
            }
        }
        b.build().map_err(serde::de::Error::custom)
    }
}

/// Any valid settings, for property suites: each value over the range the filters are
/// meant for (gains and periods over several decades, the speed bound finite or none, the
/// level in (0, 1)), built and so validated.
impl proptest::arbitrary::Arbitrary for FilterSettings {
    type Parameters = ();
    type Strategy = proptest::strategy::BoxedStrategy<FilterSettings>;

    fn arbitrary_with(_: ()) -> Self::Strategy {
        use proptest::prelude::*;
        let decades = |lo: f64, hi: f64| (lo.log10()..hi.log10()).prop_map(|e| 10f64.powf(e));
        (
            (decades(0.1, 10.0), decades(0.1, 10.0), decades(1e-3, 0.2)),
            (
                decades(0.01, 2.0),
                prop_oneof![Just(f64::INFINITY), decades(0.01, 2.0)],
            ),
            (
                0.05..0.95f64,
                decades(1.0, 1e4),
                1u32..=60,
                decades(1e-12, 1e-6),
            ),
        )
            .prop_map(
                |((k_alpha, alpha, dt), (u_max, speed), (level, rho, h, margin))| {
                    FilterSettings::builder()
                        .k_alpha(k_alpha)
                        .alpha(alpha)
                        .dt(dt)
                        .u_max(u_max)
                        .speed(speed)
                        .level(level)
                        .rho(rho)
                        .max_halvings(h)
                        .margin(margin)
                        .build()
                        .expect("every value is drawn inside its valid range")
                },
            )
            .boxed()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        /// Written and read back, any valid settings are themselves bit for bit, the
        /// speed bound `∞` included.
        #[test]
        fn settings_round_trip_through_json(s in proptest::arbitrary::any::<FilterSettings>()) {
            let text = serde_json::to_string(&s).unwrap();
            let back: FilterSettings = serde_json::from_str(&text).unwrap();
            proptest::prop_assert_eq!(back, s, "{}", text);
        }
    }

    #[test]
    fn reading_settings_validates_them_and_names_the_key() {
        let s: FilterSettings = serde_json::from_str(r#"{"dt": 0.01, "speed": "inf"}"#).unwrap();
        assert_eq!(
            (s.dt(), s.speed(), s.u_max()),
            (0.01, f64::INFINITY, defaults::U_MAX)
        );
        let e = serde_json::from_str::<FilterSettings>(r#"{"dt": -1}"#).unwrap_err();
        assert!(e.to_string().contains("dt"), "{e}");
        let e = serde_json::from_str::<FilterSettings>(r#"{"speed": "fast"}"#).unwrap_err();
        assert!(e.to_string().contains("fast"), "{e}");
        let e = serde_json::from_str::<FilterSettings>(r#"{"gain": 1}"#).unwrap_err();
        assert!(e.to_string().contains("gain"), "{e}");
    }

    #[test]
    fn defaults_are_valid() {
        assert_eq!(
            FilterSettings::builder().build(),
            Ok(FilterSettings::default())
        );
    }

    #[test]
    fn rejects_bad_values_naming_the_setting() {
        for (b, name) in [
            (FilterSettings::builder().k_alpha(0.0), "k_alpha"),
            (FilterSettings::builder().alpha(f64::NAN), "alpha"),
            (FilterSettings::builder().dt(-1.0), "dt"),
            (FilterSettings::builder().u_max(f64::INFINITY), "u_max"),
            (FilterSettings::builder().rho(0.0), "rho"),
            (FilterSettings::builder().speed(0.0), "speed"),
            (FilterSettings::builder().speed(f64::NAN), "speed"),
            (FilterSettings::builder().level(f64::NAN), "level"),
            (FilterSettings::builder().max_halvings(0), "max_halvings"),
            (FilterSettings::builder().margin(0.0), "margin"),
        ] {
            match b.build() {
                Err(FilterError::InvalidSetting { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{name}: expected InvalidSetting, got {other:?}"),
            }
        }
    }
}
