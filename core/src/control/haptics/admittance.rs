//! Admittance ([FF] Figs. 6-7): the device measures force and displays motion.
//!
//! The outer loop is a force loop: the force sensor's reading drives a virtual mass-damper per
//! Cartesian axis, m v̇ + b v = F_sensor + F_wall, whose velocity v is the motion reference. The
//! reference reaches the joints as the paper writes it for the delta, through the Jacobian updated
//! every cycle: θ̇_ref = J⁻¹(θ_ref) v, integrated to θ_ref, which the inner joint position loops track.
//! The Cartesian reference is then the forward kinematics of θ_ref (not a separately integrated
//! point), so the position the wall and the plots see is exactly the one the joints are sent to and
//! the two cannot drift apart.

use nalgebra::Vector3;

use super::Wall;
use crate::kinematics::{DeltaKinematics, KinematicsError, Pose};

/// What one admittance cycle sends to the joint position loops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointReference {
    /// θ_ref per joint, rad.
    pub theta: [f64; 3],
    /// θ̇_ref = J⁻¹ v per joint, rad/s.
    pub theta_rate: [f64; 3],
    /// The pose θ_ref puts the platform in (its forward kinematics).
    pub pose: Pose,
    /// The virtual velocity v, m/s.
    pub velocity: Vector3<f64>,
    /// True when the step would have left the workspace (a joint past its stroke, or a
    /// singularity) and the reference stopped on its edge instead.
    pub held: bool,
}

/// The virtual mass-damper and the joint reference it drives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Admittance {
    /// Virtual mass, kg.
    pub mass: f64,
    /// Virtual damping, N·s/m.
    pub damping: f64,
    theta: [f64; 3],
    position: Vector3<f64>,
    velocity: Vector3<f64>,
}

impl Admittance {
    /// At rest at joint angles `theta`, whose platform is at `position`.
    pub fn new(mass: f64, damping: f64, theta: [f64; 3], position: Vector3<f64>) -> Self {
        Self {
            mass,
            damping,
            theta,
            position,
            velocity: Vector3::zeros(),
        }
    }

    /// The reference position: the platform at θ_ref, m.
    pub fn position(&self) -> Vector3<f64> {
        self.position
    }

    /// The virtual velocity, m/s.
    pub fn velocity(&self) -> Vector3<f64> {
        self.velocity
    }

    /// θ_ref, rad.
    pub fn theta(&self) -> [f64; 3] {
        self.theta
    }

    /// The virtual mass-damper alone, one cycle: m v̇ + b v = F + F_wall per axis, semi-implicit
    /// Euler with the damping implicit (stable for any damping), the wall's force and inertia taken
    /// at the present reference. Returns the new velocity.
    pub fn virtual_velocity(&self, force: &Vector3<f64>, wall: &Wall, dt: f64) -> Vector3<f64> {
        Vector3::from_fn(|axis, _| {
            let mut mass = self.mass;
            let mut applied = force[axis];
            if axis == 2 && wall.penetration(self.position.z) > 0.0 {
                mass += wall.inertia;
                applied += wall.force(self.position.z, self.velocity.z);
            }
            (self.velocity[axis] + dt * applied / mass) / (1.0 + dt * self.damping / mass)
        })
    }

    /// One cycle of the outer force loop: the measured `force` (N) through the mass-damper to a
    /// velocity, through J⁻¹ to joint rates, integrated over `dt` to the joint reference. Where the
    /// step would leave the workspace the reference stops where it is (velocity zero, `held`).
    /// Non-finite input or `dt` leaves everything as it was. An error only where even the present
    /// reference has no Jacobian (it was placed on a singularity).
    pub fn update(
        &mut self,
        kinematics: &DeltaKinematics,
        force: &Vector3<f64>,
        wall: &Wall,
        dt: f64,
    ) -> Result<JointReference, KinematicsError> {
        let pose = kinematics.assemble(&self.theta)?;
        let still = |a: &Self, held| JointReference {
            theta: a.theta,
            theta_rate: [0.0; 3],
            pose,
            velocity: a.velocity,
            held,
        };
        if !(dt.is_finite() && dt > 0.0 && force.iter().all(|f| f.is_finite())) {
            return Ok(still(self, false));
        }
        let jacobian = kinematics.jacobian(&pose)?;
        let Some(j_inv) = jacobian.try_inverse() else {
            return Err(KinematicsError::NearSingular {
                kind: crate::kinematics::Singularity::Parallel,
                leg: None,
                measure: 0.0,
                limit: crate::kinematics::PARALLEL_LIMIT,
            });
        };
        let velocity = self.virtual_velocity(force, wall, dt);
        let rate = j_inv * velocity;
        let next = [0, 1, 2].map(|i| self.theta[i] + dt * rate[i]);
        match kinematics.forward(&next) {
            Ok(moved) if next.iter().all(|t| t.is_finite()) => {
                self.theta = next;
                self.position = moved.p;
                self.velocity = velocity;
                Ok(JointReference {
                    theta: next,
                    theta_rate: [rate[0], rate[1], rate[2]],
                    pose: moved,
                    velocity,
                    held: false,
                })
            }
            _ => {
                self.velocity = Vector3::zeros();
                Ok(still(self, true))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotDescription;

    fn start(robot: &RobotDescription) -> (DeltaKinematics, Admittance) {
        let k = DeltaKinematics::new(&robot.geometry);
        let home = k.home().expect("home");
        let h = &robot.haptics;
        let a = Admittance::new(
            h.admittance_mass,
            h.admittance_damping,
            home.theta(),
            home.p,
        );
        (k, a)
    }

    #[test]
    fn a_steady_force_moves_the_reference_at_force_over_damping_through_the_jacobian() {
        for robot in [
            RobotDescription::vca_delta(),
            RobotDescription::haptic_delta(),
        ] {
            let (k, mut a) = start(&robot);
            let off = Wall::disabled(0.0);
            let f = Vector3::new(0.5, -0.3, 0.2);
            let x0 = a.position();
            let mut last = None;
            for _ in 0..200 {
                last = Some(a.update(&k, &f, &off, 1e-3).expect("update"));
            }
            let r = last.expect("ran");
            let b = robot.haptics.admittance_damping;
            assert!((r.velocity - f / b).norm() < 1e-6 * f.norm(), "v = F/b");
            // The joints were sent J⁻¹ v, and their forward kinematics is the reference.
            let pose = k.forward(&r.theta).expect("fk");
            assert!((pose.p - r.pose.p).norm() < 1e-12);
            let j = k.jacobian(&pose).expect("J");
            let v = j * Vector3::from(r.theta_rate);
            assert!(
                (v - r.velocity).norm() < 1e-3 * r.velocity.norm(),
                "{v} vs {}",
                r.velocity
            );
            // Travel matches ∫v dt to first order (the mass's rise of m/b is in it).
            let travel = a.position() - x0;
            let expected = f / b * (0.2 - robot.haptics.admittance_mass / b);
            assert!(
                (travel - expected).norm() < 0.02 * expected.norm(),
                "{}: {travel} vs {expected}",
                robot.name
            );
        }
    }

    #[test]
    fn the_reference_stops_on_the_edge_of_the_workspace() {
        let robot = RobotDescription::vca_delta();
        let (k, mut a) = start(&robot);
        let off = Wall::disabled(0.0);
        let mut held = false;
        for _ in 0..20_000 {
            let r = a
                .update(&k, &Vector3::new(20.0, 0.0, 0.0), &off, 1e-3)
                .expect("update");
            held |= r.held;
            assert!(k.forward(&r.theta).is_ok(), "always inside the stroke");
        }
        assert!(held, "a 20 N push for 20 s reaches the edge");
    }

    #[test]
    fn it_stops_flat_on_the_wall() {
        let robot = RobotDescription::haptic_delta();
        let (k, mut a) = start(&robot);
        let wall = Wall {
            enabled: true,
            z: a.position().z - 2e-3,
            stiffness: 2000.0,
            damping: 0.0,
            inertia: 0.0,
        };
        for _ in 0..5000 {
            a.update(&k, &Vector3::new(0.0, 0.0, -4.0), &wall, 1e-3)
                .expect("update");
        }
        assert!(
            (a.position().z - (wall.z - 4.0 / 2000.0)).abs() < 1e-5,
            "flat at F/k into the wall: {}",
            a.position().z - wall.z
        );
    }
}
