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
use nalgebra::Vector3;

use crate::robot::Spring;
use loads::GRAVITY;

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

/// The static model for one robot, with what depends only on the description worked out once:
/// the weights, each leg's spring (nominal or calibrated) and torque constant.
#[derive(Debug, Clone)]
pub struct StaticModel {
    robot: RobotDescription,
    kinematics: DeltaKinematics,
    /// The weight of each leg's own links (upper link, elbow half of the lower), N.
    arm_weight: Vector3<f64>,
    /// The weight the platform carries, N.
    platform_weight: Vector3<f64>,
    /// Each leg's spring as the model knows it ([`loads::spring`]).
    springs: [Spring; 3],
    /// Each actuator's torque constant as the model knows it, N·m/A.
    torque_constants: [f64; 3],
}

impl StaticModel {
    /// The model of `robot`.
    pub fn new(robot: &RobotDescription) -> Self {
        let weight = GRAVITY * Vector3::from(robot.geometry.mounting.gravity_direction());
        let arm_mass = 0.5 * robot.masses.upper_link + 0.5 * robot.masses.lower_link;
        Self {
            robot: robot.clone(),
            kinematics: DeltaKinematics::new(&robot.geometry),
            arm_weight: arm_mass * weight,
            platform_weight: robot.platform_mass() * weight,
            springs: [0, 1, 2].map(|j| loads::model_spring(robot, j)),
            torque_constants: [0, 1, 2].map(|j| robot.torque_constant(j)),
        }
    }

    /// The kinematics it uses.
    pub fn kinematics(&self) -> &DeltaKinematics {
        &self.kinematics
    }

    /// Torques and currents to hold `pose`: the loads of [`loads`] (the links' weight through
    /// ∂M_i/∂θ_i, the platform's through Jᵀ, the springs) from the pose's joints alone, with no
    /// trigonometry and J's factors used without forming J.
    pub fn at_pose(&self, pose: &Pose) -> Result<[JointStatics; 3], KinematicsError> {
        let jacobian = self.kinematics.jacobian_parts(pose)?;
        // The weight does work F·δp; holding against it needs the opposite torque.
        let loads = -jacobian.transpose_times(&self.platform_weight);
        let l1 = self.robot.geometry.l1;
        let frames = self.kinematics.legs();
        let joint = |i: usize| {
            let elbow = &pose.legs[i].elbow;
            let link = -self.arm_weight.dot(&frames[i].elbow_rate_at(elbow));
            // sin θ1 and cos θ1 from the pose's elbow: no trigonometry.
            let (sin, cos) = frames[i].sin_cos_at(l1, elbow);
            let spring = crate::sim::loads::spring_at(&self.springs[i], sin, cos).torque;
            let torque = link + spring + loads[i];
            JointStatics {
                link,
                spring,
                load: loads[i],
                torque,
                current: torque / self.torque_constants[i],
            }
        };
        // Written out: `[_; 3].map` with a closure does not always inline, and this runs every
        // control cycle.
        Ok([joint(0), joint(1), joint(2)])
    }

    /// Torques and currents to hold the platform at `p` (inverse kinematics first).
    pub fn at_position(&self, p: &Vector3<f64>) -> Result<[JointStatics; 3], KinematicsError> {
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
    fn the_cycles_form_agrees_with_the_loads_as_written() {
        // at_pose (the weights and springs worked out once, J's factors, no trigonometry) against
        // the loads module's own forms (θ1's trigonometry, J formed), nominal and calibrated.
        let mut calibrated = RobotDescription::vca_delta();
        calibrated.calibration = Some(crate::robot::Calibration {
            torque_constant: [0.11, 0.12, 0.13],
            spring_rate: [240.0, 250.0, 260.0],
            spring_preload: [0.3, -0.2, 0.1],
            coulomb_friction: [0.0; 3],
        });
        for robot in [RobotDescription::vca_delta(), calibrated] {
            let m = StaticModel::new(&robot);
            let k = m.kinematics();
            let home = k.home().expect("home").p;
            for d in [[0.0, 0.0, 0.0], [4e-3, -2e-3, 3e-3], [-5e-3, 3e-3, -4e-3]] {
                let pose = k.inverse(&(home + Vector3::from(d))).expect("pose");
                let s = m.at_pose(&pose).expect("statics");
                let links = loads::arm_gravity_torques(&robot, k, &pose);
                let platform = loads::platform_gravity_torques(&robot, k, &pose).expect("J");
                for i in 0..3 {
                    let spring = loads::spring(&robot, i, pose.legs[i].theta1).torque;
                    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
                    assert!(close(s[i].link, links[i]), "{} {}", s[i].link, links[i]);
                    assert!(
                        close(s[i].load, platform[i]),
                        "{} {}",
                        s[i].load,
                        platform[i]
                    );
                    assert!(close(s[i].spring, spring), "{} {spring}", s[i].spring);
                    let current = s[i].torque / robot.torque_constant(i);
                    assert!(close(s[i].current, current));
                }
            }
        }
    }

    #[test]
    fn unreachable_positions_are_errors() {
        let m = model();
        assert!(m.at_position(&Vector3::new(0.0, 0.0, 1.0)).is_err());
    }
}
