//! The robot as built: the nominal description plus its `[plant]` deviations, in the form the
//! plant's physics uses. Only the simulator builds one; everything else sees the nominal robot.

use crate::robot::{Friction, Geometry, RobotDescription, Spring};

/// The parameters the plant integrates: per leg where each part has its own error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AsBuilt {
    /// Geometry with the link length errors (all legs alike).
    pub geometry: Geometry,
    /// Torque (and back-EMF) constant per actuator at its joint, n·K_T, N·m/A.
    pub torque_constant: [f64; 3],
    /// Coil resistance per actuator, Ω.
    pub resistance: [f64; 3],
    /// Each leg's spring: its rate, and a free length shortened by the preload.
    pub springs: [Spring; 3],
    /// Each joint's stops, `[lower, upper]`, rad: the nominal stroke shifted by the encoder zero
    /// error (the link sits that much higher on its hub).
    pub stops: [[f64; 2]; 3],
    /// Joint friction.
    pub friction: Friction,
}

impl AsBuilt {
    /// `robot` with its `[plant]` deviations applied.
    pub fn new(robot: &RobotDescription) -> Self {
        let p = &robot.plant;
        let a = &robot.actuator;
        let mut geometry = robot.geometry;
        geometry.l1 += p.l1;
        geometry.l2 += p.l2;
        Self {
            geometry,
            // At the joint: n·K_T (also the joint's back-EMF per rad/s through the gear).
            torque_constant: p
                .torque_constant
                .map(|e| a.joint_torque_constant() * (1.0 + e)),
            resistance: p.resistance.map(|e| a.resistance * (1.0 + e)),
            springs: [0, 1, 2].map(|i| {
                robot.spring.with_rate_and_preload(
                    robot.spring.stiffness * (1.0 + p.spring_rate[i]),
                    p.spring_preload[i],
                )
            }),
            stops: p
                .encoder_zero
                .map(|z| robot.geometry.joint_range.map(|t| t + z)),
            friction: p.friction,
        }
    }
}
