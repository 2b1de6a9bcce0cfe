//! The VCA paper's Fig. 7: the torque a link needs, by the static model, against the torque the
//! actuator actually applies (its measured current times M), across the 15° stroke. The paper reports
//! both nearly linear in θ1 and in agreement.
//!
//! Here all three joints move together, so the platform rises straight up the axis, and at each θ1
//! the PID holds the pose until settled before the current is averaged.

use serde::Serialize;

use super::Rig;
use crate::kinematics::KinematicsError;
use crate::robot::RobotDescription;
use crate::supervisor::Command;

/// One point of the sweep, for leg 0 (the legs are symmetric here).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Point {
    /// θ1, rad.
    pub theta: f64,
    /// Torque the static model requires, N·m.
    pub required: f64,
    /// Torque applied: mean measured current × M, N·m.
    pub applied: f64,
    /// Of `required`: the spring's part, N·m.
    pub spring: f64,
    /// Of `required`: the links' part, N·m.
    pub link: f64,
    /// Of `required`: the platform load's part, N·m.
    pub load: f64,
}

/// How to sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Points across the stroke.
    pub points: usize,
    /// Time to settle at each, s.
    pub settle: f64,
    /// Time averaged at each, s.
    pub average: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            points: 15,
            settle: 1.0,
            average: 0.5,
        }
    }
}

/// The sweep's results.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fig7 {
    /// The points, by increasing θ1.
    pub points: Vec<Point>,
}

impl Fig7 {
    /// Least-squares line through (θ, applied): slope (N·m/rad), intercept (N·m) and R².
    pub fn applied_fit(&self) -> (f64, f64, f64) {
        let n = self.points.len() as f64;
        let (sx, sy) = self
            .points
            .iter()
            .fold((0.0, 0.0), |(sx, sy), p| (sx + p.theta, sy + p.applied));
        let (mx, my) = (sx / n, sy / n);
        let sxx: f64 = self.points.iter().map(|p| (p.theta - mx).powi(2)).sum();
        let sxy: f64 = self
            .points
            .iter()
            .map(|p| (p.theta - mx) * (p.applied - my))
            .sum();
        let syy: f64 = self.points.iter().map(|p| (p.applied - my).powi(2)).sum();
        let slope = sxy / sxx;
        let r2 = if syy > 0.0 {
            sxy * sxy / (sxx * syy)
        } else {
            1.0
        };
        (slope, my - slope * mx, r2)
    }
}

/// Runs the sweep on a fresh simulated `robot`.
pub fn run(robot: &RobotDescription, options: &Options) -> Result<Fig7, KinematicsError> {
    let mut rig = Rig::new(robot, 1000.0)?;
    let [lo, hi] = robot.geometry.joint_range;
    // Stay a little inside the stroke: at the very ends the stops, not the actuator, hold the leg.
    let margin = 0.02 * (hi - lo);
    let statics = crate::statics::StaticModel::new(robot);
    let count = options.points.max(2);
    let mut points = Vec::with_capacity(count);
    for k in 0..count {
        let theta = lo + margin + (hi - lo - 2.0 * margin) * k as f64 / (count - 1) as f64;
        let pose = rig.supervisor.kinematics().forward(&[theta; 3])?;
        rig.apply(Command::Target(pose.p))
            .map_err(|_| KinematicsError::OutsideJointRange {
                leg: 0,
                theta,
                min: lo,
                max: hi,
            })?;
        rig.run(options.settle);
        let mean = rig.mean_currents(options.average);
        let model = statics.at_pose(&pose)?;
        points.push(Point {
            theta,
            required: model[0].torque,
            applied: mean.measured[0] * robot.actuator.joint_torque_constant(),
            spring: model[0].spring,
            link: model[0].link,
            load: model[0].load,
        });
    }
    Ok(Fig7 { points })
}
