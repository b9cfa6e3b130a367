//! The `[robot]` section: the robot the certificate is about. A body of radius `radius`
//! around the tracked point (the end effector with what it holds), a speed bound that every
//! filter's command respects, and a bound on how far the arm strays from the commanded
//! reference (its tracking error, lag included). docs/FILTERS.md ("The robot") has the
//! theorem that carries the point loop's guarantee over to the body.

use serde::{Deserialize, Serialize};

use super::ScenarioError;

/// Defaults of `[robot]`, from the robosuite probes of docs/ROBOSUITE.md ("Tracking").
pub mod robot_defaults {
    /// Footprint radius (m): the tracked point alone. Give the half-width of what the robot
    /// holds (a 6 cm cube: 0.03, or its half-diagonal 0.0425 to cover any orientation).
    pub const RADIUS: f64 = 0.0;
    /// Speed bound (m/s): the speed the Panda episodes were recorded at (the goal policy's
    /// `f_max · α`), at which the probes measured the tracking bound below.
    pub const SPEED: f64 = 0.1;
    /// Tracking bound (m, scenario units): the largest distance between the Panda's end
    /// effector and its reference path (R2 of docs/FILTERS.md "The robot"), over every
    /// physics sub-step of the robosuite episodes recorded on the reference loop at this
    /// speed bound, was 0.0056 (2.8 mm on the table at half scale, kp = 2000; at a sharp
    /// turn of the command: docs/ROBOSUITE.md "Tracking on the reference loop"), above the
    /// 0.005 the earlier probes at constant speed suggested; with a third of margin, 0.0075.
    /// Below one 1 cm cell, it grows cell-aligned boxes by the same one ring of cells.
    pub const TRACKING: f64 = 0.0075;
}

/// The robot model of a scenario.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotModel {
    /// Radius (m) of the disc around the tracked point that must stay out of every keep-out
    /// region (and inside every keep-in region).
    pub radius: f64,
    /// Bound (m/s) on the Euclidean speed of every command.
    pub speed: f64,
    /// Bound (m) on the distance between the arm and the commanded reference at every
    /// instant (replay checks it against recorded episodes).
    pub tracking: f64,
}

impl Default for RobotModel {
    fn default() -> Self {
        RobotModel {
            radius: robot_defaults::RADIUS,
            speed: robot_defaults::SPEED,
            tracking: robot_defaults::TRACKING,
        }
    }
}

impl RobotModel {
    /// The ideal point: no body, no speed bound, exact tracking, and no escape from regions
    /// that appear. The loop every file recorded before robot models existed was made with;
    /// the replay of a file that records no robot model uses it (a scenario's `[robot]`
    /// cannot say it: its speed must be finite).
    pub const IDEAL_POINT: RobotModel = RobotModel {
        radius: 0.0,
        speed: f64::INFINITY,
        tracking: 0.0,
    };

    /// How far (m) the commanded reference must keep from every keep-out region: the body's
    /// radius plus the tracking bound. Compilation grows keep-out regions (and shrinks
    /// keep-in ones) by it, rounded outward to whole cells.
    pub fn clearance(&self) -> f64 {
        self.radius + self.tracking
    }

    /// One line for reports: the body, the speed bound and the tracking bound.
    pub fn describe(&self) -> String {
        format!(
            "footprint radius {} m, speed bound {} m/s, tracking bound {} m (keep-out regions grown by {} m)",
            self.radius,
            self.speed,
            self.tracking,
            self.clearance()
        )
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    radius: Option<f64>,
    speed: Option<f64>,
    tracking: Option<f64>,
}

/// Parses and validates `[robot]` (absent: [`RobotModel::default`]).
pub fn robot_model(table: Option<&toml::Table>, place: &str) -> Result<RobotModel, ScenarioError> {
    let raw: Option<RawRobot> = table
        .map(|t| {
            toml::Value::Table(t.clone())
                .try_into::<RawRobot>()
                .map_err(|e| ScenarioError::Toml {
                    place: place.to_owned(),
                    message: format!("in [robot]: {}", e.to_string().trim_end()),
                })
        })
        .transpose()?;
    let raw = raw.unwrap_or(RawRobot {
        radius: None,
        speed: None,
        tracking: None,
    });
    let m = RobotModel {
        radius: raw.radius.unwrap_or(robot_defaults::RADIUS),
        speed: raw.speed.unwrap_or(robot_defaults::SPEED),
        tracking: raw.tracking.unwrap_or(robot_defaults::TRACKING),
    };
    if m.speed.is_infinite() {
        return Err(ScenarioError::Invalid {
            place: place.to_owned(),
            key: "robot.speed".into(),
            message: format!(
                "= {} must be a finite speed > 0 (m/s): every filter's command is bounded by it",
                m.speed
            ),
        });
    }
    m.check(place)?;
    Ok(m)
}

impl RobotModel {
    /// Checks the ranges: radius and tracking finite and ≥ 0, speed > 0 (∞ only for
    /// [`RobotModel::IDEAL_POINT`]); `place` names the file in the error.
    pub fn check(&self, place: &str) -> Result<(), ScenarioError> {
        let bad = |key: &str, message: String| ScenarioError::Invalid {
            place: place.to_owned(),
            key: key.into(),
            message,
        };
        for (key, v) in [
            ("robot.radius", self.radius),
            ("robot.tracking", self.tracking),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(
                    key,
                    format!("= {v} must be a finite number of metres >= 0"),
                ));
            }
        }
        if self.speed.is_nan() || self.speed <= 0.0 {
            return Err(bad(
                "robot.speed",
                format!(
                    "= {} must be a finite speed > 0 (m/s): every filter's command is bounded by it",
                    self.speed
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<RobotModel, ScenarioError> {
        let t: toml::Table = text.parse().unwrap();
        robot_model(Some(&t), "s.toml")
    }

    #[test]
    fn defaults_keys_and_errors() {
        assert_eq!(robot_model(None, "s").unwrap(), RobotModel::default());
        let m = parse("radius = 0.03\nspeed = 0.2").unwrap();
        assert_eq!(
            (m.radius, m.speed, m.tracking),
            (0.03, 0.2, robot_defaults::TRACKING)
        );
        assert_eq!(m.clearance(), 0.03 + robot_defaults::TRACKING);
        for (text, key) in [
            ("speed = 0", "robot.speed"),
            ("speed = nan", "robot.speed"),
            ("speed = inf", "robot.speed"),
            ("radius = -0.1", "robot.radius"),
            ("tracking = nan", "robot.tracking"),
        ] {
            match parse(text) {
                Err(ScenarioError::Invalid { key: k, .. }) => assert_eq!(k, key, "{text}"),
                other => panic!("{text}: {other:?}"),
            }
        }
        assert!(matches!(
            parse("width = 1"),
            Err(ScenarioError::Toml { .. })
        ));
    }
}
