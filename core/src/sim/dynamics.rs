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
use crate::kinematics::trig::sin_cos;
use crate::kinematics::{DeltaKinematics, KinematicsError, Singularity, inverse_columns};
use crate::robot::{Friction, RobotDescription};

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
    /// B_i − r_t u_i: where each leg's sphere centre c_i = M_i − r_t u_i sits for l1 = 0.
    centre_offsets: [Vector3<f64>; 3],
}

/// One evaluation of the equations of motion at (θ, θ̇): everything a kick needs, for any motor
/// current. The geometry, the loads and M⁻¹ do not depend on the current, so the integrator can
/// apply the coil current weighted over each half step without evaluating them again. The friction
/// does: Karnopp's stick band takes the joint's whole applied torque, the motor's included
/// ([`super::friction`]), so it is settled per kick in [`Evaluation::with_motor`] (three
/// comparisons), at the rates the loads were evaluated at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// Each joint's torque from every load but the motors and friction (gravity, springs, stops,
    /// the platform's coupling, the hand), N·m.
    pub torque: Vector3<f64>,
    /// The joint rates it was evaluated at, rad/s (what the friction sees).
    pub omega: [f64; 3],
    /// The joints' friction.
    pub friction: Friction,
    /// M(θ)⁻¹, symmetric positive definite.
    pub inverse_mass: Matrix3<f64>,
}

impl Evaluation {
    /// No acceleration at all: what a pose that cannot assemble gets (never reached within the
    /// stroke and stops; it keeps the state finite if it were).
    pub const NONE: Self = Self {
        torque: Vector3::new(0.0, 0.0, 0.0),
        omega: [0.0; 3],
        friction: Friction {
            coulomb: 0.0,
            stiction: 0.0,
            viscous: 0.0,
        },
        inverse_mass: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// θ̈ with motor torques `motor` (M_t·i) added, and the friction they leave.
    pub fn with_motor(&self, motor: &Vector3<f64>) -> Vector3<f64> {
        let net = |i: usize| {
            let applied = self.torque[i] + motor[i];
            applied - friction_torque(&self.friction, self.omega[i], applied)
        };
        self.inverse_mass * Vector3::new(net(0), net(1), net(2))
    }

    /// A bound on |θ̈_i| for any motor torques up to `motor` in magnitude: the loads' part, plus
    /// the motors' and the friction's at their largest through M⁻¹'s row.
    pub fn acceleration_bound(&self, i: usize, motor: f64) -> f64 {
        let f = &self.friction;
        let fastest = self.omega.iter().fold(0.0_f64, |m, w| m.max(w.abs()));
        let friction = f.stiction.max(f.coulomb + f.viscous * fastest);
        let row = self.inverse_mass.row(i);
        let spread = row[0].abs() + row[1].abs() + row[2].abs();
        (row * self.torque)[0].abs() + (motor + friction) * spread
    }
}

/// What one evaluation knows about the legs.
struct Legs {
    p: Vector3<f64>,
    /// sin θ1 and cos θ1 per leg, computed once.
    sin_cos: [(f64, f64); 3],
    /// M_i − B_i, the upper links.
    arms: [Vector3<f64>; 3],
    /// ∂M_i/∂θ_i.
    rates: [Vector3<f64>; 3],
    /// T_i − M_i, the lower links (the rows of A).
    lower: [Vector3<f64>; 3],
    /// The columns of A⁻¹.
    a_inv: [Vector3<f64>; 3],
    /// The columns of J = A⁻¹ B: ∂p/∂θ_i.
    jacobian: [Vector3<f64>; 3],
}

impl Legs {
    /// J θ̇.
    fn platform_velocity(&self, w: &Vector3<f64>) -> Vector3<f64> {
        self.jacobian[0] * w[0] + self.jacobian[1] * w[1] + self.jacobian[2] * w[2]
    }

    /// Jᵀ f.
    fn joint_torques(&self, f: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(
            self.jacobian[0].dot(f),
            self.jacobian[1].dot(f),
            self.jacobian[2].dot(f),
        )
    }
}

fn singular() -> KinematicsError {
    KinematicsError::NearSingular {
        kind: Singularity::Parallel,
        leg: None,
        measure: 0.0,
        limit: crate::kinematics::PARALLEL_LIMIT,
    }
}

/// The inverse of the symmetric 3×3 matrix with upper triangle `m` (m00, m01, m02, m11, m12, m22),
/// by cofactors: six of them instead of nine, one division. The mass matrix is symmetric positive
/// definite with a condition number under (I_axis + m_p σ_max²) / I_axis (under 10 for the shipped
/// robot), where cofactors lose no more than a Cholesky solve would.
fn symmetric_inverse(m: [f64; 6]) -> Option<Matrix3<f64>> {
    let [a, b, c, d, e, f] = m;
    let (c00, c01, c02) = (d * f - e * e, c * e - b * f, b * e - c * d);
    let det = a * c00 + b * c01 + c * c02;
    if !(det.is_finite() && det > 0.0) {
        return None;
    }
    let inv = 1.0 / det;
    let (c11, c12, c22) = (a * f - c * c, b * c - a * e, a * d - b * b);
    #[rustfmt::skip]
    let cofactors = Matrix3::new(
        c00, c01, c02,
        c01, c11, c12,
        c02, c12, c22,
    );
    Some(cofactors * inv)
}

impl Dynamics {
    /// The model of `robot`.
    pub fn new(robot: &RobotDescription) -> Self {
        let m = &robot.masses;
        let built = AsBuilt::new(robot);
        let l1 = built.geometry.l1;
        let kinematics = DeltaKinematics::new(&built.geometry);
        let r_t = built.geometry.platform_radius();
        let frames = *kinematics.legs();
        Self {
            robot: robot.clone(),
            built,
            // A geared motor's rotor turns n times faster than the joint: n² J_rotor.
            axis_inertia: robot.actuator.reflected_inertia()
                + m.upper_link * l1 * l1 / 3.0
                + 0.5 * m.lower_link * l1 * l1,
            platform_mass: robot.platform_mass(),
            arm_mass: 0.5 * m.upper_link + 0.5 * m.lower_link,
            gravity: GRAVITY * Vector3::from(robot.geometry.mounting.gravity_direction()),
            centre_offsets: frames.map(|f| f.base - r_t * f.u),
            kinematics,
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

    /// Breaks (or mends) leg `leg`'s spring: broken, it pulls no more ([`Spring::NONE`]).
    pub(super) fn set_spring_broken(&mut self, leg: usize, broken: bool) {
        let built = AsBuilt::new(&self.robot).springs;
        if let (Some(s), Some(original)) = (self.built.springs.get_mut(leg), built.get(leg)) {
            *s = if broken {
                crate::robot::Spring::NONE
            } else {
                *original
            };
        }
    }

    /// Its kinematics (as built).
    pub fn kinematics(&self) -> &DeltaKinematics {
        &self.kinematics
    }

    /// The smallest inertia any joint can have, kg·m²: its own axis, the platform's share (positive
    /// semi-definite) left out. What the stiff end stops are measured against.
    pub fn axis_inertia(&self) -> f64 {
        self.axis_inertia
    }

    // Inlined: a `Legs` is 432 bytes, which returned through memory cost a copy per step.
    #[inline(always)]
    fn legs(&self, theta: &[f64; 3]) -> Result<Legs, KinematicsError> {
        let l1 = self.built.geometry.l1;
        let frames = self.kinematics.legs();
        let sin_cos = [sin_cos(theta[0]), sin_cos(theta[1]), sin_cos(theta[2])];
        let arm = |i: usize| {
            let (sin, cos) = sin_cos[i];
            let u = &frames[i].u;
            Vector3::new(l1 * cos * u.x, l1 * cos * u.y, l1 * sin)
        };
        let arms = [arm(0), arm(1), arm(2)];
        // ∂M_i/∂θ_i: the arm turned by 90° in the leg plane.
        let rate = |i: usize| {
            let u = &frames[i].u;
            let radial = arms[i].x * u.x + arms[i].y * u.y;
            Vector3::new(-arms[i].z * u.x, -arms[i].z * u.y, radial)
        };
        let rates = [rate(0), rate(1), rate(2)];
        let centres = [
            self.centre_offsets[0] + arms[0],
            self.centre_offsets[1] + arms[1],
            self.centre_offsets[2] + arms[2],
        ];
        let p = self.kinematics.platform_from_centres(&centres)?;
        // T_i − M_i = p + r_t u_i − M_i = p − c_i.
        let lower = [p - centres[0], p - centres[1], p - centres[2]];
        let a_inv = inverse_columns(&lower).ok_or_else(singular)?;
        let jacobian = [
            a_inv[0] * lower[0].dot(&rates[0]),
            a_inv[1] * lower[1].dot(&rates[1]),
            a_inv[2] * lower[2].dot(&rates[2]),
        ];
        Ok(Legs {
            p,
            sin_cos,
            arms,
            rates,
            lower,
            a_inv,
            jacobian,
        })
    }

    /// The equations of motion at angles `theta` and rates `omega`, everything but the motors.
    /// `external` gives the force on the platform (N) from its position and velocity (a force
    /// sensor's spring needs both).
    pub fn evaluate(
        &self,
        theta: &[f64; 3],
        omega: &[f64; 3],
        external: impl FnOnce(&Vector3<f64>, &Vector3<f64>) -> Vector3<f64>,
    ) -> Result<Evaluation, KinematicsError> {
        let legs = self.legs(theta)?;
        let w = Vector3::from(*omega);
        let p_dot = legs.platform_velocity(&w);
        let external = external(&legs.p, &p_dot);

        // J̇θ̇ = A⁻¹(Ḃθ̇ − Ȧṗ); ∂²M_i/∂θ_i² = −(M_i − B_i).
        let mut velocity_product = Vector3::zeros();
        for i in 0..3 {
            let lower_dot = p_dot - legs.rates[i] * w[i];
            let b_dot = lower_dot.dot(&legs.rates[i]) - legs.lower[i].dot(&legs.arms[i]) * w[i];
            velocity_product += legs.a_inv[i] * (b_dot * w[i] - lower_dot.dot(&p_dot));
        }

        let m_p = self.platform_mass;
        let mut torque = legs.joint_torques(&(external + m_p * (self.gravity - velocity_product)));
        let a = &self.robot.actuator;
        for i in 0..3 {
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
            torque[i] += arm_weight - spring_at(&self.built.springs[i], sin, cos).torque + stop;
        }
        // M = I_axis 𝟙 + m_p JᵀJ, symmetric positive definite whenever the legs assemble.
        let j = &legs.jacobian;
        let i_a = self.axis_inertia;
        let inverse_mass = symmetric_inverse([
            i_a + m_p * j[0].norm_squared(),
            m_p * j[0].dot(&j[1]),
            m_p * j[0].dot(&j[2]),
            i_a + m_p * j[1].norm_squared(),
            m_p * j[1].dot(&j[2]),
            i_a + m_p * j[2].norm_squared(),
        ])
        .ok_or_else(singular)?;
        Ok(Evaluation {
            torque,
            omega: *omega,
            friction: self.built.friction,
            inverse_mass,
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
        Ok(self.evaluate(theta, omega, external)?.with_motor(motor))
    }

    /// The platform's position and velocity at `theta`, `omega`.
    pub fn platform(
        &self,
        theta: &[f64; 3],
        omega: &[f64; 3],
    ) -> Result<(Vector3<f64>, Vector3<f64>), KinematicsError> {
        let legs = self.legs(theta)?;
        Ok((legs.p, legs.platform_velocity(&Vector3::from(*omega))))
    }

    /// The mechanical energy at `theta`, `omega` (the robot's own; a force sensor adds its share).
    pub fn energy(&self, theta: &[f64; 3], omega: &[f64; 3]) -> Result<Energy, KinematicsError> {
        let legs = self.legs(theta)?;
        let w = Vector3::from(*omega);
        let kinetic = 0.5 * self.axis_inertia * w.norm_squared()
            + 0.5 * self.platform_mass * legs.platform_velocity(&w).norm_squared();
        let m = &self.robot.masses;
        let mut gravity = -self.platform_mass * self.gravity.dot(&legs.p);
        let mut springs = 0.0;
        let mut stops = 0.0;
        let k_stop = self.robot.actuator.end_stop_stiffness;
        for i in 0..3 {
            let frame = &self.kinematics.legs()[i];
            let elbow = frame.base + legs.arms[i];
            let upper_centre = 0.5 * (frame.base + elbow);
            gravity -= self
                .gravity
                .dot(&(m.upper_link * upper_centre + 0.5 * m.lower_link * elbow));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_symmetric_inverse_inverts() {
        let m = Matrix3::new(3.0, 0.5, -0.2, 0.5, 2.0, 0.3, -0.2, 0.3, 1.5);
        let inv = symmetric_inverse([3.0, 0.5, -0.2, 2.0, 0.3, 1.5]).expect("invertible");
        assert!((m * inv - Matrix3::identity()).abs().max() < 1e-15);
        assert!(symmetric_inverse([1.0, 1.0, 0.0, 1.0, 0.0, 1.0]).is_none());
    }

    #[test]
    fn the_evaluation_agrees_with_the_kinematics_and_a_general_solve() {
        // The evaluation's own elbows, sphere centres and Jacobian against the kinematics module's
        // forward kinematics and Jacobian; its M⁻¹ against nalgebra's general inverse.
        let robot = RobotDescription::vca_delta();
        let d = Dynamics::new(&robot);
        let k = d.kinematics();
        let theta = [0.05, 0.13, 0.21];
        let pose = k.assemble(&theta).expect("pose");
        let legs = d.legs(&theta).expect("legs");
        assert!((legs.p - pose.p).norm() < 1e-15);
        let j = k.jacobian(&pose).expect("jacobian");
        for i in 0..3 {
            assert!((legs.jacobian[i] - j.column(i)).norm() < 1e-14);
        }
        let e = d.evaluate(&theta, &[0.1, -0.2, 0.3], |_, _| Vector3::zeros());
        let e = e.expect("evaluation");
        let m = d.axis_inertia * Matrix3::identity() + d.platform_mass * j.transpose() * j;
        let general = m.try_inverse().expect("invertible");
        assert!((e.inverse_mass - general).abs().max() < 1e-10 * general.abs().max());
    }
}
