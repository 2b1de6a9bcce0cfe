//! Forward kinematics: the platform where the three lower-link spheres meet.
//!
//! Translating each sphere by −r_t·u_i turns the platform problem into a point problem: the platform
//! centre p lies at distance l2 from c_i = M_i − r_t·u_i for all three legs. Subtracting the sphere
//! equations pairwise leaves the line through the circumcentre of c_1 c_2 c_3, normal to their plane;
//! the sphere equation then gives the two points on it. The assembled branch is the one on the +Z side
//! of the elbows' plane: the platform above the elbows, as built.

use nalgebra::Vector3;

use super::{DeltaKinematics, KinematicsError, LegSolution, Pose, require_finite};

impl DeltaKinematics {
    /// The pose for actuated angles `theta`, which must lie inside the stroke.
    pub fn forward(&self, theta: &[f64; 3]) -> Result<Pose, KinematicsError> {
        require_finite("joint angles", theta)?;
        for (leg, &t) in theta.iter().enumerate() {
            self.check_range(leg, t)?;
        }
        self.assemble(theta)
    }

    /// The pose for actuated angles `theta` wherever they are, even past the stroke (a simulated
    /// joint pressing into its end stop still has a pose).
    pub fn assemble(&self, theta: &[f64; 3]) -> Result<Pose, KinematicsError> {
        require_finite("joint angles", theta)?;
        let (p, elbows) = self.platform_and_elbows(theta)?;
        let leg = |i: usize| self.leg_from_points(i, theta[i], elbows[i], &p);
        let legs = [leg(0), leg(1), leg(2)];
        self.check_parallel(&legs)?;
        Ok(Pose { p, legs })
    }

    /// Just the platform centre and the elbows for `theta`: the part of [`assemble`](Self::assemble)
    /// without the angles θ2, θ3 or the singularity check.
    pub fn platform_and_elbows(
        &self,
        theta: &[f64; 3],
    ) -> Result<(Vector3<f64>, [Vector3<f64>; 3]), KinematicsError> {
        let l1 = self.geometry().l1;
        let elbow = |i: usize| self.legs()[i].elbow(l1, theta[i]);
        let elbows = [elbow(0), elbow(1), elbow(2)];
        Ok((self.platform_from_elbows(&elbows)?, elbows))
    }

    /// The platform centre for elbows already placed: the three-sphere intersection itself, for
    /// callers (the simulator) that computed the elbows anyway.
    pub fn platform_from_elbows(
        &self,
        elbows: &[Vector3<f64>; 3],
    ) -> Result<Vector3<f64>, KinematicsError> {
        let centre = |i: usize| elbows[i] - self.platform_offsets[i];
        self.platform_from_centres(&[centre(0), centre(1), centre(2)])
    }

    /// The three-sphere intersection itself: the point on the +Z side at distance l2 from each of
    /// `c` (c_i = M_i − r_t·u_i). One square root and one division besides the platform's.
    pub(crate) fn platform_from_centres(
        &self,
        c: &[Vector3<f64>; 3],
    ) -> Result<Vector3<f64>, KinematicsError> {
        let l2 = self.geometry().l2;
        let a = c[1] - c[0];
        let b = c[2] - c[0];
        let normal = a.cross(&b);
        let normal_sq = normal.norm_squared();
        if normal_sq < 1e-18 {
            return Err(KinematicsError::Unreachable {
                leg: None,
                reason: "the elbows are collinear".into(),
            });
        }
        let inv_sq = 1.0 / normal_sq;
        // From c_0 to the circumcentre of the three centres.
        let offset = (a.norm_squared() * b - b.norm_squared() * a).cross(&normal) * (0.5 * inv_sq);
        let h_sq = l2 * l2 - offset.norm_squared();
        if h_sq < 0.0 {
            return Err(KinematicsError::Unreachable {
                leg: None,
                reason: format!(
                    "the lower links cannot meet: the elbows are {:.2} mm too far apart",
                    (offset.norm() - l2) * 1e3
                ),
            });
        }
        // Along the unit normal, turned to +Z: √(h² / |n|²) n.
        let along = (h_sq * inv_sq).sqrt();
        let up = if normal.z < 0.0 { -along } else { along };
        Ok(c[0] + offset + up * normal)
    }

    /// The leg whose elbow and platform are known.
    fn leg_from_points(
        &self,
        leg: usize,
        theta1: f64,
        elbow: Vector3<f64>,
        p: &Vector3<f64>,
    ) -> LegSolution {
        LegSolution {
            theta1,
            base: self.legs()[leg].base,
            elbow,
            platform: self.platform_joint(leg, p),
        }
    }
}

/// `angle` wrapped into (−π, π].
pub(super) fn wrap_angle(angle: f64) -> f64 {
    use std::f64::consts::PI;
    if angle > -PI && angle <= PI {
        return angle;
    }
    let tau = std::f64::consts::TAU;
    let wrapped = angle.rem_euclid(tau);
    if wrapped > PI { wrapped - tau } else { wrapped }
}
