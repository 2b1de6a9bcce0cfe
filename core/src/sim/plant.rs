//! The simulated robot's physics: three voice coil actuators driving the delta's legs.
//!
//! Per substep h (10 kHz or finer under a 1 kHz loop):
//!
//! - Coil: L di/dt = V − R i − K_e ω (force-feedback paper eq. 1, gear ratio 1 for a direct drive),
//!   integrated exactly over the step for constant V and ω, and clamped to the driver's current
//!   limit. V is the supply times the signed PWM duty.
//! - Mechanics: (I + Jᵀ m_p J) θ̈ = M·i − G(θ) − τ_spring(θ) − b ω + τ_stop, a lumped-mass model:
//!   rotor, upper link (about its end) and the half lower link at the elbow on each axis, the platform
//!   mass reflected through the Jacobian. Semi-implicit Euler, stable at the stiff end stops for
//!   h ≤ 1e-4 s. The velocity-product (J̇) terms are left out of this first plant.

use nalgebra::{Matrix3, Vector3};

use super::loads::{gravity_torques, spring};
use crate::kinematics::{DeltaKinematics, Pose};
use crate::robot::RobotDescription;

/// End-stop stiffness, N·m/rad: a few hundred times the spring's, so penetration stays well below
/// an encoder count's worth of angle at the forces the actuator can make.
const STOP_STIFFNESS: f64 = 50.0;
/// End-stop damping, N·m·s/rad: near critical for the stop stiffness and the joint inertia.
const STOP_DAMPING: f64 = 0.3;

/// The simulated robot's state.
#[derive(Debug, Clone)]
pub struct Plant {
    robot: RobotDescription,
    kinematics: DeltaKinematics,
    /// θ1 per leg, rad.
    pub theta: [f64; 3],
    /// dθ1/dt per leg, rad/s.
    pub omega: [f64; 3],
    /// Coil current per actuator, A.
    pub current: [f64; 3],
    /// Signed PWM duty being applied.
    pub pwm: [i16; 3],
    /// The last pose that assembled, used if a step lands somewhere that does not.
    pose: Pose,
}

impl Plant {
    /// The robot at rest on its lower end stops with the coils off, as it is at power-on.
    pub fn new(robot: &RobotDescription) -> Self {
        let kinematics = DeltaKinematics::new(&robot.geometry);
        let theta = [robot.geometry.joint_range[0]; 3];
        // A validated description has a home, so some pose always exists.
        let pose = kinematics
            .assemble(&theta)
            .or_else(|_| kinematics.home())
            .unwrap_or_else(|_| unreachable_pose());
        Self {
            robot: robot.clone(),
            kinematics,
            theta,
            omega: [0.0; 3],
            current: [0.0; 3],
            pwm: [0; 3],
            pose,
        }
    }

    /// The robot being simulated.
    pub fn robot(&self) -> &RobotDescription {
        &self.robot
    }

    /// The current pose (platform and every joint).
    pub fn pose(&self) -> &Pose {
        &self.pose
    }

    /// Advances the physics by `h` seconds under the present PWM.
    pub fn step(&mut self, h: f64) {
        let a = &self.robot.actuator;
        let e = &self.robot.electronics;
        let pwm_max = f64::from(e.pwm_max);
        let decay = (-a.resistance * h / a.inductance).exp();
        for i in 0..3 {
            let volts = e.supply_voltage * f64::from(self.pwm[i]) / pwm_max;
            let steady = (volts - a.torque_constant * self.omega[i]) / a.resistance;
            let current = steady + (self.current[i] - steady) * decay;
            self.current[i] = current.clamp(-e.current_clamp, e.current_clamp);
        }

        if let Ok(pose) = self.kinematics.assemble(&self.theta) {
            self.pose = pose;
        }
        let jacobian = self
            .kinematics
            .jacobian(&self.pose)
            .unwrap_or_else(|_| Matrix3::zeros());
        let gravity =
            gravity_torques(&self.robot, &self.kinematics, &self.pose).unwrap_or_default();

        let mut mass = self.robot.platform_mass() * jacobian.transpose() * jacobian;
        let m = &self.robot.masses;
        let l1 = self.robot.geometry.l1;
        let axis_inertia =
            a.rotor_inertia + m.upper_link * l1 * l1 / 3.0 + 0.5 * m.lower_link * l1 * l1;
        let [lo, hi] = self.robot.geometry.joint_range;
        let mut torque = Vector3::zeros();
        for i in 0..3 {
            mass[(i, i)] += axis_inertia;
            let (theta, omega) = (self.theta[i], self.omega[i]);
            let stop = if theta < lo {
                STOP_STIFFNESS * (lo - theta) - STOP_DAMPING * omega.min(0.0)
            } else if theta > hi {
                -STOP_STIFFNESS * (theta - hi) - STOP_DAMPING * omega.max(0.0)
            } else {
                0.0
            };
            torque[i] = a.torque_constant * self.current[i]
                - gravity[i]
                - spring(&self.robot, theta).torque
                - a.viscous_friction * omega
                + stop;
        }
        let accel = mass
            .cholesky()
            .map(|c| c.solve(&torque))
            .unwrap_or_default();
        for i in 0..3 {
            if accel[i].is_finite() {
                self.omega[i] += h * accel[i];
            }
            self.theta[i] += h * self.omega[i];
        }
    }
}

/// A placeholder pose for a description without one; validation makes this unreachable.
fn unreachable_pose() -> Pose {
    let zero = crate::kinematics::LegSolution {
        theta1: 0.0,
        theta2: 0.0,
        theta3: 0.0,
        base: Vector3::zeros(),
        elbow: Vector3::zeros(),
        platform: Vector3::zeros(),
    };
    Pose {
        p: Vector3::zeros(),
        legs: [zero; 3],
    }
}
