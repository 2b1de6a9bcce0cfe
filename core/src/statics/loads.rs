//! The loads the static model balances (VCA paper eqs. 4-8), from the nominal description: gravity
//! on the links and platform through the nominal kinematics, and each leg's spring with the nominal
//! rate and free length.
//!
//! The simulator's plant does not use these: it integrates the same kinds of load with the robot as
//! built (`[plant]` deviations in torque constant, springs, link lengths, stops; see
//! [`crate::sim::AsBuilt`]), so a held pose draws a current the model misjudges the way a real robot
//! makes it. Only the tension-spring formula ([`crate::sim::loads::spring_at`]) and the value of
//! gravity are common to both.

use nalgebra::Vector3;

use crate::kinematics::{DeltaKinematics, KinematicsError, Pose};
use crate::robot::{RobotDescription, Spring};
pub use crate::sim::loads::{GRAVITY, SpringState};

/// ∂V/∂θ of gravity: the torque each actuator needs to hold the pose against the weight of the
/// links and platform, N·m. The sum of [`arm_gravity_torques`] and [`platform_gravity_torques`].
pub fn gravity_torques(
    robot: &RobotDescription,
    kinematics: &DeltaKinematics,
    pose: &Pose,
) -> Result<Vector3<f64>, KinematicsError> {
    Ok(arm_gravity_torques(robot, kinematics, pose)
        + platform_gravity_torques(robot, kinematics, pose)?)
}

/// The weight of each leg's own links, N·m: the upper link at l1/2 and half of the lower link lumped
/// at the elbow (the other half rides on the platform). Both move with θ1 alone, so each acts on its
/// own joint through ∂M_i/∂θ_i.
pub fn arm_gravity_torques(
    robot: &RobotDescription,
    kinematics: &DeltaKinematics,
    pose: &Pose,
) -> Vector3<f64> {
    let weight = GRAVITY * Vector3::from(robot.geometry.mounting.gravity_direction());
    let arm_mass = 0.5 * robot.masses.upper_link + 0.5 * robot.masses.lower_link;
    let l1 = robot.geometry.l1;
    // The weight does work F·δp; holding against it needs the opposite torque.
    Vector3::from_fn(|i, _| {
        let rate = kinematics.legs()[i].elbow_rate(l1, pose.legs[i].theta1);
        -arm_mass * weight.dot(&rate)
    })
}

/// The weight carried by the platform (platform, payload, the platform halves of the lower links),
/// N·m, through τ = −Jᵀ m g (virtual work).
pub fn platform_gravity_torques(
    robot: &RobotDescription,
    kinematics: &DeltaKinematics,
    pose: &Pose,
) -> Result<Vector3<f64>, KinematicsError> {
    let weight = GRAVITY * Vector3::from(robot.geometry.mounting.gravity_direction());
    Ok(-kinematics.joint_torques(pose, &(robot.platform_mass() * weight))?)
}

/// Leg `j`'s spring as the model knows it, at upper-link angle `theta1` (VCA paper eqs. 5-7: force
/// k·Δx along the unit vector f1 from the link mount r to the base mount s1, torque (r × F)·k̂):
/// the nominal spring, or the rate and preload `[calibration]` measured for this leg.
pub fn spring(robot: &RobotDescription, j: usize, theta1: f64) -> SpringState {
    let (sin, cos) = theta1.sin_cos();
    spring_at(robot, j, sin, cos)
}

/// Leg `j`'s spring as the model knows it (see [`spring`]) for a known sin θ1 and cos θ1 (from the
/// elbow, [`crate::kinematics::LegFrame::sin_cos_at`], or the kernels of
/// [`crate::kinematics::trig`]), so the control cycle pays no trigonometry for it.
pub fn spring_at(robot: &RobotDescription, j: usize, sin: f64, cos: f64) -> SpringState {
    crate::sim::loads::spring_at(&model_spring(robot, j), sin, cos)
}

/// Leg `j`'s spring as the model knows it: the nominal one, or the rate and preload
/// `[calibration]` measured for this leg.
pub fn model_spring(robot: &RobotDescription, j: usize) -> Spring {
    match &robot.calibration {
        Some(c) => robot
            .spring
            .with_rate_and_preload(c.spring_rate[j], c.spring_preload[j]),
        None => robot.spring,
    }
}
