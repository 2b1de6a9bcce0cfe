//! The delta as a haptic device ([FF] §3, the force-feedback paper): per Cartesian axis SISO
//! controllers, mapped to the actuators through the Jacobian updated every cycle, and a virtual wall
//! perpendicular to Z.
//!
//! - [`Admittance`] (Figs. 6-7: the device measures force and displays position): an outer force loop,
//!   the force sensor's reading through a virtual mass-damper to a velocity reference, through J⁻¹ to
//!   joint rates integrated into the joint position loops' reference.
//! - [`Impedance`] (Figs. 5 and 8: the device measures position and displays force): the measured
//!   motion through a virtual spring-damper (and the wall) to a desired force, with an inner force
//!   loop closed on the force sensor, the command then τ = Jᵀ F_cmd.
//!
//! The wall occupies z < z_w in the robot frame (a floor under the platform, as the paper's wall above
//! the eye is under the tool): penetration δ = z_w − z > 0 pushes back with k_w δ − b_w ż, never pulling.

mod admittance;
mod impedance;

pub use admittance::{Admittance, JointReference};
pub use impedance::{ForceCommand, INTEGRAL_LIMIT, Impedance};

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The virtual wall.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Wall {
    /// Rendered (in the haptic modes) or not.
    pub enabled: bool,
    /// Height of the surface, m.
    pub z: f64,
    /// Stiffness, N/m.
    pub stiffness: f64,
    /// Damping, N·s/m.
    pub damping: f64,
    /// Inertia felt while in contact (admittance mode adds it to the virtual mass), kg.
    pub inertia: f64,
}

impl Default for Wall {
    fn default() -> Self {
        Self::disabled(0.0)
    }
}

impl Wall {
    /// A disabled wall at height `z`.
    pub fn disabled(z: f64) -> Self {
        Self {
            enabled: false,
            z,
            stiffness: 0.0,
            damping: 0.0,
            inertia: 0.0,
        }
    }

    /// How far `z` is into the wall, m (0 outside it or when disabled).
    pub fn penetration(&self, z: f64) -> f64 {
        if self.enabled {
            (self.z - z).max(0.0)
        } else {
            0.0
        }
    }

    /// The wall's force along Z on a point at height `z` moving at `vz`, N: k δ − b ż while in contact,
    /// never negative (a wall pushes, it does not hold on).
    pub fn force(&self, z: f64, vz: f64) -> f64 {
        let depth = self.penetration(z);
        if depth > 0.0 {
            (self.stiffness * depth - self.damping * vz).max(0.0)
        } else {
            0.0
        }
    }
}

/// The largest wall stiffness the loop can render passively, N/m.
///
/// Colgate and Schenkel ("Passivity of a class of sampled-data systems", 1997) show that a device with
/// physical damping b, rendering a sampled virtual wall K + B(1 − z⁻¹)/T through a zero-order hold at
/// period T, is passive iff b > K T / 2 + |B|. So K_max = 2 (b − |B|) / T, and none when |B| ≥ b.
/// `safety` (≤ 1) scales it down for what the criterion leaves out: the coil's lag and the encoder's
/// quantisation. An impedance inner force loop of gain K_f renders a wall (K, B) as (1 + K_f)(K, B) at
/// the actuators, so the supervisor passes b / (1 + K_f) as `device_damping` for it
/// (`Supervisor::passive_damping`).
pub fn passive_stiffness_limit(
    device_damping: f64,
    wall_damping: f64,
    period: f64,
    safety: f64,
) -> f64 {
    let spare = device_damping - wall_damping.abs();
    if spare > 0.0 && period > 0.0 {
        safety * 2.0 * spare / period
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall() -> Wall {
        Wall {
            enabled: true,
            z: 0.1,
            stiffness: 2000.0,
            damping: 1.0,
            inertia: 0.0,
        }
    }

    #[test]
    fn the_wall_pushes_only_when_touched() {
        let w = wall();
        assert_eq!(w.force(0.11, 0.0), 0.0);
        assert!((w.force(0.099, 0.0) - 2.0).abs() < 1e-12, "2 N/mm at 1 mm");
        assert!((w.force(0.099, -10.0) - 12.0).abs() < 1e-9);
        assert_eq!(w.force(0.0999, 1.0), 0.0, "leaving fast, it does not pull");
        assert_eq!(
            Wall {
                enabled: false,
                ..w
            }
            .force(0.0, 0.0),
            0.0
        );
    }

    #[test]
    fn the_passivity_bound() {
        assert!((passive_stiffness_limit(3.0, 1.0, 1e-3, 1.0) - 4000.0).abs() < 1e-9);
        assert_eq!(
            passive_stiffness_limit(1.0, 1.0, 1e-3, 1.0),
            0.0,
            "no stiffness once |B| ≥ b"
        );
        assert!((passive_stiffness_limit(3.0, -1.0, 1e-3, 0.5) - 2000.0).abs() < 1e-9);
    }
}
