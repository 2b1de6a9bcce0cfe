//! Starting and stopping trajectories: the request, its ranges, and the check that the whole path
//! lies in the workspace before the setpoint sets off.

use nalgebra::Vector3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::command::{CommandError, check};
use super::{Motion, Supervisor};
use crate::limits::{self, Field};
use crate::motion::{Path, Trajectory};

/// Spacing of the points a path is checked at against the workspace, m.
const PATH_CHECK_STEP: f64 = 0.25e-3;

/// Start or stop a trajectory (`POST /api/trajectory`, `{"type": "trajectory"}`), tagged by `"kind"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrajectoryRequest {
    /// A horizontal circle (the VCA paper's Fig. 8: radius 4 mm).
    Circle {
        /// Centre, m; home when missing.
        #[serde(default)]
        center: Option<[f64; 3]>,
        /// Radius, m.
        radius: f64,
        /// Seconds per revolution.
        period: f64,
        /// How many revolutions; until `stop` when missing.
        #[serde(default)]
        revolutions: Option<f64>,
    },
    /// A straight line to a point.
    Line {
        /// The end, m.
        to: [f64; 3],
        /// Cruise speed, m/s; the speed limit when missing.
        #[serde(default)]
        speed: Option<f64>,
    },
    /// Straight lines through points in turn.
    Waypoints {
        /// The points, m.
        points: Vec<[f64; 3]>,
        /// Cruise speed, m/s; the speed limit when missing.
        #[serde(default)]
        speed: Option<f64>,
    },
    /// A straight line home.
    Home {
        /// Cruise speed, m/s.
        #[serde(default)]
        speed: Option<f64>,
    },
    /// Stop where the setpoint is.
    Stop,
}

fn position<'a>(name: &'static str, p: &'a [f64; 3]) -> impl Iterator<Item = Field> + 'a {
    p.iter().map(move |&v| limits::POSITION.field(name, v))
}

fn speed(s: Option<f64>) -> Option<Field> {
    s.map(|v| limits::PATH_SPEED.field("speed", v))
}

impl TrajectoryRequest {
    /// The numbers given, with their ranges (the workspace and the speed limit narrow them).
    pub fn numeric_fields(&self) -> Vec<Field> {
        match self {
            TrajectoryRequest::Circle {
                center,
                radius,
                period,
                revolutions,
            } => center
                .iter()
                .flat_map(|c| position("center", c))
                .chain([
                    limits::CIRCLE_RADIUS.field("radius", *radius),
                    limits::CIRCLE_PERIOD.field("period", *period),
                ])
                .chain(revolutions.map(|r| limits::CIRCLE_REVOLUTIONS.field("revolutions", r)))
                .collect(),
            TrajectoryRequest::Line { to, speed: s } => {
                position("to", to).chain(speed(*s)).collect()
            }
            TrajectoryRequest::Waypoints { points, speed: s } => {
                std::iter::once(limits::WAYPOINTS.field("points", points.len() as f64))
                    .chain(points.iter().flat_map(|p| position("points", p)))
                    .chain(speed(*s))
                    .collect()
            }
            TrajectoryRequest::Home { speed: s } => speed(*s).into_iter().collect(),
            TrajectoryRequest::Stop => Vec::new(),
        }
    }
}

impl Supervisor {
    pub(super) fn start_trajectory(
        &mut self,
        request: &TrajectoryRequest,
    ) -> Result<(), CommandError> {
        let max_speed = self.robot.motion.max_speed;
        let speed = |s: Option<f64>| {
            check(
                limits::PATH_SPEED
                    .at_most(max_speed)
                    .field("speed", s.unwrap_or(max_speed)),
            )
        };
        let path = match request {
            TrajectoryRequest::Stop => {
                self.stop_setpoint();
                return Ok(());
            }
            TrajectoryRequest::Circle {
                center,
                radius,
                period,
                revolutions,
            } => Path::Circle {
                centre: center.map_or(self.home, Vector3::from),
                radius: check(limits::CIRCLE_RADIUS.field("radius", *radius))?,
                period: check(limits::CIRCLE_PERIOD.field("period", *period))?,
                revolutions: revolutions
                    .map(|r| check(limits::CIRCLE_REVOLUTIONS.field("revolutions", r)))
                    .transpose()?,
            },
            TrajectoryRequest::Line { to, speed: s } => Path::Waypoints {
                points: vec![Vector3::from(*to)],
                speed: speed(*s)?,
            },
            TrajectoryRequest::Waypoints { points, speed: s } => {
                check(limits::WAYPOINTS.field("points", points.len() as f64))?;
                Path::Waypoints {
                    points: points.iter().copied().map(Vector3::from).collect(),
                    speed: speed(*s)?,
                }
            }
            TrajectoryRequest::Home { speed: s } => Path::Waypoints {
                points: vec![self.home],
                speed: speed(*s)?,
            },
        };
        // The whole path, including the approach from where the setpoint is, must be reachable.
        for p in path.samples(&self.shaper.position(), PATH_CHECK_STEP) {
            self.kinematics
                .inverse(&p)
                .map_err(CommandError::Unreachable)?;
        }
        self.motion = Motion::Path(Trajectory::new(path));
        Ok(())
    }
}
