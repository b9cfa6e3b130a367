//! Trajectory files (`hclbf-trajectory/1`): what `hclbf simulate` writes and `hclbf replay`
//! reads. A robot's recording needs only `dt` (or uniformly spaced `t`) and per step `t`
//! and `p`; everything else is optional. A robot episode (the robosuite recorder, see
//! `docs/ROBOSUITE.md`) adds per step the target sent, the held height, the phase and the
//! goal, and per file the scenario path, the period and the recorder's setup.

use serde::{Deserialize, Serialize};

/// The format tag written into every file.
pub const TRAJECTORY_FORMAT: &str = "hclbf-trajectory/1";

/// One sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryStep {
    /// Time (s).
    pub t: f64,
    /// Position (world x, y).
    pub p: [f64; 2],
    /// Nominal velocity, if recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_nominal: Option<[f64; 2]>,
    /// Applied velocity, if recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u: Option<[f64; 2]>,
    /// V(p) as the recorder saw it, if recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v: Option<f64>,
    /// Whether the filter intervened, if recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intervened: Option<bool>,
    /// Filter status, if recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub status: Option<String>,
    /// Robot episodes: the absolute position target sent (`p + u dt`, workspace x, y).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<[f64; 2]>,
    /// Robot episodes: the measured height of the end effector (m, world).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z: Option<f64>,
    /// Robot episodes: the index of the phase's field the step was filtered in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<usize>,
    /// Robot episodes: the current goal index.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<usize>,
    /// Robot episodes: the velocity the policy was given (the measured motion
    /// `(p_k − p_{k−1}) / dt`); absent, the loop's previous command.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_policy: Option<[f64; 2]>,
    /// Robot episodes: halvings of the sampled-data step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub halvings: Option<u32>,
    /// Robot episodes on the reference loop (docs/FILTERS.md, "The robot", R1): the
    /// reference the filter ran on at this step (`q₀` the start, `qₖ₊₁` the successor the
    /// filter checked at step k, which is also `target_k`), while `p` is the measured
    /// position. Absent: the filter ran on `p`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q: Option<[f64; 2]>,
    /// Robot episodes: the largest distance (m, workspace units) between the measured
    /// position and the reference path (`qₖ` to `qₖ₊₁` at uniform speed) over the physics
    /// sub-steps of `[t_k, t_{k+1}]`, both ends included: what the arm did between two
    /// samples (momentum overshoot included), checked against the robot model's `tracking`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deviation: Option<f64>,
}

impl TrajectoryStep {
    /// A sample with only time and position.
    pub fn at(t: f64, p: [f64; 2]) -> TrajectoryStep {
        TrajectoryStep {
            t,
            p,
            u_nominal: None,
            u: None,
            v: None,
            intervened: None,
            status: None,
            target: None,
            z: None,
            phase: None,
            goal: None,
            v_policy: None,
            halvings: None,
            q: None,
            deviation: None,
        }
    }
}

/// A trajectory file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryFile {
    /// Must be [`TRAJECTORY_FORMAT`].
    pub format: String,
    /// Scenario name.
    pub scenario: String,
    /// FNV-1a 64-bit hash of the scenario file's text, hex.
    #[serde(default)]
    pub scenario_hash: Option<String>,
    /// Path of the scenario file, as the recorder named it (for the record).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario_path: Option<String>,
    /// Control period (s), if recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// The recorder's setup (tool, versions, robot, map, seed, start), free-form.
    #[serde(default, skip_serializing_if = "serde_json::Value::is_null")]
    pub recorder: serde_json::Value,
    /// The filter the run was made with (`hclbf replay` recomputes the filter from it; keys
    /// left out keep the scenario's values).
    #[serde(default)]
    pub filter: Option<super::FilterRecord>,
    /// The policy the run was made with (`hclbf replay` recomputes the loop's nominal from
    /// it; keys left out keep the scenario's values).
    #[serde(default)]
    pub policy: Option<super::PolicyRecord>,
    /// The robot model the run was made with; absent in files written before robot models
    /// existed, which replay with `RobotModel::IDEAL_POINT` (the loop they were made with).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<crate::scenario::RobotModel>,
    /// The samples; the last one is the final position.
    pub steps: Vec<TrajectoryStep>,
    /// Summary as the writer saw it (for the record).
    #[serde(default)]
    pub summary: serde_json::Value,
}

/// Why a trajectory file is unusable.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The JSON is malformed or misses a required key.
    #[error(
        "{path}: not a trajectory file ({message}); it needs `format`, `scenario` and `steps` with `t` and `p`"
    )]
    Parse {
        /// The file.
        path: String,
        /// serde's message with line and column.
        message: String,
    },
    /// The format tag is not one this version reads.
    #[error("{path}: format `{found}` is not `{TRAJECTORY_FORMAT}`")]
    Format {
        /// The file.
        path: String,
        /// The tag found.
        found: String,
    },
    /// A sample is unusable.
    #[error("{path}: step {step}: {message}")]
    Step {
        /// The file.
        path: String,
        /// Index of the step.
        step: usize,
        /// What is wrong.
        message: String,
    },
}

/// Reads and validates a trajectory file: at least two samples, finite, strictly increasing
/// times. At most [`super::MAX_TRAJECTORY_BYTES`] are read.
pub fn read_trajectory(path: &std::path::Path) -> Result<TrajectoryFile, TrajectoryError> {
    let name = path.display().to_string();
    let text = super::read_text_limited(path, super::MAX_TRAJECTORY_BYTES, "trajectory").map_err(
        |source| TrajectoryError::Io {
            path: name.clone(),
            source,
        },
    )?;
    parse_trajectory(&text, &name)
}

/// Every `*.json` file of `dir`, sorted by name, each parsed or with the reason it is
/// unusable (a corrupted episode is reported, not skipped silently). An unreadable folder is
/// an error.
#[allow(clippy::type_complexity)]
pub fn read_trajectory_dir(
    dir: &std::path::Path,
) -> Result<Vec<(String, Result<TrajectoryFile, String>)>, TrajectoryError> {
    let io = |source| TrajectoryError::Io {
        path: dir.display().to_string(),
        source,
    };
    let mut paths = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io)? {
        let p = e.map_err(io)?.path();
        if p.extension().is_some_and(|x| x == "json") {
            paths.push(p);
        }
    }
    paths.sort();
    Ok(paths
        .into_iter()
        .map(|p| {
            let r = read_trajectory(&p).map_err(|e| e.to_string());
            (p.display().to_string(), r)
        })
        .collect())
}

/// Parses and validates trajectory JSON; `name` is used in messages.
pub fn parse_trajectory(text: &str, name: &str) -> Result<TrajectoryFile, TrajectoryError> {
    let file: TrajectoryFile = serde_json::from_str(text).map_err(|e| TrajectoryError::Parse {
        path: name.to_owned(),
        message: e.to_string(),
    })?;
    if file.format != TRAJECTORY_FORMAT {
        return Err(TrajectoryError::Format {
            path: name.to_owned(),
            found: file.format,
        });
    }
    let bad = |step: usize, message: String| TrajectoryError::Step {
        path: name.to_owned(),
        step,
        message,
    };
    if file.steps.len() < 2 {
        return Err(bad(0, "a trajectory needs at least two samples".into()));
    }
    if let Some(dt) = file.dt
        && !(dt.is_finite() && dt > 0.0)
    {
        return Err(bad(0, format!("dt = {dt} is not a positive period")));
    }
    for (k, s) in file.steps.iter().enumerate() {
        if !(s.t.is_finite() && s.p[0].is_finite() && s.p[1].is_finite()) {
            return Err(bad(
                k,
                format!("t = {}, p = ({}, {}) is not finite", s.t, s.p[0], s.p[1]),
            ));
        }
        let optional = [
            ("u_nominal", s.u_nominal),
            ("u", s.u),
            ("target", s.target),
            ("v_policy", s.v_policy),
            ("q", s.q),
        ];
        for (key, value) in optional {
            if let Some(v) = value
                && !(v[0].is_finite() && v[1].is_finite())
            {
                return Err(bad(
                    k,
                    format!("{key} = ({}, {}) is not finite", v[0], v[1]),
                ));
            }
        }
        for (key, value) in [("v", s.v), ("z", s.z)] {
            if let Some(v) = value
                && !v.is_finite()
            {
                return Err(bad(k, format!("{key} = {v} is not finite")));
            }
        }
        if let Some(d) = s.deviation
            && !(d.is_finite() && d >= 0.0)
        {
            return Err(bad(
                k,
                format!("deviation = {d} is not a finite distance >= 0"),
            ));
        }
        if k > 0 && s.t <= file.steps[k - 1].t {
            return Err(bad(
                k,
                format!(
                    "time {} does not increase (previous {})",
                    s.t,
                    file.steps[k - 1].t
                ),
            ));
        }
    }
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corrupted_files_are_named_errors() {
        let e =
            parse_trajectory("{\"format\": \"hclbf-trajectory/1\", \"scen", "t.json").unwrap_err();
        assert!(matches!(e, TrajectoryError::Parse { .. }), "{e}");
        let ok = r#"{"format":"hclbf-trajectory/1","scenario":"s","steps":[{"t":0,"p":[0,0]},{"t":0.1,"p":[0,1]}]}"#;
        assert!(parse_trajectory(ok, "t").is_ok());
        let back = ok.replace("\"t\":0.1", "\"t\":0");
        assert!(matches!(
            parse_trajectory(&back, "t"),
            Err(TrajectoryError::Step { step: 1, .. })
        ));
        let fmt = ok.replace("trajectory/1", "trajectory/9");
        assert!(matches!(
            parse_trajectory(&fmt, "t"),
            Err(TrajectoryError::Format { .. })
        ));
    }

    #[test]
    fn hash_is_stable() {
        assert_eq!(crate::scenario::text_hash(""), "cbf29ce484222325");
        assert_ne!(
            crate::scenario::text_hash("a"),
            crate::scenario::text_hash("b")
        );
    }
}
