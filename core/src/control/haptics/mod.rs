//! The delta as a haptic device (force-feedback paper §3): per Cartesian axis SISO controllers, mapped
//! to the actuators through the transposed Jacobian updated every cycle, and a virtual wall
//! perpendicular to Z.
//!
//! - **Admittance** (the paper's Figs. 6-7: the device measures force and displays position): the
//!   force sensor's reading drives a virtual mass-damper, m ẍ + b ẋ = F_sensor + F_wall, whose position
//!   is the setpoint of the inner position loop (inverse kinematics, then the joint PIDs).
//! - **Impedance** (Figs. 5 and 8: the device measures position and displays force): the measured
//!   position drives a virtual spring-damper towards an anchor, F = −k (p − p₀) − b ṗ + F_wall, which
//!   becomes joint torques τ = Jᵀ F, added to the static model's holding torque (so the platform floats)
//!   and turned into currents i = τ / M.
//!
//! The wall occupies z < z_w in the robot frame (a floor under the platform, as the paper's wall above
//! the eye is under the tool): penetration δ = z_w − z > 0 pushes back with k_w δ − b_w ż, never pulling.

use nalgebra::Vector3;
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
/// quantisation.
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

/// A virtual mass-damper per axis, driven by a force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Admittance {
    /// Virtual mass, kg.
    pub mass: f64,
    /// Virtual damping, N·s/m.
    pub damping: f64,
    position: Vector3<f64>,
    velocity: Vector3<f64>,
}

impl Admittance {
    /// At rest at `position`.
    pub fn new(mass: f64, damping: f64, position: Vector3<f64>) -> Self {
        Self {
            mass,
            damping,
            position,
            velocity: Vector3::zeros(),
        }
    }

    /// The virtual position: the inner loop's setpoint, m.
    pub fn position(&self) -> Vector3<f64> {
        self.position
    }

    /// The virtual velocity, m/s.
    pub fn velocity(&self) -> Vector3<f64> {
        self.velocity
    }

    /// Stops the virtual motion at `position` (the workspace's edge, say).
    pub fn hold_at(&mut self, position: Vector3<f64>) {
        self.position = position;
        self.velocity = Vector3::zeros();
    }

    /// One cycle: m ẍ + b ẋ = F + F_wall per axis, semi-implicit Euler (the damping implicit, so any
    /// damping is stable). Returns the new setpoint.
    pub fn update(&mut self, force: &Vector3<f64>, wall: &Wall, dt: f64) -> Vector3<f64> {
        if !(dt.is_finite() && dt > 0.0 && force.iter().all(|f| f.is_finite())) {
            return self.position;
        }
        for axis in 0..3 {
            let mut mass = self.mass;
            let mut applied = force[axis];
            if axis == 2 && wall.penetration(self.position.z) > 0.0 {
                mass += wall.inertia;
                applied += wall.force(self.position.z, self.velocity.z);
            }
            let v = (self.velocity[axis] + dt * applied / mass) / (1.0 + dt * self.damping / mass);
            self.velocity[axis] = v;
            self.position[axis] += dt * v;
        }
        self.position
    }
}

/// A virtual spring-damper per axis towards an anchor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Impedance {
    /// Virtual stiffness, N/m.
    pub stiffness: f64,
    /// Virtual damping, N·s/m.
    pub damping: f64,
    /// Where the spring pulls, m.
    pub anchor: Vector3<f64>,
}

impl Impedance {
    /// The force to display for the platform at `p` moving at `v`, wall included, N.
    pub fn force(&self, p: &Vector3<f64>, v: &Vector3<f64>, wall: &Wall) -> Vector3<f64> {
        let mut f = -self.stiffness * (p - self.anchor) - self.damping * v;
        f.z += wall.force(p.z, v.z);
        f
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

    #[test]
    fn admittance_settles_at_force_over_damping_and_stops_at_the_wall() {
        let mut a = Admittance::new(0.5, 200.0, Vector3::new(0.0, 0.0, 0.2));
        let off = Wall::disabled(0.0);
        for _ in 0..1000 {
            a.update(&Vector3::new(2.0, 0.0, 0.0), &off, 1e-3);
        }
        assert!((a.velocity().x - 0.01).abs() < 1e-6, "v = F/b = 10 mm/s");
        let mut a = Admittance::new(0.5, 200.0, Vector3::new(0.0, 0.0, 0.102));
        for _ in 0..5000 {
            a.update(&Vector3::new(0.0, 0.0, -5.0), &wall(), 1e-3);
        }
        assert!(
            (a.position().z - (0.1 - 5.0 / 2000.0)).abs() < 1e-6,
            "flat at F/k into the wall"
        );
    }

    #[test]
    fn impedance_pulls_to_the_anchor() {
        let i = Impedance {
            stiffness: 100.0,
            damping: 2.0,
            anchor: Vector3::zeros(),
        };
        let f = i.force(
            &Vector3::new(0.01, 0.0, 0.0),
            &Vector3::zeros(),
            &Wall::disabled(-1.0),
        );
        assert!((f - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
    }
}
