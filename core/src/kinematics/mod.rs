//! Closed-form kinematics of the three-leg delta: inverse (per leg, the VCA paper's appendix),
//! forward (three-sphere intersection) and the analytic Jacobian.
//!
//! Frame: origin at the centre of the base triangle, +Z from the base towards the platform, leg 0
//! along +X. Each leg i has a radial unit vector u_i (at angle 120°·i about Z), the actuator axis
//! along w_i = Z × u_i, and the base joint B_i = R_b·u_i. The upper link points along
//! cos θ1·u_i + sin θ1·Z, so θ1 > 0 lifts it towards the platform. The platform translates only;
//! its joint T_i sits at p + r_t·u_i.

mod error;
mod forward;
mod inverse;
mod jacobian;
pub mod trig;
mod workspace;

use nalgebra::Vector3;

pub use error::{KinematicsError, Singularity};
pub use jacobian::JacobianParts;
pub(crate) use jacobian::inverse_columns;
pub use workspace::Clamped;

use crate::robot::Geometry;

/// Smallest accepted `cos θ3 · |sin θ2|`: how far a leg is from stretched or folded.
pub const SERIAL_LIMIT: f64 = 1e-2;
/// Smallest accepted |det| of the three unit lower-link directions.
pub const PARALLEL_LIMIT: f64 = 1e-2;

/// The fixed frame of one leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegFrame {
    /// Radial unit vector from the base centre through B_i.
    pub u: Vector3<f64>,
    /// Actuator axis direction, Z × u.
    pub w: Vector3<f64>,
    /// The base joint B_i (on the actuator axis).
    pub base: Vector3<f64>,
}

impl LegFrame {
    /// The elbow M_i for upper-link angle `theta1`.
    #[inline]
    pub fn elbow(&self, l1: f64, theta1: f64) -> Vector3<f64> {
        let (sin, cos) = trig::sin_cos(theta1);
        self.base + l1 * (cos * self.u + sin * Vector3::z())
    }

    /// ∂M_i/∂θ1: the elbow's velocity per unit joint rate.
    #[inline]
    pub fn elbow_rate(&self, l1: f64, theta1: f64) -> Vector3<f64> {
        let (sin, cos) = trig::sin_cos(theta1);
        l1 * (-sin * self.u + cos * Vector3::z())
    }

    /// ∂M_i/∂θ1 for an elbow already placed: the upper link M_i − B_i turned by 90° in the leg
    /// plane, with no trigonometry.
    #[inline]
    pub fn elbow_rate_at(&self, elbow: &Vector3<f64>) -> Vector3<f64> {
        let arm = elbow - self.base;
        -arm.z * self.u + arm.dot(&self.u) * Vector3::z()
    }

    /// sin θ1 and cos θ1 of an elbow already placed, from the upper link M_i − B_i (length `l1`).
    #[inline]
    pub fn sin_cos_at(&self, l1: f64, elbow: &Vector3<f64>) -> (f64, f64) {
        let arm = elbow - self.base;
        (arm.z / l1, arm.dot(&self.u) / l1)
    }
}

/// One leg of a solved pose: the actuated angle and where the joints are. The paper's passive
/// angles θ2 and θ3 follow from the points ([`LegSolution::theta2`], [`LegSolution::theta3`]): the
/// control loop solves poses every cycle and never needs them, so they are not computed there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegSolution {
    /// Upper link to the base plane, rad (the actuated joint).
    pub theta1: f64,
    /// B_i, the actuator axis.
    pub base: Vector3<f64>,
    /// M_i, where the upper and lower links meet.
    pub elbow: Vector3<f64>,
    /// T_i, where the lower link meets the platform.
    pub platform: Vector3<f64>,
}

impl LegSolution {
    /// The leg's radial unit vector u_i, from B_i (which lies at R_b·u_i, R_b > 0).
    fn radial(&self) -> Vector3<f64> {
        Vector3::new(self.base.x, self.base.y, 0.0).normalize()
    }

    /// θ2: the lower link to the extension of the upper link, in the leg plane, rad (−π, π].
    pub fn theta2(&self) -> f64 {
        let lower = self.platform - self.elbow;
        let in_plane = lower.z.atan2(lower.dot(&self.radial()));
        forward::wrap_angle(in_plane - self.theta1)
    }

    /// θ3: the lower link out of the leg plane, rad (towards w_i = Z × u_i positive).
    pub fn theta3(&self) -> f64 {
        let lower = self.platform - self.elbow;
        let w = Vector3::z().cross(&self.radial());
        (lower.dot(&w) / lower.norm()).clamp(-1.0, 1.0).asin()
    }
}

/// A fully solved pose: platform position and every joint of every leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Platform centre (the end-effector), m.
    pub p: Vector3<f64>,
    /// The three legs.
    pub legs: [LegSolution; 3],
}

impl Pose {
    /// The three actuated angles θ1.
    pub fn theta(&self) -> [f64; 3] {
        self.legs.map(|l| l.theta1)
    }
}

/// Kinematics of one delta geometry. Cheap to copy; build it once per robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeltaKinematics {
    geometry: Geometry,
    legs: [LegFrame; 3],
    /// r_t u_i: from the platform centre to each platform joint T_i.
    platform_offsets: [Vector3<f64>; 3],
}

impl DeltaKinematics {
    /// Kinematics for `geometry`, which should come from a validated
    /// [`RobotDescription`](crate::robot::RobotDescription).
    pub fn new(geometry: &Geometry) -> Self {
        let base_radius = geometry.base_radius();
        let legs = [0.0f64, 1.0, 2.0].map(|i| {
            let phi = i * 2.0 * std::f64::consts::FRAC_PI_3;
            let u = Vector3::new(phi.cos(), phi.sin(), 0.0);
            LegFrame {
                u,
                w: Vector3::z().cross(&u),
                base: base_radius * u,
            }
        });
        let r_t = geometry.platform_radius();
        Self {
            geometry: *geometry,
            platform_offsets: legs.map(|l| r_t * l.u),
            legs,
        }
    }

    /// The geometry these kinematics were built for.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// The three leg frames.
    pub fn legs(&self) -> &[LegFrame; 3] {
        &self.legs
    }

    /// Where platform joint T_i is when the platform centre is at `p`.
    #[inline]
    pub fn platform_joint(&self, leg: usize, p: &Vector3<f64>) -> Vector3<f64> {
        p + self.platform_offsets[leg]
    }

    /// Home: all three θ1 at mid-stroke.
    pub fn home(&self) -> Result<Pose, KinematicsError> {
        let mid = self.geometry.mid_stroke();
        self.forward(&[mid; 3])
    }

    /// `Ok` when `theta` lies inside the stroke.
    pub fn check_range(&self, leg: usize, theta: f64) -> Result<(), KinematicsError> {
        let [min, max] = self.geometry.joint_range;
        if (min..=max).contains(&theta) {
            Ok(())
        } else {
            Err(KinematicsError::OutsideJointRange {
                leg,
                theta,
                min,
                max,
            })
        }
    }

    /// Refuses poses near a parallel singularity.
    fn check_parallel(&self, legs: &[LegSolution; 3]) -> Result<(), KinematicsError> {
        let measure = parallel_measure(legs, self.geometry.l2);
        if measure < PARALLEL_LIMIT {
            return Err(KinematicsError::NearSingular {
                kind: Singularity::Parallel,
                leg: None,
                measure,
                limit: PARALLEL_LIMIT,
            });
        }
        Ok(())
    }
}

/// |det| of the three unit lower-link directions: 0 when coplanar.
fn parallel_measure(legs: &[LegSolution; 3], l2: f64) -> f64 {
    let d = legs.map(|l| l.platform - l.elbow);
    (d[0].dot(&d[1].cross(&d[2])) / (l2 * l2 * l2)).abs()
}

/// `Err(NonFinite)` unless every component is finite.
fn require_finite(what: &'static str, values: &[f64]) -> Result<(), KinematicsError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(KinematicsError::NonFinite { what })
    }
}

#[cfg(test)]
mod tests;
