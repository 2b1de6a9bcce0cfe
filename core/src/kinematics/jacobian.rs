//! The analytic Jacobian J = ∂p/∂θ, from the velocity form of the leg constraints.
//!
//! Each leg keeps |T_i − M_i| = l2. Differentiating, (T_i − M_i)·(ṗ − ∂M_i/∂θ_i θ̇_i) = 0, so
//! A ṗ = B θ̇ with the rows of A the lower-link vectors (T_i − M_i)ᵀ and B diagonal with
//! B_ii = (T_i − M_i)·∂M_i/∂θ_i (R. L. Williams, "The Delta Parallel Robot: Kinematics Solutions",
//! the same construction). Then J = A⁻¹B. A singular A is the parallel singularity, a zero B_ii the
//! serial one. By virtual work a platform force F needs joint torques τ = Jᵀ F.

use nalgebra::{Matrix3, Vector3};

use super::{DeltaKinematics, KinematicsError, PARALLEL_LIMIT, Pose, SERIAL_LIMIT, Singularity};

impl DeltaKinematics {
    /// J = ∂p/∂θ at `pose`: platform velocity per unit joint rate, m/rad.
    pub fn jacobian(&self, pose: &Pose) -> Result<Matrix3<f64>, KinematicsError> {
        let g = self.geometry();
        let mut a = Matrix3::zeros();
        let mut b = Matrix3::zeros();
        for (i, leg) in pose.legs.iter().enumerate() {
            let lower = leg.platform - leg.elbow;
            let rate = self.legs()[i].elbow_rate(g.l1, leg.theta1);
            a.set_row(i, &lower.transpose());
            let b_ii = lower.dot(&rate);
            let measure = b_ii.abs() / (g.l1 * g.l2);
            if measure < SERIAL_LIMIT {
                return Err(KinematicsError::NearSingular {
                    kind: Singularity::Serial,
                    leg: Some(i),
                    measure,
                    limit: SERIAL_LIMIT,
                });
            }
            b[(i, i)] = b_ii;
        }
        let a_inv = a.try_inverse().ok_or(KinematicsError::NearSingular {
            kind: Singularity::Parallel,
            leg: None,
            measure: 0.0,
            limit: PARALLEL_LIMIT,
        })?;
        Ok(a_inv * b)
    }

    /// Joint torques τ = Jᵀ F that balance a force `force` (N) applied at the platform, N·m.
    pub fn joint_torques(
        &self,
        pose: &Pose,
        force: &Vector3<f64>,
    ) -> Result<Vector3<f64>, KinematicsError> {
        Ok(self.jacobian(pose)?.transpose() * force)
    }
}
