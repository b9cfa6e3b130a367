//! Scenario files: the workspace, the specification, and (for the closed loop) the filter,
//! the policy and the start points.
//!
//! A scenario is TOML. Parsing and validation are pure (no I/O): [`Scenario::from_toml`]
//! takes the text; [`crate::io::read_scenario`] reads a file. Every limit and default lives
//! in this module.

mod loop_config;
mod robot;

pub use loop_config::{
    FilterConfig, FilterKind, LearnedConfig, Level, MIN_LEVEL, PolicyConfig, PolicyKind,
    filter_config, is_fixed_level, loop_defaults, policy_config,
};
pub use robot::{RobotModel, robot_defaults, robot_model};

/// FNV-1a (64 bit) of `text`, as 16 hex digits: identifies the scenario a file was made with.
pub fn text_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.as_bytes() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

use serde::{Deserialize, Serialize};

/// The most cells a workspace may have. 2048² cells keep a solve under a few seconds and the
/// field's storage (a few f64 per cell) under a few hundred MB.
pub const MAX_CELLS: usize = 2048 * 2048;

/// The longest scenario `name`. The name becomes a folder (`reports/<name>/`) and a prefix
/// of counterexample file names, so it is checked before it is used as one: 1 to
/// [`MAX_NAME_CHARS`] ASCII letters, digits, `_`, `-` and `.`, the first a letter, a digit
/// or `_` (no separators, no `.`, `..` or hidden names).
pub const MAX_NAME_CHARS: usize = 64;

/// The most `[[start]]` points a scenario may have: `certify` runs every policy from each.
pub const MAX_STARTS: usize = 1000;

/// Whether `name` may name a scenario (see [`MAX_NAME_CHARS`]).
pub fn is_valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    name.len() <= MAX_NAME_CHARS
        && chars
            .next()
            .is_some_and(|c| c.is_ascii_alphanumeric() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
}

/// A number in a message: rounded to 12 significant digits (`0.3`, not
/// `0.30000000000000004`), as Rust writes it when that is short (`0.05`, `-0.3`, `30`), in
/// scientific notation when that is shorter (`1e-300`, not a 300-digit decimal).
pub fn short_number(x: f64) -> String {
    let x: f64 = if x.is_finite() {
        format!("{x:.11e}").parse().unwrap_or(x)
    } else {
        x
    };
    let plain = x.to_string();
    if plain.len() <= 12 {
        return plain;
    }
    let sci = format!("{x:e}");
    if sci.len() < plain.len() { sci } else { plain }
}

/// Default lookahead (seconds): a keep-out region is in the field this long before its
/// interval opens, so the filter can steer clear of it in time.
pub const DEFAULT_LOOKAHEAD: f64 = 1.0;

/// Relative tolerance for a workspace side to be a whole number of cells.
const CELL_FIT_TOLERANCE: f64 = 1e-9;

/// A validated scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    /// Scenario name (used for report folders).
    pub name: String,
    /// The workspace grid.
    pub workspace: Workspace,
    /// The specification.
    pub spec: Spec,
    /// Start points of the closed loop (may be empty).
    pub starts: Vec<[f64; 2]>,
    /// The `[filter]` section, validated (defaults where absent).
    pub filter: FilterConfig,
    /// The `[policy]` section, validated (defaults where absent).
    pub policy: PolicyConfig,
    /// The `[robot]` section: the robot the certificate is about (defaults where absent).
    pub robot: RobotModel,
    /// [`text_hash`] of the TOML text the scenario was read from: trajectory, counterexample
    /// and report files carry it, so that a file is never checked against another scenario.
    pub source_hash: String,
}

/// The workspace: a rectangle of world coordinates cut into square cells.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Workspace {
    /// Lower-left corner (x, y) in metres.
    pub origin: [f64; 2],
    /// Cell side in metres.
    pub cell: f64,
    /// Number of cells along x and y.
    pub cells: [usize; 2],
}

impl Workspace {
    /// Upper-right corner.
    pub fn upper(&self) -> [f64; 2] {
        [
            self.origin[0] + self.cell * self.cells[0] as f64,
            self.origin[1] + self.cell * self.cells[1] as f64,
        ]
    }
}

/// The specification section.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Spec {
    /// The STL formula as written.
    pub formula: String,
    /// Seconds a keep-out region is active before its interval opens.
    pub lookahead: f64,
}

/// Why a scenario is invalid. Every message names the key and the fix.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The TOML is malformed, a key is unknown or missing, or a value has the wrong type.
    #[error("{place}: {message}")]
    Toml {
        /// The file (and the TOML parser's line/column, inside the message).
        place: String,
        /// The TOML parser's message, naming the key.
        message: String,
    },
    /// A value is out of its range.
    #[error("{place}: `{key}` {message}")]
    Invalid {
        /// The file.
        place: String,
        /// The dotted key, e.g. `workspace.x`.
        key: String,
        /// What is wrong and how to fix it.
        message: String,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    workspace: RawWorkspace,
    spec: RawSpec,
    #[serde(default)]
    start: Vec<RawStart>,
    filter: Option<toml::Table>,
    policy: Option<toml::Table>,
    robot: Option<toml::Table>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorkspace {
    #[serde(deserialize_with = "exactly")]
    x: [f64; 2],
    #[serde(deserialize_with = "exactly")]
    y: [f64; 2],
    cell: Option<f64>,
    #[serde(default, deserialize_with = "exactly_some")]
    cells: Option<[usize; 2]>,
}

/// A TOML array of exactly `N` elements. The `toml` crate reads a fixed-size array from
/// the first `N` elements and drops the rest without a word, so `x = [-0.4, 0, 0.4]`
/// would silently be the range [-0.4, 0].
fn exactly<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    let v: Vec<T> = Vec::deserialize(d)?;
    let n = v.len();
    v.try_into().map_err(|_| {
        serde::de::Error::invalid_length(n, &format!("an array of {N} elements").as_str())
    })
}

/// [`exactly`] for an optional key.
fn exactly_some<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    exactly(d).map(Some)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    formula: String,
    lookahead: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStart {
    x: f64,
    y: f64,
}

impl Scenario {
    /// Parses and validates scenario TOML; `place` (usually the file name) prefixes messages.
    pub fn from_toml(text: &str, place: &str) -> Result<Scenario, ScenarioError> {
        let raw: RawScenario = toml::from_str(text).map_err(|e| ScenarioError::Toml {
            place: place.to_owned(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        let invalid = |key: &str, message: String| ScenarioError::Invalid {
            place: place.to_owned(),
            key: key.to_owned(),
            message,
        };
        if !is_valid_name(&raw.name) {
            let shown: String = raw.name.chars().take(MAX_NAME_CHARS).collect();
            let more = if raw.name.chars().count() > MAX_NAME_CHARS {
                "…"
            } else {
                ""
            };
            return Err(invalid(
                "name",
                format!(
                    "= \"{}{more}\": give 1 to {MAX_NAME_CHARS} letters, digits, `_`, `-` or `.`, \
                     starting with a letter, a digit or `_` (it names the report folder \
                     `reports/<name>/`, so no `/`, `.` or `..`)",
                    shown.escape_default()
                ),
            ));
        }
        let ws = &raw.workspace;
        for (key, r) in [("workspace.x", ws.x), ("workspace.y", ws.y)] {
            if !(r[0].is_finite() && r[1].is_finite()) || r[0] >= r[1] {
                return Err(invalid(
                    key,
                    format!(
                        "= [{}, {}] is empty or inverted; write [low, high] with low < high",
                        r[0], r[1]
                    ),
                ));
            }
            if !(r[1] - r[0]).is_finite() {
                return Err(invalid(
                    key,
                    format!(
                        "= [{:e}, {:e}] is wider than a float holds; give the workspace in metres",
                        r[0], r[1]
                    ),
                ));
            }
        }
        let (wx, wy) = (ws.x[1] - ws.x[0], ws.y[1] - ws.y[0]);
        let (cell, cells) = match (ws.cell, ws.cells) {
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "workspace.cell",
                    "and `workspace.cells` are both given; keep one".into(),
                ));
            }
            (None, None) => {
                return Err(invalid(
                    "workspace.cell",
                    "is missing; give the cell side in metres (`cell = 0.01`) or the cell counts (`cells = [80, 80]`)".into(),
                ));
            }
            (Some(c), None) => {
                if !(c.is_finite() && c > 0.0) {
                    return Err(invalid(
                        "workspace.cell",
                        format!("= {c} must be a positive number of metres"),
                    ));
                }
                let fit = |w: f64, key: &str| -> Result<usize, ScenarioError> {
                    let n = (w / c).round();
                    if n < 1.0 || ((n * c) - w).abs() > CELL_FIT_TOLERANCE * w {
                        return Err(invalid(
                            "workspace.cell",
                            format!(
                                "= {c} does not divide the {key} side {w} into whole cells; pick a divisor of {w} or give `cells`"
                            ),
                        ));
                    }
                    check_count(n, &invalid)
                };
                (c, [fit(wx, "x")?, fit(wy, "y")?])
            }
            (None, Some([nx, ny])) => {
                if nx == 0 || ny == 0 {
                    return Err(invalid(
                        "workspace.cells",
                        "has a zero count; give at least one cell per axis".into(),
                    ));
                }
                let (cx, cy) = (wx / nx as f64, wy / ny as f64);
                if (cx - cy).abs() > CELL_FIT_TOLERANCE * cx.max(cy) {
                    return Err(invalid(
                        "workspace.cells",
                        format!(
                            "= [{nx}, {ny}] gives cells of {cx} by {cy} m; cells are square, so make the counts proportional to the sides {wx} and {wy}"
                        ),
                    ));
                }
                check_count(nx as f64, &invalid)?;
                check_count(ny as f64, &invalid)?;
                (cx, [nx, ny])
            }
        };
        if cells[0].saturating_mul(cells[1]) > MAX_CELLS {
            return Err(invalid(
                "workspace",
                format!(
                    "has {} x {} = {} cells, more than the limit of {MAX_CELLS}; use a coarser `cell`",
                    cells[0],
                    cells[1],
                    cells[0] as u128 * cells[1] as u128
                ),
            ));
        }
        let lookahead = raw.spec.lookahead.unwrap_or(DEFAULT_LOOKAHEAD);
        if !(lookahead.is_finite() && lookahead >= 0.0) {
            return Err(invalid(
                "spec.lookahead",
                format!("= {lookahead} must be a non-negative number of seconds"),
            ));
        }
        if raw.spec.formula.trim().is_empty() {
            return Err(invalid(
                "spec.formula",
                "is empty; write the STL specification".into(),
            ));
        }
        if raw.start.len() > MAX_STARTS {
            return Err(invalid(
                "start",
                format!(
                    "has {} points, more than the limit of {MAX_STARTS} (each is a run per policy in `certify`); keep fewer and let `certify --cases N` draw random ones",
                    raw.start.len()
                ),
            ));
        }
        let mut starts = Vec::with_capacity(raw.start.len());
        for (k, s) in raw.start.iter().enumerate() {
            if !(s.x.is_finite() && s.y.is_finite()) {
                return Err(invalid(
                    &format!("start[{k}]"),
                    "has a non-finite coordinate".into(),
                ));
            }
            starts.push([s.x, s.y]);
        }
        let robot = robot_model(raw.robot.as_ref(), place)?;
        let mut filter = filter_config(raw.filter.as_ref(), place)?;
        // Every filter's command respects the robot's speed bound.
        filter.settings = filter
            .settings
            .to_builder()
            .speed(robot.speed)
            .build()
            .map_err(|e| invalid("robot.speed", format!("is invalid: {e}")))?;
        Ok(Scenario {
            name: raw.name,
            workspace: Workspace {
                origin: [ws.x[0], ws.y[0]],
                cell,
                cells,
            },
            spec: Spec {
                formula: raw.spec.formula,
                lookahead,
            },
            starts,
            filter,
            policy: policy_config(raw.policy.as_ref(), place)?,
            robot,
            source_hash: text_hash(text),
        })
    }
}

impl Scenario {
    /// The scenario with another robot model: its clearance for compilation and its speed
    /// bound in the filter settings. Replays use it to run a recorded file with the model it
    /// was recorded with.
    pub fn with_robot(mut self, robot: RobotModel, place: &str) -> Result<Scenario, ScenarioError> {
        robot.check(place)?;
        self.robot = robot;
        self.filter.settings = self
            .filter
            .settings
            .to_builder()
            .speed(robot.speed)
            .build()
            .map_err(|e| ScenarioError::Invalid {
                place: place.to_owned(),
                key: "robot.speed".into(),
                message: format!("is invalid: {e}"),
            })?;
        Ok(self)
    }
}

fn check_count(
    n: f64,
    invalid: &dyn Fn(&str, String) -> ScenarioError,
) -> Result<usize, ScenarioError> {
    if n > MAX_CELLS as f64 {
        return Err(invalid(
            "workspace.cell",
            format!(
                "gives {n} cells along one side, more than the limit of {MAX_CELLS} cells in all; use a coarser `cell`"
            ),
        ));
    }
    Ok(n as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TABLETOP: &str = r#"
name = "tabletop"
[workspace]
x = [-0.40, 0.40]
y = [-0.40, 0.40]
cell = 0.01
[spec]
formula = "F[0,30](x >= 0.20 & x <= 0.30 & y >= 0.20 & y <= 0.30)"
[[start]]
x = -0.3
y = -0.3
"#;

    #[test]
    fn parses_the_tabletop() {
        let s = Scenario::from_toml(TABLETOP, "t.toml").unwrap();
        assert_eq!(s.workspace.cells, [80, 80]);
        assert_eq!(s.workspace.origin, [-0.4, -0.4]);
        assert_eq!(s.spec.lookahead, DEFAULT_LOOKAHEAD);
        assert_eq!(s.starts, vec![[-0.3, -0.3]]);
    }

    fn err(text: &str) -> String {
        Scenario::from_toml(text, "s.toml").unwrap_err().to_string()
    }

    #[test]
    fn numbers_in_messages_are_short() {
        assert_eq!(short_number(1e-300), "1e-300");
        assert_eq!(short_number(0.1 + 0.2), "0.3");
        assert_eq!(short_number(-0.3), "-0.3");
        assert_eq!(short_number(30.0), "30");
        assert_eq!(short_number(5e-324), "5e-324");
        assert_eq!(short_number(1.5e300), "1.5e300");
        assert_eq!(short_number(f64::INFINITY), "inf");
    }

    #[test]
    fn names_are_file_names_of_a_documented_set() {
        for ok in [
            "tabletop",
            "a",
            "v1.2",
            "_x",
            "A-b_c.9",
            &"a".repeat(MAX_NAME_CHARS),
        ] {
            assert!(is_valid_name(ok), "{ok}");
        }
        let long = "a".repeat(MAX_NAME_CHARS + 1);
        for bad in [
            "", ".", "..", ".hidden", "-x", "a/b", "a\\b", "a b", "é", &long,
        ] {
            assert!(!is_valid_name(bad), "{bad}");
            let e = err(&TABLETOP.replace("\"tabletop\"", &format!("{bad:?}")));
            assert!(e.contains("`name`"), "{e}");
        }
    }

    #[test]
    fn unknown_and_missing_keys_are_named() {
        let e = err(&TABLETOP.replace("cell = 0.01", "cell = 0.01\ncolour = 3"));
        assert!(e.contains("colour"), "{e}");
        let e = err(&TABLETOP.replace("y = [-0.40, 0.40]\n", ""));
        assert!(e.contains("`y`") || e.contains("y"), "{e}");
        assert!(e.starts_with("s.toml"), "{e}");
    }

    #[test]
    fn ranges_and_cells_are_checked() {
        let e = err(&TABLETOP.replace("x = [-0.40, 0.40]", "x = [0.40, -0.40]"));
        assert!(e.contains("workspace.x") && e.contains("inverted"), "{e}");
        let e = err(&TABLETOP.replace("cell = 0.01", "cell = 0.03"));
        assert!(
            e.contains("workspace.cell") && e.contains("whole cells"),
            "{e}"
        );
        let e = err(&TABLETOP.replace("cell = 0.01", "cell = 0.00001"));
        assert!(e.contains("limit"), "{e}");
        let e = err(&TABLETOP.replace("cell = 0.01", "cells = [80, 40]"));
        assert!(e.contains("square"), "{e}");
        let s =
            Scenario::from_toml(&TABLETOP.replace("cell = 0.01", "cells = [40, 40]"), "s").unwrap();
        assert!((s.workspace.cell - 0.02).abs() < 1e-15);
        let e = err(&TABLETOP.replace("cell = 0.01", ""));
        assert!(e.contains("workspace.cell") && e.contains("missing"), "{e}");
        let e = err(&TABLETOP.replace("[spec]", "[spec]\nlookahead = -1"));
        assert!(e.contains("spec.lookahead"), "{e}");
    }

    #[test]
    fn filter_and_policy_sections() {
        let s = Scenario::from_toml(TABLETOP, "s").unwrap();
        assert_eq!(s.filter.kind, FilterKind::Barrier);
        assert_eq!(s.filter.level, Level::Auto);
        assert_eq!(s.filter.settings.dt(), loop_defaults::DT);
        assert_eq!(s.policy.kind, PolicyKind::Goal);
        let t = format!(
            "{TABLETOP}\n[filter]\nkind = \"clf-cbf\"\ndt = 0.02\nlevel = 0.5\n[policy]\nkind = \"random\"\nseed = 7\n"
        );
        let s = Scenario::from_toml(&t, "s").unwrap();
        assert_eq!(s.filter.kind, FilterKind::ClfCbf);
        assert_eq!(s.filter.level, Level::Fixed(0.5));
        assert_eq!(s.policy.seed, 7);
        let e = err(&format!("{TABLETOP}\n[filter]\nkind = \"magic\"\n"));
        assert!(e.contains("[filter]") && e.contains("magic"), "{e}");
        let e = err(&format!("{TABLETOP}\n[filter]\ndt = -1.0\n"));
        assert!(e.contains("dt"), "{e}");
        let e = err(&format!("{TABLETOP}\n[policy]\nstiffness = 1.0\n"));
        assert!(e.contains("stiffness"), "{e}");
        let e = err(&format!("{TABLETOP}\n[policy]\nadmittance = 0.0\n"));
        assert!(e.contains("policy.admittance"), "{e}");
    }

    #[test]
    fn learned_policy_section() {
        let s = Scenario::from_toml(&format!("{TABLETOP}\n[policy]\nkind = \"learned\"\n"), "s")
            .unwrap();
        assert_eq!(s.policy.kind, PolicyKind::Learned);
        let actor = s.policy.learned.actor.as_ref().expect("the shipped actor");
        assert_eq!(actor.source(), crate::policy::SHIPPED_ACTOR_PATH);
        // Without `admittance` the learned policy runs at its training α, the others at
        // the default.
        assert_eq!(s.policy.alpha(PolicyKind::Learned), actor.spec().alpha);
        assert_eq!(s.policy.alpha(PolicyKind::Goal), loop_defaults::ADMITTANCE);
        let s = Scenario::from_toml(
            &format!("{TABLETOP}\n[policy]\nkind = \"learned\"\nadmittance = 0.2\n"),
            "s",
        )
        .unwrap();
        assert_eq!(s.policy.alpha(PolicyKind::Learned), 0.2);
        assert_eq!(s.policy.alpha(PolicyKind::Random), 0.2);
        // A path is loaded by io::read_scenario, relative to the scenario file.
        let s = Scenario::from_toml(
            &format!("{TABLETOP}\n[policy]\nkind = \"learned\"\npath = \"a/b.onnx\"\n"),
            "s",
        )
        .unwrap();
        assert!(s.policy.learned.actor.is_none());
        assert_eq!(s.policy.onnx_spec().pos_scale, crate::policy::POS_SCALE);
        let e = err(&format!(
            "{TABLETOP}\n[policy]\nkind = \"learned\"\npath = \"a.pt\"\n"
        ));
        assert!(e.contains("policy.path") && e.contains(".onnx"), "{e}");
        let e = err(&format!("{TABLETOP}\n[policy]\nvel_scale = -1.0\n"));
        assert!(e.contains("policy.vel_scale"), "{e}");
    }
}
