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
        let JacobianParts { a_inv, b } = self.jacobian_parts(pose)?;
        Ok(Matrix3::from_columns(&[
            a_inv[0] * b[0],
            a_inv[1] * b[1],
            a_inv[2] * b[2],
        ]))
    }

    /// A⁻¹ and B of J = A⁻¹B at `pose`, both singularities checked: what Jᵀ F needs without
    /// forming J (τ_i = B_ii (A⁻¹ column i)·F), and the static model's cycle uses it so.
    pub fn jacobian_parts(&self, pose: &Pose) -> Result<JacobianParts, KinematicsError> {
        let g = self.geometry();
        let lower = [
            pose.legs[0].platform - pose.legs[0].elbow,
            pose.legs[1].platform - pose.legs[1].elbow,
            pose.legs[2].platform - pose.legs[2].elbow,
        ];
        let mut b = [0.0; 3];
        for (i, leg) in pose.legs.iter().enumerate() {
            let rate = self.legs()[i].elbow_rate_at(&leg.elbow);
            b[i] = lower[i].dot(&rate);
            let measure = b[i].abs() / (g.l1 * g.l2);
            if measure < SERIAL_LIMIT {
                return Err(KinematicsError::NearSingular {
                    kind: Singularity::Serial,
                    leg: Some(i),
                    measure,
                    limit: SERIAL_LIMIT,
                });
            }
        }
        let a_inv = inverse_columns(&lower).ok_or(KinematicsError::NearSingular {
            kind: Singularity::Parallel,
            leg: None,
            measure: 0.0,
            limit: PARALLEL_LIMIT,
        })?;
        Ok(JacobianParts { a_inv, b })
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

/// The factors of J = A⁻¹B at one pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JacobianParts {
    /// The columns of A⁻¹ (A's rows the lower links T_i − M_i).
    pub a_inv: [Vector3<f64>; 3],
    /// B's diagonal, B_ii = (T_i − M_i)·∂M_i/∂θ_i.
    pub b: [f64; 3],
}

impl JacobianParts {
    /// Jᵀ F, N·m for F in N.
    #[inline]
    pub fn transpose_times(&self, f: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(
            self.b[0] * self.a_inv[0].dot(f),
            self.b[1] * self.a_inv[1].dot(f),
            self.b[2] * self.a_inv[2].dot(f),
        )
    }
}

/// The columns of A⁻¹ for the matrix A with rows `rows`, by cofactors: (r₁ × r₂, r₂ × r₀, r₀ × r₁)
/// / det A. `None` when A is singular.
pub(crate) fn inverse_columns(rows: &[Vector3<f64>; 3]) -> Option<[Vector3<f64>; 3]> {
    let n = [
        rows[1].cross(&rows[2]),
        rows[2].cross(&rows[0]),
        rows[0].cross(&rows[1]),
    ];
    let det = rows[0].dot(&n[0]);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    Some(n.map(|c| c * inv))
}
