//! What the 3D view keeps of a robot description: its kinematics and its leg springs, made once
//! when the description arrives and shared by the scene and the forces drawn on it.

use delta_core::kinematics::DeltaKinematics;
use delta_core::robot::{RobotDescription, Spring};
use delta_core::statics::loads;

/// Tension the spring tint saturates at when the robot's own full-stroke tension is unusable, N.
const FALLBACK_SPRING_FULL_SCALE_N: f64 = 5.0;

/// What the view needs of a robot description: its kinematics and its leg springs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotModel {
    /// Kinematics of the robot's geometry.
    pub kin: DeltaKinematics,
    /// The leg spring (the same on every leg).
    pub spring: Spring,
    /// Spring tension drawn in the full tint: the model's tension at the top of the stroke, so
    /// the colour spans what this robot can actually reach, N.
    pub spring_full_scale_n: f64,
}

impl RobotModel {
    /// The model of `robot`.
    pub fn new(robot: &RobotDescription) -> Self {
        let top = (0..3)
            .map(|j| loads::spring(robot, j, robot.geometry.joint_range[1]).force)
            .fold(0.0, f64::max);
        let spring_full_scale_n = if top.is_finite() && top > 0.1 {
            top
        } else {
            FALLBACK_SPRING_FULL_SCALE_N
        };
        Self {
            kin: DeltaKinematics::new(&robot.geometry),
            spring: robot.spring,
            spring_full_scale_n,
        }
    }
}
