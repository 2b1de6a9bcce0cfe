//! Rigid-body dynamics of the delta: the lumped-mass model.
//!
//! Each leg's upper link (about its end) and the elbow half of its lower link turn with θ_i alone, so
//! they add I_axis = n² I_rotor + m₁ l1²/3 + (m₂/2) l1² to that axis (n the gear ratio, 1 for a voice coil). The platform, its payload and the
//! platform halves of the three lower links form one point mass m_p moving with p(θ). Lagrange's
//! equations for T = ½ I_axis |θ̇|² + ½ m_p |J θ̇|² and the potential V(θ) give
//!
//!   (I_axis 𝟙 + m_p JᵀJ) θ̈ + m_p Jᵀ (J̇θ̇) = τ − ∂V/∂θ,
//!
//! the force-feedback paper's eq. 3, (M + M_m) q̈ + C + G = Γ_friction + αU − βq̇ + Jᵀ F_S, with its mass
//! matrix and gyroscopic term written for lumped masses, αU − βq̇ taken by the coil model (the current
//! gives the torque directly), and the force sensor replaced by the hand's force F_ext. Lumping the
//! lower links (half to each end) ignores their own rotation, which for 20 g rods is well under 1% of
//! the platform's inertia as seen by the joints: enough for control design and honest current traces.
//!
//! The velocity product J̇θ̇ is analytic: differentiating A ṗ = B θ̇ (see the Jacobian) gives
//! A p̈ = B θ̈ + Ḃθ̇ − Ȧṗ, so J̇θ̇ = A⁻¹(Ḃθ̇ − Ȧṗ) with Ȧ_i = (ṗ − Ṁ_i)ᵀ and
//! Ḃ_ii = (ṗ − Ṁ_i)·∂M_i/∂θ_i + (T_i − M_i)·∂²M_i/∂θ_i² θ̇_i.

use nalgebra::{Matrix3, Vector3};

use super::as_built::AsBuilt;
use super::friction::friction_torque;
use super::loads::{GRAVITY, spring_at};
use crate::kinematics::{DeltaKinematics, KinematicsError, Singularity};
use crate::robot::RobotDescription;

/// The mechanical energy of the whole robot, J.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energy {
    /// ½ θ̇ᵀ M(θ) θ̇.
    pub kinetic: f64,
    /// Of all the lumped masses, zero at the base plane.
    pub gravity: f64,
    /// Stored in the three springs.
    pub spring: f64,
    /// Stored in end stops being pressed.
    pub stops: f64,
}

impl Energy {
    /// Kinetic plus potential.
    pub fn total(&self) -> f64 {
        self.kinetic + self.gravity + self.spring + self.stops
    }
}

/// The constant parts of the model, computed once.
#[derive(Debug, Clone)]
pub struct Dynamics {
    robot: RobotDescription,
    /// The robot as built: what the physics integrates (the description plus its `[plant]`).
    built: AsBuilt,
    kinematics: DeltaKinematics,
    axis_inertia: f64,
    platform_mass: f64,
    arm_mass: f64,
    gravity: Vector3<f64>,
    platform_radius: f64,
}

/// What one evaluation knows about the legs.
struct Legs {
    p: Vector3<f64>,
    /// sin θ1 and cos θ1 per leg, computed once.
    sin_cos: [(f64, f64); 3],
    elbows: [Vector3<f64>; 3],
    /// ∂M_i/∂θ_i.
    rates: [Vector3<f64>; 3],
    /// T_i − M_i.
    lower: [Vector3<f64>; 3],
    a_inv: Matrix3<f64>,
    jacobian: Matrix3<f64>,
}

fn singular() -> KinematicsError {
    KinematicsError::NearSingular {
        kind: Singularity::Parallel,
        leg: None,
        measure: 0.0,
        limit: crate::kinematics::PARALLEL_LIMIT,
    }
}

impl Dynamics {
    /// The model of `robot`.
    pub fn new(robot: &RobotDescription) -> Self {
        let m = &robot.masses;
        let built = AsBuilt::new(robot);
        let l1 = built.geometry.l1;
        Self {
            robot: robot.clone(),
            built,
            kinematics: DeltaKinematics::new(&built.geometry),
            // A geared motor's rotor turns n times faster than the joint: n² J_rotor.
            axis_inertia: robot.actuator.reflected_inertia()
                + m.upper_link * l1 * l1 / 3.0
                + 0.5 * m.lower_link * l1 * l1,
            platform_mass: robot.platform_mass(),
            arm_mass: 0.5 * m.upper_link + 0.5 * m.lower_link,
            gravity: GRAVITY * Vector3::from(robot.geometry.mounting.gravity_direction()),
            platform_radius: robot.geometry.platform_radius(),
        }
    }

    /// The robot.
    pub fn robot(&self) -> &RobotDescription {
        &self.robot
    }

    /// The robot as built, which the physics integrates.
    pub fn as_built(&self) -> &AsBuilt {
        &self.built
    }

    /// Its kinematics (as built).
    pub fn kinematics(&self) -> &DeltaKinematics {
        &self.kinematics
    }

    fn legs(&self, theta: &[f64; 3]) -> Result<Legs, KinematicsError> {
        let l1 = self.built.geometry.l1;
        let frames = self.kinematics.legs();
        let sin_cos = theta.map(f64::sin_cos);
        let elbows = [0, 1, 2].map(|i| {
            frames[i].base + l1 * (sin_cos[i].1 * frames[i].u + sin_cos[i].0 * Vector3::z())
        });
        let rates =
            [0, 1, 2].map(|i| l1 * (-sin_cos[i].0 * frames[i].u + sin_cos[i].1 * Vector3::z()));
        let p = self.kinematics.platform_from_elbows(&elbows)?;
        let lower = [0, 1, 2].map(|i| p + self.platform_radius * frames[i].u - elbows[i]);
        let a = Matrix3::from_rows(&[
            lower[0].transpose(),
            lower[1].transpose(),
            lower[2].transpose(),
        ]);
        let a_inv = a.try_inverse().ok_or_else(singular)?;
        let b = Vector3::new(
            lower[0].dot(&rates[0]),
            lower[1].dot(&rates[1]),
            lower[2].dot(&rates[2]),
        );
        let jacobian = a_inv * Matrix3::from_diagonal(&b);
        Ok(Legs {
            p,
            sin_cos,
            elbows,
            rates,
            lower,
            a_inv,
            jacobian,
        })
    }

    /// θ̈ for angles `theta`, rates `omega` and motor torques `motor` (M·i). `external` gives the force
    /// on the platform (N) from its position and velocity (a force sensor's spring needs both).
    pub fn acceleration(
        &self,
        theta: &[f64; 3],
        omega: &[f64; 3],
        motor: &Vector3<f64>,
        external: impl FnOnce(&Vector3<f64>, &Vector3<f64>) -> Vector3<f64>,
    ) -> Result<Vector3<f64>, KinematicsError> {
        let legs = self.legs(theta)?;
        let j = &legs.jacobian;
        let w = Vector3::from(*omega);
        let p_dot = j * w;
        let external = external(&legs.p, &p_dot);

        // J̇θ̇ = A⁻¹(Ḃθ̇ − Ȧṗ); ∂²M_i/∂θ_i² = −(M_i − B_i).
        let mut rhs = Vector3::zeros();
        for i in 0..3 {
            let curvature = self.kinematics.legs()[i].base - legs.elbows[i];
            let lower_dot = p_dot - legs.rates[i] * w[i];
            let b_dot = lower_dot.dot(&legs.rates[i]) + legs.lower[i].dot(&curvature) * w[i];
            rhs[i] = b_dot * w[i] - lower_dot.dot(&p_dot);
        }
        let velocity_product = legs.a_inv * rhs;

        let mut mass = self.platform_mass * j.transpose() * j;
        let mut torque = motor
            + j.transpose() * (external + self.platform_mass * (self.gravity - velocity_product));
        let a = &self.robot.actuator;
        for i in 0..3 {
            mass[(i, i)] += self.axis_inertia;
            let [lo, hi] = self.built.stops[i];
            let arm_weight = self.arm_mass * self.gravity.dot(&legs.rates[i]);
            let stop = if theta[i] < lo {
                (a.end_stop_stiffness * (lo - theta[i]) - a.end_stop_damping * w[i]).max(0.0)
            } else if theta[i] > hi {
                (-a.end_stop_stiffness * (theta[i] - hi) - a.end_stop_damping * w[i]).min(0.0)
            } else {
                0.0
            };
            let (sin, cos) = legs.sin_cos[i];
            let applied =
                torque[i] + arm_weight - spring_at(&self.built.springs[i], sin, cos).torque + stop;
            // Karnopp friction takes the rest of the joint's torque (see `friction`).
            torque[i] = applied - friction_torque(&self.built.friction, w[i], applied);
        }
        // A 3×3 inverse by cofactors: cheaper than a general Cholesky at this size; M is symmetric
        // positive definite whenever the legs assemble.
        mass.try_inverse().map(|m| m * torque).ok_or_else(singular)
    }

    /// The platform's position and velocity at `theta`, `omega`.
    pub fn platform(
        &self,
        theta: &[f64; 3],
        omega: &[f64; 3],
    ) -> Result<(Vector3<f64>, Vector3<f64>), KinematicsError> {
        let legs = self.legs(theta)?;
        Ok((legs.p, legs.jacobian * Vector3::from(*omega)))
    }

    /// The mechanical energy at `theta`, `omega` (the robot's own; a force sensor adds its share).
    pub fn energy(&self, theta: &[f64; 3], omega: &[f64; 3]) -> Result<Energy, KinematicsError> {
        let legs = self.legs(theta)?;
        let w = Vector3::from(*omega);
        let kinetic = 0.5 * self.axis_inertia * w.norm_squared()
            + 0.5 * self.platform_mass * (legs.jacobian * w).norm_squared();
        let m = &self.robot.masses;
        let mut gravity = -self.platform_mass * self.gravity.dot(&legs.p);
        let mut springs = 0.0;
        let mut stops = 0.0;
        let k_stop = self.robot.actuator.end_stop_stiffness;
        for i in 0..3 {
            let frame = &self.kinematics.legs()[i];
            let upper_centre = 0.5 * (frame.base + legs.elbows[i]);
            gravity -= self
                .gravity
                .dot(&(m.upper_link * upper_centre + 0.5 * m.lower_link * legs.elbows[i]));
            let (sin, cos) = legs.sin_cos[i];
            let s = spring_at(&self.built.springs[i], sin, cos);
            springs += 0.5 * self.built.springs[i].stiffness * s.extension * s.extension;
            let [lo, hi] = self.built.stops[i];
            let past = (lo - theta[i]).max(0.0) + (theta[i] - hi).max(0.0);
            stops += 0.5 * k_stop * past * past;
        }
        Ok(Energy {
            kinetic,
            gravity,
            spring: springs,
            stops,
        })
    }
}
