//! Inverse kinematics, one leg at a time: the VCA paper's appendix ("Inverse Kinematics of one leg"),
//! with its OCR-damaged formulas restored.
//!
//! In the leg frame (origin B_i; x radial along u_i, y along the actuator axis w_i, z up) let
//! (x, y, z) = T_i − B_i. The paper's appendix then gives, corrected:
//!
//! - θ3 = asin(y / l2): the lower link's angle out of the leg plane (as printed);
//! - cos θ2 = (x² + z² − l1² − l2² cos² θ3) / (2 l1 l2 cos θ3): the law of cosines in the leg plane,
//!   where the lower link's projection has length l2 cos θ3 (printed with `+ l21 cos θ31²`, a lost
//!   square and sign);
//! - m cos φ = l1 + l2 cos θ3 cos θ2 and m sin φ = l2 cos θ3 sin θ2 (printed without the cos θ3 of the
//!   projection in the second), φ = atan2(m sin φ, m cos φ);
//! - θ1 = atan2(z, x) − φ (printed as `cos⁻¹(x/m − φ)`, which is damaged and, even restored to
//!   cos⁻¹(x/m) − φ, loses the sign of z).
//!
//! θ2 = acos(..) ≥ 0 picks the assembled branch: the elbow outside the line from B_i to T_i, as the
//! paper's Fig. 2 draws it. The printed M_1 formula (`M_1y = B_1y + l1 sin θ1`, `M_1z = B_1z`) swaps y
//! and z relative to the θ2/θ3 formulas; here the elbow rises along z.

use nalgebra::Vector3;

use super::{
    DeltaKinematics, KinematicsError, LegSolution, Pose, SERIAL_LIMIT, Singularity, require_finite,
};

impl DeltaKinematics {
    /// Solves leg `leg` (0..3) for the platform centre at `p`, without checking the stroke.
    #[inline]
    pub fn inverse_leg(
        &self,
        leg: usize,
        p: &Vector3<f64>,
    ) -> Result<LegSolution, KinematicsError> {
        require_finite("position", p.as_slice())?;
        self.solve_leg(leg, p)
    }

    /// [`inverse_leg`](Self::inverse_leg) for a position already known to be finite.
    #[inline]
    fn solve_leg(&self, leg: usize, p: &Vector3<f64>) -> Result<LegSolution, KinematicsError> {
        let frame = &self.legs()[leg];
        let g = self.geometry();
        let platform = self.platform_joint(leg, p);
        let d = platform - frame.base;
        let (x, y, z) = (d.dot(&frame.u), d.dot(&frame.w), d.z);

        if y.abs() >= g.l2 {
            return Err(KinematicsError::Unreachable {
                leg: Some(leg),
                reason: format!(
                    "leg {leg}'s lower link ({:.1} mm) cannot reach {:.1} mm out of its plane",
                    g.l2 * 1e3,
                    y.abs() * 1e3
                ),
            });
        }
        // sin θ3 = y / l2; cos θ3 ≥ 0 and sin θ2 ≥ 0 on the assembled branch (θ2 = acos(..) ≥ 0), so
        // square roots give the cosine and sine the rest needs; θ2 and θ3 themselves are never needed.
        // The lower link's projection on the leg plane, l2 cos θ3 = √(l2² − y²).
        let projected_sq = g.l2 * g.l2 - y * y;
        let projected = projected_sq.sqrt();
        let cos_theta3 = projected / g.l2;
        let in_plane_sq = x * x + z * z;
        let cos_theta2 = (in_plane_sq - g.l1 * g.l1 - projected_sq) / (2.0 * g.l1 * projected);
        if !(-1.0..=1.0).contains(&cos_theta2) {
            let what = if cos_theta2 > 1.0 { "far" } else { "close" };
            return Err(KinematicsError::Unreachable {
                leg: Some(leg),
                reason: format!("the platform is too {what} for leg {leg} to reach"),
            });
        }
        let sin_theta2 = (1.0 - cos_theta2 * cos_theta2).sqrt();
        let serial = cos_theta3 * sin_theta2;
        if serial < SERIAL_LIMIT {
            return Err(KinematicsError::NearSingular {
                kind: Singularity::Serial,
                leg: Some(leg),
                measure: serial,
                limit: SERIAL_LIMIT,
            });
        }
        // θ1 = atan2(z, x) − φ with m (cos φ, sin φ) = (l1 + l2 cos θ3 cos θ2, l2 cos θ3 sin θ2):
        // (x, z) turned back by φ, as one atan2; the same turn places the elbow without evaluating
        // cos θ1 and sin θ1 again.
        let (m_cos, m_sin) = (g.l1 + projected * cos_theta2, projected * sin_theta2);
        let (along, across) = (x * m_cos + z * m_sin, z * m_cos - x * m_sin);
        let theta1 = super::trig::atan2(across, along);
        // (along, across) is (x, z) turned by φ and scaled by m, and m² = x² + z² (the law of
        // cosines that gave θ2), so its length is x² + z²: the elbow at l1 along it, no root.
        let scale = g.l1 / in_plane_sq;
        Ok(LegSolution {
            theta1,
            base: frame.base,
            elbow: frame.base + scale * (along * frame.u + across * Vector3::z()),
            platform,
        })
    }

    /// Solves all three legs for the platform centre at `p`: every θ1 inside the stroke and the pose
    /// away from both singularities, or the reason it is not.
    pub fn inverse(&self, p: &Vector3<f64>) -> Result<Pose, KinematicsError> {
        require_finite("position", p.as_slice())?;
        let legs = [
            self.solve_leg(0, p)?,
            self.solve_leg(1, p)?,
            self.solve_leg(2, p)?,
        ];
        for (i, leg) in legs.iter().enumerate() {
            self.check_range(i, leg.theta1)?;
        }
        self.check_parallel(&legs)?;
        Ok(Pose { p: *p, legs })
    }

    /// True when [`inverse`](Self::inverse) would succeed.
    pub fn is_reachable(&self, p: &Vector3<f64>) -> bool {
        self.inverse(p).is_ok()
    }
}
