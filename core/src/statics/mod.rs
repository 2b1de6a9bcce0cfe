//! The static torque model of the VCA paper (§2.5, eqs. 4-10): the torque each actuator must supply
//! to hold a pose against its links, its spring and the platform load, and the current i = τ/M that
//! takes. The current limit compares the measured current with this one; a user watching the traces
//! compares them too.
//!
//! The printed equations and what is implemented instead:
//!
//! - **Links, eq. 4.** τ_l = m1 g (l1/2) cos θ1 + m2 g (l1 cos θ1 + (l2 cos θ3 / 2) cos(θ1 + θ2)) treats the
//!   lower link as if it hung from the elbow alone, its centre of mass on a lever about the actuator axis.
//!   But the lower link's far end rests on the platform, which the other legs also carry. Implemented:
//!   the upper link at l1/2 and half of the lower link lumped at the elbow, each through ∂M_i/∂θ_i (for
//!   base-below mounting this is (m1/2 + m2/2) g l1 cos θ1); the other half of the lower link rides on
//!   the platform and enters with the load below.
//! - **Spring, eqs. 5-7.** F = k Δx f1 along the unit vector from the link mount r to the base mount s1,
//!   τ_s = (r × F)·k̂: implemented as printed, in the leg plane, with a slack (Δx ≤ 0) spring giving no
//!   force (the paper's is a tension spring).
//! - **Load, eq. 8.** F_m = m_e g / (3 sin(θ1 + θ2)) f2 and τ_m = (r × F_m)·k̂ split the platform weight
//!   equally between the legs, and take the spring mount r as the lever arm. The lower link pushes on
//!   the upper link at the elbow, not at the spring mount, and the split is equal only at the symmetric
//!   pose. Implemented: the platform load (platform, payload, half of each lower link) through the
//!   transposed Jacobian, τ_m = −Jᵀ m g, which is the exact static balance of the three legs at every
//!   pose (virtual work).
//! - **Sum and current, eqs. 9-10.** τ_eq = τ_l + τ_s + τ_m and i = τ_eq / M, as printed.
//!
//! The loads are computed from the nominal description ([`loads`]). The simulator integrates the
//! robot as built, nominal plus its `[plant]` deviations, so a held pose draws a current that differs
//! from this model's by what the deviations make (measured in `docs/MODELS.md`); with
//! [`crate::robot::PlantDeviations::none`] the two agree exactly.

pub mod loads;

use serde::{Deserialize, Serialize};

use crate::kinematics::{DeltaKinematics, KinematicsError, Pose};
use crate::robot::RobotDescription;
use loads::{arm_gravity_torques, platform_gravity_torques, spring_at};

/// The static torque of one joint, split by cause, N·m; and the current it takes, A.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointStatics {
    /// Upper link and the elbow half of the lower link (eq. 4, corrected).
    pub link: f64,
    /// The leg's spring (eqs. 5-7).
    pub spring: f64,
    /// The platform load through Jᵀ (eq. 8, corrected).
    pub load: f64,
    /// τ_eq = link + spring + load (eq. 9).
    pub torque: f64,
    /// i = τ_eq / M (eq. 10).
    pub current: f64,
}

/// The static model for one robot.
#[derive(Debug, Clone)]
pub struct StaticModel {
    robot: RobotDescription,
    kinematics: DeltaKinematics,
}

impl StaticModel {
    /// The model of `robot`.
    pub fn new(robot: &RobotDescription) -> Self {
        Self {
            robot: robot.clone(),
            kinematics: DeltaKinematics::new(&robot.geometry),
        }
    }

    /// The kinematics it uses.
    pub fn kinematics(&self) -> &DeltaKinematics {
        &self.kinematics
    }

    /// Torques and currents to hold `pose`.
    pub fn at_pose(&self, pose: &Pose) -> Result<[JointStatics; 3], KinematicsError> {
        let links = arm_gravity_torques(&self.robot, &self.kinematics, pose);
        let loads = platform_gravity_torques(&self.robot, &self.kinematics, pose)?;
        let l1 = self.robot.geometry.l1;
        let joint = |i: usize| {
            // sin θ1 and cos θ1 from the pose's elbow: no trigonometry.
            let (sin, cos) = self.kinematics.legs()[i].sin_cos_at(l1, &pose.legs[i].elbow);
            let spring = spring_at(&self.robot, i, sin, cos).torque;
            let m = self.robot.torque_constant(i);
            let torque = links[i] + spring + loads[i];
            JointStatics {
                link: links[i],
                spring,
                load: loads[i],
                torque,
                current: torque / m,
            }
        };
        // Written out: `[_; 3].map` with a closure does not always inline, and this runs twice a
        // control cycle.
        Ok([joint(0), joint(1), joint(2)])
    }

    /// Torques and currents to hold the platform at `p` (inverse kinematics first).
    pub fn at_position(
        &self,
        p: &nalgebra::Vector3<f64>,
    ) -> Result<[JointStatics; 3], KinematicsError> {
        self.at_pose(&self.kinematics.inverse(p)?)
    }

    /// Torques and currents to hold the joints at `theta`, wherever they are.
    pub fn at_angles(&self, theta: &[f64; 3]) -> Result<[JointStatics; 3], KinematicsError> {
        self.at_pose(&self.kinematics.assemble(theta)?)
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::loads::GRAVITY;
    use super::*;

    fn model() -> StaticModel {
        StaticModel::new(&RobotDescription::vca_delta())
    }

    #[test]
    fn symmetric_pose_matches_a_hand_balance() {
        // At home the legs share the platform equally, so eq. 8's equal split holds and the load term
        // is m_p g / 3 times the platform's rise per radian of one joint.
        let m = model();
        let robot = RobotDescription::vca_delta();
        let k = m.kinematics();
        let home = k.home().expect("home");
        let s = m.at_pose(&home).expect("statics");
        let theta = home.legs[0].theta1;
        let dz_dtheta = {
            let h = 1e-7;
            (k.assemble(&[theta + h; 3]).expect("up").p.z
                - k.assemble(&[theta - h; 3]).expect("down").p.z)
                / (2.0 * h)
        };
        let expected_load = robot.platform_mass() * GRAVITY * dz_dtheta / 3.0;
        assert!(
            (s[0].load - expected_load).abs() < 1e-6 * expected_load,
            "{} vs {expected_load}",
            s[0].load
        );
        let expected_link = 0.5
            * (robot.masses.upper_link + robot.masses.lower_link)
            * GRAVITY
            * robot.geometry.l1
            * theta.cos();
        assert!((s[0].link - expected_link).abs() < 1e-12);
        for j in &s {
            assert!((j.torque - (j.link + j.spring + j.load)).abs() < 1e-15);
            assert!((j.current - j.torque / robot.actuator.torque_constant).abs() < 1e-15);
        }
    }

    #[test]
    fn more_lift_needs_more_torque() {
        let m = model();
        let home = m.kinematics().home().expect("home").p;
        let low = m.at_position(&(home - Vector3::z() * 3e-3)).expect("low");
        let high = m.at_position(&(home + Vector3::z() * 3e-3)).expect("high");
        for i in 0..3 {
            assert!(high[i].spring > low[i].spring && high[i].torque > low[i].torque);
        }
    }

    #[test]
    fn unreachable_positions_are_errors() {
        let m = model();
        assert!(m.at_position(&Vector3::new(0.0, 0.0, 1.0)).is_err());
    }
}
