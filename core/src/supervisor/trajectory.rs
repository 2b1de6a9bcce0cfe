//! Starting and stopping trajectories: the request, its ranges, and the check that the whole path
//! lies in the workspace before the setpoint sets off. The check is in two parts: the path itself
//! ([`PathPlanner::plan`], which may take tens of milliseconds, so the server makes it off the
//! control loop) and the approach from where the setpoint is when the path starts (in the loop,
//! a few hundred points at most).

use nalgebra::Vector3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::command::{CommandError, check};
use super::{Motion, Supervisor};
use crate::kinematics::DeltaKinematics;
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

/// Makes trajectory requests ready to start: their numbers checked against the robot (the speed
/// limit) and every point of the path itself found reachable. Made by [`Supervisor::planner`], for
/// making that check off the control loop: a thousand waypoints across the workspace took 25-30 ms
/// of inverse kinematics (measured), twenty-five cycles at 1 kHz.
#[derive(Debug, Clone)]
pub struct PathPlanner {
    kinematics: DeltaKinematics,
    home: Vector3<f64>,
    max_speed: f64,
}

/// A trajectory request ready to start: all but its approach (from wherever the setpoint is when
/// it starts) checked. Made only by [`PathPlanner::plan`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedTrajectory(Planned);

#[derive(Debug, Clone, PartialEq)]
enum Planned {
    Stop,
    Path(Path),
}

impl PathPlanner {
    /// `request`, checked but for its approach.
    pub fn plan(&self, request: &TrajectoryRequest) -> Result<PlannedTrajectory, CommandError> {
        let max_speed = self.max_speed;
        let speed = |s: Option<f64>| {
            check(
                limits::PATH_SPEED
                    .at_most(max_speed)
                    .field("speed", s.unwrap_or(max_speed)),
            )
        };
        let path = match request {
            TrajectoryRequest::Stop => return Ok(PlannedTrajectory(Planned::Stop)),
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
        for p in path.samples(PATH_CHECK_STEP) {
            reachable(&self.kinematics, &p)?;
        }
        Ok(PlannedTrajectory(Planned::Path(path)))
    }
}

/// `Ok` when the platform can reach `p`.
fn reachable(kinematics: &DeltaKinematics, p: &Vector3<f64>) -> Result<(), CommandError> {
    kinematics
        .inverse(p)
        .map(|_| ())
        .map_err(CommandError::Unreachable)
}

impl Supervisor {
    /// A planner with this supervisor's kinematics, home and speed limit, to check trajectories
    /// before they are applied (the server's runs on a thread of its own, off the loop).
    pub fn planner(&self) -> PathPlanner {
        PathPlanner {
            kinematics: self.kinematics,
            home: self.home,
            max_speed: self.robot.motion.max_speed,
        }
    }

    /// Plans and starts `request` here: the whole check in the caller's time (a simulation's or a
    /// test's; the server plans off the loop and applies
    /// [`Command::PlannedTrajectory`](super::Command::PlannedTrajectory)).
    pub(super) fn start_trajectory(
        &mut self,
        request: &TrajectoryRequest,
    ) -> Result<(), CommandError> {
        let planned = self.planner().plan(request)?;
        self.start_planned(planned)
    }

    /// Starts a planned trajectory once its approach from where the setpoint is proves reachable
    /// (the straight line to the start: a few hundred points at most across the workspace).
    pub(super) fn start_planned(&mut self, planned: PlannedTrajectory) -> Result<(), CommandError> {
        let path = match planned.0 {
            Planned::Stop => {
                self.stop_setpoint();
                return Ok(());
            }
            Planned::Path(path) => path,
        };
        for p in path.approach_samples(&self.shaper.position(), PATH_CHECK_STEP) {
            reachable(&self.kinematics, &p)?;
        }
        self.motion = Motion::Path(Trajectory::new(path));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotDescription;
    use crate::sim::SimDriver;
    use crate::supervisor::Command;

    const DT: f64 = 1e-3;

    fn rig() -> (Supervisor, SimDriver) {
        let robot = RobotDescription::vca_delta();
        let supervisor = Supervisor::new(&robot).expect("supervisor");
        (supervisor, SimDriver::new(&robot))
    }

    fn circle() -> TrajectoryRequest {
        TrajectoryRequest::Circle {
            center: None,
            radius: 4e-3,
            period: 0.5,
            revolutions: Some(1.0),
        }
    }

    /// Planned off the loop or in it, a trajectory moves the robot the same, cycle for cycle.
    #[test]
    fn a_planned_trajectory_moves_as_the_request_does() {
        let (mut direct, mut direct_driver) = rig();
        let (mut planned, mut planned_driver) = rig();
        for _ in 0..300 {
            direct.cycle(&mut direct_driver, DT);
            planned.cycle(&mut planned_driver, DT);
        }
        direct
            .apply(Command::Trajectory(circle()), &mut direct_driver)
            .expect("circle");
        let plan = planned.planner().plan(&circle()).expect("planned");
        planned
            .apply(Command::PlannedTrajectory(plan), &mut planned_driver)
            .expect("planned circle");
        for _ in 0..400 {
            let (a, b) = (
                direct.cycle(&mut direct_driver, DT),
                planned.cycle(&mut planned_driver, DT),
            );
            assert_eq!(a.target, b.target);
            assert_eq!(a.ee, b.ee);
        }
    }

    /// The planner refuses a path that leaves the workspace, naming why, before the loop sees it;
    /// applied directly, the same request is refused the same way and changes nothing.
    #[test]
    fn the_planner_refuses_what_the_supervisor_refuses() {
        let (mut supervisor, mut driver) = rig();
        let home = supervisor.home();
        let far = [home.x + 0.2, home.y, home.z];
        let request = TrajectoryRequest::Waypoints {
            points: vec![[home.x, home.y, home.z], far],
            speed: None,
        };
        let planned = supervisor.planner().plan(&request);
        assert!(
            matches!(planned, Err(CommandError::Unreachable(_))),
            "{planned:?}"
        );
        let target = supervisor.target();
        let applied = supervisor.apply(Command::Trajectory(request), &mut driver);
        // `apply` plans through the same planner; what is its own is that a refusal leaves the
        // supervisor as it was.
        assert_eq!(
            planned.map(|_| ()).map_err(|e| e.to_string()),
            applied.map(|_| ()).map_err(|e| e.to_string())
        );
        assert_eq!(supervisor.target(), target);
        assert!(matches!(supervisor.motion, Motion::ToTarget));
        let fast = TrajectoryRequest::Line {
            to: [home.x, home.y, home.z],
            speed: Some(0.9),
        };
        assert!(matches!(
            supervisor.planner().plan(&fast),
            Err(CommandError::OutOfRange { field: "speed", .. })
        ));
    }
}
