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

/// Bisection steps: 2⁻⁴⁸ of the motion is far below a nanometre for any jog.
const BISECTION_STEPS: usize = 48;

impl DeltaKinematics {
    /// Moves from `from` (reachable) towards `to` as far as the workspace allows along the straight
    /// line between them. A person jogging into the edge of the workspace stops on the edge.
    pub fn clamp_towards(
        &self,
        from: &Vector3<f64>,
        to: &Vector3<f64>,
    ) -> Result<Clamped, KinematicsError> {
        if self.is_reachable(to) {
            return Ok(Clamped {
                p: *to,
                clamped: false,
            });
        }
        self.inverse(from)?;
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..BISECTION_STEPS {
            let mid = 0.5 * (lo + hi);
            if self.is_reachable(&from.lerp(to, mid)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(Clamped {
            p: from.lerp(to, lo),
            clamped: true,
        })
    }
}
