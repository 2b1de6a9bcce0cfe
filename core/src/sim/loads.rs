//! Joint torques from gravity and the leg springs: the loads the actuators hold against.
//!
//! Both are conservative, so each load is the gradient of a potential with respect to θ1. The
//! simulator integrates them and the static torque model (VCA paper eqs. 4-10) balances them, so
//! they live in one place.

use nalgebra::Vector3;

use crate::kinematics::{DeltaKinematics, KinematicsError, Pose};
use crate::robot::RobotDescription;

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.806_65;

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

/// One leg's spring, in the leg plane: where its ends are and what it does at angle θ1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringState {
    /// Extension beyond the free length, m (0 when slack).
    pub extension: f64,
    /// Tension, N (0 when slack: a tension spring cannot push).
    pub force: f64,
    /// Torque about the actuator axis that the actuator must supply to hold against it, N·m.
    pub torque: f64,
}

/// The spring of one leg at upper-link angle `theta1` (VCA paper eqs. 5-7: force k·Δx along the
/// unit vector f1 from the link mount r to the base mount s1, torque (r × F)·k̂).
pub fn spring(robot: &RobotDescription, theta1: f64) -> SpringState {
    let (sin, cos) = theta1.sin_cos();
    spring_at(robot, sin, cos)
}

/// [`spring`] for a known sin θ1 and cos θ1 (the simulator has them already).
pub fn spring_at(robot: &RobotDescription, sin: f64, cos: f64) -> SpringState {
    let s = &robot.spring;
    let span = [
        s.link_mount * cos - s.base_mount[0],
        s.link_mount * sin - s.base_mount[1],
    ];
    let length = (span[0] * span[0] + span[1] * span[1]).sqrt();
    let extension = length - s.rest_length;
    if extension <= 0.0 || length == 0.0 {
        return SpringState {
            extension: 0.0,
            force: 0.0,
            torque: 0.0,
        };
    }
    let force = s.stiffness * extension;
    // dV/dθ = k·Δx·∂|span|/∂θ, with ∂(link mount)/∂θ = r (−sin θ, cos θ).
    let torque = force * s.link_mount * (cos * span[1] - sin * span[0]) / length;
    SpringState {
        extension,
        force,
        torque,
    }
}
