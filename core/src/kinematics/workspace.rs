//! The reachable workspace: every platform position that inverse kinematics accepts (all θ1 inside the
//! stroke, away from both singularities), and clamping a requested motion to it.

use nalgebra::Vector3;

use super::{DeltaKinematics, KinematicsError};

/// The result of clamping a motion to the workspace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clamped {
    /// The reachable position closest to the request along the motion.
    pub p: Vector3<f64>,
    /// True when `p` differs from the request.
    pub clamped: bool,
}

/// Bisection steps: 2⁻⁴⁸ of the searched segment (never longer than the workspace's diameter, under
/// a metre) is far below a nanometre.
const BISECTION_STEPS: usize = 48;

impl DeltaKinematics {
    /// No reachable platform position is further than this from the origin, m: leg i's platform
    /// joint T_i = p + r_t u_i lies within l1 + l2 of its base joint B_i = r_b u_i, so
    /// |p| ≤ |r_b − r_t| + l1 + l2.
    pub fn reach(&self) -> f64 {
        let g = &self.geometry;
        (g.base_radius() - g.platform_radius()).abs() + g.l1 + g.l2
    }

    /// Moves from `from` (reachable) towards `to` as far as the workspace allows along the straight
    /// line between them. A person jogging into the edge of the workspace stops on the edge.
    ///
    /// The edge is found by bisection along the segment, first cut to the part that can hold
    /// reachable points (within [`Self::reach`] of the origin, so within twice that of `from`): on
    /// the whole segment to a far-off `to` (1e308 m, say) every probe would land outside the
    /// workspace and the clamp would not move at all.
    pub fn clamp_towards(
        &self,
        from: &Vector3<f64>,
        to: &Vector3<f64>,
    ) -> Result<Clamped, KinematicsError> {
        super::require_finite("clamp goal", to.as_slice())?;
        if self.is_reachable(to) {
            return Ok(Clamped {
                p: *to,
                clamped: false,
            });
        }
        self.inverse(from)?;
        let end = self.within_reach(from, to);
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..BISECTION_STEPS {
            let mid = 0.5 * (lo + hi);
            if self.is_reachable(&from.lerp(&end, mid)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(Clamped {
            p: from.lerp(&end, lo),
            clamped: true,
        })
    }

    /// `to`, or the point at twice [`Self::reach`] from `from` (reachable) towards it when it is
    /// further: nothing beyond can be reached. Scaled before the norm, so a huge `to` cannot
    /// overflow it.
    fn within_reach(&self, from: &Vector3<f64>, to: &Vector3<f64>) -> Vector3<f64> {
        let limit = 2.0 * self.reach();
        let scale = from.amax().max(to.amax());
        if scale <= 0.0 {
            return *to;
        }
        let (from_s, to_s) = (from / scale, to / scale);
        let direction = to_s - from_s;
        let length = direction.norm() * scale;
        if length.is_finite() && length <= limit {
            *to
        } else {
            from + direction.normalize() * limit
        }
    }
}
